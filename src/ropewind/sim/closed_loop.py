"""The closed-loop winding simulation (thesis §4.6–4.7), in lockstep.

The controller side is :class:`ropewind.sim.task.WindingTask` (phases, controllers, safety
supervisor), the robot side :class:`ropewind.sim.cell.SimulatedRobot` (plant, spool motor, rope,
faults); :func:`run` steps them in lockstep as fast as the machine allows (``ropewind.rt`` runs
the same task against a robot at the wall clock).

Every signal of thesis Figures 4.9–4.17 is logged each step to an incremental log file
(:mod:`ropewind.sim.log`); :func:`simulate` returns a :class:`SimulationResult` with the signals
and a summary.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.exceptions import InvalidInputError
from ropewind.sim.cell import SimulatedRobot, warm_up_cell
from ropewind.sim.log import LogWriter, RunLog, read_log, temp_log_path
from ropewind.sim.preflight import PreflightError, preflight
from ropewind.sim.progress import progress_bar
from ropewind.sim.rope_check import check_rope_signals, rope_summary
from ropewind.sim.setup import WindingSetup, build_setup
from ropewind.sim.task import SIGNALS, WindingTask, run_signals, signal_offsets, warm_up_task

__all__ = ["SimulationResult", "simulate", "run", "SIGNALS", "load_result", "summarise"]


@dataclass
class SimulationResult:
    """The outcome of one simulated winding.

    Attributes:
        signals: logged signals, name -> array (rows,) or (rows, width); see :data:`SIGNALS`.
        summary: the summary figures (see :func:`summarise`).
        meta: scenario, frame, version and other header data of the log.
        log_path: the log file, if kept.
    """

    signals: dict[str, np.ndarray]
    summary: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    log_path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def load_result(path: str | os.PathLike) -> SimulationResult:
    """Load a :class:`SimulationResult` from a log file written by :func:`simulate`."""
    log: RunLog = read_log(path)
    summary = dict(log.trailer.get("summary", {}))
    if not log.complete:
        summary.setdefault("status", "aborted")
        summary.setdefault("abort_reason", "log truncated (the run did not finish)")
    return SimulationResult(log.signals, summary, log.meta, Path(path))


def simulate(
    scenario,
    frame: str | None = None,
    log_path: str | os.PathLike | None = None,
    progress: bool = False,
    t_end_s: float | None = None,
) -> SimulationResult:
    """Simulate one winding in closed loop.

    Args:
        scenario: a :class:`ropewind.sim.scenario.Scenario`.
        frame: "fs" or "pt" to override the scenario's orientation frame.
        log_path: where to write the log (a temporary file if None).
        progress: show a progress bar (True), or report to a callable (t_s, total_s)
            (:func:`ropewind.sim.progress.progress_bar`).
        t_end_s: stop at this time [s] instead of at the end of the traversal.

    Returns:
        The :class:`SimulationResult`.
    """
    if frame is not None:
        scenario = scenario.with_frame(frame)
    setup = build_setup(scenario)
    return run(setup, log_path=log_path, progress=progress, t_end_s=t_end_s)


def run(
    setup: WindingSetup,
    log_path: str | os.PathLike | None = None,
    progress: bool = False,
    t_end_s: float | None = None,
) -> SimulationResult:
    """Run the closed loop of a prepared :class:`WindingSetup` in lockstep.

    Each 1 ms step the :class:`~ropewind.sim.task.WindingTask` computes τ and the spool motor
    command from the measured state of the :class:`~ropewind.sim.cell.SimulatedRobot`, the
    row is logged, and the cell advances by one period.
    """
    sc = setup.scenario
    # Before anything moves: the whole run is checked (reach, limits, singularities,
    # clearances, feasibility, planned torques and velocities, cell geometry).
    pre = preflight(setup)
    if not pre.ok:
        raise PreflightError(pre)
    dt = sc.sim.dt_s
    cell = SimulatedRobot(setup)
    task = WindingTask(setup, t_end_s=t_end_s)
    t_end = task.t_limit_s
    nsteps_max = int(math.ceil(t_end / dt))

    if log_path is None:
        log_path = temp_log_path()
    meta = run_meta(setup)
    signals = run_signals(sc)
    writer = LogWriter(log_path, signals, meta)
    offs = signal_offsets(signals)

    # Load (on a fresh install: compile) the compiled code before the clock starts, so that
    # the real-time factor is the loop's.
    warm_up_task(setup)
    warm_up_cell(setup)
    wall0 = time.perf_counter()
    bar = progress_bar(progress, task.t_nominal_s, f"simulate {sc.orientation.frame}", "s sim")
    state = cell.reset()
    task.start(state)
    k = 0
    try:
        for k in range(nsteps_max):
            if cell.diverged:  # the simulated arm itself diverged: nothing to stop
                if task.status == "completed":
                    task.status, task.abort_reason = "aborted", "non_finite: plant state"
                    task.abort_time = state.t
                break
            tau = task.step(state)
            row = writer.row
            task.fill_row(row, offs, state)
            log_cell(row, offs, cell, task.pf_started)
            writer.commit()
            if task.finished:
                break
            cell.send(tau, task.motor_cmd)
            if bar is not None and k % 500 == 0:
                bar.n = min(round(state.t, 1), bar.total)
                bar.refresh()
        else:
            task.timed_out(t_end)
    except KeyboardInterrupt:
        task.status, task.abort_reason, task.abort_time = "aborted", "interrupted", k * dt
        raise
    finally:
        wall = time.perf_counter() - wall0
        if bar is not None:
            bar.n = bar.total if task.status == "completed" else bar.n
            bar.close()
        writer.flush()
        partial = read_log(log_path)
        summary = task_summary(setup, partial.signals, task, wall, pre)
        writer.close({"summary": summary})
    return SimulationResult(partial.signals, summary, meta, Path(log_path))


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


def log_cell(row: np.ndarray, offs: dict[str, slice], cell: SimulatedRobot, pf_on: bool) -> None:
    """Write what only the simulated cell knows into a log row: the true state and external
    torque, the TCP, the rope force and wrap angles (and the spool axis before the path
    follower, which logs its own, is on)."""
    truth = getattr(cell, "truth", None)
    if truth is not None:  # the same columns in one block (SimulatedRobot.truth)
        c = offs["q"].start
        row[c : c + truth.shape[0]] = truth
    else:
        row[offs["q"]] = cell.q
        row[offs["dq"]] = cell.dq
        row[offs["tau_ext"]] = cell.tau_ext_true
        row[offs["y_t"]] = cell.p
        row[offs["rope_force"]] = cell.rope_force
        row[offs["wrap_deg"]] = cell.wrap_deg
    if not pf_on:
        row[offs["B"]] = cell.R[:, 2]


def task_summary(setup, signals: dict[str, np.ndarray], task: WindingTask, wall_s: float,
                 pre) -> dict[str, Any]:  # fmt: skip
    """The summary of a finished (or aborted) task: :func:`summarise`, the supervisor's
    saturation count, the rope check, the pre-flight report ``pre``, ``truncated`` (stopped by
    ``t_end_s`` before the winding's nominal end) and the verdict of every check
    (``verdict``, ``wound_all``, ``checks``: :func:`ropewind.sim.verdict.summary_verdict`)."""
    from ropewind.sim.verdict import summary_verdict

    summary = summarise(setup, signals, task.status, task.abort_reason, task.abort_time, wall_s)
    summary["torque_saturation_cycles"] = task.supervisor.saturation_count
    summary.update(_rope_summary(setup.scenario, signals))
    summary["preflight"] = pre.to_dict()
    summary["truncated"] = bool(task.t_end_s is not None and task.t_end_s < task.t_nominal_s)
    summary.update(summary_verdict(summary))
    return summary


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


def summarise(
    setup: WindingSetup,
    s: dict[str, np.ndarray],
    status: str,
    abort_reason: str,
    abort_time: float | None,
    wall_s: float,
) -> dict[str, Any]:
    """The summary figures of a run (keys documented in ``docs/simulation.md``)."""
    robot = setup.robot
    sc = setup.scenario
    t = s["t"]
    if t.size == 0:
        raise InvalidInputError("the run produced no samples")
    trav = s["phase"] == 2.0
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
    step_us = s["step_us"][(s["phase"] == 1.0) | (s["phase"] == 2.0)]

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
        "status": status,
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
