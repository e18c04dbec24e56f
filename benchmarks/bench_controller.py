"""Benchmark: the whole path-following controller step and the simulation speed.

Run: python benchmarks/bench_controller.py
Prints median and p99 µs of PathFollowingController.step along the default scenario's path
(FS and PT), the time of its parts, and the real-time factor of a full simulation.
"""

from __future__ import annotations

import time

import numpy as np

from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.sim.closed_loop import simulate
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup


def _stats(ts):
    a = np.asarray(ts) * 1e6
    return f"median {np.median(a):7.2f} µs   p99 {np.percentile(a, 99):7.2f} µs"


def bench_step(frame: str, n: int = 5000) -> None:
    s = build_setup(default_scenario().with_frame(frame))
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
    print(f"controller step ({frame}):        {_stats(ts[100:])}")
    ws = ctrl.ws
    ts = []
    for k in range(n):
        t0 = time.perf_counter()
        ws.update(qs[k], dqs[k])
        ts.append(time.perf_counter() - t0)
    print(f"  of which workspace.update:     {_stats(ts[100:])}")


def bench_simulation(frame: str) -> None:
    t0 = time.perf_counter()
    res = simulate(default_scenario(), frame=frame)
    wall = time.perf_counter() - t0
    s = res.summary
    print(
        f"simulation ({frame}): {s['duration_s']:.1f} s simulated in {wall:.1f} s wall "
        f"(incl. setup) -> real-time factor {s['realtime_factor']:.1f} (loop only)"
    )


if __name__ == "__main__":
    for fr in ("fs", "pt"):
        bench_step(fr)
    for fr in ("fs", "pt"):
        bench_simulation(fr)
