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
from numba import njit

from ropewind.exceptions import InvalidInputError, ProjectionError
from ropewind.path.curve import Curve
from ropewind.path.spline import QuarticSpline, spline_eval

__all__ = [
    "ProjectionResult",
    "ProjectionState",
    "Projector",
    "project",
    "arc_length_increment",
    "ArcLengthAccumulator",
    "dtheta_star_dt",
]


# ---------------------------------------------------------------------------------------------
# compiled kernels: the Newton iteration (4.23)-(4.26), the only implementation
# ---------------------------------------------------------------------------------------------
# The iteration is written in reverse-communication form so that one implementation serves every
# curve: _newton_begin / _newton_next never evaluate the curve themselves, they ask for the
# derivatives at w[_REQ] (written by the driver into w[_DN:_DN + 12]). For a QuarticSpline the
# driver is compiled too (_project_spline: the whole projection is one call); for any other
# Curve the driver is a Python loop over ``curve.derivatives`` (Projector._run).
#
# Layout of the float64 work array w (W_SIZE):
_D = 0  # 12: sigma, sigma', sigma'', sigma''' at the current iterate (row-major (4, 3))
_DN = 12  # 12: the same at the requested parameter w[_REQ] (written by the driver)
_REQ = 24  # parameter at which the next derivatives are requested
_TH, _F, _STEP, _NEW, _IT, _BT, _PHASE = 25, 26, 27, 28, 29, 30, 31
_G, _SP2, _RS2, _CONV, _ATEND, _R = 32, 33, 34, 35, 36, 37  # _R: 3, residual y - sigma
_TOL, _MAXSTEP, _MAXITER, _AMAX = 40, 41, 42, 43  # parameters of the Projector
W_SIZE = 44
_MAX_HALVINGS = 40


@njit(cache=True, nogil=True)
def _newton_begin(w, theta):  # pragma: no cover - compiled
    """Start the iteration at theta (clamped to [0, 1]); returns the parameter to evaluate."""
    theta = 0.0 if theta < 0.0 else (1.0 if theta > 1.0 else theta)
    w[_REQ] = theta
    w[_PHASE] = 0.0
    return theta


@njit(cache=True, nogil=True)
def _newton_next(w, y):  # pragma: no cover - compiled
    """Consume the derivatives at w[_REQ]; True: evaluate at the new w[_REQ] and call again.

    Safeguarded Newton iteration on f = |y - sigma|², f' and f'' of Eq. (4.25)-(4.26): a
    bounded descent step where f'' <= 0, steps limited to max_step and halved while they
    increase f, theta clamped to [0, 1], stop by (4.24) at the iterate just evaluated.
    """
    if w[_PHASE] == 0.0:  # first evaluation: the start point
        theta = w[_REQ]
        for k in range(12):
            w[_D + k] = w[_DN + k]
        r0, r1, r2 = y[0] - w[_DN], y[1] - w[_DN + 1], y[2] - w[_DN + 2]
        f = r0 * r0 + r1 * r1 + r2 * r2
        it = 0.0
    else:  # backtracking: accept the candidate unless it increases f
        theta = w[_TH]
        f = w[_F]
        it = w[_IT]
        q0, q1, q2 = y[0] - w[_DN], y[1] - w[_DN + 1], y[2] - w[_DN + 2]
        fn = q0 * q0 + q1 * q1 + q2 * q2
        if not fn <= f * (1.0 + 1e-13) + 1e-300:
            step = 0.5 * w[_STEP]
            new = theta + step
            new = 0.0 if new < 0.0 else (1.0 if new > 1.0 else new)
            w[_STEP] = step
            w[_NEW] = new
            w[_BT] += 1.0
            if w[_BT] < _MAX_HALVINGS:
                w[_REQ] = new
                return True
            # after the last halving the last evaluated candidate is taken, at the new theta
        theta = w[_NEW]
        for k in range(12):
            w[_D + k] = w[_DN + k]
        f, r0, r1, r2 = fn, q0, q1, q2
    a0, a1, a2 = w[_D + 3], w[_D + 4], w[_D + 5]
    b0, b1, b2 = w[_D + 6], w[_D + 7], w[_D + 8]
    g = -2.0 * (r0 * a0 + r1 * a1 + r2 * a2)  # Eq. (4.25)
    sp2 = a0 * a0 + a1 * a1 + a2 * a2
    rs2 = r0 * b0 + r1 * b1 + r2 * b2
    hss = 2.0 * sp2 - 2.0 * rs2  # Eq. (4.26)
    max_step = w[_MAXSTEP]
    if hss > 0.0:
        step = -g / hss  # Eq. (4.23)
    else:  # f'' <= 0: Newton would go uphill; bounded descent step instead
        step = -math.copysign(max_step, g)
    if step > max_step:
        step = max_step
    elif step < -max_step:
        step = -max_step
    new = theta + step
    new = 0.0 if new < 0.0 else (1.0 if new > 1.0 else new)
    w[_TH] = theta
    w[_F] = f
    w[_R] = r0
    w[_R + 1] = r1
    w[_R + 2] = r2
    w[_G] = g
    w[_SP2] = sp2
    w[_RS2] = rs2
    tol = w[_TOL]
    conv = -tol < new - theta < tol and (0.0 < new < 1.0 or new == theta)
    # Eq. (4.24): stop at this iterate, whose derivatives are at hand (a tiny step onto a
    # bound is still taken, so that a clamped theta* is exactly 0 or 1)
    if conv or it >= w[_MAXITER]:
        at_end = (theta <= 0.0 and g > 0.0) or (theta >= 1.0 and g < 0.0)
        w[_ATEND] = 1.0 if at_end else 0.0
        w[_CONV] = 1.0 if (conv or at_end) else 0.0  # at an end: the end point is the minimiser
        w[_IT] = it
        return False
    w[_IT] = it + 1.0
    w[_STEP] = step
    w[_NEW] = new
    w[_BT] = 0.0
    w[_PHASE] = 1.0
    w[_REQ] = new
    return True


@njit(cache=True, nogil=True)
def _newton_result(w):  # pragma: no cover - compiled
    """(theta*, alpha, beta, distance, iterations, at_end, converged, feasible) of a finished
    iteration (Eq. 3.23, 3.24, 3.30)."""
    alpha = w[_RS2] / w[_SP2]  # Eq. (3.23)
    beta = 1.0 / (1.0 - alpha) if alpha != 1.0 else math.inf  # Eq. (3.30)
    conv = w[_CONV] != 0.0
    return (
        w[_TH],
        alpha,
        beta,
        math.sqrt(w[_F]),
        int(w[_IT]),
        w[_ATEND] != 0.0,
        conv,
        conv and alpha < w[_AMAX],  # Eq. (3.24)
    )


@njit(cache=True, nogil=True)
def _project_spline(table, y, theta, w):  # pragma: no cover - compiled
    """The whole warm-started projection onto a QuarticSpline (its kernel table)."""
    dn = w[_DN : _DN + 12].reshape((4, 3))
    theta = _newton_begin(w, theta)
    while True:
        spline_eval(table, theta, dn)
        if not _newton_next(w, y):
            return _newton_result(w)
        theta = w[_REQ]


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


class ProjectionState:
    """Mutable result of :meth:`Projector.step`, owned by the projector and reused every call.

    The attributes are overwritten by every :meth:`Projector.step`; copy what must outlive the
    next call. Same meaning as in :class:`ProjectionResult`.

    Attributes:
        theta_star: optimal path parameter theta* in [0, 1] (Eq. 3.20): the last Newton iterate,
            at which the step of Eq. (4.23) was below ``tol`` (Eq. 4.24).
        alpha: alpha(y) at theta* (Eq. 3.23) [-].
        beta: 1 / (1 - alpha) (Eq. 3.30) [-]; inf if alpha = 1.
        distance: ||y - sigma(theta*)|| [m].
        feasible: converged and alpha < alpha_max (Eq. 3.24).
        iterations: Newton steps taken.
        at_end: theta* clamped at 0 or 1 with the minimiser at the end point.
        converged: the termination condition (4.24) was met within ``max_iter``.
        derivs: sigma, sigma', sigma'', sigma''' at theta* [m], float64 array of shape (4, 3),
            C-contiguous, filled in place (the same array object every call). Pass it to
            :meth:`~ropewind.frames.ParallelTransportFrame.frame_and_derivative_at` and
            :meth:`~ropewind.winding.spool.SpoolOrientation.step_at` instead of re-evaluating
            the curve.
        derivs_flat: the same 12 numbers as a row-major tuple of floats (a new tuple each call;
            accepted by the same methods, which then skip reading the array).
    """

    __slots__ = (
        "theta_star",
        "alpha",
        "beta",
        "distance",
        "feasible",
        "iterations",
        "at_end",
        "converged",
        "derivs",
        "derivs_flat",
    )

    def __init__(self) -> None:
        self.theta_star = 0.0
        self.alpha = 0.0
        self.beta = 1.0
        self.distance = 0.0
        self.feasible = False
        self.iterations = 0
        self.at_end = False
        self.converged = False
        self.derivs = np.zeros((4, 3))
        self.derivs_flat: tuple[float, ...] = (0.0,) * 12

    def __repr__(self) -> str:
        return (
            f"ProjectionState(theta_star={self.theta_star!r}, alpha={self.alpha!r}, "
            f"distance={self.distance!r}, feasible={self.feasible}, iterations={self.iterations},"
            f" at_end={self.at_end}, converged={self.converged})"
        )


class Projector:
    """Hot-path orthogonal projection onto any :class:`~ropewind.path.curve.Curve`.

    Setup samples the curve once for the global initialisation; :meth:`project` neither
    validates nor allocates more than the result, and :meth:`step` (the 1 kHz hot path) fills
    one reused :class:`ProjectionState` including the curve derivatives at theta*, so that the
    frames and the spool orientation of the same step need no further curve evaluation.

    Newton iteration (Eq. 4.23), terminated by (4.24) as soon as the step computed at the
    current iterate is below ``tol``: that iterate, where the derivatives have just been
    evaluated, is returned (it is within ~tol of the minimiser; with quadratic convergence the
    untaken step is much smaller still). A warm start moving by ~1e-5 per call typically needs
    2-3 curve evaluations.

    Args:
        curve: the path (uses ``curve.derivatives``; a ``_derivs_flat`` method returning the
            same 12 numbers as a tuple of floats is used when present, as a faster path).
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
        flat = getattr(curve, "_derivs_flat", None)
        if flat is None:

            def flat(theta: float, _d=curve.derivatives) -> tuple[float, ...]:
                return tuple(np.ravel(_d(theta)).tolist())

        self._derivs = flat
        self._state = ProjectionState()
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
        th, f, alpha, it, converged, at_end, _ = self._solve(y0, y1, y2, theta_prev, y)
        beta = 1.0 / (1.0 - alpha) if alpha != 1.0 else math.inf  # Eq. (3.30)
        feasible = converged and alpha < self.alpha_max  # Eq. (3.24)
        result = ProjectionResult(th, alpha, beta, math.sqrt(f), feasible, it, at_end, converged)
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

    def step(self, y: np.ndarray, theta_prev: float | None) -> ProjectionState:
        """Hot path: project y and fill the reused :class:`ProjectionState` (no allocation).

        Same numbers as :meth:`project` (same iteration), plus the curve derivatives at theta*
        in ``state.derivs`` (shape (4, 3), filled in place) and ``state.derivs_flat``. No
        validation, never raises for an infeasible point (read ``state.feasible``).

        Args:
            y: point [m], float64 array of shape (3,).
            theta_prev: previous theta* (warm start, Eq. 4.23), or None for the global search
                of §4.6.2 (allocates; for the first step only).

        Returns:
            The projector's :class:`ProjectionState` (the same object every call).
        """
        y0, y1, y2 = y.tolist()
        th, f, alpha, it, converged, at_end, d = self._solve(y0, y1, y2, theta_prev, y)
        st = self._state
        st.theta_star = th
        st.alpha = alpha
        st.beta = 1.0 / (1.0 - alpha) if alpha != 1.0 else math.inf  # Eq. (3.30)
        st.distance = math.sqrt(f)
        st.feasible = converged and alpha < self.alpha_max  # Eq. (3.24)
        st.iterations = it
        st.at_end = at_end
        st.converged = converged
        st.derivs_flat = d
        _PACK12(st.derivs, 0, *d)
        return st

    def _solve(
        self, y0: float, y1: float, y2: float, theta_prev: float | None, y: np.ndarray
    ) -> tuple[float, float, float, int, bool, bool, tuple[float, ...]]:
        if theta_prev is None:  # global initialisation over evenly spread samples, §4.6.2
            runs = [self._newton(y0, y1, y2, th0) for th0 in self.global_start(np.asarray(y))]
            # smallest distance; among equal distances prefer a feasible one
            return min(runs, key=lambda r: (r[1], not (r[4] and r[2] < self.alpha_max)))
        return self._newton(y0, y1, y2, float(theta_prev))

    def _newton(
        self, y0: float, y1: float, y2: float, theta: float
    ) -> tuple[float, float, float, int, bool, bool, tuple[float, ...]]:
        """Safeguarded Newton iteration; returns (theta, f, alpha, iterations, converged,
        at_end, derivatives at theta as 12 floats)."""
        derivs = self._derivs
        tol, max_step, max_iter = self.tol, self.max_step, self.max_iter
        theta = 0.0 if theta < 0.0 else (1.0 if theta > 1.0 else theta)
        d = derivs(theta)
        s0, s1, s2, a0, a1, a2, b0, b1, b2 = d[:9]
        r0, r1, r2 = y0 - s0, y1 - s1, y2 - s2
        f = r0 * r0 + r1 * r1 + r2 * r2
        converged = False
        it = 0
        while True:
            g = -2.0 * (r0 * a0 + r1 * a1 + r2 * a2)  # Eq. (4.25)
            sp2 = a0 * a0 + a1 * a1 + a2 * a2
            rs2 = r0 * b0 + r1 * b1 + r2 * b2
            hss = 2.0 * sp2 - 2.0 * rs2  # Eq. (4.26)
            if hss > 0.0:
                step = -g / hss  # Eq. (4.23)
            else:  # f'' <= 0: Newton would go uphill; bounded descent step instead
                step = -math.copysign(max_step, g)
            if step > max_step:
                step = max_step
            elif step < -max_step:
                step = -max_step
            new = theta + step
            new = 0.0 if new < 0.0 else (1.0 if new > 1.0 else new)
            if -tol < new - theta < tol and (0.0 < new < 1.0 or new == theta):
                # Eq. (4.24): stop at this iterate, whose derivatives are at hand (a tiny step
                # onto a bound is still taken, so that a clamped theta* is exactly 0 or 1)
                converged = True
                break
            if it >= max_iter:
                break
            it += 1
            for _ in range(40):  # backtrack while the step increases f
                dn = derivs(new)
                q0, q1, q2 = y0 - dn[0], y1 - dn[1], y2 - dn[2]
                fn = q0 * q0 + q1 * q1 + q2 * q2
                if fn <= f * (1.0 + 1e-13) + 1e-300:
                    break
                step *= 0.5
                new = theta + step
                new = 0.0 if new < 0.0 else (1.0 if new > 1.0 else new)
            theta, d, f, r0, r1, r2 = new, dn, fn, q0, q1, q2
            a0, a1, a2, b0, b1, b2 = dn[3:9]
        at_end = (theta <= 0.0 and g > 0.0) or (theta >= 1.0 and g < 0.0)
        if at_end:
            converged = True  # the constrained minimiser is the end point
        alpha = rs2 / sp2  # Eq. (3.23)
        return theta, f, alpha, it, converged, at_end, d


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
