"""The planned null-space reference: inside the limits, on the path, with the desired spool axis."""

import numpy as np
import pytest

from ropewind.control.reference import plan_joint_reference
from ropewind.exceptions import UnreachableError
from ropewind.path import QuarticSpline
from ropewind.robot import lwr4

TOL_FK_M = 1e-9  # FK of a planned configuration against the path point [m]
TOL_AXIS = 1e-9  # spool axis of a planned configuration against B_d


@pytest.fixture(scope="module")
def planned():
    robot = lwr4()
    th = np.linspace(0.0, 2.0 * np.pi, 15)
    pts = np.c_[0.5 + 0.08 * np.cos(th), 0.2 + 0.08 * np.sin(th), np.full_like(th, -0.15)]
    curve = QuarticSpline(pts)
    B_d = np.tile([0.0, 0.0, -1.0], (61, 1))
    return robot, curve, B_d, plan_joint_reference(robot, curve, B_d)


def test_reference_reaches_the_path_with_the_desired_axis(planned):
    robot, curve, B_d, ref = planned
    for k, th in enumerate(ref.theta):
        T = robot.fk(ref.q[k])
        np.testing.assert_allclose(T[:3, 3], curve(th), atol=TOL_FK_M)
        np.testing.assert_allclose(T[:3, 2], B_d[k], atol=TOL_AXIS)


def test_reference_within_limits_and_q7_constant(planned):
    robot, _, _, ref = planned
    assert np.all(ref.q >= robot.q_min) and np.all(ref.q <= robot.q_max)
    assert ref.min_margin_rad > 0.0
    np.testing.assert_allclose(ref.q[:, 6], 0.0)


def test_interpolation_and_slope(planned):
    _, _, _, ref = planned
    q = np.empty(7)
    dq = np.empty(7)
    th = 0.5 * (ref.theta[10] + ref.theta[11])
    ref.evaluate(th, q, dq)
    np.testing.assert_allclose(q, 0.5 * (ref.q[10] + ref.q[11]), atol=1e-12)
    np.testing.assert_allclose(dq, (ref.q[11] - ref.q[10]) / (ref.theta[11] - ref.theta[10]))
    np.testing.assert_allclose(ref(1.0), ref.q[-1], atol=1e-12)


def test_unreachable_path_is_reported():
    robot = lwr4()
    pts = np.array([[1.5, 0.0, 0.0], [1.6, 0.1, 0.0], [1.7, 0.0, 0.0]])  # beyond 0.79 m reach
    curve = QuarticSpline(pts)
    with pytest.raises(UnreachableError, match="joint limits"):
        plan_joint_reference(robot, curve, np.tile([0.0, 0.0, -1.0], (11, 1)))


def _mean_speed_ratio(robot, ref, times):
    """max |Δq_k| / (Δt_k q̇_max) over the plan's intervals, joints 1-6 (independent of the
    planner's own check)."""
    dq = np.abs(np.diff(ref.q[:, :6], axis=0))
    return float(np.max(dq / (np.diff(times)[:, None] * robot.dq_max[:6])))


@pytest.fixture(scope="module")
def iiwa14_pt_plan():
    """The shipped three-rod path with the PT frame on the LBR iiwa 14: the plan that clears
    the wrist singularity by the least (q6 ~ 10.7 deg) is among the best-margin ones, and its
    wrist joint would exceed the iiwa 14's 130 deg/s."""
    import dataclasses

    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_path, plan_traversal, robot_for

    sc = default_scenario().with_frame("pt")
    sc = sc.replace(robot=dataclasses.replace(sc.robot, model="iiwa14"))
    robot, curve = robot_for(sc), build_path(sc)
    tr = plan_traversal(sc, curve)
    thetas = np.linspace(0.0, 1.0, 301)
    idx = np.clip(np.searchsorted(tr.theta, thetas, side="right") - 1, 0, tr.theta.size - 1)
    times = tr.t[np.clip(np.searchsorted(tr.theta, thetas), 0, tr.theta.size - 1)]
    return robot, curve, tr.spool.spool_axis_desired[idx], times


@pytest.mark.slow
def test_planner_keeps_the_joint_speeds_within_the_velocity_limits(iiwa14_pt_plan):
    robot, curve, B_d, times = iiwa14_pt_plan
    blind = plan_joint_reference(robot, curve, B_d)
    assert _mean_speed_ratio(robot, blind, times) > 0.98  # the case this guards against
    ref = plan_joint_reference(robot, curve, B_d, sample_times=times, max_velocity_ratio=0.98)
    assert _mean_speed_ratio(robot, ref, times) <= 0.98
    # the margin to the joint limits is not given up for it
    assert ref.min_margin_rad == pytest.approx(blind.min_margin_rad, abs=1e-9)


def test_planner_rejects_bad_sample_times(planned):
    from ropewind.exceptions import InvalidInputError

    robot, curve, B_d, _ = planned
    with pytest.raises(InvalidInputError, match="sample_times"):
        plan_joint_reference(robot, curve, B_d, sample_times=np.linspace(1.0, 0.0, 61))
    with pytest.raises(InvalidInputError, match="sample_times"):
        plan_joint_reference(robot, curve, B_d, sample_times=np.zeros(5))


def test_follow_poses_reports_the_failing_sample(planned):
    """An unreachable pose in the middle: the error names its index and position."""
    from ropewind.control.reference import follow_poses

    robot, _, _, ref = planned
    Ts = np.array([robot.fk(q) for q in ref.q[:5]])
    Ts[3, :3, 3] = [2.0, 0.0, 0.0]  # beyond reach
    with pytest.raises(UnreachableError) as exc:
        follow_poses(robot, Ts, ref.psi, ref.q[0])
    assert exc.value.point_index == 3
    np.testing.assert_array_equal(exc.value.position, [2.0, 0.0, 0.0])
    assert "no continuous IK branch" in exc.value.reason
