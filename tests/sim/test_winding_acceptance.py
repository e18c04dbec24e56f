"""Acceptance: the rope really winds (the scenarios of tests/sim/scenarios/, make_scenarios.py).

* ``tilted_and_vertical`` (a vertical rod and one tilted 30 deg, one turn each) and
  ``horizontal_two_turns`` (a horizontal rod, two turns), in both orientation frames: the run
  completes on the path (max path distance <= 1 mm), every rod is wound, and the rope leaves
  the spool within the snag angle of the spool plane from the moment the spool motor is on to
  the end of the run (the rope-plane orientation law keeps the spool axis normal to it).
* ``short_of_turns`` (a rod that needs three turns, the path gives 1.7): ``ropewind simulate``
  fails (exit 1) naming rod S and by how much it falls short, whether the pre-flight refuses it
  (its ``winding_S`` prediction) or the run's rope verdict fails it.

Every figure asserted is computed from the run (summary and rope check of its signals); none is
a measured output copied in.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ropewind import cli
from ropewind.sim.closed_loop import simulate
from ropewind.sim.rope_check import check_rope_log
from ropewind.sim.scenario import load_scenario
from ropewind.winding.rope import DEFAULT_SNAG_ANGLE_DEG

SCENARIOS = Path(__file__).resolve().parent / "scenarios"
MAX_PATH_DISTANCE_MM = 1.0

WINDING = [
    pytest.param((name, fr), id=f"{name}-{fr}")
    for name in ("tilted_and_vertical", "horizontal_two_turns")
    for fr in ("fs", "pt")
]


@pytest.fixture(scope="module", params=WINDING)
def run(request, tmp_path_factory):
    """One whole simulated winding per (scenario, frame), shared by the tests below."""
    name, fr = request.param
    scenario = load_scenario(SCENARIOS / f"{name}.toml").with_frame(fr)
    log = tmp_path_factory.mktemp(f"{name}-{fr}") / "log.rwlog"
    res = simulate(scenario, log_path=log)
    return scenario, res


@pytest.mark.slow
def test_completes_on_the_path(run):
    scenario, res = run
    s = res.summary
    assert s["status"] == "completed", (s["status"], s.get("abort_reason"), s.get("abort_time_s"))
    assert not s["truncated"]
    assert s["frame"] == scenario.orientation.frame
    assert s["max_path_distance_mm"] <= MAX_PATH_DISTANCE_MM


@pytest.mark.slow
def test_every_rod_is_wound(run):
    scenario, res = run
    s = res.summary
    rods = {r["name"]: r for r in s["rods"]}
    assert set(rods) == {r.name for r in scenario.rods}
    failed = {n: r["reasons"] for n, r in rods.items() if not r["wound"] or r["reasons"]}
    assert not failed, failed
    for r in rods.values():
        assert r["wrap_deg"] >= r["min_wrap_deg"] and r["snag_s"] == 0.0 and not r["slid_off"]
    assert s["snag_intervals"] == []
    assert s["wound_all"] is True
    assert s["verdict"] == "PASS", [c for c in s["checks"] if c.get("passed") is False]


@pytest.mark.slow
def test_rope_stays_in_the_spool_plane_once_the_motor_is_on(run):
    """|angle of the leaving rope to the spool plane| < the snag angle of the check, at every
    sample from motion.t_spool_on_s (before, the rope is slack) to the end of the run."""
    scenario, res = run
    check = check_rope_log(res)  # rods and rope from the scenario in the run's header
    snag_deg = float(check.options.get("snag_angle_deg", DEFAULT_SNAG_ANGLE_DEG))
    t = np.asarray(check.t)
    on = t >= scenario.motion.t_spool_on_s
    assert on.sum() > 1000 and t[-1] >= res["t"][-1] - 0.01  # the check covers the whole run
    elev = np.abs(np.asarray(check.spool_elevation_deg)[on])
    assert np.all(np.isfinite(elev))
    k = int(np.argmax(elev))
    assert elev[k] < snag_deg, f"rope {elev[k]:.1f} deg off the spool plane at t = {t[on][k]:.2f} s"
    assert not np.any(np.asarray(check.snagging)[on]), check.snag_intervals


_SHORT = re.compile(r"rod S\b.*?short by (\d+) deg \((\d+) of (\d+) deg\)", re.S)


@pytest.mark.slow
def test_short_of_turns_fails_naming_the_rod_and_the_shortfall(tmp_path, capsys):
    scenario = load_scenario(SCENARIOS / "short_of_turns.toml")
    (rod,) = scenario.rods
    code = cli.main(["simulate", str(SCENARIOS / "short_of_turns.toml"), "--frame", "pt",
                     "--out", str(tmp_path / "out"), "--no-progress"])  # fmt: skip
    cap = capsys.readouterr()
    text = " ".join((cap.out + "\n" + cap.err).split())  # error paragraphs are wrapped
    assert code == 1, text
    m = _SHORT.search(text)
    assert m, text
    short, wrap, need = (int(g) for g in m.groups())
    assert need == round(360 * rod.turns)
    assert abs(short - (need - wrap)) <= 1  # each rounded to whole degrees
    assert short > 0
    if "pre-flight" in text:  # refused up front: the predicted winding of rod S
        assert "winding_S" in text
        assert not (tmp_path / "out" / "log.rwlog").exists()
    else:  # ran, and the rope verdict failed it
        assert "FAIL" in text
