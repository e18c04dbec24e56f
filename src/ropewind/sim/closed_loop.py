"""The closed-loop winding simulation (thesis §4.6–4.7), in lockstep.

The controller side is :class:`ropewind.sim.task.WindingTask` (phases, controllers, safety
supervisor), the robot side :class:`ropewind.sim.cell.SimulatedRobot` (plant, spool motor, rope,
faults); :func:`run` steps them in lockstep as fast as the machine allows (``ropewind.rt`` runs
the same task against a robot at the wall clock; both share the run's lifecycle,
:class:`ropewind.sim.lifecycle.WindingRun`).

Every signal of thesis Figures 4.9–4.17 is logged each step to an incremental log file
(:mod:`ropewind.sim.log`); :func:`simulate` returns a :class:`SimulationResult` with the signals
and a :class:`~ropewind.sim.summary.RunSummary`.
"""

from __future__ import annotations

import math
import os

from ropewind.control.supervisor import StopReason
from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.lifecycle import PROGRESS_EVERY, WindingRun
from ropewind.sim.lockstep import EXIT_PENDING, LockstepStretch
from ropewind.sim.planner import resolve_plan
from ropewind.sim.progress import ProgressCallback
from ropewind.sim.result import SimulationResult, load_result
from ropewind.sim.setup import WindingSetup, build_setup
from ropewind.sim.summary import summarise
from ropewind.sim.task import SIGNALS

__all__ = ["SimulationResult", "simulate", "run", "SIGNALS", "load_result", "summarise"]


def simulate(
    scenario,
    frame: str | None = None,
    log_path: str | os.PathLike | None = None,
    progress: bool | ProgressCallback = False,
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
    # a path planned from the rods (plan = "rods") is planned and proved for this frame first
    setup = build_setup(resolve_plan(scenario))
    return run(setup, log_path=log_path, progress=progress, t_end_s=t_end_s)


def run(
    setup: WindingSetup,
    log_path: str | os.PathLike | None = None,
    progress: bool | ProgressCallback = False,
    t_end_s: float | None = None,
    compiled: bool = True,
) -> SimulationResult:
    """Run the closed loop of a prepared :class:`WindingSetup` in lockstep.

    Each 1 ms step the :class:`~ropewind.sim.task.WindingTask` computes τ and the spool motor
    command from the measured state of the :class:`~ropewind.sim.cell.SimulatedRobot`, the
    row is logged, and the cell advances by one period. With ``compiled`` (default) the quiet
    periods of the path-following phase run in compiled stretches
    (:mod:`ropewind.sim.lockstep`: the same kernels in the same order, the same log but for
    the cycle times); False steps every period from Python.
    """
    wr = WindingRun(setup, t_end_s=t_end_s, log_path=log_path)
    task = wr.task
    dt = setup.scenario.sim.dt_s
    cell = SimulatedRobot(setup)
    t_end = task.t_limit_s
    stretch = LockstepStretch.for_run(task, cell, wr) if compiled else None
    wr.warm_up()
    if stretch is not None:
        stretch.warm_up()
    wr.start_clock(progress, "simulate", "s sim")
    state = cell.reset()
    task.start(state)
    commit = wr.writer.commit
    n_steps = int(math.ceil(t_end / dt))
    k = 0
    try:
        while k < n_steps:
            if cell.diverged:  # the simulated arm itself diverged: nothing to stop
                task.abort(StopReason.NON_FINITE.describe("plant state"), state.t)
                break
            resumed = False
            if stretch is not None and stretch.ready():
                # up to the next progress report (a period k % PROGRESS_EVERY == 0), which
                # Python makes after that period as below
                tick = -(-k // PROGRESS_EVERY) * PROGRESS_EVERY
                how, done = stretch.run_periods(state, min(n_steps - 1, tick) - k + 1)
                if done and (k + done - 1) % PROGRESS_EVERY == 0:
                    wr.show_progress(state.t)
                k += done
                if how == EXIT_PENDING:
                    tau = stretch.resume(state)
                    resumed = True
                elif done:
                    continue  # the loop's checks, then the next stretch or a Python step
            if not resumed:
                tau = task.step(state)
            wr.log_row(state, cell)
            commit()
            if task.finished:
                break
            cell.send(tau, task.motor_cmd)
            if k % PROGRESS_EVERY == 0:
                wr.show_progress(state.t)
            k += 1
        else:
            task.timed_out(t_end)
    except KeyboardInterrupt:
        task.abort("interrupted", k * dt)
        raise
    finally:
        result = wr.finish()
    return result
