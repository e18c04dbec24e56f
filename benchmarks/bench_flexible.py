"""Benchmark: the flexible-joint plant (thesis Eq. 2.56-2.61): speed and accuracy.

Run: python benchmarks/bench_flexible.py [--frames fs,pt] [--t-end S] [--convergence-s S]
[--runs N]

Prints, in one process (this machine's speed drifts 2x between runs, so every figure stands
next to a reference measured in the same run):

1. one plant step [µs per 1 ms period], median of 3 x 2000: the rigid plant (compiled RK4 of
   the ABA), the flexible plant's compiled multirate integrator (the default) and its Python
   RK4 reference (today's plant before the compiled one);
2. per frame, the default scenario's whole closed-loop run with the rigid plant and the
   flexible plant (multirate), alternating, N runs each (default 3), and once with the
   flexible reference plant (RK4, Pinocchio's ABA at every stage, the same 50 µs sub-step):
   the real-time factors (medians) and their ratios, and the accuracy of
   the multirate run against the reference: joint angles, path distance, the summary figures
   (max/RMS path distance, traversal time, wraps);
3. (``--convergence-s S``, default 6; 0: off) the reference's own error: RK4 at 20 against 40
   sub-steps over the first S s of the PT run, beside the multirate's against 40 sub-steps.

The reference runs at ~0.5x real time: the whole default run takes ~2 min per frame.
"""

from __future__ import annotations

import argparse
import functools
import time
from unittest import mock

import numpy as np

from ropewind.sim import cell
from ropewind.sim.closed_loop import simulate
from ropewind.sim.plant import FlexiblePlant, RigidPlant
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup


def _flexible(**kw):
    """The flexible plant the cell builds, with these keyword arguments."""
    return mock.patch.object(cell, "FlexiblePlant", functools.partial(FlexiblePlant, **kw))


def bench_plant_step(n: int = 2000) -> None:
    """Median µs per period of each plant, from the default scenario's initial state."""
    sc = default_scenario().with_plant("flexible")
    setup = build_setup(sc)
    robot = setup.robot
    q0 = setup.q_init
    tau = robot.gravity(q0)
    zero = np.zeros(robot.dof)
    plants = {
        "rigid (compiled RK4 of ABA)": RigidPlant(robot, sc.sim.dt_s),
        "flexible multirate (compiled)": FlexiblePlant(robot, sc.sim.dt_s),
        "flexible RK4 reference (Python)": FlexiblePlant(robot, sc.sim.dt_s, integrator="rk4"),
    }
    times: dict[str, list[float]] = {k: [] for k in plants}
    for _ in range(3):
        for name, pl in plants.items():  # interleaved: the machine drifts
            pl.reset(q0)
            m = n if "Python" not in name else n // 20
            for _ in range(10):
                pl.step(tau, zero)
            t0 = time.perf_counter()
            for _ in range(m):
                pl.step(tau, zero)
            times[name].append((time.perf_counter() - t0) / m * 1e6)
    ref = np.median(times["rigid (compiled RK4 of ABA)"])
    for name, ts in times.items():
        med = np.median(ts)
        print(f"  plant step, {name:34s} {med:8.2f} µs   ({med / ref:6.2f}x the rigid plant)")


def _f(x, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _summary_line(tag: str, res, wall: float) -> str:
    s = res.summary
    wraps = ", ".join(f"{r.name} {r.wrap_deg:.3f}" for r in s.rods or ())
    return (
        f"  {tag:24s} rtf {s.realtime_factor:6.2f}  wall {wall:6.1f} s  {s.status}  "
        f"max d {_f(s.max_path_distance_mm, '.6f')} mm  "
        f"rms d {_f(s.rms_path_distance_mm, '.6f')} mm  "
        f"traversal {_f(s.traversal_time_s, '.4f')} s  wraps [deg] {wraps or '-'}"
    )


def _run(sc, frame, t_end, **kw):
    t0 = time.perf_counter()
    if kw:
        with _flexible(**kw):
            res = simulate(sc, frame=frame, t_end_s=t_end)
    else:
        res = simulate(sc, frame=frame, t_end_s=t_end)
    return res, time.perf_counter() - t0


def _deviation(a, b) -> str:
    """Max joint-angle and path-distance deviation of run a from run b."""
    dq = np.abs(a["q"] - b["q"]).max()
    on = ~np.isnan(b["d"])
    same = np.array_equal(on, ~np.isnan(a["d"]))
    dd = np.abs(a["d"][on] - b["d"][on]).max() * 1e3 if same else float("nan")
    return f"max |q - q_ref| {dq:.3e} rad, max |d - d_ref| {dd:.3e} mm"


def bench_run(frame: str, t_end: float | None, runs: int) -> None:
    sc = default_scenario()
    flex = sc.with_plant("flexible")
    rtf: dict[str, list[float]] = {"rigid": [], "multirate": []}
    for _ in range(runs):  # alternating: the machine drifts
        rigid, w_rigid = _run(sc, frame, t_end)
        multi, w_multi = _run(flex, frame, t_end, integrator="multirate")
        rtf["rigid"].append(rigid.summary.realtime_factor)
        rtf["multirate"].append(multi.summary.realtime_factor)
    ref, w_ref = _run(flex, frame, t_end, integrator="rk4")
    print(f"closed-loop run ({frame}, {multi.summary.duration_s:.1f} s simulated; the last):")
    print(_summary_line("rigid plant", rigid, w_rigid))
    print(_summary_line("flexible, multirate", multi, w_multi))
    print(_summary_line("flexible, RK4 reference", ref, w_ref))
    r_rigid, r_multi = np.median(rtf["rigid"]), np.median(rtf["multirate"])
    r_ref = ref.summary.realtime_factor
    for name, v in rtf.items():
        print(f"  real-time factor, {name}, {runs} runs: median {np.median(v):.2f} "
              f"(min {min(v):.2f}, max {max(v):.2f})")  # fmt: skip
    print(
        f"  real-time factor ratios (medians): flexible multirate / rigid {r_multi / r_rigid:.2f}; "
        f"RK4 reference (1 run) / rigid {r_ref / r_rigid:.3f}; multirate / reference "
        f"{r_multi / r_ref:.1f}"
    )
    print(f"  accuracy, multirate vs reference: {_deviation(multi, ref)}")


def bench_convergence(t_end: float) -> None:
    flex = default_scenario().with_plant("flexible")
    fine, _ = _run(flex, "pt", t_end, integrator="rk4", substeps=40)
    ref, _ = _run(flex, "pt", t_end, integrator="rk4")
    multi, _ = _run(flex, "pt", t_end, integrator="multirate")
    print(f"the reference's own error (pt, first {t_end:.1f} s; against RK4 at 25 µs):")
    print(f"  RK4 reference (50 µs):  {_deviation(ref, fine)}")
    print(f"  multirate (50 µs):      {_deviation(multi, fine)}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default="fs,pt", help="frames to run (default fs,pt; '': none)")
    ap.add_argument("--t-end", type=float, default=None, help="truncate the runs [s]")
    ap.add_argument("--convergence-s", type=float, default=6.0, help="0: off (default 6)")
    ap.add_argument("--runs", type=int, default=3, help="rigid/multirate runs per frame (3)")
    args = ap.parse_args()
    bench_plant_step()
    for fr in filter(None, (f.strip() for f in args.frames.split(","))):
        bench_run(fr, args.t_end, args.runs)
    if args.convergence_s > 0:
        bench_convergence(args.convergence_s)
