"""Speed of the rope check (plain script).

Run: ``python benchmarks/bench_rope.py [LOG]``. Uses the simulation log LOG (default: simulate
the default three-rod scenario once, PT frame, ~12 s), padded to exactly 60 s at 1 kHz by
holding the last pose, and measures

1. ``check_rope`` over the 60 000 samples (target: ≥ 1000× real time, i.e. ≤ 60 ms),
2. ``RopeTracker.step`` per call (median, p99 [µs]) along the same trajectory, split into
   steps with and without a wrap-stack event.

Times exclude the one-off numba compilation (cached on disk after the first run).
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

import numpy as np

from ropewind.sim.closed_loop import load_result, simulate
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


def main() -> None:
    sc, t, P, B = load(sys.argv[1] if len(sys.argv) > 1 else None)
    args = (t, P, B, sc.rope.anchor, sc.rods)
    check_rope(*args)  # compile / load the cache
    times = []
    for _ in range(7):
        gc.collect()
        t0 = time.perf_counter()
        res = check_rope(*args, spool_radius_m=sc.rope.spool_radius_m)
        times.append(time.perf_counter() - t0)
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


if __name__ == "__main__":
    main()
