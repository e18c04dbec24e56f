"""Private analytic test curves implementing the Curve protocol (duck typing only).

Protocol: ``c(theta, order=0)`` (scalar -> (3,), array (M,) -> (M, 3)), ``c.derivatives(theta)
-> (4, 3)`` rows sigma, sigma', sigma'', sigma''', ``c.length`` [m], parameter domain [0, 1].
"""

from __future__ import annotations

import math

import numpy as np


class _CurveBase:
    """Protocol plumbing on top of ``_derivs(theta) -> (4, 3)``."""

    length: float

    def _derivs(self, theta: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def derivatives(self, theta: float) -> np.ndarray:
        return self._derivs(float(theta))

    def __call__(self, theta, order: int = 0):
        if np.ndim(theta) == 0:
            return self._derivs(float(theta))[order].copy()
        th = np.asarray(theta, dtype=float)
        return np.array([self._derivs(float(t))[order] for t in th])


class Helix(_CurveBase):
    """sigma = (a cos phi, a sin phi, b phi) + offset, phi = 2 pi turns theta.

    Curvature a/(a^2+b^2), torsion b/(a^2+b^2) [1/m]; analytic Frenet and rotation-minimising
    frames below.
    """

    def __init__(
        self,
        radius: float = 0.08,
        pitch: float = 0.01,
        turns: float = 1.25,
        offset=(0.5, 0.2, -0.1),
    ) -> None:
        self.a = float(radius)
        self.b = float(pitch)
        self.Phi = 2.0 * math.pi * float(turns)
        self.offset = np.asarray(offset, dtype=float)
        self.c = math.hypot(self.a, self.b)
        self.length = self.Phi * self.c
        self.kappa = self.a / self.c**2
        self.tau = self.b / self.c**2

    def _derivs(self, theta: float) -> np.ndarray:
        a, b, P = self.a, self.b, self.Phi
        phi = P * theta
        c, s = math.cos(phi), math.sin(phi)
        return np.array(
            [
                [a * c + self.offset[0], a * s + self.offset[1], b * phi + self.offset[2]],
                [-a * s * P, a * c * P, b * P],
                [-a * c * P**2, -a * s * P**2, 0.0],
                [a * s * P**3, -a * c * P**3, 0.0],
            ]
        )

    def frenet(self, theta: float) -> np.ndarray:
        """Analytic Frenet frame, columns (T, N, B)."""
        a, b, cc = self.a, self.b, self.c
        phi = self.Phi * theta
        c, s = math.cos(phi), math.sin(phi)
        T = np.array([-a * s, a * c, b]) / cc
        N = np.array([-c, -s, 0.0])
        B = np.array([b * s, -b * c, a]) / cc
        return np.column_stack((T, N, B))

    def rmf(self, theta: float, psi0: float = 0.0) -> np.ndarray:
        """Analytic rotation-minimising frame: the Frenet frame rotated about T by
        psi = psi0 - tau s (s = arc length), columns (e_par, e_perp, e_pitch)."""
        F = self.frenet(theta)
        T, N, B = F[:, 0], F[:, 1], F[:, 2]
        psi = psi0 - self.tau * self.length * theta
        e1 = math.cos(psi) * N + math.sin(psi) * B
        e2 = np.cross(T, e1)
        return np.column_stack((T, e1, e2))


class PlanarS(_CurveBase):
    """Planar S-curve x = L u, y = A sin(2 pi (0.8 u + 0.1)), u = theta, rotated by ``R0`` and
    shifted. One inflection at theta = 0.5; curvature nonzero elsewhere on [0, 1]."""

    def __init__(self, L: float = 0.4, A: float = 0.05, R0=None, offset=(0.5, 0.1, -0.15)) -> None:
        self.L, self.A = float(L), float(A)
        self.R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
        self.offset = np.asarray(offset, dtype=float)
        th = np.linspace(0.0, 1.0, 4001)
        sp = np.linalg.norm([self._local(t)[1] for t in th], axis=1)
        self.length = float(np.trapezoid(sp, th))

    def _local(self, u: float) -> np.ndarray:
        w = 2.0 * math.pi * 0.8
        ph = w * u + 2.0 * math.pi * 0.1
        A = self.A
        return np.array(
            [
                [self.L * u, A * math.sin(ph), 0.0],
                [self.L, A * w * math.cos(ph), 0.0],
                [0.0, -A * w * w * math.sin(ph), 0.0],
                [0.0, -A * w**3 * math.cos(ph), 0.0],
            ]
        )

    @property
    def plane_normal(self) -> np.ndarray:
        return self.R0[:, 2].copy()

    def _derivs(self, theta: float) -> np.ndarray:
        d = self._local(theta) @ self.R0.T
        d[0] += self.offset
        return d


class Piecewise(_CurveBase):
    """Tangent-continuous chain of lines and circular arcs, traversed at constant speed
    (theta proportional to arc length). Pieces are (kind, length, normal) with kind "line" or
    "arc"; an arc's ``normal`` is the unit vector towards its centre at its start (orthogonal to
    the incoming tangent) and ``radius`` is given as extra element."""

    def __init__(self, start, tangent, pieces) -> None:
        p = np.asarray(start, dtype=float)
        t = np.asarray(tangent, dtype=float)
        t = t / np.linalg.norm(t)
        self.pieces = []
        s0 = 0.0
        for piece in pieces:
            kind = piece[0]
            if kind == "line":
                length = float(piece[1])
                self.pieces.append(("line", s0, length, p.copy(), t.copy(), None, None))
                p = p + length * t
            else:
                _, radius, angle, n = piece
                n = np.asarray(n, dtype=float)
                n = n - (n @ t) * t
                n = n / np.linalg.norm(n)
                length = radius * angle
                self.pieces.append(("arc", s0, length, p.copy(), t.copy(), n.copy(), radius))
                p = p + radius * math.sin(angle) * t + radius * (1 - math.cos(angle)) * n
                t, n = (
                    math.cos(angle) * t + math.sin(angle) * n,
                    -math.sin(angle) * t + math.cos(angle) * n,
                )
            s0 += length
        self.length = s0
        self.end_tangent = t

    def piece_bounds(self) -> list[tuple[float, float]]:
        """Theta intervals of the pieces."""
        return [(s0 / self.length, (s0 + ln) / self.length) for _, s0, ln, *_ in self.pieces]

    def _derivs(self, theta: float) -> np.ndarray:
        L = self.length
        s = theta * L
        for piece in self.pieces:
            kind, s0, ln, p0, t0, n0, R = piece
            if s <= s0 + ln or piece is self.pieces[-1]:
                break
        u = s - s0
        if kind == "line":
            return np.array([p0 + u * t0, L * t0, np.zeros(3), np.zeros(3)])
        a = u / R
        c, sn = math.cos(a), math.sin(a)
        pos = p0 + R * sn * t0 + R * (1 - c) * n0
        t = c * t0 + sn * n0
        n = -sn * t0 + c * n0
        return np.array([pos, L * t, L * L / R * n, -(L**3) / R**2 * t])

    def frenet(self, theta: float) -> np.ndarray:
        """Frenet frame on an arc piece (columns T, N, B)."""
        d = self._derivs(theta)
        T = d[1] / np.linalg.norm(d[1])
        N = d[2] / np.linalg.norm(d[2])
        return np.column_stack((T, N, np.cross(T, N)))


def line_arc_line(offset=(0.5, 0.0, -0.1)) -> Piecewise:
    """Straight line, quarter arc (radius 0.1 m) in a tilted plane, straight line."""
    R = 0.1
    ang = math.pi / 2
    L1 = R * ang
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    return Piecewise(offset, (1.0, 0.0, 0.0), [("line", L1), ("arc", R, ang, n), ("line", L1)])


def two_plane_arcs(beta: float = math.radians(60.0), offset=(0.5, 0.0, -0.1)) -> Piecewise:
    """Two tangent-continuous arcs whose osculating planes differ by ``beta`` about the common
    tangent at theta = 0.5 (the Frenet frame jumps there by ``beta``)."""
    R = 0.1
    ang = math.pi / 2
    n1 = np.array([0.0, 1.0, 0.0])
    # tangent at the junction (after a quarter turn in the x-y plane): +y; normal there: -x
    t_j = np.array([0.0, 1.0, 0.0])
    n_j = np.array([-1.0, 0.0, 0.0])
    b_j = np.cross(t_j, n_j)
    n2 = math.cos(beta) * n_j + math.sin(beta) * b_j
    return Piecewise(offset, (1.0, 0.0, 0.0), [("arc", R, ang, n1), ("arc", R, ang, n2)])
