"""The Ray backend: the same rows as the local backend, resume, a run that raises and a worker
that dies recorded, and the errors of a Ray that is missing or out of reach.

The tests that run on Ray share one local Ray instance (2 CPUs), started by a module-scoped
fixture through the backend's own executor (which also shuts it down); the error tests come
first and need no instance.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from ropewind.cli import EXIT_BAD_INPUT, main
from ropewind.exceptions import InvalidInputError
from ropewind.sweep import load_sweep, run_sweep
from ropewind.sweep.runner import RESULT_FIELDS

TINY = """\
scenario = "default"
samples = 3
seed = 11
frames = ["pt"]
t_end_s = 2.0
[vary]
"rope.tension_N" = { uniform = [5.0, 7.0] }
"rods[0].base" = { jitter_m = 0.003 }
"""


def sweep_file(tmp_path, text=TINY):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


def free_port() -> int:
    """A local TCP port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------- errors, no Ray
def test_ray_address_without_the_ray_backend_is_bad_input(tmp_path, capsys):
    code = main(["sweep", str(sweep_file(tmp_path)), "--out", str(tmp_path / "o"),
                 "--ray-address", "auto", "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "--ray-address auto" in err and "--backend ray" in err
    assert not (tmp_path / "o").exists()
    with pytest.raises(InvalidInputError, match="--backend ray"):
        run_sweep(load_sweep(sweep_file(tmp_path)), tmp_path / "o", ray_address="auto")


def test_ray_not_installed_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    code = main(["sweep", str(sweep_file(tmp_path)), "--out", str(tmp_path / "o"),
                 "--backend", "ray", "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "pip install 'ropewind[ray]'" in err and "Traceback" not in err


def test_an_unreachable_ray_address_is_bad_input_naming_it(tmp_path, capsys):
    pytest.importorskip("ray")
    address = f"127.0.0.1:{free_port()}"
    code = main(["sweep", str(sweep_file(tmp_path)), "--out", str(tmp_path / "o"),
                 "--backend", "ray", "--ray-address", address, "--no-progress"])  # fmt: skip
    raw = capsys.readouterr().err
    err = " ".join(raw.split())
    assert code == EXIT_BAD_INPUT
    assert f"--ray-address {address}: cannot connect to a Ray cluster there" in err
    assert "refused" in err.lower()  # the reason
    assert "\n\n" not in raw.strip() and "Traceback" not in raw  # one paragraph
    code = main(["sweep", str(sweep_file(tmp_path)), "--out", str(tmp_path / "o"),
                 "--backend", "ray", "--ray-address", "nonsense", "--no-progress"])  # fmt: skip
    assert code == EXIT_BAD_INPUT
    assert "allowed: auto, HOST:PORT or ray://HOST:PORT" in " ".join(
        capsys.readouterr().err.split()
    )


def test_ropewind_and_the_local_backend_do_not_import_ray():
    code = (
        "import sys, ropewind, ropewind.cli, ropewind.sweep\n"
        "from ropewind.sweep.executors import make_executor\n"
        "make_executor('local', 2); make_executor('local', 1)\n"
        "assert 'ray' not in sys.modules, 'ray imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- on Ray
@pytest.fixture(scope="module")
def ray_instance():
    """One local Ray instance with 2 CPUs for the module, started and shut down by the
    backend's executor (the path of ``--backend ray`` without an address)."""
    ray = pytest.importorskip("ray")
    from ropewind.sweep.ray_backend import RayExecutor

    if ray.is_initialized():
        pytest.skip("this process is already connected to Ray")
    executor = RayExecutor(workers=2)
    assert ray.is_initialized() and executor.workers == 2
    yield ray
    executor.close()
    assert not ray.is_initialized()


def test_local_and_ray_give_the_same_rows(ray_instance, tmp_path):
    spec = load_sweep(sweep_file(tmp_path))
    local = run_sweep(spec, tmp_path / "local", workers=1)
    done = []
    on_ray = run_sweep(spec, tmp_path / "ray", workers=2, backend="ray",
                       progress=lambda n, total, text: done.append((n, total)))  # fmt: skip
    assert ray_instance.is_initialized()  # the fixture's instance was used, not shut down
    assert on_ray.ran == local.ran == 3
    assert done[-1] == (3, 3) and [n for n, _ in done] == [0, 1, 2, 3]
    assert (tmp_path / "ray/results.csv").read_text() == (
        tmp_path / "local/results.csv").read_text()  # fmt: skip
    assert len(on_ray.rows) == 3 and all(r["error"] == "" for r in on_ray.rows)
    for i in range(3):  # the workers' files came back into the sweep folder
        a = json.loads((tmp_path / f"local/runs/{i}_pt/summary.json").read_text())
        b = json.loads((tmp_path / f"ray/runs/{i}_pt/summary.json").read_text())
        assert b["max_torque_ratio"] == a["max_torque_ratio"]
        assert (tmp_path / f"ray/runs/{i}_pt/sample.json").is_file()
    assert (tmp_path / "ray/report.html").is_file()


def _fake_runs(crash_sample=None, die_sample=None, marker_dir=None):
    """A run function for Ray (a closure: cloudpickle ships it by value): sample
    ``crash_sample`` raises, ``die_sample`` kills its worker process; the others complete,
    each writing a file into ``marker_dir`` (the calls made)."""

    def fake(task):
        if task.sample == crash_sample:
            raise ZeroDivisionError(f"a bug in sample {task.sample}")
        if task.sample == die_sample:
            os._exit(3)
        if marker_dir is not None:
            (marker_dir / f"{task.sample}_{task.frame}").touch()
        fields = dict.fromkeys(RESULT_FIELDS, "")
        fields.update(status="completed", verdict="PASS", wound_all="true",
                      max_torque_ratio=repr(0.1 * task.sample))  # fmt: skip
        return fields

    return fake


FAKE = TINY.replace("samples = 3", "samples = 4").replace('["pt"]', '["fs", "pt"]')


def test_a_killed_sweep_resumes_on_ray(ray_instance, tmp_path):
    spec = load_sweep(sweep_file(tmp_path, FAKE))
    out, calls = tmp_path / "out", tmp_path / "calls"
    calls.mkdir()
    run_sweep(spec, out, backend="ray", run_fn=_fake_runs(marker_dir=calls))
    full = (out / "results.csv").read_text()
    lines = full.splitlines(keepends=True)
    (out / "results.csv").write_text("".join(lines[:4]) + lines[4][:7])  # killed in row 4
    for p in calls.iterdir():
        p.unlink()
    res = run_sweep(spec, out, backend="ray", run_fn=_fake_runs(marker_dir=calls))
    assert (res.skipped, res.ran) == (3, 5)
    assert len(list(calls.iterdir())) == 5  # only the missing runs ran again
    assert (out / "results.csv").read_text() == full  # complete again, in order


def test_a_run_that_raises_and_a_worker_that_dies_are_recorded_on_ray(ray_instance, tmp_path):
    spec = load_sweep(sweep_file(tmp_path, FAKE))
    fake = _fake_runs(crash_sample=1, die_sample=2)
    res = run_sweep(spec, tmp_path / "ray", backend="ray", run_fn=fake)
    assert res.ran == 8 and len(res.rows) == 8  # the sweep went on
    by = {(r["sample"], r["frame"]): r for r in res.rows}
    for fr in ("fs", "pt"):
        assert by[("1", fr)]["status"] == "error"
        assert by[("1", fr)]["error"] == "ZeroDivisionError: a bug in sample 1"
        assert by[("2", fr)]["status"] == "error"
        assert by[("2", fr)]["error"].startswith("WorkerCrashedError")
        assert by[("3", fr)]["status"] == "completed"
    # a raising run is recorded as the local backend records it
    local = run_sweep(spec, tmp_path / "local", workers=1, run_fn=_fake_runs(crash_sample=1))
    assert {k: v for k, v in local.rows[2].items()} == by[("1", "fs")]
    assert [r.errors for r in res.rates] == [2, 2]


def test_the_ray_workers_get_the_numba_cache_and_one_thread_per_pool(ray_instance, tmp_path):
    spec = load_sweep(sweep_file(tmp_path, TINY.replace("samples = 3", "samples = 2")))

    def env_of_worker(task):
        fields = dict.fromkeys(RESULT_FIELDS, "")
        fields["status"] = "completed"
        names = ("NUMBA_CACHE_DIR", "MPLBACKEND", "NUMBA_NUM_THREADS", "OMP_NUM_THREADS")
        fields["error"] = json.dumps({k: os.environ.get(k) for k in names} | {"pid": os.getpid()})
        return fields

    res = run_sweep(spec, tmp_path / "o", backend="ray", run_fn=env_of_worker)
    for row in res.rows:
        env = json.loads(row["error"])
        assert env["pid"] != os.getpid()  # in a Ray worker
        assert env["NUMBA_CACHE_DIR"] == os.environ.get("NUMBA_CACHE_DIR")
        assert env["MPLBACKEND"] == os.environ.get("MPLBACKEND", "Agg")
        assert env["NUMBA_NUM_THREADS"] == env["OMP_NUM_THREADS"] == "1"
