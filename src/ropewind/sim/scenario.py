"""Scenario files: the TOML description of one winding task (robot, path, rods, rope, timing).

A scenario file is a user-facing contract; its format is documented key by key in
``docs/scenario.md``. It is read with the standard library's :mod:`tomllib` and validated
completely by :func:`load_scenario` / :meth:`Scenario.from_dict` -- before anything runs.
Every problem raises :class:`~ropewind.exceptions.ScenarioError` naming the file, the dotted key
(e.g. ``rope.tension_N``) and what is allowed; a misspelled key gets a "did you mean" hint.

The result is a tree of frozen dataclasses (:class:`Scenario` and its parts) in SI units with
read-only arrays. ``[path]`` is kept as data: inline points, or the resolved path of a points or
teach-in file (the file's content is read by :mod:`ropewind.path`, not here).

Example:
    >>> from ropewind.sim.scenario import default_scenario
    >>> sc = default_scenario(check_files=False)
    >>> sc.rope.tension_N, sc.controller.pole_tangential
    (6.0, -10.0)
    >>> sc.with_frame("pt").controller.pole_tangential      # defaulted poles follow the frame
    -5.0
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib.resources
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.control.poles import THESIS_SIMULATION, PoleSet
from ropewind.control.setpoint_filter import DEFAULT_FILTER_POLE
from ropewind.exceptions import InvalidInputError, ScenarioError
from ropewind.winding.tension import EC90_TORQUE_LIMIT_NM

__all__ = [
    "Scenario",
    "RobotConfig",
    "PathConfig",
    "Rod",
    "OrientationConfig",
    "RopeConfig",
    "MotionConfig",
    "ControllerConfig",
    "SimConfig",
    "load_scenario",
    "default_scenario",
    "SCHEMA",
    "ROBOT_MODELS",
    "PLANTS",
    "FRAMES",
    "DEFAULT_NULLSPACE_K0",
    "DEFAULT_NULLSPACE_K1",
]

ROBOT_MODELS = ("lwr4",)
PLANTS = ("rigid", "flexible")
FRAMES = ("fs", "pt")
PATH_SOURCES = ("points", "points_file", "teach_file")
POLE_NAMES = ("tangential", "transversal", "rotational")

DEFAULT_NULLSPACE_K0 = 5.0
"""Null-space stiffness k₀ [1/s²]: acts on the joint error q − q_ref of the self-motion
(a "spring" towards the reference arm configuration), v_n = −k₀(q − q_ref) − k₁q̇.
√5 ≈ 2.2 rad/s: slow against the task poles (5–20 rad/s, Table A.5) so it does not fight the
task, fast enough to remove self-motion drift within a few seconds. Not in the thesis."""
DEFAULT_NULLSPACE_K1 = 2.0 * math.sqrt(DEFAULT_NULLSPACE_K0)
"""Null-space damping k₁ = 2√k₀ [1/s] (critical damping of the double pole at −√k₀)."""

# Every table and key a scenario file may contain (documentation order).
SCHEMA: dict[str, tuple[str, ...]] = {
    "robot": (
        "model",
        "tool_offset_m",
        "plant",
        "tau_ext_estimate_gain",
        "tau_ext_estimate_lag_s",
        "reduced_inertia",
    ),
    "path": ("points", "points_file", "teach_file", "select_tolerance_m", "flatten"),
    "rods": ("name", "base", "axis", "length_m", "radius_m", "turns"),
    "orientation": ("frame", "inclination_deg", "rope_plane"),
    "rope": ("anchor", "tension_N", "spool_radius_m"),
    "motion": (
        "v_max_m_s",
        "initial_offset_m",
        "t_controller_on_s",
        "t_spool_on_s",
        "t_traversal_s",
    ),
    "controller": (
        "pole_tangential",
        "pole_transversal",
        "pole_rotational",
        "nullspace_k0",
        "nullspace_k1",
        "setpoint_filter_pole",
        "orientation_feedforward",
    ),
    "sim": ("dt_s",),
    "faults": (
        "friction_coulomb_Nm",
        "friction_viscous_Nms_rad",
        "noise_q_rad",
        "noise_dq_rad_s",
        "tau_ext_bias_Nm",
        "tau_ext_noise_Nm",
        "mass_scale",
        "payload_kg",
        "delay_steps",
        "rope_break_s",
        "spool_torque_limit_Nm",
        "seed",
    ),
    "safety": (
        "max_path_distance_m",
        "torque_saturation_steps",
        "joint_velocity_ratio",
        "joint_position_margin_deg",
        "min_tension_ratio",
        "stop_ramp_s",
        "stop_hold_s",
        "stop_damping_1_s",
        "max_missed_cycles",
        "link_timeout_s",
    ),
}
TOP_LEVEL_KEYS = ("name", *SCHEMA)
_ALL_DOTTED = [f"{t}.{k}" for t, ks in SCHEMA.items() for k in ks]


# --------------------------------------------------------------------------- value helpers
def _ro(a: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A read-only float copy of ``a``."""
    out = np.array(a, dtype=float)
    if shape is not None and out.shape != shape:
        raise InvalidInputError(f"expected shape {shape}, got {out.shape}")
    out.flags.writeable = False
    return out


class _ArrayEq:
    """Equality and hashing for frozen dataclasses that hold numpy arrays."""

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in fields(self):  # type: ignore[arg-type]
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not (
                    isinstance(a, np.ndarray)
                    and isinstance(b, np.ndarray)
                    and a.shape == b.shape
                    and np.array_equal(a, b)
                ):
                    return False
            elif a != b:
                return False
        return True

    def __hash__(self) -> int:
        items = []
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            items.append((v.shape, v.tobytes()) if isinstance(v, np.ndarray) else v)
        return hash((type(self).__name__, *items))


# --------------------------------------------------------------------------- data model
@dataclass(frozen=True)
class RobotConfig:
    """The robot (``[robot]``).

    Attributes:
        model: robot model name, one of :data:`ROBOT_MODELS` (``"lwr4"``: KUKA LWR IV+).
        tool_offset_m: TCP (spool centre) offset from DH frame 7 along z₇ [m].
        plant: simulated plant, ``"rigid"`` or ``"flexible"`` (flexible joints, Eq. 2.56–2.61).
        tau_ext_estimate_gain: the robot's external-torque estimate (thesis §4.8, compensated in
            Eq. 3.49) is this multiple of the true external torque [-], in [0, 2]; 1 = exact,
            0 = no compensation.
        tau_ext_estimate_lag_s: time constant of the estimate's first-order lag [s], in [0, 1].
        reduced_inertia: the rigid plant is the arm with its joint-torque loop, which behaves
            like M + B̃ (Eq. 2.61, B̃ = I with B̃₂₂ = 0 as the thesis identified on the real arm),
            and the controllers use the same model (True, default); False: the bare link
            dynamics (3.1), as in the thesis' simulation. Ignored by the flexible plant, which
            has its own motor inertia.
    """

    model: str = "lwr4"
    tool_offset_m: float = 0.0
    plant: str = "rigid"
    tau_ext_estimate_gain: float = 1.0
    tau_ext_estimate_lag_s: float = 0.002
    reduced_inertia: bool = True


@dataclass(frozen=True, eq=False)
class PathConfig(_ArrayEq):
    """The desired path (``[path]``): exactly one of ``points``, ``points_file``, ``teach_file``.

    Attributes:
        points: inline path points [m], shape (N, 3), N ≥ 3, base frame, read-only; or None.
        points_file: CSV of path points (columns x, y, z [m]), absolute path; or None.
        teach_file: teach-in recording (CSV, columns t, x, y, z, SI), absolute path; or None.
        select_tolerance_m: teach-in point-selection tolerance [m] (used by
            :mod:`ropewind.path.teach`), > 0.
        flatten: half-open index ranges ``(start, stop)`` of the selected points whose z
            coordinates are set equal (thesis §4.4), i.e. ``points[start:stop, 2]``.
    """

    points: np.ndarray | None = None
    points_file: Path | None = None
    teach_file: Path | None = None
    select_tolerance_m: float = 0.004
    flatten: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        if self.points is not None:
            object.__setattr__(self, "points", _ro(self.points))
        for name in ("points_file", "teach_file"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, Path(v))
        object.__setattr__(self, "flatten", tuple((int(a), int(b)) for a, b in self.flatten))

    @property
    def source(self) -> str:
        """Which source the path comes from: ``"points"``, ``"points_file"`` or ``"teach_file"``."""
        for name in PATH_SOURCES:
            if getattr(self, name) is not None:
                return name
        return "none"


@dataclass(frozen=True, eq=False)
class Rod(_ArrayEq):
    """A cylindrical rod to wind around (one ``[[rods]]`` entry).

    Attributes:
        name: unique name.
        base: centre of the rod's base face [m], shape (3,), base frame, read-only.
        axis: unit vector from the base towards the free end, shape (3,), read-only.
        length_m: rod length [m], > 0.
        radius_m: rod radius [m], > 0.
        turns: number of rope turns to wind around it, ≥ 0.
    """

    name: str
    base: np.ndarray
    axis: np.ndarray
    length_m: float
    radius_m: float
    turns: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", _ro(self.base, (3,)))
        axis = np.array(self.axis, dtype=float)
        norm = float(np.linalg.norm(axis))
        if axis.shape != (3,) or not norm > 0.0 or not math.isfinite(norm):
            raise InvalidInputError(
                f"rod axis must be a finite non-zero 3-vector, got {self.axis!r}"
            )
        object.__setattr__(self, "axis", _ro(axis / norm))

    @property
    def tip(self) -> np.ndarray:
        """Centre of the free end face [m], shape (3,)."""
        return self.base + self.length_m * self.axis


@dataclass(frozen=True)
class OrientationConfig:
    """The spool orientation (``[orientation]``).

    Attributes:
        frame: moving frame the spool axis is derived from: ``"fs"`` (Frenet–Serret) or
            ``"pt"`` (parallel transport).
        inclination_deg: inclination of the spool vector (§4.5.3) [deg], in [0, 45].
        rope_plane: True (default): the rope-plane law (``ropewind.winding.rope_plane``): B_d
            normal to the rope leaving the spool, from §4.5.3 restated about the rods' axes;
            False: the thesis' law exactly (§4.5.3 about the base z axis), for the thesis'
            FS-vs-PT comparison.
    """

    frame: str = "fs"
    inclination_deg: float = 10.0
    rope_plane: bool = True

    @property
    def inclination_rad(self) -> float:
        """The inclination [rad]."""
        return math.radians(self.inclination_deg)


@dataclass(frozen=True, eq=False)
class RopeConfig(_ArrayEq):
    """The rope and the spool (``[rope]``).

    Attributes:
        anchor: fixed rope end [m], shape (3,), base frame, read-only.
        tension_N: desired rope tension F_rᵈ [N], in (0, 0.56 N·m / spool_radius_m].
        spool_radius_m: average spool radius r_a [m], > 0.
    """

    anchor: np.ndarray = field(default_factory=lambda: np.array([0.43, 0.44, -0.16]))
    tension_N: float = 6.0
    spool_radius_m: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "anchor", _ro(self.anchor, (3,)))

    @property
    def motor_torque_Nm(self) -> float:
        """Desired spool motor torque τ_mᵈ = r_a F_rᵈ [N·m] (Eq. 4.1)."""
        return self.spool_radius_m * self.tension_N  # Eq. (4.1)


@dataclass(frozen=True)
class MotionConfig:
    """Timing and speed of the run (``[motion]``); defaults from thesis §4.7.

    Attributes:
        v_max_m_s: rate limit of the desired arc length η₁ᵈ (max. path speed) [m/s].
        initial_offset_m: initial distance d₀ of the TCP from the path start [m].
        t_controller_on_s: time the path-following controller is switched on [s].
        t_spool_on_s: time the spool motor is switched on [s].
        t_traversal_s: time the traversal of the path starts [s].
    """

    v_max_m_s: float = 0.07
    initial_offset_m: float = 0.010
    t_controller_on_s: float = 2.0
    t_spool_on_s: float = 2.8
    t_traversal_s: float = 5.0


@dataclass(frozen=True)
class ControllerConfig:
    """Controller parameters (``[controller]``).

    Attributes:
        pole_tangential: double pole λ_η of the tangential error dynamics [rad/s], < 0.
        pole_transversal: double pole λ_ξ of the transversal error dynamics [rad/s], < 0.
        pole_rotational: double pole λ_r of the orientation error dynamics [rad/s], < 0.
        nullspace_k0: null-space stiffness on the joint error [1/s²], ≥ 0.
        nullspace_k1: null-space damping [1/s], ≥ 0.
        setpoint_filter_pole: triple pole of the setpoint filter (Eq. 4.21) [rad/s], < 0.
        orientation_feedforward: feed the desired angular velocity of the spool axis forward
            in the orientation law (3.59) (True, default), or use the thesis' law (False).
        defaulted_poles: names (``"tangential"``, ...) of the poles not given by the user and
            taken from thesis Table A.5 (simulation column of the chosen frame).
    """

    pole_tangential: float = THESIS_SIMULATION["fs"].tangential
    pole_transversal: float = THESIS_SIMULATION["fs"].transversal
    pole_rotational: float = THESIS_SIMULATION["fs"].rotational
    nullspace_k0: float = DEFAULT_NULLSPACE_K0
    nullspace_k1: float = DEFAULT_NULLSPACE_K1
    setpoint_filter_pole: float = DEFAULT_FILTER_POLE
    orientation_feedforward: bool = True
    defaulted_poles: frozenset[str] = frozenset()

    @property
    def poles(self) -> PoleSet:
        """The three poles as a :class:`~ropewind.control.poles.PoleSet`."""
        return PoleSet(self.pole_tangential, self.pole_transversal, self.pole_rotational)

    @property
    def poles_defaulted(self) -> bool:
        """True if all three poles were taken from thesis Table A.5."""
        return self.defaulted_poles == frozenset(POLE_NAMES)


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings (``[sim]``).

    Attributes:
        dt_s: sampling time of the controller and the simulation [s], in (0, 0.01].
    """

    dt_s: float = 0.001


@dataclass(frozen=True, eq=False)
class FaultsConfig(_ArrayEq):
    """Faults injected into the simulated robot (``[faults]``); all off by default.

    Attributes:
        friction_coulomb_Nm: Coulomb friction per joint [N m], shape (7,), ≥ 0 (a scalar in the
            file applies to every joint); smoothed as F_c·tanh(q̇/0.01 rad/s).
        friction_viscous_Nms_rad: viscous friction per joint [N m s/rad], shape (7,), ≥ 0.
        noise_q_rad: standard deviation of white noise on the measured q [rad], ≥ 0.
        noise_dq_rad_s: standard deviation of white noise on the measured q̇ [rad/s], ≥ 0.
        tau_ext_bias_Nm: constant bias of the external-torque estimate [N m], shape (7,).
        tau_ext_noise_Nm: standard deviation of white noise on the estimate [N m], ≥ 0.
        mass_scale: the plant's link masses and inertias are this multiple of the controller's
            model [-], in [0.5, 2].
        payload_kg: an extra point mass at the TCP of the plant only [kg], in [0, 10].
        delay_steps: control cycles between measurement and torque application, 0–10.
        rope_break_s: the rope breaks at this time [s] (tension lost), or None.
        spool_torque_limit_Nm: torque limit of the spool motor [N m], > 0 (thesis: 0.56).
        seed: seed of the noise generator.
    """

    friction_coulomb_Nm: np.ndarray = field(default_factory=lambda: _ro(np.zeros(7)))
    friction_viscous_Nms_rad: np.ndarray = field(default_factory=lambda: _ro(np.zeros(7)))
    noise_q_rad: float = 0.0
    noise_dq_rad_s: float = 0.0
    tau_ext_bias_Nm: np.ndarray = field(default_factory=lambda: _ro(np.zeros(7)))
    tau_ext_noise_Nm: float = 0.0
    mass_scale: float = 1.0
    payload_kg: float = 0.0
    delay_steps: int = 0
    rope_break_s: float | None = None
    spool_torque_limit_Nm: float = EC90_TORQUE_LIMIT_NM
    seed: int = 0


@dataclass(frozen=True)
class SafetyConfig:
    """The safety supervisor (``[safety]``): when to stop, and how.

    Attributes:
        max_path_distance_m: stop when the TCP is farther from the path [m] (thesis-scale
            deviations are < 1 mm; 20 mm means something is wrong), in (0, 0.5].
        torque_saturation_steps: stop when a torque command exceeds its limit (and is clipped)
            for this many consecutive cycles, ≥ 1.
        joint_velocity_ratio: stop when |q̇ᵢ| exceeds this fraction of its limit, in (0, 1].
        joint_position_margin_deg: stop when a joint comes this close to a limit [deg], ≥ 0.
        min_tension_ratio: after the spool motor is on, stop when the rope tension falls below
            this fraction of the set value (rope break, slack rope), in [0, 1].
        stop_ramp_s: the stop ramps the torque to damped gravity compensation over this [s].
        stop_hold_s: then holds for this long before the run ends [s].
        stop_damping_1_s: gain k of the hold, τ = g(q) − τ̂_ext − diag(M)(k q̇ + k²/4 (q − q_stop))
            [1/s], > 0.
        max_missed_cycles: on a real-time link (``ropewind execute``), stop when this many
            consecutive control cycles missed their deadline or their state, ≥ 1.
        link_timeout_s: on a real-time link, give up when no state has arrived for this long
            [s] (the robot holds by its own watchdog), in (0, 10].
    """

    max_path_distance_m: float = 0.02
    torque_saturation_steps: int = 50
    joint_velocity_ratio: float = 0.98
    joint_position_margin_deg: float = 1.0
    min_tension_ratio: float = 0.5
    stop_ramp_s: float = 0.2
    stop_hold_s: float = 1.0
    stop_damping_1_s: float = 10.0
    max_missed_cycles: int = 20
    link_timeout_s: float = 0.1


@dataclass(frozen=True, eq=False)
class Scenario(_ArrayEq):
    """A validated winding scenario. Build it with :func:`load_scenario` or :meth:`from_dict`.

    Attributes:
        name: scenario name.
        robot: the robot.
        path: the desired path (data, not yet a curve).
        rods: the rods, at least one.
        orientation: spool orientation settings.
        rope: rope and spool.
        motion: timing and speed.
        controller: controller gains.
        sim: simulation settings.
        faults: injected faults (simulation only).
        safety: the safety supervisor.
        source_file: the scenario file (absolute), or None for an in-memory scenario.
        base_dir: folder that relative file names were resolved against (absolute), or None
            (then the current working directory was used).
    """

    name: str
    robot: RobotConfig
    path: PathConfig
    rods: tuple[Rod, ...]
    orientation: OrientationConfig = OrientationConfig()
    rope: RopeConfig = field(default_factory=RopeConfig)
    motion: MotionConfig = MotionConfig()
    controller: ControllerConfig = ControllerConfig()
    sim: SimConfig = SimConfig()
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    safety: SafetyConfig = SafetyConfig()
    source_file: Path | None = None
    base_dir: Path | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        source_file: str | os.PathLike[str] | None = None,
        base_dir: str | os.PathLike[str] | None = None,
        *,
        check_files: bool = True,
    ) -> Scenario:
        """Validate a parsed scenario (as :func:`tomllib.load` returns it) and build it.

        Args:
            data: the scenario as nested dicts/lists of str, int, float, bool.
            source_file: the file it came from (used in error messages and as default
                ``base_dir``), or None.
            base_dir: folder for relative file names; default: the folder of ``source_file``,
                or the current working directory if both are None.
            check_files: check that the path files exist (default True).

        Returns:
            The validated scenario.

        Raises:
            ScenarioError: for any unknown key, wrong type or value out of range, naming the
                dotted key, the file and what is allowed.
        """
        src = None if source_file is None else Path(source_file).absolute()
        if base_dir is not None:
            bdir: Path | None = Path(base_dir).absolute()
        elif src is not None:
            bdir = src.parent
        else:
            bdir = None
        return _Parser(src, bdir, check_files).scenario(data)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-compatible dict; ``from_dict(to_dict())`` gives it back.

        File names are written relative to ``base_dir`` where possible, absolute otherwise.
        Poles taken from the thesis defaults are left out, so that they stay defaulted.
        """
        p = self.path
        path: dict[str, Any] = {}
        if p.points is not None:
            path["points"] = p.points.tolist()
        for name in ("points_file", "teach_file"):
            v = getattr(p, name)
            if v is not None:
                path[name] = self._relative(v)
        path["select_tolerance_m"] = p.select_tolerance_m
        if p.flatten:
            path["flatten"] = [list(r) for r in p.flatten]
        c = self.controller
        defaults = THESIS_SIMULATION[self.orientation.frame]
        controller: dict[str, Any] = {}
        for pn in POLE_NAMES:
            value = getattr(c, f"pole_{pn}")
            if not (pn in c.defaulted_poles and value == getattr(defaults, pn)):
                controller[f"pole_{pn}"] = value
        controller.update(
            nullspace_k0=c.nullspace_k0,
            nullspace_k1=c.nullspace_k1,
            setpoint_filter_pole=c.setpoint_filter_pole,
            orientation_feedforward=c.orientation_feedforward,
        )
        return {
            "name": self.name,
            "robot": dataclasses.asdict(self.robot),
            "path": path,
            "rods": [
                {
                    "name": r.name,
                    "base": r.base.tolist(),
                    "axis": r.axis.tolist(),
                    "length_m": r.length_m,
                    "radius_m": r.radius_m,
                    "turns": r.turns,
                }
                for r in self.rods
            ],
            "orientation": dataclasses.asdict(self.orientation),
            "rope": {
                "anchor": self.rope.anchor.tolist(),
                "tension_N": self.rope.tension_N,
                "spool_radius_m": self.rope.spool_radius_m,
            },
            "motion": dataclasses.asdict(self.motion),
            "controller": controller,
            "sim": dataclasses.asdict(self.sim),
            "faults": self._faults_dict(),
            "safety": dataclasses.asdict(self.safety),
        }

    def _faults_dict(self) -> dict[str, Any]:
        f = self.faults
        out: dict[str, Any] = {}
        for fl in fields(f):
            v = getattr(f, fl.name)
            if v is None:
                continue  # TOML has no null: an absent rope_break_s means "no break"
            out[fl.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    def _relative(self, p: Path) -> str:
        if self.base_dir is not None:
            try:
                return p.relative_to(self.base_dir).as_posix()
            except ValueError:
                pass
        return str(p)

    # ------------------------------------------------------------------ variants
    def replace(self, *, check_files: bool = False, **changes: Any) -> Scenario:
        """A validated copy with some fields replaced (like :func:`dataclasses.replace`).

        The copy is validated by a round trip through :meth:`to_dict`/:meth:`from_dict`, so it
        obeys every rule of a scenario file. To change the frame use :meth:`with_frame`, which
        also switches the defaulted poles.

        Args:
            check_files: also check that the path files exist.
            **changes: field name → new value (e.g. ``rope=RopeConfig(tension_N=4.0)``).

        Raises:
            ScenarioError: if the result is not a valid scenario.
        """
        new = dataclasses.replace(self, **changes)
        return Scenario.from_dict(
            new.to_dict(), new.source_file, new.base_dir, check_files=check_files
        )

    def _check_choice(self, what: str, value: str, allowed: Sequence[str], key: str) -> None:
        """Raise a ScenarioError (at ``key`` of this scenario's file) unless value is allowed."""
        if value not in allowed:
            raise ScenarioError(
                f"unknown {what} {value!r}; allowed: {', '.join(map(repr, allowed))}",
                self.source_file,
                key,
            )

    def with_plant(self, plant: str) -> Scenario:
        """The same scenario with another simulated plant (``"rigid"`` or ``"flexible"``).

        Raises:
            ScenarioError: for an unknown plant.
        """
        self._check_choice("plant", plant, PLANTS, "robot.plant")
        return dataclasses.replace(self, robot=dataclasses.replace(self.robot, plant=plant))

    def with_frame(self, frame: str) -> Scenario:
        """The same scenario with another orientation frame (``"fs"`` or ``"pt"``).

        Poles that were defaulted from thesis Table A.5 switch to the defaults of the new frame;
        poles the user gave stay as they are.

        Raises:
            ScenarioError: for an unknown frame.
        """
        self._check_choice("frame", frame, FRAMES, "orientation.frame")
        defaults = THESIS_SIMULATION[frame]
        poles = {f"pole_{pn}": getattr(defaults, pn) for pn in self.controller.defaulted_poles}
        return dataclasses.replace(
            self,
            orientation=dataclasses.replace(self.orientation, frame=frame),
            controller=dataclasses.replace(self.controller, **poles),
        )


# --------------------------------------------------------------------------- parser
def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _type_name(value: Any) -> str:
    return {
        bool: "boolean",
        int: "integer",
        float: "float",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool, unit: str) -> str:
    left = "(" if (lo is None or lo_open) else "["
    right = ")" if (hi is None or hi_open) else "]"
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{left}{a}, {b}{right}" + (f" {unit}" if unit else "")


class _Parser:
    """Validates one scenario dict; every error names ``file`` and the dotted key."""

    def __init__(self, source_file: Path | None, base_dir: Path | None, check_files: bool):
        self.file = source_file
        self.base_dir = base_dir
        self.check_files = check_files

    # ---------------------------------------------------------------- primitives
    def error(self, key: str | None, message: str) -> ScenarioError:
        return ScenarioError(message, self.file, key)

    def table(self, value: Any, key: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a table ([{key}]), got {_type_name(value)}")
        return value

    def check_keys(self, tbl: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        for k in tbl:
            if k in allowed:
                continue
            dotted = f"{prefix}.{k}" if prefix else str(k)
            where = f"[{prefix}]" if prefix else "the top level"
            hint = ""
            if isinstance(k, str):
                close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
                if close:
                    hint = f"; did you mean '{close[0]}'?"
                else:
                    other = [d for d in _ALL_DOTTED if d.split(".", 1)[1] == k]
                    other = other or difflib.get_close_matches(k, _ALL_DOTTED, n=1, cutoff=0.75)
                    if other:
                        hint = f"; did you mean '{other[0]}' (in another table)?"
            raise self.error(
                dotted,
                f"unknown key '{k}' in {where}{hint} Allowed keys: {', '.join(allowed)}",
            )

    def number(
        self,
        tbl: Mapping[str, Any],
        name: str,
        prefix: str,
        default: float | None,
        unit: str,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        key = f"{prefix}.{name}"
        allowed = _interval(lo, hi, lo_open, hi_open, unit)
        if name not in tbl:
            if default is None:
                raise self.error(key, f"is required; allowed: a number in {allowed}")
            return float(default)
        value = tbl[name]
        x = self.finite(value, key, f"a number in {allowed}")
        if (lo is not None and (x < lo or (lo_open and x == lo))) or (
            hi is not None and (x > hi or (hi_open and x == hi))
        ):
            raise self.error(key, f"value {x:g} {unit} is out of range; allowed: {allowed}")
        return x

    def finite(self, value: Any, key: str, allowed: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(
                key,
                f"must be a number, got {_type_name(value)} {_short(value)}; allowed: {allowed}",
            )
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise self.error(key, f"must be finite, got {_short(value)}; allowed: {allowed}")
        return x

    def integer(self, value: Any, key: str, allowed: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(
                key, f"must be an integer, got {_type_name(value)} {_short(value)}; {allowed}"
            )
        return int(value)

    def choice(
        self, tbl: Mapping[str, Any], name: str, prefix: str, default: str, allowed: tuple[str, ...]
    ) -> str:
        key = f"{prefix}.{name}"
        value = tbl.get(name, default)
        names = ", ".join(repr(a) for a in allowed)
        if not isinstance(value, str):
            raise self.error(
                key, f"must be a string, got {_type_name(value)} {_short(value)}; allowed: {names}"
            )
        if value not in allowed:
            close = difflib.get_close_matches(value.lower(), allowed, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise self.error(key, f"unknown value {_short(value)}{hint} Allowed: {names}")
        return value

    def boolean(self, tbl: Mapping[str, Any], name: str, prefix: str, default: bool) -> bool:
        value = tbl.get(name, default)
        if not isinstance(value, bool):
            raise self.error(
                f"{prefix}.{name}",
                f"must be true or false, got {_type_name(value)} {_short(value)}",
            )
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(
                key, f"must be a non-empty string, got {_type_name(value)} {_short(value)}"
            )
        return value

    def vec3(self, value: Any, key: str, unit: str) -> np.ndarray:
        allowed = f"an array of 3 finite numbers [{unit}]"
        if not isinstance(value, list | tuple) or len(value) != 3:
            raise self.error(key, f"must be {allowed}, got {_type_name(value)} {_short(value)}")
        return np.array([self.finite(v, key, allowed) for v in value])

    def file_path(self, value: Any, key: str) -> Path:
        text = self.string(value, key)
        if "\x00" in text:
            raise self.error(key, "file name must not contain NUL characters")
        p = Path(text).expanduser()
        if not p.is_absolute():
            base = self.base_dir if self.base_dir is not None else Path.cwd()
            p = base / p
        p = Path(os.path.normpath(p))
        if self.check_files:
            try:
                ok = p.is_file()
            except (OSError, ValueError):
                ok = False
            if not ok:
                rel = (
                    f" (relative names are resolved against {self.base_dir})"
                    if self.base_dir is not None
                    else " (relative names are resolved against the working directory)"
                )
                raise self.error(key, f"file not found: {p}{rel}; allowed: an existing file")
        return p

    # ---------------------------------------------------------------- tables
    def scenario(self, data: Any) -> Scenario:
        if not isinstance(data, Mapping):
            raise self.error(None, f"a scenario must be a table, got {_type_name(data)}")
        self.check_keys(data, TOP_LEVEL_KEYS, "")
        default_name = self.file.stem if self.file is not None else "scenario"
        name = self.string(data.get("name", default_name), "name")
        for required in ("path", "rods"):
            if required not in data:
                raise self.error(
                    required,
                    f"is required: give a [{required}] table"
                    if required == "path"
                    else "is required: give at least one [[rods]] table",
                )
        robot = self.robot(self.sub(data, "robot"))
        path = self.path(self.table(data["path"], "path"))
        rods = self.rods(data["rods"])
        orientation = self.orientation(self.sub(data, "orientation"))
        rope = self.rope(self.sub(data, "rope"))
        motion = self.motion(self.sub(data, "motion"))
        controller = self.controller(self.sub(data, "controller"), orientation.frame)
        sim = self.sim(self.sub(data, "sim"))
        faults = self.faults(self.sub(data, "faults"))
        safety = self.safety(self.sub(data, "safety"))
        return Scenario(
            name=name,
            robot=robot,
            path=path,
            rods=rods,
            orientation=orientation,
            rope=rope,
            motion=motion,
            controller=controller,
            sim=sim,
            faults=faults,
            safety=safety,
            source_file=self.file,
            base_dir=self.base_dir,
        )

    def sub(self, data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
        return self.table(data.get(name, {}), name)

    def robot(self, t: Mapping[str, Any]) -> RobotConfig:
        self.check_keys(t, SCHEMA["robot"], "robot")
        return RobotConfig(
            model=self.choice(t, "model", "robot", "lwr4", ROBOT_MODELS),
            tool_offset_m=self.number(t, "tool_offset_m", "robot", 0.0, "m", -0.5, 0.5),
            plant=self.choice(t, "plant", "robot", "rigid", PLANTS),
            tau_ext_estimate_gain=self.number(
                t, "tau_ext_estimate_gain", "robot", 1.0, "-", 0.0, 2.0
            ),
            tau_ext_estimate_lag_s=self.number(
                t, "tau_ext_estimate_lag_s", "robot", 0.002, "s", 0.0, 1.0
            ),
            reduced_inertia=self.boolean(t, "reduced_inertia", "robot", True),
        )

    def path(self, t: Mapping[str, Any]) -> PathConfig:
        self.check_keys(t, SCHEMA["path"], "path")
        given = [s for s in PATH_SOURCES if s in t]
        if len(given) != 1:
            what = "none" if not given else ", ".join(given)
            raise self.error(
                "path",
                f"give exactly one of points, points_file, teach_file (got {what})",
            )
        points = points_file = teach_file = None
        if "points" in t:
            points = self.points(t["points"])
        elif "points_file" in t:
            points_file = self.file_path(t["points_file"], "path.points_file")
        else:
            teach_file = self.file_path(t["teach_file"], "path.teach_file")
        tol = self.number(t, "select_tolerance_m", "path", 0.004, "m", 0.0, 0.1, lo_open=True)
        flatten = self.flatten(t.get("flatten", []), None if points is None else len(points))
        return PathConfig(points, points_file, teach_file, tol, flatten)

    def points(self, value: Any) -> np.ndarray:
        key = "path.points"
        allowed = "an array of N >= 3 points [x, y, z] of finite numbers [m]"
        if not isinstance(value, list | tuple) or len(value) < 3:
            n = len(value) if isinstance(value, list | tuple) else _type_name(value)
            raise self.error(key, f"must be {allowed}, got {n} {'points' if n != 1 else 'point'}")
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list | tuple) or len(row) != 3:
                raise self.error(key, f"point {i} must be [x, y, z], got {_short(row)}; {allowed}")
            rows.append([self.finite(v, key, f"point {i}: {allowed}") for v in row])
        return np.array(rows, dtype=float)

    def flatten(self, value: Any, n_points: int | None) -> tuple[tuple[int, int], ...]:
        key = "path.flatten"
        allowed = "an array of [start_index, stop_index] with 0 <= start < stop (half-open)"
        if not isinstance(value, list | tuple):
            raise self.error(key, f"must be {allowed}, got {_type_name(value)}")
        ranges: list[tuple[int, int]] = []
        for i, r in enumerate(value):
            if not isinstance(r, list | tuple) or len(r) != 2:
                raise self.error(
                    key, f"entry {i} must be [start, stop], got {_short(r)}; {allowed}"
                )
            a = self.integer(r[0], key, f"allowed: {allowed}")
            b = self.integer(r[1], key, f"allowed: {allowed}")
            if not 0 <= a < b:
                raise self.error(key, f"entry {i} = [{a}, {b}] is invalid; allowed: {allowed}")
            if n_points is not None and b > n_points:
                raise self.error(
                    key,
                    f"entry {i} = [{a}, {b}] exceeds the {n_points} inline points; "
                    f"allowed: stop <= {n_points}",
                )
            ranges.append((a, b))
        ordered = sorted(ranges)
        for (a0, b0), (a1, b1) in zip(ordered, ordered[1:], strict=False):
            if a1 < b0:
                raise self.error(
                    key, f"ranges [{a0}, {b0}] and [{a1}, {b1}] overlap; allowed: disjoint ranges"
                )
        return tuple(ranges)

    def rods(self, value: Any) -> tuple[Rod, ...]:
        if not isinstance(value, list | tuple) or not value:
            raise self.error("rods", "must be one or more [[rods]] tables")
        rods = []
        names: set[str] = set()
        for i, entry in enumerate(value):
            prefix = f"rods[{i}]"
            t = self.table(entry, prefix)
            self.check_keys(t, SCHEMA["rods"], prefix)
            name = self.string(t.get("name", f"rod{i + 1}"), f"{prefix}.name")
            if name in names:
                raise self.error(
                    f"{prefix}.name", f"duplicate rod name {name!r}; names must differ"
                )
            names.add(name)
            for req in ("base", "axis", "length_m", "radius_m"):
                if req not in t:
                    raise self.error(f"{prefix}.{req}", "is required for every rod")
            base = self.vec3(t["base"], f"{prefix}.base", "m")
            axis = self.vec3(t["axis"], f"{prefix}.axis", "-")
            norm = float(np.linalg.norm(axis))
            if not norm > 1e-12 or not math.isfinite(norm):
                raise self.error(f"{prefix}.axis", "must be a non-zero finite direction vector")
            rods.append(
                Rod(
                    name=name,
                    base=base,
                    axis=axis / norm,
                    length_m=self.number(t, "length_m", prefix, None, "m", 0.0, 5.0, lo_open=True),
                    radius_m=self.number(t, "radius_m", prefix, None, "m", 0.0, 0.5, lo_open=True),
                    turns=self.number(t, "turns", prefix, 1.0, "", 0.0, 1000.0),
                )
            )
        return tuple(rods)

    def orientation(self, t: Mapping[str, Any]) -> OrientationConfig:
        self.check_keys(t, SCHEMA["orientation"], "orientation")
        return OrientationConfig(
            frame=self.choice(t, "frame", "orientation", "fs", FRAMES),
            inclination_deg=self.number(t, "inclination_deg", "orientation", 10.0, "deg", 0, 45),
            rope_plane=self.boolean(t, "rope_plane", "orientation", True),
        )

    def rope(self, t: Mapping[str, Any]) -> RopeConfig:
        self.check_keys(t, SCHEMA["rope"], "rope")
        anchor = (
            self.vec3(t["anchor"], "rope.anchor", "m")
            if "anchor" in t
            else np.array([0.43, 0.44, -0.16])
        )
        r_a = self.number(t, "spool_radius_m", "rope", 0.03, "m", 0.0, 0.5, lo_open=True)
        f_max = EC90_TORQUE_LIMIT_NM / r_a  # inverse of Eq. (4.1)
        key = "rope.tension_N"
        allowed = (
            f"(0, {f_max:.4g}] N (the spool motor limit {EC90_TORQUE_LIMIT_NM} N m / "
            f"spool_radius_m {r_a:g} m = {f_max:.4g} N)"
        )
        tension = 6.0
        if "tension_N" in t:
            tension = self.finite(t["tension_N"], key, allowed)
        if not 0.0 < tension <= f_max:
            given = "" if "tension_N" in t else " (the default)"
            raise self.error(key, f"value {tension:g} N{given} is out of range; allowed: {allowed}")
        return RopeConfig(anchor=anchor, tension_N=tension, spool_radius_m=r_a)

    def motion(self, t: Mapping[str, Any]) -> MotionConfig:
        self.check_keys(t, SCHEMA["motion"], "motion")
        m = MotionConfig(
            v_max_m_s=self.number(t, "v_max_m_s", "motion", 0.07, "m/s", 0.0, 0.5, lo_open=True),
            initial_offset_m=self.number(t, "initial_offset_m", "motion", 0.010, "m", 0.0, 0.1),
            t_controller_on_s=self.number(t, "t_controller_on_s", "motion", 2.0, "s", 0.0),
            t_spool_on_s=self.number(t, "t_spool_on_s", "motion", 2.8, "s", 0.0),
            t_traversal_s=self.number(t, "t_traversal_s", "motion", 5.0, "s", 0.0),
        )
        if m.t_spool_on_s < m.t_controller_on_s:
            raise self.error(
                "motion.t_spool_on_s",
                f"{m.t_spool_on_s:g} s is before t_controller_on_s = {m.t_controller_on_s:g} s; "
                "allowed: t_controller_on_s <= t_spool_on_s <= t_traversal_s",
            )
        if m.t_traversal_s < m.t_spool_on_s:
            raise self.error(
                "motion.t_traversal_s",
                f"{m.t_traversal_s:g} s is before t_spool_on_s = {m.t_spool_on_s:g} s; "
                "allowed: t_controller_on_s <= t_spool_on_s <= t_traversal_s",
            )
        return m

    def controller(self, t: Mapping[str, Any], frame: str) -> ControllerConfig:
        self.check_keys(t, SCHEMA["controller"], "controller")
        defaults = THESIS_SIMULATION[frame]
        poles: dict[str, float] = {}
        defaulted = set()
        for pn in POLE_NAMES:
            name = f"pole_{pn}"
            if name not in t:
                defaulted.add(pn)
            poles[name] = self.number(
                t, name, "controller", getattr(defaults, pn), "rad/s", None, 0.0, hi_open=True
            )
        k0 = self.number(t, "nullspace_k0", "controller", DEFAULT_NULLSPACE_K0, "1/s^2", 0.0)
        k1 = self.number(
            t, "nullspace_k1", "controller", 2.0 * math.sqrt(k0), "1/s", 0.0
        )  # default: critical damping of the null-space error dynamics
        fp = self.number(
            t,
            "setpoint_filter_pole",
            "controller",
            DEFAULT_FILTER_POLE,
            "rad/s",
            None,
            0.0,
            hi_open=True,
        )
        return ControllerConfig(
            **poles,
            nullspace_k0=k0,
            nullspace_k1=k1,
            setpoint_filter_pole=fp,
            orientation_feedforward=self.boolean(t, "orientation_feedforward", "controller", True),
            defaulted_poles=frozenset(defaulted),
        )

    def per_joint(self, t: Mapping[str, Any], name: str, unit: str, lo: float | None) -> np.ndarray:
        """A number for every joint, or one list of 7 numbers (``[faults]``)."""
        key = f"faults.{name}"
        value = t.get(name, 0.0)
        allowed = f"a number or a list of 7 numbers [{unit}]" + ("" if lo is None else " >= 0")
        vals = value if isinstance(value, list) else [value] * 7
        if len(vals) != 7:
            raise self.error(key, f"has {len(vals)} entries; allowed: {allowed}")
        out = np.array([self.finite(v, key, allowed) for v in vals])
        if lo is not None and np.any(out < lo):
            raise self.error(key, f"must not be negative; allowed: {allowed}")
        return _ro(out)

    def faults(self, t: Mapping[str, Any]) -> FaultsConfig:
        self.check_keys(t, SCHEMA["faults"], "faults")
        f = "faults"
        delay = self.integer(t.get("delay_steps", 0), "faults.delay_steps", "allowed: 0 to 10")
        if not 0 <= delay <= 10:
            raise self.error("faults.delay_steps", f"value {delay} out of range; allowed: 0 to 10")
        seed = self.integer(t.get("seed", 0), "faults.seed", "allowed: an integer >= 0")
        if seed < 0:
            raise self.error("faults.seed", "must be >= 0")
        rb = None
        if "rope_break_s" in t:
            rb = self.number(t, "rope_break_s", f, None, "s", 0.0, None)
        return FaultsConfig(
            friction_coulomb_Nm=self.per_joint(t, "friction_coulomb_Nm", "N m", 0.0),
            friction_viscous_Nms_rad=self.per_joint(
                t, "friction_viscous_Nms_rad", "N m s/rad", 0.0
            ),
            noise_q_rad=self.number(t, "noise_q_rad", f, 0.0, "rad", 0.0, 0.1),
            noise_dq_rad_s=self.number(t, "noise_dq_rad_s", f, 0.0, "rad/s", 0.0, 1.0),
            tau_ext_bias_Nm=self.per_joint(t, "tau_ext_bias_Nm", "N m", None),
            tau_ext_noise_Nm=self.number(t, "tau_ext_noise_Nm", f, 0.0, "N m", 0.0, 50.0),
            mass_scale=self.number(t, "mass_scale", f, 1.0, "-", 0.5, 2.0),
            payload_kg=self.number(t, "payload_kg", f, 0.0, "kg", 0.0, 10.0),
            delay_steps=delay,
            rope_break_s=rb,
            spool_torque_limit_Nm=self.number(
                t, "spool_torque_limit_Nm", f, EC90_TORQUE_LIMIT_NM, "N m", 0.0, 10.0,
                lo_open=True,
            ),
            seed=seed,
        )  # fmt: skip

    def safety(self, t: Mapping[str, Any]) -> SafetyConfig:
        self.check_keys(t, SCHEMA["safety"], "safety")
        f = "safety"
        steps = self.integer(
            t.get("torque_saturation_steps", 50), "safety.torque_saturation_steps",
            "allowed: an integer >= 1",
        )  # fmt: skip
        if steps < 1:
            raise self.error("safety.torque_saturation_steps", "must be >= 1")
        missed = self.integer(
            t.get("max_missed_cycles", 20), "safety.max_missed_cycles", "allowed: an integer >= 1"
        )
        if missed < 1:
            raise self.error("safety.max_missed_cycles", "must be >= 1")
        return SafetyConfig(
            max_path_distance_m=self.number(t, "max_path_distance_m", f, 0.02, "m", 0.0, 0.5,
                                            lo_open=True),
            torque_saturation_steps=steps,
            joint_velocity_ratio=self.number(t, "joint_velocity_ratio", f, 0.98, "-", 0.0, 1.0,
                                             lo_open=True),
            joint_position_margin_deg=self.number(t, "joint_position_margin_deg", f, 1.0, "deg",
                                                  0.0, 30.0),
            min_tension_ratio=self.number(t, "min_tension_ratio", f, 0.5, "-", 0.0, 1.0),
            stop_ramp_s=self.number(t, "stop_ramp_s", f, 0.2, "s", 0.0, 5.0),
            stop_hold_s=self.number(t, "stop_hold_s", f, 1.0, "s", 0.0, 60.0),
            stop_damping_1_s=self.number(t, "stop_damping_1_s", f, 10.0, "1/s", 0.0, 1000.0,
                                         lo_open=True),
            max_missed_cycles=missed,
            link_timeout_s=self.number(t, "link_timeout_s", f, 0.1, "s", 0.0, 10.0,
                                       lo_open=True),
        )  # fmt: skip

    def sim(self, t: Mapping[str, Any]) -> SimConfig:
        self.check_keys(t, SCHEMA["sim"], "sim")
        return SimConfig(dt_s=self.number(t, "dt_s", "sim", 0.001, "s", 0.0, 0.01, lo_open=True))


# --------------------------------------------------------------------------- entry points
def load_scenario(path: str | os.PathLike[str], *, check_files: bool = True) -> Scenario:
    """Read and validate a scenario TOML file.

    Args:
        path: the scenario file. Relative file names inside it are resolved against its folder.
        check_files: check that the path files it names exist (default True).

    Returns:
        The validated scenario.

    Raises:
        ScenarioError: if the file cannot be read, is not valid TOML, or is not a valid scenario.
    """
    p = Path(path).absolute()
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ScenarioError(f"cannot read the scenario file: {exc.strerror or exc}", p) from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"not a valid TOML file: {exc}", p) from exc
    return Scenario.from_dict(data, source_file=p, check_files=check_files)


def default_scenario(*, check_files: bool = True) -> Scenario:
    """The three-rod scenario of thesis Fig. 4.1 (``ropewind/scenarios/three_rods.toml``).

    Args:
        check_files: check that its teach-in file ``three_rods_teach.csv`` exists.
    """
    res = importlib.resources.files("ropewind") / "scenarios" / "three_rods.toml"
    with importlib.resources.as_file(res) as p:
        return load_scenario(p, check_files=check_files)
