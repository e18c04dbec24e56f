"""The rope check wired into the simulation: summary keys, and the same verdict from the log."""

import json

import pytest

from ropewind.cli import EXIT_INCOMPLETE, main
from ropewind.report import summary_verdict
from ropewind.sim.closed_loop import simulate
from ropewind.sim.rope_check import check_rope_log, rope_summary
from ropewind.sim.scenario import default_scenario


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    log = tmp_path_factory.mktemp("rope") / "log.rwlog"
    return simulate(default_scenario(), frame="pt", log_path=log, t_end_s=12.0), log


def test_summary_has_rope_verdict(run):
    res, _ = run
    rods = res.summary["rods"]
    assert [r["name"] for r in rods] == ["A", "B", "C"]
    assert set(rods[0]) == {"name", "wrap_deg", "turns_required", "wound", "min_wrap_deg",
                            "snag_s", "snag_intervals", "slid_off", "reasons"}  # fmt: skip
    assert rods[2]["reasons"] == ["short by 360 deg (0 of 360 deg)"]
    assert rods[0]["wrap_deg"] > 90.0  # 12 s in, the rope is well around rod A
    assert rods[2]["wrap_deg"] == 0.0  # and has not reached rod C
    assert all(len(iv) == 2 and iv[0] <= iv[1] for iv in res.summary["snag_intervals"])


def test_summary_has_the_verdict_of_a_truncated_run(run):
    """12 s of a ~56 s winding: the rope is not judged (n/a), the verdict is INCOMPLETE."""
    res, _ = run
    s = res.summary
    assert s["truncated"] is True and s["verdict"] == "INCOMPLETE" and s["wound_all"] is False
    assert all(set(c) == {"name", "key", "value", "limit", "passed", "note"} for c in s["checks"])
    by_key = {c["key"]: c for c in s["checks"]}
    assert [by_key[f"rope.{n}"]["passed"] for n in "ABC"] == [None, None, None]
    assert by_key["rope.A"]["value"] == s["rods"][0]["wrap_deg"]
    assert by_key["final_theta"]["passed"] is None and by_key["status"]["passed"] is True
    # the one definition of the verdict: recomputing it from the summary gives the same
    assert summary_verdict(s) == {k: s[k] for k in ("verdict", "wound_all", "checks")}
    # judged as a whole run, the same summary fails: rods B and C are not wound yet
    whole = summary_verdict(s, truncated=False)
    assert whole["verdict"] == "FAIL"
    assert {c["key"] for c in whole["checks"] if c["passed"] is False} >= {"rope.B", "rope.C"}


def test_check_of_the_log_agrees_with_the_summary(run):
    res, log = run
    again = rope_summary(check_rope_log(log), default_scenario().rods)
    assert again["rods"] == res.summary["rods"]
    assert again["snag_intervals"] == res.summary["snag_intervals"]


def test_cli_check_rope(run, capsys):
    res, log = run
    code = main(["check-rope", str(log), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "geometric" and out["valid"] is True
    # the run was cut short at 12 s (--t-end): not judged, although B and C have no rope yet
    assert code == EXIT_INCOMPLETE and out["verdict"] == "INCOMPLETE"
    assert out["log"] == {"complete": True, "rows": res.signals["t"].size, "t_first_s": 0.0,
                          "t_last_s": float(res.signals["t"][-1]), "truncated": True}  # fmt: skip
    assert main(["check-rope", str(log.parent / "missing.rwlog")]) == 2


def test_cli_check_rope_render_needs_mujoco_and_valid_times(run, capsys):
    _, log = run
    assert main(["check-rope", str(log), "--render", str(log.parent / "r")]) == 2
    assert "--method mujoco" in capsys.readouterr().err
    code = main(["check-rope", str(log), "--method", "mujoco", "--render", str(log.parent / "r"),
                 "--render-times", "1,x"])  # fmt: skip
    assert code == 2 and "--render-times" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_check_rope_mujoco_prints_gates_and_renders(run, capsys):
    _, log = run
    out_dir = log.parent / "render"
    main(["check-rope", str(log), "--method", "mujoco", "--render", str(out_dir),
          "--render-times", "4,11"])  # fmt: skip
    text = capsys.readouterr().out
    assert "gate edge_strain_max" in text and "physics result" in text
    pngs = sorted(out_dir.glob("rope_t*.png"))
    assert len(pngs) == 2 and all(p.stat().st_size > 5000 for p in pngs)
