"""The lifecycle of one winding run, shared by the lockstep simulation
(:func:`ropewind.sim.closed_loop.run`) and the real-time runner
(:func:`ropewind.rt.runner.run_realtime`), which differ only in how they step.

:class:`WindingRun`: the pre-flight (nothing moves if it fails), the task and the log, the
warm-up of compiled code, the progress, and at the end — whatever ended the run — the summary
(the figures, the rope check, the verdict), the log's trailer and the
:class:`~ropewind.sim.result.SimulationResult`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.sim.cell import warm_up_cell
from ropewind.sim.log import LogWriter, read_log, temp_log_path
from ropewind.sim.preflight import PreflightError, PreflightReport, preflight
from ropewind.sim.progress import ProgressCallback, progress_bar
from ropewind.sim.result import SimulationResult
from ropewind.sim.rope_check import check_rope_signals, rope_summary
from ropewind.sim.setup import WindingSetup
from ropewind.sim.states import RunStatus
from ropewind.sim.summary import RunSummary, summarise
from ropewind.sim.task import WindingTask, run_signals, signal_offsets, warm_up_task
from ropewind.sim.verdict import summary_verdict

__all__ = ["WindingRun", "run_meta", "log_cell", "task_summary"]

PROGRESS_EVERY = 500  # update the progress this many steps apart (a bar costs µs)
#: What only the robot side knows: (logged signal, the robot's attribute), in the log's order.
_ROBOT_SIDE = (("q", "q"), ("dq", "dq"), ("tau_ext", "tau_ext_true"), ("y_t", "p"),
               ("rope_force", "rope_force"), ("wrap_deg", "wrap_deg"))  # fmt: skip


class WindingRun:
    """One run of ``setup`` from its pre-flight to its result.

    Args:
        setup: the :class:`~ropewind.sim.setup.WindingSetup`.
        t_end_s: stop at this robot time [s] instead of after the traversal.
        log_path: the log (a temporary file with ``log_prefix`` if None).
        extra_signals: logged after the run's own signals (the real-time timing).
        extra_meta: added to the log header's metadata.
        chunk_rows: rows per log chunk (None: the writer's default).
        log_prefix: name prefix of a temporary log.

    Raises:
        PreflightError: the pre-flight check failed; nothing was started or written.

    Attributes:
        task: the :class:`~ropewind.sim.task.WindingTask` (the controller side).
        preflight: its :class:`~ropewind.sim.preflight.PreflightReport`.
        offsets: column slices of each signal in a log row.
        writer: the :class:`~ropewind.sim.log.LogWriter` (``writer.row``, ``writer.commit()``).
    """

    def __init__(
        self,
        setup: WindingSetup,
        *,
        t_end_s: float | None = None,
        log_path: str | os.PathLike | None = None,
        extra_signals: dict[str, int] | None = None,
        extra_meta: dict[str, Any] | None = None,
        chunk_rows: int | None = None,
        log_prefix: str = "ropewind-",
    ) -> None:
        # Before anything moves: the whole run is checked (reach, limits, singularities,
        # clearances, feasibility, planned torques and velocities, cell geometry, winding).
        pre = preflight(setup)
        if not pre.ok:
            raise PreflightError(pre)
        self.setup = setup
        self.preflight: PreflightReport = pre
        self.task = WindingTask(setup, t_end_s=t_end_s)
        self.log_path = Path(log_path if log_path is not None else temp_log_path(log_prefix))
        self.meta = run_meta(setup) | (extra_meta or {})
        signals = run_signals(setup.scenario) | (extra_signals or {})
        kw = {} if chunk_rows is None else {"chunk_rows": chunk_rows}
        self.writer = LogWriter(self.log_path, signals, self.meta, **kw)
        self.offsets = signal_offsets(signals)
        self._bar: Any = None
        self._wall0 = time.perf_counter()

    def warm_up(self, cell: bool = True) -> None:
        """Load (on a fresh install: compile) the task's compiled code, and the simulated
        cell's with ``cell``, before the clock starts: the first cycles then take as long as the
        others, and the real-time factor is the loop's."""
        warm_up_task(self.setup)
        if cell:
            warm_up_cell(self.setup)

    def start_clock(self, progress: bool | ProgressCallback, label: str, unit: str) -> None:
        """Start the wall clock of the loop and its progress (``label``: the bar's name)."""
        frame = self.setup.scenario.orientation.frame
        self._bar = progress_bar(progress, self.task.t_nominal_s, f"{label} {frame}", unit)
        self._wall0 = time.perf_counter()

    def show_progress(self, t: float) -> None:
        """Tell the progress that robot time ``t`` [s] is reached."""
        bar = self._bar
        if bar is not None:
            bar.n = min(round(t, 1), bar.total)
            bar.refresh()

    def log_row(self, state, cell) -> np.ndarray:
        """Fill the next log row with the task's signals of its last step and what the robot
        side ``cell`` knows (:func:`log_cell`); the caller may add its own columns, then
        ``writer.commit()``."""
        row = self.writer.row
        task = self.task
        # a simulated cell's robot side is one block: copied with the task's signals
        if not task.fill_row(
            row, self.offsets, state, getattr(cell, "truth", None), getattr(cell, "T", None)
        ):
            log_cell(row, self.offsets, cell, task.pf_started)
        return row

    def finish(
        self, add: Callable[[dict[str, np.ndarray]], dict[str, Any]] | None = None
    ) -> SimulationResult:
        """End the run, however it ended: the summary of the rows logged (with the keys
        ``add(signals)`` returns), the log closed with it, and the result."""
        wall = time.perf_counter() - self._wall0
        task = self.task
        bar = self._bar
        if bar is not None:
            bar.n = bar.total if task.status is RunStatus.COMPLETED else bar.n
            bar.close()
            self._bar = None
        self.writer.flush()
        signals = read_log(self.log_path).signals
        if signals["t"].size == 0:  # not a single cycle ran (a robot link that failed at once)
            summary = RunSummary(status=task.status, abort_reason=task.abort_reason)
        else:
            summary = task_summary(self.setup, signals, task, wall, self.preflight, add)
        self.writer.close({"summary": summary.to_dict()})
        return SimulationResult(signals, summary, self.meta, self.log_path)

    def close_unstarted(self, abort_reason: str) -> None:
        """Close the log of a run that never started (no robot): its summary says why."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        summary = RunSummary(status=RunStatus.ABORTED, abort_reason=abort_reason)
        self.writer.close({"summary": summary.to_dict()})


def run_meta(setup: WindingSetup) -> dict[str, Any]:
    """The log header's metadata of a run of ``setup``."""
    sc = setup.scenario
    return {
        "scenario": sc.to_dict(),
        "frame": sc.orientation.frame,
        "version": __version__,
        "seed": sc.faults.seed,
        "dt_s": sc.sim.dt_s,
        "q_start": setup.q_start,
        "q_init": setup.q_init,
        "psi_start": setup.psi_start,
        "path_length_m": setup.curve.length,
        "rods": [r.name for r in sc.rods],
    }


def log_cell(row: np.ndarray, offs: dict[str, slice], cell, pf_on: bool) -> None:
    """Write what only the robot side knows into a log row: the true state and external
    torque, the TCP, the rope force and wrap angles (and the spool axis before the path
    follower, which logs its own, is on)."""
    truth = getattr(cell, "truth", None)
    if truth is not None:  # the same columns in one block (SimulatedRobot.truth)
        c = offs["q"].start
        row[c : c + truth.shape[0]] = truth
    else:
        for signal, attribute in _ROBOT_SIDE:
            row[offs[signal]] = getattr(cell, attribute)
    if not pf_on:
        row[offs["B"]] = cell.R[:, 2]


def task_summary(
    setup: WindingSetup,
    signals: dict[str, np.ndarray],
    task: WindingTask,
    wall_s: float,
    pre: PreflightReport,
    add: Callable[[dict[str, np.ndarray]], dict[str, Any]] | None = None,
) -> RunSummary:
    """The summary of a finished (or aborted) task: :func:`~ropewind.sim.summary.summarise`,
    the supervisor's saturation count, the rope check, the pre-flight report ``pre``,
    ``truncated`` (stopped by ``t_end_s`` before the winding's nominal end), the keys of
    ``add(signals)``, and the verdict of every check (``verdict``, ``wound_all``, ``checks``:
    :func:`ropewind.sim.verdict.summary_verdict`)."""
    s = summarise(setup, signals, task.status, task.abort_reason, task.abort_time, wall_s)
    s["torque_saturation_cycles"] = task.supervisor.saturation_count
    s.update(_rope_summary(setup.scenario, signals))
    s["preflight"] = pre.to_dict()
    s["truncated"] = bool(task.t_end_s is not None and task.t_end_s < task.t_nominal_s)
    if add is not None:
        s.update(add(signals))
    summary = RunSummary.from_dict(s)
    return summary.replace(**summary_verdict(summary))


def _rope_summary(scenario, signals: dict[str, np.ndarray]) -> dict[str, Any]:
    """``rods`` (wrap angle, turns required, wound, why not) and ``snag_intervals`` of the
    rope check (:func:`ropewind.sim.rope_check.rope_summary`); ``rope_error`` if it could not
    run (the verdict then fails the rope)."""
    if signals["t"].size < 2:
        return {"rods": [], "snag_intervals": [], "rope_error": "fewer than 2 samples"}
    try:
        return rope_summary(check_rope_signals(scenario, signals), scenario.rods)
    except Exception as exc:  # noqa: BLE001 - the summary says so and the rope check fails
        return {"rods": [], "snag_intervals": [],
                "rope_error": f"rope check failed: {type(exc).__name__}: {exc}"}  # fmt: skip
