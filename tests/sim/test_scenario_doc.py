"""Each scenario key declared once: the document, the parser, the validation in code, the
defaults and the formulas follow from one declaration (ropewind.config, sim/config.py,
control/config.py)."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ropewind.config import NUMBER, check_value, table_keys
from ropewind.control.config import ControllerConfig, SafetyConfig
from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.control.poles import pd_gains
from ropewind.exceptions import ScenarioError
from ropewind.path import QuarticSpline
from ropewind.robot import RobotModel, lwr4
from ropewind.sim.config import MotionConfig, PathConfig, Rod, RopeConfig
from ropewind.sim.scenario import SCHEMA, Scenario
from ropewind.sim.scenario_doc import replace_doc_tables, scenario_doc_tables
from ropewind.sim.scenario_parser import TABLES
from ropewind.sim.setup import WindingSetup
from ropewind.winding.spool import SpoolOrientation
from ropewind.winding.tension import (
    EC90_TORQUE_LIMIT_NM,
    desired_motor_torque,
    max_tension_N,
    tension_from_motor_torque,
)

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenario.md"
FILE = "/nowhere/s.toml"
STEP = 1e-3  # how far outside a bound the probes go (relative, at least this absolute)


def minimal() -> dict[str, Any]:
    return {
        "path": {"points": [[0.5, 0.0, 0.0], [0.5, 0.1, 0.0], [0.6, 0.1, 0.05]]},
        "rods": [{"base": [0.45, 0.3, -0.3], "axis": [0, 0, 1], "length_m": 0.3,
                  "radius_m": 0.015}],
    }  # fmt: skip


def test_document_tables_are_the_declaration() -> None:
    text = DOC.read_text(encoding="utf-8")
    generated = scenario_doc_tables()
    first, last = generated.splitlines()[0], generated.splitlines()[-1]
    assert first in text and last in text, "docs/scenario.md lost its generated-table markers"
    start = text.index(first)
    in_doc = text[start : text.index(last, start) + len(last)]
    assert in_doc == generated, (
        "docs/scenario.md differs from the declaration of the keys; regenerate its tables "
        "with `python -m ropewind.sim.scenario_doc --write docs/scenario.md`"
    )


def test_replace_doc_tables_rewrites_only_the_generated_part() -> None:
    stale = "intro\n" + scenario_doc_tables().replace("| `dt_s` |", "| `dt` |") + "\nend\n"
    fixed = replace_doc_tables(stale)
    assert fixed == "intro\n" + scenario_doc_tables() + "\nend\n"
    with pytest.raises(ValueError, match="markers"):
        replace_doc_tables("no markers")


def test_every_declared_key_is_in_schema_document_and_to_dict() -> None:
    sc = Scenario.from_dict(minimal())
    d = sc.to_dict()
    generated = scenario_doc_tables()
    for table, cls in TABLES.items():
        assert SCHEMA[table] == table_keys(cls)
        for key in table_keys(cls):
            assert f"| `{key}` |" in generated, f"{table}.{key} missing in the document"
        entry = d[table][0] if table == "rods" else d[table]
        assert set(entry) <= set(SCHEMA[table])


def test_file_defaults_are_the_dataclass_defaults() -> None:
    """A key left out of a file takes the dataclass default: the default is written once."""
    sc = Scenario.from_dict(minimal())
    for table in ("robot", "orientation", "rope", "motion", "sim", "faults", "safety"):
        assert getattr(sc, table) == TABLES[table](), table
    c = sc.controller
    assert dataclasses.replace(c, defaulted_poles=frozenset()) == ControllerConfig()
    assert PathFollowingGains is ControllerConfig  # the controller takes the scenario's type


def _probes(spec) -> list[float]:
    """Values just outside the declared bounds of a number."""
    out = []
    for bound, sign, is_open in ((spec.lo, -1.0, spec.lo_open), (spec.hi, 1.0, spec.hi_open)):
        if bound is not None:
            out.append(bound if is_open else bound + sign * max(STEP, abs(bound) * STEP))
    return out


BOUNDED = [
    (table, f.name, f.metadata["key"], x)
    for table, cls in TABLES.items()
    for f in dataclasses.fields(cls)
    if "key" in f.metadata and f.metadata["key"].kind == NUMBER
    for x in _probes(f.metadata["key"])
]


@pytest.mark.parametrize("table, name, spec, value", BOUNDED)
def test_out_of_bounds_raises_in_code_and_in_a_file_alike(table, name, spec, value) -> None:
    assert len(BOUNDED) > 40  # every bounded number of the format is probed
    kwargs: dict[str, Any] = {name: value}
    if table == "rods":
        kwargs = {"name": "A", "base": [0, 0, 0], "axis": [0, 0, 1], "length_m": 0.3,
                  "radius_m": 0.01, **kwargs}  # fmt: skip
    if table == "path":
        kwargs["points"] = minimal()["path"]["points"]
    with pytest.raises(ScenarioError) as in_code:
        TABLES[table](**kwargs)
    assert in_code.value.key == f"{table}.{name}"
    data = minimal()
    if table == "rods":
        data["rods"][0][name] = value
        key = f"rods[0].{name}"
    else:
        data.setdefault(table, {})[name] = value
        key = f"{table}.{name}"
    with pytest.raises(ScenarioError) as in_file:
        Scenario.from_dict(data, source_file=FILE)
    assert in_file.value.key == key and in_file.value.file == FILE
    # one validation: the same message, only the prefix (file, key as written) differs
    assert str(in_file.value).endswith(in_code.value.message)
    assert "out of range; allowed:" in in_code.value.message


def test_built_in_code_tables_validate() -> None:
    with pytest.raises(ScenarioError, match=r"\(0, 18.67\] N") as ei:
        RopeConfig(tension_N=-1)
    assert ei.value.key == "rope.tension_N" and ei.value.file is None
    assert RopeConfig(tension_N=4).tension_N == 4.0  # converted to float
    with pytest.raises(ScenarioError, match=r"\(-inf, 0\) rad/s"):
        ControllerConfig(pole_tangential=1.0)
    with pytest.raises(ScenarioError, match="an integer >= 1") as ei:
        SafetyConfig(torque_saturation_steps=0)
    assert ei.value.key == "safety.torque_saturation_steps"
    with pytest.raises(ScenarioError, match="non-zero") as ei:
        Rod("A", base=(0, 0, 0), axis=(0, 0, 0), length_m=0.3, radius_m=0.01)
    assert ei.value.key == "rods.axis"
    with pytest.raises(ScenarioError, match="t_controller_on_s <= t_spool_on_s"):
        MotionConfig(t_controller_on_s=3.0)
    with pytest.raises(ScenarioError, match="exactly one of"):
        PathConfig()
    with pytest.raises(ScenarioError, match="exceeds the 3 inline points"):
        PathConfig(points=minimal()["path"]["points"], flatten=((0, 4),))
    rod = Rod("A", base=np.zeros(3), axis=np.array([0.0, 0.0, 2.0]), length_m=1, radius_m=0.01)
    np.testing.assert_array_equal(rod.axis, [0.0, 0.0, 1.0])
    assert not rod.axis.flags.writeable


def test_default_tension_beyond_a_small_motor_says_it_is_the_default() -> None:
    d = minimal()
    d["rope"] = {"spool_radius_m": 0.1}  # 0.56 N m / 0.1 m = 5.6 N < the default 6 N
    with pytest.raises(ScenarioError, match=r"value 6 N \(the default\) is out of range"):
        Scenario.from_dict(d, source_file=FILE)


def test_eq_4_1_one_formula_both_ways() -> None:
    rope = RopeConfig(tension_N=5.0, spool_radius_m=0.025)
    assert rope.motor_torque_Nm == desired_motor_torque(5.0, 0.025) == pytest.approx(0.125)
    assert tension_from_motor_torque(rope.motor_torque_Nm, 0.025) == pytest.approx(5.0)
    assert max_tension_N(0.025) == pytest.approx(EC90_TORQUE_LIMIT_NM / 0.025)


def test_traversal_time_is_length_over_v_max() -> None:
    assert MotionConfig(v_max_m_s=0.05).traversal_time_s(0.4) == pytest.approx(8.0)


def test_setup_fields_are_typed() -> None:
    hints = typing.get_type_hints(WindingSetup)
    assert hints["scenario"] is Scenario and hints["robot"] is RobotModel


def test_check_value_keeps_message_content() -> None:
    spec = dataclasses.fields(RopeConfig)[2].metadata["key"]  # spool_radius_m
    with pytest.raises(ScenarioError) as ei:
        check_value(spec, math.inf, "rope.spool_radius_m")
    assert "must be finite" in str(ei.value) and "(0, 0.5] m" in str(ei.value)


def test_controller_without_a_scenario_takes_the_declared_defaults() -> None:
    th = np.linspace(0.0, 1.5 * np.pi, 12)
    curve = QuarticSpline(np.c_[0.5 + 0.1 * np.cos(th), 0.1 * np.sin(th), -0.15 + 0.03 * th])
    spool = SpoolOrientation(curve, frame="pt", inclination_deg=10.0)
    q_ref = np.radians([0.0, 40.0, 0.0, -70.0, 0.0, 60.0, 0.0])
    ctrl = PathFollowingController(lwr4(), curve, spool, q_ref=q_ref)
    assert ctrl.gains == ControllerConfig()
    assert ctrl._a_xi == pd_gains(ControllerConfig().pole_transversal) == (400.0, 40.0)
    assert ctrl.orientation_feedforward is ControllerConfig().orientation_feedforward
    off = PathFollowingController(
        lwr4(), curve, spool, ControllerConfig(orientation_feedforward=False), q_ref=q_ref
    )
    assert off.orientation_feedforward is False
    with pytest.raises(ValueError, match="q_ref is required"):
        PathFollowingController(lwr4(), curve, spool)
