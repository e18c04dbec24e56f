"""Scenario files: the TOML description of one winding task (robot, path, rods, rope, timing).

A scenario file is a user-facing contract; its format is documented key by key in
``docs/scenario.md``, whose tables are generated from the declaration of each key
(:mod:`ropewind.sim.config`, :mod:`ropewind.control.config`; :mod:`ropewind.sim.scenario_doc`
writes them). It is read with the standard library's :mod:`tomllib` and validated completely by
:func:`load_scenario` / :meth:`Scenario.from_dict` -- before anything runs. Every problem raises
:class:`~ropewind.exceptions.ScenarioError` naming the file, the dotted key (e.g.
``rope.tension_N``) and what is allowed; a misspelled key gets a "did you mean" hint.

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
import importlib.resources
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ropewind.config import ArrayEq, KeyValueError, config_to_dict
from ropewind.control.config import (
    DEFAULT_NULLSPACE_K0,
    DEFAULT_NULLSPACE_K1,
    POLE_NAMES,
    ControllerConfig,
    SafetyConfig,
)
from ropewind.control.poles import THESIS_SIMULATION
from ropewind.exceptions import ScenarioError
from ropewind.sim.config import (
    FRAMES,
    PATH_SOURCES,
    PLAN_ONLY_ROD_KEYS,
    PLANTS,
    ROBOT_MODELS,
    TABLES,
    FaultsConfig,
    MotionConfig,
    OrientationConfig,
    PathConfig,
    RobotConfig,
    Rod,
    RopeConfig,
    SimConfig,
)
from ropewind.sim.scenario_parser import SCHEMA, TOP_LEVEL_KEYS, ScenarioParser

__all__ = [
    "ControllerConfig",
    "DEFAULT_NULLSPACE_K0",
    "DEFAULT_NULLSPACE_K1",
    "FRAMES",
    "FaultsConfig",
    "MotionConfig",
    "OrientationConfig",
    "PATH_SOURCES",
    "PLANTS",
    "POLE_NAMES",
    "PathConfig",
    "ROBOT_MODELS",
    "RobotConfig",
    "Rod",
    "RopeConfig",
    "SCHEMA",
    "SafetyConfig",
    "Scenario",
    "SimConfig",
    "TOP_LEVEL_KEYS",
    "default_scenario",
    "load_scenario",
]


@dataclass(frozen=True, eq=False)
class Scenario(ArrayEq):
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

    def __post_init__(self) -> None:
        if self.path.plan is None:  # the rods' planner keys would be ignored: refuse them
            for i, rod in enumerate(self.rods):
                for k in PLAN_ONLY_ROD_KEYS:
                    if getattr(rod, k) is not None:
                        raise KeyValueError(
                            f'is read by the planner only; allowed with [path] plan = "rods" '
                            f"(this path comes from {self.path.source})",
                            self.source_file,
                            f"rods[{i}].{k}",
                        )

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
        return cls(**ScenarioParser(src, bdir, check_files).parts(data))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-compatible dict; ``from_dict(to_dict())`` gives it back.

        File names are written relative to ``base_dir`` where possible, absolute otherwise.
        Poles taken from the thesis defaults are left out, so that they stay defaulted.
        """
        tables: dict[str, Any] = {"name": self.name}
        for name in TABLES:
            value = getattr(self, name)
            if name == "rods":
                tables[name] = [config_to_dict(r) for r in value]
            else:
                tables[name] = config_to_dict(value, self._relative)
        c = self.controller
        defaults = THESIS_SIMULATION[self.orientation.frame]
        for pn in c.defaulted_poles:
            if getattr(c, f"pole_{pn}") == getattr(defaults, pn):
                del tables["controller"][f"pole_{pn}"]
        return tables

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

    def _replaced(self, part: Any, **changes: Any) -> Any:
        """``dataclasses.replace(part, **changes)``; a wrong value raises a ScenarioError that
        names this scenario's file (the part's own validation says what is allowed)."""
        try:
            return dataclasses.replace(part, **changes)
        except KeyValueError as exc:
            raise KeyValueError(exc.message, self.source_file, exc.key) from None

    def with_plant(self, plant: str) -> Scenario:
        """The same scenario with another simulated plant (``"rigid"`` or ``"flexible"``).

        Raises:
            ScenarioError: for an unknown plant.
        """
        return dataclasses.replace(self, robot=self._replaced(self.robot, plant=plant))

    def with_frame(self, frame: str) -> Scenario:
        """The same scenario with another orientation frame (``"fs"`` or ``"pt"``).

        Poles that were defaulted from thesis Table A.5 switch to the defaults of the new frame;
        poles the user gave stay as they are.

        Raises:
            ScenarioError: for an unknown frame.
        """
        orientation = self._replaced(self.orientation, frame=frame)
        defaults = THESIS_SIMULATION[frame]
        poles = {f"pole_{pn}": getattr(defaults, pn) for pn in self.controller.defaulted_poles}
        return dataclasses.replace(
            self, orientation=orientation, controller=dataclasses.replace(self.controller, **poles)
        )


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
