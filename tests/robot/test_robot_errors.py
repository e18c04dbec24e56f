"""Input validation at the public boundary of RobotModel."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError, RopewindError
from ropewind.robot import lwr4

ROBOT = lwr4()


@pytest.mark.parametrize(
    "call",
    [
        lambda x: ROBOT.fk(x),
        lambda x: ROBOT.jacobian(x),
        lambda x: ROBOT.mass_matrix(x),
        lambda x: ROBOT.gravity(x),
        lambda x: ROBOT.link_poses(x),
        lambda x: ROBOT.com_jacobians(x),
        lambda x: ROBOT.arm_angle(x),
        lambda x: ROBOT.coriolis(np.zeros(7), x),
        lambda x: ROBOT.nonlinear_effects(np.zeros(7), x),
        lambda x: ROBOT.forward_dynamics(np.zeros(7), np.zeros(7), x),
        lambda x: ROBOT.forward_dynamics(np.zeros(7), np.zeros(7), np.zeros(7), x),
    ],
)
def test_wrong_shape_and_nan_rejected(call) -> None:
    with pytest.raises(InvalidInputError, match=r"shape \(7,\)"):
        call(np.zeros(6))
    with pytest.raises(InvalidInputError, match=r"shape \(7,\)"):
        call(np.zeros((7, 1)))
    bad = np.zeros(7)
    bad[4] = np.nan
    with pytest.raises(InvalidInputError, match="element 4"):
        call(bad)
    with pytest.raises(InvalidInputError, match="finite"):
        call(np.array([0, 0, 0, np.inf, 0, 0, 0.0]))
    with pytest.raises(InvalidInputError):
        call("abc")


def test_lists_and_non_contiguous_arrays_accepted() -> None:
    q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    T = ROBOT.fk(q)
    np.testing.assert_allclose(ROBOT.fk(np.array(q * 2)[::2][:7] * 0 + np.array(q)), T)
    np.testing.assert_allclose(ROBOT.fk(np.repeat(q, 2)[::2]), T)


def test_huge_finite_values_pass_finiteness_probe() -> None:
    q = np.full(7, 1e200)  # q.dot(q) overflows, but the values are finite
    ROBOT.fk(q)


def test_model_options_validated() -> None:
    with pytest.raises(InvalidInputError, match="base"):
        lwr4(base="table")
    with pytest.raises(InvalidInputError, match="tool_offset"):
        lwr4(tool_offset=float("nan"))
    with pytest.raises(InvalidInputError, match="payload"):
        lwr4(payload=1.0)
    with pytest.raises(InvalidInputError, match="reduced_inertia"):
        lwr4(reduced_inertia=np.ones(3))
    assert issubclass(InvalidInputError, RopewindError) and issubclass(
        InvalidInputError, ValueError
    )
