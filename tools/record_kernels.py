"""Rewrite ``src/ropewind/kernels.json``: the kernels the main job calls from Python.

Runs the main job's frames (the default scenario, both frames, the whole winding with its
figures and rope check, as ``ropewind run`` does) on an empty numba cache in a child process,
so that every kernel is compiled and timed, and writes what was called. Run it after changing
a kernel's arguments (``tests/test_kernel_cache.py`` says when); it takes a few minutes.

    python tools/record_kernels.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path


def _child(tmp: Path) -> int:
    from ropewind.kernel_cache import MANIFEST_PATH, Recorder, write_manifest
    from ropewind.report.pipeline import run_report
    from ropewind.sim.scenario import default_scenario

    with Recorder() as rec:
        run_report(default_scenario(), frames=("fs", "pt"), out_dir=tmp / "out", jobs=1)
    tasks = rec.tasks()
    write_manifest(tasks)
    print(f"wrote {MANIFEST_PATH}: {len(tasks)} kernels, "
          f"{sum(t.own_s for t in tasks):.1f} s of compiling recorded")  # fmt: skip
    return 0


def main() -> int:
    if len(sys.argv) == 3 and sys.argv[1] == "--child":
        return _child(Path(sys.argv[2]))
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), MPLBACKEND="Agg")
        return subprocess.call([sys.executable, __file__, "--child", tmp], env=env)


if __name__ == "__main__":
    raise SystemExit(main())
