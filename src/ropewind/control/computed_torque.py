"""Computed-torque joint control (thesis Eq. 4.30), used to drive the arm to the path start.

Eq. (4.30a) as printed reads τ = M v + C q̈ + g; the Coriolis term multiplies the joint
*velocity* (Eq. 2.44), so the law implemented is τ = (M + B̃) v + C q̇ + g − τ̂_ext with
v = q̈ᵈ − K₀(q − qᵈ) − K₁(q̇ − q̇ᵈ) (4.30b).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ropewind.control.poles import pd_gains
from ropewind.exceptions import InvalidInputError
from ropewind.robot.dynamics_terms import forward_terms_packed, joint_torques_packed

__all__ = ["ComputedTorqueController", "computed_torque_kernel"]


class ComputedTorqueController:
    """Joint-space computed-torque controller, Eq. (4.30).

    Args:
        robot: the controller's robot model (``ropewind.robot.RobotModel``).
        pole: double pole λ of every joint's error dynamics [1/s], < 0; K₀ = λ², K₁ = −2λ
            (Eq. A.1).
        added_inertia: diagonal added to M [kg m²], shape (7,) (B̃ of Eq. 2.61), or None.
    """

    def __init__(self, robot, pole: float = -10.0, added_inertia: np.ndarray | None = None):
        self.robot = robot
        self.k0, self.k1 = pd_gains(pole)
        n = robot.dof
        self.added_inertia = np.zeros(n) if added_inertia is None else np.array(added_inertia)
        if self.added_inertia.shape != (n,):
            raise InvalidInputError(f"added_inertia must have shape ({n},)")
        self.ws = ws = robot.workspace()
        self._v = np.zeros(n)
        self.tau = np.zeros(n)
        # With the compiled dynamics the step is one compiled call (computed_torque_kernel),
        # τ by RNEA at v (no M); a compiled caller (sim.lockstep) runs the same kernel.
        fv = ws.frame_views
        self.kernel_args: tuple | None = None
        if ws.dynamics == "compiled":
            self.kernel_args = (
                ws.dynamics_buffer, float(self.k0), float(self.k1), self.added_inertia, fv.Jw,
                fv.R_j, fv.p_j, fv.v_j, fv.a_j, self._v, self.tau,
            )  # fmt: skip

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        q_d: np.ndarray,
        dq_d: np.ndarray,
        ddq_d: np.ndarray,
        tau_ext: np.ndarray,
    ) -> np.ndarray:
        """One control step.

        Args:
            q, dq: measured joint angles [rad] and velocities [rad/s], shape (7,).
            q_d, dq_d, ddq_d: desired joint trajectory [rad, rad/s, rad/s²], shape (7,).
            tau_ext: estimated external torques [N m], shape (7,).

        Returns:
            Torque command [N m], shape (7,), a buffer owned by the controller.
        """
        args = self.kernel_args
        if args is not None:
            computed_torque_kernel(q, dq, q_d, dq_d, ddq_d, tau_ext, *args)
            return self.tau
        ws = self.ws
        ws.update(q, dq)
        v = self._v
        np.subtract(q, q_d, out=v)
        v *= -self.k0
        v -= self.k1 * (dq - dq_d)
        v += ddq_d  # Eq. (4.30b)
        tau = self.tau
        np.dot(ws.M, v, out=tau)  # Eq. (4.30a), C q̇ + g = nle
        tau += self.added_inertia * v
        tau += ws.nle
        tau -= tau_ext
        return tau


@njit(cache=True, nogil=True)
def computed_torque_kernel(
    q, dq, q_d, dq_d, ddq_d, tau_ext, dyn, k0, k1, added, Jw, R_j, p_j, v_j, a_j, v, tau
):  # pragma: no cover - compiled
    """Eq. (4.30) with the compiled dynamics (``RobotWorkspace`` "compiled"): v of (4.30b) in
    the order of the NumPy step, then τ = (M + B̃) v + C q̇ + g − τ̂_ext with M v + C q̇ + g by
    RNEA at v (``robot.dynamics_terms.joint_torques``, after its forward pass; no M). ``dyn``: the
    workspace's ``dynamics_buffer``; ``Jw`` … ``a_j``: its ``frame_views`` arrays."""
    forward_terms_packed(dyn, q, dq, Jw, R_j, p_j, v_j, a_j)
    for i in range(q.shape[0]):
        v[i] = (q[i] - q_d[i]) * -k0 - k1 * (dq[i] - dq_d[i]) + ddq_d[i]  # Eq. (4.30b)
    joint_torques_packed(dyn, v, tau)
    for i in range(q.shape[0]):
        tau[i] = tau[i] + added[i] * v[i] - tau_ext[i]
