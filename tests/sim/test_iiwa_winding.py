"""Acceptance on the LBR iiwa (issue 16): the shipped three-rod scenario with ``[robot] model =
"iiwa14"`` (the issue's case) and ``"iiwa7"`` winds with both frames.

The run must complete on the path (max path distance <= 1 mm), wind every rod, pass every
check of its verdict, and stay inside the arm's own limits, read here from the shared data
file (not from the code under test): the joint angles from the log against its +-170/120/175
deg, the joint speeds against its velocity limits.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ropewind.sim.closed_loop import simulate
from ropewind.sim.scenario import default_scenario

MAX_PATH_DISTANCE_MM = 1.0
SHARED = Path("/work/shared/data/iiwa.json")
_here = Path(__file__).resolve().parents[3] / "shared" / "data" / "iiwa.json"
DATA = json.loads((_here if _here.is_file() else SHARED).read_text())
KEYS = {"iiwa14": "iiwa14_R820", "iiwa7": "iiwa7_R800"}


@pytest.fixture(
    scope="module",
    params=[(m, fr) for m in KEYS for fr in ("fs", "pt")],
    ids=lambda p: f"{p[0]}-{p[1]}",
)
def run(request):
    model, frame = request.param
    sc = default_scenario().with_frame(frame)
    sc = sc.replace(robot=dataclasses.replace(sc.robot, model=model))
    return sc, simulate(sc)


@pytest.mark.slow
def test_completes_on_the_path_and_winds_every_rod(run):
    sc, res = run
    s = res.summary
    assert s["status"] == "completed", (s["status"], s.get("abort_reason"), s.get("abort_time_s"))
    assert not s["truncated"] and s["frame"] == sc.orientation.frame
    assert s["max_path_distance_mm"] <= MAX_PATH_DISTANCE_MM
    rods = {r["name"]: r for r in s["rods"]}
    assert set(rods) == {r.name for r in sc.rods}
    for r in rods.values():
        assert r["wound"] and not r["reasons"], r
        assert r["wrap_deg"] >= r["min_wrap_deg"] and r["snag_s"] == 0.0 and not r["slid_off"]
    assert s["wound_all"] is True
    assert s["verdict"] == "PASS", [c for c in s["checks"] if c.get("passed") is False]


@pytest.mark.slow
def test_stays_inside_its_own_limits(run):
    sc, res = run
    data = DATA[KEYS[sc.robot.model]]
    q_lim = np.radians(data["joint_limits_deg"])
    dq_lim = np.radians(data["velocity_limits_deg_s"])
    q = np.asarray(res["q"])
    dq = np.asarray(res["dq"])
    margin_deg = np.degrees(np.min(q_lim - np.abs(q)))
    assert margin_deg > sc.safety.joint_position_margin_deg
    assert np.max(np.abs(dq) / dq_lim) < sc.safety.joint_velocity_ratio
    # the summary's figures are those of the iiwa's limits (joints 1-7)
    assert res.summary["min_joint_limit_margin_deg"] == pytest.approx(margin_deg, abs=1e-6)
