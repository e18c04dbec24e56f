"""The tables of a scenario file other than the controller's: robot, path, rods, orientation,
rope, motion, sim, faults.

Each key is declared once (:mod:`ropewind.config`): its default, unit, bounds and meaning. The
dataclasses validate when they are built, in code as from a file (``RopeConfig(tension_N=-1)``
raises a :class:`~ropewind.config.KeyValueError` naming ``rope.tension_N`` and the allowed
range). ``[controller]`` and ``[safety]`` are in :mod:`ropewind.control.config`;
:data:`TABLES` names all ten, and the scenario (:mod:`ropewind.sim.scenario`) re-exports them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.config import (
    BOOLEAN,
    CHOICE,
    DIRECTION,
    FILE,
    INTEGER,
    NUMBER,
    PER_JOINT,
    POINTS,
    RANGES,
    STRING,
    VEC3,
    ArrayEq,
    ConfigTable,
    KeyValueError,
    declared,
    declared_table,
    read_only,
)
from ropewind.control.config import ControllerConfig, SafetyConfig
from ropewind.frames.frenet_serret import DEFAULT_PATH_SPEED_M_S
from ropewind.robot import ROBOT_MODELS as _CONSTRUCTORS
from ropewind.winding.tension import (
    EC90_TORQUE_LIMIT_NM,
    TENSION_DEFAULT_N,
    desired_motor_torque,
    max_tension_N,
)

__all__ = [
    "RobotConfig",
    "PathConfig",
    "Rod",
    "OrientationConfig",
    "RopeConfig",
    "MotionConfig",
    "SimConfig",
    "FaultsConfig",
    "ROBOT_MODELS",
    "FLEXIBLE_PLANT_MODELS",
    "PLANTS",
    "FRAMES",
    "PATH_SOURCES",
    "PLANS",
    "DIRECTIONS",
    "PLAN_ONLY_PATH_KEYS",
    "PLAN_ONLY_ROD_KEYS",
    "TENSION_DEFAULT_N",
    "TABLES",
]

ROBOT_MODELS = tuple(_CONSTRUCTORS)  # "lwr4", "iiwa7", "iiwa14" (ropewind.robot.ROBOT_MODELS)
#: The models the flexible-joint plant has parameters for: the joint stiffness and motor
#: inertia of ``ropewind.robot.flexible.FlexibleJointParams`` are (assumed) values for the LWR
#: IV+'s joints (docs/robot.md). Nothing comparable is published for the LBR iiwa, and scaling
#: the LWR's guesses to other gears and motors would be a second guess on the first, so an
#: iiwa with ``plant = "flexible"`` is refused rather than simulated with made-up joints.
FLEXIBLE_PLANT_MODELS = ("lwr4",)
PLANTS = ("rigid", "flexible")
FRAMES = ("fs", "pt")
PATH_SOURCES = ("points", "points_file", "teach_file", "plan")
PLANS = ("rods",)
DIRECTIONS = ("ccw", "cw")
#: Keys that only the planner reads (``plan = "rods"``): given with another path source they
#: would be ignored, so they are refused (:meth:`ropewind.sim.scenario.Scenario.__post_init__`).
PLAN_ONLY_PATH_KEYS = ("loop_radius_m", "pitch_m")
PLAN_ONLY_ROD_KEYS = ("direction", "wind_height_m")


# --------------------------------------------------------------------------- rules between keys


def _tension_allowed(cfg: Any) -> str:
    r_a = cfg.spool_radius_m
    f_max = max_tension_N(r_a)  # inverse of Eq. (4.1)
    return (
        f"(0, {f_max:.4g}] N (the spool motor limit {EC90_TORQUE_LIMIT_NM} N m / "
        f"spool_radius_m {r_a:g} m = {f_max:.4g} N)"
    )


def _tension_within_motor_limit(tension: float, key: str, cfg: Any) -> float:
    """0 < F_rᵈ ≤ τ_max / r_a: the spool motor can hold the tension (Eq. 4.1)."""
    if not 0.0 < tension <= max_tension_N(cfg.spool_radius_m):
        given = " (the default)" if tension == TENSION_DEFAULT_N else ""
        raise KeyValueError(
            f"value {tension:g} N{given} is out of range; allowed: {_tension_allowed(cfg)}",
            key=key,
        )
    return tension


def _flatten_within_points(ranges: tuple[tuple[int, int], ...], key: str, cfg: Any) -> Any:
    """Inline points: every flatten range ends at or before the last point."""
    if cfg.points is not None:
        n = len(cfg.points)
        for i, (a, b) in enumerate(ranges):
            if b > n:
                raise KeyValueError(
                    f"entry {i} = [{a}, {b}] exceeds the {n} inline points; allowed: stop <= {n}",
                    key=key,
                )
    return ranges


def _height_on_rod(height: float | None, key: str, cfg: Any) -> float | None:
    """A wind height lies on the rod: 0 < h < length_m."""
    if height is not None and not 0.0 < height < cfg.length_m:
        raise KeyValueError(
            f"{height:g} m is not on the rod; allowed: (0, {cfg.length_m:g}) m (its length_m)",
            key=key,
        )
    return height


def _plant_for_model(plant: str, key: str, cfg: Any) -> str:
    """The flexible plant only for the models it has joint parameters for."""
    if plant == "flexible" and cfg.model not in FLEXIBLE_PLANT_MODELS:
        raise KeyValueError(
            f"plant 'flexible' has no joint stiffness / motor inertia for robot.model "
            f"{cfg.model!r} (its parameters are the LWR IV+'s); allowed: 'rigid' for "
            f"{cfg.model!r}, 'flexible' only with model = "
            + " or ".join(repr(m) for m in FLEXIBLE_PLANT_MODELS),
            key=key,
        )
    return plant


# --------------------------------------------------------------------------- tables
@declared_table("robot")
class RobotConfig(ConfigTable):
    """The robot (``[robot]``)."""

    model: str = declared(
        "lwr4", CHOICE, "robot model: KUKA LWR IV+ (`lwr4`, the thesis' arm), KUKA LBR iiwa 7 "
        "R800 (`iiwa7`), LBR iiwa 14 R820 (`iiwa14`) ([robot.md](robot.md))",
        choices=ROBOT_MODELS,
    )  # fmt: skip
    tool_offset_m: float = declared(
        0.0, NUMBER, "TCP = spool centre, moved from DH frame 7 along z₇", unit="m",
        lo=-0.5, hi=0.5,
    )  # fmt: skip
    plant: str = declared(
        "rigid", CHOICE, "simulated plant (flexible joints: thesis Eq. 2.56–2.61, with the "
        "LWR IV+'s joint parameters)", choices=PLANTS, stage=1, check=_plant_for_model,
        doc_allowed='`"rigid"`, `"flexible"` (`"flexible"` only with `model = "lwr4"`)',
    )  # fmt: skip
    tau_ext_estimate_gain: float = declared(
        1.0, NUMBER, "the robot's external-torque estimate, compensated in Eq. 3.49, is this "
        "multiple of the true value (1 exact, 0 none)", unit="-", lo=0.0, hi=2.0,
    )  # fmt: skip
    tau_ext_estimate_lag_s: float = declared(
        0.002, NUMBER, "time constant of the estimate's first-order lag", unit="s", lo=0.0, hi=1.0
    )
    urdf: Path | None = declared(
        None, FILE, "a URDF of this arm with your own (e.g. identified) link inertials, used "
        "instead of the model's; its kinematics are checked against the model's on load "
        "(0.1 mm, 0.1 mrad) and kept from the model, as are the limits "
        "([robot.md](robot.md), \"Own dynamics from a URDF\")", optional=True, doc_default="–",
    )  # fmt: skip
    reduced_inertia: bool = declared(
        True, BOOLEAN, "the rigid plant is the arm with its joint-torque loop: M + B̃ (Eq. 2.61, "
        "B̃ = I with B̃₂₂ = 0, as the thesis identified on the real LWR; used for the iiwa too, "
        "unverified there), in plant and controllers; `false`: bare link dynamics (3.1) as in "
        "the thesis simulation; ignored by the flexible plant, which has its own motor inertia",
    )  # fmt: skip


@declared_table("path")
class PathConfig(ArrayEq, ConfigTable):
    """The desired path (``[path]``): exactly one of ``points``, ``points_file``, ``teach_file``,
    ``plan``.

    The path is kept as data: inline points, or the (absolute, once loaded from a file) name
    of a points or teach-in file, whose content :mod:`ropewind.path` reads.
    """

    points: np.ndarray | None = declared(
        None, POINTS, "inline path points, base frame, interpolated by a quartic spline",
        unit="m", optional=True, doc_default="–", doc_allowed="N ≥ 3 rows of 3 finite numbers",
    )  # fmt: skip
    points_file: Path | None = declared(
        None, FILE, "CSV of path points, columns `x,y,z` [m]", optional=True, doc_default="–"
    )
    teach_file: Path | None = declared(
        None, FILE, "teach-in recording, CSV columns `t,x,y,z` (SI); points are selected from "
        "it (thesis §4.4)", optional=True, doc_default="–",
    )  # fmt: skip
    plan: str | None = declared(
        None, CHOICE, "`\"rods\"`: the path is planned from the `[[rods]]` list, in order, "
        "starting from the rope anchor ([planner.md](planner.md), `ropewind.sim.planner`)",
        choices=PLANS, optional=True, doc_default="–",
    )  # fmt: skip
    loop_radius_m: float | None = declared(
        None, NUMBER, "planner: TCP distance from each rod's axis on its loop; absent: chosen "
        "per rod from the rod and spool radii, the clearance and the reach", unit="m",
        lo=0.0, hi=0.5, lo_open=True, optional=True, doc_default="chosen",
    )  # fmt: skip
    clearance_m: float = declared(
        0.015, NUMBER, "planner: least gap between the spool and any rod's surface, the table "
        "and the robot's base", unit="m", lo=0.0, hi=0.2,
    )  # fmt: skip
    wrap_margin_deg: float = declared(
        30.0, NUMBER, "planner: wrap beyond 360°·turns the rope must reach on every rod, as the "
        "taut-rope tracker predicts along the planned traversal", unit="deg", lo=0.0, hi=360.0,
    )  # fmt: skip
    pitch_m: float | None = declared(
        None, NUMBER, "planner: advance of the loop along the rod per turn, so that the turns "
        "never cross; absent: three rope diameters (12 mm)", unit="m", lo=0.0, hi=0.1,
        optional=True, doc_default="chosen",
    )  # fmt: skip
    select_tolerance_m: float = declared(
        0.004, NUMBER, "teach-in point-selection tolerance (`ropewind.path.teach`)", unit="m",
        lo=0.0, hi=0.1, lo_open=True,
    )  # fmt: skip
    flatten: tuple[tuple[int, int], ...] = declared(
        (), RANGES, "half-open index ranges `points[start:stop]` of the (selected) points whose "
        "z is set to one value (thesis §4.4: flattening around a vertical rod)", stage=1,
        check=_flatten_within_points,
        doc_allowed="integers, 0 ≤ start < stop, ranges disjoint; for inline points stop ≤ N",
    )  # fmt: skip

    def __post_init__(self) -> None:
        given = [s for s in PATH_SOURCES if getattr(self, s) is not None]
        if len(given) != 1:
            what = "none" if not given else ", ".join(given)
            raise KeyValueError(
                f"give exactly one of points, points_file, teach_file, plan (got {what})",
                key="path",
            )
        super().__post_init__()
        if self.plan is None:
            for k in PLAN_ONLY_PATH_KEYS:
                if getattr(self, k) is not None:
                    raise KeyValueError(
                        f'is read by the planner only; allowed with plan = "rods" (this path '
                        f"comes from {given[0]})",
                        key=f"path.{k}",
                    )

    @property
    def source(self) -> str:
        """Which source the path comes from: ``"points"``, ``"points_file"``, ``"teach_file"``
        or ``"plan"``."""
        for name in PATH_SOURCES:
            if getattr(self, name) is not None:
                return name
        return "none"  # pragma: no cover - exactly one is given (validated)


@declared_table("rods")
class Rod(ArrayEq, ConfigTable):
    """A cylindrical rod to wind around (one ``[[rods]]`` entry)."""

    name: str = declared(
        doc="unique name", kind=STRING, doc_default='`"rod1"`, `"rod2"`, …',
        doc_allowed="non-empty, unique",
    )  # fmt: skip
    base: np.ndarray = declared(doc="centre of the base face, base frame", kind=VEC3, unit="m")
    axis: np.ndarray = declared(
        doc="direction from the base towards the free end (a unit vector once built)",
        kind=DIRECTION,
    )
    length_m: float = declared(doc="rod length", unit="m", lo=0.0, hi=5.0, lo_open=True)
    radius_m: float = declared(doc="rod radius", unit="m", lo=0.0, hi=0.5, lo_open=True)
    turns: float = declared(1.0, NUMBER, "rope turns to wind around the rod", lo=0.0, hi=1000.0)
    direction: str | None = declared(
        None, CHOICE, "planner: winding sense about the rod's axis (right-handed: `\"ccw\"` "
        "seen from the free end); absent: chosen by the planner", choices=DIRECTIONS,
        optional=True, doc_default="chosen",
    )  # fmt: skip
    wind_height_m: float | None = declared(
        None, NUMBER, "planner: where along the rod, from its base, the loop winds; absent: "
        "chosen by the planner", unit="m", lo=0.0, lo_open=True, optional=True,
        doc_default="chosen", stage=1, check=_height_on_rod,
        doc_allowed="(0, `length_m`)",
    )  # fmt: skip

    @property
    def tip(self) -> np.ndarray:
        """Centre of the free end face [m], shape (3,)."""
        return self.base + self.length_m * self.axis


@declared_table("orientation")
class OrientationConfig(ConfigTable):
    """The spool orientation (``[orientation]``)."""

    frame: str = declared(
        "fs", CHOICE, "moving frame the spool axis is derived from: Frenet–Serret or parallel "
        "transport", choices=FRAMES,
    )  # fmt: skip
    inclination_deg: float = declared(
        10.0, NUMBER, "inclination of the spool vector (thesis §4.5.3)", unit="deg", lo=0.0, hi=45.0
    )
    rope_plane: bool = declared(
        True, BOOLEAN, "`true`: the spool axis is kept normal to the rope that leaves the spool "
        "(towards its last contact, from the controller's rope model), from thesis §4.5.3 "
        "restated about the rods' axes ([frames.md](frames.md), \"Rope-plane orientation\"; "
        "`ropewind.winding.rope_plane`); `false`: the thesis' law exactly (§4.5.3 about the base "
        "z axis), for the thesis' FS-vs-PT comparison",
    )  # fmt: skip

    @property
    def inclination_rad(self) -> float:
        """The inclination [rad]."""
        return math.radians(self.inclination_deg)


@declared_table("rope")
class RopeConfig(ArrayEq, ConfigTable):
    """The rope and the spool (``[rope]``)."""

    anchor: np.ndarray = declared(
        kind=VEC3, doc="fixed rope end, base frame", unit="m",
        default_factory=lambda: read_only([0.43, 0.44, -0.16]),
    )  # fmt: skip
    tension_N: float = declared(
        TENSION_DEFAULT_N, NUMBER, "desired rope tension F_rᵈ; the spool motor (Maxon EC 90 "
        "flat, 0.56 N·m) must be able to hold it, Eq. (4.1) τ = r_a F", unit="N", stage=1,
        check=_tension_within_motor_limit, allowed_of=_tension_allowed,
        doc_allowed="(0, 0.56 N·m / `spool_radius_m`] (18.67 N at 0.03 m)",
    )  # fmt: skip
    spool_radius_m: float = declared(
        0.03, NUMBER, "average spool radius r_a", unit="m", lo=0.0, hi=0.5, lo_open=True
    )

    @property
    def motor_torque_Nm(self) -> float:
        """Desired spool motor torque τ_mᵈ = r_a F_rᵈ [N·m] (Eq. 4.1)."""
        return desired_motor_torque(self.tension_N, self.spool_radius_m)


@declared_table("motion")
class MotionConfig(ConfigTable):
    """Timing and speed of the run (``[motion]``); defaults from thesis §4.7."""

    v_max_m_s: float = declared(
        DEFAULT_PATH_SPEED_M_S, NUMBER, "rate limit of the desired arc length η₁ᵈ (max. path "
        "speed)", unit="m/s", lo=0.0, hi=0.5, lo_open=True,
    )  # fmt: skip
    initial_offset_m: float = declared(
        0.010, NUMBER, "initial distance d₀ of the TCP from the path start", unit="m",
        lo=0.0, hi=0.1,
    )  # fmt: skip
    t_controller_on_s: float = declared(
        2.0, NUMBER, "path-following controller on (computed torque before)", unit="s", lo=0.0
    )
    t_spool_on_s: float = declared(
        2.8, NUMBER, "spool motor on", unit="s", lo=0.0, doc_allowed="≥ `t_controller_on_s`"
    )
    t_traversal_s: float = declared(
        5.0, NUMBER, "start of the traversal of the path", unit="s", lo=0.0,
        doc_allowed="≥ `t_spool_on_s`",
    )  # fmt: skip

    def check_together(self) -> None:
        order = "allowed: t_controller_on_s <= t_spool_on_s <= t_traversal_s"
        if self.t_spool_on_s < self.t_controller_on_s:
            raise KeyValueError(
                f"{self.t_spool_on_s:g} s is before t_controller_on_s = "
                f"{self.t_controller_on_s:g} s; {order}",
                key="motion.t_spool_on_s",
            )
        if self.t_traversal_s < self.t_spool_on_s:
            raise KeyValueError(
                f"{self.t_traversal_s:g} s is before t_spool_on_s = {self.t_spool_on_s:g} s; "
                f"{order}",
                key="motion.t_traversal_s",
            )

    def traversal_time_s(self, length_m: float) -> float:
        """How long the traversal of a path of ``length_m`` [m] takes at ``v_max_m_s``, the
        rate limit of η₁ᵈ (setpoint filter, Eq. 4.21) [s]: length / v_max."""
        return length_m / self.v_max_m_s


@declared_table("sim")
class SimConfig(ConfigTable):
    """Simulation settings (``[sim]``)."""

    dt_s: float = declared(
        0.001, NUMBER, "sampling time of the controller and the simulation (thesis: 1 ms)",
        unit="s", lo=0.0, hi=0.01, lo_open=True,
    )  # fmt: skip


def _zeros7() -> np.ndarray:
    return read_only(np.zeros(7))


@declared_table("faults")
class FaultsConfig(ArrayEq, ConfigTable):
    """Faults injected into the simulated robot (``[faults]``); all off by default."""

    friction_coulomb_Nm: np.ndarray = declared(
        kind=PER_JOINT, doc="Coulomb friction per joint, smoothed as F_c·tanh(q̇/0.01 rad/s) (a "
        "number applies to every joint)", unit="N m", lo=0.0, default_factory=_zeros7,
    )  # fmt: skip
    friction_viscous_Nms_rad: np.ndarray = declared(
        kind=PER_JOINT, doc="viscous friction per joint", unit="N m s/rad", lo=0.0,
        default_factory=_zeros7,
    )  # fmt: skip
    noise_q_rad: float = declared(
        0.0, NUMBER, "standard deviation of white noise on the measured q", unit="rad",
        lo=0.0, hi=0.1,
    )  # fmt: skip
    noise_dq_rad_s: float = declared(
        0.0, NUMBER, "standard deviation of white noise on the measured q̇", unit="rad/s",
        lo=0.0, hi=1.0,
    )  # fmt: skip
    tau_ext_bias_Nm: np.ndarray = declared(
        kind=PER_JOINT, doc="constant bias of the external-torque estimate", unit="N m",
        default_factory=_zeros7,
    )  # fmt: skip
    tau_ext_noise_Nm: float = declared(
        0.0, NUMBER, "standard deviation of white noise on the estimate", unit="N m",
        lo=0.0, hi=50.0,
    )  # fmt: skip
    mass_scale: float = declared(
        1.0, NUMBER, "the plant's link masses and inertias are this multiple of the "
        "controller's model", unit="-", lo=0.5, hi=2.0,
    )  # fmt: skip
    payload_kg: float = declared(
        0.0, NUMBER, "an extra point mass at the TCP of the plant only", unit="kg", lo=0.0, hi=10.0
    )
    delay_steps: int = declared(
        0, INTEGER, "control cycles between measurement and torque application", lo=0, hi=10
    )
    rope_break_s: float | None = declared(
        None, NUMBER, "the rope breaks at this time (tension lost); absent: never", unit="s",
        lo=0.0, optional=True,
    )  # fmt: skip
    spool_torque_limit_Nm: float = declared(
        EC90_TORQUE_LIMIT_NM, NUMBER, "torque limit of the spool motor (thesis: 0.56)",
        unit="N m", lo=0.0, hi=10.0, lo_open=True,
    )  # fmt: skip
    seed: int = declared(0, INTEGER, "seed of the noise generator", lo=0)


#: The tables of a scenario file and their dataclasses, in documentation order.
TABLES: dict[str, type] = {
    "robot": RobotConfig,
    "path": PathConfig,
    "rods": Rod,
    "orientation": OrientationConfig,
    "rope": RopeConfig,
    "motion": MotionConfig,
    "controller": ControllerConfig,
    "sim": SimConfig,
    "faults": FaultsConfig,
    "safety": SafetyConfig,
}
