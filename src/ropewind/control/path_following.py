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
from dataclasses import dataclass

import numpy as np

from ropewind.control.poles import pd_gains
from ropewind.control.reference import JointReference
from ropewind.exceptions import InvalidInputError
from ropewind.frames import ParallelTransportFrame
from ropewind.path import Projector
from ropewind.winding.spool import SpoolOrientation, spool_axis_error

__all__ = ["PathFollowingGains", "PathFollowingController"]


@dataclass(frozen=True)
class PathFollowingGains:
    """Gains of the path-following controller.

    Attributes:
        pole_tangential: double pole λ_η of the tangential loop [1/s], < 0 (Table A.5).
        pole_transversal: double pole λ_ξ of both transversal loops [1/s], < 0.
        pole_rotational: double pole λ_r of the orientation loop [1/s], < 0.
        nullspace_k0: null-space stiffness K₀ (3.53) as joint acceleration per rad [1/s²], ≥ 0.
        nullspace_k1: null-space damping K₁ (3.53) [1/s], ≥ 0.
    """

    pole_tangential: float = -10.0
    pole_transversal: float = -20.0
    pole_rotational: float = -10.0
    nullspace_k0: float = 5.0
    nullspace_k1: float = 2.0 * math.sqrt(5.0)

    def __post_init__(self) -> None:
        for name in ("pole_tangential", "pole_transversal", "pole_rotational"):
            pd_gains(getattr(self, name))  # raises InvalidInputError for λ >= 0
        for name in ("nullspace_k0", "nullspace_k1"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise InvalidInputError(f"{name} must be a finite number >= 0, got {v!r}")


class PathFollowingController:
    """Transverse-feedback-linearising path follower for the TCP position plus spool-axis PD.

    Args:
        robot: the controller's robot model (``ropewind.robot.RobotModel``).
        curve: the path, a ``ropewind.path.Curve`` on [0, 1].
        spool: the desired spool-axis generator (``ropewind.winding.spool.SpoolOrientation``)
            for the chosen frame (FS or PT).
        gains: :class:`PathFollowingGains`.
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

    After :meth:`step`, these attributes hold the step's signals: ``theta_star``, ``alpha``,
    ``feasible``, ``eta`` (η₁, η₂), ``xi`` (ξ₁..ξ₄), ``distance`` [m], ``spool_axis`` (B),
    ``spool_axis_desired`` (B_d), ``e_r``, ``omega``, ``v`` (virtual input), ``drift``
    (Ĵ̇q̇), ``task_jacobian`` (Ĵ), ``tau``.
    """

    def __init__(
        self,
        robot,
        curve,
        spool: SpoolOrientation,
        gains: PathFollowingGains,
        q_ref,
        added_inertia: np.ndarray | None = None,
        pt_frame: ParallelTransportFrame | None = None,
        spool_rotation: str = "free",
    ) -> None:
        if spool_rotation not in ("free", "damped"):
            raise InvalidInputError(
                f"spool_rotation must be 'free' or 'damped', got {spool_rotation!r}"
            )
        if isinstance(q_ref, JointReference):
            self.reference: JointReference | None = q_ref
            q_ref = q_ref(0.0)
        else:
            self.reference = None
        q_ref = np.array(q_ref, dtype=float)
        if q_ref.shape != (robot.dof,) or not np.all(np.isfinite(q_ref)):
            raise InvalidInputError(f"q_ref must be a finite array of shape ({robot.dof},)")
        self.spool_rotation = spool_rotation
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
        self._k0 = gains.nullspace_k0
        self._k1 = gains.nullspace_k1
        n = robot.dof
        self._Jh = np.zeros((m, n))  # Ĵ = L J (3.41)
        self.task_jacobian = self._Jh
        self._qref = q_ref.copy()
        self._dqref_dth = np.zeros(n)
        self._e_loc = np.zeros(3)
        self._E = np.zeros((3, 3))  # E of (3.42)
        self._rhs = np.zeros(m)
        self.v = np.zeros(m)  # virtual input (3.51)
        self.drift = np.zeros(m)  # Ĵ̇q̇
        self._uN = np.zeros(n)
        self._ddq = np.zeros(n)
        self._Mfull = np.zeros((n, n))
        self.tau = np.zeros(n)
        self.eta = np.zeros(2)
        self.xi = np.zeros(4)
        self.omega = np.zeros(3)
        self.e_r = np.zeros(3)
        self.spool_axis = np.zeros(3)
        self.spool_axis_desired = np.zeros(3)
        self.theta_star = 0.0
        self.alpha = 0.0
        self.feasible = True
        self.distance = 0.0
        self._n1_prev = 0.0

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
        self.spool.reset(res.theta_star)
        # η₁ starts exact (3.25); each step adds the trapezoidal increment (see step()).
        self.eta[0] = self.curve.arc_length(res.theta_star)
        s1 = self.curve.derivatives(res.theta_star)[1]
        self._n1_prev = math.sqrt(float(s1 @ s1))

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
            q: measured joint angles [rad], shape (7,).
            dq: measured joint velocities [rad/s], shape (7,).
            tau_ext: estimated external joint torques τ̂_ext [N m], shape (7,).
            eta1_d: desired arc length η₁ᵈ [m].
            eta2_d: desired path speed η₂ᵈ [m/s].
            eta1_dd: desired path acceleration η̈₁ᵈ [m/s²] (feed-forward of 3.57).

        Returns:
            The torque command [N m], shape (7,), a buffer owned by the controller.
        """
        ws = self.ws
        ws.update(q, dq)
        J = ws.J
        Jv = J[:3]
        y = ws.p
        ydot = Jv @ dq
        omega = J[3:] @ dq
        self.omega[:] = omega

        # Orthogonal projection, Newton warm-started from the previous ϑ* (4.23).
        th_prev = self.theta_star
        res = self.projector.project(y, th_prev)
        th = res.theta_star
        self.theta_star = th
        self.feasible = res.feasible
        alpha = res.alpha
        self.alpha = alpha
        beta = 1.0 / (1.0 - alpha) if alpha < 1.0 else 1e6  # Eq. (3.30), guarded

        D = self.curve.derivatives(th)
        s0, s1, s2, s3 = D[0], D[1], D[2], D[3]
        F, dF = self.pt.frame_and_derivative(th)
        e_par, e_perp, e_pit = F[:, 0], F[:, 1], F[:, 2]
        de_par, de_perp, de_pit = dF[:, 0], dF[:, 1], dF[:, 2]

        d = y - s0
        n1sq = float(s1 @ s1)
        n1 = math.sqrt(n1sq)
        ypar = float(e_par @ ydot)
        thdot = beta * ypar / n1  # Eq. (3.31)

        # Coordinates (3.25), (3.32)-(3.36). η₁ by the incremental update (4.27) with the
        # trapezoidal rule instead of the thesis' rectangle rule: second-order accurate, and it
        # reuses ‖σ′‖ already evaluated (the exact arc length costs ~40 µs).
        eta1 = self.eta[0] + 0.5 * (th - th_prev) * (n1 + self._n1_prev)
        self._n1_prev = n1
        eta2 = beta * ypar
        xi1 = float(e_perp @ d)
        xi3 = float(e_pit @ d)
        xi2 = float(e_perp @ ydot)
        xi4 = float(e_pit @ ydot)
        self.eta[0] = eta1
        self.eta[1] = eta2
        xi = self.xi
        xi[0] = xi1
        xi[1] = xi2
        xi[2] = xi3
        xi[3] = xi4
        self.distance = math.sqrt(float(d @ d))

        # L̇ [ẏ; ω] (docs/path_following.md): β̇ = β² α̇ with α̇ from σ‴.
        ddot = ydot - s1 * thdot
        alpha_dot = (
            float(ddot @ s2) + float(d @ s3) * thdot - 2.0 * alpha * float(s1 @ s2) * thdot
        ) / n1sq
        beta_dot = beta * beta * alpha_dot
        drift_eta = beta_dot * ypar + beta * thdot * float(de_par @ ydot)
        drift_xi1 = thdot * float(de_perp @ ydot)
        drift_xi3 = thdot * float(de_pit @ ydot)

        # Ĵ = L J (3.41)-(3.42).
        E = self._E
        E[0] = e_par
        E[0] *= beta
        E[1] = e_perp
        E[2] = e_pit
        Jh = self._Jh
        np.dot(E, Jv, out=Jh[:3])
        Rt = ws.R
        if self.m == 5:
            # Rotation about the spool axis left free: the rotational rows are the x and y
            # components of ω in the TCP frame, (Rᵀ J_ω)[0:2]; d/dt(Rᵀω) = Rᵀω̇ exactly, so
            # their drift is (Rᵀ J̇_ω q̇)[0:2] (docs/path_following.md).
            np.dot(Rt[:, :2].T, J[3:], out=Jh[3:])
        else:
            Jh[3:] = J[3:]

        # Spool axis and its error (4.20); B is the third column of R_base_tcp.
        B = ws.R[:, 2]
        B_d = self.spool.step(th)
        self.spool_axis[:] = B
        self.spool_axis_desired[:] = B_d
        self.e_r[:] = spool_axis_error(B, B_d)

        # Virtual inputs (3.57), (3.59).
        a0e, a1e = self._a_eta
        a0x, a1x = self._a_xi
        a0r, a1r = self._a_r
        v = self.v
        v[0] = eta1_dd - a1e * (eta2 - eta2_d) - a0e * (eta1 - eta1_d)
        v[1] = -a1x * xi2 - a0x * xi1
        v[2] = -a1x * xi4 - a0x * xi3
        e_loc = self._e_loc
        np.multiply(self.e_r, -a0r, out=e_loc)
        e_loc -= a1r * omega
        if self.m == 5:
            np.dot(Rt[:, :2].T, e_loc, out=v[3:])
        else:
            v[3:] = e_loc

        # Drift Ĵ̇q̇ = L̇[ẏ; ω] + L J̇q̇.
        dJdq = ws.dJdq
        drift = self.drift
        drift[0] = drift_eta + beta * float(e_par @ dJdq[:3])
        drift[1] = drift_xi1 + float(e_perp @ dJdq[:3])
        drift[2] = drift_xi3 + float(e_pit @ dJdq[:3])
        if self.m == 5:
            np.dot(Rt[:, :2].T, dJdq[3:], out=drift[3:])
        else:
            drift[3:] = dJdq[3:]
        rhs = self._rhs
        np.subtract(v, drift, out=rhs)

        # Null-space acceleration u_N = −K₁q̇ − K₀(q − q_ref) (3.53, at acceleration level).
        # With a planned reference q_ref(ϑ*) the damping acts on q̇ − (dq_ref/dϑ) ϑ̇*.
        uN = self._uN
        qref = self._qref
        if self.reference is not None:
            self.reference.evaluate(th, qref, self._dqref_dth)
            self._dqref_dth *= thdot
        np.subtract(q, qref, out=uN)
        uN *= -self._k0
        uN -= self._k1 * (dq - self._dqref_dth)
        rhs -= Jh @ uN

        # q̈_c = u_N + Ĵᵀ (Ĵ Ĵᵀ)⁻¹ (v − Ĵ̇q̇ − Ĵ u_N): one m×m solve, no pseudo-inverse (3.52).
        lam = np.linalg.solve(Jh @ Jh.T, rhs)
        ddq = self._ddq
        np.dot(Jh.T, lam, out=ddq)
        ddq += uN

        # τ = (M + B̃) q̈_c + n − τ̂_ext (3.49, 2.61).
        tau = self.tau
        np.dot(ws.M, ddq, out=tau)
        tau += self.added_inertia * ddq
        tau += ws.nle
        tau -= tau_ext
        return tau
