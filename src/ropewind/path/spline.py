"""C³ quartic interpolating spline through taught points (thesis §3.5, Eq. 3.64-3.67).

Construction (see also ``docs/path.md``):

* **Chord-length parametrisation.** Taught point i gets the parameter
  theta_i = (sum of the chord lengths up to point i) / (total chord length), so theta runs over
  [0, 1] (Eq. 3.66) and ||sigma'|| stays close to the path length everywhere, which keeps the
  Newton iteration of the projection well scaled. Building the spline directly in the normalised
  theta is the same as building it in the chord length and rescaling with Eq. (3.67).
  ``knots`` are these parameters of the taught points (the interpolation sites).
* **Breakpoints between the taught points (departure from the thesis).** The thesis puts the
  polynomial breakpoints at the taught points. For an *even* degree that is unstable: on uniform
  knots the quartic interpolation problem has the characteristic polynomial
  1 + 11 z + 11 z² + z³ with the root z = -1, i.e. a homogeneous solution that alternates in
  sign from segment to segment and never decays, so small errors in the taught points (drift,
  residual tremor) grow into a curvature ripple with the period of the point spacing (measured on
  the shipped teach-in: curvature oscillating between ~5 and ~25 1/m on loops of 12.5 1/m, and up
  to 4 mm deviation from the recording). With breakpoints midway between consecutive interior
  taught points (theta_0 = 0, (theta_1 + theta_2)/2, ..., (theta_{N-3} + theta_{N-2})/2,
  theta_{N-1} = 1), the interpolation problem is the well-posed one of Schoenberg (the symbol
  1 + 76 z + 230 z² + 76 z³ + z⁴ has no root on the unit circle) -- the same placement SciPy's
  ``make_interp_spline(k=4)`` uses. The curve still interpolates every taught point and is C³.
* **Segments** (Eq. 3.64-3.65): sigma_s(theta) = sum_j d_{j,s} (theta - b_s)^j, j = 0..4, on
  the N - 2 intervals [b_s, b_{s+1}] of the breakpoints b.
* **Boundary conditions: sigma'' = 0 at both ends ("natural").** Unknowns 5 (N-2) per
  coordinate; interpolation gives N equations and C⁰..C³ continuity at the N - 3 interior
  breakpoints 4 (N-3): exactly **two** conditions remain. sigma''(0) = sigma''(1) = 0 lets the path
  leave the first and last taught point without curling (the ends are the least constrained
  parts of a teach-in), is symmetric under reversing the point order, and reproduces straight
  lines exactly. (With breakpoints at the taught points, three conditions would remain and the
  third could only be set at one end or globally, which does not cure the instability above.)
* The square sparse system is solved once with SuperLU in per-segment scaled coordinates
  w = (theta - b_s) / h_s in [0, 1] (well conditioned), followed by one step of iterative
  refinement.

The 4th derivative is piecewise constant and jumps at the breakpoints (a genuine quartic spline).
Evaluation uses a per-segment coefficient table and Horner's scheme in one compiled kernel
(:func:`~ropewind.path.spline_table.spline_eval`, numba, in :mod:`ropewind.path.spline_table`
below both this module and the projection): ``derivatives(theta)``, ``__call__`` (a loop over
the kernel) and the projection's Newton iteration (:mod:`ropewind.path.projection`) all
evaluate the curve through it.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ropewind.exceptions import InvalidInputError
from ropewind.path.curve import as_theta, check_order
from ropewind.path.projection import ProjectionResult, Projector
from ropewind.path.spline_table import TabulatedCurve, spline_eval, spline_eval_many, spline_table

__all__ = ["QuarticSpline", "MIN_POINTS", "MIN_POINT_DISTANCE_M", "REGULARITY_RTOL"]

MIN_POINTS = 3  # fewer points have no interior knot: use curve.Line for two points
MIN_POINT_DISTANCE_M = 1e-6  # consecutive taught points closer than this are "repeated" [m]
REGULARITY_RTOL = 1e-3  # reject if min ||sigma'|| < REGULARITY_RTOL * length (Eq. 3.6)
_GL_NODES = 16
_GL_RTOL = 1e-14
_FACT = (1.0, 1.0, 2.0, 6.0, 24.0)


def _falling(j: int, k: int) -> float:
    """j (j-1) ... (j-k+1): coefficient of w^(j-k) in d^k/dw^k w^j."""
    return _FACT[j] / _FACT[j - k] if j >= k else 0.0


def _validate_points(points: object) -> tuple[np.ndarray, np.ndarray]:
    try:
        pts = np.array(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"points must be a numeric array of shape (N, 3): {exc}") from exc
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InvalidInputError(f"points must have shape (N, 3) [m], got shape {pts.shape}")
    n = pts.shape[0]
    if n < MIN_POINTS:
        raise InvalidInputError(
            f"a quartic spline needs at least {MIN_POINTS} points, got {n} "
            "(use ropewind.path.Line for two points)"
        )
    finite = np.all(np.isfinite(pts), axis=1)
    if not np.all(finite):
        i = int(np.flatnonzero(~finite)[0])
        raise InvalidInputError(f"point {i} = {pts[i].tolist()} is not finite")
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    bad = chords < MIN_POINT_DISTANCE_M
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise InvalidInputError(
            f"points {i} and {i + 1} are repeated (distance {chords[i]:.3g} m); consecutive "
            f"points must be at least {MIN_POINT_DISTANCE_M:g} m apart"
        )
    return pts, chords


def _solve_coefficients(pts: np.ndarray, theta: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """Scaled coefficients e_{j,s} of p_s(w) = sum_j e_j w^j, w in [0, 1], shape (m, 5, 3).

    Square sparse system: interpolation at the data sites, C0..C3 at the interior breakpoints,
    sigma''(0) = sigma''(1) = 0.
    """
    h = np.diff(breaks)
    m = h.size  # number of segments
    n = 5 * m
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    rhs = np.zeros((n, 3))
    r = 0
    seg_of = np.clip(np.searchsorted(breaks, theta, side="right") - 1, 0, m - 1)
    for i, (th, s) in enumerate(zip(theta, seg_of, strict=True)):  # interpolation
        w = (th - breaks[s]) / h[s]
        for j in range(5):
            rows.append(r)
            cols.append(5 * s + j)
            vals.append(w**j)
        rhs[r] = pts[i]
        r += 1
    for s in range(m - 1):  # C^k at breakpoint s+1: p_s^(k)(1) = (h_s/h_{s+1})^k p_{s+1}^(k)(0)
        ratio = h[s] / h[s + 1]
        for k in range(4):
            for j in range(k, 5):
                rows.append(r)
                cols.append(5 * s + j)
                vals.append(_falling(j, k))
            rows.append(r)
            cols.append(5 * (s + 1) + k)
            vals.append(-(ratio**k) * _FACT[k])
            r += 1
    rows.append(r)  # sigma''(0) = 0
    cols.append(2)
    vals.append(2.0)
    r += 1
    for j in range(2, 5):  # sigma''(1) = 0
        rows.append(r)
        cols.append(5 * (m - 1) + j)
        vals.append(_falling(j, 2))
    r += 1
    if r != n:  # internal consistency of the equation count, not an input check
        raise RuntimeError(f"spline system has {r} equations for {n} unknowns")
    K = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
    try:
        lu = spla.splu(K)
    except RuntimeError as exc:  # exactly singular: degenerate configuration
        raise InvalidInputError(f"spline system is singular for these points: {exc}") from exc
    z = lu.solve(rhs)
    z += lu.solve(rhs - K @ z)  # one step of iterative refinement
    if not np.all(np.isfinite(z)):
        raise InvalidInputError("spline system is singular for these points")
    return z.reshape(m, 5, 3)


class QuarticSpline(TabulatedCurve):
    """C³ quartic spline through taught points, theta in [0, 1] (Eq. 3.64-3.67).

    Chord-length parametrisation normalised to [0, 1], polynomial breakpoints midway between
    the interior taught points, boundary conditions sigma''(0) = sigma''(1) = 0 (see the module
    docstring for why). Implements the :class:`~ropewind.path.curve.Curve` protocol.

    Args:
        points: taught points [m], shape (N, 3), N >= 3, finite, consecutive points at least
            ``MIN_POINT_DISTANCE_M`` apart.

    Raises:
        InvalidInputError: wrong shape, too few points, non-finite values, repeated consecutive
            points, or a resulting curve that is not regular (min ||sigma'|| below
            ``REGULARITY_RTOL`` times the length, Eq. 3.6) -- the message names the point index.

    Attributes:
        points: the taught points [m], shape (N, 3), read-only.
        knots: parameter values of the taught points, shape (N,), knots[0] = 0, knots[-1] = 1.
        breakpoints: polynomial breakpoints b, shape (N-1,).
        coefficients: polynomial coefficients d_{j,s} of Eq. (3.65) in the normalised parameter
            (Eq. 3.67), shape (N-2, 5, 3): sigma_s(theta) = sum_j d_{j,s} (theta - b_s)^j.
        length: exact arc length [m].
    """

    def __init__(self, points: np.ndarray) -> None:
        pts, chords = _validate_points(points)
        total = float(np.sum(chords))
        knots = np.concatenate(([0.0], np.cumsum(chords) / total))  # Eq. (3.66)
        knots[-1] = 1.0
        # breakpoints midway between the interior data sites (see module docstring)
        breaks = np.concatenate(([0.0], 0.5 * (knots[1:-2] + knots[2:-1]), [1.0]))
        e = _solve_coefficients(pts, knots, breaks)
        h = np.diff(breaks)
        m = h.size
        coef = np.empty((m, 5, 3))
        for j in range(5):
            coef[:, j] = e[:, j] / h[:, None] ** j  # w = u / h -> monomials in u, Eq. (3.67)
        self._pts = pts
        self._knots = knots
        self._breaks = breaks
        self._coef = coef
        for a in (self._pts, self._knots, self._breaks, self._coef):
            a.setflags(write=False)
        self._m = m
        self._inner = breaks[1:-1].tolist()
        self._kl = breaks.tolist()
        self._table = spline_table(coef, breaks)
        self._init_arc_length()
        self._check_regular()
        self._projector: Projector | None = None

    # ---------------------------------------------------------------- properties
    @property
    def points(self) -> np.ndarray:
        """Taught points [m], shape (N, 3), read-only."""
        return self._pts

    @property
    def knots(self) -> np.ndarray:
        """Knot parameters of the taught points, shape (N,), from 0 to 1."""
        return self._knots

    @property
    def breakpoints(self) -> np.ndarray:
        """Polynomial breakpoints, shape (N-1,): 0, midpoints of the interior knots, 1."""
        return self._breaks

    @property
    def coefficients(self) -> np.ndarray:
        """Monomial coefficients per segment, shape (N-2, 5, 3) (Eq. 3.65, 3.67)."""
        return self._coef

    @property
    def n_segments(self) -> int:
        """Number of polynomial segments N - 2."""
        return self._m

    @property
    def length(self) -> float:
        """Exact arc length of the spline [m]."""
        return float(self._cum[-1])

    # ---------------------------------------------------------------- evaluation
    def _segment(self, theta: np.ndarray) -> np.ndarray:
        return np.searchsorted(self._breaks[1:-1], theta, side="right")

    def __call__(self, theta: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Derivative of order 0..3 at theta (Eq. 3.64-3.65).

        Args:
            theta: path parameter in [0, 1], scalar or shape (M,).
            order: derivative order 0..3 (order 4 via :meth:`fourth_derivative`).

        Returns:
            d^k sigma / d theta^k [m], shape (3,) for scalar theta, (M, 3) for an array.
        """
        order = check_order(order)
        arr, scalar = as_theta(theta)
        out = self._eval(arr, order)
        return out[0] if scalar else out

    def _eval(self, arr: np.ndarray, order: int) -> np.ndarray:
        out = np.empty((arr.size, 3))
        spline_eval_many(self._table, np.ascontiguousarray(arr, dtype=float), order, out)
        return out

    def fourth_derivative(self, theta: float | np.ndarray) -> np.ndarray:
        """Piecewise constant 4th derivative 24 d_{4,s} [m], shape (3,) or (M, 3).

        At a breakpoint the value of the segment to the right is returned (it jumps there).
        """
        arr, scalar = as_theta(theta)
        out = 24.0 * self._coef[self._segment(arr), 4]
        return out[0] if scalar else out

    def derivatives(self, theta: float) -> np.ndarray:
        """Hot path: rows sigma, sigma', sigma'', sigma''' at one theta, shape (4, 3) [m].

        No validation; a theta outside [0, 1] extrapolates the end segment.

        Args:
            theta: path parameter (Python float or numpy scalar).
        """
        out = np.empty((4, 3))
        spline_eval(self._table, float(theta), out)
        return out

    # ---------------------------------------------------------------- arc length
    def _speed(self, theta: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self._eval(theta, 1), axis=1)

    def _gl_segment(self, a: float, b: float, nsub: int) -> float:
        edges = np.linspace(a, b, nsub + 1)
        half = 0.5 * np.diff(edges)
        mid = 0.5 * (edges[1:] + edges[:-1])
        th = (mid[:, None] + half[:, None] * self._gl_x[None, :]).ravel()
        return float(
            np.sum(np.repeat(half, self._gl_x.size) * np.tile(self._gl_w, nsub) * self._speed(th))
        )

    def _init_arc_length(self) -> None:
        self._gl_x, self._gl_w = np.polynomial.legendre.leggauss(_GL_NODES)
        lengths = np.empty(self._m)
        nsub = np.ones(self._m, dtype=int)
        for s in range(self._m):
            a, b = self._kl[s], self._kl[s + 1]
            n = 1
            prev = self._gl_segment(a, b, n)
            while True:  # composite Gauss-Legendre, refined until two levels agree
                cur = self._gl_segment(a, b, 2 * n)
                n *= 2
                if abs(cur - prev) <= _GL_RTOL * max(cur, 1e-300) or n >= 64:
                    break
                prev = cur
            lengths[s] = cur
            nsub[s] = n
        self._nsub = nsub
        self._cum = np.concatenate(([0.0], np.cumsum(lengths)))
        self._cum.setflags(write=False)

    def _arc_scalar(self, theta: float) -> float:
        s = min(bisect_right(self._inner, theta), self._m - 1)
        a = self._kl[s]
        if theta <= a:
            return float(self._cum[s])
        return float(self._cum[s]) + self._gl_segment(a, theta, int(self._nsub[s]))

    def arc_length(self, theta: float | np.ndarray) -> float | np.ndarray:
        """Exact arc length from theta = 0 to theta (Eq. 3.25 with theta_0 = 0) [m].

        Composite Gauss-Legendre quadrature (16 nodes per sub-interval, sub-intervals per segment
        refined at construction until the segment length agrees to 1e-14 relative).

        Args:
            theta: path parameter in [0, 1], scalar or shape (M,).

        Returns:
            arc length [m], float or shape (M,).
        """
        arr, scalar = as_theta(theta)
        arr = np.clip(arr, 0.0, 1.0)
        out = np.array([self._arc_scalar(float(t)) for t in arr])
        return float(out[0]) if scalar else out

    def theta_at_arc_length(self, s: float | np.ndarray) -> float | np.ndarray:
        """Inverse of :meth:`arc_length`: the parameter at arc length s [m].

        Newton's method on arc_length(theta) - s (derivative ||sigma'||), kept inside a bracket
        of the knot segment with bisection as fallback; converges to ~1e-14 in theta.

        Args:
            s: arc length in [0, length] [m], scalar or shape (M,).

        Returns:
            theta in [0, 1], float or shape (M,).
        """
        arr = np.atleast_1d(np.asarray(s, dtype=float))
        scalar = np.ndim(s) == 0
        L = self.length
        if arr.ndim != 1 or not np.all(np.isfinite(arr)):
            raise InvalidInputError("s must be a finite scalar or shape (M,) [m]")
        bad = (arr < -1e-9 * L) | (arr > L * (1 + 1e-9))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(f"s[{i}] = {arr[i]!r} m is outside [0, {L!r}] m")
        out = np.array([self._theta_scalar(min(max(float(v), 0.0), L)) for v in arr])
        return float(out[0]) if scalar else out

    def _theta_scalar(self, s: float) -> float:
        cum = self._cum
        seg = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, self._m - 1))
        lo, hi = self._kl[seg], self._kl[seg + 1]
        slo, shi = float(cum[seg]), float(cum[seg + 1])
        if s <= slo:
            return lo
        if s >= shi:
            return hi
        th = lo + (s - slo) / (shi - slo) * (hi - lo)
        for _ in range(60):
            g = self._arc_scalar(th) - s
            if g > 0.0:
                hi = th
            else:
                lo = th
            s1 = self.derivatives(th)[1]
            speed = math.sqrt(float(s1 @ s1))
            new = th - g / speed
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            if abs(new - th) <= 1e-15:
                return new
            th = new
            if hi - lo < 1e-15:
                break
        return th

    # ---------------------------------------------------------------- checks
    def min_speed(self) -> tuple[float, float]:
        """Exact minimum of ||sigma'(theta)|| over [0, 1] and where it occurs.

        Per segment ||sigma'||² is a degree-6 polynomial; its minimum is found among the real
        roots of its derivative in the segment and the segment ends.

        Returns:
            (min ||sigma'|| [m], theta at the minimum).
        """
        best = (math.inf, 0.0)
        for s in range(self._m):
            c = self._coef[s]
            h = self._kl[s + 1] - self._kl[s]
            q = np.zeros(7)  # ||sigma'(u)||², coefficients highest power first
            for i in range(3):
                d1 = np.array([4.0 * c[4, i], 3.0 * c[3, i], 2.0 * c[2, i], c[1, i]])
                q += np.polymul(d1, d1)
            cand = [0.0, h]
            roots = np.roots(np.polyder(q)) if np.any(q[:-1]) else np.array([])
            cand += [float(r.real) for r in roots if abs(r.imag) < 1e-9 and 0.0 < r.real < h]
            vals = np.polyval(q, cand)
            k = int(np.argmin(vals))
            v = math.sqrt(max(float(vals[k]), 0.0))
            if v < best[0]:
                best = (v, self._kl[s] + cand[k])
        return best

    def _check_regular(self) -> None:
        vmin, th = self.min_speed()
        if vmin < REGULARITY_RTOL * self.length:
            s = min(bisect_right(self._inner, th), self._m - 1)
            raise InvalidInputError(
                f"the spline is not regular (Eq. 3.6): ||sigma'|| drops to {vmin:.3g} m at "
                f"theta = {th:.6g}, between points {s} and {s + 1} (allowed: >= "
                f"{REGULARITY_RTOL:g} x length = {REGULARITY_RTOL * self.length:.3g} m); "
                "remove or move points there"
            )

    # ---------------------------------------------------------------- projection
    def project(
        self, y: np.ndarray, theta_prev: float | None = None, strict: bool = False
    ) -> ProjectionResult:
        """Orthogonal projection of a point onto the spline (Eq. 3.20-3.24, 4.22-4.26).

        Args:
            y: point [m], shape (3,).
            theta_prev: warm start (previous theta*), or None for a global search.
            strict: raise ProjectionError if the result is not feasible (alpha >= 1) or the
                iteration did not converge.

        Returns:
            a :class:`~ropewind.path.projection.ProjectionResult`.
        """
        if self._projector is None:
            self._projector = Projector(self)
        y = np.asarray(y, dtype=float)
        if y.shape != (3,) or not np.all(np.isfinite(y)):
            raise InvalidInputError(f"y must be a finite point of shape (3,) [m], got {y!r}")
        if theta_prev is not None and not (math.isfinite(theta_prev)):
            raise InvalidInputError(f"theta_prev must be finite or None, got {theta_prev!r}")
        return self._projector.project(y, theta_prev, strict=strict)

    def __repr__(self) -> str:
        return f"QuarticSpline(N={self._pts.shape[0]} points, length={self.length:.6g} m)"
