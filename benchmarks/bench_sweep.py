"""Throughput of ``ropewind sweep``: local with 1 and 2 workers and Ray with 2 workers.

A sweep of N samples x FS of the default scenario, each run cut at ``t_end_s = 20`` (varying
``rope.tension_N``), is run in a fresh Python process per measurement (start-up, imports, the
workers' start and their first run, which loads the compiled kernels from numba's cache, are
all in it), the configurations alternated A B C C B A, since this machine is noisy. Each
measurement reports:

* ``wall``: the whole sweep (for Ray: the start of the local Ray instance included) [s];
* ``first``: time to the first result [s];
* ``steady``: runs per minute between the first and the last result (workers warm);
* for Ray, ``ray_start`` (``ray.init`` of a local instance with 2 CPUs) and ``ray_stop`` [s].

The reference, measured in this same run before and after: one ``pin.computeAllTerms``
(:mod:`machine_reference`) [µs]. Usage::

    python benchmarks/bench_sweep.py [--samples 8] [--repeats 2]
    python benchmarks/bench_sweep.py --per-run [--samples 6]   # runs timed inside the workers
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

from machine_reference import compute_all_terms_us

SWEEP = """\
scenario = "default"
samples = {samples}
seed = 3
frames = ["fs"]
t_end_s = 20.0
[vary]
"rope.tension_N" = {{ uniform = [4.5, 6.5] }}
"""

CHILD = textwrap.dedent(
    """
    import json, sys, time
    t0 = time.perf_counter()
    from ropewind.sweep import load_sweep, run_sweep
    backend, workers, sweep, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    spec = load_sweep(sweep)
    stamps, extra, ex = [], {}, None
    if backend == "ray":
        from ropewind.sweep.ray_backend import RayExecutor
        t = time.perf_counter()
        ex = RayExecutor(workers=workers)
        extra["ray_start"] = time.perf_counter() - t
    t_sweep = time.perf_counter()
    res = run_sweep(spec, out, workers=workers, backend=backend,
                    progress=lambda n, total, text: stamps.append(time.perf_counter()))
    t_end = time.perf_counter()
    if ex is not None:
        ex.close()
        extra["ray_stop"] = time.perf_counter() - t_end
    done = stamps[1:]  # the first call is before any run
    print(json.dumps({"wall": time.perf_counter() - t0, "sweep": t_end - t_sweep,
                      "first": done[0] - t0, "finish": [s - t0 for s in done],
                      "ran": res.ran, **extra}))
    """
)


TIMED = textwrap.dedent(
    """
    import json, os, sys, tempfile, time
    from pathlib import Path

    def timed(task):  # the run as the sweep runs it, timed inside the worker
        from ropewind.sweep.runner import run_one
        t = time.time()
        run_one(task)
        return t, time.time(), os.getpid()

    if __name__ == "__main__":
        from ropewind.sweep import load_sweep
        from ropewind.sweep.executors import PoolExecutor
        from ropewind.sweep.runner import RunTask
        backend, sweep = sys.argv[1], sys.argv[2]
        spec = load_sweep(sweep)
        d = Path(tempfile.mkdtemp())
        tasks = [RunTask(i, "fs", spec.scenarios[i], {}, spec.t_end_s, d / str(i))
                 for i in range(spec.samples)]
        t0 = time.time()
        if backend == "ray":
            from ropewind.sweep.ray_backend import RayExecutor
            ex = RayExecutor(workers=2)
        else:
            ex = PoolExecutor(2)
        t1 = time.time()
        got = []
        for _, out in ex.map_unordered(timed, tasks):
            got.append((out[0] - t1, out[1] - t1, time.time() - t1))
        ex.close()
        print(json.dumps({"init": t1 - t0, "runs": got, "total": time.time() - t0}))
    """
)


def per_run(backend: str, sweep: Path) -> dict:
    """2 workers of ``backend`` through the executor alone: each run's start, end and arrival
    [s after the executor was made], timed inside the workers (a script file, so that the
    spawned local workers can import its function)."""
    script = sweep.parent / "timed_runs.py"
    script.write_text(TIMED)
    proc = subprocess.run([sys.executable, str(script), backend, str(sweep)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    runs = res["runs"]
    res["first_start"] = min(r[0] for r in runs)
    res["mean_run"] = sum(r[1] - r[0] for r in runs) / len(runs)
    res["mean_lag"] = sum(r[2] - r[1] for r in runs) / len(runs)  # end -> arrival
    return res


def measure(backend: str, workers: int, sweep: Path, out: Path) -> dict:
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, backend, str(workers), str(sweep), str(out)],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    f = res["finish"]
    res["steady_per_min"] = 60.0 * (len(f) - 1) / (f[-1] - f[0]) if len(f) > 1 else None
    res["per_min"] = 60.0 * res["ran"] / res["wall"]
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=2, help="A B C C B A blocks")
    ap.add_argument(
        "--per-run",
        action="store_true",
        help="instead: each run timed inside the workers, local vs Ray (2 workers)",
    )
    args = ap.parse_args()
    if args.per_run:
        return per_run_main(args)
    configs = [("local", 1), ("local", 2), ("ray", 2)]
    order = []
    for k in range(args.repeats):
        order += configs if k % 2 == 0 else configs[::-1]
    ref0 = compute_all_terms_us()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        sweep = Path(tmp) / "bench.toml"
        sweep.write_text(SWEEP.format(samples=args.samples))
        rows_ref = None
        for i, (backend, workers) in enumerate(order):
            r = measure(backend, workers, sweep, Path(tmp) / f"out{i}")
            text = (Path(tmp) / f"out{i}" / "results.csv").read_text()
            rows_ref = rows_ref or text
            r["same_rows"] = text == rows_ref
            rows.append((backend, workers, r))
            extra = "".join(f", {k} {r[k]:.1f} s" for k in ("ray_start", "ray_stop") if k in r)
            print(
                f"{backend:5s} {workers} workers: wall {r['wall']:.1f} s ({r['per_min']:.1f} "
                f"runs/min), first result {r['first']:.1f} s, steady "
                f"{r['steady_per_min']:.1f} runs/min{extra}, same rows {r['same_rows']}",
                flush=True,
            )
    ref1 = compute_all_terms_us()
    print(f"reference pin.computeAllTerms: {ref0:.2f} us before, {ref1:.2f} us after")
    print(f"load average: {os.getloadavg()}")
    by: dict[tuple[str, int], list[dict]] = {}
    for b, w, r in rows:
        by.setdefault((b, w), []).append(r)

    def mean(key, b, w):
        v = [r[key] for r in by[(b, w)] if r.get(key) is not None]
        return sum(v) / len(v)

    for key in ("per_min", "steady_per_min"):
        l1, l2, r2 = mean(key, "local", 1), mean(key, "local", 2), mean(key, "ray", 2)
        print(f"{key}: local1 {l1:.1f}, local2 {l2:.1f}, ray2 {r2:.1f}; efficiency local "
              f"{l2 / (2 * l1):.2f}, ray {r2 / (2 * l1):.2f}")  # fmt: skip
    # Ray's overhead per run: its time per run at steady state minus the local pool's
    s_l2, s_r2 = mean("steady_per_min", "local", 2), mean("steady_per_min", "ray", 2)
    print(f"Ray overhead per run (steady, 2 workers): {60 / s_r2 - 60 / s_l2:+.2f} s "
          f"(local {60 / s_l2:.2f} s, ray {60 / s_r2:.2f} s per run and worker pair)")  # fmt: skip


def per_run_main(args) -> None:
    """Local pool vs Ray, 2 workers, alternated: the workers' start, each run's own duration
    and the lag from a run's end to its result arriving at the driver."""
    ref0 = compute_all_terms_us()
    with tempfile.TemporaryDirectory() as tmp:
        sweep = Path(tmp) / "bench.toml"
        sweep.write_text(SWEEP.format(samples=args.samples))
        for k in range(args.repeats):
            for backend in ("local", "ray") if k % 2 == 0 else ("ray", "local"):
                r = per_run(backend, sweep)
                print(f"{backend:5s}: executor made in {r['init']:.1f} s, first run started "
                      f"{r['first_start']:.1f} s later, a run takes {r['mean_run']:.2f} s in "
                      f"its worker, its result arrives {1e3 * r['mean_lag']:.0f} ms after it "
                      f"ends; total {r['total']:.1f} s", flush=True)  # fmt: skip
    ref1 = compute_all_terms_us()
    print(f"reference pin.computeAllTerms: {ref0:.2f} us before, {ref1:.2f} us after; "
          f"load average {os.getloadavg()}")  # fmt: skip


if __name__ == "__main__":
    main()
