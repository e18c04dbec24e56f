"""The hot-path RobotWorkspace: one dynamics pass (compiled or Pinocchio's), results equal to
the plain API."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_pose_close
from ropewind.exceptions import InvalidInputError
from ropewind.robot import Payload, RobotWorkspace, iiwa14, lwr4

TOL_EXACT = 1e-12
H = 1e-6
TOL_DJDQ_FD = 1e-7
DYNAMICS = ("compiled", "pinocchio")


@pytest.mark.parametrize("dynamics", DYNAMICS)
def test_workspace_equals_model(rng: np.random.Generator, dynamics: str) -> None:
    robot = lwr4(tool_offset=0.1, base="flange", payload=Payload(0.5))
    ws = robot.workspace(dynamics)
    assert isinstance(ws, RobotWorkspace) and ws.dynamics == dynamics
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


@pytest.mark.parametrize("dynamics", DYNAMICS)
def test_dJdq_matches_finite_difference_of_J(rng: np.random.Generator, dynamics: str) -> None:
    robot = lwr4(tool_offset=0.12)
    ws = robot.workspace(dynamics)
    for _ in range(10):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(size=7)
        ws.update(q, dq)
        Jdot = (robot.jacobian(q + H * dq) - robot.jacobian(q - H * dq)) / (2 * H)
        np.testing.assert_allclose(ws.dJdq, Jdot @ dq, atol=TOL_DJDQ_FD)


@pytest.mark.parametrize("dynamics", DYNAMICS)
def test_two_workspaces_are_independent(rng: np.random.Generator, dynamics: str) -> None:
    robot = lwr4()
    a, b = robot.workspace(dynamics), robot.workspace(dynamics)
    q1, q2 = rng.uniform(robot.q_min, robot.q_max, size=(2, 7))
    a.update(q1, np.zeros(7))
    M1 = a.M.copy()
    b.update(q2, np.zeros(7))
    np.testing.assert_array_equal(a.M, M1)


@pytest.mark.parametrize("dynamics", DYNAMICS)
def test_workspace_equals_public_methods_at_random_states(
    rng: np.random.Generator, dynamics: str
) -> None:
    """Every workspace array equals the public method at many random states (views stay live)."""
    for robot in (
        lwr4(), lwr4(tool_offset=0.1, base="flange", payload=Payload(0.5)), iiwa14(tool_offset=0.1)
    ):  # fmt: skip
        ws = robot.workspace(dynamics)
        for _ in range(50):
            q = rng.uniform(robot.q_min, robot.q_max)
            dq = rng.normal(scale=2.0, size=7)
            ws.update(q, dq)
            np.testing.assert_allclose(ws.M, robot.mass_matrix(q), rtol=0, atol=TOL_EXACT)
            np.testing.assert_array_equal(ws.M, ws.M.T)
            np.testing.assert_allclose(
                ws.nle, robot.nonlinear_effects(q, dq), rtol=0, atol=TOL_EXACT
            )
            np.testing.assert_allclose(ws.J, robot.jacobian(q), rtol=0, atol=TOL_EXACT)
            np.testing.assert_allclose(ws.T, robot.fk(q), rtol=0, atol=TOL_EXACT)
            np.testing.assert_array_equal(ws.T[3], [0.0, 0.0, 0.0, 1.0])
            # nle is RNEA at ddq = 0 (dJdq has no public counterpart: finite-difference test)
            np.testing.assert_allclose(
                ws.nle, robot.inverse_dynamics(q, dq, np.zeros(7)), rtol=0, atol=TOL_EXACT
            )


def test_workspace_M_and_nle_are_read_only_views_of_pinocchio_data() -> None:
    robot = lwr4()
    ws = robot.workspace("pinocchio")
    ws.update(np.full(7, 0.3), np.full(7, 0.2))
    assert np.shares_memory(ws.M, ws._data.M) and np.shares_memory(ws.nle, ws._data.nle)
    for a in (ws.M, ws.nle):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0] = 1.0
    # every entry is rewritten on each update, both triangles of M
    ws._data.M[:] = np.nan
    ws._data.nle[:] = np.nan
    ws.update(np.full(7, -0.4), np.full(7, 0.5))
    assert np.isfinite(ws.M).all() and np.isfinite(ws.nle).all()
    np.testing.assert_array_equal(ws.M, ws.M.T)


def test_update_kinematics_matches_full_update(rng):
    """The kinematics-only update gives the same pose and Jacobian as the full one."""
    robot = lwr4(tool_offset=0.05)
    full, kin = robot.workspace(), robot.workspace()
    for _ in range(20):
        q = rng.uniform(robot.q_min, robot.q_max)
        full.update(q, rng.normal(size=7))
        kin.update_kinematics(q)
        np.testing.assert_allclose(kin.T, full.T, atol=1e-14)
        np.testing.assert_allclose(kin.J, full.J, atol=1e-14)
        np.testing.assert_allclose(kin.T, robot.fk(q), atol=1e-14)


def test_compiled_workspace_rewrites_every_entry_and_is_read_only() -> None:
    """The compiled dynamics own M, nle and the joint terms: read-only to callers, every
    entry rewritten by each update (both triangles of M), and equal to Pinocchio's pass."""
    robot = lwr4(tool_offset=0.1)
    ws, ref = robot.workspace(), robot.workspace("pinocchio")
    assert ws.dynamics == "compiled" and ws.dynamics_buffer.size > 0
    assert ref.dynamics_buffer.size == 0
    for a in (ws.M, ws.nle):
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0] = 1.0
    fv = ws.frame_views
    own = (ws._dyn_args[1], ws._dyn_args[2], fv.Jw, fv.R_j, fv.p_j, fv.v_j, fv.a_j)
    for a in own:
        a[...] = np.nan
    q, dq = np.full(7, -0.4), np.full(7, 0.5)
    ws.update(q, dq)
    ref.update(q, dq)
    for a in own + (ws.J, ws.dJdq, ws.T):
        assert np.isfinite(a).all()
    for name in ("Jw", "R_j", "p_j", "v_j", "a_j"):
        np.testing.assert_allclose(
            getattr(fv, name), getattr(ref.frame_views, name), rtol=0, atol=TOL_EXACT
        )
    for name in ("M", "nle", "J", "dJdq", "T"):
        np.testing.assert_allclose(getattr(ws, name), getattr(ref, name), rtol=0, atol=TOL_EXACT)


def test_workspace_refuses_an_unknown_dynamics() -> None:
    with pytest.raises(InvalidInputError, match="dynamics must be"):
        lwr4().workspace("numpy")
