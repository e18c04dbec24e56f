"""Flexible-joint model of thesis §2.5: Eq. (2.56) with the inner torque loop (2.58), and the
reduced (singularly perturbed) model (2.60)-(2.61).

Joint model (Spong's reduced model, Eq. (2.56))::

    M(q) q'' + C(q, q') q' + g(q) = tau + tau_ext,      tau = K (theta - q)
    B theta'' + K (theta - q) = tau_m

Inner torque loop, Eq. (2.58), with the singular-perturbation parameter absorbed into the
damping gain (``torque_damping`` = eps D_tau [s])::

    tau_m = tau_d - K_tau (tau - tau_d) - torque_damping * tau'

Reduced model, Eq. (2.60): [M(q) + (I + K_tau)^-1 B] q'' + C q' + g = tau_d (+ tau_ext).

Parameter values (ASSUMED, see docs/robot.md): a search of the available sources (DLR LWR III /
KUKA LWR papers of Albu-Schaeffer, Ott, Hirzinger; Ott, "Cartesian Impedance Control of
Redundant and Flexible-Joint Robots", Springer 2008, cited by the thesis as [5]) did not yield
numeric joint stiffness / motor inertia tables that could be verified here. The defaults are
therefore order-of-magnitude values for harmonic-drive light-weight joints, NOT identified
parameters of the LWR IV+: K = 15000 N m/rad (joints 1-4), 10000 N m/rad (5-7); reflected motor
inertia B = J_m N^2 with J_m ~ 2-3e-5 kg m^2 and N = 100-160, i.e. 0.5 kg m^2 (1-4),
0.2 kg m^2 (5-7); K_tau = 2. Pass your own values to :class:`FlexibleJointParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ropewind.config import read_only
from ropewind.exceptions import InvalidInputError
from ropewind.layout import Dim, Layout
from ropewind.robot.model import RobotModel
from ropewind.robot.validation import check_vec as _check_vec

__all__ = ["FlexibleJointParams", "FlexibleJointModel", "reduced_inertia", "FLEX_STATE"]

_n = Dim("n")  # joints
#: The state x = (q, q̇, ϑ, ϑ̇) of Eq. (2.56) [rad, rad/s, rad, rad/s], each (n,); ϑ are the
#: motor angles referred to the link side.
FLEX_STATE = Layout(
    "flexible-joint state", dims=(_n,), q=(_n,), dq=(_n,), theta=(_n,), dtheta=(_n,)
)
_X = FLEX_STATE.slices(n=7)  # the LWR's seven joints (this model's arrays are (7,))
_Q, _DQ, _TH, _DTH = _X["q"], _X["dq"], _X["theta"], _X["dtheta"]
_X_SIZE = FLEX_STATE.size(n=7)

_DEFAULT_K = (15000.0, 15000.0, 15000.0, 15000.0, 10000.0, 10000.0, 10000.0)
_DEFAULT_B = (0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2)


def _ro_pos(x: object, name: str, unit: str, allow_zero: bool = False) -> np.ndarray:
    """A read-only copy of the 7-vector ``x``, all entries > 0 (>= 0 with ``allow_zero``)."""
    a = read_only(_check_vec(x, 7, name, unit))
    if (a < 0).any() or (not allow_zero and (a == 0).any()):
        raise InvalidInputError(f"{name} must be {'>= 0' if allow_zero else '> 0'} [{unit}]")
    return a


@dataclass(frozen=True)
class FlexibleJointParams:
    """Diagonal parameters of Eq. (2.56)-(2.58); all arrays shape (7,).

    Attributes:
        stiffness: joint stiffness K [N m/rad] (assumed values, module docstring).
        motor_inertia: reflected motor inertia B [kg m^2] (assumed values).
        torque_gain: K_tau of Eq. (2.58) [-].
        torque_damping: eps D_tau of Eq. (2.58) [s]; None: chosen for a damping ratio of
            ``damping_ratio`` of the fast torque dynamics at fixed link,
            tau'' + (K/B) eps D_tau tau' + (K/B)(1 + K_tau) tau = ...
        damping_ratio: used when ``torque_damping`` is None [-].
    """

    stiffness: np.ndarray = field(default_factory=lambda: np.array(_DEFAULT_K))
    motor_inertia: np.ndarray = field(default_factory=lambda: np.array(_DEFAULT_B))
    torque_gain: np.ndarray = field(default_factory=lambda: np.full(7, 2.0))
    torque_damping: np.ndarray | None = None
    damping_ratio: float = 0.7

    def __post_init__(self) -> None:
        K = _ro_pos(self.stiffness, "stiffness", "N m/rad")
        B = _ro_pos(self.motor_inertia, "motor_inertia", "kg m^2")
        Kt = _ro_pos(self.torque_gain, "torque_gain", "-", allow_zero=True)
        zeta = float(self.damping_ratio)
        if not math.isfinite(zeta) or zeta < 0:
            raise InvalidInputError(f"damping_ratio must be finite and >= 0, got {zeta}")
        if self.torque_damping is None:
            D = 2.0 * zeta * np.sqrt(B * (1.0 + Kt) / K)
            D.setflags(write=False)
        else:
            D = _ro_pos(self.torque_damping, "torque_damping", "s", allow_zero=True)
        for name, val in (("stiffness", K), ("motor_inertia", B), ("torque_gain", Kt)):
            object.__setattr__(self, name, val)
        object.__setattr__(self, "torque_damping", D)
        object.__setattr__(self, "damping_ratio", zeta)

    def scaled_stiffness(self, factor: float) -> FlexibleJointParams:
        """Same parameters with K multiplied by ``factor`` (eps^-2 of Eq. (2.57))."""
        return FlexibleJointParams(
            stiffness=self.stiffness * factor,
            motor_inertia=self.motor_inertia,
            torque_gain=self.torque_gain,
            damping_ratio=self.damping_ratio,
        )


def reduced_inertia(params: FlexibleJointParams) -> np.ndarray:
    """Diagonal of (I + K_tau)^-1 B of Eq. (2.60) [kg m^2], shape (7,)."""
    b = params.motor_inertia / (1.0 + params.torque_gain)
    b.setflags(write=False)
    return b


class FlexibleJointModel:
    """State derivative of the flexible-joint arm with inner torque loop, for simulators.

    State x = (q, dq, theta, dtheta) (:data:`FLEX_STATE`), shape (28,) [rad, rad/s, rad,
    rad/s] (theta: motor positions referred to the link side). Stiff: use small (sub-)steps,
    e.g. dt <= 1e-4 s with RK4 for the default parameters (fast-mode frequency
    sqrt(K (1 + K_tau) / B)).

    Args:
        robot: the rigid-body model (M, C, g, payload).
        params: flexible-joint parameters.
    """

    def __init__(self, robot: RobotModel, params: FlexibleJointParams | None = None) -> None:
        self.robot = robot
        self.params = FlexibleJointParams() if params is None else params
        self._model = robot.pin_model
        self._data = self._model.createData()
        self._K = np.array(self.params.stiffness)
        self._Binv = 1.0 / np.array(self.params.motor_inertia)
        self._Kt = np.array(self.params.torque_gain)
        self._D = np.array(self.params.torque_damping)

    def joint_torque(self, x: np.ndarray) -> np.ndarray:
        """tau = K (theta - q) of Eq. (2.56a) [N m], shape (7,)."""
        return self._K * (x[_TH] - x[_Q])

    def equilibrium_state(self, q: np.ndarray) -> np.ndarray:
        """Static state at q: dq = 0, theta = q + K^-1 g(q) (spring holds gravity), shape (28,)."""
        q = _check_vec(q, 7, "q", "rad")
        x = np.zeros(_X_SIZE)
        x[_Q] = q
        x[_TH] = q + self.robot.gravity(q) / self._K
        return x

    def derivative(
        self, x: np.ndarray, tau_d: np.ndarray, tau_ext: np.ndarray | None = None
    ) -> np.ndarray:
        """dx/dt of Eq. (2.56) with the torque controller (2.58).

        Args:
            x: state (q, dq, theta, dtheta), shape (28,) (not validated: hot path).
            tau_d: desired joint torque of the outer loop [N m], shape (7,).
            tau_ext: external joint torques [N m], shape (7,), or None.

        Returns:
            dx/dt, shape (28,) (a new array).
        """
        q, dq, th, dth = x[_Q], x[_DQ], x[_TH], x[_DTH]
        K = self._K
        tau = K * (th - q)  # Eq. (2.56a), joint torque
        dtau = K * (dth - dq)
        tau_m = tau_d - self._Kt * (tau - tau_d) - self._D * dtau  # Eq. (2.58)
        tau_link = tau if tau_ext is None else tau + tau_ext
        dx = np.empty(_X_SIZE)
        dx[_Q] = dq
        dx[_DQ] = pin.aba(self._model, self._data, q, dq, tau_link)  # Eq. (2.56a)
        dx[_TH] = dth
        dx[_DTH] = self._Binv * (tau_m - tau)  # Eq. (2.56b)
        return dx

    def reduced_derivative(
        self, q: np.ndarray, dq: np.ndarray, tau_d: np.ndarray, tau_ext: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint accelerations of the reduced model Eq. (2.60) (eps -> 0) [rad/s^2], shape (7,).

        [M(q) + (I + K_tau)^-1 B] ddq + C dq + g = tau_d (+ tau_ext).
        """
        M = pin.crba(self._model, self._data, q)
        M[np.diag_indices(7)] += reduced_inertia(self.params)
        rhs = tau_d - pin.nonLinearEffects(self._model, self._data, q, dq)
        if tau_ext is not None:
            rhs = rhs + tau_ext
        return np.linalg.solve(M, rhs)
