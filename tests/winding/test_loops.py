"""The geometry of paths made from rods (ropewind.winding.loops), against closed forms."""

import math

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.winding.loops import Loop, axis_basis, belt_angles, entry_angle, route_points
from ropewind.winding.rods import SimpleRod


def _rod(name, base, axis=(0.0, 0.0, 1.0)):
    return SimpleRod(name, base, axis, length_m=0.3, radius_m=0.015)


@pytest.mark.parametrize("axis", [(0, 0, 1), (-1, 0, 0), (0, 1, 1), (0.3, -0.2, 0.9), (0, 0, -1)])
def test_axis_basis_is_right_handed_orthonormal(axis):
    e1, e2, a = axis_basis(axis)
    M = np.c_[e1, e2, a]
    np.testing.assert_allclose(M.T @ M, np.eye(3), atol=1e-12)
    assert np.linalg.det(M) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(a, np.asarray(axis, float) / np.linalg.norm(axis), atol=1e-12)


def test_entry_from_a_point_is_the_tangent_of_the_circle():
    """In the circle's plane the chord from the anchor touches the circle: its distance from
    the centre is R and the contact angle is the closed form acos(R / D) off the centre line."""
    rod = _rod("A", (0.0, 0.0, 0.0))
    R, D = 0.08, 0.25
    anchor = np.array([D, 0.0, 0.15])
    for sense in (1, -1):
        phi = entry_angle(anchor, rod, R, 0.15, sense)
        p = np.array([R * math.cos(phi), R * math.sin(phi), 0.15])
        u = (p - anchor) / np.linalg.norm(p - anchor)
        radial = p - np.array([0.0, 0.0, 0.15])
        assert abs(u @ radial) < 1e-6  # tangent: chord normal to the radius
        assert math.cos(phi) == pytest.approx(R / D, abs=1e-6)  # closed form
        # travelling in the winding sense along the chord's direction
        t = sense * np.array([-math.sin(phi), math.cos(phi), 0.0])
        assert u @ t == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("senses", [(1, 1), (-1, -1), (1, -1), (-1, 1)])
def test_belt_between_parallel_rods_is_the_common_tangent(senses):
    """Open belt (equal senses) and crossed belt (opposite): the chord touches both circles; for
    equal radii the open belt is parallel to the centre line, the crossed one crosses it at
    its midpoint with sin(angle) = 2R / D."""
    a, b = _rod("A", (0.0, 0.0, 0.0)), _rod("B", (0.5, 0.0, 0.0))
    R = 0.08
    phi_i, phi_j, align = belt_angles(a, R, 0.15, senses[0], b, R, 0.15, senses[1])
    assert align == pytest.approx(2.0, abs=1e-9)
    pi = np.array([R * math.cos(phi_i), R * math.sin(phi_i)])
    pj = np.array([0.5 + R * math.cos(phi_j), R * math.sin(phi_j)])
    u = (pj - pi) / np.linalg.norm(pj - pi)
    for p, c in ((pi, np.zeros(2)), (pj, np.array([0.5, 0.0]))):
        assert abs(u @ (p - c)) < 1e-6
    if senses[0] == senses[1]:
        assert abs(u[1]) < 1e-6
    else:
        assert abs(u[1]) == pytest.approx(2 * R / 0.5, abs=1e-6)


def test_loop_is_a_level_ended_helix_with_its_pitch():
    rod = _rod("A", (0.1, 0.2, -0.3), axis=(0.0, 1.0, 1.0))
    loop = Loop(rod, sense=-1, radius_m=0.07, height_in_m=0.2, pitch_m=-0.012, phi_in=0.4,
                span_rad=2 * math.pi * 2.3)  # fmt: skip
    tau = np.linspace(0.0, loop.span_rad, 20001)
    P = loop.at(tau)
    e1, e2, a = axis_basis(rod.axis)
    d = P - np.asarray(rod.base)
    h = d @ a
    r = np.linalg.norm(d - np.outer(h, a), axis=1)
    np.testing.assert_allclose(r, 0.07, atol=1e-12)  # on the cylinder of the loop radius
    assert h[0] == pytest.approx(0.2, abs=1e-12)
    assert h[-1] == pytest.approx(loop.height_out_m, abs=1e-12)
    assert loop.height_out_m == pytest.approx(0.2 - 0.012 * 2.3, abs=1e-12)
    dh = np.gradient(h, tau)
    assert abs(dh[0]) < 1e-6 and abs(dh[-1]) < 1e-6  # level at both ends
    assert np.all(dh <= 1e-12)  # monotonic advance, the turns never cross
    # the sense: the angle about the axis decreases (clockwise)
    ang = np.unwrap(np.arctan2(d @ e2, d @ e1))
    assert ang[-1] - ang[0] == pytest.approx(-loop.span_rad, abs=1e-9)
    # the tangent is the normalised derivative (central differences)
    for t0 in (0.0, 1.0, loop.span_rad / 2, loop.span_rad):
        k = int(np.argmin(abs(tau - t0)))
        k = min(max(k, 1), tau.size - 2)
        fd = (P[k + 1] - P[k - 1]) / np.linalg.norm(P[k + 1] - P[k - 1])
        np.testing.assert_allclose(loop.tangent(float(tau[k])), fd, atol=1e-6)


def test_route_joins_loops_tangentially_and_keeps_the_spacing():
    rods = [_rod("A", (0.45, 0.3, -0.31)), _rod("B", (0.8, 0.0, -0.1), (-1, 0, 0)),
            _rod("C", (0.45, -0.3, -0.31))]  # fmt: skip
    spans = [2 * math.pi * 1.1] * 3
    r = route_points((0.43, 0.44, -0.16), rods, [1, -1, 1], [0.08] * 3, [0.15, 0.15, 0.15],
                     [-0.012] * 3, spans, lead_out_m=0.1, spacing_m=0.02)  # fmt: skip
    d = np.linalg.norm(np.diff(r.points, axis=0), axis=1)
    assert d.min() > 0.005 and d.max() < 0.025
    assert r.alignment[0] == pytest.approx(1.0, abs=1e-3)  # the anchor chord is tangent
    for loop, span in zip(r.loops, spans, strict=True):  # each loop at least as long as asked
        assert span <= loop.span_rad < span + 2 * math.pi
    for (i0, i1), loop in zip(r.loop_index, r.loops, strict=True):
        np.testing.assert_allclose(r.points[i0], loop.at(0.0)[0], atol=1e-12)
        np.testing.assert_allclose(r.points[i1], loop.at(loop.span_rad)[0], atol=1e-12)
        # the path continues along the loop's tangent at both ends (G1)
        if i0 > 0:
            u = r.points[i0] - r.points[i0 - 1]
            assert u @ loop.tangent(0.0) / np.linalg.norm(u) > 0.98
        u = r.points[i1 + 1] - r.points[i1]
        assert u @ loop.tangent(loop.span_rad) / np.linalg.norm(u) > 0.98


def test_route_rejects_mismatched_lists():
    with pytest.raises(InvalidInputError, match="one sense"):
        route_points((0, 0, 0), [_rod("A", (0.5, 0, 0))], [1, 1], [0.08], [0.1], [0.0], [6.0])
