"""Orthogonal projection onto a path and the tangential coordinate (thesis §3.3.2-3.3.3, §4.6.2).

theta* = argmin_theta ||y - sigma(theta)||² over [0, 1] (Eq. 3.20) is found by Newton's method
(Eq. 4.23) on f(theta) = ||y - sigma(theta)||² with f' and f'' of Eq. (4.25)-(4.26), warm-started
from the previous theta* and stopped when |theta_i - theta_{i-1}| < tol (Eq. 4.24). The first call
(no warm start) initialises at the best of evenly spread samples (§4.6.2), refined by Newton from
every local minimum of the sampled distance so that the global minimiser is found even where the
path passes close to itself.

Safeguards beyond the thesis (the thesis iteration assumes f'' > 0): if f'' <= 0 (the Newton step
would go uphill) a bounded descent step along -f' is taken instead; every step is limited to
``max_step`` and halved while it increases f; theta is clamped to [0, 1]. At the path ends the
constrained minimiser may be the end point itself, where (3.21) does not hold: the result then has
``at_end=True``. A point outside the feasible neighbourhood (3.24), alpha >= 1, is reported with
``feasible=False`` (``strict=True`` raises :class:`~ropewind.exceptions.ProjectionError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ropewind.exceptions import InvalidInputError, ProjectionError
from ropewind.path.curve import Curve

__all__ = [
    "ProjectionResult",
    "Projector",
    "project",
    "arc_length_increment",
    "ArcLengthAccumulator",
    "dtheta_star_dt",
]


@dataclass(frozen=True, slots=True)
class ProjectionResult:
    """Result of an orthogonal projection onto a path.

    Attributes:
        theta_star: optimal path parameter theta* in [0, 1] (Eq. 3.20).
        alpha: alpha(y) = (y - sigma)^T sigma'' / ||sigma'||² at theta* (Eq. 3.23) [-].
        beta: beta(y) = 1 / (1 - alpha) (Eq. 3.30) [-]; inf if alpha = 1.
        distance: ||y - sigma(theta*)|| (Eq. 4.28) [m].
        feasible: the iteration converged and alpha < 1, i.e. y is in the feasible
            neighbourhood (3.24) and theta* is a strict local minimiser.
        iterations: Newton iterations used.
        at_end: theta* is clamped at 0 or 1; there the minimiser may be the end point itself,
            where the orthogonality condition (3.21) does not hold.
        converged: the termination condition (4.24) was met within ``max_iter``.
    """

    theta_star: float
    alpha: float
    beta: float
    distance: float
    feasible: bool
    iterations: int
    at_end: bool
    converged: bool


class Projector:
    """Hot-path orthogonal projection onto any :class:`~ropewind.path.curve.Curve`.

    Setup samples the curve once for the global initialisation; :meth:`project` neither
    validates nor allocates more than the result.

    Args:
        curve: the path (uses ``curve.derivatives``; a ``_derivs_list`` method returning the
            same rows as Python lists is used when present, as a faster path).
        tol: termination tolerance epsilon of Eq. (4.24) on |theta_i - theta_{i-1}| [-].
        max_iter: maximum Newton iterations per call.
        n_global: number of evenly spread parameter samples for the global initialisation
            (§4.6.2); default max(1001, 20 per spline segment).
        max_step: largest parameter change of one iteration [-].
        alpha_max: feasibility threshold: ``feasible`` requires alpha < alpha_max. The thesis
            neighbourhood (3.24) is alpha_max = 1 (default); a value below 1 keeps a margin
            from the centre of curvature, where beta = 1 / (1 - alpha) of Eq. (3.30) blows up.
    """

    def __init__(
        self,
        curve: Curve,
        tol: float = 1e-10,
        max_iter: int = 20,
        n_global: int | None = None,
        max_step: float = 0.05,
        alpha_max: float = 1.0,
    ) -> None:
        if not callable(getattr(curve, "derivatives", None)):
            raise InvalidInputError("curve must implement the Curve protocol (derivatives)")
        if not (math.isfinite(tol) and tol > 0):
            raise InvalidInputError(f"tol must be finite and > 0, got {tol!r}")
        if int(max_iter) < 1:
            raise InvalidInputError(f"max_iter must be >= 1, got {max_iter!r}")
        if not (math.isfinite(max_step) and max_step > 0):
            raise InvalidInputError(f"max_step must be finite and > 0, got {max_step!r}")
        if n_global is None:
            n_global = max(1001, 20 * int(getattr(curve, "n_segments", 0)) + 1)
        if int(n_global) < 2:
            raise InvalidInputError(f"n_global must be >= 2, got {n_global!r}")
        self.curve = curve
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.max_step = float(max_step)
        self.n_global = int(n_global)
        if not alpha_max <= 1.0:
            raise InvalidInputError(f"alpha_max must be <= 1, got {alpha_max!r}")
        self.alpha_max = float(alpha_max)
        fast = getattr(curve, "_derivs_list", None)
        if fast is None:

            def fast(theta: float, _d=curve.derivatives) -> list[list[float]]:
                return _d(theta).tolist()

        self._derivs = fast
        self._theta_samples = np.linspace(0.0, 1.0, self.n_global)
        self._samples = np.array(curve(self._theta_samples))
        self._samples.setflags(write=False)

    def global_start(self, y: np.ndarray, n_candidates: int = 6) -> list[float]:
        """Starting parameters for the global search: local minima of the sampled distance.

        Args:
            y: point [m], shape (3,).
            n_candidates: how many of the best local minima to return.

        Returns:
            parameters sorted by increasing sampled distance.
        """
        d2 = np.sum((self._samples - y) ** 2, axis=1)
        pad = np.concatenate(([np.inf], d2, [np.inf]))
        loc = np.flatnonzero((d2 <= pad[:-2]) & (d2 <= pad[2:]))
        loc = loc[np.argsort(d2[loc])][:n_candidates]
        return [float(self._theta_samples[i]) for i in loc]

    def project(
        self, y: np.ndarray, theta_prev: float | None = None, strict: bool = False
    ) -> ProjectionResult:
        """Project a point onto the curve.

        Args:
            y: point [m], shape (3,) (not validated: hot path).
            theta_prev: previous theta* for the warm start (Eq. 4.23, theta_{k,0} = theta*_{k-1}),
                or None for the global initialisation of §4.6.2.
            strict: raise ProjectionError instead of returning an infeasible result.

        Returns:
            the :class:`ProjectionResult`.

        Raises:
            ProjectionError: only with ``strict=True``, if alpha >= 1 or no convergence.
        """
        y0, y1, y2 = float(y[0]), float(y[1]), float(y[2])
        if theta_prev is None:  # global initialisation over evenly spread samples, §4.6.2
            runs = [self._newton(y0, y1, y2, th0) for th0 in self.global_start(np.asarray(y))]
            result = min(runs, key=lambda fr: (fr[0], not fr[1].feasible))[1]
        else:
            result = self._newton(y0, y1, y2, float(theta_prev))[1]
        if strict and not result.feasible:
            why = (
                "the Newton iteration did not converge"
                if not result.converged
                else f"alpha = {result.alpha:.6g} >= {self.alpha_max:g}: the point left the "
                "feasible neighbourhood of the path (Eq. 3.24)"
            )
            raise ProjectionError(
                f"projection onto the path is not unique: {why} (theta = {result.theta_star:.9g},"
                f" distance {result.distance:.6g} m)",
                position=(y0, y1, y2),
                theta=result.theta_star,
                alpha=result.alpha,
            )
        return result

    def _newton(
        self, y0: float, y1: float, y2: float, theta: float
    ) -> tuple[float, ProjectionResult]:
        derivs = self._derivs
        tol, max_step = self.tol, self.max_step
        theta = 0.0 if theta < 0.0 else (1.0 if theta > 1.0 else theta)
        s, d1, d2, _ = derivs(theta)
        r0, r1, r2 = y0 - s[0], y1 - s[1], y2 - s[2]
        f = r0 * r0 + r1 * r1 + r2 * r2
        g = -2.0 * (r0 * d1[0] + r1 * d1[1] + r2 * d1[2])  # Eq. (4.25)
        sp2 = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
        rs2 = r0 * d2[0] + r1 * d2[1] + r2 * d2[2]
        hss = 2.0 * sp2 - 2.0 * rs2  # Eq. (4.26)
        converged = False
        it = 0
        while it < self.max_iter:
            it += 1
            if hss > 0.0:
                step = -g / hss  # Eq. (4.23)
            else:  # f'' <= 0: Newton would go uphill; bounded descent step instead
                step = -math.copysign(max_step, g)
            if step > max_step:
                step = max_step
            elif step < -max_step:
                step = -max_step
            for _ in range(40):  # backtrack while the step increases f
                new = theta + step
                new = 0.0 if new < 0.0 else (1.0 if new > 1.0 else new)
                s, d1n, d2n, _ = derivs(new)
                q0, q1, q2 = y0 - s[0], y1 - s[1], y2 - s[2]
                fn = q0 * q0 + q1 * q1 + q2 * q2
                if fn <= f * (1.0 + 1e-13) + 1e-300:
                    break
                step *= 0.5
            dtheta = new - theta
            theta = new
            r0, r1, r2, f, d1, d2 = q0, q1, q2, fn, d1n, d2n
            g = -2.0 * (r0 * d1[0] + r1 * d1[1] + r2 * d1[2])  # Eq. (4.25)
            sp2 = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
            rs2 = r0 * d2[0] + r1 * d2[1] + r2 * d2[2]
            hss = 2.0 * sp2 - 2.0 * rs2  # Eq. (4.26)
            if abs(dtheta) < tol:  # Eq. (4.24)
                converged = True
                break
        at_end = (theta <= 0.0 and g > 0.0) or (theta >= 1.0 and g < 0.0)
        if at_end:
            converged = True  # the constrained minimiser is the end point
        alpha = rs2 / sp2  # Eq. (3.23)
        beta = 1.0 / (1.0 - alpha) if alpha != 1.0 else math.inf  # Eq. (3.30)
        feasible = converged and alpha < self.alpha_max  # Eq. (3.24)
        res = ProjectionResult(
            theta, alpha, beta, math.sqrt(f), feasible, it, bool(at_end), converged
        )
        return f, res


def project(curve: Curve, y: np.ndarray, theta_prev: float | None = None) -> ProjectionResult:
    """One-off projection of a point onto a curve (builds a :class:`Projector`).

    Args:
        curve: the path.
        y: point [m], shape (3,).
        theta_prev: warm start, or None for the global search.
    """
    y = np.asarray(y, dtype=float)
    if y.shape != (3,) or not np.all(np.isfinite(y)):
        raise InvalidInputError(f"y must be a finite point of shape (3,) [m], got {y!r}")
    return Projector(curve).project(y, theta_prev)


def arc_length_increment(curve: Curve, theta_prev: float, theta_new: float) -> float:
    """Incremental arc length of Eq. (4.27): (theta_new - theta_prev) ||sigma'(theta_new)|| [m].

    This is a first-order (backward rectangle) rule: summed over steps of size dtheta the
    accumulated eta_1 converges to the exact arc length with error O(dtheta).

    Args:
        curve: the path.
        theta_prev: previous theta*_{k-1}.
        theta_new: current theta*_k.
    """
    d1 = curve.derivatives(theta_new)[1]
    return (theta_new - theta_prev) * math.sqrt(float(d1 @ d1))  # Eq. (4.27)


class ArcLengthAccumulator:
    """Running tangential coordinate eta_1 by the incremental update of Eq. (4.27).

    Args:
        curve: the path.
        theta0: initial theta*_0.
        eta0: initial eta_1 [m] (0: arc length measured from theta0, Eq. 3.25).
    """

    def __init__(self, curve: Curve, theta0: float, eta0: float = 0.0) -> None:
        self.curve = curve
        self._theta0 = float(theta0)
        self._eta0 = float(eta0)
        self.reset()

    def reset(self, theta0: float | None = None, eta0: float | None = None) -> None:
        """Restart from theta0 / eta0 (defaults: the constructor values)."""
        if theta0 is not None:
            self._theta0 = float(theta0)
        if eta0 is not None:
            self._eta0 = float(eta0)
        self.theta = self._theta0
        self.eta = self._eta0

    def step(self, theta_star: float) -> float:
        """Advance to the new theta*_k and return eta_{1,k} [m] (Eq. 4.27)."""
        self.eta += arc_length_increment(self.curve, self.theta, theta_star)
        self.theta = float(theta_star)
        return self.eta


def dtheta_star_dt(curve: Curve, y: np.ndarray, y_dot: np.ndarray, theta_star: float) -> float:
    """Time derivative of the optimal path parameter (Eq. 3.29 / 3.31).

    theta*_dot = beta e_par^T y_dot / ||sigma'(theta*)||, beta = 1 / (1 - alpha).

    Args:
        curve: the path.
        y: point [m], shape (3,).
        y_dot: its velocity [m/s], shape (3,).
        theta_star: the projection theta* of y (interior, feasible).

    Returns:
        d theta* / dt [1/s].
    """
    D = curve.derivatives(theta_star)
    r = np.asarray(y, dtype=float) - D[0]
    sp2 = float(D[1] @ D[1])
    alpha = float(r @ D[2]) / sp2  # Eq. (3.23)
    return float(np.asarray(y_dot, dtype=float) @ D[1]) / ((1.0 - alpha) * sp2)  # Eq. (3.29)
