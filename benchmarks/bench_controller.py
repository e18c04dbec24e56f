"""Benchmark: the path-following controller step and the simulation speed, each beside its
reference measured in the same run.

Run: python benchmarks/bench_controller.py [--runs N]

1. The machine's reference: one ``pin.computeAllTerms`` of the LWR (``machine_reference``),
   measured before and after.
2. ``PathFollowingController.step`` alone along the default scenario's path (FS and PT; with the
   rope-plane spool law, the default, and with the thesis' law, ``rope_plane = false``), and the
   dynamics pass inside it (``RobotWorkspace.update_dynamics``, here called from Python: the
   compiled chain's ``dynamics_terms``, or Pinocchio's ``computeAllTerms`` for a model that is
   not a serial chain).
3. N full default simulations per frame, alternated with N runs of a plain loop (below) and
   one PT simulation stepped every period from Python (``run(..., compiled=False)``): the
   controller's cycle inside the closed loop (the logged ``step_us``, median over the
   path-following phase) against the reference (issue 18: <= 4x), and each simulation's
   real-time factor against the plain loop's (issue 18: >= 3x).

4. The floor of one period: the compiled arithmetic of a traversal period (the cycle's kernel
   and the rigid plant's period: RK4 of the ABA, TCP kinematics, rope) called in one compiled
   loop at a fixed state, without Python between (the controller's dynamics included: they
   run inside the cycle's kernel; with Pinocchio's dynamics one ``computeAllTerms`` is added);
   N times, each beside 10 s of the plain loop. No loop built from these pieces can
   be faster (at a fixed state the projection converges at once: a moving one costs a little
   more), so its ratio to the plain loop bounds what removing the Python between them could
   reach (issue 18's >= 3x).

The plain loop is what one writes without ropewind to simulate the same arm for the same time:
per 1 ms period a joint PD law with gravity compensation (``pin.computeGeneralizedGravity``),
one classical RK4 step of ``pin.aba`` (the rigid plant's integrator and step), and q, q̇, τ
written into a preallocated log. No path following, no rope, no supervisor.

A shared VM's speed varies by up to +-30 % over seconds, so one run says little: read the
medians of several, and the ratios (their terms are measured side by side).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import pinocchio as pin
from machine_reference import compute_all_terms_us
from numba import njit

from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.control.pf_cycle import pf_cycle_kernel
from ropewind.sim.cell import SimulatedRobot, rigid_period
from ropewind.sim.closed_loop import run
from ropewind.sim.lifecycle import WindingRun
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup
from ropewind.sim.states import Phase


def _stats(ts):
    a = np.asarray(ts) * 1e6
    return f"median {np.median(a):7.2f} µs   p99 {np.percentile(a, 99):7.2f} µs"


def bench_step(frame: str, rope_plane: bool = True, n: int = 5000) -> float:
    """Median µs of PathFollowingController.step alone (printed with its parts)."""
    sc = default_scenario().with_frame(frame)
    sc = dataclasses.replace(
        sc, orientation=dataclasses.replace(sc.orientation, rope_plane=rope_plane)
    )
    s = build_setup(sc)
    ctrl = PathFollowingController(
        s.robot, s.curve, s.spool, PathFollowingGains(), q_ref=s.reference
    )
    # Walk the planned reference: a realistic, slowly moving state near the path.
    thetas = np.linspace(0.05, 0.95, n)
    qs = np.array([s.reference(th) for th in thetas])
    dqs = np.gradient(qs, axis=0) / 1e-3 * 0.1
    ctrl.reset(qs[0], dqs[0])
    zeros = np.zeros(7)
    ts = []
    for k in range(n):
        t0 = time.perf_counter()
        ctrl.step(qs[k], dqs[k], zeros, 0.0, 0.0, 0.0)
        ts.append(time.perf_counter() - t0)
    law = "rope plane" if rope_plane else "thesis law"
    print(f"controller step alone ({frame}, {law}): {_stats(ts[100:])}")
    ws = ctrl.ws
    tw = []
    for k in range(n):
        t0 = time.perf_counter()
        ws.update_dynamics(qs[k], dqs[k])
        tw.append(time.perf_counter() - t0)
    print(f"  the dynamics pass from Python (update_dynamics, {ws.dynamics}): {_stats(tw[100:])}")
    return float(np.median(ts[100:]) * 1e6)


def bench_simulation(frame: str, compiled: bool = True) -> tuple[float, float, float]:
    """(real-time factor of the loop, median µs of the controller's cycle in the
    path-following phase, simulated time [s]) of one default simulation; ``compiled``: with
    the loop's compiled stretches (the default), else every period from Python."""
    t0 = time.perf_counter()
    res = run(build_setup(default_scenario().with_frame(frame)), compiled=compiled)
    wall = time.perf_counter() - t0
    s = res.summary
    phase = res.signals["phase"].ravel()
    step_us = res.signals["step_us"].ravel()[(phase >= Phase.HOLD) & (phase < Phase.SAFE_STOP)]
    cycle = float(np.median(step_us))
    loop = "" if compiled else ", every period from Python"
    print(
        f"simulation ({frame}{loop}): {s['duration_s']:.1f} s simulated in {wall:.1f} s wall "
        f"(incl. setup) -> real-time factor {s['realtime_factor']:.1f} (loop only), "
        f"cycle in the loop {cycle:.2f} µs, max d {s['max_path_distance_mm']:.4f} mm"
    )
    return float(s["realtime_factor"]), cycle, float(s["duration_s"])


@njit(cache=False)
def _floor_loop(n, cycle_args, q, dq, tau_ext, theta, target, tau, extra, h, substeps, t, lag,
                gain, cell_tab, q0, dq0, q_plant, dq_plant):  # fmt: skip
    """n periods of the compiled arithmetic alone, the plant put back to (q0, dq0) each time."""
    ctab, ptab, m = cycle_args
    for _ in range(n):
        pf_cycle_kernel(ctab, ptab, m, q, dq, tau_ext, theta, target, 1)
        for j in range(q0.shape[0]):
            q_plant[j] = q0[j]
            dq_plant[j] = dq0[j]
        rigid_period(tau, extra, h, substeps, t, 10.0, -0.1, lag, gain, cell_tab)


def floor_call(frame: str) -> tuple:
    """The arguments of :func:`_floor_loop` at the state 20 s into the default run (the
    kernels' own arguments, taken from the task and the cell: this reads their internals)."""
    setup = build_setup(default_scenario().with_frame(frame))
    wr = WindingRun(setup)
    task, cell = wr.task, SimulatedRobot(setup)
    wr.warm_up()
    state = cell.reset()
    task.start(state)
    for _ in range(20000):  # 20 s: the traversal
        tau = task.step(state)
        cell.send(tau, task.motor_cmd)
    wr.writer.close()
    wr.log_path.unlink()
    args = task._cycle._args
    if args is None:
        raise RuntimeError("the cycle is not compiled for this curve")
    lag, gain, cell_tab = cell._sense_args
    q, dq, te = state.q.copy(), state.dq.copy(), state.tau_ext.copy()
    q0, dq0 = cell.plant.q.copy(), cell.plant.dq.copy()
    call = (args, q, dq, te, task.pf.theta_star, task.length, tau.copy(), np.zeros(q.size),
            cell._h, cell._substeps, state.t, lag, gain, cell_tab, q0, dq0, cell.plant.q,
            cell.plant.dq)  # fmt: skip
    _floor_loop(10, *call)
    return (call, task, cell)  # the task and cell own the arrays of the call


def floor_outside_us(prepared: tuple, ref_us: float) -> float:
    """What a period spends outside the compiled arithmetic [µs]: one ``computeAllTerms``
    (``ref_us``) when the controller's dynamics are Pinocchio's, else nothing."""
    return 0.0 if prepared[1].pf.ws.dynamics == "compiled" else ref_us


def period_floor_us(prepared: tuple, n: int = 20000) -> float:
    """The floor of one period [µs] (item 4 above): the median of 5 blocks of n/5 periods of
    the compiled arithmetic (``prepared``: :func:`floor_call`'s)."""
    call = prepared[0]
    ts = []
    for _ in range(5):
        t0 = time.perf_counter()
        _floor_loop(n // 5, *call)
        ts.append((time.perf_counter() - t0) / (n // 5))
    return float(np.median(ts)) * 1e6


def plain_loop(duration_s: float) -> float:
    """The plain Pinocchio loop of the module's docstring over ``duration_s``: its real-time
    factor."""
    robot = build_setup(default_scenario()).robot
    model = robot.pin_model
    data = model.createData()
    dt = 1e-3
    n = int(round(duration_s / dt))
    q = np.full(7, 0.3)
    dq = np.zeros(7)
    q_d = q + 0.05
    m_ii = np.diag(pin.crba(model, data, q)).copy()  # gains per joint inertia: 20 rad/s, ζ = 1
    kp, kd = 400.0 * m_ii, 40.0 * m_ii
    log = np.empty((n, 21))
    aba, gravity = pin.aba, pin.computeGeneralizedGravity
    t0 = time.perf_counter()
    for k in range(n):
        tau = kp * (q_d - q) - kd * dq + gravity(model, data, q)
        h = 0.5 * dt
        k1v = aba(model, data, q, dq, tau)
        k2q, k2v = dq + h * k1v, aba(model, data, q + h * dq, dq + h * k1v, tau)
        k3q, k3v = dq + h * k2v, aba(model, data, q + h * k2q, dq + h * k2v, tau)
        k4q, k4v = dq + dt * k3v, aba(model, data, q + dt * k3q, dq + dt * k3v, tau)
        q = q + dt / 6.0 * (dq + 2.0 * k2q + 2.0 * k3q + k4q)
        dq = dq + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        log[k, :7], log[k, 7:14], log[k, 14:] = q, dq, tau
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(log)):
        raise RuntimeError("the plain loop diverged")
    return duration_s / wall


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="simulations per frame (default 5)")
    args = ap.parse_args()
    compute_all_terms_us()  # once unreported: the first blocks of a process run cold
    refs = [compute_all_terms_us()]
    print(f"reference: one pin.computeAllTerms (LWR) {refs[0]:.2f} µs")
    alone: dict[str, list[float]] = {"fs": [], "pt": []}
    for fr in ("fs", "pt"):
        for rope_plane in (True, False, True, False):  # alternating: the machine drifts
            us = bench_step(fr, rope_plane)
            if rope_plane:
                alone[fr].append(us / refs[0])
    rtf: dict[str, list[float]] = {"fs": [], "pt": [], "plain": [], "python": []}
    cycle: dict[str, list[float]] = {"fs": [], "pt": []}  # ratios to the run's reference
    for _ in range(args.runs):
        refs.append(compute_all_terms_us())
        for fr in ("fs", "pt"):
            r, c, duration = bench_simulation(fr)
            rtf[fr].append(r)
            cycle[fr].append(c / refs[-1])
        rtf["python"].append(bench_simulation("pt", compiled=False)[0])
        rtf["plain"].append(plain_loop(duration))
        print(
            f"plain Pinocchio RK4/ABA + PD loop: real-time factor {rtf['plain'][-1]:.1f}; "
            f"reference {refs[-1]:.2f} µs"
        )
    # The floor, alternated with 10 s of the plain loop: the ratio of each pair.
    floor_ratio: dict[str, list[float]] = {"fs": [], "pt": []}
    prepared = {fr: floor_call(fr) for fr in ("fs", "pt")}
    for _ in range(args.runs):
        for fr in ("fs", "pt"):
            ref = compute_all_terms_us()
            refs.append(ref)
            arith = period_floor_us(prepared[fr])
            outside = floor_outside_us(prepared[fr], ref)
            fl = arith + outside
            pl = plain_loop(10.0)
            floor_ratio[fr].append(1e3 / fl / pl)
            print(
                f"floor of one period ({fr}): compiled arithmetic {arith:.2f} µs + "
                f"computeAllTerms {outside:.2f} µs = {fl:.2f} µs (real-time factor "
                f"{1e3 / fl:.0f}); plain loop beside it: real-time factor {pl:.1f}; ratio "
                f"{1e3 / fl / pl:.2f}x; reference {ref:.2f} µs"
            )
    print(f"\nreference, {len(refs)} times: {min(refs):.2f}-{max(refs):.2f} µs")
    py = [x / p for x, p in zip(rtf["python"], rtf["plain"], strict=True)]
    print(
        f"pt, every period from Python: real-time factor {np.median(rtf['python']):.1f}, "
        f"{np.median(py):.2f}x the plain loop ({min(py):.2f}-{max(py):.2f})"
    )
    plain = float(np.median(rtf["plain"]))
    for fr in ("fs", "pt"):
        a, c, r = np.median(alone[fr]), np.median(cycle[fr]), np.median(rtf[fr])
        ratios = [x / p for x, p in zip(rtf[fr], rtf["plain"], strict=True)]  # run by run
        print(
            f"{fr}: step alone {a:.1f}x computeAllTerms; cycle in the loop {c:.1f}x "
            f"({min(cycle[fr]):.1f}-{max(cycle[fr]):.1f}; goal <= 4x); real-time factor {r:.1f} "
            f"({min(rtf[fr]):.1f}-{max(rtf[fr]):.1f}), the plain loop's {plain:.1f}: "
            f"{np.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f}; goal >= 3x); "
            f"the floor: {np.median(floor_ratio[fr]):.2f}x the plain loop "
            f"({min(floor_ratio[fr]):.2f}-{max(floor_ratio[fr]):.2f})"
        )
