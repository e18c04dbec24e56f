"""Running a sweep: results.csv and the run folders, resume, a run that raises, and the same
rows on one worker and on two."""

from __future__ import annotations

import csv
import json

import pytest

from ropewind.cli import EXIT_OK, main
from ropewind.exceptions import InvalidInputError
from ropewind.sim.preflight import Check, PreflightError, PreflightReport
from ropewind.sim.summary import RunSummary
from ropewind.sweep import RESULT_COLUMNS, load_sweep, read_results, run_sweep
from ropewind.sweep import runner as runner_module

TINY = """\
scenario = "default"
samples = 2
seed = 11
frames = ["pt"]
t_end_s = 3.0
[vary]
"rope.tension_N" = { uniform = [5.0, 7.0] }
"rods[0].base" = { jitter_m = 0.003 }
"""
FIELDS = RESULT_COLUMNS[2:]


def columns(path) -> list[str]:
    with open(path, newline="") as fh:
        return next(csv.reader(fh))


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A real sweep, 2 samples x 1 frame of 3 s, on one worker: (spec, folder, outcome)."""
    d = tmp_path_factory.mktemp("tiny")
    (d / "sweep.toml").write_text(TINY)
    spec = load_sweep(d / "sweep.toml")
    out = d / "out"
    return spec, out, run_sweep(spec, out, workers=1)


def test_a_tiny_sweep_writes_results_csv_with_the_right_columns_and_rows(tiny):
    spec, out, res = tiny
    assert res.ran == 2 and res.skipped == 0
    assert columns(out / "results.csv") == ["sample", "frame", "rope.tension_N",
                                            "rods[0].base", *FIELDS]  # fmt: skip
    rows = read_results(out)
    assert [(r["sample"], r["frame"]) for r in rows] == [("0", "pt"), ("1", "pt")]
    for i, r in enumerate(rows):
        assert float(r["rope.tension_N"]) == spec.values[i][0]
        assert json.loads(r["rods[0].base"]) == spec.values[i][1]
        # cut short at 3 s: the run completed, the rope was not checked
        assert r["status"] == "completed" and r["verdict"] == "INCOMPLETE"
        assert r["wound_all"] == "false" and r["error"] == ""
        assert 0 < float(r["max_torque_ratio"]) < 1
        summary = json.loads((out / "runs" / f"{i}_pt" / "summary.json").read_text())
        assert summary["status"] == "completed" and summary["truncated"] is True
        assert repr(summary["max_torque_ratio"]) == r["max_torque_ratio"]
        assert not (out / "runs" / f"{i}_pt" / "log.rwlog").exists()  # logs are not kept
    assert [f.runs for f in res.rates] == [2] and res.rates[0].successes == 0
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["sweep_sha256"] == spec.sha256 and meta["samples"] == 2
    assert (out / "sweep.toml").read_text() == TINY


def test_a_rerun_skips_the_finished_runs(tiny):
    spec, out, _ = tiny
    summaries = sorted((out / "runs").glob("*/summary.json"))
    before = {p: p.stat().st_mtime_ns for p in summaries}
    csv_before = (out / "results.csv").read_text()
    res = run_sweep(load_sweep(spec.source_file), out, workers=1)
    assert res.ran == 0 and res.skipped == 2
    assert {p: p.stat().st_mtime_ns for p in summaries} == before
    assert (out / "results.csv").read_text() == csv_before


def test_one_and_two_workers_give_the_same_rows(tiny, tmp_path):
    spec, out1, _ = tiny
    res = run_sweep(spec, tmp_path / "two", workers=2)
    assert res.ran == 2
    assert (tmp_path / "two" / "results.csv").read_text() == (out1 / "results.csv").read_text()


def test_a_changed_sweep_file_is_refused(tiny, tmp_path):
    spec, out, _ = tiny
    changed = tmp_path / "sweep.toml"
    changed.write_text(TINY.replace("seed = 11", "seed = 12"))
    with pytest.raises(InvalidInputError, match="sweep file changed since"):
        run_sweep(load_sweep(changed), out, workers=1)


# --------------------------------------------------------------------------- without simulating
FAST = TINY.replace("samples = 2", "samples = 3").replace('["pt"]', '["fs", "pt"]')


@pytest.fixture
def fake_simulate(monkeypatch):
    """``simulate`` replaced (in-process runs): sample 1 with PT raises, sample 2 with FS fails
    its pre-flight, the others complete; the calls are counted."""
    calls = []

    def fake(scenario, frame, log_path, t_end_s):
        calls.append((scenario.rope.tension_N, frame))
        tension = [s.rope.tension_N for s in fake.spec.scenarios]
        sample = tension.index(scenario.rope.tension_N)
        if (sample, frame) == (1, "pt"):
            raise ZeroDivisionError("a bug in one run")
        if (sample, frame) == (2, "fs"):
            check = Check("reach", False, 1.2, 1.0, "m", "out of reach")
            raise PreflightError(PreflightReport((check,)))

        class Result:
            summary = RunSummary(status="completed", frame=frame, verdict="PASS", wound_all=True,
                                 max_torque_ratio=0.5)  # fmt: skip

        return Result()

    monkeypatch.setattr(runner_module, "simulate", fake)
    fake.calls = calls
    return fake


def test_a_run_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path, fake_simulate):
    (tmp_path / "sweep.toml").write_text(FAST)
    spec = fake_simulate.spec = load_sweep(tmp_path / "sweep.toml")
    res = run_sweep(spec, tmp_path / "out", workers=1)
    assert res.ran == 6 and len(fake_simulate.calls) == 6
    by = {(r["sample"], r["frame"]): r for r in res.rows}
    assert by[("1", "pt")]["status"] == "error"
    assert by[("1", "pt")]["error"] == "ZeroDivisionError: a bug in one run"
    assert "ZeroDivisionError" in (tmp_path / "out/runs/1_pt/error.txt").read_text()
    assert by[("2", "fs")]["status"] == "preflight_failed"
    assert "reach: out of reach" in by[("2", "fs")]["error"]
    assert by[("2", "pt")]["status"] == "completed" and by[("2", "pt")]["wound_all"] == "true"
    fs, pt = res.rates
    assert (fs.successes, fs.errors, pt.successes, pt.errors) == (2, 1, 2, 1)


def test_a_killed_sweep_resumes_with_the_missing_and_half_written_runs(tmp_path, fake_simulate):
    (tmp_path / "sweep.toml").write_text(FAST)
    spec = fake_simulate.spec = load_sweep(tmp_path / "sweep.toml")
    out = tmp_path / "out"
    run_sweep(spec, out, workers=1)
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    # killed after 3 runs, in the middle of writing the 4th row
    (out / "results.csv").write_text("".join(lines[:4]) + lines[4][:10])
    fake_simulate.calls.clear()
    res = run_sweep(spec, out, workers=1)
    assert res.skipped == 3 and res.ran == 3 and len(fake_simulate.calls) == 3
    assert "".join(lines) == (out / "results.csv").read_text()  # complete again, in order


def test_the_command_prints_the_success_rate_per_frame(tmp_path, fake_simulate, capsys):
    (tmp_path / "sweep.toml").write_text(FAST)
    fake_simulate.spec = load_sweep(tmp_path / "sweep.toml")
    code = main(["sweep", str(tmp_path / "sweep.toml"), "--out", str(tmp_path / "o"),
                 "--workers", "1", "--no-progress"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == EXIT_OK
    assert "fs: 2/3 = 66.7 % (95 % CI 20.8-93.9 %), 1 error" in out
    assert "ran 6 runs, skipped 0" in out


def test_a_changed_scenario_is_refused(tmp_path, fake_simulate):
    cell = (
        "[path]\npoints = [[0.5, 0.2, -0.1], [0.55, 0.2, -0.1], [0.6, 0.22, -0.1], "
        "[0.65, 0.25, -0.1]]\n[[rods]]\nbase = [0.6, 0.3, -0.3]\naxis = [0, 0, 1]\n"
        "length_m = 0.3\nradius_m = 0.015\n[rope]\nspool_radius_m = 0.03\n"
    )
    (tmp_path / "cell.toml").write_text(cell)
    (tmp_path / "sweep.toml").write_text(
        'scenario = "cell.toml"\nsamples = 2\nseed = 1\nframes = ["fs"]\n[vary]\n'
        '"rope.tension_N" = { uniform = [4.0, 6.0] }\n'
    )
    spec = fake_simulate.spec = load_sweep(tmp_path / "sweep.toml")
    assert run_sweep(spec, tmp_path / "out", workers=1).ran == 2
    (tmp_path / "cell.toml").write_text(cell.replace("0.03", "0.035"))
    with pytest.raises(InvalidInputError, match="scenario changed since"):
        run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "out", workers=1)
