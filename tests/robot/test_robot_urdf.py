"""``[robot] urdf``: a user's own dynamics of an SRS arm from a URDF (ropewind.robot.urdf).

The URDF is written here from the shipped iiwa 14 numbers (data/iiwa_inertials.json, the
source's own link frames) and read by Pinocchio's URDF parser inside the loader; the reference
is ``iiwa14()``, whose inertials are converted by ropewind.robot.iiwa from the same numbers
(another path through other code). Broken files: a wrong link length, a missing joint, a
tilted axis, a link without mass, not a URDF.
"""

from __future__ import annotations

import copy
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError, ScenarioError
from ropewind.robot import RobotModel, iiwa14, lwr4
from ropewind.robot.urdf import LENGTH_TOL_M, srs_params_from_urdf
from ropewind.sim.scenario import Scenario, default_scenario
from ropewind.sim.setup import robot_for

TOL_DYN = 1e-10  # M(q) [kg m^2], g(q) [N m]
N_RANDOM = 30
DYN = json.loads(
    resources.files("ropewind.robot").joinpath("data/iiwa_inertials.json").read_text("utf-8")
)["iiwa14_R820"]


def _v(x) -> str:
    return " ".join(repr(float(c)) for c in x)


def write_urdf(path: Path, joints=None, links=None, extra: str = "") -> Path:
    """A URDF of links 0-7 with revolute joints (``joints``/``links`` default: the iiwa 14)."""
    joints = DYN["joints"] if joints is None else joints
    links = DYN["links"] if links is None else links
    parts = ['<robot name="my_iiwa">', '<link name="link_0"/>']
    for i, j in enumerate(joints):
        parts.append(
            f'<joint name="joint_{i + 1}" type="revolute"><parent link="link_{i}"/>'
            f'<child link="link_{i + 1}"/><origin xyz="{_v(j["xyz"])}" rpy="{_v(j["rpy"])}"/>'
            f'<axis xyz="{_v(j["axis"])}"/><limit lower="-3" upper="3" effort="100" '
            'velocity="1"/></joint>'
        )
    for i, lk in enumerate(links[: len(joints)]):
        parts.append(
            f'<link name="link_{i + 1}"><inertial><origin xyz="{_v(lk["xyz"])}" '
            f'rpy="{_v(lk["rpy"])}"/><mass value="{lk["mass"]!r}"/><inertia '
            + " ".join(f'{c}="{lk[c]!r}"' for c in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            + "/></inertial></link>"
        )
    parts += [extra, "</robot>"]
    path.write_text("\n".join(parts))
    return path


def _random_q(rng, robot):
    return rng.uniform(0.95 * robot.q_min, 0.95 * robot.q_max)


def test_urdf_of_the_shipped_numbers_gives_the_iiwa14_dynamics(tmp_path, rng):
    params = srs_params_from_urdf(write_urdf(tmp_path / "a.urdf"), iiwa14().params)
    mine = RobotModel(params, tool_offset=0.05)
    ref = iiwa14(tool_offset=0.05)
    np.testing.assert_array_equal(params.urdf_joint_sign, ref.params.urdf_joint_sign)
    assert params.name == "KUKA LBR iiwa 14 R820 (dynamics: a.urdf)"
    for _ in range(N_RANDOM):
        q = _random_q(rng, ref)
        np.testing.assert_allclose(mine.mass_matrix(q), ref.mass_matrix(q), atol=TOL_DYN, rtol=0)
        np.testing.assert_allclose(mine.gravity(q), ref.gravity(q), atol=TOL_DYN, rtol=0)
        np.testing.assert_array_equal(mine.fk(q), ref.fk(q))  # kinematics: the model's
    for a in ("q_min", "q_max", "dq_max", "tau_max"):
        np.testing.assert_array_equal(getattr(mine, a), getattr(ref, a))


def test_a_heavier_link_7_is_taken_from_the_file(tmp_path):
    """The file's numbers are used: 1 kg more on link 7 at its joint-axis origin adds exactly
    1 kg x g x (lever arm) to g(q) of joint 2 in a horizontal arm."""
    links = copy.deepcopy(DYN["links"])
    links[6]["mass"] += 1.0
    links[6]["xyz"] = [0.0, 0.0, 0.0]
    base = copy.deepcopy(DYN["links"])
    base[6]["xyz"] = [0.0, 0.0, 0.0]
    ref = iiwa14().params
    heavy = RobotModel(srs_params_from_urdf(write_urdf(tmp_path / "h.urdf", links=links), ref))
    light = RobotModel(srs_params_from_urdf(write_urdf(tmp_path / "l.urdf", links=base), ref))
    q = np.radians([0.0, 90.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # stretched horizontally
    # URDF link 7's origin is 0.081 m past the wrist centre: d_se + d_ew + 0.081 m from the
    # shoulder (joint 2's axis)
    dg = heavy.gravity(q) - light.gravity(q)
    assert abs(dg[1]) == pytest.approx(9.81 * (0.42 + 0.40 + 0.081), abs=1e-9)
    assert np.sum(heavy.params.links[6].mass) == pytest.approx(DYN["links"][6]["mass"] + 1.0)


def test_wrong_link_length_is_refused_naming_it(tmp_path):
    joints = copy.deepcopy(DYN["joints"])
    joints[3]["xyz"] = [0.0, 0.0, 0.2255]  # elbow 10 mm higher: d_se = 0.43 m
    with pytest.raises(InvalidInputError) as exc:
        srs_params_from_urdf(write_urdf(tmp_path / "long.urdf", joints=joints), iiwa14().params)
    msg = str(exc.value)
    assert str(tmp_path / "long.urdf") in msg
    assert "shoulder-elbow length d_se" in msg and "0.4300 m" in msg and "0.4200 m" in msg
    # within the tolerance it loads
    joints[3]["xyz"] = [0.0, 0.0, 0.2155 + 0.5 * LENGTH_TOL_M]
    srs_params_from_urdf(write_urdf(tmp_path / "ok.urdf", joints=joints), iiwa14().params)


def test_an_iiwa14_urdf_is_not_an_lwr(tmp_path):
    with pytest.raises(InvalidInputError, match=r"d_bs is 0\.3600 m, KUKA LWR IV\+ has 0\.3105"):
        srs_params_from_urdf(write_urdf(tmp_path / "a.urdf"), lwr4().params)


def test_missing_joint_is_refused(tmp_path):
    p = write_urdf(tmp_path / "six.urdf", joints=DYN["joints"][:6])
    with pytest.raises(InvalidInputError, match=r"six\.urdf: 6 movable joint\(s\)") as exc:
        srs_params_from_urdf(p, iiwa14().params)
    assert "exactly 7 revolute joints" in str(exc.value)


def test_tilted_axis_is_refused(tmp_path):
    joints = copy.deepcopy(DYN["joints"])
    joints[4]["axis"] = [0.0, 0.01, 1.0]  # joint 5 tilted by 10 mrad
    with pytest.raises(InvalidInputError, match=r"joint 5 \(joint_5\) is not on the DH axis z4"):
        srs_params_from_urdf(write_urdf(tmp_path / "t.urdf", joints=joints), iiwa14().params)


def test_offset_axis_is_refused(tmp_path):
    """Joint 3 moved 5 mm sideways: parallel to z2, off its line."""
    joints = copy.deepcopy(DYN["joints"])
    joints[2]["xyz"] = [0.005, 0.2045, 0.0]
    with pytest.raises(InvalidInputError, match=r"joint 3 \(joint_3\) is not on the DH axis z2"):
        srs_params_from_urdf(write_urdf(tmp_path / "o.urdf", joints=joints), iiwa14().params)


def test_massless_link_and_bad_files_are_refused(tmp_path):
    links = copy.deepcopy(DYN["links"])
    links[6]["mass"] = 0.0
    with pytest.raises(InvalidInputError, match="joint 7 .* has mass 0.0 kg"):
        srs_params_from_urdf(write_urdf(tmp_path / "m.urdf", links=links), iiwa14().params)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link")
    with pytest.raises(InvalidInputError, match=r"bad\.urdf: not a readable URDF"):
        srs_params_from_urdf(bad, iiwa14().params)
    with pytest.raises(InvalidInputError, match="URDF file not found"):
        srs_params_from_urdf(tmp_path / "none.urdf", iiwa14().params)


def test_scenario_urdf_is_resolved_against_the_scenario_and_used(tmp_path, rng):
    (tmp_path / "arm").mkdir()
    write_urdf(tmp_path / "arm" / "mine.urdf")
    d = default_scenario().to_dict()
    d["robot"].update(model="iiwa14", urdf="arm/mine.urdf")
    d["path"]["teach_file"] = str(default_scenario().path.teach_file)
    sc = Scenario.from_dict(d, source_file=tmp_path / "s.toml")
    assert sc.robot.urdf == tmp_path / "arm" / "mine.urdf"
    assert sc.to_dict()["robot"]["urdf"] == "arm/mine.urdf"
    robot = robot_for(sc)
    assert robot.params.name.endswith("(dynamics: mine.urdf)")
    ref = robot_for(sc.replace(robot=type(sc.robot)(model="iiwa14")))
    np.testing.assert_array_equal(robot.armature, ref.armature)  # B~ as without the file
    q = _random_q(rng, ref)
    np.testing.assert_allclose(robot.mass_matrix(q), ref.mass_matrix(q), atol=TOL_DYN, rtol=0)
    # a missing file: the scenario names the key and the resolved path
    d["robot"]["urdf"] = "arm/other.urdf"
    with pytest.raises(ScenarioError, match=r"robot\.urdf.*file not found.*other\.urdf"):
        Scenario.from_dict(d, source_file=tmp_path / "s.toml")
    # a URDF of the iiwa with model = "lwr4": refused when the robot is built
    d["robot"].update(model="lwr4", urdf="arm/mine.urdf")
    with pytest.raises(InvalidInputError, match="mine.urdf: shoulder height"):
        robot_for(Scenario.from_dict(d, source_file=tmp_path / "s.toml"))
