"""The hot-path RobotWorkspace: one Pinocchio pass, results equal to the plain API."""

from __future__ import annotations

import numpy as np

from helpers import assert_pose_close
from ropewind.robot import Payload, RobotWorkspace, lwr4

TOL_EXACT = 1e-12
H = 1e-6
TOL_DJDQ_FD = 1e-7


def test_workspace_equals_model(rng: np.random.Generator) -> None:
    robot = lwr4(tool_offset=0.1, base="flange", payload=Payload(0.5))
    ws = robot.workspace()
    assert isinstance(ws, RobotWorkspace)
    arrays = (ws.M, ws.nle, ws.J, ws.dJdq, ws.T, ws.p, ws.R)
    for _ in range(20):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(size=7)
        ws.update(q, dq)
        np.testing.assert_allclose(ws.M, robot.mass_matrix(q), atol=TOL_EXACT)
        np.testing.assert_array_equal(ws.M, ws.M.T)
        np.testing.assert_allclose(ws.nle, robot.nonlinear_effects(q, dq), atol=TOL_EXACT)
        np.testing.assert_allclose(ws.J, robot.jacobian(q), atol=TOL_EXACT)
        assert_pose_close(ws.T, robot.fk(q))
        np.testing.assert_array_equal(ws.p, ws.T[:3, 3])
        np.testing.assert_array_equal(ws.R, ws.T[:3, :3])
    # arrays are filled in place, never replaced
    for a, b in zip(arrays, (ws.M, ws.nle, ws.J, ws.dJdq, ws.T, ws.p, ws.R), strict=True):
        assert a is b


def test_dJdq_matches_finite_difference_of_J(rng: np.random.Generator) -> None:
    robot = lwr4(tool_offset=0.12)
    ws = robot.workspace()
    for _ in range(10):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(size=7)
        ws.update(q, dq)
        Jdot = (robot.jacobian(q + H * dq) - robot.jacobian(q - H * dq)) / (2 * H)
        np.testing.assert_allclose(ws.dJdq, Jdot @ dq, atol=TOL_DJDQ_FD)


def test_two_workspaces_are_independent(rng: np.random.Generator) -> None:
    robot = lwr4()
    a, b = robot.workspace(), robot.workspace()
    q1, q2 = rng.uniform(robot.q_min, robot.q_max, size=(2, 7))
    a.update(q1, np.zeros(7))
    M1 = a.M.copy()
    b.update(q2, np.zeros(7))
    np.testing.assert_array_equal(a.M, M1)
