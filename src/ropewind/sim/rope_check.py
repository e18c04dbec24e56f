"""The rope check of a simulated (or recorded) winding: did the rope wrap each rod?

Runs :func:`ropewind.winding.rope.check_rope` on a run's spool trajectory with the scenario's
rods and rope: the anchor and every ``[rope]`` value the check takes (spool radius, and the set
tension for the MuJoCo check: :func:`scenario_rope_options`). Snags count from the moment the
spool motor is on (before, the rope is slack). Used by the closed loop for ``summary.json``, by
the report (``ropewind run``, ``execute``) and by ``ropewind check-rope``.

:func:`rope_summary` is the digest of a result that the summary holds: per rod the final wrap,
the wrap it needs, the verdict and, for a rod that is not wound, why (short by N°, unwound,
snag from t1 to t2, slid off). The pass/fail verdict of a run built on it is
:func:`ropewind.sim.verdict.check_summary`.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ropewind.sim.log import read_log
from ropewind.sim.scenario import Scenario
from ropewind.winding.rope import (
    DEFAULT_TOLERANCE_DEG,
    RopeCheckResult,
    check_rope,
    rod_coordinates,
)

if TYPE_CHECKING:  # the closed loop imports this module's users, not the other way
    from ropewind.sim.result import SimulationResult

__all__ = [
    "RopeLogCheck",
    "check_rope_log",
    "check_rope_log_file",
    "check_rope_signals",
    "rod_failure_reasons",
    "rope_summary",
    "scenario_rope_options",
]

MAX_LISTED_INTERVALS = 4
"""Snag intervals spelled out per rod in a reason (the rest are counted)."""

_POSITIONAL = {"t", "p_spool", "spool_axis", "anchor", "rods", "method"}


def scenario_rope_options(scenario: Scenario, method: str = "geometric") -> dict[str, Any]:
    """The options of the rope check that the scenario holds.

    Every field of ``scenario.rope`` that the check of ``method`` takes as a keyword (the
    geometric :func:`~ropewind.winding.rope.check_rope`; with ``"mujoco"`` also
    :func:`~ropewind.winding.rope_mujoco.check_rope_mujoco`), e.g. ``spool_radius_m`` and, for
    the MuJoCo check, ``tension_N``; and ``t_taut_s`` = ``motion.t_spool_on_s``. The anchor and
    the rods are passed as arguments.
    """
    params = set(inspect.signature(check_rope).parameters)
    if method == "mujoco":
        from ropewind.winding.rope_mujoco import check_rope_mujoco

        params |= set(inspect.signature(check_rope_mujoco).parameters)
    params -= _POSITIONAL
    rope = scenario.rope
    out = {f.name: getattr(rope, f.name) for f in dataclasses.fields(rope) if f.name in params}
    out["t_taut_s"] = scenario.motion.t_spool_on_s
    return out


def check_rope_signals(
    scenario: Scenario, signals: dict[str, np.ndarray], method: str = "geometric", **options: Any
) -> RopeCheckResult:
    """Check the rope of logged signals (``t``, ``y_t`` = spool centre, ``B`` = spool axis).

    Samples with a non-finite spool centre or axis are dropped; the scenario's rope values
    (:func:`scenario_rope_options`) are used unless ``options`` (passed on to ``check_rope``)
    override them.
    """
    t = np.asarray(signals["t"], dtype=float).reshape(-1)
    P = np.asarray(signals["y_t"], dtype=float)
    B = np.asarray(signals["B"], dtype=float)
    ok = np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(B), axis=1)
    for k, v in scenario_rope_options(scenario, method).items():
        options.setdefault(k, v)
    return check_rope(
        t[ok], P[ok], B[ok], scenario.rope.anchor, scenario.rods, method=method, **options
    )


def check_rope_log(
    result_or_path: SimulationResult | str | os.PathLike, method: str = "geometric", **options: Any
) -> RopeCheckResult:
    """Check the rope of a simulation log file or a loaded :class:`SimulationResult`; the
    rods and the rope (anchor, spool radius, tension, ...) come from the scenario stored in the
    log's header. A log that was not closed is checked over its valid rows:
    :func:`check_rope_log_file` says so."""
    if hasattr(result_or_path, "signals"):  # a SimulationResult (or a RunLog)
        meta, signals = result_or_path.meta, result_or_path.signals
    else:
        log = read_log(result_or_path)
        meta, signals = log.meta, log.signals
    sc = Scenario.from_dict(meta["scenario"], check_files=False)
    return check_rope_signals(sc, signals, method=method, **options)


@dataclass(frozen=True)
class RopeLogCheck:
    """The rope check of a log file, with what the log covers.

    Attributes:
        result: the rope check of the log's valid rows (None: fewer than 2 rows).
        scenario: the scenario stored in the log (rods and rope of the check).
        complete: the log was closed (it has a trailer); False: the writer died, only the
            valid prefix (the complete rows) was read.
        rows: the rows read.
        t_first_s, t_last_s: time of the first and the last row read [s] (None: no rows).
        run_summary: the run's summary from the trailer ({} for a log that was not closed).
        truncated: the run was cut short with ``t_end_s`` (``--t-end``), from its summary.
    """

    result: RopeCheckResult | None
    scenario: Scenario
    complete: bool
    rows: int
    t_first_s: float | None
    t_last_s: float | None
    run_summary: dict[str, Any]
    truncated: bool

    @property
    def whole_run(self) -> bool:
        """The log holds the whole winding: closed, and not cut short with ``t_end_s``."""
        return self.complete and not self.truncated

    def summary(self) -> dict[str, Any]:
        """:func:`rope_summary` of the result (no rods if there is none) and ``log``: what
        the log covers (complete, rows, t_first_s, t_last_s, truncated)."""
        s = (
            rope_summary(self.result, self.scenario.rods)
            if self.result is not None
            else {"rods": [], "snag_intervals": [], "rope_error": f"the log holds {self.rows} rows"}
        )
        s["log"] = {
            "complete": self.complete,
            "rows": self.rows,
            "t_first_s": self.t_first_s,
            "t_last_s": self.t_last_s,
            "truncated": self.truncated,
        }
        return s


def check_rope_log_file(
    path: str | os.PathLike, method: str = "geometric", **options: Any
) -> RopeLogCheck:
    """:func:`check_rope_log` of a log file, and whether the log holds the whole run.

    A log without a trailer (the run was killed: ``docs/log_format.md``) is checked over its
    valid prefix; ``result`` is None when that prefix has fewer than 2 rows.
    """
    log = read_log(path)
    t = np.asarray(log.signals["t"], dtype=float).reshape(-1)
    summary = dict(log.trailer.get("summary", {})) if log.complete else {}
    sc = Scenario.from_dict(log.meta["scenario"], check_files=False)
    res = check_rope_signals(sc, log.signals, method=method, **options) if t.size >= 2 else None
    return RopeLogCheck(
        result=res,
        scenario=sc,
        complete=log.complete,
        rows=int(t.size),
        t_first_s=float(t[0]) if t.size else None,
        t_last_s=float(t[-1]) if t.size else None,
        run_summary=summary,
        truncated=bool(summary.get("truncated", False)),
    )


# --------------------------------------------------------------------------- the digest
def _fmt_t(x: float) -> str:
    return f"{x:.1f}"


def _rod_snag_intervals(result: RopeCheckResult, i: int, rods) -> list[tuple[float, float]]:
    """Snag intervals attributed to rod ``i``: the rope snags while its last contact (the
    leave point, on the rod's surface) is this rod, as the check attributes ``snag_s``.
    ``rods``: the rods of the check (None: [], the intervals cannot be attributed)."""
    snag = np.asarray(result.snagging, dtype=bool)
    if rods is None or result.rods[i].snag_s <= 0.0 or not snag.any():
        return []
    t = np.asarray(result.t)
    mine = snag & (_leave_owner(result, rods) == i)
    d = np.diff(np.concatenate(([0], mine.astype(np.int8), [0])))
    a, b = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
    return [(float(t[j]), float(t[k])) for j, k in zip(a, b, strict=True)]


def _leave_owner(result: RopeCheckResult, rods) -> np.ndarray:
    """Per sample the index of the rod the leave point lies on (-1: the anchor, no rod):
    the leave point is the exit of the last wrap, on the rod's surface (rod radius + rope
    radius; the MuJoCo check: a node within its contact margin)."""
    lp = np.asarray(result.leave_point, dtype=float)
    K = lp.shape[0]
    r_rope = float(result.options.get("rope_radius_m", 0.002))
    margin = float(result.options.get("contact_margin_m", 0.004)) + 1e-3
    best = np.full(K, np.inf)
    owner = np.full(K, -1, dtype=np.int64)
    for i, rod in enumerate(rods):
        h, radial = rod_coordinates(lp, rod)
        gap = np.abs(radial - (float(rod.radius_m) + r_rope))
        inside = (h >= -margin) & (h <= float(rod.length_m) + margin) & (gap <= margin)
        take = inside & (gap < best)
        owner[take] = i
        best[take] = gap[take]
    return owner


def rod_failure_reasons(result: RopeCheckResult, i: int, rods=None) -> list[str]:
    """Why rod ``i`` of ``result`` is not wound, in words ([] if it is wound); ``rods``: the
    rods the check ran with (to attribute snag intervals to the rod; None: the snags while
    the rod holds rope).

    The reasons follow the pass rule of :func:`ropewind.winding.rope.check_rope`: the final
    wrap is short of 360° × turns − tolerance ("short by N deg"), it dropped below that again
    after reaching it ("unwound"), the rope snagged while its last contact was this rod
    ("snag S s: t1-t2 s, ..."); and "slid off" (the rope slid off the rod's free end).
    """
    rod = result.rods[i]
    if rod.wound:
        return []
    tol = float(result.options.get("tolerance_deg", DEFAULT_TOLERANCE_DEG))
    need = 360.0 * float(rod.turns_required)
    final = float(rod.final_wrap_deg)
    out = []
    if final < need - tol:
        out.append(f"short by {need - final:.0f} deg ({final:.0f} of {need:.0f} deg)")
    w = np.asarray(rod.wrap_deg, dtype=float)
    t = np.asarray(result.t, dtype=float)
    ok = w >= need - tol
    reached = np.nonzero(ok)[0]
    if reached.size and not ok[reached[0] :].all():
        k = reached[0] + int(np.argmin(ok[reached[0] :]))
        out.append(
            f"unwound below {need - tol:.0f} deg at t = {_fmt_t(t[k])} s after reaching it "
            f"at t = {_fmt_t(t[reached[0]])} s"
        )
    if rod.snag_s > 0.0:
        ivs = _rod_snag_intervals(result, i, rods)
        shown = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in ivs[:MAX_LISTED_INTERVALS])
        more = len(ivs) - MAX_LISTED_INTERVALS
        shown += f" and {more} more" if more > 0 else ""
        out.append(f"snag {rod.snag_s:.1f} s" + (f" ({shown})" if shown else ""))
    if rod.slid_off:
        times = ", ".join(_fmt_t(x) for x in rod.slide_off_times_s)
        out.append("slid off its free end" + (f" at t = {times} s" if times else ""))
    if not result.valid:
        out.append(f"the {result.method} check is invalid (its gates failed)")
    return out or ["not wound"]


def rope_summary(result: RopeCheckResult, rods) -> dict[str, Any]:
    """The rope check's part of a run summary; ``rods``: the rods the check ran with.

    ``RopeCheckResult.to_summary()`` (``rods``: name, wrap_deg, turns_required, wound;
    ``snag_intervals``) with, per rod, ``min_wrap_deg`` (the wrap the pass rule needs),
    ``snag_s``, ``snag_intervals`` (those attributed to the rod), ``slid_off`` and
    ``reasons`` (:func:`rod_failure_reasons`, [] for a wound rod); and ``rope_method``,
    ``rope_valid`` and ``rope_tolerance_deg``.
    """
    s = result.to_summary()
    tol = float(result.options.get("tolerance_deg", DEFAULT_TOLERANCE_DEG))
    for i, (entry, rod) in enumerate(zip(s["rods"], result.rods, strict=True)):
        entry["min_wrap_deg"] = round(360.0 * float(rod.turns_required) - tol, 3)
        entry["snag_s"] = round(float(rod.snag_s), 4)
        entry["snag_intervals"] = [
            [round(a, 4), round(b, 4)] for a, b in _rod_snag_intervals(result, i, rods)
        ]
        entry["slid_off"] = bool(rod.slid_off)
        entry["reasons"] = rod_failure_reasons(result, i, rods)
    s.pop("method", None)
    s.pop("valid", None)
    s["rope_method"] = result.method
    s["rope_valid"] = bool(result.valid)
    s["rope_tolerance_deg"] = tol
    return s
