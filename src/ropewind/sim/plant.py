"""Simulated robots: the rigid-body plant (Eq. 3.1) and the flexible-joint plant (Eq. 2.56).

Both advance the state by one control period with the torque command and the external torque
held constant over the period (zero-order hold, as a 1 kHz torque interface does). The rigid
plant integrates with classical RK4 at the control period; its forward dynamics is the
articulated-body algorithm, compiled together with the RK4 stages for a serial chain of revolute
joints (every model of ``ropewind.robot``; equal to Pinocchio's ABA to rounding, tested), else
Pinocchio's ``aba``. The flexible plant, whose joint stiffness makes it stiff, integrates with
RK4 on ``substeps`` sub-steps.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from ropewind.layout import Dim, Layout
from ropewind.robot.chain import rk4_aba, serial_chain
from ropewind.robot.flexible import FLEX_STATE, FlexibleJointModel

__all__ = ["RigidPlant", "FlexiblePlant", "RK4_ABA"]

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


class FlexiblePlant:
    """Flexible-joint robot (Eq. 2.56) with the inner joint-torque loop (Eq. 2.58).

    The state is (q, q̇, ϑ, ϑ̇) (link and motor angles); the joint torque τ = K(ϑ − q). The
    model and its parameters come from :mod:`ropewind.robot.flexible`.

    Args:
        robot: the plant's robot model.
        dt: control period [s].
        substeps: RK4 sub-steps per period (the joint stiffness makes the system stiff).
        params: flexible-joint parameters (default: those of :mod:`ropewind.robot.flexible`).
    """

    def __init__(self, robot, dt: float, substeps: int = 20, params=None) -> None:

        self.robot = robot
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.model = FlexibleJointModel(robot, params)
        n = robot.dof
        self.x = FLEX_STATE.zeros(n=n)  # (q, q̇, ϑ, ϑ̇)
        self.n = n
        self._xv = FLEX_STATE.views(self.x, n=n)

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

    def step(self, tau_d: np.ndarray, tau_ext: np.ndarray) -> None:
        """Advance by one control period; τ_d [N m] is the desired joint torque of the loop."""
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
