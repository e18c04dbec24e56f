"""Declared configuration tables: each key stated once, validated the same way everywhere.

A configuration table (``[rope]``, ``[controller]``, ...) is a frozen dataclass whose fields carry
a :class:`Key` in their metadata: the key's kind, unit, bounds or choices and its meaning. From
that one declaration follow

- validation whenever the dataclass is built, in code (``RopeConfig(tension_N=-1)`` raises) and by
  the scenario parser alike (:func:`validate_config`, called by :class:`ConfigTable`),
- the key list of the table (:func:`table_keys`), the TOML-compatible dict (:func:`config_to_dict`),
- the ``Attributes:`` section of the class docstring (:func:`declared_table`),
- the rows of the table in ``docs/scenario.md`` (:func:`doc_table`).

Errors are :class:`KeyValueError` (a :class:`~ropewind.exceptions.ScenarioError`) naming the dotted
key, what was wrong and what is allowed; the scenario parser adds the file.

This module is the bottom layer (it imports only the exceptions): the controller's and the
supervisor's configuration (``ropewind.control.config``) use it as well as the scenario.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, TypeVar, dataclass_transform

import numpy as np

from ropewind.exceptions import ScenarioError

__all__ = [
    "Key",
    "KeyValueError",
    "ConfigTable",
    "ArrayEq",
    "declared",
    "declared_table",
    "validate_config",
    "table_keys",
    "config_to_dict",
    "doc_table",
    "interval",
    "read_only",
    "short_repr",
    "type_name",
    "NUMBER",
    "INTEGER",
    "BOOLEAN",
    "CHOICE",
    "STRING",
    "VEC3",
    "DIRECTION",
    "PER_JOINT",
    "POINTS",
    "RANGES",
    "FILE",
    "check_value",
    "finite_number",
    "integer",
    "non_empty_string",
    "unknown_key_hint",
    "keys_of",
]

NUMBER, INTEGER, BOOLEAN, CHOICE, STRING = "number", "integer", "boolean", "choice", "string"
VEC3, DIRECTION, PER_JOINT, POINTS, RANGES, FILE = (
    "vec3", "direction", "per_joint", "points", "ranges", "file",
)  # fmt: skip
_TYPE_IN_DOC = {
    NUMBER: "number",
    INTEGER: "integer",
    BOOLEAN: "boolean",
    CHOICE: "string",
    STRING: "string",
    VEC3: "`[x, y, z]`",
    DIRECTION: "`[ax, ay, az]`",
    PER_JOINT: "number or 7 numbers",
    POINTS: "array of `[x, y, z]`",
    RANGES: "array of `[start, stop]`",
    FILE: "string",
}
N_JOINTS = 7
_T = TypeVar("_T")


class KeyValueError(ScenarioError):
    """A configuration value is wrong. ``message`` is the text without the key and file prefix,
    so that the scenario parser can raise it again with its file and the key as written there
    (``rods[1].axis``)."""

    def __init__(self, message: str, file: Any = None, key: str | None = None) -> None:
        self.message = message
        super().__init__(message, file, key)


@dataclass(frozen=True)
class Key:
    """The declaration of one configuration key.

    Attributes:
        kind: what the value is: :data:`NUMBER`, :data:`INTEGER`, :data:`BOOLEAN`,
            :data:`CHOICE`, :data:`STRING`, :data:`VEC3`, :data:`DIRECTION` (a non-zero 3-vector,
            normalised), :data:`PER_JOINT` (a number or 7), :data:`POINTS` (N ≥ 3 rows [x, y, z]),
            :data:`RANGES` (half-open index ranges) or :data:`FILE` (a file name).
        doc: what the key means (the docstring and the documentation say this).
        unit: SI unit as written in messages (``"m"``, ``"1/s^2"``), ``""`` if none.
        lo, hi: bounds of a number or integer (None: unbounded).
        lo_open, hi_open: the bound itself is excluded.
        choices: the allowed strings of a :data:`CHOICE`.
        optional: None is allowed (the key is then absent from files and ``to_dict``).
        stage: keys are validated in (stage, declaration) order; a key whose check reads
            another key of the table has a higher stage.
        check: an extra check ``check(value, key, cfg) -> value`` after the kind's own, with the
            keys of lower stages of ``cfg`` already validated (cross-key rules).
        allowed_of: what is allowed, ``allowed_of(cfg)``, where it depends on other keys (then
            ``lo``/``hi`` are left None and ``check`` tests the bound).
        doc_default, doc_allowed: the documentation's default / allowed column where the
            declaration alone does not say it (a default that depends on other keys).
    """

    kind: str
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    stage: int = 0
    check: Callable[[Any, str, Any], Any] | None = None
    allowed_of: Callable[[Any], str] | None = None
    doc_default: str | None = None
    doc_allowed: str | None = None

    @property
    def allowed(self) -> str:
        """What is allowed, as error messages and the documentation say it."""
        if self.kind == NUMBER:
            return (
                f"a number in {interval(self.lo, self.hi, self.lo_open, self.hi_open, self.unit)}"
            )
        if self.kind == INTEGER:
            if self.lo is None or self.hi is None:
                return "an integer" + ("" if self.lo is None else f" >= {self.lo:g}")
            return f"an integer from {self.lo:g} to {self.hi:g}"
        if self.kind == CHOICE:
            return ", ".join(repr(c) for c in self.choices)
        if self.kind == BOOLEAN:
            return "true or false"
        if self.kind in (VEC3, DIRECTION):
            return f"an array of 3 finite numbers [{self.unit or '-'}]"
        if self.kind == PER_JOINT:
            return f"a number or a list of 7 numbers [{self.unit}]" + (
                "" if self.lo is None else " >= 0"
            )
        if self.kind == POINTS:
            return "an array of N >= 3 points [x, y, z] of finite numbers [m]"
        if self.kind == RANGES:
            return "an array of [start_index, stop_index] with 0 <= start < stop (half-open)"
        return "a non-empty string"


def declared(
    default: Any = dataclasses.MISSING,
    kind: str = NUMBER,
    doc: str = "",
    *,
    default_factory: Any = dataclasses.MISSING,
    **spec: Any,
) -> Any:
    """A dataclass field declared by a :class:`Key` (``spec``: the Key's other attributes)."""
    meta = {"key": Key(kind, doc, **spec)}
    if default_factory is not dataclasses.MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _keys(cls_or_cfg: Any) -> list[tuple[str, Key]]:
    return [(f.name, f.metadata["key"]) for f in fields(cls_or_cfg) if "key" in f.metadata]


def table_keys(cls: Any) -> tuple[str, ...]:
    """The declared keys of a configuration table, in declaration (= documentation) order."""
    return tuple(name for name, _ in _keys(cls))


# --------------------------------------------------------------------------- value helpers
def read_only(a: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A read-only float copy of ``a`` (``shape``: the shape it must have, or None)."""
    out = np.array(a, dtype=float)
    if shape is not None and out.shape != shape:
        raise KeyValueError(f"expected shape {shape}, got {out.shape}")
    out.flags.writeable = False
    return out


def short_repr(value: Any) -> str:
    """``repr(value)``, cut to 60 characters (error messages)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def type_name(value: Any) -> str:
    """The TOML name of a value's type (error messages)."""
    return {
        bool: "boolean",
        int: "integer",
        float: "float",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)


def interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool, unit: str) -> str:
    """An interval as ``[a, b)`` with its unit (``(-inf, 0) rad/s``)."""
    left = "(" if (lo is None or lo_open) else "["
    right = ")" if (hi is None or hi_open) else "]"
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{left}{a}, {b}{right}" + (f" {unit}" if unit else "")


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _sequence(value: Any) -> bool:
    return isinstance(value, list | tuple | np.ndarray)


# --------------------------------------------------------------------------- checks
def finite_number(value: Any, key: str, allowed: str) -> float:
    """``value`` as a finite float (integers accepted, booleans not), or KeyValueError."""
    if not _is_real(value):
        raise KeyValueError(
            f"must be a number, got {type_name(value)} {short_repr(value)}; allowed: {allowed}",
            key=key,
        )
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise KeyValueError(f"must be finite, got {short_repr(value)}; allowed: {allowed}", key=key)
    return x


def integer(value: Any, key: str, allowed: str) -> int:
    """``value`` as an int (booleans not accepted), or KeyValueError."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
        raise KeyValueError(
            f"must be an integer, got {type_name(value)} {short_repr(value)}; allowed: {allowed}",
            key=key,
        )
    return int(value)


def non_empty_string(value: Any, key: str) -> str:
    """``value`` if it is a non-empty string, or KeyValueError."""
    if not isinstance(value, str) or not value.strip():
        raise KeyValueError(
            f"must be a non-empty string, got {type_name(value)} {short_repr(value)}", key=key
        )
    return value


def out_of_range(spec: Key, x: float) -> bool:
    """True if ``x`` is outside the bounds of ``spec``."""
    lo, hi = spec.lo, spec.hi
    return (lo is not None and (x < lo or (spec.lo_open and x == lo))) or (
        hi is not None and (x > hi or (spec.hi_open and x == hi))
    )


def _vec3(spec: Key, value: Any, key: str) -> np.ndarray:
    allowed = spec.allowed
    if not _sequence(value) or len(value) != 3:
        raise KeyValueError(
            f"must be {allowed}, got {type_name(value)} {short_repr(value)}", key=key
        )
    return np.array([finite_number(v, key, allowed) for v in value])


def _ranges(spec: Key, value: Any, key: str) -> tuple[tuple[int, int], ...]:
    allowed = spec.allowed
    if not _sequence(value):
        raise KeyValueError(f"must be {allowed}, got {type_name(value)}", key=key)
    ranges: list[tuple[int, int]] = []
    for i, r in enumerate(value):
        if not _sequence(r) or len(r) != 2:
            raise KeyValueError(
                f"entry {i} must be [start, stop], got {short_repr(r)}; {allowed}", key=key
            )
        a = integer(r[0], key, allowed)
        b = integer(r[1], key, allowed)
        if not 0 <= a < b:
            raise KeyValueError(f"entry {i} = [{a}, {b}] is invalid; allowed: {allowed}", key=key)
        ranges.append((a, b))
    ordered = sorted(ranges)
    for (a0, b0), (a1, b1) in zip(ordered, ordered[1:], strict=False):
        if a1 < b0:
            raise KeyValueError(
                f"ranges [{a0}, {b0}] and [{a1}, {b1}] overlap; allowed: disjoint ranges", key=key
            )
    return tuple(ranges)


def _points(spec: Key, value: Any, key: str) -> np.ndarray:
    allowed = spec.allowed
    if not _sequence(value) or len(value) < 3:
        n = len(value) if _sequence(value) else type_name(value)
        raise KeyValueError(
            f"must be {allowed}, got {n} {'points' if n != 1 else 'point'}", key=key
        )
    rows = []
    for i, row in enumerate(value):
        if not _sequence(row) or len(row) != 3:
            raise KeyValueError(
                f"point {i} must be [x, y, z], got {short_repr(row)}; {allowed}", key=key
            )
        rows.append([finite_number(v, key, f"point {i}: {allowed}") for v in row])
    return read_only(rows)


def check_value(spec: Key, value: Any, key: str, cfg: Any = None) -> Any:
    """Validate and convert one value of a declared key (its kind and bounds).

    Args:
        spec: the key's declaration.
        value: the value to check.
        key: the dotted key (error messages).
        cfg: the dataclass being validated (for ``spec.allowed_of``), or None.

    Returns:
        The value in its stored form: float, int, bool, str, :class:`~pathlib.Path`, a read-only
        array, or a tuple of index ranges.

    Raises:
        KeyValueError: naming ``key``, what was wrong and what is allowed.
    """
    kind = spec.kind
    if value is None and spec.optional:
        return None
    if kind == NUMBER:
        x = finite_number(
            value, key, spec.allowed if spec.allowed_of is None else spec.allowed_of(cfg)
        )
        if out_of_range(spec, x):
            allowed = interval(spec.lo, spec.hi, spec.lo_open, spec.hi_open, spec.unit)
            unit = f" {spec.unit}" if spec.unit else ""
            raise KeyValueError(f"value {x:g}{unit} is out of range; allowed: {allowed}", key=key)
        return x
    if kind == INTEGER:
        n = integer(value, key, spec.allowed)
        if out_of_range(spec, n):
            raise KeyValueError(f"value {n} is out of range; allowed: {spec.allowed}", key=key)
        return n
    if kind == BOOLEAN:
        if not isinstance(value, bool | np.bool_):
            raise KeyValueError(
                f"must be true or false, got {type_name(value)} {short_repr(value)}", key=key
            )
        return bool(value)
    if kind == CHOICE:
        names = spec.allowed
        if not isinstance(value, str):
            raise KeyValueError(
                f"must be a string, got {type_name(value)} {short_repr(value)}; allowed: {names}",
                key=key,
            )
        if value not in spec.choices:
            close = difflib.get_close_matches(value.lower(), spec.choices, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise KeyValueError(
                f"unknown value {short_repr(value)}{hint} Allowed: {names}", key=key
            )
        return value
    if kind == STRING:
        return non_empty_string(value, key)
    if kind == VEC3:
        return read_only(_vec3(spec, value, key))
    if kind == DIRECTION:
        axis = _vec3(spec, value, key)
        norm = float(np.linalg.norm(axis))
        if not norm > 1e-12 or not math.isfinite(norm):
            raise KeyValueError("must be a non-zero finite direction vector", key=key)
        return read_only(axis / norm)
    if kind == PER_JOINT:
        allowed = spec.allowed
        vals = value if _sequence(value) else [value] * N_JOINTS
        if len(vals) != N_JOINTS:
            raise KeyValueError(f"has {len(vals)} entries; allowed: {allowed}", key=key)
        out = np.array([finite_number(v, key, allowed) for v in vals])
        if spec.lo is not None and np.any(out < spec.lo):
            raise KeyValueError(f"must not be negative; allowed: {allowed}", key=key)
        return read_only(out)
    if kind == POINTS:
        return _points(spec, value, key)
    if kind == RANGES:
        return _ranges(spec, value, key)
    if kind == FILE:
        if not isinstance(value, Path):
            value = non_empty_string(value, key)
        if "\x00" in str(value):
            raise KeyValueError("file name must not contain NUL characters", key=key)
        return Path(value)
    raise KeyValueError(f"unknown kind {kind!r} of a declared key", key=key)  # pragma: no cover


def validate_config(cfg: Any, table: str) -> None:
    """Validate and convert every declared field of the frozen dataclass ``cfg`` in place.

    Fields are checked in (stage, declaration) order, each by :func:`check_value` and then its
    own ``check`` (cross-key rules, which may read fields of lower stages).

    Raises:
        KeyValueError: at the first wrong field, its key written ``table.name``.
    """
    for name, spec in sorted(_keys(cfg), key=lambda item: item[1].stage):
        key = f"{table}.{name}"
        value = check_value(spec, getattr(cfg, name), key, cfg)
        if spec.check is not None:
            value = spec.check(value, key, cfg)
        object.__setattr__(cfg, name, value)


class ConfigTable:
    """Base of the declared tables: validates on construction (``__post_init__``).

    Subclasses set ``TABLE`` (the TOML table name, e.g. ``"rope"``) and may override
    :meth:`check_together` for rules that tie several keys together.
    """

    TABLE = ""

    def __post_init__(self) -> None:
        validate_config(self, self.TABLE)
        self.check_together()

    def check_together(self) -> None:
        """Rules between keys (after each key was validated); raise KeyValueError."""


class ArrayEq:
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


# --------------------------------------------------------------------------- output
def config_to_dict(cfg: Any, file_name: Callable[[Path], str] = str) -> dict[str, Any]:
    """The declared keys of ``cfg`` as TOML-compatible values, in declaration order.

    None (an absent optional key) and empty ranges are left out; arrays become lists; file
    names are written by ``file_name``.
    """
    out: dict[str, Any] = {}
    for name, _ in _keys(cfg):
        v = getattr(cfg, name)
        if v is None or (isinstance(v, tuple) and not v):
            continue
        if isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, Path):
            v = file_name(v)
        elif isinstance(v, tuple):
            v = [list(r) for r in v]
        out[name] = v
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, np.ndarray):
        if v.ndim == 1 and v.size > 3 and np.all(v == v.flat[0]):
            return f"`{v.flat[0]:g}` for every joint"
        return "`[" + ", ".join(f"{x:g}" for x in v) + "]`"
    if isinstance(v, tuple):
        return "`[]`" if not v else f"`{[list(r) for r in v]}`"
    return f"`{v!r}`"


def _doc_default(spec: Key, f: dataclasses.Field) -> str:
    if spec.doc_default is not None:
        return spec.doc_default
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return "required"
    if value is None:
        return "none"
    text = _toml_value(value)
    return text if text.startswith("`") else f"`{text}`"


def _doc_allowed(spec: Key) -> str:
    if spec.doc_allowed is not None:
        return spec.doc_allowed
    if spec.kind == NUMBER:
        return interval(spec.lo, spec.hi, spec.lo_open, spec.hi_open, "")
    if spec.kind == INTEGER:
        return spec.allowed.removeprefix("an integer ").replace(">=", "≥")
    if spec.kind == CHOICE:
        return ", ".join(f'`"{c}"`' for c in spec.choices)
    if spec.kind == BOOLEAN:
        return "`true`, `false`"
    if spec.kind == DIRECTION:
        return "finite, non-zero (normalised on load)"
    if spec.kind == VEC3:
        return "finite"
    if spec.kind == PER_JOINT:
        return "finite" + ("" if spec.lo is None else ", ≥ 0")
    if spec.kind == FILE:
        return "an existing file"
    return "non-empty"


def doc_table(cls: Any) -> str:
    """The Markdown table of a configuration table's keys (``docs/scenario.md``)."""
    lines = [
        "| key | type | unit | default | allowed | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for f in fields(cls):
        spec = f.metadata.get("key")
        if spec is None:
            continue
        unit = spec.unit.replace("^2", "²") if spec.unit and spec.unit != "-" else "–"
        lines.append(
            f"| `{f.name}` | {_TYPE_IN_DOC[spec.kind]} | {unit} | {_doc_default(spec, f)} | "
            f"{_doc_allowed(spec)} | {spec.doc} |"
        )
    return "\n".join(lines)


@dataclass_transform(frozen_default=True)
def declared_table(table: str) -> Callable[[type[_T]], type[_T]]:
    """Class decorator of a declared table: makes ``cls`` a frozen dataclass (comparing its
    arrays by value if it derives from :class:`ArrayEq`), sets ``TABLE`` and appends the
    ``Attributes:`` section, generated from the declaration, to the class docstring."""

    def wrap(cls: type[_T]) -> type[_T]:
        cls = dataclass(frozen=True, eq=not issubclass(cls, ArrayEq))(cls)
        cls.TABLE = table  # type: ignore[attr-defined]
        lines = ["", "Attributes:"]
        for name, spec in _keys(cls):
            unit = f" [{spec.unit}]" if spec.unit and spec.unit != "-" else ""
            lines.append(f"    {name}: {spec.doc}{unit}; allowed: {_doc_allowed(spec)}.")
        cls.__doc__ = inspect.cleandoc(cls.__doc__ or "") + "\n" + "\n".join(lines) + "\n"
        return cls

    return wrap


def unknown_key_hint(k: Any, allowed: tuple[str, ...], everywhere: list[str]) -> str:
    """The "did you mean" hint for an unknown key ``k`` of a table whose keys are ``allowed``
    (``everywhere``: every dotted key of the file format, for a key in the wrong table)."""
    if not isinstance(k, str):
        return ""
    close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
    if close:
        return f"; did you mean '{close[0]}'?"
    other = [d for d in everywhere if d.split(".", 1)[1] == k]
    other = other or difflib.get_close_matches(k, everywhere, n=1, cutoff=0.75)
    if other:
        return f"; did you mean '{other[0]}' (in another table)?"
    return ""


def keys_of(tbl: Mapping[str, Any], allowed: tuple[str, ...]) -> dict[str, Any]:
    """The entries of a parsed table whose keys are declared (in declaration order)."""
    return {k: tbl[k] for k in allowed if k in tbl}
