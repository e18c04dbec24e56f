"""Path-following control by transverse feedback linearisation (thesis §3.3–3.4).

Implements the coordinates (3.25)–(3.38), the transformed Jacobian Ĵ = L·J (3.41)–(3.42), the
drift term Ĵ̇q̇ in full (including β̇, which needs σ‴), the linearising control law (3.49) with
the null-space term (3.53) applied at the acceleration level, the PD + feed-forward law (3.57)
and the orientation PD law (3.59) on the spool-axis error (4.20). The derivation is in
``docs/path_following.md``.

The class splits setup from the 1 kHz step (conventions: hot paths): ``__init__`` validates and
allocates; :meth:`PathFollowingController.step` neither validates nor allocates what it can
avoid, and leaves every logged signal in attributes.
"""

from __future__ import annotations

import math

import numpy as np

from ropewind.control._pf_step import PF_ARRAYS, PF_BUFFER, STEP_RESULT, pf_step
from ropewind.control._tfl_kernel import PATH_FRAME, TFL_GAINS, TFL_OUT
from ropewind.control.config import ControllerConfig
from ropewind.control.poles import pd_gains
from ropewind.control.reference import JointReference
from ropewind.exceptions import InvalidInputError
from ropewind.frames import ParallelTransportFrame
from ropewind.path import Projector
from ropewind.path.projection import projection_derivs
from ropewind.winding.spool import SpoolOrientation

__all__ = ["PathFollowingGains", "PathFollowingController"]


PathFollowingGains = ControllerConfig
"""The gains of :class:`PathFollowingController`: the scenario's ``[controller]`` table,
:class:`~ropewind.control.config.ControllerConfig` (poles of Table A.5, null-space gains of
(3.53), the orientation feed-forward), declared and validated once there."""


class PathFollowingController:
    """Transverse-feedback-linearising path follower for the TCP position plus spool-axis PD.

    Args:
        robot: the controller's robot model (``ropewind.robot.RobotModel``).
        curve: the path, a ``ropewind.path.Curve`` on [0, 1].
        spool: the desired spool-axis generator (``ropewind.winding.spool.SpoolOrientation``)
            for the chosen frame (FS or PT).
        gains: the controller's configuration, :class:`~ropewind.control.config.ControllerConfig`
            (the scenario's ``[controller]``; default: its defaults, the thesis' FS gains). Its
            poles and null-space gains set the law; its ``orientation_feedforward`` is the
            default of the argument below.
        q_ref: null-space reference: a :class:`~ropewind.control.reference.JointReference`
            q_ref(ϑ) planned along the path, or a fixed configuration [rad], shape (7,)
            (see ``docs/path_following.md`` for why not q = 0).
        added_inertia: diagonal added to M in the law, shape (7,) [kg m²]: zeros for the rigid
            plant, B̃ of Eq. (2.61) for a robot with a joint-torque loop.
        pt_frame: a precomputed parallel transport frame of ``curve`` (built if None).
        spool_rotation: ``"free"`` (default): the orientation task has two rows, the
            components of ω normal to the spool axis, so the rotation about the spool axis
            (joint 7) is in the null space; ``"damped"``: the thesis' three rows (3.38), the
            rotation about the axis has damping but no stiffness.
        orientation_feedforward: None (default): ``gains.orientation_feedforward``. True: add
            the desired angular velocity ω_d = B_d × Ḃ_d to the D-action of (3.59):
            v_r = −a₀e_r − a₁(ω − ω_d). The thesis' law (False) is a regulator: against a
            moving B_d its error lags by ≈ 2(a₁/a₀)·|ω_d| (tens of degrees on the default
            path), enough for the rope to miss a rod. Ḃ_d is the backward difference of B_d
            over one step.
        dt: control period [s] (for Ḃ_d).

    After :meth:`step`, these attributes hold the step's signals: ``theta_star``, ``alpha``,
    ``feasible``, ``eta`` (η₁, η₂), ``xi`` (ξ₁..ξ₄), ``distance`` [m], ``spool_axis`` (B),
    ``spool_axis_desired`` (B_d), ``e_r``, ``v`` (virtual input), ``drift``
    (Ĵ̇q̇), ``task_jacobian`` (Ĵ), ``tau``, ``omega_d`` (ω_d). The arrays are views into one
    buffer that the step overwrites in place (the same objects every step).
    """

    def __init__(
        self,
        robot,
        curve,
        spool: SpoolOrientation,
        gains: ControllerConfig | None = None,
        q_ref=None,
        added_inertia: np.ndarray | None = None,
        pt_frame: ParallelTransportFrame | None = None,
        spool_rotation: str = "free",
        orientation_feedforward: bool | None = None,
        dt: float = 0.001,
    ) -> None:
        if spool_rotation not in ("free", "damped"):
            raise InvalidInputError(
                f"spool_rotation must be 'free' or 'damped', got {spool_rotation!r}"
            )
        gains = ControllerConfig() if gains is None else gains
        if orientation_feedforward is None:
            orientation_feedforward = gains.orientation_feedforward
        if q_ref is None:
            raise InvalidInputError("q_ref is required: a JointReference or a configuration [rad]")
        if isinstance(q_ref, JointReference):
            self.reference: JointReference | None = q_ref
            q_ref = q_ref(0.0)
        else:
            self.reference = None
        q_ref = np.array(q_ref, dtype=float)
        if q_ref.shape != (robot.dof,) or not np.all(np.isfinite(q_ref)):
            raise InvalidInputError(f"q_ref must be a finite array of shape ({robot.dof},)")
        if not (math.isfinite(dt) and dt > 0.0):
            raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
        self.spool_rotation = spool_rotation
        self.orientation_feedforward = bool(orientation_feedforward)
        self.dt = float(dt)
        m = 5 if spool_rotation == "free" else 6
        self.m = m
        self.robot = robot
        self.curve = curve
        self.spool = spool
        self.gains = gains
        self.q_ref = q_ref
        self.added_inertia = (
            np.zeros(robot.dof) if added_inertia is None else np.array(added_inertia, float)
        )
        self.pt = pt_frame if pt_frame is not None else ParallelTransportFrame(curve)
        self.projector = Projector(curve)
        self.ws = robot.workspace()
        # Eq. (A.1) gains, computed once.
        self._a_eta = pd_gains(gains.pole_tangential)
        self._a_xi = pd_gains(gains.pole_transversal)
        self._a_r = pd_gains(gains.pole_rotational)
        n = robot.dof
        ref = self.reference or JointReference(
            np.array([0.0, 1.0]), np.vstack([q_ref, q_ref]), float("nan"), float("nan"), 0.0
        )
        table = np.zeros((2, ref.q.shape[0], n))  # q_ref rows and dq_ref/dϑ per interval
        table[0] = ref.q
        table[1, :-1] = ref.slopes
        self._ref = table
        # State and outputs in one buffer (control/_pf_step.py: PF_BUFFER), the public
        # signals are views into it; the step fills it in one compiled call (pf_step).
        buf = PF_BUFFER.zeros(m=m, n=n)
        self._buf = buf
        lay = PF_BUFFER.views(buf, m=m, n=n)
        frame = PATH_FRAME.views(lay.path_frame)  # PT frame, its ϑ-derivative, e_r, ω_d
        self.e_r = frame.e_r
        self.omega_d = frame.omega_d  # desired angular velocity (feed-forward), base frame
        self.spool_axis = lay.B
        self.spool_axis_desired = lay.B_d
        self._B_d_prev = lay.B_d_prev
        self._result = lay.result  # ϑ*, α, feasible, distance of the step (STEP_RESULT)
        lay.inv_dt[0] = 1.0 / self.dt
        lay.feedforward[0] = 1.0 if self.orientation_feedforward else 0.0
        gv = TFL_GAINS.views(lay.gains, n=n)
        gv.a_eta[:] = self._a_eta
        gv.a_xi[:] = self._a_xi
        gv.a_r[:] = self._a_r
        gv.k_null[:] = (gains.nullspace_k0, gains.nullspace_k1)
        gv.added_inertia[:] = self.added_inertia
        out = TFL_OUT.views(lay.out, m=m, n=n)
        self._law = out
        self.task_jacobian = out.task_jacobian  # Ĵ = L J (3.41)
        self.v = out.v  # virtual input (3.51)
        self.drift = out.drift  # Ĵ̇q̇
        self.xi = out.xi
        self.tau = out.tau
        self.eta = out.eta
        self.theta_star = 0.0
        self.alpha = 0.0
        self.feasible = True
        self.distance = 0.0
        # The arrays of pf_step, the same for the controller's lifetime (their owners overwrite
        # them in place), as one table of addresses (control/_pf_step.py: PF_ARRAYS).
        ws = self.ws
        spline_table, self._proj_work = self.projector.kernel_arrays
        fv = ws.frame_views
        fs_state, spool_pt_table, spool_state, rope_plane_state, rope_plane_arena = (
            spool.kernel_state
        )
        # With the compiled dynamics the step completes τ by RNEA (no M: _pf_step.pf_step);
        # ws.M and ws.nle are then not updated by the step.
        compiled = ws.dynamics == "compiled"
        self._arrays = PF_ARRAYS.bind(
            M=np.zeros((0, 0), order="F") if compiled else ws.M,
            nle=np.zeros(0) if compiled else ws.nle, Jw=fv.Jw, R_j=fv.R_j, p_j=fv.p_j,
            v_j=fv.v_j, a_j=fv.a_j, frame_const=fv.const, J=ws.J, dJdq=ws.dJdq, T=ws.T,
            spline_table=spline_table,
            projection_work=self._proj_work, pt_table=self.pt.kernel_table, fs_state=fs_state,
            spool_pt_table=spool_pt_table, spool_state=spool_state,
            rope_plane_state=rope_plane_state, rope_plane_arena=rope_plane_arena,
            q_ref_table=self._ref, buf=buf, dynamics=ws.dynamics_buffer,
        )  # fmt: skip
        self._kernel_args = (self._arrays.addresses, m)
        # Another Curve than a QuarticSpline: Projector.step drives the iteration from Python
        # (one curve evaluation per Newton step) and pf_step reads its result.
        self._project_in_python = spline_table.shape[0] == 0

    @property
    def buffer(self) -> np.ndarray:
        """The controller's state and signals in one float64 array (``signal_view`` and the
        array attributes are views of it), for a logger that gathers them by index."""
        return self._buf

    def signal_view(self, name: str) -> np.ndarray:
        """A view (1,) of a scalar signal of the last step in :attr:`buffer`: ``"theta_star"``,
        ``"alpha"``, ``"feasible"`` (1.0 or 0.0) or ``"distance"`` [m]."""
        if name not in STEP_RESULT.fields:
            raise InvalidInputError(
                f"signal_view: no scalar signal {name!r}; allowed: {list(STEP_RESULT.fields)}"
            )
        return getattr(STEP_RESULT.views(self._result), name)

    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Initialise the projection by global search (§4.6.2) and the spool generator.

        Args:
            q: joint angles [rad], shape (7,).
            dq: joint velocities [rad/s], shape (7,).
        """
        self.ws.update(np.asarray(q, float), np.asarray(dq, float))
        res = self.projector.project(self.ws.p, None)
        self.theta_star = res.theta_star
        self.alpha = res.alpha
        self.feasible = res.feasible
        self._B_d_prev[:] = self.spool.reset(res.theta_star)
        self.omega_d[:] = 0.0
        # η₁ starts exact (3.25); each step adds the trapezoidal increment (tfl_law), which
        # also needs ‖σ′‖ of the previous step.
        self.eta[0] = self.curve.arc_length(res.theta_star)
        self._law.theta_dot[0] = 0.0  # ϑ̇* of "the previous step" (rope-plane law's σ′ϑ̇*): rest
        s1 = self.curve.derivatives(res.theta_star)[1]
        self._law.sigma_speed[0] = math.sqrt(float(s1 @ s1))

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau_ext: np.ndarray,
        eta1_d: float,
        eta2_d: float,
        eta1_dd: float,
    ) -> np.ndarray:
        """One control step: the joint torque command (3.54 with the null space at
        acceleration level).

        Args:
            q: measured joint angles [rad], float64 shape (7,) (not validated: hot path).
            dq: measured joint velocities [rad/s], float64 shape (7,).
            tau_ext: estimated external joint torques τ̂_ext [N m], float64 shape (7,).
            eta1_d: desired arc length η₁ᵈ [m].
            eta2_d: desired path speed η₂ᵈ [m/s].
            eta1_dd: desired path acceleration η̈₁ᵈ [m/s²] (feed-forward of 3.57).

        Returns:
            The torque command [N m], shape (7,), a buffer owned by the controller.
        """
        ws = self.ws
        if self._project_in_python:
            ws.update(q, dq)  # one Pinocchio pass (M, n), the TCP terms (J, J̇q̇, pose)
            self.projector.step(ws.p, self.theta_star)
        elif ws.dynamics != "compiled":  # compiled: pf_step computes them
            ws.update_dynamics(q, dq)  # M, n; pf_step computes the TCP terms
        # Projection (4.23), PT frame, B_d and e_r (4.20), ω_d, the law (3.49)-(3.59): one
        # compiled call (control/_pf_step.py), results in the views of self._buf.
        ok = pf_step(*self._kernel_args, q, dq, tau_ext, self.theta_star, eta1_d, eta2_d, eta1_dd)
        self.finish_step(ok)
        return self.tau

    @property
    def step_kernel_args(self) -> tuple | None:
        """The arguments of ``control._pf_step.pf_step`` before the measured state, for a
        compiled caller that runs the step inside its own call (``control.pf_cycle``) after
        ``self.ws.update_dynamics(q, dq)`` (not needed when ``self.ws.dynamics`` is
        ``"compiled"``: the step computes them), then :meth:`finish_step`; None when the step
        cannot be one compiled call (a curve other than a quartic spline: its projection
        runs in Python)."""
        return None if self._project_in_python else self._kernel_args

    def finish_step(self, ok: bool) -> None:
        """Read the step's scalar results into the attributes, after ``pf_step`` returned
        ``ok``; raises the spool's error (σ(ϑ*) on the base z axis, Eq. 4.13) if not ``ok``."""
        if not ok:
            raise self.spool.on_axis_error(projection_derivs(self._proj_work))
        self.theta_star, self.alpha, feasible, self.distance = self._result.tolist()
        self.feasible = feasible != 0.0
