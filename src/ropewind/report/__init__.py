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

# The verdict's names, as they were when the checks lived here (sim.verdict.__all__ lists them).
from ropewind.sim.verdict import LIMITS as LIMITS
from ropewind.sim.verdict import MAX_JOINT_VELOCITY_RATIO as MAX_JOINT_VELOCITY_RATIO
from ropewind.sim.verdict import MAX_PATH_DISTANCE_MM as MAX_PATH_DISTANCE_MM
from ropewind.sim.verdict import MAX_TORQUE_RATIO as MAX_TORQUE_RATIO
from ropewind.sim.verdict import MIN_FINAL_THETA as MIN_FINAL_THETA
from ropewind.sim.verdict import MIN_JOINT_LIMIT_MARGIN_DEG as MIN_JOINT_LIMIT_MARGIN_DEG
from ropewind.sim.verdict import REQUIRED_STATUS as REQUIRED_STATUS
from ropewind.sim.verdict import ROPE_RULE as ROPE_RULE
from ropewind.sim.verdict import VERDICT_FAIL as VERDICT_FAIL
from ropewind.sim.verdict import VERDICT_INCOMPLETE as VERDICT_INCOMPLETE
from ropewind.sim.verdict import VERDICT_PASS as VERDICT_PASS
from ropewind.sim.verdict import Check as Check
from ropewind.sim.verdict import Limit as Limit
from ropewind.sim.verdict import check_summary as check_summary
from ropewind.sim.verdict import rope_checks as rope_checks
from ropewind.sim.verdict import summary_verdict as summary_verdict
from ropewind.sim.verdict import verdict_headline as verdict_headline
from ropewind.sim.verdict import verdict_of as verdict_of

__all__ = [
    "SUMMARY_LABELS",
    "FrameRun",
    "FrameRunError",
    "Progress",
    "Report",
    "execute_report",
    "expected_images",
    "rope_check_available",
    "run_report",
    "simulate_frame",
    "write_html",
]
