"""Tests of the orthogonal projection (Eq. 3.20-3.31, 4.22-4.27)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from ropewind.exceptions import ProjectionError
from ropewind.path import (
    ArcLengthAccumulator,
    Helix,
    Line,
    Projector,
    QuarticSpline,
    arc_length_increment,
    dtheta_star_dt,
)

TOL_THETA = 1e-8  # projection against brute force (bounded Brent to 1e-12)
TOL_ORTH = 1e-9  # |(y - sigma)^T e_par| at theta* [m], Eq. (3.21)


def _wavy_spline() -> QuarticSpline:
    th = np.linspace(0, 1, 25)
    pts = np.c_[th, 0.2 * np.sin(2 * np.pi * th), 0.1 * np.cos(3 * np.pi * th)]
    return QuarticSpline(pts)


def _brute_force(curve, y) -> float:
    th = np.linspace(0, 1, 20001)
    d2 = np.sum((curve(th) - y) ** 2, axis=1)
    j = int(np.argmin(d2))
    lo, hi = th[max(j - 1, 0)], th[min(j + 1, th.size - 1)]
    res = minimize_scalar(
        lambda t: float(np.sum((curve(t) - y) ** 2)),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-13},
    )
    return float(res.x)


def test_global_projection_matches_brute_force(rng):
    S = _wavy_spline()
    for _ in range(25):
        th = rng.uniform(0.02, 0.98)
        y = S(th) + rng.normal(scale=0.02, size=3)
        r = S.project(y)
        assert r.feasible and r.converged
        assert r.theta_star == pytest.approx(_brute_force(S, y), abs=TOL_THETA)
        assert r.distance == pytest.approx(np.linalg.norm(y - S(r.theta_star)), rel=1e-12)


def test_global_start_candidates_are_the_sampled_local_minima(rng):
    """The compiled candidate search equals the plain NumPy statement of it: local minima of
    the sampled squared distance (ends included), nearest first."""
    S = _wavy_spline()
    pr = Projector(S)
    samples, thetas = pr._samples, pr._theta_samples
    for _ in range(200):
        y = rng.uniform(-0.3, 1.3, size=3)
        d2 = np.sum((samples - y) ** 2, axis=1)
        pad = np.concatenate(([np.inf], d2, [np.inf]))
        loc = np.flatnonzero((d2 <= pad[:-2]) & (d2 <= pad[2:]))
        loc = loc[np.argsort(d2[loc], kind="stable")][:6]
        assert pr.global_start(y) == [float(thetas[i]) for i in loc]
    assert len(pr.global_start(S(0.5) + np.array([0.0, 0.0, 0.5]))) >= 1


def test_candidate_order_with_ties_is_a_stable_sort(rng):
    """Equal distances keep the lower sample index first, as the stable argsort did, also when
    fewer minima than asked for exist (samples on an integer grid make ties common)."""
    from ropewind.path.projection import _sampled_minima

    for _ in range(2000):
        k = int(rng.integers(1, 40))
        samples = rng.integers(0, 3, size=(k, 3)).astype(float)
        y = rng.integers(0, 3, size=3).astype(float)
        n = int(rng.integers(1, 8))
        d2 = np.sum((samples - y) ** 2, axis=1)
        pad = np.concatenate(([np.inf], d2, [np.inf]))
        loc = np.flatnonzero((d2 <= pad[:-2]) & (d2 <= pad[2:]))
        want = loc[np.argsort(d2[loc], kind="stable")][:n]
        assert list(_sampled_minima(samples, y, n)) == list(want)


def test_warm_start_tracks_moving_point(rng):
    S = _wavy_spline()
    P = Projector(S)
    theta = P.project(S(0.1) + 0.005).theta_star
    for th in np.linspace(0.1, 0.9, 200):
        y = S(th) + np.array([0.0, 0.004, -0.003])
        r = P.project(y, theta)
        assert r.feasible and r.iterations <= 6
        theta = r.theta_star
        assert abs(theta - th) < 0.02


def test_alpha_beta_definitions():
    H = Helix(radius=0.1, pitch=0.0, turns=1.0)  # a circle
    # A point at radius 0.06 inside the circle: alpha = (y - sigma)^T sigma'' / |sigma'|^2
    y = np.array([0.06 * math.cos(1.0), 0.06 * math.sin(1.0), 0.0])
    r = Projector(H).project(y, 1.0 / (2 * math.pi))
    assert r.theta_star == pytest.approx(1.0 / (2 * math.pi), abs=1e-12)
    assert r.alpha == pytest.approx(0.4, abs=1e-12)  # 1 - 0.06 / 0.1
    assert r.beta == pytest.approx(1.0 / 0.6, rel=1e-12)
    assert r.distance == pytest.approx(0.04, abs=1e-12)
    assert not r.at_end


def test_infeasible_is_reported_and_strict_raises():
    H = Helix(radius=0.1, pitch=0.0, turns=1.0)  # circle about the origin
    y = np.array([0.004, 0.0, 0.0])  # near the centre of curvature: alpha = 1 - 0.096 / 0.1
    r = Projector(H).project(y, 0.0)
    assert r.feasible and r.alpha == pytest.approx(0.96, abs=1e-12)
    P = Projector(H, alpha_max=0.95)
    r = P.project(y, 0.0)
    assert r.converged and r.alpha == pytest.approx(0.96, abs=1e-12)
    assert not r.feasible
    with pytest.raises(ProjectionError) as info:
        P.project(y, 0.0, strict=True)
    assert info.value.alpha == pytest.approx(0.96, abs=1e-12)
    assert info.value.theta == pytest.approx(0.0, abs=1e-12) or info.value.theta > 0.99


def test_start_beyond_centre_of_curvature_descends():
    """At the warm start alpha > 1 (f'' < 0): the guarded step goes downhill, not uphill."""
    H = Helix(radius=0.1, pitch=0.0, turns=1.0)
    y = np.array([-0.01, 0.0, 0.0])  # beyond the centre as seen from theta = 0
    r = Projector(H).project(y, 0.0)
    assert r.feasible and r.theta_star == pytest.approx(0.5, abs=1e-9)
    assert r.alpha == pytest.approx(0.9, abs=1e-9)


def test_non_convergence_is_reported():
    S = _wavy_spline()
    P = Projector(S, max_iter=1, tol=1e-14)
    y = S(0.5) + np.array([0.0, 0.01, 0.01])
    r = P.project(y, 0.45)
    assert not r.converged and not r.feasible
    with pytest.raises(ProjectionError, match="did not converge"):
        P.project(y, 0.45, strict=True)


def test_clamped_at_ends():
    L = Line(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    P = Projector(L)
    r = P.project(np.array([-0.3, 0.1, 0.0]), 0.2)
    assert r.theta_star == 0.0 and r.at_end and r.converged
    r = P.project(np.array([1.5, 0.0, 0.2]), None)
    assert r.theta_star == 1.0 and r.at_end
    r = P.project(np.array([0.5, 0.3, 0.0]), 0.9)
    assert r.theta_star == pytest.approx(0.5, abs=1e-12) and not r.at_end


def test_guarded_newton_from_bad_start():
    """A start where f'' < 0 (on the far side of the curve) still converges downhill."""
    H = Helix(radius=0.1, pitch=0.05, turns=2.0)
    P = Projector(H)
    y = H(0.3) * np.array([1.2, 1.2, 1.0])
    r = P.project(y, 0.3 + 0.25 / 2)  # a quarter turn away
    assert r.feasible and r.theta_star == pytest.approx(_brute_force(H, y), abs=1e-8)


@settings(max_examples=40, deadline=None)
@given(
    theta=st.floats(0.02, 0.98),
    offset=st.tuples(*[st.floats(-0.03, 0.03)] * 3),
)
def test_optimality_condition_property(theta, offset):
    """At an interior theta* the residual is orthogonal to the tangent (Eq. 3.21)."""
    S = _SPLINE
    y = S(theta) + np.array(offset)
    r = S.project(y)
    if r.at_end:
        return
    D = S.derivatives(r.theta_star)
    e_par = D[1] / np.linalg.norm(D[1])
    assert abs((y - D[0]) @ e_par) < TOL_ORTH
    assert r.feasible == (r.alpha < 1.0)
    # second-order condition (3.22) <=> alpha < 1 at a minimiser
    assert np.linalg.norm(D[1]) ** 2 - (y - D[0]) @ D[2] > 0


_SPLINE = _wavy_spline()


def test_dtheta_star_dt_matches_finite_difference(rng):
    S = _wavy_spline()
    P = Projector(S)
    for _ in range(5):
        y = S(rng.uniform(0.1, 0.9)) + rng.normal(scale=0.02, size=3)
        v = rng.normal(size=3) * 0.1  # [m/s]
        th = P.project(y).theta_star
        h = 1e-6
        tp = P.project(y + h * v, th).theta_star
        tm = P.project(y - h * v, th).theta_star
        assert dtheta_star_dt(S, y, v, th) == pytest.approx((tp - tm) / (2 * h), rel=1e-6)


def test_incremental_arc_length_converges_first_order():
    """Eq. (4.27) is a backward rectangle rule: error ~ dtheta / 2 (|sigma'(b)| - |sigma'(a)|).

    Measured on [0.05, 0.45], where the speed differs at the two ends (on [0, 1] the chord-length
    speed is nearly equal at both ends and the first-order term almost cancels).
    """
    S = _wavy_spline()
    a, b = 0.05, 0.45
    exact = S.arc_length(b) - S.arc_length(a)
    errors = []
    for n in (100, 200, 400, 800):
        acc = ArcLengthAccumulator(S, a)
        for th in np.linspace(a, b, n + 1)[1:]:
            acc.step(th)
        errors.append(acc.eta - exact)
        lead = (b - a) / (2 * n) * (np.linalg.norm(S(b, 1)) - np.linalg.norm(S(a, 1)))
        assert errors[-1] == pytest.approx(lead, rel=0.1)
    errors = np.abs(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    np.testing.assert_allclose(orders, 1.0, atol=0.1)  # measured orders: 0.94, 0.97, 0.98
    assert abs(orders[-1] - 1.0) < 0.03
    assert arc_length_increment(S, 0.5, 0.5) == 0.0


def test_helix_projection_on_axis_plane():
    H = Helix(radius=0.08, pitch=0.02, turns=1.25, center=(0.45, 0.30, -0.16))
    y = H(0.4) + np.array([0.0, 0.0, 0.003])
    r = Projector(H).project(y)
    assert r.feasible
    assert np.linalg.norm(H(r.theta_star) - y) <= 0.003 + 1e-12
