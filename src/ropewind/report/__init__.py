"""The report of a winding: FS and PT simulated side by side, checked against limits, as HTML.

:func:`run_report` (``ropewind run``) simulates the scenario with both moving frames, in parallel
processes where cores allow, and writes into one folder::

    DIR/report.html      self-contained (figures as base64 data URIs, inline CSS, no URLs)
    DIR/summary.json     {"fs": {...}, "pt": {...}}: the summaries of ropewind.sim.closed_loop
    DIR/figures/*.png    the FS-vs-PT figures of the report
    DIR/fs/, DIR/pt/     per frame: log.rwlog, summary.json, figures/*.png (incl. arm_3d.gif),
                         rope.json (if the rope check is available)

The modules, one concept each:

* :mod:`ropewind.report.results`: :class:`FrameRun` and :class:`Report` (plain data, the
  verdict over every run's checks),
* :mod:`ropewind.report.frame`: :func:`simulate_frame`, one frame's run and its folder,
* :mod:`ropewind.report.comparison`: the FS-vs-PT figures, drawn from the frames' files,
* :mod:`ropewind.report.pipeline`: :func:`run_report` and :func:`execute_report` (worker
  processes, progress through a callback ``progress(text, fraction)``),
* :mod:`ropewind.report.html`: :func:`write_html`, the page.

The pass/fail limits and the checks (:data:`LIMITS`, :func:`check_summary`,
:func:`summary_verdict`, ...) are :mod:`ropewind.sim.verdict`'s, re-exported here. Layout of the
page: ``docs/report.md``.
"""

from __future__ import annotations

from ropewind.report.frame import rope_check_available, simulate_frame
from ropewind.report.html import SUMMARY_LABELS, expected_images, write_html
from ropewind.report.pipeline import FrameRunError, Progress, execute_report, run_report
from ropewind.report.results import FrameRun, Report
from ropewind.sim.verdict import (
    LIMITS,
    MAX_JOINT_VELOCITY_RATIO,
    MAX_PATH_DISTANCE_MM,
    MAX_TORQUE_RATIO,
    MIN_FINAL_THETA,
    MIN_JOINT_LIMIT_MARGIN_DEG,
    REQUIRED_STATUS,
    ROPE_RULE,
    VERDICT_FAIL,
    VERDICT_INCOMPLETE,
    VERDICT_PASS,
    Check,
    Limit,
    check_summary,
    rope_checks,
    summary_verdict,
    verdict_headline,
    verdict_of,
)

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
    "SUMMARY_LABELS",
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
    "FrameRunError",
    "Progress",
    "Report",
    "check_summary",
    "run_report",
    "simulate_frame",
    "write_html",
    "expected_images",
    "rope_check_available",
]
