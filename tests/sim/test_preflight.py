"""Pre-flight: the default cell passes; a bad cell is refused before anything moves."""

import dataclasses

import numpy as np
import pytest

from ropewind.sim.closed_loop import simulate
from ropewind.sim.preflight import PreflightError, preflight, segment_distance
from ropewind.sim.scenario import Rod, default_scenario
from ropewind.sim.setup import build_setup


def test_segment_distance_known_cases():
    # skew perpendicular segments 1 apart
    assert segment_distance([0, 0, 0], [1, 0, 0], [0.5, -1, 1], [0.5, 1, 1]) == pytest.approx(1.0)
    # parallel, overlapping, 2 apart
    assert segment_distance([0, 0, 0], [1, 0, 0], [0.2, 2, 0], [3, 2, 0]) == pytest.approx(2.0)
    # collinear, gap of 0.5 between the ends
    assert segment_distance([0, 0, 0], [1, 0, 0], [1.5, 0, 0], [2, 0, 0]) == pytest.approx(0.5)
    # crossing
    assert segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0]) == pytest.approx(0.0)


@pytest.fixture(scope="module")
def setup():
    return build_setup(default_scenario().with_frame("pt"))


def test_default_cell_passes(setup):
    report = preflight(setup)
    assert report.ok, [c for c in report.checks if not c.passed]
    names = {c.name for c in report.checks}
    assert {"joint_limit_margin", "wrist_singularity_margin", "feasible_neighbourhood",
            "planned_torque_ratio", "planned_velocity_ratio", "spool_clearance_A",
            "rods_A_B", "rod_C_vs_base"} <= names  # fmt: skip


def test_rod_in_the_spool_s_way_and_crossing_rods_are_refused(setup):
    sc = setup.scenario
    # A rod through the loop around rod A: the spool would hit it; it also crosses rod A.
    blocker = Rod(name="X", base=np.array([0.37, 0.30, -0.20]), axis=np.array([1.0, 0.0, 0.0]),
                  length_m=0.2, radius_m=0.01, turns=0.0)  # fmt: skip
    bad = dataclasses.replace(setup, scenario=sc.replace(rods=(*sc.rods, blocker)))
    report = preflight(bad)
    failed = {c.name for c in report.checks if not c.passed}
    assert "spool_clearance_X" in failed
    assert "rods_A_X" in failed
    with pytest.raises(PreflightError, match="spool_clearance_X"):
        from ropewind.sim.closed_loop import run

        run(bad, t_end_s=0.1)


def test_summary_carries_the_preflight():
    res = simulate(default_scenario(), frame="pt", t_end_s=0.5)
    assert res.summary["preflight"]["ok"] is True
    assert len(res.summary["preflight"]["checks"]) >= 10


def _law(rope_plane: bool, frame: str = "pt"):
    sc = default_scenario().with_frame(frame)
    return sc.replace(orientation=dataclasses.replace(sc.orientation, rope_plane=rope_plane))


def test_the_winding_is_predicted_per_rod(setup):
    """Default cell, rope-plane law: a blocking winding check per rod, each predicted wound
    with a wrap at least what the rod needs; the prediction is in the report's extras."""
    report = preflight(setup)
    wind = [c for c in report.checks if c.name.startswith("winding_")]
    assert [c.name for c in wind] == [f"winding_{r.name}" for r in setup.scenario.rods]
    for c, rod in zip(wind, setup.scenario.rods, strict=True):
        assert c.passed and c.blocking
        assert c.value >= 360.0 * rod.turns  # predicted wrap [deg]
        assert "margin" in c.detail
    assert report.extras["winding"]["rods"][0]["name"] == "A"


def test_thesis_law_prediction_is_reported_not_blocking():
    """rope_plane = false (the thesis' law): its rope leaves the spool out of plane, the
    prediction says so rod by rod, and the run is not refused for it (the law is kept to
    reproduce the thesis; the run's rope check gives the verdict)."""
    report = preflight(build_setup(_law(False)))
    wind = [c for c in report.checks if c.name.startswith("winding_")]
    assert wind and all(not c.blocking for c in wind)
    assert any(not c.passed and "snag" in c.detail for c in wind)
    assert report.ok  # every blocking check passed
    d = {c["name"]: c for c in report.to_dict()["checks"]}
    assert d["winding_A"]["blocking"] is False and d["joint_limit_margin"]["blocking"] is True


def test_a_winding_predicted_short_is_refused():
    sc = default_scenario().with_frame("pt")
    rods = tuple(dataclasses.replace(r, turns=3.0) if r.name == "B" else r for r in sc.rods)
    report = preflight(build_setup(sc.replace(rods=rods)))
    bad = [c for c in report.checks if not c.passed]
    assert [c.name for c in bad] == ["winding_B"]
    assert "short by" in bad[0].detail and "of 1080 deg" in bad[0].detail
    assert not report.ok
    with pytest.raises(PreflightError, match="winding_B"):
        raise PreflightError(report)
