"""The sweep file (TOML): which scenario, which keys vary and how, and the samples it draws.

A sweep file names a base scenario, the frames, a seed and the scenario keys to vary::

    scenario = "default"            # or a scenario file, relative to this file
    samples = 200
    seed = 7
    frames = ["fs", "pt"]
    t_end_s = 20.0                  # optional: truncated runs for quick sweeps
    [vary]                          # dotted scenario keys
    "rope.tension_N" = { uniform = [4.0, 7.0] }
    "faults.mass_scale" = { normal = [1.0, 0.03] }
    "motion.v_max_m_s" = { choice = [0.05, 0.07] }
    "rods[0].base" = { jitter_m = 0.005 }

:func:`load_sweep` validates it completely before anything runs: every varied key must be a key
of the scenario format (``docs/scenario.md``), every value a distribution can give (the ends of a
``uniform``, each ``choice`` and ``grid`` value) and every value actually drawn must make a valid
scenario; each problem is a :class:`~ropewind.exceptions.ScenarioError` naming the sweep file,
the key and what is allowed. The samples are a pure function of the file and its seed: all are
drawn up front with ``numpy.random.default_rng(seed)``, key by key in the file's order, one row
per sample (:attr:`SweepSpec.values`), so any backend runs the same scenarios.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.config import VEC3, KeyValueError, short_repr, type_name, unknown_key_hint
from ropewind.exceptions import ScenarioError
from ropewind.sim.config import FRAMES, TABLES
from ropewind.sim.scenario import SCHEMA, Scenario, default_scenario, load_scenario
from ropewind.sim.summary import jsonable

__all__ = [
    "DISTRIBUTIONS",
    "SWEEP_KEYS",
    "SweepSpec",
    "Variation",
    "format_value",
    "load_sweep",
    "sweep_from_dict",
]

#: The distributions of a varied key, as written in the file.
DISTRIBUTIONS = ("uniform", "normal", "choice", "grid", "jitter_m")
#: The top-level keys of a sweep file.
SWEEP_KEYS = ("scenario", "samples", "seed", "frames", "t_end_s", "vary")
#: At most this many samples (a sweep is drawn and validated up front).
MAX_SAMPLES = 100_000

_KEY = re.compile(
    r"^(?P<table>[a-z_]+)(?:\[(?P<index>\d+)\])?\.(?P<name>[A-Za-z0-9_]+)"
    r"(?:\[(?P<element>\d+)\])?$"
)
_ALL_DOTTED = [f"{t}.{k}" for t, ks in SCHEMA.items() for k in ks]
KeyPath = tuple[str, int | None, str, int | None]
"""(table, rod index or None, key name, vector element or None)."""
_KEY_FORMS = (
    "write table.key (rope.tension_N), rods[i].key (rods[0].base) or table.key[j] for one "
    "element of a vector (faults.friction_coulomb_Nm[1])"
)


@dataclass(frozen=True)
class Variation:
    """One varied scenario key and its distribution.

    Attributes:
        key: the dotted scenario key as written in the file (``rods[0].base``).
        distribution: one of :data:`DISTRIBUTIONS`.
        params: ``uniform``: (low, high); ``normal``: (mean, standard deviation); ``choice``,
            ``grid``: the values; ``jitter_m``: (radius [m],). Units are the key's.
        path: where the key lives in :meth:`Scenario.to_dict`: table, rod index or None, key
            name, vector element or None.
    """

    key: str
    distribution: str
    params: tuple[Any, ...]
    path: KeyPath

    def describe(self) -> str:
        """The distribution as written in the file (``uniform = [4.0, 7.0]``)."""
        p = self.params[0] if self.distribution == "jitter_m" else list(self.params)
        return f"{self.distribution} = {json.dumps(jsonable(p))}"


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep: the base scenario, the variations and every sample drawn.

    Attributes:
        source_file: the sweep file (absolute), or None for an in-memory sweep.
        sha256: SHA-256 of the file's bytes (of the canonical JSON of the dict without a file);
            a resumed sweep must have the same.
        scenario_ref: ``"default"`` or the scenario file as written in the sweep file.
        scenario: the base scenario.
        scenario_sha256: SHA-256 of the base scenario's canonical ``to_dict`` JSON.
        samples: the number of samples.
        seed: the seed of ``numpy.random.default_rng``.
        frames: the frames every sample runs with (``"fs"``, ``"pt"``).
        t_end_s: every run stops at this time [s], or None for whole runs.
        vary: the variations, in the file's order.
        values: one row per sample, one value per variation (JSON types: float, int, str,
            bool, lists).
        scenarios: the scenario of each sample (the base with the sample's values).
    """

    source_file: Path | None
    sha256: str
    scenario_ref: str
    scenario: Scenario
    scenario_sha256: str
    samples: int
    seed: int
    frames: tuple[str, ...]
    t_end_s: float | None
    vary: tuple[Variation, ...]
    values: tuple[tuple[Any, ...], ...]
    scenarios: tuple[Scenario, ...]

    @property
    def keys(self) -> tuple[str, ...]:
        """The varied keys, in the file's order (the columns of ``results.csv``)."""
        return tuple(v.key for v in self.vary)

    @property
    def runs(self) -> int:
        """samples x frames."""
        return self.samples * len(self.frames)

    def base_value(self, key: str) -> Any:
        """The base scenario's own value of the varied ``key`` (the centre of a ``jitter_m``).

        Raises:
            KeyError: ``key`` is not varied.
        """
        for v in self.vary:
            if v.key == key:
                return _get(self.scenario.to_dict(), v.path)
        raise KeyError(f"{key!r} is not a varied key; varied: {', '.join(self.keys)}")


def format_value(value: Any) -> str:
    """A sampled value as written in ``results.csv``: floats exactly (``repr``), vectors as
    JSON lists, booleans as ``true``/``false``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return json.dumps(jsonable(value))
    return str(value)


# --------------------------------------------------------------------------- entry points
def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep file and draw its samples.

    Args:
        path: the sweep file (TOML). A scenario file named in it is relative to its folder.

    Returns:
        The :class:`SweepSpec`.

    Raises:
        ScenarioError: the file cannot be read, is not TOML, or any key, distribution or drawn
            value is not allowed (the message names the file, the key and what is allowed).
    """
    p = Path(path).absolute()
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"cannot read the sweep file: {exc.strerror or exc}", p) from exc
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"not a valid TOML file: {exc}", p) from exc
    return sweep_from_dict(data, p, sha256=hashlib.sha256(raw).hexdigest())


def sweep_from_dict(
    data: Mapping[str, Any],
    source_file: str | os.PathLike[str] | None = None,
    *,
    sha256: str | None = None,
) -> SweepSpec:
    """Validate a parsed sweep file (as :func:`tomllib.load` returns it) and draw its samples.

    Args:
        data: the sweep as nested dicts and lists.
        source_file: the file it came from (error messages; a scenario file is relative to its
            folder, else to the working directory), or None.
        sha256: the hash of the file's bytes; default: of the canonical JSON of ``data``.

    Raises:
        ScenarioError: as :func:`load_sweep`.
    """
    src = None if source_file is None else Path(source_file).absolute()
    return _SweepParser(src).parse(data, sha256)


# --------------------------------------------------------------------------- the parser
class _SweepParser:
    """Validates one sweep dict; every error names the sweep file and the key."""

    def __init__(self, file: Path | None) -> None:
        self.file = file

    def error(self, key: str | None, message: str) -> ScenarioError:
        return ScenarioError(message, self.file, key)

    def parse(self, data: Any, sha256: str | None) -> SweepSpec:
        if not isinstance(data, Mapping):
            raise self.error(None, f"a sweep must be a table, got {type_name(data)}")
        for k in data:
            if k not in SWEEP_KEYS:
                hint = unknown_key_hint(k, SWEEP_KEYS, [])
                raise self.error(str(k), f"unknown key{hint} Allowed keys: {', '.join(SWEEP_KEYS)}")
        ref, base = self.scenario(data.get("scenario", "default"))
        seed = self.integer(data, "seed", 0, 2**63 - 1, required=True)
        frames = self.frames(data.get("frames", list(FRAMES)))
        t_end = data.get("t_end_s")
        if t_end is not None and not (_real(t_end) and math.isfinite(t_end) and t_end > 0):
            raise self.error("t_end_s", f"must be a finite number > 0 [s], got {short_repr(t_end)}")
        vary_t = data.get("vary")
        if not isinstance(vary_t, Mapping) or not vary_t:
            raise self.error(
                "vary",
                "is required: a [vary] table with at least one dotted scenario key, e.g. "
                '"rope.tension_N" = { uniform = [4.0, 7.0] }',
            )
        base_dict = base.to_dict()
        vary = tuple(self.variation(k, v, base, base_dict) for k, v in vary_t.items())
        samples = self.samples(data, vary)
        values = _draw(vary, samples, seed, base_dict)
        scenarios = tuple(self.sample_scenario(base, base_dict, vary, row, i)
                          for i, row in enumerate(values))  # fmt: skip
        if sha256 is None:
            sha256 = hashlib.sha256(_canonical(data).encode()).hexdigest()
        return SweepSpec(
            source_file=self.file,
            sha256=sha256,
            scenario_ref=ref,
            scenario=base,
            scenario_sha256=hashlib.sha256(_canonical(base_dict).encode()).hexdigest(),
            samples=samples,
            seed=seed,
            frames=frames,
            t_end_s=None if t_end is None else float(t_end),
            vary=vary,
            values=values,
            scenarios=scenarios,
        )

    # ---------------------------------------------------------------- top-level keys
    def scenario(self, ref: Any) -> tuple[str, Scenario]:
        if not isinstance(ref, str) or not ref:
            raise self.error(
                "scenario",
                f'must be "default" or a scenario file (relative to the sweep file), got '
                f"{short_repr(ref)}",
            )
        if ref == "default":
            return ref, default_scenario()
        p = Path(ref).expanduser()
        if not p.is_absolute():
            p = (self.file.parent if self.file is not None else Path.cwd()) / p
        if not p.is_file():
            raise self.error(
                "scenario",
                f"scenario file not found: {p} (relative names are resolved against the sweep "
                'file\'s folder); allowed: "default" or an existing scenario file',
            )
        return ref, load_scenario(p)

    def integer(self, data: Mapping[str, Any], key: str, lo: int, hi: int,
                required: bool = False) -> int:  # fmt: skip
        value = data.get(key)
        if value is None and required:
            raise self.error(key, f"is required: an integer in {lo}..{hi}")
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise self.error(key, f"must be an integer in {lo}..{hi}, got {short_repr(value)}")
        return value

    def frames(self, value: Any) -> tuple[str, ...]:
        ok = (
            isinstance(value, list)
            and value
            and all(isinstance(f, str) and f in FRAMES for f in value)
            and len(set(value)) == len(value)
        )
        if not ok:
            raise self.error(
                "frames",
                f"must be a non-empty list of distinct frames out of {list(FRAMES)}, got "
                f"{short_repr(value)}",
            )
        return tuple(value)

    def samples(self, data: Mapping[str, Any], vary: Sequence[Variation]) -> int:
        """``samples``; with grids, the number of grid points G: alone, the grid's size (the
        key may be left out); with random keys, a multiple of G (sample i takes grid point
        i mod G)."""
        grids = [len(v.params) for v in vary if v.distribution == "grid"]
        g = math.prod(grids) if grids else 1
        if grids and len(grids) == len(vary):
            n = data.get("samples", g)
            if n != g:
                raise self.error(
                    "samples",
                    f"every varied key is a grid of {' x '.join(map(str, grids))} = {g} points: "
                    f"samples must be {g} (or left out), got {short_repr(n)}",
                )
            return g
        n = self.integer(data, "samples", 1, MAX_SAMPLES, required=True)
        if n % g:
            raise self.error(
                "samples",
                f"must be a multiple of the grid's {g} points (sample i takes grid point i mod "
                f"{g}), got {n}",
            )
        return n

    # ---------------------------------------------------------------- [vary]
    def variation(self, key: Any, value: Any, base: Scenario, base_dict: dict) -> Variation:
        path = self.key_path(key, base, base_dict)
        where = f'vary."{key}"'
        if (
            not isinstance(value, Mapping)
            or len(value) != 1
            or next(iter(value)) not in (DISTRIBUTIONS)
        ):
            raise self.error(
                where,
                f"must be one distribution, {{ uniform = [low, high] }}, {{ normal = [mean, "
                f"std] }}, {{ choice = [v1, v2, ...] }}, {{ grid = [v1, v2, ...] }} or "
                f"{{ jitter_m = radius }}; got {short_repr(value)}",
            )
        ((dist, p),) = value.items()
        if dist in ("uniform", "normal"):
            ok = isinstance(p, list) and len(p) == 2 and all(_finite(x) for x in p)
            ok = ok and (p[0] < p[1] if dist == "uniform" else p[1] > 0)
            if not ok:
                need = "low < high" if dist == "uniform" else "std > 0"
                raise self.error(
                    where, f"{dist} must be [{'low, high' if dist == 'uniform' else 'mean, std'}"
                    f"] of two finite numbers with {need}, got {short_repr(p)}",
                )  # fmt: skip
            params: tuple[Any, ...] = (float(p[0]), float(p[1]))
        elif dist in ("choice", "grid"):
            if not isinstance(p, list) or not p:
                raise self.error(where, f"{dist} must be a non-empty list of values, got "
                                        f"{short_repr(p)}")  # fmt: skip
            params = tuple(p)
        else:
            params = (self.jitter(where, path, p),)
        v = Variation(str(key), dist, params, path)
        # the values a distribution can give (the ends of a uniform, every listed value) must
        # make a valid scenario; a normal's draws are checked one by one
        probes = params if dist in ("uniform", "choice", "grid") else ()
        for x in probes:
            d = copy.deepcopy(base_dict)
            _set(d, path, x)
            self.build(base, d, f"{v.describe()}: the value {format_value(x)}", where)
        return v

    def key_path(self, key: Any, base: Scenario, base_dict: dict) -> KeyPath:
        """Where a varied key lives in ``base_dict`` (:attr:`Variation.path`), checked against
        the scenario format and the base scenario (its rods, the length of its vectors)."""
        where = f'vary."{key}"'
        m = _KEY.match(key) if isinstance(key, str) else None
        if m is None:
            raise self.error(where, f"not a dotted scenario key: {_KEY_FORMS}")
        table, name = m["table"], m["name"]
        index = None if m["index"] is None else int(m["index"])
        element = None if m["element"] is None else int(m["element"])
        if table not in SCHEMA:
            hint = unknown_key_hint(table, tuple(SCHEMA), [])
            raise self.error(where, f"unknown table '{table}'{hint} Allowed tables: "
                                    f"{', '.join(SCHEMA)}")  # fmt: skip
        n_rods = len(base.rods)
        if table == "rods" and index is None:
            raise self.error(
                where, f"rods are numbered: write rods[i].{name}, i in 0..{n_rods - 1}"
            )
        if table != "rods" and index is not None:
            raise self.error(where, f"[{table}] is one table, not numbered: write {table}.{name}")
        if index is not None and index >= n_rods:
            raise self.error(
                where, f"the scenario has {n_rods} rods: allowed rods[0] to rods[{n_rods - 1}]"
            )
        if name not in SCHEMA[table]:
            hint = unknown_key_hint(name, SCHEMA[table], _ALL_DOTTED)
            raise self.error(
                where, f"unknown key '{name}' in [{table}]{hint} Allowed keys: "
                f"{', '.join(SCHEMA[table])} (docs/scenario.md)",
            )  # fmt: skip
        if (table, name) == ("orientation", "frame"):
            raise self.error(where, "the frames of a sweep are its 'frames' key, not varied")
        if element is not None:
            current = _get(base_dict, (table, index, name, None))
            if not isinstance(current, list) or element >= len(current):
                size = len(current) if isinstance(current, list) else 0
                allowed = f"0..{size - 1}" if size else "none: the value is not a vector"
                raise self.error(where, f"element [{element}] of {table}.{name}: allowed "
                                        f"elements {allowed}")  # fmt: skip
        return (table, index, name, element)

    def jitter(self, where: str, path: KeyPath, radius: Any) -> float:
        """The radius of a ``jitter_m`` [m]; the key must be a position vector in m."""
        table, _, name, element = path
        spec = {f.name: f.metadata.get("key") for f in dataclasses.fields(TABLES[table])}[name]
        if element is not None or spec is None or spec.kind != VEC3 or spec.unit != "m":
            points = [f"{t}.{f.name}" if t != "rods" else f"rods[i].{f.name}"
                      for t, cls in TABLES.items() for f in dataclasses.fields(cls)
                      if (k := f.metadata.get("key")) is not None and k.kind == VEC3
                      and k.unit == "m"]  # fmt: skip
            raise self.error(
                where, f"jitter_m moves a point: allowed for the position vectors in m "
                f"({', '.join(points)}); use uniform/normal/choice for one element",
            )  # fmt: skip
        if not (_finite(radius) and radius > 0):
            raise self.error(where, f"jitter_m must be a radius [m], a finite number > 0, got "
                                    f"{short_repr(radius)}")  # fmt: skip
        return float(radius)

    # ---------------------------------------------------------------- samples
    def build(self, base: Scenario, d: dict, what: str, where: str) -> Scenario:
        """The scenario of dict ``d``; an invalid one is this sweep file's error at ``where``."""
        try:
            return Scenario.from_dict(d, base.source_file, base.base_dir)
        except KeyValueError as exc:
            raise self.error(
                where, f"{what} does not make a valid scenario: key '{exc.key}' {exc.message}"
            ) from None
        except ScenarioError as exc:
            raise self.error(where, f"{what} does not make a valid scenario: {exc}") from None

    def sample_scenario(self, base: Scenario, base_dict: dict, vary: Sequence[Variation],
                        row: Sequence[Any], i: int) -> Scenario:  # fmt: skip
        d = copy.deepcopy(base_dict)
        for v, x in zip(vary, row, strict=True):
            _set(d, v.path, x)
        try:
            return Scenario.from_dict(d, base.source_file, base.base_dir)
        except ScenarioError as exc:
            key = exc.key
            owner = [w.key for w in vary if _scenario_key(w.path) == key]
            drawn = ", ".join(
                f"{w.key} = {format_value(x)}" for w, x in zip(vary, row, strict=True)
            )
            msg = exc.message if isinstance(exc, KeyValueError) else str(exc)
            raise self.error(
                f'vary."{owner[0]}"' if owner else "vary",
                f"sample {i} ({drawn}) does not make a valid scenario: key '{key}' {msg}; "
                "narrow the distribution",
            ) from None


# --------------------------------------------------------------------------- helpers
def _real(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _finite(x: Any) -> bool:
    return _real(x) and math.isfinite(x)


def _canonical(data: Any) -> str:
    return json.dumps(jsonable(data), sort_keys=True, separators=(",", ":"))


def _scenario_key(path: KeyPath) -> str:
    """The scenario's own dotted key of a variation's path (without a vector element)."""
    table, index, name, _ = path
    return f"{table}.{name}" if index is None else f"{table}[{index}].{name}"


def _get(d: dict, path: KeyPath) -> Any:
    table, index, name, element = path
    t = d[table][index] if index is not None else d.get(table, {})
    value = t.get(name)
    return value if element is None else value[element]


def _set(d: dict, path: KeyPath, value: Any) -> None:
    table, index, name, element = path
    t = d[table][index] if index is not None else d.setdefault(table, {})
    if element is None:
        t[name] = value
    else:
        t[name] = list(t[name])
        t[name][element] = value


def _draw(vary: Sequence[Variation], samples: int, seed: int,
          base_dict: dict) -> tuple[tuple[Any, ...], ...]:  # fmt: skip
    """Every sample's values: one generator, key by key in the file's order (a grid key takes
    grid point i mod G of the grids' product, the first grid key slowest)."""
    rng = np.random.default_rng(seed)
    grids = [v for v in vary if v.distribution == "grid"]
    points = list(itertools.product(*(v.params for v in grids)))
    columns: list[list[Any]] = []
    for v in vary:
        if v.distribution == "grid":
            j = grids.index(v)
            col = [points[i % len(points)][j] for i in range(samples)]
        elif v.distribution == "uniform":
            col = rng.uniform(v.params[0], v.params[1], samples).tolist()
        elif v.distribution == "normal":
            col = rng.normal(v.params[0], v.params[1], samples).tolist()
        elif v.distribution == "choice":
            col = [v.params[k] for k in rng.integers(0, len(v.params), samples)]
        else:  # jitter_m: uniform in the ball of the radius about the base point
            u = rng.normal(size=(samples, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            r = v.params[0] * rng.random(samples) ** (1.0 / 3.0)
            p0 = np.asarray(_get(base_dict, v.path), dtype=float)
            col = (p0 + u * r[:, None]).tolist()
        columns.append(col)
    return tuple(tuple(c[i] for c in columns) for i in range(samples))
