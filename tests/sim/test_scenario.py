"""Tests of ropewind.sim.scenario: the TOML scenario file contract."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ropewind.exceptions import ScenarioError
from ropewind.sim.scenario import (
    DEFAULT_NULLSPACE_K0,
    DEFAULT_NULLSPACE_K1,
    SCHEMA,
    RopeConfig,
    Scenario,
    default_scenario,
    load_scenario,
)

FILE = "/nowhere/my_scenario.toml"  # a source file name for in-memory dicts

MINIMAL_TOML = """
[path]
points = [[0.5, 0.0, 0.0], [0.5, 0.1, 0.0], [0.6, 0.1, 0.05], [0.6, 0.2, 0.05]]

[[rods]]
name = "A"
base = [0.45, 0.30, -0.3105]
axis = [0, 0, 2]
length_m = 0.3
radius_m = 0.015
"""


def minimal() -> dict[str, Any]:
    return {
        "path": {"points": [[0.5, 0.0, 0.0], [0.5, 0.1, 0.0], [0.6, 0.1, 0.05]]},
        "rods": [
            {
                "name": "A",
                "base": [0.45, 0.3, -0.3105],
                "axis": [0, 0, 1],
                "length_m": 0.3,
                "radius_m": 0.015,
                "turns": 1,
            },
        ],
    }


def full() -> dict[str, Any]:
    d = minimal()
    d.update(
        name="full",
        robot={"model": "lwr4", "tool_offset_m": 0.05, "plant": "flexible"},
        orientation={"frame": "pt", "inclination_deg": 5.0},
        rope={"anchor": [0.3, 0.4, -0.28], "tension_N": 4.0, "spool_radius_m": 0.02},
        motion={
            "v_max_m_s": 0.1,
            "initial_offset_m": 0.02,
            "t_controller_on_s": 1.0,
            "t_spool_on_s": 1.5,
            "t_traversal_s": 3.0,
        },
        controller={"pole_tangential": -3.0, "nullspace_k0": 4.0, "nullspace_k1": 1.0},
        sim={"dt_s": 0.002},
    )
    d["path"]["select_tolerance_m"] = 0.003
    d["path"]["flatten"] = [[0, 2]]
    return d


def set_key(d: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    d = copy.deepcopy(d)
    *parents, last = dotted.replace("]", "").replace("[", ".").split(".")
    node: Any = d
    for p in parents:
        node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return d


# --------------------------------------------------------------------------- defaults
def test_minimal_file_gets_all_defaults(tmp_path: Path) -> None:
    f = tmp_path / "min.toml"
    f.write_text(MINIMAL_TOML)
    sc = load_scenario(f)
    assert sc.name == "min"  # default: the file stem
    assert sc.source_file == f.absolute() and sc.base_dir == tmp_path.absolute()
    assert (sc.robot.model, sc.robot.tool_offset_m, sc.robot.plant) == ("lwr4", 0.0, "rigid")
    assert sc.path.source == "points" and sc.path.points.shape == (4, 3)
    assert sc.path.select_tolerance_m == 0.004 and sc.path.flatten == ()
    rod = sc.rods[0]
    np.testing.assert_allclose(rod.axis, [0, 0, 1])  # normalised
    np.testing.assert_allclose(rod.tip, [0.45, 0.30, -0.0105])
    assert rod.turns == 1.0
    assert (sc.orientation.frame, sc.orientation.inclination_deg) == ("fs", 10.0)
    np.testing.assert_allclose(sc.rope.anchor, [0.43, 0.44, -0.16])
    assert (sc.rope.tension_N, sc.rope.spool_radius_m) == (6.0, 0.03)
    assert sc.rope.motor_torque_Nm == pytest.approx(0.18)
    m = sc.motion
    assert (m.v_max_m_s, m.initial_offset_m) == (0.07, 0.010)
    assert (m.t_controller_on_s, m.t_spool_on_s, m.t_traversal_s) == (2.0, 2.8, 5.0)
    c = sc.controller
    assert (c.pole_tangential, c.pole_transversal, c.pole_rotational) == (-10.0, -20.0, -10.0)
    assert c.poles_defaulted
    assert c.nullspace_k0 == DEFAULT_NULLSPACE_K0
    assert c.nullspace_k1 == pytest.approx(DEFAULT_NULLSPACE_K1) == pytest.approx(2 * 5**0.5)
    assert sc.sim.dt_s == 0.001


def test_pt_frame_defaults_poles_of_table_a5() -> None:
    sc = Scenario.from_dict(set_key(minimal(), "orientation.frame", "pt"))
    c = sc.controller
    assert (c.pole_tangential, c.pole_transversal, c.pole_rotational) == (-5.0, -12.0, -4.0)


def test_partially_given_poles_are_recorded() -> None:
    sc = Scenario.from_dict(set_key(minimal(), "controller.pole_transversal", -15))
    assert sc.controller.pole_transversal == -15.0
    assert sc.controller.defaulted_poles == frozenset({"tangential", "rotational"})
    assert not sc.controller.poles_defaulted
    pt = sc.with_frame("pt")
    assert pt.orientation.frame == "pt"
    assert (pt.controller.pole_tangential, pt.controller.pole_rotational) == (-5.0, -4.0)
    assert pt.controller.pole_transversal == -15.0  # user value stays
    assert pt.with_frame("fs") == sc


def test_k1_defaults_to_critical_damping_of_given_k0() -> None:
    sc = Scenario.from_dict(set_key(minimal(), "controller.nullspace_k0", 16.0))
    assert sc.controller.nullspace_k1 == pytest.approx(8.0)


def test_arrays_read_only_and_frozen() -> None:
    sc = Scenario.from_dict(full())
    for arr in (sc.path.points, sc.rods[0].base, sc.rods[0].axis, sc.rope.anchor):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.name = "x"  # type: ignore[misc]
    assert hash(sc) == hash(Scenario.from_dict(full()))


def test_default_scenario_three_rods() -> None:
    sc = default_scenario(check_files=False)
    assert sc.name == "three-rods"
    assert [r.name for r in sc.rods] == ["A", "B", "C"]
    np.testing.assert_allclose(sc.rods[1].base, [0.80, 0.00, -0.10])
    np.testing.assert_allclose(sc.rods[1].axis, [-1, 0, 0])
    assert sc.rods[1].length_m == 0.22
    np.testing.assert_allclose(sc.rope.anchor, [0.43, 0.44, -0.16])
    assert (sc.rope.tension_N, sc.rope.spool_radius_m) == (6.0, 0.03)
    assert sc.path.teach_file is not None and sc.path.teach_file.name == "three_rods_teach.csv"
    assert sc.path.teach_file.parent == sc.source_file.parent
    assert sc.controller.poles_defaulted


def test_default_scenario_teach_file_exists() -> None:
    csv = default_scenario(check_files=False).path.teach_file
    if not csv.is_file():
        pytest.skip("three_rods_teach.csv not generated yet")
    assert default_scenario().path.teach_file == csv


# --------------------------------------------------------------------------- files
def test_relative_file_resolution(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "rec.csv").write_text("t,x,y,z\n")
    (tmp_path / "scen").mkdir()
    f = tmp_path / "scen" / "s.toml"
    f.write_text(
        MINIMAL_TOML.replace(
            "points = [[0.5, 0.0, 0.0], [0.5, 0.1, 0.0], [0.6, 0.1, 0.05], [0.6, 0.2, 0.05]]",
            'teach_file = "../data/rec.csv"',
        )
    )
    sc = load_scenario(f)
    assert sc.path.teach_file == (tmp_path / "data" / "rec.csv").absolute()
    assert sc.path.points is None and sc.path.source == "teach_file"
    # round trip keeps the resolved file (written absolute since it is outside base_dir)
    assert Scenario.from_dict(sc.to_dict(), sc.source_file) == sc


def test_points_file_relative_round_trip(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("x,y,z\n")
    d = minimal()
    d["path"] = {"points_file": "p.csv"}
    sc = Scenario.from_dict(d, source_file=tmp_path / "s.toml")
    assert sc.path.points_file == (tmp_path / "p.csv").absolute()
    assert sc.to_dict()["path"]["points_file"] == "p.csv"
    assert Scenario.from_dict(sc.to_dict(), sc.source_file) == sc


def test_missing_file_is_reported(tmp_path: Path) -> None:
    d = minimal()
    d["path"] = {"teach_file": "missing.csv"}
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(d, source_file=tmp_path / "s.toml")
    msg = str(ei.value)
    assert "path.teach_file" in msg and "missing.csv" in msg and "s.toml" in msg
    assert ei.value.key == "path.teach_file"
    # the check can be switched off
    Scenario.from_dict(d, source_file=tmp_path / "s.toml", check_files=False)


def test_bad_toml_and_unreadable_file(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text("[path\npoints = 3")
    with pytest.raises(ScenarioError, match="TOML") as ei:
        load_scenario(f)
    assert str(f.absolute()) in str(ei.value)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")
    g = tmp_path / "bin.toml"
    g.write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(ScenarioError):
        load_scenario(g)


# --------------------------------------------------------------------------- round trip
@pytest.mark.parametrize("make", [minimal, full])
def test_round_trip(make) -> None:
    sc = Scenario.from_dict(make(), source_file=FILE)
    again = Scenario.from_dict(sc.to_dict(), source_file=FILE)
    assert again == sc
    assert again.controller.defaulted_poles == sc.controller.defaulted_poles


def test_round_trip_default_scenario() -> None:
    sc = default_scenario(check_files=False)
    assert Scenario.from_dict(sc.to_dict(), sc.source_file, check_files=False) == sc


def test_replace_validates() -> None:
    sc = Scenario.from_dict(minimal())
    sc2 = sc.replace(rope=RopeConfig(tension_N=4.0))
    assert sc2.rope.tension_N == 4.0 and sc2.rods == sc.rods
    with pytest.raises(ScenarioError, match=r"rope\.tension_N"):
        sc.replace(rope=RopeConfig(tension_N=100.0))
    assert sc.with_plant("flexible").robot.plant == "flexible"
    with pytest.raises(ScenarioError, match="robot.plant"):
        sc.with_plant("soft")
    with pytest.raises(ScenarioError, match="orientation.frame"):
        sc.with_frame("xyz")


# --------------------------------------------------------------------------- errors
BAD_VALUES = [
    # (dotted key to set, value, expected error key, text of the allowed values)
    ("robot.model", "ur5", "robot.model", "'lwr4'"),
    ("robot.plant", "soft", "robot.plant", "'rigid', 'flexible'"),
    ("robot.tool_offset_m", 2.0, "robot.tool_offset_m", "[-0.5, 0.5] m"),
    ("robot.tool_offset_m", "0.1", "robot.tool_offset_m", "a number"),
    ("path.select_tolerance_m", 0.0, "path.select_tolerance_m", "(0, 0.1] m"),
    ("path.flatten", [[2, 1]], "path.flatten", "0 <= start < stop"),
    ("path.flatten", [[0, 9]], "path.flatten", "stop <= 3"),
    ("path.flatten", [[0, 2], [1, 3]], "path.flatten", "disjoint"),
    ("path.flatten", [[0.5, 2]], "path.flatten", "integer"),
    ("path.flatten", 3, "path.flatten", "[start_index, stop_index]"),
    ("path.points", [[0, 0, 0], [1, 1, 1]], "path.points", "N >= 3"),
    ("path.points", [[0, 0, 0], [1, 1], [1, 1, 1]], "path.points", "[x, y, z]"),
    ("path.points", [[0, 0, 0], [1, 1, math.nan], [1, 1, 1]], "path.points", "finite"),
    ("path.points", [[0, 0, 0], [1, "a", 1], [1, 1, 1]], "path.points", "finite numbers"),
    ("rods[0].axis", [0, 0, 0], "rods[0].axis", "non-zero"),
    ("rods[0].axis", [0, 1], "rods[0].axis", "3 finite numbers"),
    ("rods[0].base", [0, 1, math.inf], "rods[0].base", "3 finite numbers"),
    ("rods[0].length_m", 0.0, "rods[0].length_m", "(0, 5] m"),
    ("rods[0].radius_m", -0.01, "rods[0].radius_m", "(0, 0.5] m"),
    ("rods[0].turns", -1, "rods[0].turns", "[0, 1000]"),
    ("rods[0].turns", True, "rods[0].turns", "a number"),
    ("rods[0].name", "", "rods[0].name", "non-empty string"),
    ("orientation.frame", "FS", "orientation.frame", "'fs', 'pt'"),
    ("orientation.inclination_deg", 50, "orientation.inclination_deg", "[0, 45] deg"),
    ("orientation.inclination_deg", -1, "orientation.inclination_deg", "[0, 45] deg"),
    ("rope.tension_N", 0.0, "rope.tension_N", "(0, 18.67] N"),
    ("rope.tension_N", 20.0, "rope.tension_N", "0.56 N m / spool_radius_m"),
    ("rope.spool_radius_m", 0.0, "rope.spool_radius_m", "(0, 0.5] m"),
    ("rope.anchor", "here", "rope.anchor", "3 finite numbers"),
    ("motion.v_max_m_s", 0.0, "motion.v_max_m_s", "(0, 0.5] m/s"),
    ("motion.v_max_m_s", 0.6, "motion.v_max_m_s", "(0, 0.5] m/s"),
    ("motion.initial_offset_m", -0.01, "motion.initial_offset_m", "[0, 0.1] m"),
    ("motion.t_controller_on_s", -1.0, "motion.t_controller_on_s", "[0, inf) s"),
    ("motion.t_spool_on_s", 1.0, "motion.t_spool_on_s", "t_controller_on_s <= t_spool_on_s"),
    ("motion.t_traversal_s", 2.5, "motion.t_traversal_s", "t_spool_on_s <= t_traversal_s"),
    ("controller.pole_tangential", 0.0, "controller.pole_tangential", "(-inf, 0) rad/s"),
    ("controller.pole_transversal", 5, "controller.pole_transversal", "(-inf, 0) rad/s"),
    ("controller.pole_rotational", math.nan, "controller.pole_rotational", "finite"),
    ("controller.nullspace_k0", -1.0, "controller.nullspace_k0", "[0, inf) 1/s^2"),
    ("controller.nullspace_k1", -1.0, "controller.nullspace_k1", "[0, inf) 1/s"),
    ("controller.setpoint_filter_pole", 1.0, "controller.setpoint_filter_pole", "(-inf, 0)"),
    ("sim.dt_s", 0.0, "sim.dt_s", "(0, 0.01] s"),
    ("sim.dt_s", 0.02, "sim.dt_s", "(0, 0.01] s"),
    ("sim.dt_s", 10**400, "sim.dt_s", "finite"),
    ("sim", 3, "sim", "table"),
    ("name", 5, "name", "non-empty string"),
]


@pytest.mark.parametrize("dotted, value, key, allowed", BAD_VALUES)
def test_validation_errors_name_key_file_and_allowed(
    dotted: str, value: Any, key: str, allowed: str
) -> None:
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(set_key(minimal(), dotted, value), source_file=FILE)
    err = ei.value
    msg = str(err)
    assert err.key == key
    assert f"'{key}'" in msg
    assert FILE in msg and err.file == FILE
    assert allowed in msg, msg
    assert isinstance(err, ValueError)


def test_tension_limit_follows_spool_radius() -> None:
    d = set_key(minimal(), "rope.spool_radius_m", 0.05)
    Scenario.from_dict(set_key(d, "rope.tension_N", 11.2))  # 0.56 / 0.05 = 11.2 N: allowed
    with pytest.raises(ScenarioError, match=r"\(0, 11.2\] N"):
        Scenario.from_dict(set_key(d, "rope.tension_N", 11.3))


@pytest.mark.parametrize(
    "mutate, key, text",
    [
        (lambda d: d.pop("path"), "path", "required"),
        (lambda d: d.pop("rods"), "rods", "required"),
        (lambda d: d.__setitem__("rods", []), "rods", "one or more"),
        (lambda d: d["rods"][0].pop("radius_m"), "rods[0].radius_m", "required"),
        (lambda d: d["rods"].append(dict(d["rods"][0])), "rods[1].name", "duplicate"),
        (lambda d: d["path"].__setitem__("teach_file", "x.csv"), "path", "exactly one of"),
        (lambda d: d["path"].pop("points"), "path", "exactly one of"),
        (lambda d: d.__setitem__("rods", [3]), "rods[0]", "table"),
    ],
)
def test_structural_errors(mutate, key: str, text: str) -> None:
    d = minimal()
    mutate(d)
    with pytest.raises(ScenarioError, match=text) as ei:
        Scenario.from_dict(d, source_file=FILE)
    assert ei.value.key == key
    assert FILE in str(ei.value)


@pytest.mark.parametrize(
    "dotted, suggestion",
    [
        ("rope.tenson_N", "did you mean 'tension_N'"),
        ("motion.vmax_m_s", "did you mean 'v_max_m_s'"),
        ("controller.pole_tangentail", "did you mean 'pole_tangential'"),
        ("rods[0].lenght_m", "did you mean 'length_m'"),
        ("orientaton", "did you mean 'orientation'"),
        ("rope.v_max_m_s", "did you mean 'motion.v_max_m_s'"),
        ("sim.dt", "did you mean 'dt_s'"),
    ],
)
def test_unknown_key_suggests_nearest(dotted: str, suggestion: str) -> None:
    with pytest.raises(ScenarioError) as ei:
        Scenario.from_dict(set_key(minimal(), dotted, 1.0), source_file=FILE)
    msg = str(ei.value)
    assert ei.value.key == dotted
    assert suggestion in msg, msg
    assert "Allowed keys" in msg and FILE in msg


def test_misspelled_key_in_file(tmp_path: Path) -> None:
    f = tmp_path / "typo.toml"
    f.write_text(MINIMAL_TOML + "\n[rope]\ntenson_N = 5.0\n")
    with pytest.raises(ScenarioError) as ei:
        load_scenario(f)
    msg = str(ei.value)
    assert "rope.tenson_N" in msg and "did you mean 'tension_N'" in msg and "typo.toml" in msg


# --------------------------------------------------------------------------- fuzzing
_KEYS = sorted({k for ks in SCHEMA.values() for k in ks} | set(SCHEMA) | {"name", "x", "tenson_N"})
_scalars = (
    st.none().map(lambda _: 0)  # placeholder for int zero (TOML has no null)
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
    | st.sampled_from(["fs", "pt", "lwr4", "rigid", "flexible", "p.csv", "\x00"])
    | st.floats(min_value=-1.0, max_value=1.0)
    | st.sampled_from([0.001, 0.03, 6.0, -10.0, 3, [0.1, 0.2, 0.3], [[0, 2]], []])
)
_values = st.recursive(
    _scalars,
    lambda children: (
        st.lists(children, max_size=4)
        | st.dictionaries(st.sampled_from(_KEYS) | st.text(max_size=5), children, max_size=4)
    ),
    max_leaves=12,
)


@st.composite
def _mutated_valid(draw) -> dict[str, Any]:
    d = full() if draw(st.booleans()) else minimal()
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from(["name", *SCHEMA]))
        if table == "name":
            d["name"] = draw(_values)
            continue
        keys = SCHEMA[table]
        if table == "rods":
            d["rods"][0][draw(st.sampled_from(keys))] = draw(_values)
        elif draw(st.integers(0, 9)) == 0:
            d[table] = draw(_values)
        else:
            d.setdefault(table, {})
            if isinstance(d[table], dict):
                d[table][draw(st.sampled_from(keys))] = draw(_values)
    return d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(_KEYS), _values, max_size=6) | _mutated_valid() | _values)
def test_fuzz_only_scenario_errors_escape(data: Any) -> None:
    try:
        sc = Scenario.from_dict(data, source_file=FILE)
    except ScenarioError:
        return
    assert Scenario.from_dict(sc.to_dict(), source_file=FILE, check_files=False) == sc
