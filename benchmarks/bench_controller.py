"""Benchmark: the path-following controller step and the simulation speed, each beside its
reference measured in the same run.

Run: python benchmarks/bench_controller.py [--runs N]

1. The machine's reference: one ``pin.computeAllTerms`` of the LWR (``machine_reference``),
   measured before and after.
2. ``PathFollowingController.step`` alone along the default scenario's path (FS and PT; with the
   rope-plane spool law, the default, and with the thesis' law, ``rope_plane = false``), and the
   ``computeAllTerms`` pass inside it (``RobotWorkspace.update_dynamics``).
3. N full default simulations per frame, alternated with N runs of a plain loop (below): the
   controller's cycle inside the closed loop (``WindingTask.step``, the logged ``step_us``,
   median over the path-following phase) against the reference (issue 18: <= 4x), and each
   simulation's real-time factor against the plain loop's (issue 18: >= 3x).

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

from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.sim.closed_loop import simulate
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
    print(f"  of which computeAllTerms (update_dynamics): {_stats(tw[100:])}")
    return float(np.median(ts[100:]) * 1e6)


def bench_simulation(frame: str) -> tuple[float, float, float]:
    """(real-time factor of the loop, median µs of WindingTask.step in the path-following
    phase, simulated time [s]) of one default simulation."""
    t0 = time.perf_counter()
    res = simulate(default_scenario(), frame=frame)
    wall = time.perf_counter() - t0
    s = res.summary
    phase = res.signals["phase"].ravel()
    step_us = res.signals["step_us"].ravel()[(phase >= Phase.HOLD) & (phase < Phase.SAFE_STOP)]
    cycle = float(np.median(step_us))
    print(
        f"simulation ({frame}): {s['duration_s']:.1f} s simulated in {wall:.1f} s wall "
        f"(incl. setup) -> real-time factor {s['realtime_factor']:.1f} (loop only), "
        f"cycle in the loop {cycle:.2f} µs, max d {s['max_path_distance_mm']:.4f} mm"
    )
    return float(s["realtime_factor"]), cycle, float(s["duration_s"])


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
    rtf: dict[str, list[float]] = {"fs": [], "pt": [], "plain": []}
    cycle: dict[str, list[float]] = {"fs": [], "pt": []}  # ratios to the run's reference
    for _ in range(args.runs):
        refs.append(compute_all_terms_us())
        for fr in ("fs", "pt"):
            r, c, duration = bench_simulation(fr)
            rtf[fr].append(r)
            cycle[fr].append(c / refs[-1])
        rtf["plain"].append(plain_loop(duration))
        print(
            f"plain Pinocchio RK4/ABA + PD loop: real-time factor {rtf['plain'][-1]:.1f}; "
            f"reference {refs[-1]:.2f} µs"
        )
    print(f"\nreference, {len(refs)} times: {min(refs):.2f}-{max(refs):.2f} µs")
    plain = float(np.median(rtf["plain"]))
    for fr in ("fs", "pt"):
        a, c, r = np.median(alone[fr]), np.median(cycle[fr]), np.median(rtf[fr])
        ratios = [x / p for x, p in zip(rtf[fr], rtf["plain"], strict=True)]  # run by run
        print(
            f"{fr}: step alone {a:.1f}x computeAllTerms; cycle in the loop {c:.1f}x "
            f"({min(cycle[fr]):.1f}-{max(cycle[fr]):.1f}; goal <= 4x); real-time factor {r:.1f} "
            f"({min(rtf[fr]):.1f}-{max(rtf[fr]):.1f}), the plain loop's {plain:.1f}: "
            f"{np.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f}; goal >= 3x)"
        )
