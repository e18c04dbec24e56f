"""The controller's and the safety supervisor's configuration (``[controller]``, ``[safety]``).

Declared once (:mod:`ropewind.config`): the scenario file's tables, the gains the
:class:`~ropewind.control.path_following.PathFollowingController` takes and the limits the
:class:`~ropewind.control.supervisor.SafetySupervisor` takes are these same dataclasses. They
live in ``control/`` (the scenario re-exports them) so that the controller can be used from
Python without a scenario: ``ControllerConfig()`` has the thesis' gains (Table A.5, FS column).
"""

from __future__ import annotations

import math

from ropewind.config import (
    BOOLEAN,
    INTEGER,
    NUMBER,
    ConfigTable,
    declared,
    declared_table,
)
from ropewind.control.poles import THESIS_SIMULATION, PoleSet
from ropewind.control.setpoint_filter import DEFAULT_FILTER_POLE

__all__ = [
    "ControllerConfig",
    "SafetyConfig",
    "POLE_NAMES",
    "DEFAULT_NULLSPACE_K0",
    "DEFAULT_NULLSPACE_K1",
    "nullspace_damping",
]

POLE_NAMES = ("tangential", "transversal", "rotational")

DEFAULT_NULLSPACE_K0 = 5.0
"""Null-space stiffness k₀ [1/s²]: acts on the joint error q − q_ref of the self-motion
(a "spring" towards the reference arm configuration), v_n = −k₀(q − q_ref) − k₁q̇.
√5 ≈ 2.2 rad/s: slow against the task poles (5–20 rad/s, Table A.5) so it does not fight the
task, fast enough to remove self-motion drift within a few seconds. Not in the thesis."""


def nullspace_damping(k0: float) -> float:
    """Null-space damping k₁ = 2√k₀ [1/s]: critical damping of the double pole at −√k₀ of the
    null-space error dynamics (k₀ [1/s²] ≥ 0)."""
    return 2.0 * math.sqrt(k0)


DEFAULT_NULLSPACE_K1 = nullspace_damping(DEFAULT_NULLSPACE_K0)
"""Null-space damping k₁ = 2√k₀ [1/s] (critical damping of the double pole at −√k₀)."""

_FS = THESIS_SIMULATION["fs"]
_POLE = {"unit": "rad/s", "hi": 0.0, "hi_open": True}


@declared_table("controller")
class ControllerConfig(ConfigTable):
    """Gains of the path-following controller (``[controller]``).

    Poles not given in a scenario file come from thesis Table A.5 (simulation column of the
    chosen frame; ``defaulted_poles`` records which, and ``Scenario.with_frame`` switches exactly
    those); built in code the defaults are the FS column. ``defaulted_poles``: names
    (``"tangential"``, ...) of the poles taken from Table A.5 (not a key of the file).
    """

    pole_tangential: float = declared(
        _FS.tangential, NUMBER, "double pole λ_η of the tangential error dynamics "
        "(Eq. A.1: a₀ = λ², a₁ = −2λ)", doc_default="FS −10, PT −5", **_POLE,
    )  # fmt: skip
    pole_transversal: float = declared(
        _FS.transversal, NUMBER, "double pole λ_ξ of both transversal error dynamics",
        doc_default="FS −20, PT −12", **_POLE,
    )  # fmt: skip
    pole_rotational: float = declared(
        _FS.rotational, NUMBER, "double pole λ_r of the orientation error dynamics",
        doc_default="FS −10, PT −4", **_POLE,
    )  # fmt: skip
    nullspace_k0: float = declared(
        DEFAULT_NULLSPACE_K0, NUMBER, "null-space stiffness K₀ (3.53) on the joint error "
        "q − q_ref", unit="1/s^2", lo=0.0,
    )  # fmt: skip
    nullspace_k1: float = declared(
        DEFAULT_NULLSPACE_K1, NUMBER, "null-space damping K₁ (3.53); default: critical "
        "damping", unit="1/s", lo=0.0, doc_default="`2·√nullspace_k0` (4.47)",
    )  # fmt: skip
    setpoint_filter_pole: float = declared(
        DEFAULT_FILTER_POLE, NUMBER, "triple pole of the setpoint filter, Eq. (4.21)", **_POLE
    )
    orientation_feedforward: bool = declared(
        True, BOOLEAN, "feed the desired angular velocity of the spool axis, ω_d = B_d × Ḃ_d, "
        "forward in the orientation law (3.59); `false` is the thesis' law",
    )  # fmt: skip
    defaulted_poles: frozenset[str] = frozenset()

    @property
    def poles(self) -> PoleSet:
        """The three poles as a :class:`~ropewind.control.poles.PoleSet`."""
        return PoleSet(self.pole_tangential, self.pole_transversal, self.pole_rotational)

    @property
    def poles_defaulted(self) -> bool:
        """True if all three poles were taken from thesis Table A.5."""
        return self.defaulted_poles == frozenset(POLE_NAMES)


@declared_table("safety")
class SafetyConfig(ConfigTable):
    """The safety supervisor (``[safety]``): when to stop, and how.

    The stop ramps the torque to damped gravity compensation, τ = g(q) − τ̂_ext −
    diag(M)(k q̇ + k²/4 (q − q_stop)), and holds (``ropewind.control.supervisor.SafeStop``).
    """

    max_path_distance_m: float = declared(
        0.02, NUMBER, "stop when the TCP is farther from the path (thesis-scale deviations are "
        "< 1 mm; 20 mm means something is wrong)", unit="m", lo=0.0, hi=0.5, lo_open=True,
    )  # fmt: skip
    torque_saturation_steps: int = declared(
        50, INTEGER, "stop when a torque command exceeds its limit (and is clipped) for this "
        "many consecutive cycles", lo=1,
    )  # fmt: skip
    joint_velocity_ratio: float = declared(
        0.98, NUMBER, "stop when a joint velocity exceeds this fraction of its limit",
        unit="-", lo=0.0, hi=1.0, lo_open=True,
    )  # fmt: skip
    joint_position_margin_deg: float = declared(
        1.0, NUMBER, "stop when a joint comes this close to a limit", unit="deg", lo=0.0, hi=30.0
    )
    min_tension_ratio: float = declared(
        0.5, NUMBER, "after the spool motor is on, stop when the rope tension falls below this "
        "fraction of the set value (rope break, slack rope)", unit="-", lo=0.0, hi=1.0,
    )  # fmt: skip
    stop_ramp_s: float = declared(
        0.2, NUMBER, "the stop ramps the torque to damped gravity compensation over this time",
        unit="s", lo=0.0, hi=5.0,
    )  # fmt: skip
    stop_hold_s: float = declared(
        1.0, NUMBER, "then holds for this long before the run ends", unit="s", lo=0.0, hi=60.0
    )
    stop_damping_1_s: float = declared(
        10.0, NUMBER, "gain k of the hold", unit="1/s", lo=0.0, hi=1000.0, lo_open=True
    )
    max_missed_cycles: int = declared(
        20, INTEGER, "on a real-time link (`ropewind execute`), stop when this many consecutive "
        "control cycles missed their deadline or their state", lo=1,
    )  # fmt: skip
    link_timeout_s: float = declared(
        0.1, NUMBER, "on a real-time link, give up when no state has arrived for this long (the "
        "robot holds by its own watchdog)", unit="s", lo=0.0, hi=10.0, lo_open=True,
    )  # fmt: skip

    @property
    def joint_position_margin_rad(self) -> float:
        """``joint_position_margin_deg`` in [rad]."""
        return math.radians(self.joint_position_margin_deg)
