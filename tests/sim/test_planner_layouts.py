"""The planner's layout matrix (benchmarks/planner_matrix.py): every layout planned and proved
for both frames; closed-loop runs of a cross-section of them; the MuJoCo rope check on two.

The whole matrix (every layout, both frames, in closed loop) is the script's; its figures are in
docs/planner.md. Here each layout must plan (the proof is the run's own pre-flight for FS and
PT), and the closed loop of the layouts below must complete with d <= 1 mm and every rod wound
with its turns.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from ropewind.sim.closed_loop import simulate
from ropewind.sim.planner import plan_rods
from ropewind.sim.rope_check import check_rope_signals

_SPEC = importlib.util.spec_from_file_location(
    "planner_matrix", Path(__file__).resolve().parents[2] / "benchmarks" / "planner_matrix.py"
)
matrix = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(matrix)

_PLANS: dict = {}


def _plan(name: str):
    if name not in _PLANS:
        _PLANS[name] = plan_rods(matrix.scenario(name), frames=("fs", "pt"))
    return _PLANS[name]


@pytest.mark.parametrize("name", list(matrix.LAYOUTS))
def test_layout_is_planned_and_proved_for_both_frames(name):
    sc = matrix.scenario(name)
    plan = _plan(name)
    assert set(plan.preflight) == {"fs", "pt"} and all(r.ok for r in plan.preflight.values())
    for rp, rod in zip(plan.rods, sc.rods, strict=True):
        assert rp.predicted_wrap_deg >= 360.0 * rod.turns + sc.path.wrap_margin_deg
        assert rp.clearance_mm >= 1e3 * sc.path.clearance_m
        if rod.direction is not None:
            assert rp.direction == rod.direction
        if rod.wind_height_m is not None:
            assert rp.height_m == pytest.approx(rod.wind_height_m)


@pytest.mark.parametrize(
    "name, frame",
    [("horizontal-3-turns", "fs"), ("tilted-45", "pt"), ("three-rods", "pt"),
     ("different-heights", "fs"), ("five-rods", "fs")],
)  # fmt: skip
def test_layout_winds_in_closed_loop(name, frame):
    plan = _plan(name)
    s = simulate(plan.scenario, frame=frame).summary
    assert s.status == "completed"
    assert s.verdict == "PASS", s.checks
    assert s.max_path_distance_mm <= 1.0
    for r in s.rods:
        assert r.wound and r.wrap_deg >= 360.0 * r.turns_required - 15.0


@pytest.mark.parametrize("name", ["vertical-2-turns-cw", "figure-eight"])
def test_mujoco_rope_check_agrees(name):
    """The MuJoCo rope (a chain of nodes under the spool's tension) winds the same rods."""
    plan = _plan(name)
    res = simulate(plan.scenario, frame="fs")
    geo = res.summary
    mj = check_rope_signals(plan.scenario.with_frame("fs"), res.signals, method="mujoco")
    assert mj.valid
    for g, m in zip(geo.rods, mj.rods, strict=True):
        assert g.wound and m.wound
        assert abs(m.final_wrap_deg - g.wrap_deg) < 30.0
