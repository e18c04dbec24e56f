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
from ropewind.layout import Layout
from ropewind.path.curve import Curve
from ropewind.path.spline_table import TabulatedCurve, spline_eval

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
# The float64 work array w, declared once (sizes and offsets follow from it):
PROJECTION_WORK = Layout(
    "projection work array",
    derivs=(4, 3),  # sigma to sigma(3) at the current iterate (row-major)
    requested_derivs=(4, 3),  # the same at the requested parameter (written by the driver)
    requested_theta=(1,),  # parameter at which the next derivatives are requested
    theta=(1,),  # current iterate
    f=(1,),  # |y - sigma|^2 at the iterate
    step=(1,),  # last Newton step (halved while backtracking)
    candidate=(1,),  # the candidate theta + step (clamped to [0, 1])
    iterations=(1,),
    halvings=(1,),  # backtracking halvings of this step
    phase=(1,),  # 0: the start point is evaluated, 1: a candidate
    gradient=(1,),  # f', Eq. (4.25)
    speed_sq=(1,),  # |sigma'|^2
    residual_dot_curvature=(1,),  # (y - sigma)^T sigma''
    converged=(1,),
    at_end=(1,),
    residual=(3,),  # y - sigma
    tol=(1,),  # parameters of the Projector
    max_step=(1,),
    max_iter=(1,),
    alpha_max=(1,),
)
_o = PROJECTION_WORK.offset
_D, _DN, _REQ = _o("derivs"), _o("requested_derivs"), _o("requested_theta")
_TH, _F, _STEP, _NEW = _o("theta"), _o("f"), _o("step"), _o("candidate")
_IT, _BT, _PHASE = _o("iterations"), _o("halvings"), _o("phase")
_G, _SP2, _RS2 = _o("gradient"), _o("speed_sq"), _o("residual_dot_curvature")
_CONV, _ATEND, _R = _o("converged"), _o("at_end"), _o("residual")
_TOL, _MAXSTEP, _MAXITER, _AMAX = _o("tol"), _o("max_step"), _o("max_iter"), _o("alpha_max")
W_SIZE = PROJECTION_WORK.size()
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


#: The table of projection_step_kernel for a curve that is not a QuarticSpline (of the same
#: numba type as a spline's read-only table, so that the kernel is compiled once).
_NO_TABLE = np.zeros((0, 0))
_NO_TABLE.setflags(write=False)


@njit(cache=True, nogil=True)
def projection_step_kernel(table, y, theta_prev, w):  # pragma: no cover - compiled
    """:meth:`Projector.step` for compiled callers (arrays: :attr:`Projector.kernel_arrays`):
    the warm-started projection of y with a QuarticSpline ``table``; with an empty table (any
    other Curve, whose iteration :meth:`Projector.step` has already driven from Python into
    ``w``) the result found there. Returns :func:`_newton_result`."""
    if table.shape[0] > 0:
        return _project_spline(table, y, theta_prev, w)
    return _newton_result(w)


@njit(cache=True, nogil=True)
def projection_derivs(w):  # pragma: no cover - compiled
    """View of sigma to sigma''' at the last iterate of a work array, shape (4, 3): the
    ``ProjectionState.derivs`` of :meth:`Projector.step` (for compiled callers)."""
    return w[_D : _D + 12].reshape((4, 3))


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
        derivs_flat: the same 12 numbers as a row-major tuple of floats (computed on access).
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
    )

    def __init__(self, derivs: np.ndarray | None = None) -> None:
        self.theta_star = 0.0
        self.alpha = 0.0
        self.beta = 1.0
        self.distance = 0.0
        self.feasible = False
        self.iterations = 0
        self.at_end = False
        self.converged = False
        self.derivs = np.zeros((4, 3)) if derivs is None else derivs

    @property
    def derivs_flat(self) -> tuple[float, ...]:
        """``derivs`` as 12 floats, row-major (a new tuple each access)."""
        return tuple(self.derivs.ravel().tolist())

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
        curve: the path (uses ``curve.derivatives``). For a
            :class:`~ropewind.path.spline.QuarticSpline` the whole iteration is one compiled call
            (:func:`_project_spline`); for any other curve the same compiled iteration is driven
            from Python, one ``curve.derivatives`` call per evaluation.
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
        self._table = curve.kernel_table if isinstance(curve, TabulatedCurve) else None
        self._kernel_table = self._table if self._table is not None else _NO_TABLE
        self._w = self._work()  # the step's work array; holds the state's derivs buffer
        self._wp = self._work()  # the work array of project()
        self._state = ProjectionState(self._w[_D : _D + 12].reshape(4, 3))
        self._theta_samples = np.linspace(0.0, 1.0, self.n_global)
        self._samples = np.array(curve(self._theta_samples))
        self._samples.setflags(write=False)

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(table, w)``, the arrays of :func:`projection_step_kernel`, for a compiled caller
        that projects in its own kernel (the path follower's fused step). ``table``: the
        QuarticSpline's kernel table, or an empty one for another Curve (call :meth:`step`
        first: the iteration is driven from Python); ``w``: the work array of :meth:`step`,
        whose first 12 entries are the state's ``derivs`` (:func:`projection_derivs`). A
        projection run by the kernel leaves the state's scalars as they were."""
        return self._kernel_table, self._w

    def global_start(self, y: np.ndarray, n_candidates: int = 6) -> list[float]:
        """Starting parameters for the global search: local minima of the sampled distance.

        Args:
            y: point [m], shape (3,).
            n_candidates: how many of the best local minima to return.

        Returns:
            parameters sorted by increasing sampled distance.
        """
        loc = _sampled_minima(self._samples, np.asarray(y, dtype=float), n_candidates)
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
        y = np.asarray(y, dtype=float)
        r = self._solve(y, theta_prev, self._wp)
        th, alpha, beta, dist, it, at_end, converged, feasible = r
        result = ProjectionResult(th, alpha, beta, dist, feasible, it, at_end, converged)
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
                position=(float(y[0]), float(y[1]), float(y[2])),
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
        st = self._state
        if self._table is not None and theta_prev is not None:
            r = _project_spline(self._table, y, theta_prev, self._w)
        else:
            r = self._solve(np.asarray(y, dtype=float), theta_prev, self._w)
        (
            st.theta_star,
            st.alpha,
            st.beta,
            st.distance,
            st.iterations,
            st.at_end,
            st.converged,
            st.feasible,
        ) = r
        return st

    def _work(self) -> np.ndarray:
        w = np.zeros(W_SIZE)
        w[_TOL] = self.tol
        w[_MAXSTEP] = self.max_step
        w[_MAXITER] = self.max_iter
        w[_AMAX] = self.alpha_max
        return w

    def _run(self, y: np.ndarray, theta: float, w: np.ndarray) -> tuple:
        """One Newton iteration from theta in the work array w; :func:`_newton_result`."""
        if self._table is not None:
            return _project_spline(self._table, y, theta, w)
        derivatives = self.curve.derivatives
        dn = w[_DN : _DN + 12].reshape(4, 3)
        th = _newton_begin(w, theta)
        while True:  # the compiled iteration, driven with the curve evaluated in Python
            dn[:] = derivatives(th)
            if not _newton_next(w, y):
                return _newton_result(w)
            th = float(w[_REQ])

    def _solve(self, y: np.ndarray, theta_prev: float | None, w: np.ndarray) -> tuple:
        """Warm-started or (theta_prev None) global projection into w; :func:`_newton_result`."""
        if theta_prev is not None:
            return self._run(y, float(theta_prev), w)
        # global initialisation over evenly spread samples, §4.6.2: Newton from every local
        # minimum; smallest distance, among equal distances prefer a feasible one
        best, best_key, best_w = None, None, w
        for th0 in self.global_start(y):
            wk = w.copy()
            r = self._run(y, th0, wk)
            key = (float(wk[_F]), not r[7])
            if best_key is None or key < best_key:
                best, best_key, best_w = r, key, wk
        w[:] = best_w
        return best


@njit(cache=True, nogil=True)
def _sampled_minima(samples, y, n):  # pragma: no cover - compiled
    """Indices of the local minima of the squared distance from y to the samples (K, 3) (an
    end counts as a minimum if it is no farther than its neighbour), the ``n`` nearest first.
    Compiled: in NumPy these few passes over ~2000 samples took ~75 µs, most of a global
    search, which the path follower makes in its switch-on control cycle."""
    k = samples.shape[0]
    d2 = np.empty(k)
    for i in range(k):
        a = samples[i, 0] - y[0]
        b = samples[i, 1] - y[1]
        c = samples[i, 2] - y[2]
        d2[i] = a * a + b * b + c * c
    loc = np.empty(k, dtype=np.int64)
    m = 0
    for i in range(k):
        left = d2[i - 1] if i > 0 else np.inf
        right = d2[i + 1] if i < k - 1 else np.inf
        if d2[i] <= left and d2[i] <= right:
            loc[m] = i
            m += 1
    # The n nearest by selection, ties to the lower index (a stable sort's order): n is a few,
    # and np.argsort(kind="mergesort") with fancy indexing took ~2 s of the first run's compile.
    r = min(n, m)
    out = np.empty(r, dtype=np.int64)
    for j in range(r):
        best = j
        for i in range(j + 1, m):
            if d2[loc[i]] < d2[loc[best]]:
                best = i
        pick = loc[best]
        for i in range(best, j, -1):  # keep the rest in index order
            loc[i] = loc[i - 1]
        loc[j] = pick
        out[j] = pick
    return out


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
