"""The real-time loop runner: the winding task against a robot at the wall clock, 1 kHz.

Scheduling is by absolute time: cycle k is due at t₀ + k·dt (no drift, whatever a cycle took).
Between cycles the runner waits for the robot's state (a blocking receive, which also measures
the round trip), then sleeps until shortly before the tick and spins the rest (``spin_s``):
``time.sleep`` alone wakes up tens of µs late.

Each cycle: take the newest state, run :class:`~ropewind.sim.task.WindingTask` (controllers,
safety supervisor), send the command, then log. A cycle **misses its deadline** when its
command leaves after the next tick, when no state arrived for it, or when the loop woke up a
whole period late (each skipped tick counts). ``safety.max_missed_cycles`` consecutive misses
stop the winding safely (supervisor code 9); no state for ``safety.link_timeout_s``, or a robot
that reports its own watchdog, ends it at once (the robot holds by itself). The garbage
collector is paused during the loop (its pauses would be missed deadlines).
"""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits

from ropewind.control.supervisor import StopReason
from ropewind.rt.udp import RobotLinkError
from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.lifecycle import PROGRESS_EVERY, WindingRun
from ropewind.sim.result import SimulationResult
from ropewind.sim.summary import RealtimeTiming
from ropewind.winding.rope import RopeTracker

__all__ = ["run_realtime", "TIMING_SIGNALS", "timing_summary", "SPIN_S"]

#: Extra signals of a real-time run (one row per executed cycle).
TIMING_SIGNALS = {
    "cycle_us": 1,  # the cycle's computation: its state taken → command sent [µs]
    "rtt_us": 1,  # command sent → the state it produced received [µs] (NaN: not measured)
    "wake_late_us": 1,  # how late the loop woke up after the tick [µs]
    "missed": 1,  # 1 if this cycle missed its deadline
}
SPIN_S = 1e-3  # spin (busy-wait) this long before each tick [s]; a whole period: never sleep
POLL_S = 25e-6  # while spinning, look for the state this often [s]
STATE_WAIT = 0.7  # wait for a late state up to this fraction of a period after the tick
LOG_CHUNK_ROWS = 200  # smaller log chunks: each write takes a fraction of a period


class _Observed:
    """The TCP and the taut-rope wrap angles of a remote robot, for the log: from its true
    joint angles if it sends them (a simulation), else from the measured ones."""

    def __init__(self, robot, setup) -> None:
        sc = setup.scenario
        self._robot = robot
        self._ws = setup.robot.workspace()
        self._rope = RopeTracker(sc.rope.anchor, sc.rods, spool_radius_m=sc.rope.spool_radius_m)
        self._rope.reset()
        self._setup_q_init = setup.q_init

    def update(self) -> None:
        r = self._robot
        q = r.q if math.isfinite(float(r.q @ r.q)) else r.state.q
        self._ws.update_kinematics(q)
        self._rope.step(r.state.t, self._ws.p, self._ws.R[:, 2])

    def warm_up(self) -> None:
        """One update at the initial configuration (loads compiled code), then reset."""
        q = np.array(self._setup_q_init)
        self._ws.update_kinematics(q)
        self._rope.step(0.0, self._ws.p, self._ws.R[:, 2])
        self._rope.reset()

    q = property(lambda self: self._robot.q)
    dq = property(lambda self: self._robot.dq)
    tau_ext_true = property(lambda self: self._robot.tau_ext_true)
    rope_force = property(lambda self: self._robot.rope_force)
    p = property(lambda self: self._ws.p)
    R = property(lambda self: self._ws.R)
    wrap_deg = property(lambda self: self._rope.wrap_deg)


def run_realtime(
    setup,
    robot,
    log_path: str | os.PathLike | None = None,
    t_end_s: float | None = None,
    progress: bool = False,
    spin_s: float = SPIN_S,
) -> SimulationResult:
    """Run the winding of ``setup`` against ``robot`` (a
    :class:`~ropewind.robot.interface.RobotInterface`) at its cycle time.

    Args:
        setup: the :class:`~ropewind.sim.setup.WindingSetup` (the controller side).
        robot: the robot: :class:`~ropewind.sim.cell.SimulatedRobot` (in process, at the wall
            clock), :class:`~ropewind.rt.udp.UdpRobot`, or a bridge to a real arm.
        log_path: the log (a temporary file if None); rows as ``ropewind simulate`` plus
            :data:`TIMING_SIGNALS`.
        t_end_s: stop at this robot time [s] instead of after the traversal.
        progress: show a progress bar (True), or report to a callable (t_s, total_s)
            (:func:`ropewind.sim.progress.progress_bar`).
        spin_s: busy-wait this long before each tick [s].

    Returns:
        The :class:`~ropewind.sim.closed_loop.SimulationResult`; its summary has the keys of
        ``ropewind simulate`` plus those of :func:`timing_summary`.

    Raises:
        PreflightError: the pre-flight check failed (nothing moved).
        RobotLinkError: the robot did not answer or refused the handshake (nothing moved; the
            log holds no rows).
    """
    sc = setup.scenario
    wr = WindingRun(
        setup, t_end_s=t_end_s, log_path=log_path, extra_signals=TIMING_SIGNALS,
        extra_meta={"robot": type(robot).__name__, "realtime": True},
        chunk_rows=LOG_CHUNK_ROWS, log_prefix="ropewind-rt-",
    )  # fmt: skip
    task = wr.task
    dt = sc.sim.dt_s
    dt_ns = int(round(dt * 1e9))
    spin_ns = int(spin_s * 1e9)
    state_wait_ns = int(STATE_WAIT * dt_ns)
    poll_ns = int(POLL_S * 1e9)
    sa = sc.safety
    max_missed = sa.max_missed_cycles
    link_timeout_ns = int(sa.link_timeout_s * 1e9)
    t_limit = task.t_limit_s
    writer, offs = wr.writer, wr.offsets
    c_cycle, c_rtt = offs["cycle_us"].start, offs["rtt_us"].start
    c_late, c_missed = offs["wake_late_us"].start, offs["missed"].start

    task.bind_row(offs)
    truth = robot if hasattr(robot, "wrap_deg") else _Observed(robot, setup)
    observe = getattr(truth, "update", None)
    cycles = misses = no_state = consecutive = skipped_total = worst_run = 0
    link_lost = ""
    gc_was_enabled = gc.isenabled()
    blas = threadpool_limits(1)  # idle BLAS pool threads would spin on the other core
    # Before the handshake (the robot's watchdog runs from then on): first calls load compiled
    # code and set up caches, tens of ms.
    simulated = isinstance(robot, SimulatedRobot)
    wr.warm_up(cell=simulated)
    if not simulated:
        truth.warm_up()
    wr.start_clock(progress, "execute", "s")
    gc.collect()  # a full collection takes 0.1 s or more: before the robot's watchdog runs
    gc.disable()
    try:
        state = robot.start()
    except BaseException as e:  # no robot, nothing moved: no run to report
        if gc_was_enabled:
            gc.enable()
        blas.unregister()
        wr.close_unstarted(f"no robot: {e}")
        raise
    try:
        task.start(state)
        fresh = True
        # The first command answers the robot's first state at once: a robot in lockstep steps
        # by itself when a command is half a period late, and every later command would then
        # answer a state it has moved on from (seen: 99 of 99 stale, the robot's watchdog).
        t0 = time.monotonic_ns()
        last_state_ns = time.monotonic_ns()
        k = 0
        while not task.finished:
            tick = t0 + k * dt_ns
            # Wait for the state answering the last command (a blocking receive, while the
            # tick is further away than spin_s), then spin to the tick, taking the state as
            # soon as it arrives (its arrival time is the round trip).
            if not fresh:
                left = (tick - spin_ns - time.monotonic_ns()) * 1e-9
                if left > 0.0:
                    fresh = robot.receive(left)
            left = tick - spin_ns - time.monotonic_ns()
            if left > 0:
                time.sleep(left * 1e-9)
            next_poll = 0
            while (now := time.monotonic_ns()) < tick:
                if now >= next_poll:  # every POLL_S: a system call per pass slows what follows
                    fresh = robot.receive(0.0) or fresh
                    next_poll = now + poll_ns
            wake = time.monotonic_ns()
            late = wake - tick
            if late >= dt_ns:  # woke up a whole period late or more: those ticks are gone
                skip = late // dt_ns
                skipped_total += skip
                misses += skip
                cycles += skip
                consecutive += skip
                worst_run = max(worst_run, consecutive)
                k += skip
                tick += skip * dt_ns
                late -= skip * dt_ns
            fresh = robot.receive(0.0) or fresh  # the newest state at the tick
            # A state that is late (the robot woke up slowly) is still worth waiting for while
            # the command can leave before the next tick.
            late_by = tick + state_wait_ns
            while not fresh and time.monotonic_ns() < late_by:
                fresh = robot.receive(0.0)
            if getattr(robot, "watchdog", False):
                link_lost = StopReason.DEADLINE_MISSED.describe(
                    "the robot's watchdog engaged (it holds by itself)"
                )
                break
            if fresh:
                start = time.monotonic_ns()
                last_state_ns = start
                tau = task.step(robot.state)
                robot.send(tau, task.motor_cmd)
                sent = time.monotonic_ns()
                fresh = False
                missed = sent > tick + dt_ns
                if observe is not None:
                    observe()
                row = wr.log_row(robot.state, truth)
                rtt = getattr(robot, "rtt_ns", -1)
                row[c_cycle] = (sent - start) * 1e-3
                row[c_rtt] = rtt * 1e-3 if rtt >= 0 else np.nan
                row[c_late] = late * 1e-3
                row[c_missed] = 1.0 if missed else 0.0
                writer.commit()
                if robot.state.t >= t_limit and not task.finished:
                    task.timed_out(robot.state.t)
                    task.finished = True
            else:
                missed = True
                no_state += 1
                if wake - last_state_ns > link_timeout_ns:
                    link_lost = (
                        f"robot link lost: no state for {(wake - last_state_ns) * 1e-6:.0f} ms"
                    )
                    break
            cycles += 1
            if missed:
                misses += 1
                consecutive += 1
                worst_run = max(worst_run, consecutive)
                if consecutive >= max_missed:
                    task.request_stop(
                        StopReason.DEADLINE_MISSED, f"{consecutive} consecutive cycles",
                        robot.state.t,
                    )  # fmt: skip
            else:
                consecutive = 0
            if k % PROGRESS_EVERY == 0:
                wr.show_progress(robot.state.t)
            k += 1
    except RobotLinkError as e:
        link_lost = f"robot link lost: {e}"
    except KeyboardInterrupt:
        task.abort("interrupted", robot.state.t)
        raise
    finally:
        if gc_was_enabled:
            gc.enable()
        blas.unregister()
        if link_lost:  # it ends the run whatever happened before (said after it)
            task.abort(link_lost, robot.state.t, supersede=True)
        try:
            robot.close()
        except OSError:
            pass
        result = wr.finish(
            lambda signals: dataclasses.asdict(
                timing_summary(signals, cycles, misses, no_state, skipped_total, worst_run, robot)
            )
        )
    return result


def timing_summary(s: dict[str, np.ndarray], cycles: int, misses: int, no_state: int,
                   skipped: int, worst_run: int, robot) -> RealtimeTiming:  # fmt: skip
    """The timing of a real-time run (its summary's timing keys).

    ``cycles`` (ticks, skipped ones included), ``deadline_misses`` and
    ``deadline_miss_ratio``, ``cycle_us_{median,p99,max}`` (state taken → command sent),
    ``rtt_us_{median,p99,max}`` (command → its state), ``wake_late_us_p99``,
    ``packets_lost`` (states lost on the link + periods the robot stepped without a fresh
    command), ``state_timeouts`` (cycles without a state), ``skipped_cycles``, and the robot's
    own counters where it reports them, ``max_consecutive_misses`` (``worst_run``).
    """

    def pct(a: np.ndarray, p: float) -> float | None:
        a = a[np.isfinite(a)]
        return float(np.percentile(a, p)) if a.size else None

    cyc, rtt, late = s["cycle_us"], s["rtt_us"], s["wake_late_us"]
    lost = int(getattr(robot, "states_lost", 0))
    robot_missed = int(getattr(robot, "robot_missed", 0))
    return RealtimeTiming(
        cycles=int(cycles),
        deadline_misses=int(misses),
        deadline_miss_ratio=float(misses / cycles) if cycles else None,
        cycle_us_median=pct(cyc, 50),
        cycle_us_p99=pct(cyc, 99),
        cycle_us_max=pct(cyc, 100),
        rtt_us_median=pct(rtt, 50),
        rtt_us_p99=pct(rtt, 99),
        rtt_us_max=pct(rtt, 100),
        wake_late_us_p99=pct(late, 99),
        packets_lost=lost + robot_missed,
        state_packets_lost=lost,
        robot_missed_commands=robot_missed,
        robot_rejected_commands=int(getattr(robot, "robot_rejected", 0)),
        state_timeouts=int(no_state),
        skipped_cycles=int(skipped),
        max_consecutive_misses=int(worst_run),
    )
