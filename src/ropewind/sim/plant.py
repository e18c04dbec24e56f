"""Simulated robots: the rigid-body plant (Eq. 3.1) and the flexible-joint plant (Eq. 2.56).

Both advance the state by one control period with the torque command and the external torque
held constant over the period (zero-order hold, as a 1 kHz torque interface does). The rigid
plant integrates with classical RK4 at the control period; its forward dynamics is the
articulated-body algorithm, compiled together with the RK4 stages for a serial chain of revolute
joints (every model of ``ropewind.robot``; equal to Pinocchio's ABA to rounding, tested), else
Pinocchio's ``aba``. The flexible plant, whose joint stiffness makes it stiff, integrates the
fast spring-motor-link dynamics with RK4 on ``substeps`` sub-steps and the slow rigid-body terms
M(q), n(q, q̇) twice per period (multirate, one compiled call: :class:`FlexiblePlant`); its
Python RK4 with Pinocchio's ABA at every stage stays as the reference (``integrator="rk4"``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.layout import Dim, Layout, field_view
from ropewind.robot.chain import aba, cho_inverse, cholesky, crba, rk4_aba, serial_chain
from ropewind.robot.flexible import FLEX_STATE, FlexibleJointModel

__all__ = [
    "RigidPlant",
    "FlexiblePlant",
    "RK4_ABA",
    "FLEX_CONSTANTS",
    "FLEX_BUFFERS",
    "flexible_period",
]

_n = Dim("n")  # joints

#: The buffers of the compiled RK4 of the articulated-body algorithm
#: (``robot.chain.rk4_aba``) for n joints: the held input u = τ + τ_ext [N m], the last q̈
#: [rad/s²], ABA's per-link work (4, n, 6, 6) and scratch (3, 6, 6), the RK4 stages (10, n).
RK4_ABA = Layout(
    "rk4 aba buffers", dims=(_n,), u=(_n,), ddq=(_n,), work=(4, _n, 6, 6), aba=(3, 6, 6),
    stages=(10, _n),
)  # fmt: skip


class RigidPlant:
    """M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + τ_ext (Eq. 3.1), forward dynamics from Pinocchio.

    Args:
        robot: the plant's robot model (may differ from the controller's: model mismatch).
        dt: control period [s].
        substeps: RK4 sub-steps per period.
    """

    def __init__(self, robot, dt: float, substeps: int = 1) -> None:
        self.robot = robot
        self.dt = float(dt)
        self.substeps = int(substeps)
        model, data = robot.pin_model, robot.pin_model.createData()
        aba = pin.aba
        self._fd = lambda q, dq, u: aba(model, data, q, dq, u)  # hot path: no validation
        # A serial chain of revolute-z joints (every SRS model): RK4 and ABA in one compiled call
        # (Pinocchio's ABA is exact and fast, but each call from Python costs ~2 µs).
        self._chain = serial_chain(model)
        n = robot.dof
        self.q = np.zeros(n)
        self.dq = np.zeros(n)
        self._rk4 = RK4_ABA.views(RK4_ABA.zeros(n=n), n=n)
        self.ddq = self._rk4.ddq
        self._u = self._rk4.u
        self._stages = tuple(np.zeros(n) for _ in range(6))  # of the Pinocchio fallback

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """Set the state: joint angles [rad] and velocities [rad/s], shape (7,)."""
        self.q[:] = q
        self.dq[:] = 0.0 if dq is None else dq

    def step(self, tau: np.ndarray, tau_ext: np.ndarray) -> None:
        """Advance by one control period with τ [N m] and τ_ext [N m] held constant."""
        u = self._u
        np.add(tau, tau_ext, out=u)
        h = self.dt / self.substeps
        if self._chain is not None:
            E, p, inertia, arm, a0 = self._chain
            b = self._rk4
            rk4_aba(self.q, self.dq, u, h, self.substeps, E, p, inertia, arm, a0, b.ddq,
                     b.work, b.aba, b.stages)  # fmt: skip
            return
        fd = self._fd
        q, dq = self.q, self.dq
        q2, v2, q3, v3, q4, v4 = self._stages
        for _ in range(self.substeps):  # classical RK4; the glue is compiled (_rk4_*)
            k1 = fd(q, dq, u)
            _rk4_stage(q, dq, dq, k1, 0.5 * h, q2, v2)
            k2 = fd(q2, v2, u)
            _rk4_stage(q, dq, v2, k2, 0.5 * h, q3, v3)
            k3 = fd(q3, v3, u)
            _rk4_stage(q, dq, v3, k3, h, q4, v4)
            k4 = fd(q4, v4, u)
            _rk4_final(q, dq, v2, v3, v4, k1, k2, k3, k4, h)
        self.ddq[:] = k4


@njit(cache=True, nogil=True)
def _rk4_stage(q, dq, kq, kv, c, out_q, out_v):  # pragma: no cover - compiled
    """out = (q + c kq, dq + c kv)."""
    for i in range(q.shape[0]):
        out_q[i] = q[i] + c * kq[i]
        out_v[i] = dq[i] + c * kv[i]


@njit(cache=True, nogil=True)
def _rk4_final(q, dq, v2, v3, v4, k1, k2, k3, k4, h):  # pragma: no cover - compiled
    """The RK4 update of (q, dq) in place; the velocity stages are the position slopes."""
    w = h / 6.0
    for i in range(q.shape[0]):
        q[i] += w * (dq[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        dq[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


#: The constants of the compiled flexible plant: the chain (``robot.chain.serial_chain``: joint
#: rotations E, offsets p, spatial inertias, armature, base acceleration a0) and the diagonal
#: joint parameters (``robot.flexible.FlexibleJointParams``): K [N m/rad], B⁻¹ [1/(kg m²)],
#: K_τ [-], ε D_τ [s].
FLEX_CONSTANTS = Layout(
    "flexible plant constants", dims=(_n,), E=(_n, 3, 3), p=(_n, 3), inertia=(_n, 6, 6),
    armature=(_n,), a0=(6,), K=(_n,), Binv=(_n,), Kt=(_n,), D=(_n,),
)  # fmt: skip

#: The buffers of the compiled flexible plant: ABA's and CRBA's work (4, n, 6, 6) and scratch
#: (3, 6, 6); M(q) of this and of the previous segment, the Cholesky factor of the frozen M,
#: its inverse and the inverse's scratch (n, n) [kg m², 1/(kg m²)]; the Coriolis, centrifugal
#: and gravity torque n(q, q̇) of this and the previous segment and its change per segment
#: [N m]; the link-side net torque [N m] and free acceleration [rad/s²] (n,); whether the
#: previous segment's values are there (1,); the RK4 stages of the state (5, 4 n).
FLEX_BUFFERS = Layout(
    "flexible plant buffers", dims=(_n,), work=(4, _n, 6, 6), aba=(3, 6, 6), M=(_n, _n),
    M_prev=(_n, _n), L=(_n, _n), Minv=(_n, _n), Y=(_n, _n), nle=(_n,), nle_prev=(_n,),
    dnle=(_n,), r=(_n,), acc=(_n,), has_prev=(1,), stages=(5, _n * 4),
)  # fmt: skip
_FC = FLEX_CONSTANTS.spec
_FB = FLEX_BUFFERS.spec

INTEGRATORS = ("multirate", "rk4")


class FlexiblePlant:
    """Flexible-joint robot (Eq. 2.56) with the inner joint-torque loop (Eq. 2.58).

    The state is (q, q̇, ϑ, ϑ̇) (link and motor angles); the joint torque τ = K(ϑ − q). The
    model and its parameters come from :mod:`ropewind.robot.flexible`.

    Integrators (``integrator``):

    - ``"multirate"`` (default; a serial chain of revolute joints, else ``"rk4"``): one
      compiled call per period. The joint springs make the system stiff (link-side modes up
      to ~9.2e3 rad/s at ζ ≈ 0.03 for the LWR's defaults: the light wrist links on K), but
      only the spring–motor–link coupling is fast; the rigid-body terms M(q) and
      n(q, q̇) = C q̇ + g change with the slow motion. So M (compiled CRBA) and n (compiled
      ABA at zero torque, n = −M q̈₀) are evaluated ``evaluations`` times per period, at the
      start of equal segments; over a segment n is extrapolated linearly from this and the
      previous segment's value and M is frozen at its extrapolated midpoint value
      1.5 M_k − 0.5 M_{k−1} (both second order in the segment, as an Adams–Bashforth
      step), factored once (Cholesky). The full 28-state model with these terms,
      M q̈ = τ + τ_ext − n, B ϑ̈ + τ = τ_m (Eq. 2.56, 2.58), is then integrated by classical
      RK4 on ``substeps`` sub-steps, each stage a product with the segment's M⁻¹ (from the
      Cholesky factor) instead of an ABA. Why not the alternatives: the thesis' reduced
      model (Eq. 2.60, the torque loop as a boundary layer) drops the fast dynamics this
      plant is there to simulate (its error is O(K^-1/2), tests/robot/test_robot_flexible.py);
      an implicit integrator of the whole system needs the Jacobian of M(q)⁻¹ every period;
      the exact exponential of the linear subsystem costs a 28 × 28 matrix exponential per
      period.
      Accuracy against ``"rk4"`` at the same sub-step: tests/sim/test_plant.py and
      ``benchmarks/bench_flexible.py`` (docs/simulation.md).
    - ``"rk4"``: the reference, classical RK4 of the full model on ``substeps`` sub-steps
      per period in Python, Pinocchio's ABA at every stage (a step costs 75–160× the
      multirate's, benchmarks/bench_flexible.py).

    Args:
        robot: the plant's robot model.
        dt: control period [s].
        substeps: RK4 sub-steps per period (the joint stiffness makes the system stiff:
            20 at 1 ms, i.e. 50 µs, resolves the fastest mode with ω h ≈ 0.46).
        params: flexible-joint parameters (default: those of :mod:`ropewind.robot.flexible`).
        integrator: ``"multirate"`` or ``"rk4"`` (above).
        evaluations: ``"multirate"``: evaluations of M(q) and n(q, q̇) per period, in equal
            segments (a divisor of ``substeps``); the splitting error falls with its square.
            2 (every 0.5 ms): the joint angles of the default run within 1.5e-7 rad of RK4 at
            25 µs (the reference itself: 9.3e-8 rad; docs/simulation.md).

    Raises:
        InvalidInputError: an unknown integrator, substeps < 1, or evaluations not a divisor
            of substeps.
    """

    def __init__(
        self,
        robot,
        dt: float,
        substeps: int = 20,
        params=None,
        integrator: str = "multirate",
        evaluations: int = 2,
    ) -> None:
        if integrator not in INTEGRATORS:
            raise InvalidInputError(
                f"FlexiblePlant integrator must be one of {INTEGRATORS}, got {integrator!r}"
            )
        if int(substeps) < 1:
            raise InvalidInputError(f"FlexiblePlant substeps must be >= 1, got {substeps}")
        if int(evaluations) < 1 or int(substeps) % int(evaluations):
            raise InvalidInputError(
                f"FlexiblePlant evaluations must be >= 1 and divide substeps ({substeps}), "
                f"got {evaluations}"
            )
        self.evaluations = int(evaluations)
        self.robot = robot
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.model = FlexibleJointModel(robot, params)
        n = robot.dof
        self.x = FLEX_STATE.zeros(n=n)  # (q, q̇, ϑ, ϑ̇)
        self.n = n
        self._xv = FLEX_STATE.views(self.x, n=n)
        chain = serial_chain(robot.pin_model) if integrator == "multirate" else None
        self.integrator = "multirate" if chain is not None else "rk4"
        self._const = FLEX_CONSTANTS.zeros(n=n)
        self._buf = FLEX_BUFFERS.zeros(n=n)
        if chain is not None:
            c = FLEX_CONSTANTS.views(self._const, n=n)
            for name, src in zip(("E", "p", "inertia", "armature", "a0"), chain, strict=True):
                getattr(c, name)[...] = src
            pr = self.model.params
            c.K[:] = pr.stiffness
            c.Binv[:] = 1.0 / pr.motor_inertia
            c.Kt[:] = pr.torque_gain
            c.D[:] = pr.torque_damping
        self._has_prev = FLEX_BUFFERS.views(self._buf, n=n).has_prev

    @property
    def q(self) -> np.ndarray:
        return self._xv.q

    @property
    def dq(self) -> np.ndarray:
        return self._xv.dq

    @property
    def joint_torque(self) -> np.ndarray:
        """Measured joint torque τ = K(ϑ − q) [N m], shape (7,)."""
        return self.model.joint_torque(self.x)

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """Start in static equilibrium: motor angles such that K(ϑ − q) = g(q)."""
        self.x[:] = self.model.equilibrium_state(q)
        if dq is not None:
            self._xv.dq[:] = dq
            self._xv.dtheta[:] = dq
        self._has_prev[0] = 0.0  # no previous period to extrapolate from

    def step(self, tau_d: np.ndarray, tau_ext: np.ndarray) -> None:
        """Advance by one control period; τ_d [N m] is the desired joint torque of the loop."""
        if self.integrator == "multirate":
            flexible_period(
                self.x, tau_d, tau_ext, self.dt, self.substeps, self.evaluations, self._const,
                self._buf,
            )  # fmt: skip
            return
        h = self.dt / self.substeps
        f = self.model.derivative
        x = self.x
        for _ in range(self.substeps):
            k1 = f(x, tau_d, tau_ext)
            k2 = f(x + 0.5 * h * k1, tau_d, tau_ext)
            k3 = f(x + 0.5 * h * k2, tau_d, tau_ext)
            k4 = f(x + h * k3, tau_d, tau_ext)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.x[:] = x


@njit(cache=True, nogil=True)
def _flexible_rhs(
    x, s, tau_d, tau_ext, K, Binv, Kt, D, Minv, nle, dnle, r, out, ddq
):  # pragma: no cover
    """out = dx/dt of Eq. (2.56) with the torque loop (2.58) at the segment's fraction s, with
    M(q) by its frozen inverse Minv and n(q, q̇) ≈ nle + s dnle (:class:`FlexiblePlant`);
    ddq: the view out[n:2n]. r: (n,) scratch."""
    n = tau_d.shape[0]
    for j in range(n):
        q, dq, th, dth = x[j], x[n + j], x[2 * n + j], x[3 * n + j]
        tau = K[j] * (th - q)  # Eq. (2.56a), the joint torque
        dtau = K[j] * (dth - dq)
        tau_m = tau_d[j] - Kt[j] * (tau - tau_d[j]) - D[j] * dtau  # Eq. (2.58)
        out[j] = dq
        out[2 * n + j] = dth
        out[3 * n + j] = Binv[j] * (tau_m - tau)  # Eq. (2.56b)
        r[j] = tau + tau_ext[j] - (nle[j] + s * dnle[j])  # M q̈ = τ + τ_ext − n (2.56a)
    for i in range(n):  # q̈ = M⁻¹ r
        a = 0.0
        for k in range(n):
            a += Minv[i, k] * r[k]
        ddq[i] = a


@njit(cache=True, nogil=True)
def flexible_period(x, tau_d, tau_ext, dt, substeps, evaluations, const, buf):  # pragma: no cover
    """One control period dt [s] of the flexible plant, in place on x = (q, q̇, ϑ, ϑ̇) (4 n,),
    τ_d and τ_ext [N m] held: ``evaluations`` equal segments, each with M(q) and n(q, q̇) once
    and RK4 on substeps / evaluations sub-steps (the method: :class:`FlexiblePlant`).
    const, buf: :data:`FLEX_CONSTANTS`, :data:`FLEX_BUFFERS`."""
    for _ in range(evaluations):
        _flexible_segment(x, tau_d, tau_ext, dt / evaluations, substeps // evaluations, const,
                          buf)  # fmt: skip


@njit(cache=True, nogil=True)
def _flexible_segment(x, tau_d, tau_ext, dt, substeps, const, buf):  # pragma: no cover
    """A segment dt [s] of :func:`flexible_period`: M(q) and n(q, q̇) once (n extrapolated,
    M frozen at its extrapolated midpoint, from the previous segment's), RK4 on ``substeps``
    sub-steps."""
    n = tau_d.shape[0]
    nk = (n,)
    E = field_view(const, _FC.E, nk)
    p = field_view(const, _FC.p, nk)
    inertia = field_view(const, _FC.inertia, nk)
    arm = field_view(const, _FC.armature, nk)
    a0 = field_view(const, _FC.a0, nk)
    K = field_view(const, _FC.K, nk)
    Binv = field_view(const, _FC.Binv, nk)
    Kt = field_view(const, _FC.Kt, nk)
    D = field_view(const, _FC.D, nk)
    work = field_view(buf, _FB.work, nk)
    scr = field_view(buf, _FB.aba, nk)
    M = field_view(buf, _FB.M, nk)
    M_prev = field_view(buf, _FB.M_prev, nk)
    L = field_view(buf, _FB.L, nk)
    Minv = field_view(buf, _FB.Minv, nk)
    nle = field_view(buf, _FB.nle, nk)
    nle_prev = field_view(buf, _FB.nle_prev, nk)
    dnle = field_view(buf, _FB.dnle, nk)
    r = field_view(buf, _FB.r, nk)
    acc = field_view(buf, _FB.acc, nk)
    has_prev = field_view(buf, _FB.has_prev, nk)
    st = field_view(buf, _FB.stages, nk)
    q = x[0:n]
    dq = x[n : 2 * n]
    crba(q, E, p, inertia, arm, M, work, scr)  # M(q), Eq. (2.46)
    for j in range(n):
        r[j] = 0.0
    aba(q, dq, r, E, p, inertia, arm, a0, acc, work, scr)  # q̈₀ = −M⁻¹ n
    for i in range(n):
        s = 0.0
        for k in range(n):
            s -= M[i, k] * acc[k]
        nle[i] = s
    factored = False
    if has_prev[0] > 0.0:
        for i in range(n):  # M at the segment's midpoint, extrapolated; n's change per segment
            dnle[i] = nle[i] - nle_prev[i]
            for k in range(n):
                M_prev[i, k] = 1.5 * M[i, k] - 0.5 * M_prev[i, k]
        factored = cholesky(M_prev, L)
    else:
        for i in range(n):
            dnle[i] = 0.0
    if not factored:
        cholesky(M, L)  # M(q) is positive definite (docs/robot.md)
    cho_inverse(L, Minv, field_view(buf, _FB.Y, nk))
    for i in range(n):
        nle_prev[i] = nle[i]
        for k in range(n):
            M_prev[i, k] = M[i, k]
    has_prev[0] = 1.0
    h = dt / substeps
    m = 4 * n
    k1, k2, k3, k4, xs = st[0], st[1], st[2], st[3], st[4]
    a1, a2, a3, a4 = k1[n : 2 * n], k2[n : 2 * n], k3[n : 2 * n], k4[n : 2 * n]  # the q̈ slots
    for k in range(substeps):  # classical RK4; s is the fraction of the segment
        s0 = k / substeps
        sm = (k + 0.5) / substeps
        _flexible_rhs(x, s0, tau_d, tau_ext, K, Binv, Kt, D, Minv, nle, dnle, r, k1, a1)
        for i in range(m):
            xs[i] = x[i] + 0.5 * h * k1[i]
        _flexible_rhs(xs, sm, tau_d, tau_ext, K, Binv, Kt, D, Minv, nle, dnle, r, k2, a2)
        for i in range(m):
            xs[i] = x[i] + 0.5 * h * k2[i]
        _flexible_rhs(xs, sm, tau_d, tau_ext, K, Binv, Kt, D, Minv, nle, dnle, r, k3, a3)
        for i in range(m):
            xs[i] = x[i] + h * k3[i]
        _flexible_rhs(xs, (k + 1) / substeps, tau_d, tau_ext, K, Binv, Kt, D, Minv, nle, dnle,
                      r, k4, a4)  # fmt: skip
        w = h / 6.0
        for i in range(m):
            x[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
