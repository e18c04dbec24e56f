"""Tests of QuarticSpline: interpolation, C³ continuity, boundary conditions, arc length."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import assert_derivative
from ropewind.exceptions import InvalidInputError
from ropewind.path import Curve, QuarticSpline
from ropewind.path.spline import MIN_POINT_DISTANCE_M

TOL_INTERP_M = 1e-12  # interpolation of the taught points [m]
TOL_CONT_REL = 1e-9  # left/right derivative agreement at knots, relative to max |derivative|
TOL_ARC_REL = 1e-12  # arc length against a much finer quadrature
TOL_THETA = 1e-12


def _random_points(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.cumsum(rng.normal(scale=0.05, size=(n, 3)), axis=0)


def _left_limits(S: QuarticSpline, order: int) -> np.ndarray:
    """Derivative at the right end of each segment (left limit at the interior knots)."""
    h = np.diff(S.breakpoints)[:-1]
    c = S.coefficients[:-1]
    out = np.zeros((h.size, 3))
    fact = [1, 1, 2, 6, 24]
    for j in range(order, 5):
        out += fact[j] / fact[j - order] * c[:, j] * h[:, None] ** (j - order)
    return out


def _check_c3(S: QuarticSpline) -> None:
    inner = S.breakpoints[1:-1]
    for order in range(4):
        right = S(inner, order)
        left = _left_limits(S, order)
        scale = max(np.abs(S(np.linspace(0, 1, 401), order)).max(), 1e-300)
        np.testing.assert_allclose(left, right, rtol=0, atol=TOL_CONT_REL * scale)


def test_is_a_curve(rng):
    S = QuarticSpline(_random_points(rng, 8))
    assert isinstance(S, Curve)
    assert S(0.3).shape == (3,)
    assert S(np.linspace(0, 1, 7), 2).shape == (7, 3)
    assert S.derivatives(0.3).shape == (4, 3)
    assert S.knots.shape == (8,) and S.points.shape == (8, 3)
    assert S.knots[0] == 0.0 and S.knots[-1] == 1.0


def test_interpolates_at_chord_length_knots(rng):
    pts = _random_points(rng, 20)
    S = QuarticSpline(pts)
    np.testing.assert_allclose(S(S.knots), pts, atol=TOL_INTERP_M, rtol=0)
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(np.diff(S.knots), chords / chords.sum(), rtol=1e-12)


def test_c3_continuity_and_fourth_derivative_jumps(rng):
    S = QuarticSpline(_random_points(rng, 25))
    _check_c3(S)
    inner = S.breakpoints[1:-1]
    jumps = np.linalg.norm(S.fourth_derivative(inner) - 24.0 * S.coefficients[:-1, 4], axis=1)
    assert np.all(jumps > 1e-6 * np.abs(24.0 * S.coefficients[:, 4]).max())


def test_boundary_conditions_natural(rng):
    S = QuarticSpline(_random_points(rng, 12))
    scale = np.abs(S(np.linspace(0, 1, 101), 2)).max()
    np.testing.assert_allclose(S(0.0, 2), 0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(S(1.0, 2), 0.0, atol=1e-10 * scale)


def test_reversal_symmetric(rng):
    """Natural end conditions and midpoint breakpoints: independent of the point order."""
    pts = _random_points(rng, 15)
    S, R = QuarticSpline(pts), QuarticSpline(pts[::-1])
    th = np.linspace(0, 1, 301)
    np.testing.assert_allclose(S(th), R(1.0 - th), atol=1e-10)


def test_reproduces_a_line_exactly():
    pts = np.array([[0.0, 0, 0], [0.1, 0.2, 0.3], [0.15, 0.3, 0.45], [0.4, 0.8, 1.2]])
    S = QuarticSpline(pts)
    th = np.linspace(0, 1, 51)
    np.testing.assert_allclose(S(th), th[:, None] * pts[-1], atol=1e-12)
    assert S.length == pytest.approx(np.linalg.norm(pts[-1]), rel=1e-13)


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(3, 30),
    seed=st.integers(0, 2**32 - 1),
    spread=st.floats(0.0, 1.0),
)
def test_c3_property(n, seed, spread):
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(n - 1, 3))
    steps /= np.linalg.norm(steps, axis=1, keepdims=True)
    lens = 0.01 * np.exp(spread * rng.normal(size=(n - 1, 1)))  # uneven spacing
    pts = np.concatenate((np.zeros((1, 3)), np.cumsum(steps * lens, axis=0)))
    try:
        S = QuarticSpline(pts)
    except InvalidInputError as exc:  # random walks may fold back into a cusp
        assert "not regular" in str(exc)
        return
    np.testing.assert_allclose(S(S.knots), pts, atol=1e-12)
    _check_c3(S)


def test_derivatives_match_finite_differences(rng):
    S = QuarticSpline(_random_points(rng, 10))
    for th in (0.05, 0.33, 0.71):
        for k in range(3):
            assert_derivative(
                lambda t, k=k: S(float(t[0]), k),
                lambda t, k=k: S(float(t[0]), k + 1)[:, None],
                np.array([th]),
                rtol=1e-5,
                atol=1e-6 * np.abs(S(th, k + 1)).max(),
            )


def test_derivatives_rows_equal_call(rng):
    S = QuarticSpline(_random_points(rng, 10))
    for th in (0.0, 0.2, S.knots[3], 0.999, 1.0):
        D = S.derivatives(th)
        for k in range(4):
            scale = np.abs(S(np.linspace(0, 1, 101), k)).max()
            np.testing.assert_allclose(D[k], S(th, k), rtol=1e-13, atol=1e-14 * scale)


def test_arc_length_exact_and_inverse(rng):
    S = QuarticSpline(_random_points(rng, 12))
    th = np.linspace(0.0, 1.0, 200_001)
    sp = np.linalg.norm(S(th, 1), axis=1)
    # composite Simpson on a very fine grid as an independent reference
    ref = (th[1] - th[0]) / 3 * (sp[0] + sp[-1] + 4 * sp[1:-1:2].sum() + 2 * sp[2:-1:2].sum())
    assert S.length == pytest.approx(ref, rel=TOL_ARC_REL * 100)
    assert S.arc_length(1.0) == pytest.approx(S.length, rel=1e-15)
    assert S.arc_length(0.0) == 0.0
    s = np.linspace(0.0, S.length, 37)
    theta = S.theta_at_arc_length(s)
    np.testing.assert_allclose(S.arc_length(theta), s, rtol=0, atol=TOL_ARC_REL * S.length)
    assert np.all(np.diff(theta) > 0)
    th_mid = 0.4321
    assert S.theta_at_arc_length(S.arc_length(th_mid)) == pytest.approx(th_mid, abs=TOL_THETA)


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (np.zeros((4, 2)), "shape"),
        (np.zeros(6), "shape"),
        (np.array([[0.0, 0, 0], [1, 0, 0]]), "at least 3"),
        (np.array([[0.0, 0, 0], [1, 0, 0], [np.nan, 0, 0]]), "point 2"),
        (np.array([[0.0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0]]), "points 1 and 2"),
        ([["a", 1, 2]] * 3, "numeric"),
    ],
)
def test_rejects_bad_input(points, match):
    with pytest.raises(InvalidInputError, match=match):
        QuarticSpline(points)


def test_rejects_nearly_repeated_points():
    pts = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.1 + 0.1 * MIN_POINT_DISTANCE_M, 0, 0]])
    with pytest.raises(InvalidInputError, match="repeated"):
        QuarticSpline(pts)


def test_rejects_cusp():
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1e-3, 0], [1.0, 2e-3, 0]])
    with pytest.raises(InvalidInputError, match="not regular"):
        QuarticSpline(pts)


def test_rejects_theta_outside_domain(rng):
    S = QuarticSpline(_random_points(rng, 5))
    with pytest.raises(InvalidInputError, match="outside"):
        S(1.1)
    with pytest.raises(InvalidInputError, match="order"):
        S(0.5, 4)


def test_arrays_read_only(rng):
    pts = _random_points(rng, 5)
    S = QuarticSpline(pts)
    pts[0] = 99.0  # copied in
    assert S.points[0, 0] != 99.0
    for a in (S.points, S.knots, S.coefficients):
        with pytest.raises(ValueError):
            a[0] = 0.0


def test_breakpoints_between_taught_points(rng):
    S = QuarticSpline(_random_points(rng, 9))
    k, b = S.knots, S.breakpoints
    assert b.shape == (8,) and S.n_segments == 7 and S.coefficients.shape == (7, 5, 3)
    np.testing.assert_allclose(b[1:-1], 0.5 * (k[1:-2] + k[2:-1]), rtol=1e-15)
    assert b[0] == 0.0 and b[-1] == 1.0


def test_no_alternating_ripple_on_a_circle():
    """Evenly spaced points on a circle: curvature stays within 1 % of 1/r (no z = -1 mode)."""
    r = 0.08
    a = np.linspace(0, 2.5 * np.pi, 40)
    S = QuarticSpline(np.c_[r * np.cos(a), r * np.sin(a), np.zeros_like(a)])
    th = np.linspace(0.15, 0.85, 2001)
    d1, d2 = S(th, 1), S(th, 2)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3
    np.testing.assert_allclose(kappa, 1 / r, rtol=0.01)
