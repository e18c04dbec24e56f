"""Rope tension and the spool motor (thesis §4.3, Eq. 4.1, Tables A.3 and A.4).

The rope is kept taut by a direct-drive Maxon EC 90 flat motor that drives the spool. Its
manufacturer's current (= torque) controller receives the desired torque

    τ_mᵈ = r_a F_rᵈ                                                     (4.1)

with the average spool radius r_a and the desired rope tension F_rᵈ (thesis: 6 N). Thesis
assumptions, kept here: the rope is rigid (no rope dynamics), the rope layers do not change
r_a noticeably, and the stretched rope is orthogonal to the spool axis.

Motor model: the PI current loop (Table A.4) is modelled as a first-order lag with the time
constant :data:`DEFAULT_TIME_CONSTANT_S` after a saturation of the command at ±0.56 N·m.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.validation import finite_float

__all__ = [
    "EC90_TORQUE_LIMIT_NM",
    "EC90_TORQUE_CONSTANT_NM_PER_A",
    "EC90_NOMINAL_CURRENT_A",
    "DEFAULT_TIME_CONSTANT_S",
    "desired_motor_torque",
    "tension_from_motor_torque",
    "max_tension_N",
    "rope_force_on_tcp",
    "SpoolMotor",
    "motor_step",
    "motor_step_kernel",
    "tension_from_motor_torque_kernel",
]

EC90_TORQUE_LIMIT_NM = 0.56
"""Nominal (max. continuous) torque of the EC 90 flat [N·m], thesis §4.3 and Table A.3."""
TENSION_DEFAULT_N = 6.0
"""Desired rope tension of the thesis (§4.3) [N]: the scenario's and the rope checks' default."""
EC90_TORQUE_CONSTANT_NM_PER_A = 0.109
"""Torque constant of the EC 90 flat [N·m/A], thesis Table A.3."""
EC90_NOMINAL_CURRENT_A = 4.76
"""Nominal (max. continuous) current of the EC 90 flat [A], thesis Table A.3."""

DEFAULT_TIME_CONSTANT_S = 1e-3
"""Time constant of the closed current (torque) loop [s] -- an ASSUMPTION, not in the thesis.

The thesis gives only the PI gains of the manufacturer's current loop (Table A.4: P = 9.271 V/A,
feedforward 0.537 V/A). For a winding of resistance R and inductance L (EC 90 flat windings:
R and L/R both of order 1 Ω and < 1 ms; not in the thesis), the proportional part alone closes
the loop at τ ≈ L / (R + K_P) ≈ 0.1 ms or faster. The torque command, however, reaches the
drive once per 1 ms control cycle (T_s = 1 ms, §4.8) over EtherCAT, so the effective lag seen by
the robot controller is dominated by the sample-and-hold delay of one cycle. A first-order lag
of 1 ms (≈ 160 Hz bandwidth) captures both, and is conservative (slower than the current loop)."""


def _positive(value: Any, name: str, unit: str) -> float:
    out = finite_float(value, name, unit)
    if out <= 0.0:
        raise InvalidInputError(f"{name} must be > 0 [{unit}], got {value!r}")
    return out


def desired_motor_torque(tension_N: float, spool_radius_m: float) -> float:
    """Motor torque that holds the rope at the desired tension.

    Implements thesis Eq. (4.1): τ_mᵈ = r_a F_rᵈ.

    Args:
        tension_N: desired rope tension F_rᵈ [N], finite and ≥ 0.
        spool_radius_m: average spool radius r_a [m], > 0.

    Returns:
        The desired motor torque τ_mᵈ [N·m].

    Raises:
        InvalidInputError: for a negative or non-finite tension, or a non-positive radius.
    """
    F = finite_float(tension_N, "tension_N", "N")
    if F < 0.0:
        raise InvalidInputError(f"tension_N must be >= 0 [N] (a rope can only pull), got {F!r}")
    r_a = _positive(spool_radius_m, "spool_radius_m", "m")
    return r_a * F  # Eq. (4.1)


def tension_from_motor_torque(motor_torque_Nm: float, spool_radius_m: float) -> float:
    """Rope tension held by a spool motor torque: F_r = τ_m / r_a, Eq. (4.1) solved for F_r.

    Not validated (the simulated cell calls it every step); :func:`max_tension_N` is the
    validated use at the motor's limit.

    Args:
        motor_torque_Nm: spool motor torque τ_m [N·m].
        spool_radius_m: average spool radius r_a [m], > 0.

    Returns:
        The rope tension F_r [N].
    """
    return motor_torque_Nm / spool_radius_m  # Eq. (4.1)


#: :func:`tension_from_motor_torque` compiled (the same source), for the lockstep loop.
tension_from_motor_torque_kernel = njit(cache=True, nogil=True)(tension_from_motor_torque)


def max_tension_N(spool_radius_m: float, torque_limit_Nm: float = EC90_TORQUE_LIMIT_NM) -> float:
    """Largest rope tension the spool motor can hold: F_max = τ_max / r_a (inverse of Eq. 4.1).

    Args:
        spool_radius_m: average spool radius r_a [m], > 0.
        torque_limit_Nm: motor torque limit [N·m], > 0 (default: EC 90 flat, 0.56 N·m).

    Returns:
        The maximum tension [N].

    Raises:
        InvalidInputError: for non-positive or non-finite arguments.
    """
    r_a = _positive(spool_radius_m, "spool_radius_m", "m")
    tau = _positive(torque_limit_Nm, "torque_limit_Nm", "N m")
    return tension_from_motor_torque(tau, r_a)


def rope_force_on_tcp(
    p_tcp: np.ndarray, p_leave: np.ndarray, tension_N: float, min_length_m: float = 1e-9
) -> np.ndarray:
    """Force of the stretched rope on the spool (end-effector), base frame.

    The rope pulls the spool towards the point where it leaves its last contact (a rod or, as
    long as no wrap tracking exists, the fixed rope anchor). The force is applied at the spool
    centre (TCP): the rope acts on the spool rim at distance r_a, but in equilibrium the motor
    torque τ_m = r_a F (Eq. 4.1) cancels the moment of the rope about the spool axis, and the
    motor's reaction torque acts on the housing, so the net wrench on the flange is the pure force
    through the spool centre.

    Args:
        p_tcp: TCP (spool centre) position [m], shape (3,), base frame.
        p_leave: point where the rope leaves its last contact [m], shape (3,), base frame.
        tension_N: rope tension [N], ≥ 0 (not validated; hot path).
        min_length_m: free rope lengths below this [m] are treated as zero.

    Returns:
        The force on the spool [N], shape (3,): tension_N · (p_leave − p_tcp)/‖p_leave − p_tcp‖.

    Raises:
        InvalidInputError: if the free rope length ‖p_leave − p_tcp‖ is below ``min_length_m``
            (the direction of the rope is undefined) or not finite, or the shapes are not (3,).
    """
    d = np.asarray(p_leave, dtype=float) - np.asarray(p_tcp, dtype=float)
    if d.shape != (3,):
        raise InvalidInputError(f"p_tcp and p_leave must have shape (3,), got {d.shape}")
    length = math.sqrt(float(d @ d))
    if not length >= min_length_m or not math.isfinite(length):
        raise InvalidInputError(
            f"free rope length {length:.3e} m between TCP and rope leave point is below "
            f"{min_length_m:.1e} m or not finite: the rope direction is undefined"
        )
    d *= float(tension_N) / length
    return d


class SpoolMotor:
    """The EC 90 flat spool motor with its torque (current) loop: saturation + first-order lag.

    Continuous model: T τ̇ + τ = sat(τ_cmd), sat(x) = clip(x, −τ_max, τ_max). Discretised exactly
    for a command held over one step (ZOH): τ[k+1] = e^{−dt/T} τ[k] + (1 − e^{−dt/T}) sat(τ_cmd[k]).

    Args:
        torque_limit_Nm: torque limit τ_max [N·m], > 0 (EC 90 flat nominal torque, 0.56 N·m).
        time_constant_s: current-loop time constant T [s], ≥ 0 (0: ideal, τ = sat(τ_cmd)); see
            :data:`DEFAULT_TIME_CONSTANT_S` for the assumption behind the default.
        dt: sampling time [s], > 0.

    Attributes:
        torque: the actual motor torque τ [N·m] after the last step.
        saturated: True if the last command exceeded ±torque_limit_Nm and was clipped.
    """

    def __init__(
        self,
        torque_limit_Nm: float = EC90_TORQUE_LIMIT_NM,
        time_constant_s: float = DEFAULT_TIME_CONSTANT_S,
        dt: float = 1e-3,
    ) -> None:
        self.torque_limit_Nm = _positive(torque_limit_Nm, "torque_limit_Nm", "N m")
        self.time_constant_s = finite_float(time_constant_s, "time_constant_s", "s")
        if self.time_constant_s < 0.0:
            raise InvalidInputError(f"time_constant_s must be >= 0 [s], got {time_constant_s!r}")
        self.dt = _positive(dt, "dt", "s")
        # Exact discretisation of the first-order lag.
        self._phi = (
            0.0 if self.time_constant_s == 0.0 else math.exp(-self.dt / self.time_constant_s)
        )
        self.torque = 0.0
        self.saturated = False

    def reset(self, torque_Nm: float = 0.0) -> None:
        """Reset the motor to a steady torque (default: at rest, 0 N·m), clear ``saturated``.

        Args:
            torque_Nm: initial torque [N·m], clipped to the limit.
        """
        t = finite_float(torque_Nm, "torque_Nm", "N m")
        self.torque = min(max(t, -self.torque_limit_Nm), self.torque_limit_Nm)
        self.saturated = False

    def step(self, tau_cmd: float) -> float:
        """Apply the torque command for one sampling period.

        Args:
            tau_cmd: commanded torque [N·m] (e.g. :func:`desired_motor_torque`).

        Returns:
            The actual motor torque [N·m] at the end of the step.
        """
        self.torque, self.saturated = motor_step(
            self.torque, float(tau_cmd), self.torque_limit_Nm, self._phi
        )
        return self.torque

    @property
    def kernel_constants(self) -> tuple[float, float]:
        """(torque limit [N m], e^{−dt/T}): the arguments of :func:`motor_step` after the
        torque and the command, for a compiled caller (``motor_step_kernel``)."""
        return self.torque_limit_Nm, self._phi


def motor_step(torque: float, cmd: float, limit: float, phi: float) -> tuple[float, bool]:
    """One ZOH step of :class:`SpoolMotor`: (the torque after the step [N m], whether the
    command was clipped to ±``limit``); ``phi`` = e^{−dt/T}. Plain Python, compiled once more
    as :data:`motor_step_kernel` (the same source) for the lockstep loop's compiled stretch."""
    saturated = False
    if cmd > limit:
        cmd, saturated = limit, True
    elif cmd < -limit:
        cmd, saturated = -limit, True
    return phi * torque + (1.0 - phi) * cmd, saturated


#: :func:`motor_step` compiled (the same source).
motor_step_kernel = njit(cache=True, nogil=True)(motor_step)
