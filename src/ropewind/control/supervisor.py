"""Safety supervisor and safe stop, checked inside the 1 kHz control step.

The supervisor stops a run, before the arm or the rope come to harm, when a torque command
exceeds its limit for too long (it is clipped meanwhile), a joint velocity or position limit is
near, the TCP is far from the path, the projection left its feasible neighbourhood (Eq. 3.24),
a state or command is not finite, the rope tension is lost, or the spool motor saturates. A stop
ramps the torque from the last command to damped gravity compensation with a soft position
hold, τ = g(q) − τ̂_ext − diag(M)·(k·q̇ + k²/4·(q − q_stop)) (the estimated external torque
compensated as in 3.49), and holds there (:class:`SafeStop`).

Checks are plain comparisons against limits prepared in the constructor (no allocation in
:meth:`SafetySupervisor.check`).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit

from ropewind.control.config import SafetyConfig

__all__ = [
    "SafetySupervisor",
    "SafeStop",
    "StopReason",
    "clip_and_joint_state",
    "path_and_rope_code",
    "path_and_rope_code_kernel",
]


class StopReason(IntEnum):
    """Why the supervisor (or the loop, from outside the step) stops a run: its code (0: go
    on), its machine-readable :attr:`key` (``non_finite``, …, as in ``abort_reason``) and a
    sentence, :attr:`text`."""

    def __new__(cls, code: int, text: str) -> StopReason:
        member = int.__new__(cls, code)
        member._value_ = code
        member.text = text
        return member

    OK = 0, "running"
    NON_FINITE = 1, "a state or torque command is not finite"
    TORQUE_SATURATION = 2, "a torque command exceeded its limit for too long"
    JOINT_VELOCITY_LIMIT = 3, "a joint velocity came close to its limit"
    JOINT_POSITION_LIMIT = 4, "a joint came close to its position limit"
    PATH_DISTANCE = 5, "the TCP left the path by more than the allowed distance"
    PROJECTION_INFEASIBLE = 6, "the TCP left the feasible neighbourhood of the path (Eq. 3.24)"
    ROPE_TENSION_LOST = 7, "the rope tension was lost (rope break or slack rope)"
    SPOOL_MOTOR_SATURATED = 8, "the spool motor saturated: it cannot hold the set tension"
    DEADLINE_MISSED = 9, "control cycles or state packets were missed beyond the bound"

    @property
    def key(self) -> str:
        """The machine-readable name, e.g. ``"path_distance"``."""
        return self.name.lower()

    def describe(self, detail: str = "") -> str:
        """``key: detail`` (``key`` alone without a detail): the run's ``abort_reason``."""
        return f"{self.key}: {detail}" if detail else self.key


class SafetySupervisor:
    """Checks one control step against the limits.

    Args:
        robot: the robot model (limits q_min, q_max, dq_max, tau_max).
        limits: what the supervisor allows: the scenario's ``[safety]`` table,
            :class:`~ropewind.control.config.SafetyConfig` (default: its defaults).
    """

    def __init__(self, robot, limits: SafetyConfig | None = None) -> None:
        limits = SafetyConfig() if limits is None else limits
        self.limits = limits
        # One array of limits (rows τ_max, |q̇| bound, q_lo, q_hi), so that the compiled check
        # (clip_and_joint_state) takes one argument for them.
        self.joint_limits = np.array(
            [
                np.array(robot.tau_max, dtype=float),
                limits.joint_velocity_ratio * np.array(robot.dq_max, dtype=float),
                np.array(robot.q_min, dtype=float) + limits.joint_position_margin_rad,
                np.array(robot.q_max, dtype=float) - limits.joint_position_margin_rad,
            ]
        )
        self._tau_max, self._dq_lim, self._q_lo, self._q_hi = self.joint_limits
        self.saturated_steps = 0  # consecutive cycles with a clipped torque
        self.saturation_count = 0  # all clipped cycles of the run
        self.code = StopReason.OK
        self.detail = ""

    def reset(self) -> None:
        self.saturated_steps = 0
        self.saturation_count = 0
        self.code = StopReason.OK
        self.detail = ""

    def clip_torque(self, tau: np.ndarray) -> None:
        """Clip τ in place to ±τ_max and count saturated cycles."""
        self._count_clipped(_clip(tau, self._tau_max))

    def _count_clipped(self, clipped: bool) -> None:
        if clipped:
            self.saturated_steps += 1
            self.saturation_count += 1
        else:
            self.saturated_steps = 0

    def check(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        path_active: bool,
        distance: float,
        feasible: bool,
        tension_ratio: float | None,
        motor_saturated: bool,
        clip: bool = False,
    ) -> StopReason:
        """Why this step must stop the run (:attr:`StopReason.OK`, 0: go on); with its detail:
        :attr:`reason`.

        Args:
            q, dq: measured joint angles [rad] and velocities [rad/s], shape (7,).
            tau: the (clipped) torque command [N m], shape (7,).
            path_active: the path follower is on (path checks apply).
            distance: TCP distance to the path [m].
            feasible: the projection is in its feasible neighbourhood.
            tension_ratio: measured / set rope tension, or None while the spool is off.
            motor_saturated: the spool motor is at its torque limit.
            clip: first :meth:`clip_torque` (τ in place), in the same compiled call as the
                joint checks (the 1 kHz step: one call instead of two).
        """
        if clip:
            clipped, state = clip_and_joint_state(q, dq, tau, self.joint_limits)
        else:
            clipped = None
            state = _joint_state_code(q, dq, tau, self._dq_lim, self._q_lo, self._q_hi)
        return self.judge(
            clipped, state, q, dq, path_active, distance, feasible, tension_ratio, motor_saturated
        )  # fmt: skip

    def judge(
        self,
        clipped: bool | None,
        state: int,
        q: np.ndarray,
        dq: np.ndarray,
        path_active: bool,
        distance: float,
        feasible: bool,
        tension_ratio: float | None,
        motor_saturated: bool,
    ) -> StopReason:
        """The decision of :meth:`check` after its compiled part, for a caller that ran
        :func:`clip_and_joint_state` (with :attr:`joint_limits`) in its own compiled call:
        ``clipped`` (None: τ was not clipped here) and the joint ``state`` code it returned;
        the other arguments as in :meth:`check`."""
        if clipped is not None:
            self._count_clipped(clipped)
        code = StopReason.OK
        if state == 1:
            code, self.detail = StopReason.NON_FINITE, ""
        elif self.saturated_steps >= self.limits.torque_saturation_steps:
            code = StopReason.TORQUE_SATURATION
            self.detail = f"{self.saturated_steps} consecutive cycles"
        elif state == 3:
            j = int(np.argmax(np.abs(dq) / self._dq_lim))
            code = StopReason.JOINT_VELOCITY_LIMIT
            self.detail = f"joint {j + 1}: |dq| = {abs(dq[j]):.3f} rad/s"
        elif state == 4:
            j = int(np.argmax(np.maximum(self._q_lo - q, q - self._q_hi)))
            code = StopReason.JOINT_POSITION_LIMIT
            self.detail = f"joint {j + 1}: q = {math.degrees(q[j]):.2f} deg"
        else:
            lim = self.limits
            code = StopReason(
                path_and_rope_code(
                    path_active, feasible, distance, lim.max_path_distance_m, motor_saturated,
                    tension_ratio is not None, tension_ratio or 0.0, lim.min_tension_ratio,
                )
            )  # fmt: skip
            if code is StopReason.PATH_DISTANCE:
                self.detail = f"{distance * 1e3:.1f} mm > {lim.max_path_distance_m * 1e3:.1f} mm"
            elif code is StopReason.ROPE_TENSION_LOST:
                self.detail = f"tension at {100 * tension_ratio:.0f} % of the set value"
            elif code:
                self.detail = ""
        self.code = code
        return code

    @property
    def reason(self) -> str:
        """Machine-readable reason of the last non-zero code, with its detail."""
        return self.code.describe(self.detail)


# StopReason's codes as plain ints: constants of the compiled twin below
_PROJECTION_INFEASIBLE = int(StopReason.PROJECTION_INFEASIBLE)
_PATH_DISTANCE = int(StopReason.PATH_DISTANCE)
_SPOOL_MOTOR_SATURATED = int(StopReason.SPOOL_MOTOR_SATURATED)
_ROPE_TENSION_LOST = int(StopReason.ROPE_TENSION_LOST)


def path_and_rope_code(
    path_active: bool,
    feasible: bool,
    distance: float,
    max_distance: float,
    motor_saturated: bool,
    tension_checked: bool,
    tension_ratio: float,
    min_tension_ratio: float,
) -> int:
    """The supervisor's checks after the joints', in :meth:`SafetySupervisor.judge`'s order:
    the :class:`StopReason` code (an int; 0: go on) of the projection's feasibility, the path
    distance [m], the spool motor's saturation and, when ``tension_checked``, the tension
    ratio. Plain Python, compiled once more as :data:`path_and_rope_code_kernel` for the
    lockstep loop's compiled stretch (``sim.lockstep``): one declaration of the rules."""
    if path_active and not feasible:
        return _PROJECTION_INFEASIBLE
    if path_active and distance > max_distance:
        return _PATH_DISTANCE
    if motor_saturated:
        return _SPOOL_MOTOR_SATURATED
    if tension_checked and tension_ratio < min_tension_ratio:
        return _ROPE_TENSION_LOST
    return 0


#: :func:`path_and_rope_code` compiled (the same source).
path_and_rope_code_kernel = njit(cache=True, nogil=True)(path_and_rope_code)


@njit(cache=True, nogil=True)
def _clip(tau, tau_max):  # pragma: no cover - compiled
    """Clip τ to ±τ_max in place; True if any entry was clipped."""
    hit = False
    for i in range(tau.shape[0]):
        if tau[i] > tau_max[i]:
            tau[i] = tau_max[i]
            hit = True
        elif tau[i] < -tau_max[i]:
            tau[i] = -tau_max[i]
            hit = True
    return hit


@njit(cache=True, nogil=True)
def _joint_state_code(q, dq, tau, dq_lim, q_lo, q_hi):  # pragma: no cover - compiled
    """1: a value is not finite; 3: a joint velocity over its bound; 4: a joint position past
    its margin; 0: none (in this order of priority, as in SafetySupervisor.check)."""
    for i in range(q.shape[0]):
        if not (np.isfinite(q[i]) and np.isfinite(dq[i]) and np.isfinite(tau[i])):
            return 1
    for i in range(q.shape[0]):
        if abs(dq[i]) > dq_lim[i]:
            return 3
    for i in range(q.shape[0]):
        if q[i] < q_lo[i] or q[i] > q_hi[i]:
            return 4
    return 0


@njit(cache=True, nogil=True)
def clip_and_joint_state(q, dq, tau, joint_limits):  # pragma: no cover - compiled
    """:func:`_clip` of τ, then :func:`_joint_state_code` of the clipped τ: (clipped, code).
    ``joint_limits`` rows: τ_max, |q̇| bound, q_lo, q_hi."""
    clipped = _clip(tau, joint_limits[0])
    state = _joint_state_code(q, dq, tau, joint_limits[1], joint_limits[2], joint_limits[3])
    return clipped, state


class SafeStop:
    """Ramp from the last command to damped gravity compensation and hold.

    τ = (1 − s)·τ_last + s·(g(q) − τ̂_ext − diag(M(q))·(k·q̇ + k²/4·(q − q_stop))), s rising
    linearly from 0 to 1 over ``ramp_s``; diag(M) scales the gains to each joint's inertia.

    Args:
        robot: the robot model (gravity, mass matrix).
        ramp_s: ramp time [s] (0: switch at once).
        damping_1_s: k [1/s].
        dt: control period [s].
    """

    def __init__(self, robot, ramp_s: float, damping_1_s: float, dt: float) -> None:
        self.robot = robot
        self.ws = robot.workspace()
        self.ramp_steps = max(1, int(round(ramp_s / dt)))
        self.k = float(damping_1_s)
        self._tau_last = np.zeros(robot.dof)
        self._q_hold = np.zeros(robot.dof)
        self.tau = np.zeros(robot.dof)
        self._k = 0

    def start(self, tau_last: np.ndarray, q: np.ndarray) -> None:
        """Begin the stop from the last applied command [N m] at the configuration q [rad]
        (both shape (7,)), which the hold keeps."""
        self._tau_last[:] = tau_last
        self._q_hold[:] = q
        self._k = 0

    def step(self, q: np.ndarray, dq: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
        """The stop torque [N m], shape (7,), a buffer owned by this object.

        Args:
            q, dq: measured joint angles [rad] and velocities [rad/s], shape (7,).
            tau_ext: estimated external torque [N m], shape (7,), compensated as in (3.49) so
                that a rope that is still taut does not drag the stopped arm.
        """
        ws = self.ws
        ws.update(q, dq)
        self._k += 1
        s = min(1.0, self._k / self.ramp_steps)
        tau = self.tau
        # −diag(M)(k q̇ + (k²/4)(q − q_hold)): critically damped per joint, so that the arm is
        # held even when g(q) of the model is wrong (a heavier plant sinks by Δg/(k²/4 · M_ii)).
        np.subtract(q, self._q_hold, out=tau)
        tau *= 0.25 * self.k
        tau += dq
        tau *= -self.k * np.diag(ws.M)
        tau += self.robot.gravity(q)
        tau -= tau_ext
        tau *= s
        tau += (1.0 - s) * self._tau_last
        return tau
