"""``[robot] model``: every model of ``ropewind.robot.ROBOT_MODELS`` from a scenario (issue 16).

The expected limits and lengths are read from the shared data files (``../shared/data``), not
from the code under test; the supervisor and the pre-flight are checked to apply the chosen
model's limits (a configuration allowed on one arm and not on the other).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ropewind.control.supervisor import SafetySupervisor, StopReason
from ropewind.exceptions import ScenarioError
from ropewind.robot import ROBOT_MODELS, robot_model
from ropewind.robot.params import THESIS_REDUCED_INERTIA_KGM2
from ropewind.sim.config import FLEXIBLE_PLANT_MODELS, RobotConfig
from ropewind.sim.scenario import Scenario, default_scenario
from ropewind.sim.setup import robot_for
from ropewind.viewer import scene_from_result

SHARED = Path(__file__).resolve().parents[3] / "shared" / "data"
if not SHARED.is_dir():  # a worktree elsewhere: the project's shared folder
    SHARED = Path("/work/shared/data")
IIWA = json.loads((SHARED / "iiwa.json").read_text())
LWR = json.loads((SHARED / "lwr4p.json").read_text())

LIMITS_DEG = {  # model -> (joint limits [deg], velocity limits [deg/s], torque limits [N m])
    "lwr4": (
        LWR["joint_position_limits_deg"]["value"],
        LWR["joint_velocity_limits_deg_s"]["value"],
        LWR["joint_torque_limits_Nm"]["value"],
    ),
    **{
        m: (
            IIWA[k]["joint_limits_deg"],
            IIWA[k]["velocity_limits_deg_s"],
            IIWA[k]["torque_limits_Nm"],
        )
        for m, k in (("iiwa7", "iiwa7_R800"), ("iiwa14", "iiwa14_R820"))
    },
}
BASE_TO_SHOULDER_M = {
    "lwr4": LWR["base_to_shoulder_m"]["value"],
    "iiwa7": IIWA["iiwa7_R800"]["d_bs"],
    "iiwa14": IIWA["iiwa14_R820"]["d_bs"],
}
LIMIT_TOL = 1e-12  # [rad], [rad/s], [N m]: deg -> rad conversion only


def scenario_with(**robot) -> Scenario:
    sc = default_scenario()
    return sc.replace(robot=dataclasses.replace(sc.robot, **robot))


def test_the_scenario_models_are_the_robot_models():
    assert RobotConfig.__dataclass_fields__["model"].metadata["key"].choices == tuple(ROBOT_MODELS)
    assert set(ROBOT_MODELS) == {"lwr4", "iiwa7", "iiwa14"}


@pytest.mark.parametrize("model", ["lwr4", "iiwa7", "iiwa14"])
def test_robot_for_builds_the_scenario_model_with_its_limits(model):
    robot = robot_for(scenario_with(model=model, tool_offset_m=0.05))
    q_deg, dq_deg, tau = LIMITS_DEG[model]
    np.testing.assert_allclose(robot.q_max, np.radians(q_deg), rtol=0, atol=LIMIT_TOL)
    np.testing.assert_allclose(robot.q_min, -np.radians(q_deg), rtol=0, atol=LIMIT_TOL)
    np.testing.assert_allclose(robot.dq_max, np.radians(dq_deg), rtol=0, atol=LIMIT_TOL)
    np.testing.assert_allclose(robot.tau_max, tau, rtol=0, atol=LIMIT_TOL)
    assert robot.params.base_to_shoulder == pytest.approx(BASE_TO_SHOULDER_M[model], abs=1e-12)
    assert robot.tool_offset == 0.05
    # Pinocchio's own limits are the model's too (anything reading pin_model sees them)
    np.testing.assert_allclose(robot.pin_model.upperPositionLimit, robot.q_max, atol=0)
    np.testing.assert_allclose(robot.pin_model.effortLimit, robot.tau_max, atol=0)


def test_each_pinocchio_model_carries_its_own_name():
    names = {m: robot_model(m).pin_model.name for m in ROBOT_MODELS}
    assert names == {
        "lwr4": "KUKA LWR IV+",
        "iiwa7": "KUKA LBR iiwa 7 R800",
        "iiwa14": "KUKA LBR iiwa 14 R820",
    }


@pytest.mark.parametrize("model", ["lwr4", "iiwa14"])
def test_reduced_inertia_is_the_thesis_value_or_none(model):
    with_b = robot_for(scenario_with(model=model, reduced_inertia=True))
    bare = robot_for(scenario_with(model=model, reduced_inertia=False))
    np.testing.assert_array_equal(with_b.armature, THESIS_REDUCED_INERTIA_KGM2)
    np.testing.assert_array_equal(bare.armature, np.zeros(7))
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    dM = with_b.mass_matrix(q) - bare.mass_matrix(q)
    np.testing.assert_allclose(dM, np.diag(THESIS_REDUCED_INERTIA_KGM2), atol=1e-12)


@pytest.mark.parametrize("model", ["iiwa7", "iiwa14"])
def test_flexible_plant_is_refused_for_an_iiwa(model):
    with pytest.raises(ScenarioError) as exc:
        RobotConfig(model=model, plant="flexible")
    msg = str(exc.value)
    assert "robot.plant" in msg and repr(model) in msg
    assert "allowed: 'rigid'" in msg and "'lwr4'" in msg
    # from a file's dict as well, naming the file
    d = default_scenario().to_dict()
    d["robot"].update(model=model, plant="flexible")
    with pytest.raises(ScenarioError, match=r"robot\.plant") as exc:
        Scenario.from_dict(d, source_file=Path("/nowhere/x.toml"), check_files=False)
    assert "/nowhere/x.toml" in str(exc.value)
    with pytest.raises(ScenarioError, match="robot.plant"):
        scenario_with(model=model).with_plant("flexible")


def test_flexible_plant_stays_for_the_lwr():
    assert FLEXIBLE_PLANT_MODELS == ("lwr4",)
    assert RobotConfig(model="lwr4", plant="flexible").plant == "flexible"


def _stop(robot, q, dq) -> StopReason:
    sup = SafetySupervisor(robot)
    return sup.check(q, dq, np.zeros(7), False, 0.0, True, None, False)


def test_supervisor_applies_the_models_position_limits():
    """q7 = 172 deg: inside the iiwa's +-175 deg less the 1 deg margin, beyond the LWR's 170."""
    q = np.radians([0.0, 30.0, 0.0, -60.0, 0.0, 45.0, 172.0])
    assert _stop(robot_model("iiwa14"), q, np.zeros(7)) == StopReason.OK
    assert _stop(robot_model("lwr4"), q, np.zeros(7)) == StopReason.JOINT_POSITION_LIMIT


def test_supervisor_applies_the_models_velocity_limits():
    """Joint 4 at 80 deg/s: above 0.98 x 75 deg/s of the iiwa 14, below the iiwa 7's 100 and
    the LWR's 128 deg/s."""
    q = np.radians([0.0, 30.0, 0.0, -60.0, 0.0, 45.0, 0.0])
    dq = np.zeros(7)
    dq[3] = math.radians(80.0)
    assert _stop(robot_model("iiwa14"), q, dq) == StopReason.JOINT_VELOCITY_LIMIT
    assert _stop(robot_model("iiwa7"), q, dq) == StopReason.OK
    assert _stop(robot_model("lwr4"), q, dq) == StopReason.OK


def test_supervisor_clips_to_the_models_torque_limits():
    """150 N m on joint 3: the iiwa 14's limit is 176 N m, the LWR's 100 N m."""
    for model, expect in (("iiwa14", 150.0), ("lwr4", 100.0)):
        tau = np.zeros(7)
        tau[2] = 150.0
        SafetySupervisor(robot_model(model)).clip_torque(tau)
        assert tau[2] == expect


def test_viewer_draws_each_models_mounting_plane():
    """The pedestal foot of the 3D view is the model's mounting flange below the shoulder."""

    class _Res(dict):
        meta = {"scenario": {"name": "x", "robot": {"model": "iiwa14", "tool_offset_m": 0.0}}}

    res = _Res(
        t=np.array([0.0, 0.05]),
        q=np.zeros((2, 7)),
        y_t=np.zeros((2, 3)),
        B=np.tile([0.0, 0.0, 1.0], (2, 1)),
        phase=np.zeros(2),
    )
    scene = scene_from_result(res)
    assert scene.table_z_m == pytest.approx(-BASE_TO_SHOULDER_M["iiwa14"], abs=1e-12)
    np.testing.assert_allclose(scene.chain[0, 0], [0.0, 0.0, -0.36], atol=1e-12)
    # stretched iiwa 14 at q = 0: the chain reaches d_se + d_ew = 0.82 m above the shoulder
    assert scene.chain[0, :, 2].max() == pytest.approx(0.42 + 0.40, abs=1e-12)
