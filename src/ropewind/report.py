"""The report of a winding: FS and PT simulated side by side, checked against limits, as HTML.

:func:`run_report` (``ropewind run``) simulates the scenario with both moving frames, in parallel
processes where cores allow, and writes into one folder::

    DIR/report.html      self-contained (figures as base64 data URIs, inline CSS, no URLs)
    DIR/summary.json     {"fs": {...}, "pt": {...}}: the summaries of ropewind.sim.closed_loop
    DIR/figures/*.png    the FS-vs-PT figures of the report
    DIR/fs/, DIR/pt/     per frame: log.rwlog, summary.json, figures/*.png (incl. arm_3d.gif),
                         rope.json (if the rope check is available)

The pass/fail limits are the named constants below (:data:`LIMITS`) and the rope check of every
rod; :func:`check_summary` applies them to one summary, :func:`summary_verdict` gives the
summary's ``verdict`` (PASS / FAIL / INCOMPLETE), ``wound_all`` and ``checks``. Layout of the
page: ``docs/report.md``.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import multiprocessing
import os
import platform
import queue as _queue
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.exceptions import InvalidInputError, RopewindError

__all__ = [
    "execute_report",
    "MAX_PATH_DISTANCE_MM",
    "MAX_TORQUE_RATIO",
    "MAX_JOINT_VELOCITY_RATIO",
    "MIN_JOINT_LIMIT_MARGIN_DEG",
    "MIN_FINAL_THETA",
    "REQUIRED_STATUS",
    "LIMITS",
    "ROPE_RULE",
    "VERDICT_PASS",
    "VERDICT_FAIL",
    "VERDICT_INCOMPLETE",
    "rope_checks",
    "summary_verdict",
    "verdict_of",
    "verdict_headline",
    "Limit",
    "Check",
    "FrameRun",
    "Report",
    "check_summary",
    "run_report",
    "simulate_frame",
    "write_html",
    "expected_images",
    "rope_check_available",
]

# --------------------------------------------------------------------------- limits
MAX_PATH_DISTANCE_MM = 1.0
"""Largest distance of the TCP to the path during the traversal [mm] (pass if ≤)."""
MAX_TORQUE_RATIO = 1.0
"""Largest max_i |τ_i| / τ_max,i over the run [-] (pass if ≤)."""
MAX_JOINT_VELOCITY_RATIO = 1.0
"""Largest max_i |q̇_i| / q̇_max,i over the run [-] (pass if ≤)."""
MIN_JOINT_LIMIT_MARGIN_DEG = 0.0
"""The smallest distance of any joint to its limits must exceed this [deg] (pass if >)."""
MIN_FINAL_THETA = 0.999
"""The path parameter ϑ* at the end of the run [-] (pass if ≥): the path was traversed."""
REQUIRED_STATUS = "completed"
"""The run must end with this status (not aborted)."""


@dataclass(frozen=True)
class Limit:
    """A pass/fail limit on one summary key.

    Attributes:
        key: the summary key (``rope.<rod>`` for the rope check of a rod).
        label: what is checked, in words.
        op: "<=", ">=", ">", "==" or "wound" (the rope check's rule, :data:`ROPE_RULE`).
        value: the limit.
        unit: unit of the value ("" for none).
        needs_full_run: not applicable to a run truncated with ``t_end_s``.
        rule: the limit in words when more than the value decides (the rope); "" otherwise.
    """

    key: str
    label: str
    op: str
    value: Any
    unit: str = ""
    needs_full_run: bool = False
    rule: str = ""

    @property
    def text(self) -> str:
        if self.rule:
            return self.rule
        v = self.value if isinstance(self.value, str) else f"{self.value:g}"
        return f"{self.op} {v}" + (f" {self.unit}" if self.unit else "")


LIMITS: tuple[Limit, ...] = (
    Limit("status", "run status", "==", REQUIRED_STATUS),
    Limit(
        "max_path_distance_mm",
        "path distance during traversal",
        "<=",
        MAX_PATH_DISTANCE_MM,
        "mm",
    ),
    Limit("max_torque_ratio", "max |τᵢ|/τ_max,i", "<=", MAX_TORQUE_RATIO),
    Limit("max_joint_velocity_ratio", "max |q̇ᵢ|/q̇_max,i", "<=", MAX_JOINT_VELOCITY_RATIO),
    Limit(
        "min_joint_limit_margin_deg",
        "min joint-limit margin",
        ">",
        MIN_JOINT_LIMIT_MARGIN_DEG,
        "deg",
    ),
    Limit("final_theta", "final ϑ*", ">=", MIN_FINAL_THETA, needs_full_run=True),
)
"""The limits on summary values; the rope adds one check per rod (:func:`rope_checks`)."""

ROPE_RULE = "wound: final wrap ≥ 360° × turns − tolerance, kept once reached, no snag"
"""The rope check of a rod (``ropewind.winding.rope.check_rope``, geometric model)."""

VERDICT_PASS, VERDICT_FAIL, VERDICT_INCOMPLETE = "PASS", "FAIL", "INCOMPLETE"
"""The verdict of a run: every check passed; a check failed; none failed but some were not
applicable (a run cut short with ``t_end_s``: the rope and the final ϑ* are not checked)."""


@dataclass(frozen=True)
class Check:
    """One limit applied to one summary.

    Attributes:
        limit: the limit.
        value: the summary value (None if missing).
        passed: True / False, or None when not applicable (truncated run, no traversal).
        note: why it failed (the rope: the rod's reasons) or why it is not applicable, or "".
    """

    limit: Limit
    value: Any
    passed: bool | None
    note: str = ""

    @property
    def verdict(self) -> str:
        return {True: "pass", False: "FAIL", None: "n/a"}[self.passed]

    @property
    def is_rope(self) -> bool:
        return self.limit.op == "wound"

    def to_dict(self) -> dict[str, Any]:
        """``{name, key, value, limit, passed, note}`` (JSON-ready) for ``summary["checks"]``."""
        return {
            "name": self.limit.label,
            "key": self.limit.key,
            "value": _jsonable(self.value),
            "limit": self.limit.text,
            "passed": self.passed,
            "note": self.note,
        }

    def describe(self) -> str:
        """One line: what was checked, the value, the limit, the verdict and the note."""
        if self.is_rope:
            name = self.limit.key.split(".", 1)[-1]
            head = f"rope on rod {name}" if self.limit.key.startswith("rope.") else "rope"
            if self.passed is None:
                return f"{head}: not checked ({self.note})"
            state = "wound" if self.passed else "NOT wound"
            w = "" if self.value is None else f" ({_fmt_num(self.value)} deg)"
            return f"{head}{w}: {state}" + (f": {self.note}" if self.note else "")
        line = f"{self.limit.label} = {_fmt_num(self.value)} (limit {self.limit.text})"
        if self.passed is None:
            return f"{line}: n/a" + (f" ({self.note})" if self.note else "")
        return f"{line}: {self.verdict}" + (f" ({self.note})" if self.note else "")


def _fmt_num(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "–" if v is None else str(v)


def check_summary(summary: Mapping[str, Any], truncated: bool | None = None) -> list[Check]:
    """Apply :data:`LIMITS` and the rope check to one run's summary: the one definition of
    a run's verdict (:func:`summary_verdict`, the report, the command line).

    Args:
        summary: a summary of :func:`ropewind.sim.closed_loop.simulate`.
        truncated: the run was cut short (``t_end_s``): checks that need the whole run (the
            final ϑ*, the rope) are not applicable. None: the summary's ``truncated``.

    Returns:
        One :class:`Check` per limit, in the order of :data:`LIMITS`, then the rope checks
        (:func:`rope_checks`).
    """
    if truncated is None:
        truncated = bool(summary.get("truncated", False))
    out = []
    for lim in LIMITS:
        v = summary.get(lim.key)
        if lim.needs_full_run and truncated:
            out.append(Check(lim, v, None, "truncated run"))
            continue
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            note = "no traversal samples" if lim.key == "max_path_distance_mm" else "no value"
            # a missing value of a required quantity fails, except the traversal distance of a
            # truncated run that ended before the traversal started
            passed = None if (truncated and lim.key == "max_path_distance_mm") else False
            out.append(Check(lim, v, passed, note))
            continue
        if lim.op == "==":
            ok = v == lim.value
        elif lim.op == "<=":
            ok = v <= lim.value
        elif lim.op == ">=":
            ok = v >= lim.value
        elif lim.op == ">":
            ok = v > lim.value
        else:  # pragma: no cover - LIMITS are fixed above
            raise ValueError(lim.op)
        out.append(Check(lim, v, bool(ok)))
    return out + rope_checks(summary, truncated)


def rope_checks(summary: Mapping[str, Any], truncated: bool) -> list[Check]:
    """The rope check of a summary: one :class:`Check` per rod (``summary["rods"]``, written by
    :func:`ropewind.sim.rope_check.rope_summary`), value = the final wrap [deg].

    A rod passes if it is wound (and a physics check's result is valid); the note of a rod
    that fails gives its reasons. Not applicable (None) for a truncated run. A summary without
    a rope result (the check could not run) gives one failing check ``rope``.
    """
    rods = summary.get("rods")
    err = summary.get("rope_error")
    if err or not isinstance(rods, list) or not rods:
        lim = Limit("rope", "rope wound on every rod", "wound", None, "deg", True, ROPE_RULE)
        why = err or "no rope check in the summary"
        if truncated:
            return [Check(lim, None, None, f"truncated run; {why}")]
        return [Check(lim, None, False, why)]
    valid = summary.get("rope_valid", summary.get("valid", True)) is not False
    out = []
    for r in rods:
        name = str(r.get("name"))
        need = r.get("min_wrap_deg")
        if need is None:  # an older summary: the rule's default tolerance
            need = 360.0 * float(r.get("turns_required") or 0.0) - 15.0
        lim = Limit(f"rope.{name}", f"rope wound on rod {name}", "wound", float(need), "deg",
                    True, f"≥ {float(need):.0f} deg, kept once reached, no snag")  # fmt: skip
        w = r.get("wrap_deg")
        if truncated:
            out.append(Check(lim, w, None, "truncated run: the rope was not checked"))
            continue
        ok = bool(r.get("wound")) and valid
        reasons = list(r.get("reasons") or [])
        if not valid and not any("invalid" in x for x in reasons):
            reasons.append("the physics check is invalid (its gates failed)")
        if not ok and not reasons:
            reasons = ["not wound"]
        out.append(Check(lim, w, ok, "" if ok else "; ".join(reasons)))
    return out


def verdict_of(checks: Sequence[Check]) -> str:
    """:data:`VERDICT_FAIL` if a check failed, else :data:`VERDICT_INCOMPLETE` if one is not
    applicable, else :data:`VERDICT_PASS`."""
    if any(c.passed is False for c in checks):
        return VERDICT_FAIL
    if any(c.passed is None for c in checks):
        return VERDICT_INCOMPLETE
    return VERDICT_PASS


def summary_verdict(summary: Mapping[str, Any], truncated: bool | None = None) -> dict[str, Any]:
    """The verdict keys of a run summary, from :func:`check_summary`:

    * ``verdict``: "PASS", "FAIL" or "INCOMPLETE" (:func:`verdict_of`),
    * ``wound_all``: the rope check ran, its result is valid and every rod is wound (at the
      end of the log; a truncated run's rope check is n/a nonetheless),
    * ``checks``: ``[{name, key, value, limit, passed, note}]`` for every limit judged, the
      rope included (``passed`` None: not applicable).
    """
    checks = check_summary(summary, truncated)
    rods = summary.get("rods")
    wound_all = bool(
        isinstance(rods, list) and rods and not summary.get("rope_error")
        and summary.get("rope_valid", summary.get("valid", True)) is not False
        and all(bool(r.get("wound")) for r in rods)
    )  # fmt: skip
    return {
        "verdict": verdict_of(checks),
        "wound_all": wound_all,
        "checks": [c.to_dict() for c in checks],
    }


def _and(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def verdict_headline(verdict: str, checks: Sequence[Check], t_end_s: float | None = None) -> str:
    """One line for a verdict: PASS / FAIL / INCOMPLETE and what it rests on.

    ``checks``: the checks of every run (for the counts and what was not checked);
    ``t_end_s``: where a run cut short with ``t_end_s`` stopped [s], or None.
    """
    failed = [c for c in checks if c.passed is False]
    na = [c for c in checks if c.passed is None]
    rods = sorted({c.limit.key.split(".", 1)[-1] for c in na if c.is_rope and "." in c.limit.key})
    not_checked = []
    if any(c.is_rope for c in na):
        not_checked.append("the rope" + (f" (rods {', '.join(rods)})" if rods else ""))
    not_checked += sorted({c.limit.label for c in na if not c.is_rope})
    cut = f"run cut short at t = {t_end_s:.1f} s" if t_end_s is not None else ""
    if verdict == VERDICT_PASS:
        return "PASS: every check within its limit, every rod wound"
    if verdict == VERDICT_FAIL:
        n_rope = sum(1 for c in failed if c.is_rope)
        what = f"{len(failed)} check{'s' if len(failed) != 1 else ''} failed"
        if n_rope:
            what += f" ({n_rope} rod{'s' if n_rope != 1 else ''} not wound)"
        if na:
            what += f"; not checked{f' ({cut})' if cut else ''}: {_and(not_checked)}"
        return f"FAIL: {what}"
    were = "were" if len(not_checked) > 1 else "was"
    return (
        f"INCOMPLETE: {cut + ': ' if cut else ''}{_and(not_checked)} {were} not checked; "
        "every check that ran passed"
    )


# --------------------------------------------------------------------------- rope check
def rope_check_available() -> bool:
    """True if ``ropewind.winding.rope.check_rope`` can be imported."""
    try:
        from ropewind.winding.rope import check_rope  # noqa: F401
    except ImportError:
        return False
    return True


def _rope_check(res, scenario):
    """The rope check of a result (:func:`ropewind.sim.rope_check.check_rope_signals`, the
    scenario's rods and rope) for the figures and rope.json; returns (RopeCheckResult or None,
    error text or "")."""
    try:
        from ropewind.sim.rope_check import check_rope_signals
    except ImportError as exc:
        return None, f"rope check not available ({exc})"
    if np.asarray(res["t"]).size < 2:
        return None, "rope check: fewer than 2 samples"
    try:
        rr = check_rope_signals(scenario, res.signals)
    except Exception as exc:  # noqa: BLE001 - the report shows the failure instead of dying
        return None, f"rope check failed: {type(exc).__name__}: {exc}"
    return rr, ""


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x


# --------------------------------------------------------------------------- one frame
@dataclass
class FrameRun:
    """What one frame's worker produced.

    Attributes:
        frame: "fs" or "pt".
        out_dir: its folder (DIR/fs or DIR/pt).
        log_path: the log.
        summary: the run summary.
        figures: name -> PNG of the per-frame figures.
        animation: the GIF of the arm, or None.
        rope_summary: ``RopeCheckResult.to_summary()``, or None.
        rope_note: why there is no rope check, or "".
        wall_s: wall time of the worker [s].
        stage_s: wall time per stage (simulation, figures, rope check, 3D animation) [s].
    """

    frame: str
    out_dir: Path
    log_path: Path
    summary: dict[str, Any]
    figures: dict[str, Path] = field(default_factory=dict)
    animation: Path | None = None
    rope_summary: dict[str, Any] | None = None
    rope_note: str = ""
    wall_s: float = 0.0
    stage_s: dict[str, float] = field(default_factory=dict)


_PROGRESS_QUEUE = None


class FrameRunError(RopewindError, RuntimeError):
    """A frame's worker failed (the message names the frame and the original error)."""


def _simulate_frame_portable(*args, **kwargs) -> FrameRun:
    """:func:`simulate_frame` for a worker process: ropewind errors cross the process boundary
    as single-message errors (some carry structured fields that pickle cannot rebuild)."""
    try:
        return simulate_frame(*args, **kwargs)
    except RopewindError as e:
        frame = args[1] if len(args) > 1 else kwargs.get("frame", "?")
        msg = f"[{frame}] {e}"
        if isinstance(e, ValueError):
            raise InvalidInputError(msg) from None
        raise FrameRunError(msg) from None


def _init_worker(q) -> None:
    """Pool initializer: route the simulation's progress bar to the parent's queue."""
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = q
    os.environ.setdefault("MPLBACKEND", "Agg")


class _QueueBar:
    """Stands in for ``tqdm.tqdm`` inside a worker: sends (frame, n, total) to the parent."""

    frame = ""

    def __init__(self, iterable=None, total=None, **kwargs) -> None:
        self.iterable = iterable
        self.total = total
        self.n = 0
        self.disable = False

    def _send(self) -> None:
        if _PROGRESS_QUEUE is not None:
            try:
                _PROGRESS_QUEUE.put_nowait(
                    ("sim", self.frame, float(self.n), float(self.total or 0))
                )
            except Exception:  # noqa: BLE001 - progress is cosmetic
                pass

    def refresh(self, *a, **k) -> None:
        self._send()

    def update(self, n=1) -> None:
        self.n += n
        self._send()

    def close(self) -> None:
        self._send()

    def set_postfix(self, *a, **k) -> None:
        pass

    def set_description(self, *a, **k) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __iter__(self):
        for x in self.iterable:
            yield x
            self.update()


def _stage(frame: str, text: str) -> None:
    if _PROGRESS_QUEUE is not None:
        try:
            _PROGRESS_QUEUE.put_nowait(("stage", frame, text, 0.0))
        except Exception:  # noqa: BLE001 - progress is cosmetic
            pass


def simulate_frame(
    scenario,
    frame: str,
    out_dir,
    t_end_s: float | None = None,
    progress: bool = False,
    animation_frames: int = 30,
    simulate_fn=None,
) -> FrameRun:
    """Simulate one frame and write its folder: log, summary, figures, rope check, animation.

    Runs in a worker process of :func:`run_report` (or in-process with one job).

    Args:
        scenario: the scenario.
        frame: "fs" or "pt".
        out_dir: the frame's folder (created).
        t_end_s: stop the simulation at this time [s] (quick checks), or None for the full run.
        progress: show progress (through the parent's queue in a worker, else a tqdm bar).
        animation_frames: frames of the arm animation (0: none).
        simulate_fn: what runs the winding, called like
            :func:`ropewind.sim.closed_loop.simulate` (default: it); ``ropewind execute``
            passes :func:`ropewind.rt.execute.execute` bound to a robot.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ropewind.plotting import _save, fig_rope_wrap, save_all
    from ropewind.robot import lwr4
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.setup import build_path
    from ropewind.viewer import render_gif, scene_from_result

    wall0 = time.perf_counter()
    d = Path(out_dir)
    fig_dir = d / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    if progress and _PROGRESS_QUEUE is not None:
        import tqdm as _tqdm_mod

        _QueueBar.frame = frame
        _tqdm_mod.tqdm = _QueueBar  # simulate() does "from tqdm import tqdm" at call time
    stage_s: dict[str, float] = {}
    t_stage = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t_stage
        now = time.perf_counter()
        stage_s[name] = now - t_stage
        t_stage = now

    _stage(frame, "simulating")
    res = (simulate_fn or simulate)(
        scenario, frame=frame, log_path=d / "log.rwlog", progress=progress, t_end_s=t_end_s
    )
    if "verdict" not in res.summary:  # a run that ended before its summary was built
        res.summary.update(summary_verdict(res.summary))
    (d / "summary.json").write_text(json.dumps(_jsonable(res.summary), indent=2))
    lap("simulation")
    _stage(frame, "figures")
    robot = lwr4(tool_offset=scenario.robot.tool_offset_m)
    try:
        path_points = build_path(scenario)(np.linspace(0.0, 1.0, 2000))
    except Exception:  # noqa: BLE001 - the path was built by simulate(); keep the figures going
        path_points = None
    paths = save_all(res, fig_dir, robot=robot, rods=scenario.rods, path_points=path_points)
    figures = {p.stem: p for p in paths}
    if "cycle_us" in res.signals:  # a real-time run: its timing
        from ropewind.plotting import fig_timing

        figures["timing"] = _save(fig_timing(res), fig_dir / "timing.png", 110)
    lap("figures")
    rr, note = _rope_check(res, scenario)
    rope_summary = None
    if rr is not None:
        from ropewind.sim.rope_check import rod_failure_reasons

        rope_summary = _jsonable(rr.to_summary())
        rope_summary["details"] = [
            {
                "name": r.name,
                "final_wrap_deg": float(r.final_wrap_deg),
                "turns_required": float(r.turns_required),
                "first_contact_s": r.first_contact_s,
                "unwrap_events": _jsonable(list(r.unwrap_events)),
                "slid_off": bool(r.slid_off),
                "snag_s": float(getattr(r, "snag_s", 0.0) or 0.0),
                "wound": bool(r.wound),
                "reasons": rod_failure_reasons(rr, i, scenario.rods),
            }
            for i, r in enumerate(rr.rods)
        ]
        (d / "rope.json").write_text(json.dumps(rope_summary, indent=2))
        figures["rope_wrap"] = _save(
            fig_rope_wrap(rr, t=getattr(rr, "t", None)), fig_dir / "rope_wrap.png", 110
        )
        np.savez_compressed(
            d / "rope_wrap.npz",
            t=np.asarray(getattr(rr, "t", res["t"])),
            **{f"wrap_{r.name}": np.asarray(r.wrap_deg) for r in rr.rods},
        )
    lap("rope check")
    anim = None
    if animation_frames > 0:
        _stage(frame, "3D animation")
        scene = scene_from_result(
            res,
            robot=robot,
            rods=scenario.rods,
            anchor=scenario.rope.anchor,
            path_points=path_points,
            rate_hz=10.0,
        )
        anim = fig_dir / "arm_3d.gif"
        render_gif(scene, anim, n_frames=animation_frames)
        lap("3D animation")
    _stage(frame, "done")
    return FrameRun(
        frame=frame,
        out_dir=d,
        log_path=d / "log.rwlog",
        summary=dict(res.summary),
        figures=figures,
        animation=anim,
        rope_summary=rope_summary,
        rope_note=note,
        wall_s=time.perf_counter() - wall0,
        stage_s=stage_s,
    )


# --------------------------------------------------------------------------- the whole report
COMPARISON_NAMES = (
    "fig4_09_distance",
    "fig4_10_tangential",
    "fig4_11_theta",
    "fig4_12_transversal",
    "fig4_15_orientation_error",
    "fig4_16_torques",
    "fig4_17_joints",
    "fig4_25_spool_motor",
    "fig4_26_external_torques",
)
"""The FS-vs-PT figures of the report (keys of ``ropewind.plotting.COMPARISON_FIGURES``)."""


@dataclass
class Report:
    """The outcome of :func:`run_report`.

    Attributes:
        out_dir: the report folder.
        html_path: DIR/report.html.
        summary_path: DIR/summary.json.
        runs: frame -> :class:`FrameRun`.
        checks: frame -> checks.
        elapsed_s: wall time of the whole run, simulations to report [s].
        truncated: the runs were cut short with ``t_end_s``.
        comparison: name -> PNG of the FS-vs-PT figures.
    """

    out_dir: Path
    html_path: Path
    summary_path: Path
    runs: dict[str, FrameRun]
    checks: dict[str, list[Check]]
    elapsed_s: float
    truncated: bool
    comparison: dict[str, Path]

    @property
    def verdict(self) -> str:
        """ "PASS", "FAIL" or "INCOMPLETE" over every run's checks (:func:`verdict_of`)."""
        return verdict_of([c for cs in self.checks.values() for c in cs])

    @property
    def passed(self) -> bool:
        """Every check of every run passed (the verdict is PASS: not for a truncated run)."""
        return self.verdict == VERDICT_PASS

    @property
    def t_end_s(self) -> float | None:
        """Where a truncated run stopped [s] (the longest of the runs), or None."""
        ends = [
            r.summary.get("duration_s") or 0.0
            for r in self.runs.values()
            if r.summary.get("status") == REQUIRED_STATUS
        ]
        return max(ends) if self.truncated and ends else None

    @property
    def headline(self) -> str:
        """The verdict in one line (:func:`verdict_headline`)."""
        checks = [c for cs in self.checks.values() for c in cs]
        return verdict_headline(self.verdict, checks, self.t_end_s)

    def problems(self, not_applied: bool = False) -> list[str]:
        """One line per failed check (with ``not_applied`` also per check not applied),
        prefixed by the frame: "[fs] rope on rod A (357 deg): NOT wound: snag 3.2 s (...)"."""
        return [
            f"[{fr}] {c.describe()}"
            for fr, cs in self.checks.items()
            for c in cs
            if c.passed is False or (not_applied and c.passed is None)
        ]


def run_report(
    scenario,
    out_dir,
    *,
    frames: Sequence[str] = ("fs", "pt"),
    t_end_s: float | None = None,
    jobs: int | None = None,
    progress: bool | None = None,
    animation_frames: int = 30,
    on_message: Callable[[str], None] | None = None,
) -> Report:
    """Simulate the scenario with each frame and write the report folder (module docstring).

    Args:
        scenario: the scenario.
        out_dir: the report folder (created).
        frames: the moving frames to compare.
        t_end_s: stop every simulation at this time [s] (quick checks); None: full runs.
        jobs: worker processes; default min(len(frames), os.cpu_count()). 1 runs in-process.
        progress: progress bar: True, False, or None (only on a terminal).
        animation_frames: frames of each arm animation (0: none).
        on_message: called with short status lines, or None.

    Returns:
        The :class:`Report`.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frames = list(frames)
    n_jobs = jobs if jobs is not None else min(len(frames), os.cpu_count() or 1)
    n_jobs = max(1, min(int(n_jobs), len(frames)))
    runs: dict[str, FrameRun] = {}
    fig_dir = out / "figures"
    tool = scenario.robot.tool_offset_m
    if n_jobs == 1:
        for fr in frames:
            show = bool(progress) if progress is not None else None
            runs[fr] = simulate_frame(
                scenario,
                fr,
                out / fr,
                t_end_s,
                progress=_tty() if show is None else show,
                animation_frames=animation_frames,
            )
        if on_message:
            on_message("writing the report")
        comparison = _comparison_figures(tool, _rope_inputs(runs), fig_dir, None)
    else:
        runs, comparison = _run_parallel(
            scenario, frames, out, t_end_s, n_jobs, progress, animation_frames
        )
    summary_path = out / "summary.json"
    summary_path.write_text(
        json.dumps({fr: _jsonable(r.summary) for fr, r in runs.items()}, indent=2)
    )
    return _finish_report(scenario, out, runs, comparison, t_end_s, t0, n_jobs)


def _finish_report(scenario, out: Path, runs: dict[str, FrameRun], comparison, t_end_s, t0: float,
                   n_jobs: int = 1) -> Report:  # fmt: skip
    """Check every run's summary against the limits and write DIR/report.html."""
    truncated = any(
        r.summary.get("truncated", t_end_s is not None) for r in runs.values()
    )  # fmt: skip
    rep = Report(
        out_dir=out,
        html_path=out / "report.html",
        summary_path=out / "summary.json",
        runs=runs,
        checks={fr: check_summary(r.summary) for fr, r in runs.items()},
        elapsed_s=time.perf_counter() - t0,
        truncated=truncated,
        comparison=comparison,
    )
    write_html(rep, scenario, n_jobs=n_jobs)
    return rep


def execute_report(
    scenario,
    robot: str,
    out_dir,
    *,
    frame: str | None = None,
    t_end_s: float | None = None,
    progress: bool | None = None,
    animation_frames: int = 30,
) -> Report:
    """Run the winding against ``robot`` at the wall clock (``ropewind execute``) and write
    the folder: DIR/log.rwlog, DIR/summary.json (the run's summary with the timing keys of
    :func:`ropewind.rt.runner.timing_summary`), DIR/figures/ (with ``timing.png``, the
    cycle-time histogram), DIR/report.html.

    Args:
        scenario: the scenario.
        robot: ``udp://HOST:PORT`` or ``sim`` (:func:`ropewind.rt.execute.connect`).
        out_dir: the folder (created).
        frame: "fs" or "pt" (default: the scenario's).
        t_end_s: stop at this robot time [s], or None for the whole winding.
        progress: progress bar: True, False, or None (only on a terminal).
        animation_frames: frames of the arm animation (0: none).
    """
    import functools

    from ropewind.rt.execute import execute

    t0 = time.perf_counter()
    out = Path(out_dir)
    fr = frame or scenario.orientation.frame
    run = simulate_frame(
        scenario, fr, out, t_end_s, progress=_tty() if progress is None else bool(progress),
        animation_frames=animation_frames, simulate_fn=functools.partial(execute, robot=robot),
    )  # fmt: skip
    runs = {fr: run}
    comparison = _comparison_figures(scenario.robot.tool_offset_m, _rope_inputs(runs),
                                     out / "figures", None)  # fmt: skip
    return _finish_report(scenario, out, runs, comparison, t_end_s, t0)


def _tty() -> bool:
    import sys

    return sys.stderr.isatty()


_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)


def _run_parallel(scenario, frames, out, t_end_s, n_jobs, progress, animation_frames):
    from tqdm import tqdm

    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    bar = tqdm(
        total=100.0 * len(frames),
        desc="ropewind run",
        unit="%",
        disable=None if progress is None else not progress,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}{postfix}",
    )
    done_sim = dict.fromkeys(frames, 0.0)
    stage = dict.fromkeys(frames, "starting")
    # weights of a frame's work: simulation 70 %, figures and animation 30 %
    stage_floor = {"simulating": 0.0, "figures": 70.0, "3D animation": 85.0, "done": 100.0}
    runs: dict[str, FrameRun] = {}
    with ProcessPoolExecutor(
        max_workers=n_jobs, mp_context=ctx, initializer=_init_worker, initargs=(q,)
    ) as pool:
        # One thread per worker (BLAS, OpenMP, numba): the workers already use the cores, and
        # oversubscribed threads slow both down. Spawned children inherit this environment.
        saved = {k: os.environ.get(k) for k in _THREAD_VARS}
        os.environ.update(dict.fromkeys(_THREAD_VARS, "1"))
        try:
            futures = {
                fr: pool.submit(
                    _simulate_frame_portable,
                    scenario,
                    fr,
                    out / fr,
                    t_end_s,
                    not bar.disable,
                    animation_frames,
                )
                for fr in frames
            }
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        try:
            while not all(f.done() for f in futures.values()):
                _drain(q, done_sim, stage, stage_floor, bar, 0.25, t_end_s)
            _drain(q, done_sim, stage, stage_floor, bar, 0.0, t_end_s)
            for fr, f in futures.items():
                runs[fr] = f.result()  # re-raises a worker's exception
                stage[fr] = "done"
                done_sim[fr] = 100.0
            _update_bar(bar, done_sim, stage)
            # the FS-vs-PT figures, split over the workers
            bar.set_postfix_str("comparison figures")
            inputs = _rope_inputs(runs)
            tool = scenario.robot.tool_offset_m
            groups = _split_figures(n_jobs)
            parts = [
                pool.submit(_comparison_figures, tool, inputs, out / "figures", g) for g in groups
            ]
            comparison = {}
            for f in parts:
                comparison.update(f.result())
            order = [*COMPARISON_NAMES, "rope_wrap"]
            comparison = {k: comparison[k] for k in order if k in comparison}
        finally:
            bar.close()
    return runs, comparison


def _split_figures(n: int) -> list[list[str]]:
    """The comparison figures in n groups of similar cost (the joint plots are the heavy ones)."""
    heavy = ["fig4_16_torques", "fig4_17_joints"]
    rest = [k for k in COMPARISON_NAMES if k not in heavy] + ["rope_wrap"]
    if n <= 1:
        return [heavy + rest]
    groups: list[list[str]] = [[] for _ in range(n)]
    groups[0] += heavy
    for i, k in enumerate(rest):
        groups[1 + i % (n - 1)].append(k)
    return [g for g in groups if g]


def _drain(q, done, stage, floor, bar, timeout: float, t_end_s: float | None) -> None:
    try:
        msg = q.get(timeout=timeout) if timeout > 0 else q.get_nowait()
    except _queue.Empty:
        return
    while True:
        kind, fr, a, b = msg
        if kind == "sim" and b > 0:
            total = min(b, t_end_s) if t_end_s else b  # a truncated run ends at t_end_s
            done[fr] = max(done[fr], 70.0 * min(a / total, 1.0))
        elif kind == "stage":
            stage[fr] = a
            done[fr] = max(done[fr], floor.get(a, 0.0))
        try:
            msg = q.get_nowait()
        except _queue.Empty:
            break
    _update_bar(bar, done, stage)


def _update_bar(bar, done, stage) -> None:
    bar.n = sum(done.values())
    bar.set_postfix_str(", ".join(f"{fr}: {s}" for fr, s in stage.items()), refresh=False)
    bar.refresh()


def _rope_inputs(runs: Mapping[str, FrameRun]) -> dict[str, tuple[Path, Any, Path | None]]:
    """frame -> (log, rope summary, rope_wrap.npz or None): what the comparison figures need."""
    out = {}
    for fr, r in runs.items():
        npz = r.out_dir / "rope_wrap.npz"
        out[fr] = (r.log_path, r.rope_summary, npz if npz.is_file() else None)
    return out


def _comparison_figures(tool_offset_m: float, inputs, fig_dir: Path, only) -> dict[str, Path]:
    """Write the FS-vs-PT figures named in ``only`` (None: all) from the logs; name -> PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ropewind.plotting import _save, fig_rope_wrap, save_comparison
    from ropewind.robot import lwr4
    from ropewind.sim.closed_loop import load_result

    names = [k for k in COMPARISON_NAMES if only is None or k in only]
    written: dict[str, Path] = {}
    if names:
        results = {fr: load_result(log) for fr, (log, _, _) in inputs.items()}
        robot = lwr4(tool_offset=tool_offset_m)
        written = save_comparison(results, fig_dir, robot=robot, only=names)
    if only is None or "rope_wrap" in only:
        rope = {
            fr: _RopeFromFiles(summ, np.load(npz))
            for fr, (_, summ, npz) in inputs.items()
            if summ is not None and npz is not None
        }
        if rope and len(rope) == len(inputs):
            fig = fig_rope_wrap(rope, t={fr: v.t for fr, v in rope.items()})
            written["rope_wrap"] = _save(fig, Path(fig_dir) / "rope_wrap.png", 100)
    return written


class _RodFromFiles:
    def __init__(self, name: str, wrap: np.ndarray, info: Mapping[str, Any]) -> None:
        self.name = name
        self.wrap_deg = wrap
        self.final_wrap_deg = float(info.get("final_wrap_deg", wrap[-1] if wrap.size else 0.0))
        self.turns_required = info.get("turns_required", 0.0) or 0.0
        self.first_contact_s = info.get("first_contact_s")
        self.slid_off = bool(info.get("slid_off", False))
        self.wound = bool(info.get("wound", False))
        self.unwrap_events = [tuple(e) for e in info.get("unwrap_events", [])]
        self.snag_s = float(info.get("snag_s", 0.0) or 0.0)


class _RopeFromFiles:
    """The parts of a RopeCheckResult that fig_rope_wrap reads, rebuilt from rope.json + npz."""

    def __init__(self, summary: Mapping[str, Any], npz) -> None:
        self.t = np.asarray(npz["t"])
        self.snag_intervals = [tuple(iv) for iv in summary.get("snag_intervals", [])]
        info = _rod_infos(summary)
        self.rods = [
            _RodFromFiles(k[len("wrap_") :], np.asarray(npz[k]), info.get(k[len("wrap_") :], {}))
            for k in npz.files
            if k.startswith("wrap_")
        ]


def _rod_infos(summary: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """name -> per-rod fields of a rope summary written by :func:`simulate_frame`."""
    if not isinstance(summary, Mapping):
        return {}
    rods = summary.get("details") or summary.get("rods") or []
    out: dict[str, Mapping[str, Any]] = {}
    for r in rods:
        if isinstance(r, Mapping):
            r = dict(r)
            r.setdefault("final_wrap_deg", r.get("wrap_deg"))
            out[str(r.get("name"))] = r
    return out


# --------------------------------------------------------------------------- HTML
#: summary key -> (label, unit, digits)
SUMMARY_LABELS: dict[str, tuple[str, str, int]] = {
    "verdict": ("verdict", "", 0),
    "wound_all": ("every rod wound (at the end of the log)", "", 0),
    "truncated": ("truncated (--t-end)", "", 0),
    "status": ("status", "", 0),
    "abort_reason": ("abort reason", "", 0),
    "abort_time_s": ("abort time", "s", 3),
    "duration_s": ("simulated duration", "s", 2),
    "traversal_time_s": ("traversal time", "s", 2),
    "final_theta": ("final ϑ*", "-", 5),
    "path_length_m": ("path length", "m", 4),
    "max_path_distance_mm": ("max path distance (traversal)", "mm", 4),
    "rms_path_distance_mm": ("RMS path distance (traversal)", "mm", 4),
    "max_orientation_error_deg": ("max orientation error ∠(B, B_d)", "deg", 2),
    "rms_orientation_error_deg": ("RMS orientation error ∠(B, B_d)", "deg", 2),
    "max_torque_ratio": ("max |τᵢ|/τ_max,i", "-", 3),
    "max_joint_velocity_ratio": ("max |q̇ᵢ|/q̇_max,i", "-", 3),
    "min_joint_limit_margin_deg": ("min joint-limit margin", "deg", 2),
    "controller_step_us_median": ("controller step, median", "µs", 1),
    "controller_step_us_p99": ("controller step, 99th percentile", "µs", 1),
    "realtime_factor": ("real-time factor", "x", 1),
    "wall_time_s": ("simulation wall time", "s", 2),
    "scenario": ("scenario", "", 0),
    "frame": ("frame", "", 0),
    "plant": ("plant", "", 0),
    "version": ("ropewind version", "", 0),
    "rope_method": ("rope check method", "", 0),
    "rope_valid": ("rope check result valid", "", 0),
    "rope_tolerance_deg": ("rope check tolerance on the wrap", "deg", 1),
    "rope_error": ("rope check error", "", 0),
}

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1320px;padding:0 1.2em 3em;color:#1b1f24;line-height:1.4}
h1{margin:.6em 0 .2em}h2{border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #d0d7de;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f5f7}td.num{text-align:right;font-variant-numeric:tabular-nums}
.pass{background:#dafbe1;color:#116329;font-weight:600}
.fail{background:#ffebe9;color:#a40e26;font-weight:600}
.na{background:#f6f8fa;color:#57606a}
.verdict{display:inline-block;padding:.3em .9em;border-radius:6px;font-size:1.1em}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{color:#57606a;font-size:.92em}.row{display:flex;gap:1em;flex-wrap:wrap}
.row{align-items:flex-start}.row figure{flex:1 1 560px}nav a{margin-right:.8em}
code{background:#f6f8fa;padding:0 .25em}
.note{color:#57606a}
"""


def _fmt(v: Any, digits: int) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int | float):
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        return f"{v:.{digits}f}" if digits else f"{v:g}"
    return str(v)


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}.get(
        path.suffix.lower(), "application/octet-stream"
    )
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _img(path: Path, alt: str, caption: str) -> str:
    e = html.escape
    return (
        f'<figure><img src="{_data_uri(path)}" alt="{e(alt)}" data-figure="{e(path.stem)}">'
        f"<figcaption>{e(caption)}</figcaption></figure>"
    )


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            out += _flatten(v, key)
        elif k == "rods":
            continue
        else:
            out.append((key, v))
    return out


def expected_images(report: Report) -> int:
    """Number of <img> elements :func:`write_html` puts into the page of ``report``."""
    n = len(report.comparison)
    n += sum(1 for r in report.runs.values() if "fig4_13_path3d" in r.figures)
    n += sum(1 for r in report.runs.values() if r.animation is not None)
    n += sum(1 for r in report.runs.values() if "timing" in r.figures)
    return n


def write_html(report: Report, scenario, n_jobs: int = 1) -> Path:
    """Write ``report.html``: self-contained, every image a base64 data URI."""
    from ropewind.plotting import COMPARISON_FIGURES, FRAME_LABELS

    e = html.escape
    runs, checks = report.runs, report.checks
    frames = list(runs)
    cls = {VERDICT_PASS: "pass", VERDICT_FAIL: "fail"}.get(report.verdict, "na")
    verdict = (
        f'<span class="verdict {cls}" data-verdict="{e(report.verdict)}">'
        f"{e(report.headline)}</span>"
    )
    failed = report.problems()
    if failed:  # every failed check by name, the rods with their reasons
        verdict += '<ul class="failed">' + "".join(f"<li>{e(x)}</li>" for x in failed) + "</ul>"
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>ropewind report: {e(scenario.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>ropewind report: {e(scenario.name)}</h1>",
        f"<p>{verdict}</p>",
        "<p>"
        + " vs ".join(e(FRAME_LABELS.get(f, f)) for f in frames)
        + f" &middot; ropewind {e(__version__)} &middot; {e(now)} &middot; "
        f"whole run {report.elapsed_s:.1f} s wall time ({n_jobs} worker process"
        f"{'es' if n_jobs > 1 else ''}, {os.cpu_count()} cores, Python "
        f"{e(platform.python_version())})</p>",
    ]
    if report.truncated:
        t_end = max((r.summary.get("duration_s") or 0.0) for r in runs.values())
        parts.append(
            f'<p class="note"><b>Truncated run</b> (stopped at t ≈ {t_end:.1f} s with '
            "<code>--t-end</code>, a quick check): the path was not traversed to its end; checks "
            "that need the whole run (the final ϑ*, the rope on every rod) are n/a: "
            "<b>the rope was not checked</b>.</p>"
        )
    parts.append(
        '<nav><a href="#summary">summary</a><a href="#scenario">scenario</a>'
        '<a href="#animation">3D</a><a href="#figures">figures</a><a href="#rope">rope</a>'
        '<a href="#files">files</a></nav>'
    )
    # --- summary table
    head = "".join(f"<th>{e(f.upper())}</th>" for f in frames)
    chk_head = "".join(f"<th>{e(f.upper())} check</th>" for f in frames)
    rows = [
        f'<h2 id="summary">Summary: {" vs ".join(f.upper() for f in frames)}</h2>',
        '<p class="note">Spool orientation: '
        + (
            "the rope-plane law (<code>[orientation] rope_plane = true</code>): the spool axis "
            "kept normal to the rope that leaves the spool, from the thesis' §4.5.3 restated "
            "about each rod's axis"
            if scenario.orientation.rope_plane
            else "the thesis' law (§4.5.3, <code>[orientation] rope_plane = false</code>): the "
            "spool axis from the path alone"
        )
        + f", inclination {scenario.orientation.inclination_deg:g}°.</p>",
        f"<table><tr><th>quantity</th><th>unit</th>{head}<th>limit</th>{chk_head}</tr>",
    ]
    by_key = {fr: {c.limit.key: c for c in checks[fr]} for fr in frames}
    keys = [k for k in SUMMARY_LABELS if any(k in r.summary for r in runs.values())]
    keys += sorted({k for r in runs.values() for k in r.summary} - set(keys))
    # Lists and tables (rods, snag intervals, pre-flight) have their own sections and rows.
    keys = [
        k for k in keys
        if not any(isinstance(r.summary.get(k), list | dict) for r in runs.values())
    ]  # fmt: skip
    for k in keys:
        label, unit, digits = SUMMARY_LABELS.get(k, (k, "", 4))
        vals = "".join(
            f'<td class="num">{e(_fmt(runs[fr].summary.get(k), digits))}</td>' for fr in frames
        )
        lim = next((li for li in LIMITS if li.key == k), None)
        if lim is None:
            cells = "<td></td>" + "".join("<td></td>" for _ in frames)
        else:
            cells = f"<td>{e(lim.text)}</td>"
            for fr in frames:
                c = by_key[fr][k]
                cls = {True: "pass", False: "fail", None: "na"}[c.passed]
                note = f" ({e(c.note)})" if c.note else ""
                cells += f'<td class="{cls}">{c.verdict}{note}</td>'
        rows.append(f"<tr><td>{e(label)}</td><td>{e(unit)}</td>{vals}{cells}</tr>")
    rows += _rope_rows(runs, frames, checks)
    stages = "".join(
        '<td class="num">'
        + e(", ".join(f"{k} {v:.1f}" for k, v in runs[fr].stage_s.items()) or "–")
        + "</td>"
        for fr in frames
    )
    rows.append(
        "<tr><td>worker wall time</td><td>s</td>"
        + "".join(f'<td class="num">{runs[fr].wall_s:.1f}</td>' for fr in frames)
        + "<td></td>" * (1 + len(frames))
        + f"</tr><tr><td>worker stages</td><td>s</td>{stages}"
        + "<td></td>" * (1 + len(frames))
        + "</tr></table>"
    )
    rows.append(
        '<p class="note">Limits (constants in <code>ropewind.report</code>): '
        + "; ".join(e(f"{li.label} {li.text}") for li in LIMITS)
        + "; rope on each rod "
        + e(ROPE_RULE)
        + " (<code>ropewind.winding.rope.check_rope</code>, geometric model).</p>"
    )
    parts += rows
    # --- scenario
    sd = scenario.to_dict()
    parts.append('<h2 id="scenario">Scenario parameters</h2>')
    src = scenario.source_file
    parts.append(f"<p>file: <code>{e(str(src) if src else 'in memory')}</code></p>")
    parts.append("<div class='row'><table><tr><th>key</th><th>value</th></tr>")
    for k, v in _flatten(sd):
        parts.append(f"<tr><td><code>{e(k)}</code></td><td>{e(json.dumps(_jsonable(v)))}</td></tr>")
    parts.append(
        "</table><table><tr><th>rod</th><th>base [m]</th><th>axis</th>"
        "<th>length [m]</th><th>radius [m]</th><th>turns</th></tr>"
    )
    for r in scenario.rods:
        parts.append(
            f"<tr><td>{e(r.name)}</td><td>{e(np.array2string(np.asarray(r.base), precision=4))}"
            f"</td><td>{e(np.array2string(np.asarray(r.axis), precision=3))}</td>"
            f'<td class="num">{r.length_m:g}</td><td class="num">{r.radius_m:g}</td>'
            f'<td class="num">{r.turns:g}</td></tr>'
        )
    parts.append("</table></div>")
    # --- 3D
    parts.append('<h2 id="animation">3D: arm, rods, path and rope</h2>')
    parts.append(
        '<p class="note">Offscreen-rendered animation: capsule links from the link poses of the '
        "logged joint angles, the rods, the desired path (dotted), the TCP trace so far (blue) "
        "and the free rope from the anchor to the spool (red). Interactive: "
        "<code>ropewind view DIR/fs/log.rwlog</code>.</p><div class='row'>"
    )
    for fr in frames:
        if runs[fr].animation is not None:
            parts.append(
                _img(runs[fr].animation, f"3D animation {fr}", f"{FRAME_LABELS.get(fr, fr)}.")
            )
    parts.append("</div>")
    # --- figures
    side = " (" + " and ".join(f.upper() for f in frames) + " side by side)"
    parts.append(f'<h2 id="figures">Figures{side if len(frames) > 1 else ""}</h2>')
    first = ["fig4_09_distance", "fig4_10_tangential", "fig4_11_theta", "fig4_12_transversal"]
    for name in first:
        if name in report.comparison:
            parts.append(_img(report.comparison[name], name, COMPARISON_FIGURES[name][2]))
    parts.append("<div class='row'>")
    for fr in frames:
        p = runs[fr].figures.get("fig4_13_path3d")
        if p is not None:
            num = {"fs": "4.13", "pt": "4.14"}.get(fr, "4.13/4.14")
            parts.append(
                _img(
                    p,
                    f"path3d {fr}",
                    f"The path in 3D with the spool vector B and its desired "
                    f"B_d at exemplary points, {FRAME_LABELS.get(fr, fr)} (Fig. {num}).",
                )
            )
    parts.append("</div>")
    for name in COMPARISON_FIGURES:
        if name not in first and name in report.comparison:
            parts.append(_img(report.comparison[name], name, COMPARISON_FIGURES[name][2]))
    # --- real-time timing (ropewind execute)
    timed = [fr for fr in frames if "timing" in runs[fr].figures]
    if timed:
        parts.append('<h2 id="timing">Real-time execution: cycle times</h2>')
        for fr in timed:
            s = runs[fr].summary
            parts.append(
                f"<p>{e(fr.upper())}: {s.get('cycles')} cycles, "
                f"{s.get('deadline_misses')} deadline misses "
                f"({100 * (s.get('deadline_miss_ratio') or 0.0):.3f} %), cycle p99 "
                f"{e(_fmt(s.get('cycle_us_p99'), 1))} µs, round trip p99 "
                f"{e(_fmt(s.get('rtt_us_p99'), 1))} µs, {s.get('packets_lost')} packets "
                "lost.</p>"
            )
            parts.append(
                _img(
                    runs[fr].figures["timing"],
                    f"timing {fr}",
                    "Histogram of the cycle computation time (state taken to command "
                    "sent) and of the round trip (command sent to the state it produced "
                    "received), log scale; the period is the deadline.",
                )
            )
    # --- rope
    parts.append('<h2 id="rope">Rope wrap per rod</h2>')
    if "rope_wrap" in report.comparison:
        parts.append(
            _img(
                report.comparison["rope_wrap"],
                "rope wrap",
                "Rope wrap angle per rod (ropewind.winding.rope.check_rope, geometric).",
            )
        )
    else:
        notes = {r.rope_note for r in runs.values() if r.rope_note}
        parts.append(
            '<p class="note">No rope check in this report: '
            + e("; ".join(sorted(notes)) or "not available")
            + ".</p>"
        )
    # --- files
    parts.append('<h2 id="files">Files</h2><ul>')
    parts.append('<li><a href="summary.json">summary.json</a></li>')
    for fr in frames:
        rel = (
            runs[fr].out_dir.relative_to(report.out_dir)
            if _is_rel(runs[fr].out_dir, report.out_dir)
            else None
        )
        if rel is not None:
            parts.append(
                f'<li>{e(fr.upper())}: <a href="{e(rel.as_posix())}/log.rwlog">log.rwlog</a>, '
                f'<a href="{e(rel.as_posix())}/summary.json">summary.json</a>, '
                f'<a href="{e(rel.as_posix())}/figures/">figures/</a></li>'
            )
    parts.append("</ul></body></html>")
    report.html_path.write_text("\n".join(parts), encoding="utf-8")
    return report.html_path


def _is_rel(p: Path, base: Path) -> bool:
    try:
        p.relative_to(base)
    except ValueError:
        return False
    return True


def _rope_rows(runs: Mapping[str, FrameRun], frames: list[str],
               checks: Mapping[str, Sequence[Check]]) -> list[str]:  # fmt: skip
    """Table rows of the rope check: per rod the final wrap and its state, the rule and the
    verdict per frame with the reasons of a rod that is not wound."""
    e = html.escape
    rope = {fr: [c for c in checks[fr] if c.is_rope] for fr in frames}
    infos = {fr: _rod_infos(runs[fr].summary) for fr in frames}
    keys: list[str] = []
    for fr in frames:
        for c in rope[fr]:
            if c.limit.key not in keys:
                keys.append(c.limit.key)
    out = []
    for key in keys:
        name = key.split(".", 1)[-1]
        by_fr = {fr: next((c for c in rope[fr] if c.limit.key == key), None) for fr in frames}
        first = next(c for c in by_fr.values() if c is not None)
        vals = ""
        for fr in frames:
            i = infos[fr].get(name)
            if i is None:
                vals += '<td class="num">–</td>'
                continue
            w = i.get("final_wrap_deg")
            state = (
                "wound" if i.get("wound") else ("slid off" if i.get("slid_off") else "not wound")
            )
            w_txt = "–" if w is None else f"{float(w):.0f}°"
            vals += f'<td class="num">{e(w_txt)} ({e(state)})</td>'
        cells = ""
        for fr in frames:
            c = by_fr[fr]
            if c is None:
                cells += '<td class="na">–</td>'
                continue
            cls = {True: "pass", False: "fail", None: "na"}[c.passed]
            note = f" ({e(c.note)})" if c.note else ""
            cells += f'<td class="{cls}">{c.verdict}{note}</td>'
        label = f"rope wound on rod {name} (final wrap)" if key != "rope" else first.limit.label
        out.append(
            f"<tr><td>{e(label)}</td><td>deg</td>{vals}<td>{e(first.limit.text)}</td>{cells}</tr>"
        )
    return out
