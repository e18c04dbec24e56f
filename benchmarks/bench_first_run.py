"""Benchmark: the first ``ropewind run`` (nothing compiled yet) and the second (all cached).

Run: python benchmarks/bench_first_run.py [--repeat N] [--out DIR]
Runs ``ropewind run`` (the default scenario, both frames, the report) in a child process on an
empty numba cache (``NUMBA_CACHE_DIR`` in a new temporary folder: what a fresh clone has),
then again on the cache that run left; N times each (default 1), alternated. Prints the wall
time of each (their difference is the kernel build of the first), the workers' stage times of
the report, and one ``pin.computeAllTerms`` measured in the same run as the machine's
reference. A fresh clone also compiles Python's own bytecode, about a second more than here.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine_reference import compute_all_terms_us


def _run(cache: Path, out: Path) -> tuple[float, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "ropewind.cli", "run", "--out", str(out),
                        "--no-progress"], env=env, capture_output=True, text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"ropewind run failed ({p.returncode}):\n{p.stderr[-2000:]}")
    html = (out / "report.html").read_text(encoding="utf-8")
    m = re.search(r"worker stages</td><td>s</td>(.*?)</tr>", html)
    stages = re.sub(r"<[^>]+>", " | ", m.group(1)).strip(" |") if m else "?"
    return wall, stages


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None, help="keep the reports here")
    args = ap.parse_args()
    ref = compute_all_terms_us()
    print(f"reference: one pin.computeAllTerms {ref:.2f} µs")
    with tempfile.TemporaryDirectory() as tmp:
        base = args.out or Path(tmp)
        for i in range(args.repeat):
            cache = Path(tmp) / f"numba{i}"
            first, st1 = _run(cache, base / f"first{i}")
            second, st2 = _run(cache, base / f"second{i}")
            print(f"[{i}] first run {first:6.1f} s   (worker stages: {st1})")
            print(f"[{i}] second run {second:5.1f} s   (worker stages: {st2})")
            print(f"[{i}] kernel build (first - second) {first - second:5.1f} s")
    print(f"reference again: one pin.computeAllTerms {compute_all_terms_us():.2f} µs")


if __name__ == "__main__":
    main()
