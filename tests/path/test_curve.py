"""Tests of the Curve protocol and the analytic curves Helix and Line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import assert_derivative
from ropewind.exceptions import InvalidInputError
from ropewind.path import Curve, Helix, Line

TOL_EXACT = 1e-14


def test_helix_formula():
    r, pitch, n = 0.08, 0.02, 1.25
    H = Helix(r, pitch, n, center=(0.45, 0.30, -0.16), phase=0.3)
    assert isinstance(H, Curve)
    th = np.linspace(0, 1, 11)
    a = 2 * math.pi * n * th + 0.3
    expected = np.c_[0.45 + r * np.cos(a), 0.30 + r * np.sin(a), -0.16 + pitch * n * th]
    np.testing.assert_allclose(H(th), expected, atol=TOL_EXACT)
    assert H.length == pytest.approx(n * math.hypot(2 * math.pi * r, pitch), rel=1e-15)
    c = pitch / (2 * math.pi)
    assert H.curvature == pytest.approx(r / (r * r + c * c))
    assert H.torsion == pytest.approx(c / (r * r + c * c))
    speeds = np.linalg.norm(H(th, 1), axis=1)
    np.testing.assert_allclose(speeds, H.length, rtol=1e-14)
    assert H.arc_length(0.5) == pytest.approx(0.5 * H.length)


@pytest.mark.parametrize(
    "curve",
    [Helix(0.1, 0.03, 2.0, phase=0.7), Line(np.array([0.1, 0.2, 0.3]), np.array([0.4, -0.2, 0.1]))],
)
def test_derivatives_consistent(curve):
    for th in (0.0, 0.37, 1.0):
        D = curve.derivatives(th)
        assert D.shape == (4, 3)
        for k in range(4):
            np.testing.assert_allclose(D[k], curve(th, k), atol=TOL_EXACT)
    for k in range(3):
        assert_derivative(
            lambda t, k=k: curve(float(t[0]), k),
            lambda t, k=k: curve(float(t[0]), k + 1)[:, None],
            np.array([0.41]),
            rtol=1e-6,
            atol=1e-6 * max(np.abs(curve(0.41, k + 1)).max(), 1e-3),
        )


def test_line():
    L = Line(np.zeros(3), np.array([3.0, 4.0, 0.0]))
    assert L.length == pytest.approx(5.0)
    np.testing.assert_allclose(L(0.5), [1.5, 2.0, 0.0])
    np.testing.assert_allclose(L(np.array([0.2, 0.4]), 2), 0.0)


def test_bad_input():
    with pytest.raises(InvalidInputError, match="radius"):
        Helix(0.0, 0.1, 1.0)
    with pytest.raises(InvalidInputError, match="turns"):
        Helix(0.1, 0.1, -1.0)
    with pytest.raises(InvalidInputError, match="coincide"):
        Line(np.ones(3), np.ones(3))
    with pytest.raises(InvalidInputError, match="outside"):
        Helix(0.1, 0.1, 1.0)(np.array([0.5, 1.5]))
    with pytest.raises(InvalidInputError, match="order"):
        Line(np.zeros(3), np.ones(3))(0.5, order=-1)
