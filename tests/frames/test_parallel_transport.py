"""Parallel transport frame: orthonormality, no twist, derivative, convergence orders."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from frames.frame_test_curves import Helix, Piecewise, PlanarS, line_arc_line, two_plane_arcs
from helpers import FD_ATOL, FD_RTOL, finite_difference
from ropewind.exceptions import InvalidInputError
from ropewind.frames import ParallelTransportFrame, parallel_transport, pt_discrete_update

TOL_ORTHO = 1e-12  # orthonormality / det of a computed frame
TOL_NO_TWIST = 1e-7  # |(e_perp')^T e_pitch| by central differences, relative to |e_perp'|
FD_H = 1e-6  # central-difference step in theta
TOL_CONTINUITY = 1e-10  # frame jump across a sample boundary

HELIX = Helix(radius=0.08, pitch=0.02, turns=1.25)
CURVES = {
    "helix": HELIX,
    "s_curve": PlanarS(),
    "line_arc_line": line_arc_line(),
    "two_plane_arcs": two_plane_arcs(),
}
N_SAMPLES = 501
SPACING = 1.0 / (N_SAMPLES - 1)
PT = {name: ParallelTransportFrame(c, n_samples=N_SAMPLES) for name, c in CURVES.items()}


def _check_rotation(R: np.ndarray) -> None:
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL_ORTHO)
    assert abs(np.linalg.det(R) - 1.0) < TOL_ORTHO


def _twist(pt: ParallelTransportFrame, theta: float) -> tuple[float, float]:
    """(e_perp')^T e_pitch and |e_perp'| by central differences."""
    theta = min(max(theta, FD_H), 1.0 - FD_H)
    de = (pt.frame(theta + FD_H)[:, 1] - pt.frame(theta - FD_H)[:, 1]) / (2 * FD_H)
    return float(de @ pt.frame(theta)[:, 2]), float(np.linalg.norm(de))


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(CURVES)), theta=st.floats(0.0, 1.0))
def test_frame_is_rotation_with_tangent_first(name: str, theta: float) -> None:
    R = PT[name].frame(theta)
    _check_rotation(R)
    d = CURVES[name].derivatives(theta)
    np.testing.assert_allclose(R[:, 0], d[1] / np.linalg.norm(d[1]), atol=TOL_ORTHO)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(CURVES)), theta=st.floats(0.0, 1.0))
def test_no_twist_about_tangent(name: str, theta: float) -> None:
    # the piecewise test curves are only C1 (curvature jumps at the junctions); the 4th-order
    # accuracy of the double reflection needs a smooth curve, so stay a few samples away there
    bounds = getattr(CURVES[name], "piece_bounds", list)()
    assume(all(abs(theta - b) > 3 * SPACING for _, b in bounds))
    twist, rate = _twist(PT[name], theta)
    assert abs(twist) <= TOL_NO_TWIST * (1.0 + rate)


def test_frenet_frame_does_twist_on_helix() -> None:
    """Sanity check of the twist measure: the Frenet normal of a helix twists (torsion)."""
    th, h = 0.3, FD_H
    dN = (HELIX.frenet(th + h)[:, 1] - HELIX.frenet(th - h)[:, 1]) / (2 * h)
    expected = HELIX.tau * HELIX.length  # N' . B = tau |sigma'|
    assert dN @ HELIX.frenet(th)[:, 2] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("name", sorted(CURVES))
@pytest.mark.parametrize("theta", [0.0, 0.1234, 0.45, 0.77, 1.0])  # off the junctions
def test_derivative_matches_central_difference(name: str, theta: float) -> None:
    pt = PT[name]
    theta = min(max(theta, FD_H), 1.0 - FD_H)
    R, dR = pt.frame_and_derivative(theta)
    np.testing.assert_allclose(R, pt.frame(theta), atol=1e-15)
    fd = finite_difference(lambda x: pt.frame(float(x[0])), np.array([theta]), FD_H)[..., 0]
    scale = 1.0 + np.abs(dR).max()
    np.testing.assert_allclose(dR, fd, rtol=FD_RTOL, atol=FD_ATOL * scale * 10)
    # Eq. (3.12): the normals' derivatives are parallel to the tangent
    for j in (1, 2):
        assert np.linalg.norm(np.cross(dR[:, j], R[:, 0])) < 1e-12 * scale


def test_continuous_across_samples() -> None:
    pt = PT["helix"]
    for th in pt.sample_thetas[1:-1:37]:
        for eps in (1e-13, 1e-11):
            assert np.abs(pt.frame(th - eps) - pt.frame(th)).max() < TOL_CONTINUITY
            assert np.abs(pt.frame(th + eps) - pt.frame(th)).max() < TOL_CONTINUITY
    np.testing.assert_allclose(pt.frames(pt.sample_thetas), pt.sample_frames, atol=1e-14)


def _helix_errors(n: int) -> tuple[float, float]:
    """Max error of the sampled frames and of the interpolated frames at mid-samples."""
    pt = ParallelTransportFrame(HELIX, n_samples=n, e_perp0=HELIX.frenet(0.0)[:, 1])
    th = pt.sample_thetas
    e_s = max(np.abs(F - HELIX.rmf(t)).max() for F, t in zip(pt.sample_frames, th, strict=True))
    mids = 0.5 * (th[:-1] + th[1:])
    e_m = max(np.abs(pt.frame(t) - HELIX.rmf(t)).max() for t in mids)
    return e_s, e_m


def test_fourth_order_convergence_on_helix() -> None:
    ns = [17, 33, 65, 129]
    errs = np.array([_helix_errors(n) for n in ns])
    orders = np.log2(errs[:-1] / errs[1:])
    # measured: sampled 4.00, interpolated (mid-sample) 4.00 (errors 2.0e-9 at n = 129)
    assert np.all((orders > 3.7) & (orders < 4.3)), orders
    assert errs[-1, 0] < 1e-8 and errs[-1, 1] < 1e-8


def test_default_n_samples_is_accurate_on_helix() -> None:
    pt = ParallelTransportFrame(HELIX, e_perp0=HELIX.frenet(0.0)[:, 1])
    for t in np.linspace(0.0, 1.0, 97):
        np.testing.assert_allclose(pt.frame(t), HELIX.rmf(t), atol=1e-12)


def test_discrete_update_converges_first_order() -> None:
    """Eq. (3.18) stepped along the helix converges to the RMF with order 1 in the step."""
    errs = []
    ms = [100, 200, 400, 800]
    for m in ms:
        th = np.linspace(0.0, 1.0, m + 1)
        e = HELIX.frenet(0.0)[:, 1]
        for t in th[1:]:
            d = HELIX.derivatives(t)
            e = pt_discrete_update(e, d[1] / np.linalg.norm(d[1]))
        errs.append(np.linalg.norm(e - HELIX.rmf(1.0)[:, 1]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 0.9) & (orders < 1.1)), orders


def test_discrete_update_is_unit_and_normal(rng: np.random.Generator) -> None:
    for _ in range(20):
        t = rng.normal(size=3)
        t /= np.linalg.norm(t)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        e = pt_discrete_update(u, t)
        assert abs(np.linalg.norm(e) - 1.0) < 1e-15 * 10
        assert abs(e @ t) < 1e-15 * 10
        # Eq. (3.19) completes a right-handed frame
        _check_rotation(np.column_stack((t, e, np.cross(t, e))))


def test_default_initial_normal_points_spool_down() -> None:
    pt = PT["helix"]
    R0 = pt.frame(0.0)
    t = R0[:, 0]
    down = -(np.array([0, 0, 1.0]) - t[2] * t)
    np.testing.assert_allclose(R0[:, 2], down / np.linalg.norm(down), atol=1e-14)


def test_default_initial_normal_for_vertical_tangent() -> None:
    c = Piecewise((0.5, 0.0, 0.0), (0.0, 0.0, 1.0), [("line", 0.1), ("arc", 0.1, 1.0, (1, 0, 0))])
    R0 = ParallelTransportFrame(c, n_samples=11).frame(0.0)
    np.testing.assert_allclose(R0[:, 1], np.cross([0, 0, 1.0], [1.0, 0, 0]), atol=1e-14)


def test_user_initial_normal_is_projected() -> None:
    c = CURVES["s_curve"]
    t0 = c.derivatives(0.0)[1]
    t0 = t0 / np.linalg.norm(t0)
    u = np.array([0.3, -0.2, 0.9])
    pt = ParallelTransportFrame(c, n_samples=101, e_perp0=3.0 * u)
    v = u - (u @ t0) * t0
    np.testing.assert_allclose(pt.frame(0.0)[:, 1], v / np.linalg.norm(v), atol=1e-14)


def test_constant_on_straight_piece() -> None:
    c = CURVES["line_arc_line"]
    pt = PT["line_arc_line"]
    (a0, a1), _, (b0, b1) = c.piece_bounds()
    for lo, hi in ((a0, a1), (b0, b1)):
        F = pt.frames(np.linspace(lo, hi, 7))
        np.testing.assert_allclose(F, np.broadcast_to(F[0], F.shape), atol=1e-13)


def test_batch_function_matches_object() -> None:
    th = np.linspace(0.0, 1.0, 23)
    np.testing.assert_allclose(
        parallel_transport(HELIX, th, n_samples=501), PT["helix"].frames(th), atol=0.0
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda: PT["helix"].frame(1.5),
        lambda: PT["helix"].frame(float("nan")),
        lambda: PT["helix"].frame_and_derivative(-0.1),
        lambda: PT["helix"].frames([0.5, 0.2]),
        lambda: PT["helix"].frames(np.zeros((2, 2))),
        lambda: ParallelTransportFrame(HELIX, n_samples=1),
        lambda: ParallelTransportFrame(HELIX, e_perp0=HELIX.derivatives(0.0)[1]),
        lambda: ParallelTransportFrame(HELIX, e_perp0=[1.0, 2.0]),
        lambda: ParallelTransportFrame(object()),
        lambda: pt_discrete_update([1.0, 0, 0], [2.0, 0, 0]),
        lambda: pt_discrete_update([1.0, 0], [0, 0, 1.0]),
    ],
)
def test_invalid_input_raises(call) -> None:
    with pytest.raises(InvalidInputError):
        call()


def test_frame_tuple_matches_frame() -> None:
    pt = PT["two_plane_arcs"]
    for t in (0.0, 0.31, 0.5, 1.0):
        np.testing.assert_array_equal(np.array(pt.frame_tuple(t)).reshape(3, 3), pt.frame(t))
        R, dR = pt.frame_and_derivative_tuple(t)
        np.testing.assert_array_equal(np.array(R).reshape(3, 3), pt.frame(t))
    assert math.isfinite(sum(dR))
