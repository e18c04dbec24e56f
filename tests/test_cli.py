"""The command line as a user meets it: help texts with units and defaults, exit codes
(0 success, 1 failed run or check, 2 bad input), one-paragraph errors, ``plan`` before any
simulation, ``view`` serving a page on 127.0.0.1."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from ropewind import cli

SHIPPED = Path(cli.__file__).parent / "scenarios"
VIEW_START_TIMEOUT_S = 60.0


def _subparsers(parser):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a.choices
    raise AssertionError("no sub-commands")


def test_every_option_documents_its_default_and_unit():
    parser = cli.build_parser()
    subs = _subparsers(parser)
    assert set(subs) == {
        "run",
        "simulate",
        "plan",
        "view",
        "check-rope",
        "demo",
        "execute",
        "sim-server",
        "sweep",
    }
    for name, sp in subs.items():
        for a in sp._actions:
            if isinstance(a, argparse._HelpAction) or not a.option_strings:
                continue
            assert a.help and "default" in a.help, f"{name} {a.option_strings}: no default"
            if a.type in (float, int) or getattr(a.type, "__name__", "") in (
                "_positive_float",
                "_port",
                "_jobs",
            ):
                counts = ("port", "jobs", "workers", "arrows", "animation_frames")
                assert "[" in a.help or a.dest in counts, (
                    f"{name} {a.option_strings}: no unit"
                )
    text = parser.format_help()
    assert "exit codes" in text and "run" in text and "plan" in text


@pytest.mark.parametrize("command", ["run", "simulate", "plan", "view", "demo"])
def test_help_of_each_command(command, capsys):
    assert cli.main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "default" in out
    if command in ("run", "simulate"):
        assert "--t-end S" in out and "[s]" in out


def test_no_command_prints_help_and_exits_2(capsys):
    assert cli.main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def _one_paragraph(err: str) -> None:
    assert err.startswith("ropewind: ")
    assert "Traceback" not in err
    assert "\n\n" not in err.strip()


def test_missing_scenario_is_bad_input(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    assert cli.main(["simulate", str(missing), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    _one_paragraph(err)
    assert "nope.toml" in err.replace("\n", "")


def test_misspelled_scenario_key_is_bad_input(tmp_path, capsys):
    text = (SHIPPED / "three_rods.toml").read_text().replace("tension_N", "tension_n")
    (tmp_path / "three_rods_teach.csv").write_text((SHIPPED / "three_rods_teach.csv").read_text())
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    _one_paragraph(err)
    assert "rope.tension_n" in err and "did you mean" in err


def test_debug_shows_the_traceback(tmp_path):
    from ropewind.exceptions import ScenarioError

    with pytest.raises(ScenarioError):
        cli.main(["--debug", "simulate", str(tmp_path / "nope.toml")])
    with pytest.raises(ScenarioError):
        cli.main(["simulate", str(tmp_path / "nope.toml"), "--debug"])


def test_usage_error_exits_2(capsys):
    assert cli.main(["run", "--t-end", "-1"]) == 2
    assert "--t-end" in capsys.readouterr().err


def test_demo():
    assert cli.main(["demo"]) == 0


def _demo_vector(out: str, label: str) -> np.ndarray:
    line = next(ln for ln in out.splitlines() if ln.startswith(label))
    return np.array(line.split("[", 2)[-1].strip("[] ").split(), dtype=float)


@pytest.mark.parametrize(
    ("model", "name"),
    [
        ("lwr4", "KUKA LWR IV+"),
        ("iiwa7", "KUKA LBR iiwa 7 R800"),
        ("iiwa14", "KUKA LBR iiwa 14 R820"),
    ],
)
def test_demo_robot(model, name, capsys):
    """``demo --robot`` prints that model: its name, and g(q) of its own dynamics (the iiwa 14
    is heavier than the LWR: |g2| larger), with IK(FK(q)) = q."""
    from ropewind.robot import robot_model

    assert cli.main(["demo", "--robot", model, "--tool-offset", "0.05"]) == 0
    out = capsys.readouterr().out
    assert f"- {name} (tool offset 0.050 m)" in out
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    g = robot_model(model, tool_offset=0.05).gravity(q)
    np.testing.assert_allclose(_demo_vector(out, "gravity g(q)"), g, atol=1e-4)  # printed 4 dp
    err = float(out.split("|IK(FK(q)) - q|    =")[1].split()[0])
    assert err < 1e-9


def test_demo_robot_names_are_the_models():
    from ropewind.cli_parser import ROBOT_MODEL_NAMES
    from ropewind.robot import ROBOT_MODELS

    assert ROBOT_MODEL_NAMES == tuple(ROBOT_MODELS)


def test_demo_unknown_robot_exits_2(capsys):
    assert cli.main(["demo", "--robot", "ur5"]) == 2
    assert "invalid choice: 'ur5'" in capsys.readouterr().err


# --------------------------------------------------------------------------- plan
def test_plan_teach_recording(tmp_path, capsys):
    out = tmp_path / "plan"
    code = cli.main(["plan", str(SHIPPED / "three_rods_teach.csv"), "--out", str(out)])
    text = " ".join(capsys.readouterr().out.split())  # wrapping aside
    assert code == 0, text
    assert "teach-in recording" in text and "points selected" in text
    assert "spline: C3 quartic" in text and "spool vectors (FS frame" in text
    assert "reachability: reachable" in text
    assert (out / "plan.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((out / "plan.json").read_text())
    assert summary["reachable"] is True and summary["kind"] == "teach"
    pts = np.loadtxt(out / "plan_points.csv", delimiter=",", skiprows=1)
    assert pts.shape == (summary["n_points"], 3)


def _far_csv(tmp_path):
    # a straight line from the workspace out beyond the arm's reach (~0.8 m from the shoulder)
    x = np.linspace(0.45, 1.3, 12)
    csv = tmp_path / "far.csv"
    rows = "\n".join(f"{xi:.4f},{0.05 * np.sin(4 * xi):.4f},-0.1" for xi in x)
    csv.write_text("x,y,z\n" + rows + "\n")
    return csv


def test_plan_unreachable_points(tmp_path, capsys):
    csv = _far_csv(tmp_path)
    code = cli.main(["plan", str(csv), "--frame", "pt", "--out", str(tmp_path / "p")])
    text = " ".join(capsys.readouterr().out.split())  # wrapping aside
    assert code == 1, text
    assert "points file: 12 points" in text
    assert "UNREACHABLE" in text
    summary = json.loads((tmp_path / "p" / "plan.json").read_text())
    assert summary["reachable"] is False
    # the same plan without the command line: plan.json is the plan's to_dict()
    from ropewind.sim.plan import plan_path
    from ropewind.sim.scenario import default_scenario

    plan = plan_path(csv, default_scenario().with_frame("pt"))
    assert plan.kind == "points" and plan.frame == "pt" and plan.arrows.size == 24
    assert not plan.reachable and not plan.ok and plan.reach.reason
    assert plan.to_dict() == summary
    if summary["sample_index"] is not None:
        assert f"sample {summary['sample_index']} of" in text
        assert 0.0 <= summary["theta"] <= 1.0


def test_plan_csv_kind():
    from ropewind.exceptions import InvalidInputError
    from ropewind.sim.plan import csv_kind

    assert csv_kind(SHIPPED / "three_rods_teach.csv") == "teach"
    with pytest.raises(InvalidInputError, match="file not found"):
        csv_kind(SHIPPED / "no_such.csv")


def test_plan_bad_header_is_bad_input(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("a,b,c\n1,2,3\n")
    assert cli.main(["plan", str(csv), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    _one_paragraph(err)
    assert "t,x,y,z" in err and "x,y,z" in err


def test_plan_bad_row_names_the_line(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("x,y,z\n0.5,0,0\n0.5,0.1,oops\n0.6,0,0\n")
    assert cli.main(["plan", str(csv), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    _one_paragraph(err)
    assert "line 3" in err


# --------------------------------------------------------------------------- simulate, view
@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        code = cli.main(["simulate", "--frame", "pt", "--t-end", "2.5", "--out", str(out)])
    return out, code, text.getvalue()


def test_simulate_truncated(short_log):
    """A run cut short with --t-end is incomplete (exit 3): what ran passed, but the rope
    was not checked, and the output says so instead of claiming success."""
    out, code, text = short_log
    assert code == cli.EXIT_INCOMPLETE, text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and s["frame"] == "pt"
    assert s["duration_s"] == pytest.approx(2.5, abs=0.01)
    assert s["truncated"] is True and s["verdict"] == "INCOMPLETE"
    assert (out / "figures" / "fig4_09_distance.png").is_file()
    assert "[pt] INCOMPLETE: run cut short at t = 2.5 s: the rope (rods A, B, C)" in text
    assert "not checked" in text and "PASS" not in text


# --------------------------------------------------------------------------- verdicts, exit codes
def _summary(frame="pt", rods_wound=(True, True, True), truncated=False, **changes):
    """A run summary as the simulation writes it, verdict included (no simulation)."""
    from ropewind.report import summary_verdict

    rods = [
        {"name": n, "wrap_deg": 380.0 if ok else 357.0, "turns_required": 1.0, "wound": ok,
         "min_wrap_deg": 345.0, "snag_s": 0.0 if ok else 3.2,
         "snag_intervals": [] if ok else [[18.0, 21.2]], "slid_off": False,
         "reasons": [] if ok else ["snag 3.2 s (18.00-21.20 s)"]}
        for n, ok in zip("ABC", rods_wound, strict=True)
    ]  # fmt: skip
    s = {
        "frame": frame, "status": "completed", "abort_reason": "", "duration_s": 56.0,
        "max_path_distance_mm": 0.1, "max_orientation_error_deg": 4.0, "max_torque_ratio": 0.5,
        "max_joint_velocity_ratio": 0.5, "min_joint_limit_margin_deg": 5.0, "final_theta": 1.0,
        "realtime_factor": 10.0, "rods": rods, "snag_intervals": [], "truncated": truncated,
    }  # fmt: skip
    s.update(changes)
    s.update(summary_verdict(s))
    return s


def _fake_report(tmp_path, summaries):
    from ropewind.report import FrameRun, Report, check_summary

    runs = {fr: FrameRun(fr, tmp_path / fr, tmp_path / fr / "log.rwlog", s)
            for fr, s in summaries.items()}  # fmt: skip
    return Report(tmp_path, tmp_path / "report.html", tmp_path / "summary.json", runs,
                  {fr: check_summary(s) for fr, s in summaries.items()}, 1.0,
                  any(s["truncated"] for s in summaries.values()), {})  # fmt: skip


@pytest.mark.parametrize(
    ("summaries", "code", "headline"),
    [
        ({"fs": {}, "pt": {}}, 0, "PASS: every check within its limit, every rod wound"),
        ({"fs": {}, "pt": {"rods_wound": (True, False, True)}}, 1,
         "FAIL: 1 check failed (1 rod not wound)"),
        ({"fs": {"truncated": True, "duration_s": 8.0}, "pt": {"truncated": True,
          "duration_s": 8.0}}, 3, "INCOMPLETE: run cut short at t = 8.0 s: the rope (rods A, "
         "B, C) and final ϑ* were not checked; every check that ran passed"),
        ({"fs": {"truncated": True, "duration_s": 8.0, "max_torque_ratio": 1.5},
          "pt": {"truncated": True, "duration_s": 8.0}}, 1,
         "FAIL: 1 check failed; not checked (run cut short at t = 8.0 s): the rope (rods A, B, "
         "C) and final ϑ*"),
    ],
)  # fmt: skip
def test_run_verdict_and_exit_code(summaries, code, headline, tmp_path, monkeypatch, capsys):
    import ropewind.report as report

    sums = {fr: _summary(fr, **kw) for fr, kw in summaries.items()}
    seen = {}

    def fake_run_report(*a, **k):
        seen.update(k)
        return _fake_report(tmp_path, sums)

    monkeypatch.setattr(report, "run_report", fake_run_report)
    assert cli.main(["run", "--out", str(tmp_path), "--no-progress"]) == code
    assert seen["progress"] is None  # no bar, no callback
    out = capsys.readouterr().out
    assert headline in out
    if code == 1 and "rods_wound" in summaries["pt"]:
        assert (
            "check failed: [pt] rope on rod B (357 deg): NOT wound: snag 3.2 s (18.00-21.20 s)"
            in out
        )
    if code != 0:
        assert "PASS" not in out and "all checks passed" not in out


def test_simulate_exit_code_follows_the_verdict(tmp_path, monkeypatch, capsys):
    """A completed run whose rope is not wound fails (exit 1) and names the rod and why."""
    import ropewind.plotting
    import ropewind.sim.closed_loop as closed_loop
    from ropewind.sim.closed_loop import SimulationResult

    summary = _summary("pt", rods_wound=(False, True, True))
    fake = lambda *a, **k: SimulationResult({}, summary)  # noqa: E731
    monkeypatch.setattr(closed_loop, "simulate", fake)
    monkeypatch.setattr(ropewind.plotting, "save_all", lambda *a, **k: [])
    assert cli.main(["simulate", "--frame", "pt", "--out", str(tmp_path), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "[pt] check failed: rope on rod A (357 deg): NOT wound: snag 3.2 s" in out
    assert "[pt] FAIL: 1 check failed (1 rod not wound)" in out
    summary.update(_summary("pt"))
    assert cli.main(["simulate", "--frame", "pt", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "[pt] PASS" in capsys.readouterr().out


def test_execute_exit_code_follows_the_verdict(tmp_path, monkeypatch, capsys):
    import ropewind.report as report

    s = _summary("fs", rods_wound=(True, True, False), cycles=56000, deadline_misses=0)
    monkeypatch.setattr(report, "execute_report",
                        lambda *a, **k: _fake_report(tmp_path, {"fs": s}))  # fmt: skip
    assert cli.main(["execute", "--robot", "sim", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "[fs] check failed: rope on rod C" in out and "[fs] FAIL" in out
    t = _summary("fs", truncated=True, cycles=3000, deadline_misses=0)
    monkeypatch.setattr(report, "execute_report",
                        lambda *a, **k: _fake_report(tmp_path, {"fs": t}))  # fmt: skip
    assert cli.main(["execute", "--robot", "sim", "--out", str(tmp_path)]) == 3
    assert "[fs] INCOMPLETE" in capsys.readouterr().out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_view_serves_a_page_on_localhost(short_log):
    out, *_ = short_log
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "ropewind.cli", "view", str(out / "log.rwlog"), "--no-browser",
         "--port", str(port), "--duration", "120"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
    )  # fmt: skip
    lines: list[str] = []
    announced = threading.Event()
    url = f"http://127.0.0.1:{port}"

    def _read() -> None:  # the ready line is the contract; wait for it, not for a guess
        for line in proc.stdout:
            lines.append(line)
            if url in line:
                announced.set()

    reader = threading.Thread(target=_read, daemon=True)
    reader.start()
    try:
        assert announced.wait(VIEW_START_TIMEOUT_S), "".join(lines)
        page = None
        deadline = time.monotonic() + VIEW_START_TIMEOUT_S
        while page is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(url + "/", timeout=2) as r:
                    page = r.read().decode("utf-8", "replace")
            except OSError:
                time.sleep(0.5)
        assert proc.poll() is None, "".join(lines)
        assert page is not None and "<html" in page.lower()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        reader.join(timeout=20)
    assert "Traceback" not in "".join(lines)


def test_view_missing_log_is_bad_input(tmp_path, capsys):
    assert cli.main(["view", str(tmp_path / "none.rwlog"), "--no-browser"]) == 2
    _one_paragraph(capsys.readouterr().err)


def test_run_with_an_unreachable_path_is_one_paragraph(tmp_path, capsys):
    """An error inside a worker process reaches the user as one paragraph naming the frame."""
    text = (SHIPPED / "three_rods.toml").read_text()
    far = "[[0.45, 0.0, -0.1], [0.8, 0.02, -0.1], [1.1, 0.0, -0.1], [1.4, -0.02, -0.1]]"
    text = text.replace('teach_file = "three_rods_teach.csv"', f"points = {far}")
    sc = tmp_path / "far.toml"
    sc.write_text(text)
    code = cli.main(["run", str(sc), "--out", str(tmp_path / "o"), "--t-end", "1"])
    err = capsys.readouterr().err
    assert code == 2, err
    _one_paragraph(err)
    assert "unreachable" in err and ("[fs]" in err or "[pt]" in err)
