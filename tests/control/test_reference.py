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
