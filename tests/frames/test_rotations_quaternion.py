"""Quaternion helpers of ropewind.rotations (used by the frames and the spool layer)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.rotations import (
    quat_angle,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_multiply,
    quat_to_matrix,
)

TOL = 1e-12


def test_matrix_round_trip(rng: np.random.Generator) -> None:
    for _ in range(200):
        R = random_rotation(rng)
        q = quat_from_matrix(R)
        assert abs(np.linalg.norm(q) - 1.0) < TOL
        np.testing.assert_allclose(quat_to_matrix(q), R, atol=TOL)
        np.testing.assert_allclose(quat_to_matrix(-q), R, atol=TOL)  # q and -q: same rotation


def test_product_is_matrix_product(rng: np.random.Generator) -> None:
    for _ in range(50):
        Ra, Rb = random_rotation(rng), random_rotation(rng)
        q = quat_multiply(quat_from_matrix(Ra), quat_from_matrix(Rb))  # Eq. (3.62b)
        np.testing.assert_allclose(quat_to_matrix(q), Ra @ Rb, atol=TOL)
        qa = quat_from_matrix(Ra)
        np.testing.assert_allclose(quat_multiply(qa, quat_conjugate(qa)), [1, 0, 0, 0], atol=TOL)


def test_axis_angle_and_angle() -> None:
    q = quat_from_axis_angle([0, 0, 2.0], 0.3)
    R = quat_to_matrix(q)
    np.testing.assert_allclose(R @ [1.0, 0, 0], [math.cos(0.3), math.sin(0.3), 0], atol=TOL)
    assert quat_angle(q) == pytest.approx(0.3)
    assert quat_angle(-q) == pytest.approx(0.3)


@pytest.mark.parametrize(
    "call",
    [
        lambda: quat_from_matrix(np.diag([1.0, 1.0, -1.0])),
        lambda: quat_from_matrix(np.eye(2)),
        lambda: quat_multiply([1, 0, 0], [1, 0, 0, 0]),
        lambda: quat_to_matrix([0, 0, 0, 0]),
        lambda: quat_from_axis_angle([0, 0, 0], 1.0),
    ],
)
def test_invalid_input_raises(call) -> None:
    with pytest.raises(InvalidInputError):
        call()
