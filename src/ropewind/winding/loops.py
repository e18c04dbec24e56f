"""The geometry of a winding path made from rods: loops about each rod, belt-like transitions.

The thesis' outlook (§5) names automatic path generation as the next step after teach-in; this
module is its geometric half (the search and the checks are :mod:`ropewind.sim.planner`). The
spool centre (TCP) winds each rod on a **loop**: a helix about the rod's axis ``a`` at the loop
radius R (TCP distance from the axis), advancing along the axis by the pitch per turn so that
the turns of rope never cross,

    P(τ) = c + R (cos φ e₁ + sin φ e₂) + (h_in + p·g(τ)/2π) a,   φ = φ_in + s·τ,   τ ∈ [0, span],

with (e₁, e₂, a) right-handed, s = +1 counter-clockwise about ``a`` ("ccw"), −1 clockwise. The
advance g(τ) starts and ends level (g′ = 0, raised-cosine ramps over a quarter turn, g(span) =
span): a loop that started or ended on the slope of its helix would put a kink along the axis
into the path at each junction, whose curvature turns the Frenet-Serret binormal away from the
axis -- measured on two upright rods: the spool axis swung 35° in 1 s at the entry of the
second loop and joint 5 needed its full torque.

**Transitions follow the rope.** After the last turn on rod i the TCP leaves its loop along the
line that touches both loop circles, like a belt between two pulleys (open for equal senses,
crossed for opposite ones), and joins the loop of rod j tangentially. Along such a line the
TCP's angle about rod i keeps growing in the winding sense, so the rope that trails from rod i
to the spool keeps wrapping rod i and never unwinds it; when the TCP rounds rod j the rope from
rod i catches rod j in j's sense. For circles in different planes (rods with any axes: vertical,
horizontal, tilted) no common tangent line exists in general: the exit and entry angles are the
ones whose chord is best aligned with both travel directions (the sum of the two cosines is
largest, 2 for an exact belt tangent), and the TCP follows the cubic Hermite curve with those
end tangents -- the straight belt line itself where one exists. The first loop is entered the
same way from the rope anchor (a circle of radius 0), the last one is left along its tangent
(the lead-out), over which the last rod's wrap grows to its final value.

Everything here is geometry of rods and points: no robot, no rope physics. The points are
sampled about ``spacing_m`` apart in arc length; the C³ quartic spline of the thesis (§3.4)
through them is the path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ropewind.exceptions import InvalidInputError
from ropewind.winding.rods import RodLike

__all__ = [
    "Loop",
    "Route",
    "axis_basis",
    "belt_angles",
    "entry_angle",
    "route_points",
]

_GRID = 72  # coarse grid of exit/entry angles (5°) before the local refinement


def axis_basis(axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A right-handed orthonormal basis (e₁, e₂, a) with a the unit rod axis; e₁ is the
    horizontal direction normal to a where one exists (else base x), so the angle φ of a loop
    point is measured from a direction a user can picture."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    ref = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(ref, a) if abs(a[2]) < 0.9 else ref - (ref @ a) * a
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    return e1, e2, a


@dataclass(frozen=True)
class Loop:
    """The loop of the TCP about one rod (module docstring).

    Attributes:
        rod: the rod.
        sense: +1 counter-clockwise about the rod's axis, −1 clockwise.
        radius_m: loop radius R, the TCP's distance from the axis [m].
        height_in_m: height along the axis from the base where the loop starts [m].
        pitch_m: signed advance along the axis per turn [m] (negative: towards the base).
        phi_in: angle of the start [rad] (from e₁ of :func:`axis_basis`).
        span_rad: angle travelled about the axis [rad], > 0.
    """

    rod: RodLike
    sense: int
    radius_m: float
    height_in_m: float
    pitch_m: float
    phi_in: float
    span_rad: float

    @property
    def height_out_m(self) -> float:
        """Height along the axis where the loop ends [m]."""
        return self.height_in_m + self.pitch_m * self.span_rad / (2.0 * math.pi)

    def _advance(self, tau: np.ndarray, order: int) -> np.ndarray:
        """g(τ) (order 0) or g′(τ) (order 1) of the level-ended advance (module docstring)."""
        span = self.span_rad
        w = min(0.5 * math.pi, 0.25 * span)
        c = span / (span - w)
        t = np.clip(np.asarray(tau, dtype=float), 0.0, span)
        u = np.minimum(t, w)  # in the first ramp
        v = np.maximum(t - (span - w), 0.0)  # in the last ramp
        if order == 1:
            r = np.ones_like(t)
            r = np.where(t < w, 0.5 * (1.0 - np.cos(math.pi * u / w)), r)
            r = np.where(t > span - w, 0.5 * (1.0 + np.cos(math.pi * v / w)), r)
            return c * r
        # ∫ r: ramp up  u/2 − (w/2π) sin(πu/w), middle 1, ramp down v/2 + (w/2π) sin(πv/w)
        up = 0.5 * u - (w / (2.0 * math.pi)) * np.sin(math.pi * u / w)
        mid = np.clip(t - w, 0.0, span - 2.0 * w)
        down = 0.5 * v + (w / (2.0 * math.pi)) * np.sin(math.pi * v / w)
        return c * (up + mid + down)

    @property
    def phi_out(self) -> float:
        """Angle of the end [rad]."""
        return self.phi_in + self.sense * self.span_rad

    def at(self, tau: np.ndarray) -> np.ndarray:
        """Points after travelling τ [rad] along the loop [m], shape (M, 3)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        e1, e2, a = axis_basis(self.rod.axis)
        phi = self.phi_in + self.sense * tau
        h = self.height_in_m + self.pitch_m * self._advance(tau, 0) / (2.0 * math.pi)
        base = np.asarray(self.rod.base, dtype=float)
        r = self.radius_m
        return base + np.outer(np.cos(phi), r * e1) + np.outer(np.sin(phi), r * e2) + np.outer(h, a)

    def tangent(self, tau: float) -> np.ndarray:
        """Unit direction of travel after τ [rad]."""
        e1, e2, a = axis_basis(self.rod.axis)
        phi = self.phi_in + self.sense * tau
        d = self.sense * self.radius_m * (-math.sin(phi) * e1 + math.cos(phi) * e2)
        d = d + self.pitch_m * float(self._advance(np.array(tau), 1)) / (2.0 * math.pi) * a
        return d / np.linalg.norm(d)


def _circle(rod: RodLike, radius: float, height: float):
    e1, e2, a = axis_basis(rod.axis)
    return np.asarray(rod.base, dtype=float) + height * a, e1, e2


def _points_and_tangents(centre, e1, e2, radius, sense, phi):
    """Points (M, 3) and unit in-plane travel directions (M, 3) on a circle at angles phi (M,)."""
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    p = centre + radius * (c * e1 + s * e2)
    t = sense * (-s * e1 + c * e2)
    return p, t


def entry_angle(anchor, rod: RodLike, radius: float, height: float, sense: int) -> float:
    """The angle [rad] at which a line from ``anchor`` [m] touches the loop circle of ``rod``
    (radius [m], height along the axis [m]) travelling in ``sense``: the point whose travel
    direction is best aligned with the chord from the anchor (exactly tangent where the anchor
    lies in the circle's plane, outside the circle)."""
    centre, e1, e2 = _circle(rod, radius, height)
    q = np.asarray(anchor, dtype=float)

    def score(phi: np.ndarray) -> np.ndarray:
        p, t = _points_and_tangents(centre, e1, e2, radius, sense, phi)
        u = p - q
        return np.einsum("ij,ij->i", u, t) / np.maximum(np.linalg.norm(u, axis=1), 1e-12)

    grid = np.linspace(0.0, 2.0 * math.pi, 8 * _GRID, endpoint=False)
    phi0 = float(grid[np.argmax(score(grid))])
    res = minimize(lambda x: -score(np.atleast_1d(x))[0], [phi0], method="Nelder-Mead",
                   options={"xatol": 1e-9, "fatol": 1e-12})  # fmt: skip
    return float(res.x[0]) % (2.0 * math.pi)


def belt_angles(
    rod_i: RodLike,
    radius_i: float,
    height_i: float,
    sense_i: int,
    rod_j: RodLike,
    radius_j: float,
    height_j: float,
    sense_j: int,
) -> tuple[float, float, float]:
    """Exit angle on the loop circle of rod i and entry angle on that of rod j [rad] of the
    belt-like transition (module docstring), and its alignment u·tᵢ + u·tⱼ ∈ [−2, 2] (2: the
    chord touches both circles, an exact belt tangent)."""
    ci, e1i, e2i = _circle(rod_i, radius_i, height_i)
    cj, e1j, e2j = _circle(rod_j, radius_j, height_j)

    def score(phi_i: np.ndarray, phi_j: np.ndarray) -> np.ndarray:
        pi, ti = _points_and_tangents(ci, e1i, e2i, radius_i, sense_i, phi_i)
        pj, tj = _points_and_tangents(cj, e1j, e2j, radius_j, sense_j, phi_j)
        u = pj - pi
        n = np.maximum(np.linalg.norm(u, axis=1), 1e-12)
        return (np.einsum("ij,ij->i", u, ti) + np.einsum("ij,ij->i", u, tj)) / n

    g = np.linspace(0.0, 2.0 * math.pi, _GRID, endpoint=False)
    gi, gj = (m.ravel() for m in np.meshgrid(g, g, indexing="ij"))
    s = score(gi, gj)
    k = int(np.argmax(s))
    res = minimize(lambda x: -score(x[:1], x[1:])[0], [gi[k], gj[k]], method="Nelder-Mead",
                   options={"xatol": 1e-9, "fatol": 1e-12})  # fmt: skip
    two_pi = 2.0 * math.pi
    return float(res.x[0]) % two_pi, float(res.x[1]) % two_pi, float(-res.fun)


def _hermite(p0, t0, p1, t1, n: int) -> np.ndarray:
    """Cubic Hermite points from p0 (unit tangent t0) to p1 (t1), tangent length = chord;
    with t0 = t1 = the chord direction it is the straight line, traversed uniformly."""
    L = float(np.linalg.norm(p1 - p0))
    u = np.linspace(0.0, 1.0, n)[:, None]
    h00 = 2 * u**3 - 3 * u**2 + 1
    h10 = u**3 - 2 * u**2 + u
    h01 = -2 * u**3 + 3 * u**2
    h11 = u**3 - u**2
    return h00 * p0 + h10 * L * t0 + h01 * p1 + h11 * L * t1


@dataclass(frozen=True)
class Route:
    """A path made from rods: its points and where each part lies in them.

    Attributes:
        points: the path points [m], shape (N, 3), about ``spacing_m`` apart.
        loops: the loop of each rod, in order.
        loop_index: per loop the (first, last) index of its points in ``points``.
        alignment: per transition (anchor → first loop, then loop → loop) the alignment of
            its chord with the travel directions at its ends (1 resp. 2 = exactly tangent).
    """

    points: np.ndarray
    loops: tuple[Loop, ...]
    loop_index: tuple[tuple[int, int], ...]
    alignment: tuple[float, ...]


def _loop_samples(loop: Loop, spacing: float) -> np.ndarray:
    arc = loop.span_rad * math.hypot(loop.radius_m, loop.pitch_m / (2.0 * math.pi))
    n = max(4, math.ceil(arc / spacing) + 1)
    return loop.at(np.linspace(0.0, loop.span_rad, n))


def _line_count(p0, p1, spacing: float) -> int:
    return max(3, math.ceil(float(np.linalg.norm(p1 - p0)) / spacing) + 1)


def route_points(
    anchor,
    rods: Sequence[RodLike],
    senses: Sequence[int],
    radii: Sequence[float],
    heights: Sequence[float],
    pitches: Sequence[float],
    spans: Sequence[float],
    lead_out_m: float = 0.1,
    spacing_m: float = 0.02,
) -> Route:
    """The points of the path that winds ``rods`` in order, starting from the rope anchor.

    Args:
        anchor: fixed rope end [m], shape (3,).
        rods: the rods, in winding order.
        senses: per rod +1 (counter-clockwise about its axis) or −1.
        radii: per rod the loop radius [m].
        heights: per rod the height of the loop's start along its axis from the base [m].
        pitches: per rod the signed advance along the axis per turn [m].
        spans: per rod the angle the TCP travels about the axis before it leaves [rad]; the
            loop then goes on to the exit angle of the transition to the next rod (at most
            one more turn), so a rod's loop is at least this long.
        lead_out_m: straight lead-out along the last loop's tangent [m].
        spacing_m: distance of neighbouring points [m].

    Returns:
        The :class:`Route`.
    """
    n = len(rods)
    if n == 0 or not all(len(x) == n for x in (senses, radii, heights, pitches, spans)):
        raise InvalidInputError("route_points: give one sense, radius, height, pitch, span per rod")
    two_pi = 2.0 * math.pi
    # Entry of the first loop from the anchor, then each exit/entry pair. Heights at the exit
    # depend on the span through the pitch, so exit angles are found on the circle at the
    # height the loop reaches (one fixed-point pass is enough: the pitch moves it by mm).
    phi_in = [0.0] * n
    phi_in[0] = entry_angle(anchor, rods[0], radii[0], heights[0], senses[0])
    alignment = [0.0] * n
    loops: list[Loop] = []
    for i in range(n):
        span = float(spans[i])
        if i + 1 < n:
            for _ in range(2):
                h_out = heights[i] + pitches[i] * span / two_pi
                phi_o, phi_j, al = belt_angles(rods[i], radii[i], h_out, senses[i],
                                               rods[i + 1], radii[i + 1], heights[i + 1],
                                               senses[i + 1])  # fmt: skip
                extra = (senses[i] * (phi_o - phi_in[i]) - spans[i]) % two_pi
                span = float(spans[i]) + extra
            phi_in[i + 1] = phi_j
            alignment[i + 1] = al
        loops.append(Loop(rods[i], int(senses[i]), float(radii[i]), float(heights[i]),
                          float(pitches[i]), phi_in[i], span))  # fmt: skip
    # Alignment of the anchor chord with the first loop's start.
    p0 = loops[0].at(0.0)[0]
    u = p0 - np.asarray(anchor, dtype=float)
    alignment[0] = float(u @ loops[0].tangent(0.0) / max(np.linalg.norm(u), 1e-12))

    parts: list[np.ndarray] = []
    index: list[tuple[int, int]] = []
    count = 0
    for i, loop in enumerate(loops):
        pts = _loop_samples(loop, spacing_m)
        index.append((count, count + len(pts) - 1))
        parts.append(pts)
        count += len(pts)
        p_end = loop.at(loop.span_rad)[0]
        t_end = loop.tangent(loop.span_rad)
        if i + 1 < n:
            nxt = loops[i + 1]
            p_next = nxt.at(0.0)[0]
            line = _hermite(p_end, t_end, p_next, nxt.tangent(0.0),
                            _line_count(p_end, p_next, spacing_m))  # fmt: skip
            parts.append(line[1:-1])
            count += len(line) - 2
        else:
            m = _line_count(p_end, p_end + lead_out_m * t_end, spacing_m)
            parts.append(p_end + np.outer(np.linspace(0.0, lead_out_m, m)[1:], t_end))
            count += m - 1
    points = np.concatenate(parts)
    points.setflags(write=False)
    return Route(points, tuple(loops), tuple(index), tuple(alignment))
