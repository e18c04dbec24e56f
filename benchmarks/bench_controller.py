"""Benchmark: the whole path-following controller step and the simulation speed.

Run: python benchmarks/bench_controller.py [--runs N]
Prints median and p99 µs of PathFollowingController.step along the default scenario's path
(FS and PT; with the rope-plane spool law, the default, and with the thesis' law,
``rope_plane = false``, in the same process), the time of its parts, and the real-time
factor of full simulations: N runs per frame, alternating (default 5), their median, min and
max. A shared VM's speed varies by up to ±30 % over seconds, so one run says little.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.sim.closed_loop import simulate
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup


def _stats(ts):
    a = np.asarray(ts) * 1e6
    return f"median {np.median(a):7.2f} µs   p99 {np.percentile(a, 99):7.2f} µs"


def bench_step(frame: str, rope_plane: bool = True, n: int = 5000) -> None:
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
    print(f"controller step ({frame}, {law}): {_stats(ts[100:])}")
    ws = ctrl.ws
    ts = []
    for k in range(n):
        t0 = time.perf_counter()
        ws.update(qs[k], dqs[k])
        ts.append(time.perf_counter() - t0)
    print(f"  of which workspace.update:     {_stats(ts[100:])}")


def bench_simulation(frame: str) -> float:
    t0 = time.perf_counter()
    res = simulate(default_scenario(), frame=frame)
    wall = time.perf_counter() - t0
    s = res.summary
    print(
        f"simulation ({frame}): {s['duration_s']:.1f} s simulated in {wall:.1f} s wall "
        f"(incl. setup) -> real-time factor {s['realtime_factor']:.1f} (loop only), "
        f"max d {s['max_path_distance_mm']:.4f} mm"
    )
    return float(s["realtime_factor"])


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="simulations per frame (default 5)")
    args = ap.parse_args()
    for fr in ("fs", "pt"):
        for rope_plane in (True, False, True, False):  # alternating: the machine drifts
            bench_step(fr, rope_plane)
    rtf: dict[str, list[float]] = {"fs": [], "pt": []}
    for _ in range(args.runs):
        for fr in ("fs", "pt"):
            rtf[fr].append(bench_simulation(fr))
    for fr, v in rtf.items():
        print(
            f"real-time factor ({fr}), {len(v)} runs: median {np.median(v):.1f}, "
            f"min {min(v):.1f}, max {max(v):.1f}"
        )
