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
