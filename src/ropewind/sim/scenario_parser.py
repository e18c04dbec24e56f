"""Reading a parsed scenario file (nested dicts, as :func:`tomllib.load` returns them).

The tables are the declared dataclasses (:mod:`ropewind.sim.config`,
:mod:`ropewind.control.config`); they validate their values themselves. This module adds what
only a file has: unknown keys (with a "did you mean" hint), required tables and keys, file
names resolved against the scenario's folder (and checked to exist), defaults that depend on
other tables (the poles of Table A.5 follow ``orientation.frame``), and the file in every error.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ropewind.config import (
    KeyValueError,
    keys_of,
    non_empty_string,
    table_keys,
    type_name,
    unknown_key_hint,
)
from ropewind.control.config import POLE_NAMES, nullspace_damping
from ropewind.control.poles import THESIS_SIMULATION
from ropewind.sim.config import TABLES

__all__ = ["ScenarioParser", "SCHEMA", "TOP_LEVEL_KEYS"]

#: Every table and key a scenario file may contain (documentation order).
SCHEMA: dict[str, tuple[str, ...]] = {name: table_keys(cls) for name, cls in TABLES.items()}
TOP_LEVEL_KEYS = ("name", *SCHEMA)
_ALL_DOTTED = [f"{t}.{k}" for t, ks in SCHEMA.items() for k in ks]
_ROD_REQUIRED = ("base", "axis", "length_m", "radius_m")


class ScenarioParser:
    """Validates one scenario dict; every error names ``source_file`` and the dotted key.

    Args:
        source_file: the scenario file (absolute) or None.
        base_dir: folder for relative file names, or None (the working directory).
        check_files: check that the path files exist.
    """

    def __init__(self, source_file: Path | None, base_dir: Path | None, check_files: bool):
        self.file = source_file
        self.base_dir = base_dir
        self.check_files = check_files

    # ---------------------------------------------------------------- primitives
    def error(self, key: str | None, message: str) -> KeyValueError:
        return KeyValueError(message, self.file, key)

    def table(self, value: Any, key: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.error(key, f"must be a table ([{key}]), got {type_name(value)}")
        return value

    def sub(self, data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
        return self.table(data.get(name, {}), name)

    def check_keys(self, tbl: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        for k in tbl:
            if k in allowed:
                continue
            dotted = f"{prefix}.{k}" if prefix else str(k)
            where = f"[{prefix}]" if prefix else "the top level"
            hint = unknown_key_hint(k, allowed, _ALL_DOTTED)
            raise self.error(
                dotted, f"unknown key '{k}' in {where}{hint} Allowed keys: {', '.join(allowed)}"
            )

    def build(self, cls: Any, t: Mapping[str, Any], prefix: str, **given: Any) -> Any:
        """The table ``cls`` from the file's table ``t`` (keys written under ``prefix``):
        unknown keys rejected, the dataclass validates the values; ``given``: values the file
        does not hold (derived defaults)."""
        keys = table_keys(cls)
        self.check_keys(t, keys, prefix)
        try:
            return cls(**{**given, **keys_of(t, keys)})
        except KeyValueError as exc:
            raise self.rekeyed(exc, cls.TABLE, prefix) from None

    def rekeyed(self, exc: KeyValueError, table: str, prefix: str) -> KeyValueError:
        """``exc`` with this file, its key written as in the file (``rods[1].axis``)."""
        key = exc.key
        if key is not None and key.startswith(table) and prefix != table:
            key = prefix + key[len(table) :]
        return self.error(key, exc.message)

    def file_path(self, value: Path, key: str) -> Path:
        """A file name of the file, resolved against ``base_dir`` (and checked to exist)."""
        p = value.expanduser()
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
    def parts(self, data: Any) -> dict[str, Any]:
        """The keyword arguments of ``Scenario`` (name, the tables, source_file, base_dir)."""
        if not isinstance(data, Mapping):
            raise self.error(None, f"a scenario must be a table, got {type_name(data)}")
        self.check_keys(data, TOP_LEVEL_KEYS, "")
        default_name = self.file.stem if self.file is not None else "scenario"
        try:
            name = non_empty_string(data.get("name", default_name), "name")
        except KeyValueError as exc:
            raise self.error(exc.key, exc.message) from None
        for required in ("path", "rods"):
            if required not in data:
                raise self.error(
                    required,
                    f"is required: give a [{required}] table"
                    if required == "path"
                    else "is required: give at least one [[rods]] table",
                )
        parts: dict[str, Any] = {"name": name}
        for table, cls in TABLES.items():  # in documentation order, which errors follow
            if table == "path":
                parts[table] = self.path(self.table(data["path"], "path"))
            elif table == "robot":
                parts[table] = self.robot(self.sub(data, table))
            elif table == "rods":
                parts[table] = self.rods(data["rods"])
            elif table == "controller":
                frame = parts["orientation"].frame
                parts[table] = self.controller(self.sub(data, table), frame)
            else:
                parts[table] = self.build(cls, self.sub(data, table), table)
        return {**parts, "source_file": self.file, "base_dir": self.base_dir}

    def robot(self, t: Mapping[str, Any]) -> Any:
        """``[robot]``: the ``urdf`` file resolved against the scenario's folder (and checked
        to exist); its content is checked when the robot is built (``sim.setup.robot_for``)."""
        rc = self.build(TABLES["robot"], t, "robot")
        if rc.urdf is None:
            return rc
        return dataclasses.replace(rc, urdf=self.file_path(rc.urdf, "robot.urdf"))

    def path(self, t: Mapping[str, Any]) -> Any:
        pc = self.build(TABLES["path"], t, "path")
        files = {
            name: self.file_path(getattr(pc, name), f"path.{name}")
            for name in ("points_file", "teach_file")
            if getattr(pc, name) is not None
        }
        return dataclasses.replace(pc, **files) if files else pc

    def rods(self, value: Any) -> tuple[Any, ...]:
        if not isinstance(value, list | tuple) or not value:
            raise self.error("rods", "must be one or more [[rods]] tables")
        rod_cls = TABLES["rods"]
        rods: list[Any] = []
        for i, entry in enumerate(value):
            prefix = f"rods[{i}]"
            t = self.table(entry, prefix)
            self.check_keys(t, SCHEMA["rods"], prefix)
            for req in _ROD_REQUIRED:
                if req not in t:
                    raise self.error(f"{prefix}.{req}", "is required for every rod")
            rod = self.build(rod_cls, t, prefix, name=f"rod{i + 1}")
            if any(r.name == rod.name for r in rods):
                raise self.error(
                    f"{prefix}.name", f"duplicate rod name {rod.name!r}; names must differ"
                )
            rods.append(rod)
        return tuple(rods)

    def controller(self, t: Mapping[str, Any], frame: str) -> Any:
        """``[controller]``: poles not given come from thesis Table A.5 for ``frame``; k₁ not
        given is the critical damping 2√k₀ of the given k₀."""
        defaults = THESIS_SIMULATION[frame]
        defaulted = frozenset(pn for pn in POLE_NAMES if f"pole_{pn}" not in t)
        poles = {f"pole_{pn}": getattr(defaults, pn) for pn in defaulted}
        c = self.build(TABLES["controller"], t, "controller", **poles, defaulted_poles=defaulted)
        if "nullspace_k1" not in t:
            c = dataclasses.replace(c, nullspace_k1=nullspace_damping(c.nullspace_k0))
        return c
