"""What a report is made of: one frame's run (:class:`FrameRun`) and the whole report
(:class:`Report`), with the verdict over every run's checks.

Plain data: the pipeline (:mod:`ropewind.report.pipeline`) fills them, the page
(:mod:`ropewind.report.html`) and the command line read them. The checks and the verdict are
:mod:`ropewind.sim.verdict`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ropewind.sim.verdict import (
    REQUIRED_STATUS,
    VERDICT_PASS,
    Check,
    verdict_headline,
    verdict_of,
)

__all__ = ["FrameRun", "Report"]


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


@dataclass
class Report:
    """The outcome of :func:`ropewind.report.run_report` (or ``execute_report``).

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
