"""The hot-path workspace of a robot model: M, C q̇ + g, the TCP pose, Jacobian and drift in
preallocated arrays, one dynamics pass per control cycle (``RobotModel.workspace()``).

The dynamics come from the compiled serial chain (``robot.dynamics_terms.dynamics_terms``) where the
model is one (every SRS model), else from Pinocchio's ``computeAllTerms``; both give the same
terms to rounding (tests/robot/test_robot_workspace.py), and a compiled caller (the path
follower's step) can run the compiled pass inside its own call.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pinocchio as pin

from ropewind.exceptions import InvalidInputError
from ropewind.robot.chain import tcp_placement
from ropewind.robot.dynamics_terms import chain_dynamics_buffer, dynamics_terms_packed
from ropewind.robot.frame_terms import FrameTermsViews, frame_terms_kernel

__all__ = ["RobotWorkspace"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_compute_all_terms = pin.computeAllTerms
_frame_jacobian = pin.getFrameJacobian
_compute_joint_jacobians = pin.computeJointJacobians


class RobotWorkspace:
    """Hot-path kinematics and dynamics: one pass per :meth:`update`.

    After ``update(q, dq)`` these arrays hold the results (the same array objects on every
    call, overwritten in place):

    Attributes:
        M: mass matrix, shape (7, 7), full symmetric [kg m^2]. Read-only.
        nle: C(q, dq) dq + g(q), shape (7,) [N m]. Read-only.
        J: TCP Jacobian [v; omega], base axes (LOCAL_WORLD_ALIGNED), shape (6, 7).
        dJdq: Jdot dq = classical TCP acceleration at ddq = 0 (linear; angular), shape (6,).
        T: T_base_tcp, shape (4, 4); p: TCP position [m], view T[:3, 3]; R: R_base_tcp,
            view T[:3, :3].
        dynamics: ``"compiled"`` or ``"pinocchio"``: who computes M, nle and the joint terms
            the TCP terms come from (see ``dynamics`` below).
        dynamics_buffer: the compiled dynamics' constants and scratch
            (``robot.dynamics_terms.CHAIN_DYNAMICS``) for a compiled caller that runs them
            itself (the path follower's step); empty with ``"pinocchio"``.

    Args:
        robot: the model, a ``ropewind.robot.RobotModel`` (not imported here: the model
            imports this module).
        dynamics: ``"compiled"``: ``robot.dynamics_terms.dynamics_terms`` (numba; a serial chain of
            revolute joints with the TCP on its last link: every SRS model), the same terms as
            Pinocchio's ``computeAllTerms`` to rounding (tests/robot/test_robot_workspace.py);
            measured 0.5x its time, and a compiled caller can run it inside its own call.
            ``"pinocchio"``: ``pin.computeAllTerms``, for any model. None (default): compiled
            where the model allows it.

    Copy an array (``ws.M.copy()``) to keep it beyond the next ``update``. ``update`` does not
    validate its inputs (validate once in the caller's setup): q and dq must be float64
    arrays of shape (7,).
    """

    def __init__(self, robot, dynamics: Literal["compiled", "pinocchio"] | None = None) -> None:
        """Allocate Pinocchio Data and the output arrays for ``robot``."""
        if dynamics not in (None, "compiled", "pinocchio"):
            raise InvalidInputError(
                f"dynamics must be 'compiled', 'pinocchio' or None, got {dynamics!r}"
            )
        self.robot = robot
        self._model = model = robot.pin_model
        self._data = model.createData()
        self._fid = robot.tcp_frame_id
        buf = None
        if dynamics != "pinocchio" and tcp_placement(model, self._fid) is not None:
            buf = chain_dynamics_buffer(model)
        if buf is None and dynamics == "compiled":
            raise InvalidInputError(
                "dynamics='compiled' needs a serial chain of revolute joints with the TCP on "
                "its last link; use 'pinocchio' for this model"
            )
        self.dynamics = "pinocchio" if buf is None else "compiled"
        if buf is None:
            # M and nle are views of Pinocchio's own buffers (Eigen storage of fixed size,
            # never reallocated; computeAllTerms overwrites every entry, both triangles of
            # M): no copy in update(). Verified in tests/robot/test_robot_workspace.py.
            M, nle = self._data.M, self._data.nle
            self.dynamics_buffer = np.zeros(0)
        else:
            M, nle = np.zeros((model.nv, model.nv), order="F"), np.zeros(model.nv)
            self.dynamics_buffer = buf
        # Read-only, so a caller cannot corrupt them (the compiled dynamics write through
        # their own references).
        self.M, self.nle = M.view(), nle.view()
        self.M.setflags(write=False)
        self.nle.setflags(write=False)
        self.J = np.zeros((6, 7))
        self.dJdq = np.zeros(6)
        self.T = np.eye(4)
        self.p = self.T[:3, 3]
        self.R = self.T[:3, :3]
        # Live reference to data.oMf[tcp] (updated by getFrameJacobian in update_kinematics()).
        self._oMf = self._data.oMf[self._fid]
        # The TCP terms from the joint terms in one compiled call (robot/frame_terms.py): two
        # Pinocchio frame calls from Python cost more than computeAllTerms itself.
        fv = FrameTermsViews(model, self._data if buf is None else None, self._fid)
        self.frame_views = fv
        self._frame_args = (*fv.args, self.J, self.dJdq, self.T)
        self._dyn_args = (buf, M, nle, fv.Jw, fv.R_j, fv.p_j, fv.v_j, fv.a_j)

    def update(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Compute M, nle, J, dJdq and the TCP pose at (q, dq).

        One dynamics pass (:meth:`update_dynamics`: M with both triangles, NLE, joint
        Jacobians, the velocities and ddq = 0 accelerations), then the TCP pose, frame
        Jacobian and classical acceleration from it in one compiled call
        (:mod:`ropewind.robot.frame_terms`, the same terms as ``pin.getFrameJacobian`` and
        ``pin.getFrameClassicalAcceleration``).

        Args:
            q: joint angles [rad], float64 shape (7,) (not validated).
            dq: joint velocities [rad/s], float64 shape (7,) (not validated).
        """
        self.update_dynamics(q, dq)
        frame_terms_kernel(*self._frame_args)

    def update_dynamics(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Only the dynamics pass of :meth:`update` (M, nle and the joint terms of
        :attr:`frame_views`): for a compiled caller that runs ``frame_terms_kernel`` on
        :attr:`frame_views` and J, dJdq, T itself (the path follower's step, one compiled
        call). J, dJdq and T are not updated here."""
        if self.dynamics == "compiled":
            buf, M, nle, Jw, R_j, p_j, v_j, a_j = self._dyn_args
            dynamics_terms_packed(buf, q, dq, M, nle, Jw, R_j, p_j, v_j, a_j)
        else:
            _compute_all_terms(self._model, self._data, q, dq)  # fills self.M, self.nle

    def update_kinematics(self, q: np.ndarray) -> None:
        """Only the TCP pose (T, p, R) and Jacobian J at q, for a caller that needs no dynamics
        (e.g. mapping a TCP force to joint torques, τ = Jᵀ F). M, nle and dJdq are not
        updated. Not validated (hot path).

        Args:
            q: joint angles [rad], float64 shape (7,).
        """
        model, data, fid = self._model, self._data, self._fid
        _compute_joint_jacobians(model, data, q)  # also the joint placements
        np.copyto(self.J, _frame_jacobian(model, data, fid, _LWA))  # updates oMf[tcp]
        np.copyto(self.T, self._oMf.homogeneous)
