"""The kernels compiled ahead of a run (ropewind.kernel_cache): the list holds what a run calls,
its types round-trip, and a build by two processes compiles every kernel once and leaves the
cache complete."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ropewind.kernel_cache import (
    Task,
    build,
    decode_type,
    encode_type,
    load_manifest,
    missing,
    write_manifest,
)

SRC = Path(__file__).resolve().parents[1] / "src"


def _run(code: str, env_extra: dict[str, str]) -> str:
    """``code`` in a fresh interpreter (its own numba state), its stdout."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(SRC), **env_extra)
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env,
                         capture_output=True, text=True, timeout=1800)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_every_listed_type_round_trips():
    tasks = load_manifest()
    assert len(tasks) > 20
    for t in tasks:
        sig = t.signature()
        assert tuple(encode_type(x) for x in sig) == tuple(json.loads(json.dumps(t.args)))
        assert t.dispatcher().py_func.__name__ == t.name
    # deps point backwards (callees first), so a build can always make progress
    assert all(d < i for i, t in enumerate(tasks) for d in t.deps)


def test_types_outside_the_forms_are_refused():
    from numba.core import types

    with pytest.raises(TypeError, match="literal"):
        encode_type(types.literal(3))
    with pytest.raises(TypeError):
        encode_type(types.unicode_type)
    with pytest.raises(ValueError, match="unknown"):
        decode_type("float65")
    with pytest.raises(ValueError, match="unknown"):
        decode_type(["matrix", "float64"])
    a = types.Array(types.float64, 2, "F", readonly=True)
    assert decode_type(encode_type(a)) == a
    tup = types.UniTuple(types.int64, 3)
    assert decode_type(encode_type(tup)) == tup


def test_the_list_holds_every_kernel_a_run_calls_from_python():
    """What a short run of both frames calls from Python (compiled at depth 0, or loaded from
    the cache) is listed: else a first run compiles it in every worker again."""
    out = _run(
        """
        import json, numba
        from numba.core import event
        from numba.core.registry import CPUDispatcher
        from ropewind.kernel_cache import encode_type
        calls, depth = set(), [0]
        class L(event.Listener):
            def on_start(self, ev): depth[0] += 1
            def on_end(self, ev):
                depth[0] -= 1
                d = ev.data.get("dispatcher")
                if depth[0] == 0 and d is not None:
                    calls.add((d, tuple(ev.data["args"])))
        event.register("numba:compile", L())
        from ropewind.sim.closed_loop import simulate
        from ropewind.sim.scenario import default_scenario
        for frame in ("fs", "pt"):
            simulate(default_scenario(), frame=frame, t_end_s=6.0)
        import sys
        for m in [m for m in sys.modules if m.startswith("ropewind.")]:
            for obj in vars(sys.modules[m]).values():
                if isinstance(obj, CPUDispatcher) and obj.__module__ == m:
                    calls |= {(obj, tuple(s)) for s in obj.stats.cache_hits}
        rows = []
        for d, args in calls:
            if not d.py_func.__module__.startswith("ropewind."):
                continue
            try:
                enc = [encode_type(a) for a in args]
            except TypeError:
                continue
            rows.append([d.py_func.__module__, d.py_func.__name__, enc])
        print(json.dumps(rows))
        """,
        {},
    )
    called = {(m, n, json.dumps(a)) for m, n, a in json.loads(out.splitlines()[-1])}
    listed = {(t.module, t.name, json.dumps(list(t.args))) for t in load_manifest()}
    assert len(called) > 10
    assert called <= listed, (
        f"not in src/ropewind/kernels.json: {sorted(called - listed)}; "
        "rerun python tools/record_kernels.py"
    )


def test_two_processes_build_each_kernel_once(tmp_path):
    """A build shared by two processes on an empty cache: every kernel compiled exactly once
    (the compile counts add up to the list), all cached after, and numba reports no cache miss
    when a third process then loads them."""
    tasks = load_manifest()
    n = next(i for i, t in enumerate(tasks) if t.module.endswith("frenet_serret")) + 1
    sub = tasks[: max(n, 6)]  # a prefix: its deps stay inside it
    assert all(d < len(sub) for t in sub for d in t.deps)
    manifest = tmp_path / "kernels.json"
    write_manifest(sub, manifest)
    assert load_manifest(manifest) == sub
    claims = tmp_path / "claims"
    claims.mkdir()
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    out = _run(
        f"""
        import json, multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        from ropewind.kernel_cache import build, load_manifest, missing
        if __name__ == "__main__":
            tasks = load_manifest({str(manifest)!r})
            assert len(missing(tasks)) == len(tasks)
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(2, mp_context=ctx) as pool:
                fs = [pool.submit(build, {str(claims)!r}, tasks) for _ in range(2)]
                res = [f.result() for f in fs]
            print(json.dumps({{"res": res, "missing": missing(tasks)}}))
        """,
        env,
    )
    got = json.loads(out.splitlines()[-1])
    assert sum(r["compiled"] for r in got["res"]) == len(sub)
    assert got["missing"] == []
    assert len(list(claims.iterdir())) == len(sub)
    out = _run(
        f"""
        import json
        from ropewind.kernel_cache import load_manifest
        tasks = load_manifest({str(manifest)!r})
        misses = 0
        for t in tasks:
            d = t.dispatcher()
            d.compile(t.signature())
            misses += sum(d.stats.cache_misses.values())
        print(misses)
        """,
        env,
    )
    assert int(out.split()[-1]) == 0


def test_a_stale_entry_costs_nothing(tmp_path):
    """A listed kernel that no longer exists is skipped: the build ends, nothing raised."""
    ghost = Task("ropewind.no_such_module", "kernel", ("float64",))
    gone = Task("ropewind.layout", "no_such_kernel", ("float64",))
    assert missing([ghost, gone]) == [0, 1]
    res = build(tmp_path, [ghost, gone])
    assert res["compiled"] == 0 and res["wait_s"] == 0.0


def test_a_stale_entry_stalls_no_other_worker(tmp_path):
    """A kernel whose recorded signature is no longer its own (an argument added since the
    list was recorded) cannot be compiled: the worker that claimed it says so in its claim,
    and the next worker, finding the claim, does not wait for it (nor for its callers) until
    its patience runs out. Then a gone kernel and its caller: done for every worker at once."""
    import threading

    stale = Task("ropewind.robot.ik_path", "plain_pose", ("float64", "float64"))
    caller = Task("ropewind.layout", "no_such_kernel", ("float64",), deps=(0,))
    tasks = [stale, caller]
    first = build(tmp_path, tasks, patience_s=1e9)
    assert first["compiled"] == 1  # it tried the stale one
    results = []
    second = threading.Thread(target=lambda: results.append(build(tmp_path, tasks, 1e9)))
    second.start()
    second.join(timeout=600)  # a guard only: without the mark it would wait for ever
    assert not second.is_alive() and results[0]["compiled"] == 0
