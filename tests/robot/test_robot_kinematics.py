"""Forward kinematics and Jacobians against an independent DH product and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from robot_reference import dh_frames, point_jacobian, tcp_pose

from helpers import assert_pose_close, finite_difference
from ropewind.robot import RobotModel, lwr4
from ropewind.robot.params import load_lwr4p

N_RANDOM = 50
TOL_JAC_FD = 1e-7  # central difference h = 1e-6 on smooth trig functions
TOL_EXACT = 1e-12


def _random_q(rng: np.random.Generator, robot: RobotModel) -> np.ndarray:
    return rng.uniform(robot.q_min, robot.q_max)


def test_params_are_si_and_read_only() -> None:
    p = load_lwr4p()
    np.testing.assert_allclose(p.q_max, np.deg2rad([170, 120, 170, 120, 170, 120, 170]))
    np.testing.assert_allclose(p.dh.d, [0, 0, 0.4, 0, 0.39, 0, 0])
    assert sum(lk.mass for lk in p.links) == pytest.approx(17.2915, abs=1e-4)
    assert [lk.inertia_is_psd for lk in p.links] == [False, True, True, True, False, False, False]
    robot = lwr4()
    for arr in (robot.q_min, robot.q_max, robot.dq_max, robot.tau_max, p.links[0].com):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert robot.dof == 7
    np.testing.assert_allclose(robot.tau_max, [176, 176, 100, 100, 100, 38, 38])
    np.testing.assert_allclose(robot.dq_max, np.deg2rad([110, 110, 128, 128, 204, 184, 184]))


def test_zero_configuration_points_up() -> None:
    T = lwr4().fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.79], atol=TOL_EXACT)
    T = lwr4(tool_offset=0.1, base="flange").fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.3105 + 0.79 + 0.1], atol=TOL_EXACT)


@pytest.mark.parametrize("tool,base", [(0.0, "shoulder"), (0.12, "shoulder"), (0.05, "flange")])
def test_fk_matches_dh_product(rng: np.random.Generator, tool: float, base: str) -> None:
    robot = lwr4(tool_offset=tool, base=base)
    z0 = 0.3105 if base == "flange" else 0.0
    p = load_lwr4p()
    for _ in range(N_RANDOM):
        q = _random_q(rng, robot)
        assert_pose_close(robot.fk(q), tcp_pose(p, q, tool, z0))
        frames = robot.link_poses(q)
        ref = dh_frames(p, q, z0)
        assert frames.shape == (8, 4, 4)
        for k in range(8):
            assert_pose_close(frames[k], ref[k])


def _rotation_vee_derivative(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Angular-velocity Jacobian from S(w) = dR/dt R^T, Eq. (2.39), by finite differences."""
    R0 = robot.fk(q)[:3, :3]
    dR = finite_difference(lambda x: robot.fk(x)[:3, :3], q)  # (3, 3, 7)
    Jw = np.empty((3, 7))
    for j in range(7):
        S = dR[:, :, j] @ R0.T
        Jw[:, j] = [S[2, 1], S[0, 2], S[1, 0]]
    return Jw


def test_tcp_jacobian_matches_finite_differences(rng: np.random.Generator) -> None:
    robot = lwr4(tool_offset=0.1)
    for _ in range(10):
        q = _random_q(rng, robot)
        J = robot.jacobian(q)
        assert J.shape == (6, 7)
        Jv = finite_difference(lambda x: robot.fk(x)[:3, 3], q)  # Eq. (2.33)
        np.testing.assert_allclose(J[:3], Jv, atol=TOL_JAC_FD)
        np.testing.assert_allclose(J[3:], _rotation_vee_derivative(robot, q), atol=TOL_JAC_FD)


def test_com_jacobians_match_fd_and_reference(rng: np.random.Generator) -> None:
    robot = lwr4()
    p = load_lwr4p()
    for _ in range(5):
        q = _random_q(rng, robot)
        Jc = robot.com_jacobians(q)
        assert Jc.shape == (7, 6, 7)
        frames = dh_frames(p, q)
        pc_fd = finite_difference(lambda x: robot.com_positions(x), q)  # (7, 3, 7)
        for i in range(7):
            pc = frames[i + 1][:3, 3] + frames[i + 1][:3, :3] @ p.links[i].com
            np.testing.assert_allclose(robot.com_positions(q)[i], pc, atol=TOL_EXACT)
            np.testing.assert_allclose(Jc[i], point_jacobian(frames, pc, i + 1), atol=TOL_EXACT)
            np.testing.assert_allclose(Jc[i][:3], pc_fd[i], atol=TOL_JAC_FD)
            assert np.all(Jc[i][:, i + 1 :] == 0.0)
