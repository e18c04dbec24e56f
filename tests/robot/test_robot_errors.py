"""Input validation at the public boundary of RobotModel."""

from __future__ import annotations

import re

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


def test_validation_fast_path_returns_input_unchanged() -> None:
    from ropewind.robot.validation import check_q_dq, check_vec

    q = np.linspace(-1.0, 1.0, 7)
    assert check_vec(q, 7, "q", "rad") is q
    dq = np.ones(7)
    a, b = check_q_dq(q, dq)
    assert a is q and b is dq


@pytest.mark.parametrize(
    "x",
    [
        np.full(7, 1e308),  # the probe sum overflows to inf, the values are finite
        np.array([1e308, 1e308, -1e308, -1e308, 1e308, 1e308, 0.0]),
        np.full(7, -np.finfo(float).max),
    ],
)
def test_probe_overflow_falls_back_and_accepts(x: np.ndarray) -> None:
    from ropewind.robot.validation import check_q_dq, check_vec

    np.testing.assert_array_equal(check_vec(x, 7, "q", "rad"), x)
    a, b = check_q_dq(x, x)
    np.testing.assert_array_equal(a, x)
    np.testing.assert_array_equal(b, x)
    ROBOT.mass_matrix(x)
    ROBOT.nonlinear_effects(np.zeros(7), x)


def test_cancelling_infinities_and_messages_of_two_vector_calls() -> None:
    pm_inf = np.array([np.inf, -np.inf, 0.0, 0.0, 0.0, 0.0, 0.0])  # probe sum is NaN
    with pytest.raises(InvalidInputError, match=r"q \(joint angles\) must be finite.*element 0"):
        ROBOT.mass_matrix(pm_inf)
    bad = np.zeros(7)
    bad[2] = np.nan
    with pytest.raises(InvalidInputError, match=r"dq \(joint velocities\).*element 2"):
        ROBOT.nonlinear_effects(np.zeros(7), bad)
    with pytest.raises(InvalidInputError, match=r"^q \(joint angles\)"):
        ROBOT.coriolis(bad, bad)  # q is checked first
    with pytest.raises(InvalidInputError, match=r"dq \(joint velocities\) must have shape"):
        ROBOT.coriolis(np.zeros(7), np.zeros(6))


def test_other_dtypes_and_byte_orders_are_converted() -> None:
    q = np.linspace(-1.0, 1.0, 7)
    M = ROBOT.mass_matrix(q)
    for x in (q.astype(">f8"), np.repeat(q, 2)[::2], list(q)):
        np.testing.assert_allclose(ROBOT.mass_matrix(x), M, rtol=0, atol=1e-15)
    with pytest.raises(InvalidInputError, match="element 3"):
        ROBOT.mass_matrix(np.array([0, 0, 0, np.nan, 0, 0, 0], dtype=">f8"))
    np.testing.assert_array_equal(ROBOT.gravity(np.arange(7)), ROBOT.gravity(np.arange(7.0)))


def _pose() -> np.ndarray:
    return ROBOT.fk(np.array([0.3, 0.5, -0.2, 1.1, 0.4, -0.6, 0.2]))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda T: T.__setitem__((1, 2), np.nan), "must be finite"),
        (lambda T: T.__setitem__((3, 3), np.inf), "must be finite"),
        (lambda T: T.__setitem__((0, 0), T[0, 0] + 1e-3), "must be a rotation matrix"),
        (lambda T: T.__setitem__((slice(None, 3), 0), -T[:3, 0]), "must be a rotation matrix"),
        (lambda T: T.__setitem__((3, 1), 1e-6), "last row"),
        (lambda T: T.__setitem__((3, 3), 1.0 + 1e-6), "last row"),
    ],
)
def test_pose_validation_messages(edit, message: str) -> None:
    T = _pose()
    edit(T)
    with pytest.raises(InvalidInputError, match=message):
        ROBOT.ik(T, 0.2)
    with pytest.raises(InvalidInputError, match=message):
        ROBOT.ik_all(T, 0.2)


def test_pose_fast_path_agrees_with_full_check(rng: np.random.Generator) -> None:
    """The scalar fast path accepts only what the numpy check accepts (borderline -> full)."""
    ik = ROBOT._ik
    T0 = _pose()
    assert ik._check_pose(T0) is T0
    for scale in (1e-9, 1e-7, 4e-7, 6e-7, 1e-6, 3e-6):
        for _ in range(50):
            T = T0.copy()
            T[:3, :3] += rng.normal(scale=scale, size=(3, 3))
            T[3, 3] += rng.choice([0.0, 1e-10, 1e-8])
            try:
                full = ik._check_pose_full(T)
            except InvalidInputError as exc:
                with pytest.raises(InvalidInputError, match="^" + re.escape(str(exc)) + "$"):
                    ik._check_pose(T)
                continue
            np.testing.assert_array_equal(ik._check_pose(T), full)
    huge = np.full((4, 4), 1e308)  # probe sum overflows: the full check decides
    with np.errstate(over="ignore"), pytest.raises(InvalidInputError, match="rotation matrix"):
        ik._check_pose(huge)
