"""The summary of a winding run: a frozen :class:`RunSummary`, built once at the end of a run.

Its JSON form (:meth:`RunSummary.to_dict`, ``summary.json`` and the log trailer) has the keys
documented in ``docs/simulation.md``; :meth:`RunSummary.from_dict` reads it back (a log of a
killed run, an older version's: missing figures are None, keys this version does not know are
kept in :attr:`RunSummary.extra`). Code reads the attributes; a summary is also a read-only
mapping of its JSON form (``summary["status"]``), for scripts and notebooks.

:func:`summarise` computes the figures of the logged signals.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.exceptions import InvalidInputError
from ropewind.sim.states import Phase, RunStatus

__all__ = ["RunSummary", "RodSummary", "RealtimeTiming", "summarise", "jsonable"]


def _frozen(value: Any) -> Any:
    """A read-only copy of JSON-like data (dicts become mapping proxies, lists tuples)."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_frozen(v) for v in value)
    return value


def jsonable(x: Any) -> Any:
    """``x`` with NumPy arrays and scalars, paths and tuples turned into JSON types (lists,
    floats, ints, str), mappings and sequences recursively (also the JSON form of
    :func:`_frozen` data)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x


@dataclass(frozen=True)
class RodSummary:
    """The rope check's verdict on one rod (``summary["rods"][i]``).

    Attributes:
        name: the rod's name.
        wrap_deg: the wrap angle at the end of the run [deg].
        turns_required: the turns the rod needs [-].
        wound: the rod is wound (the wrap reaches ``min_wrap_deg`` and the rope stayed on).
        min_wrap_deg: the wrap the pass rule needs [deg] (turns × 360° − tolerance).
        snag_s: how long the rope snagged on the rod [s].
        snag_intervals: (start, end) of each snag attributed to the rod [s].
        slid_off: the rope slid off the rod's free end.
        reasons: why the rod is not wound ([] for a wound rod).
    """

    name: str
    wrap_deg: float | None = None
    turns_required: float | None = None
    wound: bool = False
    min_wrap_deg: float | None = None
    snag_s: float | None = None
    snag_intervals: tuple[tuple[float, float], ...] = ()
    slid_off: bool | None = None
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for key in ("snag_intervals", "reasons"):
            d[key] = jsonable(d[key])
        for key in ("min_wrap_deg", "snag_s", "slid_off"):  # absent from a bare check's digest
            if d[key] is None:
                del d[key]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RodSummary:
        known = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in known}
        kw["snag_intervals"] = tuple(tuple(iv) for iv in kw.get("snag_intervals", ()))
        kw["reasons"] = tuple(kw.get("reasons", ()))
        return cls(**kw)


@dataclass(frozen=True)
class RealtimeTiming:
    """The timing of a run against a robot at the wall clock (``ropewind execute``), flat in
    the summary's JSON form (:func:`ropewind.rt.runner.timing_summary` says what each is)."""

    cycles: int
    deadline_misses: int
    deadline_miss_ratio: float | None
    cycle_us_median: float | None
    cycle_us_p99: float | None
    cycle_us_max: float | None
    rtt_us_median: float | None
    rtt_us_p99: float | None
    rtt_us_max: float | None
    wake_late_us_p99: float | None
    packets_lost: int
    state_packets_lost: int
    robot_missed_commands: int
    robot_rejected_commands: int
    state_timeouts: int
    skipped_cycles: int
    max_consecutive_misses: int

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


#: Fields to_dict and from_dict treat apart: typed rods, the flattened timing, kept keys.
_RODS, _TIMING, _EXTRA = "rods", "timing", "extra"


@dataclass(frozen=True, eq=True)
class RunSummary(Mapping[str, Any]):
    """The summary of one winding run (keys of ``summary.json``; see ``docs/simulation.md``).

    Figures of a part of the run that did not happen (no traversal, a killed run) are None.
    ``rope_error`` is set only when the rope check could not run, ``timing`` only for a run
    at the wall clock. The verdict (``verdict``, ``wound_all``, ``checks``) is that of
    :func:`ropewind.sim.verdict.summary_verdict`.
    """

    status: RunStatus
    abort_reason: str = ""
    scenario: str | None = None
    frame: str | None = None
    plant: str | None = None
    abort_time_s: float | None = None
    duration_s: float | None = None
    traversal_time_s: float | None = None
    final_theta: float | None = None
    path_length_m: float | None = None
    max_path_distance_mm: float | None = None
    rms_path_distance_mm: float | None = None
    max_orientation_error_deg: float | None = None
    rms_orientation_error_deg: float | None = None
    max_torque_ratio: float | None = None
    max_joint_velocity_ratio: float | None = None
    min_joint_limit_margin_deg: float | None = None
    controller_step_us_median: float | None = None
    controller_step_us_p99: float | None = None
    realtime_factor: float | None = None
    wall_time_s: float | None = None
    version: str | None = None
    torque_saturation_cycles: int | None = None
    rods: tuple[RodSummary, ...] | None = None
    snag_intervals: tuple[tuple[float, float], ...] | None = None
    rope_method: str | None = None
    rope_valid: bool | None = None
    rope_tolerance_deg: float | None = None
    rope_error: str | None = None
    preflight: Mapping[str, Any] | None = None
    truncated: bool | None = None
    verdict: str | None = None
    wound_all: bool | None = None
    checks: tuple[Mapping[str, Any], ...] | None = None
    timing: RealtimeTiming | None = None
    extra: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    _json: Mapping[str, Any] = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            status = RunStatus(self.status)
        except ValueError:
            raise InvalidInputError(
                f"summary status {self.status!r} is not one of {[s.value for s in RunStatus]}"
            ) from None
        set_ = object.__setattr__
        set_(self, "status", status)
        for name in ("preflight", "checks", "snag_intervals", "extra"):
            set_(self, name, _frozen(getattr(self, name)))
        set_(self, "_json", MappingProxyType(self.to_dict()))

    # -- JSON ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``summary.json``, the log trailer): plain dicts, lists and scalars."""
        out: dict[str, Any] = {}
        for f in fields(self):
            name = f.name
            if name in (_TIMING, _EXTRA, "_json"):
                continue
            value = getattr(self, name)
            if name == "rope_error" and value is None:
                continue  # only when the rope check could not run
            if name == _RODS and value is not None:
                value = [r.to_dict() for r in value]
            elif name == "status":
                value = str(value)
            out[name] = jsonable(value)
        if self.timing is not None:
            out.update(dataclasses.asdict(self.timing))
        out.update(jsonable(self.extra))
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunSummary:
        """Read a summary's JSON form (missing figures: None; unknown keys: :attr:`extra`)."""
        own = {f.name for f in fields(cls) if f.init} - {_TIMING, _EXTRA}
        timing_keys = RealtimeTiming.keys()
        kw: dict[str, Any] = {k: v for k, v in d.items() if k in own}
        kw.setdefault("status", RunStatus.ABORTED)
        if kw.get(_RODS) is not None:
            kw[_RODS] = tuple(RodSummary.from_dict(r) for r in kw[_RODS])
        if "cycles" in d:
            kw[_TIMING] = RealtimeTiming(**{k: d.get(k) for k in timing_keys})
        kw[_EXTRA] = {k: v for k, v in d.items() if k not in own and k not in timing_keys}
        return cls(**kw)

    def replace(self, **changes: Any) -> RunSummary:
        """A copy with ``changes`` (a summary is frozen)."""
        return dataclasses.replace(self, **changes)

    # -- read-only mapping of the JSON form -----------------------------------------------------
    def __getitem__(self, key: str) -> Any:
        return self._json[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._json)

    def __len__(self) -> int:
        return len(self._json)

    __hash__ = None  # type: ignore[assignment]  # holds mappings: not hashable

    @property
    def completed(self) -> bool:
        return self.status is RunStatus.COMPLETED


def summarise(
    setup,
    s: dict[str, np.ndarray],
    status: RunStatus,
    abort_reason: str,
    abort_time: float | None,
    wall_s: float,
) -> dict[str, Any]:
    """The figures of a run from its logged signals ``s`` (the :class:`RunSummary` fields from
    ``scenario`` to ``version``), as a dict for :class:`RunSummary`."""
    robot = setup.robot
    sc = setup.scenario
    t = s["t"]
    if t.size == 0:
        raise InvalidInputError("the run produced no samples")
    trav = s["phase"] == Phase.TRAVERSAL
    d = s["d"][trav]
    Bdot = np.clip(np.sum(s["B"] * s["B_d"], axis=1), -1.0, 1.0)
    ang = np.degrees(np.arccos(Bdot))[trav]
    start_idx = np.argmax(trav) if np.any(trav) else None
    traversal_time = None
    if start_idx is not None:
        reached = np.nonzero(trav & (s["theta_star"] >= 1.0 - 1e-6))[0]
        if reached.size:
            traversal_time = float(t[reached[0]] - t[start_idx])
    q = s["q"]
    margin = np.minimum(q - robot.q_min, robot.q_max - q)
    step_us = s["step_us"][(s["phase"] == Phase.HOLD) | (s["phase"] == Phase.TRAVERSAL)]

    def stat(a: np.ndarray, f) -> float | None:
        a = a[np.isfinite(a)]
        return float(f(a)) if a.size else None

    def rms(a: np.ndarray) -> float:
        return np.sqrt(np.mean(a**2))

    theta_end = s["theta_star"][-1]
    return {
        "scenario": sc.name,
        "frame": sc.orientation.frame,
        "plant": sc.robot.plant,
        "status": RunStatus(status),
        "abort_reason": abort_reason,
        "abort_time_s": abort_time,
        "duration_s": float(t[-1]),
        "traversal_time_s": traversal_time,
        "final_theta": float(theta_end) if np.isfinite(theta_end) else None,
        "path_length_m": float(setup.curve.length),
        "max_path_distance_mm": stat(d * 1e3, np.max),
        "rms_path_distance_mm": stat(d * 1e3, rms),
        "max_orientation_error_deg": stat(ang, np.max),
        "rms_orientation_error_deg": stat(ang, rms),
        "max_torque_ratio": float(np.max(np.abs(s["tau"]) / robot.tau_max)),
        "max_joint_velocity_ratio": float(np.max(np.abs(s["dq"]) / robot.dq_max)),
        "min_joint_limit_margin_deg": float(np.degrees(np.min(margin))),
        "controller_step_us_median": stat(step_us, np.median),
        "controller_step_us_p99": stat(step_us, lambda a: np.percentile(a, 99)),
        "realtime_factor": float(t[-1] / wall_s) if wall_s > 0 else None,
        "wall_time_s": float(wall_s),
        "version": __version__,
    }
