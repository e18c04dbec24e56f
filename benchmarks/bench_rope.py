"""Speed of the rope check (plain script).

Run: ``python benchmarks/bench_rope.py [LOG] [--no-mujoco] [--profile]``. Uses the simulation
log LOG (default: simulate the default three-rod scenario once, PT frame, ~12 s), padded to
exactly 60 s at 1 kHz by holding the last pose, and measures

1. ``check_rope`` over the 60 000 samples (target: ≥ 1000× real time, i.e. ≤ 60 ms),
2. ``RopeTracker.step`` per call (median, p99 [µs]) along the same trajectory, split into
   steps with and without a wrap-stack event,
3. the MuJoCo check (``method="mujoco"``, the scenario's rope) over the same trajectory, once:
   its real-time factor next to the geometric check's of item 1 (measured in the same run:
   this machine's speed drifts by 2x) and the ratio of the two; wall-clock and CPU time (a
   busy machine inflates the first only). Target (issue 18): ≥ 5× real time.
   ``--profile`` also prints where its time goes: MuJoCo's stage timers (``mjcb_time``; they
   add a little) and the Python share (the time outside ``mj_step``).

Times exclude the one-off numba compilation (cached on disk after the first run).
"""

from __future__ import annotations

import argparse
import gc
import time
from pathlib import Path

import numpy as np

from ropewind.sim.closed_loop import load_result, simulate
from ropewind.sim.rope_check import scenario_rope_options
from ropewind.sim.scenario import Scenario, default_scenario
from ropewind.winding.rope import RopeTracker, check_rope

T_BENCH_S = 60.0
DT_S = 0.001


def load(path: str | None):
    if path is None:
        path = "/tmp/ropewind-bench-pt.rwlog"
        if not Path(path).exists():
            print("simulating the default scenario (PT) ...", flush=True)
            simulate(default_scenario(), frame="pt", log_path=path)
    res = load_result(path)
    sc = Scenario.from_dict(res.meta["scenario"], check_files=False)
    P = np.asarray(res["y_t"], dtype=float)
    B = np.asarray(res["B"], dtype=float)
    ok = np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(B), axis=1)
    P, B = P[ok], B[ok]
    K = int(round(T_BENCH_S / DT_S))
    if P.shape[0] < K:  # hold the last pose
        P = np.vstack([P, np.repeat(P[-1:], K - P.shape[0], axis=0)])
        B = np.vstack([B, np.repeat(B[-1:], K - B.shape[0], axis=0)])
    P, B = np.ascontiguousarray(P[:K]), np.ascontiguousarray(B[:K])
    t = np.arange(K) * DT_S
    return sc, t, P, B


def bench_mujoco(sc, t, P, B, geo_wall_s: float, geo_cpu_s: float, profile: bool) -> None:
    """The MuJoCo check once over the trajectory, next to the geometric check's times (the
    fastest of its runs above, wall-clock and CPU)."""
    import mujoco

    opts = scenario_rope_options(sc, "mujoco")
    steps = {"n": 0, "s": 0.0}
    captured = {}
    if profile:  # time mj_step and keep the check's MjData for its stage timers
        step, make_data, pc = mujoco.mj_step, mujoco.MjData, time.perf_counter

        def timed_step(m, d):
            a = pc()
            step(m, d)
            steps["s"] += pc() - a
            steps["n"] += 1

        def keep_data(m):
            captured["d"] = make_data(m)
            captured["m"] = m
            return captured["d"]

        mujoco.mj_step, mujoco.MjData = timed_step, keep_data
        mujoco.set_mjcb_time(lambda: time.perf_counter() * 1e6)  # [us]
    gc.collect()
    w0, c0 = time.perf_counter(), time.process_time()
    res = check_rope(t, P, B, sc.rope.anchor, sc.rods, method="mujoco", **opts)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    T = float(t[-1] - t[0])
    print(f"check_rope(method='mujoco') over the same {T:.0f} s:")
    print(f"  wall {wall:.2f} s -> {T / wall:.2f}x real time; CPU {cpu:.2f} s -> {T / cpu:.2f}x "
          f"(target >= 5x)")  # fmt: skip
    print(f"  geometric check in this run: wall {geo_wall_s * 1e3:.1f} ms -> "
          f"{T / geo_wall_s:.0f}x real time; CPU {geo_cpu_s * 1e3:.1f} ms -> "
          f"{T / geo_cpu_s:.0f}x")  # fmt: skip
    print(f"  MuJoCo / geometric speed: {geo_wall_s / wall:.5f} (wall), "
          f"{geo_cpu_s / cpu:.5f} (CPU)")  # fmt: skip
    g = res.gates
    print(f"  valid {res.valid}: strain max {g['edge_strain_max']['value'] * 100:.2f} %, tension "
          f"{g['tension_at_spool_N']['value']:.3f} N, warnings {g['no_warnings']['value']}; "
          + ", ".join(f"{r.name} {r.final_wrap_deg:.1f} deg" for r in res.rods))  # fmt: skip
    if profile:
        m, d = captured["m"], captured["d"]
        n = max(1, steps["n"])
        print(f"  model: {m.nbody - 2} nodes, nv {m.nv}, {m.ntendon} tendons, {m.neq} equalities, "
              f"{m.nu} actuators, {m.ngeom} geoms; timestep {m.opt.timestep * 1e3:.1f} ms, "
              f"{n} steps")  # fmt: skip
        rest = wall - steps["s"]
        print(f"  mj_step {steps['s'] / n * 1e6:.1f} us/step ({steps['s']:.2f} s), Python and "
              f"the rest {rest / n * 1e6:.1f} us/step ({rest:.2f} s)")  # fmt: skip
        for name, v in mujoco.mjtTimer.__members__.items():
            tm = d.timer[int(v)] if name != "mjNTIMER" else None
            if tm is not None and tm.number:
                print(f"    {name[8:]:16s} {tm.duration / n:7.1f} us/step")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", nargs="?", help="simulation log (default: simulate the default, PT)")
    ap.add_argument("--no-mujoco", action="store_true", help="skip the MuJoCo check")
    ap.add_argument("--profile", action="store_true", help="profile the MuJoCo check")
    cli = ap.parse_args()
    sc, t, P, B = load(cli.log)
    args = (t, P, B, sc.rope.anchor, sc.rods)
    check_rope(*args)  # compile / load the cache
    times, cpus = [], []
    for _ in range(7):
        gc.collect()
        t0, c0 = time.perf_counter(), time.process_time()
        res = check_rope(*args, spool_radius_m=sc.rope.spool_radius_m)
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    med = float(np.median(times))
    print(f"check_rope, {t.size} samples ({T_BENCH_S:.0f} s at 1 kHz):")
    print(f"  median {med * 1e3:.1f} ms, min {min(times) * 1e3:.1f} ms "
          f"-> {T_BENCH_S / med:.0f}x real time (target >= 1000x, <= 60 ms)")  # fmt: skip
    print("  " + ", ".join(f"{r.name} {r.final_wrap_deg:.0f} deg" for r in res.rods))

    tr = RopeTracker(sc.rope.anchor, sc.rods, spool_radius_m=sc.rope.spool_radius_m)
    for k in range(2000):  # warm up
        tr.step(t[k], P[k], B[k])
    tr.reset()
    rows = [P[k] for k in range(t.size)]  # row views, as the closed loop passes them
    axes = [B[k] for k in range(t.size)]
    dts = np.empty(t.size)
    nev = np.zeros(t.size, dtype=bool)
    pc = time.perf_counter_ns
    gc.disable()
    for k in range(t.size):
        n0 = len(tr.events)
        a = pc()
        tr.step(t[k], rows[k], axes[k])
        dts[k] = (pc() - a) * 1e-3
        nev[k] = len(tr.events) != n0
    gc.enable()
    q = dts[~nev]
    print(f"RopeTracker.step over {t.size} steps ({int(nev.sum())} with an event):")
    print(f"  no event: median {np.median(q):.2f} us, p99 {np.percentile(q, 99):.2f} us, "
          f"max {q.max():.1f} us")  # fmt: skip
    if nev.any():
        print(f"  with an event: max {dts[nev].max():.1f} us")
    # allocation check of the common case
    import tracemalloc

    tracemalloc.start()
    s0 = tracemalloc.take_snapshot()
    for k in range(30000, 31000):
        tr.step(t[k], rows[k], axes[k])
    s1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(st.size_diff for st in s1.compare_to(s0, "filename") if st.size_diff > 0)
    print(f"  memory allocated and kept over 1000 steps: {grown} bytes")
    if not cli.no_mujoco:
        bench_mujoco(sc, t, P, B, min(times), min(cpus), cli.profile)


if __name__ == "__main__":
    main()
