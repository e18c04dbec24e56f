"""The planner (plan = "rods"): scenario keys, refusals with reasons, proved plans that run."""

import math

import numpy as np
import pytest

from ropewind.cli import main
from ropewind.exceptions import InvalidInputError, ScenarioError
from ropewind.sim.closed_loop import simulate
from ropewind.sim.planner import PlanRefused, plan_rods, resolve_plan
from ropewind.sim.preflight import predict_winding, preflight
from ropewind.sim.scenario import Scenario, default_scenario
from ropewind.sim.setup import PlannedApproach, build_path, build_setup, plan_approach

TABLE_Z = -0.3105


def _rod(name, base, axis=(0.0, 0.0, 1.0), length=0.30, **kw):
    return {"name": name, "base": list(base), "axis": list(axis), "length_m": length,
            "radius_m": 0.015, **kw}  # fmt: skip


def _scenario(rods, anchor=(0.43, 0.44, -0.16), **path) -> Scenario:
    return Scenario.from_dict(
        {
            "name": "planned",
            "path": {"plan": "rods", **path},
            "rods": rods,
            "rope": {"anchor": list(anchor)},
        }  # fmt: skip
    )


# --------------------------------------------------------------------------- keys
def test_plan_keys_are_validated():
    d = default_scenario(check_files=False).to_dict()
    with pytest.raises(ScenarioError, match=r"rods\[0\]\.direction.*planner only"):
        Scenario.from_dict({**d, "rods": [{**d["rods"][0], "direction": "ccw"}]},
                           check_files=False)  # fmt: skip
    with pytest.raises(ScenarioError, match=r"path\.loop_radius_m.*planner only"):
        Scenario.from_dict({**d, "path": {**d["path"], "loop_radius_m": 0.08}},
                           check_files=False)  # fmt: skip
    with pytest.raises(ScenarioError, match=r"path\.plan.*did you mean 'rods'"):
        _scenario([_rod("A", (0.45, 0.3, TABLE_Z))], plan="rodz")
    with pytest.raises(ScenarioError, match=r"rods\[0\]\.wind_height_m.*not on the rod"):
        _scenario([_rod("A", (0.45, 0.3, TABLE_Z), wind_height_m=0.5)])
    with pytest.raises(ScenarioError, match=r"rods\[0\]\.direction.*Allowed: 'ccw', 'cw'"):
        _scenario([_rod("A", (0.45, 0.3, TABLE_Z), direction="left")])
    with pytest.raises(ScenarioError, match=r"path.*exactly one of"):
        Scenario.from_dict({"path": {"plan": "rods", "points": [[0, 0, 0]] * 3},
                            "rods": [_rod("A", (0.45, 0.3, TABLE_Z))]})  # fmt: skip
    sc = _scenario(
        [_rod("A", (0.45, 0.3, TABLE_Z), direction="cw", wind_height_m=0.15)],
        loop_radius_m=0.08,
        clearance_m=0.02,
        wrap_margin_deg=45.0,
        pitch_m=0.01,
    )
    assert (sc.path.source, sc.rods[0].direction, sc.path.pitch_m) == ("plan", "cw", 0.01)
    assert Scenario.from_dict(sc.to_dict()) == sc  # round trip


def test_an_unplanned_path_is_not_built_silently():
    sc = _scenario([_rod("A", (0.45, 0.3, TABLE_Z))])
    with pytest.raises(InvalidInputError, match="not planned yet"):
        build_path(sc)


# --------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    "rods, kw, words",
    [
        ([_rod("FAR", (1.3, 0.3, TABLE_Z))], {}, ["rod FAR", "from the shoulder", "reaches"]),
        (
            [_rod("A", (0.45, 0.10, TABLE_Z)), _rod("B", (0.45, 0.15, TABLE_Z))],
            {},
            ["rods A and B", "mm apart", "the spool needs 90 mm"],
        ),
        ([_rod("S", (0.45, 0.3, TABLE_Z), length=0.08)], {}, ["rod S", "mm long"]),
        (
            [_rod("A", (0.45, 0.3, TABLE_Z))],
            {"loop_radius_m": 0.05},
            ["rod A", "loop_radius_m 0.05", "clearance_m"],
        ),
        (
            [_rod("LOW", (0.45, 0.3, TABLE_Z), wind_height_m=0.02)],
            {},
            ["rod LOW", "wind_height_m 0.02"],
        ),
    ],
)
def test_a_layout_that_cannot_be_wound_is_refused_with_the_reason(rods, kw, words):
    sc = _scenario(rods, **kw)
    with pytest.raises(PlanRefused) as e:
        plan_rods(sc)
    for w in words:
        assert w in e.value.reason
    assert isinstance(e.value, InvalidInputError)  # bad input: the command line exits 2


def test_refusal_exits_2_with_one_paragraph(tmp_path, capsys):
    f = tmp_path / "far.toml"
    f.write_text(
        'name = "far"\n[path]\nplan = "rods"\n[[rods]]\nname = "FAR"\nbase = [1.3, 0.3, -0.3105]\n'
        "axis = [0.0, 0.0, 1.0]\nlength_m = 0.3\nradius_m = 0.015\n"
    )
    assert main(["plan", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "rod FAR" in err and "reaches" in err
    assert main(["simulate", str(f), "--out", str(tmp_path / "s")]) == 2


def test_random_layouts_plan_or_refuse_never_crash():
    """Property: any layout of 1-3 rods, vertical, horizontal or tilted, anywhere around the arm,
    is either planned (and then passes the pre-flight, re-run here independently) or refused
    with a reason; nothing else is raised."""
    rng = np.random.default_rng(7)
    outcomes = []
    for _ in range(8):
        n = int(rng.integers(1, 3))
        rods = []
        for k in range(n):
            ang = rng.uniform(-math.pi, math.pi)
            dist = rng.uniform(0.35, 0.75)
            tilt = rng.choice([0.0, 30.0, 45.0, 90.0, 135.0, 180.0])  # 180: hanging from above
            az = rng.uniform(-math.pi, math.pi)
            axis = [
                math.sin(math.radians(tilt)) * math.cos(az),
                math.sin(math.radians(tilt)) * math.sin(az),
                math.cos(math.radians(tilt)),
            ]
            z0 = TABLE_Z + 0.05 if tilt <= 90.0 else 0.25  # a rod pointing down hangs
            rods.append(_rod(f"R{k}", (dist * math.cos(ang), dist * math.sin(ang), z0),
                             axis, length=float(rng.uniform(0.15, 0.35))))  # fmt: skip
        sc = _scenario(rods, anchor=(0.4, 0.0, -0.15))
        try:
            plan = plan_rods(sc)
        except PlanRefused as e:
            assert e.reason and ("rod" in e.reason or "path" in e.reason or "FS" in e.reason)
            outcomes.append("refused: " + e.reason[:90])
            continue
        assert preflight(build_setup(plan.scenario)).ok  # the run's own pre-flight, again
        outcomes.append("planned")
    assert len(outcomes) == 8  # every layout came out one way or the other
    print(outcomes)


# --------------------------------------------------------------------------- proved plans
def _check_plan(plan, sc):
    for rp, rod in zip(plan.rods, sc.rods, strict=True):
        assert rp.predicted_wrap_deg >= 360.0 * rod.turns + sc.path.wrap_margin_deg
        assert rp.clearance_mm >= 1e3 * sc.path.clearance_m
        if rod.direction is not None:
            assert rp.direction == rod.direction
    assert plan.table_clearance_mm >= 1e3 * sc.path.clearance_m
    assert all(rep.ok for rep in plan.preflight.values())


def test_figure_eight_of_two_upright_rods_winds_with_both_frames():
    """Two upright rods wound in opposite senses (a figure eight, the crossed belt between
    them), planned and proved for FS and PT, then simulated in closed loop with each."""
    sc = _scenario([_rod("A", (0.45, 0.25, TABLE_Z), direction="ccw"),
                    _rod("B", (0.45, -0.25, TABLE_Z), direction="cw")])  # fmt: skip
    plan = plan_rods(sc, frames=("fs", "pt"))
    _check_plan(plan, sc)
    for fr in ("fs", "pt"):
        s = simulate(plan.scenario, frame=fr).summary
        assert s["verdict"] == "PASS", s["checks"]
        assert s["max_path_distance_mm"] <= 1.0
        assert all(r["wound"] for r in s["rods"])


def test_resolve_plan_is_deterministic_and_leaves_other_scenarios_alone():
    sc = default_scenario()
    assert resolve_plan(sc) is sc
    rods = _scenario([_rod("A", (0.45, 0.3, TABLE_Z), turns=2)], anchor=(0.43, 0.5, -0.16))
    a, b = resolve_plan(rods), resolve_plan(rods)
    np.testing.assert_array_equal(a.path.points, b.path.points)
    assert a.path.source == "points" and a.rods[0].direction is None


def test_plan_command_writes_points_that_run_as_a_points_file(tmp_path, capsys):
    f = tmp_path / "one.toml"
    f.write_text(
        'name = "one"\n[path]\nplan = "rods"\n[[rods]]\nname = "A"\nbase = [0.45, 0.3, -0.3105]\n'
        'axis = [0.0, 0.0, 1.0]\nlength_m = 0.3\nradius_m = 0.015\nturns = 2\ndirection = "cw"\n'
        "[rope]\nanchor = [0.43, 0.5, -0.16]\n"
    )
    out = tmp_path / "o"
    assert main(["plan", str(f), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "plan per rod" in text and "cw" in text
    for name in ("points.csv", "plan.png", "plan.json"):
        assert (out / name).is_file()
    # points.csv as points_file: the same path
    g = tmp_path / "edit.toml"
    g.write_text(
        f'name = "edit"\n[path]\npoints_file = "{out / "points.csv"}"\n[[rods]]\nname = "A"\n'
        "base = [0.45, 0.3, -0.3105]\naxis = [0.0, 0.0, 1.0]\nlength_m = 0.3\nradius_m = 0.015\n"
        "turns = 2\n[rope]\nanchor = [0.43, 0.5, -0.16]\n"
    )
    from ropewind.sim.scenario import load_scenario

    edited = build_path(load_scenario(g))
    planned = resolve_plan(load_scenario(f))
    th = np.linspace(0, 1, 500)
    np.testing.assert_allclose(edited(th), build_path(planned)(th), atol=2e-6)  # 1 µm CSV


def test_simulate_command_plans_a_rods_scenario(tmp_path, capsys):
    """`ropewind simulate` takes a plan = "rods" scenario directly: it plans the path for the
    frame it runs (cut short here: exit 3, the run is incomplete, and it says so)."""
    f = tmp_path / "one.toml"
    f.write_text(
        'name = "one"\n[path]\nplan = "rods"\n[[rods]]\nname = "A"\nbase = [0.45, 0.3, -0.3105]\n'
        "axis = [0.0, 0.0, 1.0]\nlength_m = 0.3\nradius_m = 0.015\n"
        "[rope]\nanchor = [0.43, 0.5, -0.16]\n"
    )
    rc = main(["simulate", str(f), "--out", str(tmp_path / "s"), "--t-end", "1.0"])
    out = capsys.readouterr().out
    assert rc == 3
    assert "planning the path from 1 rod (FS)" in out
    assert (tmp_path / "s" / "summary.json").is_file()


def test_the_approach_is_predicted_from_the_initial_configuration():
    """The rope prediction starts where the run starts: the planned approach runs from the TCP
    at q_init to the path start before t_traversal_s, and a rope that the approach winds the
    wrong way round a rod costs the prediction that wrap."""
    setup = build_setup(default_scenario())
    ap = plan_approach(setup)
    np.testing.assert_allclose(ap.position[0], setup.robot.fk(setup.q_init)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(ap.position[-1], setup.curve(0.0), atol=2e-4)
    assert np.all(np.diff(ap.t) > 0) and ap.t[-1] < setup.scenario.motion.t_traversal_s
    np.testing.assert_allclose(np.linalg.norm(ap.spool_axis, axis=1), 1.0, atol=1e-12)
    # a synthetic layout: the traversal winds rod A 2 turns counter-clockwise; an approach
    # that first circles it once clockwise leaves ~one turn less on it
    sc = _scenario([_rod("A", (0.45, 0.3, TABLE_Z))], anchor=(0.75, 0.3, -0.16))
    t = np.linspace(0.0, 20.0, 4001)
    ang = 2 * np.pi * 2.0 * t / 20.0
    P = np.c_[0.45 + 0.08 * np.cos(ang), 0.3 + 0.08 * np.sin(ang), np.full_like(t, -0.16)]
    B = np.tile([0.0, 0.0, -1.0], (t.size, 1))
    spool = type("S", (), {"position": P, "spool_axis_desired": B})
    traversal = type("T", (), {"t": t, "spool": spool})
    t_ap = np.linspace(0.0, 4.9, 981)
    back = -2 * np.pi * 1.1 * t_ap / 4.9
    P_ap = np.c_[0.45 + 0.08 * np.cos(back), 0.3 + 0.08 * np.sin(back), np.full_like(t_ap, -0.16)]
    approach = PlannedApproach(t_ap, P_ap, np.tile([0.0, 0.0, -1.0], (t_ap.size, 1)))
    plain = predict_winding(sc, traversal).rods[0].final_wrap_deg
    after = predict_winding(sc, traversal, approach).rods[0].final_wrap_deg
    assert plain > 450.0
    assert plain - after > 300.0


def test_the_planner_knows_the_arm_it_plans_for():
    """The same figure eight planned for the iiwa 14, proved with its own limits; and its reach
    is its own (upper arm 0.42 m, forearm 0.40 m: 0.82 m with the elbow 10° from stretched,
    the LWR's 0.79 m)."""
    rods = [_rod("A", (0.45, 0.25, TABLE_Z), direction="ccw"),
            _rod("B", (0.45, -0.25, TABLE_Z), direction="cw")]  # fmt: skip
    d = {"name": "iiwa", "robot": {"model": "iiwa14"}, "path": {"plan": "rods"}, "rods": rods,
         "rope": {"anchor": [0.43, 0.44, -0.16]}}  # fmt: skip
    plan = plan_rods(Scenario.from_dict(d))
    assert plan.preflight["fs"].ok and plan.scenario.robot.model == "iiwa14"
    far = [_rod("FAR", (1.3, 0.0, TABLE_Z))]
    with pytest.raises(PlanRefused, match="rod FAR.*the arm reaches 0.787 m"):
        plan_rods(_scenario(far))
    with pytest.raises(PlanRefused, match="rod FAR.*the arm reaches 0.817 m"):
        plan_rods(Scenario.from_dict({**d, "rods": far}))


def test_a_hanging_rod_is_refused_with_a_reason_not_a_crash():
    """A rod hanging from above (its free end down): the rope-plane prior points the spool up,
    which the inclination clamp cannot keep; planned, it is refused with the pre-flight's
    reasons (once a division by zero in the prior)."""
    sc = _scenario([_rod("UP", (0.5, 0.0, 0.25), (0.0, 0.0, -1.0), length=0.35)],
                   anchor=(0.4, 0.2, 0.05))  # fmt: skip
    with pytest.raises(PlanRefused) as e:
        plan_rods(sc)
    assert "pre-flight" in e.value.reason or "unreachable" in e.value.reason
