"""The KUKA LBR iiwa 7 R800 and 14 R820 models (issue 16), checked against independent evaluations.

Kinematics against a DH chain written here from data/iiwa.json's lengths and the thesis' alpha
pattern (Table 2.1); the Jacobian against finite differences; the analytic IK by round trips;
the limits against the data file; M(q) and g(q) against Pinocchio's own URDF parser on a URDF
written here from the source numbers in the source's (URDF) frames, which proves the
URDF-to-DH frame conversion of ropewind.robot.iiwa.
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np
import pinocchio as pin
import pytest

from helpers import assert_pose_close, finite_difference
from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.robot import RobotModel, iiwa7, iiwa14, lwr4
from ropewind.robot.iiwa import load_iiwa, urdf_joint_signs

N_RANDOM = 50
TOL_EXACT = 1e-12  # two exact evaluations of the same chain [m], [-]
TOL_JAC_FD = 1e-7  # central difference h = 1e-6 on smooth trig functions
TOL_DYN = 1e-10  # same rigid bodies, two model builders [kg m^2], [N m]
TOL_IK = 1e-9  # [m], [-], [rad]
LIMIT_MARGIN = 1e-3  # rad: random q stay this far inside the limits
ALPHA_DEG = (90.0, -90.0, -90.0, 90.0, 90.0, -90.0, 0.0)  # thesis Table 2.1
#: Joints 2, 4, 6 of the URDFs turn about -z_{i-1} of the thesis' DH frames (read off the
#: URDFs' rpy by hand: e.g. joint 2's z is Rz(pi) Rx(pi/2) e_z = +y, the DH z1 = Rx(pi/2) e_z = -y).
URDF_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0])

MODELS = {"iiwa7": ("iiwa7_R800", iiwa7), "iiwa14": ("iiwa14_R820", iiwa14)}


def _data(name: str) -> dict:
    return json.loads(resources.files("ropewind.robot").joinpath(f"data/{name}").read_text())


KIN = _data("iiwa.json")
DYN = _data("iiwa_inertials.json")


def _dh(theta: float, d: float, alpha: float) -> np.ndarray:
    """Rz(theta) Tz(d) Rx(alpha), Eq. (2.2) with a = 0, written out."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, 0.0], [st, ct * ca, -ct * sa, 0.0], [0.0, sa, ca, d], [0, 0, 0, 1]]
    )


def _reference_fk(key: str, q: np.ndarray, tool: float, flange: bool) -> np.ndarray:
    k = KIN[key]
    d = (0.0, 0.0, k["d3_se"], 0.0, k["d5_ew"], 0.0, 0.0)
    T = np.eye(4)
    T[2, 3] = k["d_bs"] if flange else 0.0
    for i in range(7):
        T = T @ _dh(q[i], d[i], math.radians(ALPHA_DEG[i]))
    tcp = np.eye(4)
    tcp[2, 3] = tool
    return T @ tcp


def _random_q(rng: np.random.Generator, robot: RobotModel) -> np.ndarray:
    return rng.uniform(robot.q_min + LIMIT_MARGIN, robot.q_max - LIMIT_MARGIN)


@pytest.mark.parametrize("name", MODELS)
def test_limits_and_lengths_equal_the_data_file(name: str) -> None:
    key, make = MODELS[name]
    k = KIN[key]
    robot = make()
    np.testing.assert_array_equal(robot.q_max, np.deg2rad(k["joint_limits_deg"]))
    np.testing.assert_array_equal(robot.q_min, -np.deg2rad(k["joint_limits_deg"]))
    np.testing.assert_array_equal(robot.dq_max, np.deg2rad(k["velocity_limits_deg_s"]))
    np.testing.assert_array_equal(robot.tau_max, k["torque_limits_Nm"])
    np.testing.assert_array_equal(robot.pin_model.effortLimit, k["torque_limits_Nm"])
    assert robot.params.base_to_shoulder == k["d_bs"]
    assert robot.params.wrist_centre_to_flange == k["d_wf"]
    np.testing.assert_array_equal(robot.params.urdf_joint_sign, URDF_SIGN)


@pytest.mark.parametrize("flange", [False, True])
@pytest.mark.parametrize("name", MODELS)
def test_fk_matches_independent_dh_chain(rng: np.random.Generator, name: str, flange: bool) -> None:
    key, make = MODELS[name]
    tool = KIN[key]["d_wf"]  # TCP on the tool flange
    robot = make(tool_offset=tool, base="flange" if flange else "shoulder")
    for _ in range(N_RANDOM):
        q = _random_q(rng, robot)
        assert_pose_close(robot.fk(q), _reference_fk(key, q, tool, flange), TOL_EXACT, TOL_EXACT)
    # Stretched upwards: the flange is d_bs + d_se + d_ew + d_wf above the mounting flange.
    k = KIN[key]
    if flange:
        height = k["d_bs"] + k["d3_se"] + k["d5_ew"] + k["d_wf"]
        assert abs(robot.fk(np.zeros(7))[2, 3] - height) < TOL_EXACT


@pytest.mark.parametrize("name", MODELS)
def test_jacobian_matches_finite_differences(rng: np.random.Generator, name: str) -> None:
    robot = MODELS[name][1](tool_offset=0.1)
    for _ in range(10):
        q = _random_q(rng, robot)
        J = robot.jacobian(q)
        Jv = finite_difference(lambda x: robot.fk(x)[:3, 3], q)
        np.testing.assert_allclose(J[:3], Jv, atol=TOL_JAC_FD)
        R0 = robot.fk(q)[:3, :3]
        dR = finite_difference(lambda x: robot.fk(x)[:3, :3], q)  # S(w) = dR R^T, Eq. (2.39)
        Jw = np.array(
            [[(dR[:, :, j] @ R0.T)[a, b] for j in range(7)] for a, b in ((2, 1), (0, 2), (1, 0))]
        )
        np.testing.assert_allclose(J[3:], Jw, atol=TOL_JAC_FD)


@pytest.mark.parametrize("name", MODELS)
def test_ik_round_trip_with_arm_angle(rng: np.random.Generator, name: str) -> None:
    robot = MODELS[name][1](tool_offset=0.126, base="flange")
    done = 0
    while done < N_RANDOM:
        q = _random_q(rng, robot)
        try:
            psi = robot.arm_angle(q)
        except UnreachableError:
            continue
        T = robot.fk(q)
        q_ik = robot.ik(T, psi, q_ref=q, search_psi=False)
        assert_pose_close(robot.fk(q_ik), T, TOL_IK, TOL_IK)
        assert abs(math.remainder(robot.arm_angle(q_ik) - psi, 2 * math.pi)) < TOL_IK
        assert np.all(q_ik >= robot.q_min) and np.all(q_ik <= robot.q_max)
        done += 1


@pytest.mark.parametrize("name", MODELS)
def test_mass_matrix_symmetric_positive_definite(rng: np.random.Generator, name: str) -> None:
    robot = MODELS[name][1](tool_offset=0.1)
    for _ in range(1000):
        M = robot.mass_matrix(_random_q(rng, robot))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


def _urdf(key: str) -> str:
    """A URDF of links 0-7 written from data/iiwa_inertials.json, in the source's own frames."""
    src = DYN[key]
    k = KIN[key]
    lim = [float(x) for x in np.deg2rad(k["joint_limits_deg"])]

    def v(x: list) -> str:
        return " ".join(repr(float(c)) for c in x)

    parts = [f'<robot name="{key}">', '<link name="link_0"/>']
    for i, (j, lk) in enumerate(zip(src["joints"], src["links"], strict=True)):
        parts.append(
            f'<joint name="joint_{i + 1}" type="revolute"><parent link="link_{i}"/>'
            f'<child link="link_{i + 1}"/><origin xyz="{v(j["xyz"])}" rpy="{v(j["rpy"])}"/>'
            f'<axis xyz="{v(j["axis"])}"/><limit lower="{-lim[i]!r}" upper="{lim[i]!r}" '
            f'effort="{k["torque_limits_Nm"][i]}" velocity="1"/></joint>'
        )
        parts.append(
            f'<link name="link_{i + 1}"><inertial><origin xyz="{v(lk["xyz"])}" '
            f'rpy="{v(lk["rpy"])}"/><mass value="{lk["mass"]!r}"/><inertia '
            + " ".join(f'{c}="{lk[c]!r}"' for c in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
            + "/></inertial></link>"
        )
    parts.append("</robot>")
    return "\n".join(parts)


@pytest.mark.parametrize("name", MODELS)
def test_dynamics_match_pinocchio_urdf_parser(rng: np.random.Generator, name: str) -> None:
    key, make = MODELS[name]
    ref = pin.buildModelFromXML(_urdf(key))
    ref.gravity = pin.Motion(np.array([0.0, 0.0, -DYN[key]["gravity_m_s2"]]), np.zeros(3))
    data = ref.createData()
    link7 = ref.getFrameId("link_7")
    robot = make(tool_offset=0.081, base="flange")  # URDF link 7 sits 0.081 m past the wrist
    S = np.diag(URDF_SIGN)
    for _ in range(N_RANDOM):
        q = _random_q(rng, robot)
        qu = URDF_SIGN * q
        pin.framesForwardKinematics(ref, data, qu)
        # Same arm: the URDF's link-7 origin is the model's TCP at every q.
        np.testing.assert_allclose(data.oMf[link7].translation, robot.fk(q)[:3, 3], atol=TOL_DYN)
        M_ref = pin.crba(ref, data, qu)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        np.testing.assert_allclose(robot.mass_matrix(q), S @ M_ref @ S, atol=TOL_DYN, rtol=0)
        g_ref = pin.computeGeneralizedGravity(ref, data, qu)
        np.testing.assert_allclose(robot.gravity(q), URDF_SIGN * g_ref, atol=TOL_DYN, rtol=0)


def test_link_masses_equal_the_source_and_inertias_are_positive_definite() -> None:
    for key, variant in (("iiwa7_R800", "iiwa7"), ("iiwa14_R820", "iiwa14")):
        links = load_iiwa(variant).links
        assert [lk.mass for lk in links] == [lk["mass"] for lk in DYN[key]["links"]]
        for lk in links:
            assert np.linalg.eigvalsh(lk.inertia).min() > 0.0


def test_a_urdf_of_another_arm_is_refused() -> None:
    p = load_iiwa("iiwa14")
    joints = [dict(j) for j in DYN["iiwa14_R820"]["joints"]]
    joints[2] = {**joints[2], "xyz": [0.01, 0.2045, 0.0]}  # joint 3 off the shoulder-elbow line
    with pytest.raises(InvalidInputError, match="joint 3 is not on the DH axis z2"):
        urdf_joint_signs(joints, p.dh, p.base_to_shoulder)
    with pytest.raises(InvalidInputError, match="unknown iiwa variant"):
        load_iiwa("iiwa9")  # type: ignore[arg-type]


def test_lwr_keeps_its_parameters() -> None:
    robot = lwr4()
    assert robot.params.urdf_joint_sign is None
    np.testing.assert_array_equal(robot.params.dh.d, [0, 0, 0.4, 0, 0.39, 0, 0])
    assert robot.params.base_to_shoulder == 0.3105
