"""The compiled evaluation of a quartic spline's coefficient table (thesis Eq. 3.64-3.65).

Below both :mod:`ropewind.path.spline` (which builds the table) and
:mod:`ropewind.path.projection` (whose compiled Newton iteration evaluates the curve through
it), so that neither imports the other for it: the table's layout, its one evaluation kernel
:func:`spline_eval` and the marker :class:`TabulatedCurve` by which the projection recognises a
curve it can evaluate in compiled code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "TABLE_COLUMNS",
    "TabulatedCurve",
    "spline_eval",
    "spline_eval_many",
    "spline_segment",
    "spline_table",
]

#: columns of a row of the kernel table: b_s, then per coordinate the 11 Horner coefficients
TABLE_COLUMNS = 34


# ---------------------------------------------------------------------------------------------
# compiled kernels: the only evaluation of the spline polynomials
# ---------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def spline_segment(table, theta):  # pragma: no cover - compiled
    """Segment index s of theta: ``bisect_right`` over the inner breakpoints ``table[1:, 0]``.

    The end segments extend to -inf / +inf (a theta outside [0, 1] extrapolates).
    """
    lo = 0
    hi = table.shape[0] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if theta < table[mid + 1, 0]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True, nogil=True)
def spline_eval(table, theta, out):  # pragma: no cover - compiled
    """Rows sigma, sigma', sigma'', sigma''' at theta into ``out`` (float64 (4, 3)), Horner.

    ``table`` is a :func:`spline_table` (e.g. ``QuarticSpline.kernel_table``): row s =
    ``(b_s, then per coordinate d0, d1, d2, d3, d4, 2 d2, 3 d3, 4 d4, 6 d3, 12 d4, 24 d4)``
    (Eq. 3.65 in u = theta - b_s).
    """
    s = spline_segment(table, theta)
    u = theta - table[s, 0]
    for i in range(3):
        k = 1 + 11 * i
        c1 = table[s, k + 1]
        c2b = table[s, k + 5]
        c3c = table[s, k + 8]
        out[0, i] = table[s, k] + u * (
            c1 + u * (table[s, k + 2] + u * (table[s, k + 3] + u * table[s, k + 4]))
        )
        out[1, i] = c1 + u * (c2b + u * (table[s, k + 6] + u * table[s, k + 7]))
        out[2, i] = c2b + u * (c3c + u * table[s, k + 9])
        out[3, i] = c3c + u * table[s, k + 10]


@njit(cache=True, nogil=True)
def spline_eval_many(table, thetas, order, out):  # pragma: no cover - compiled
    """Batch form: the derivative ``order`` (0..3) at every theta into ``out`` (M, 3)."""
    d = np.empty((4, 3))
    for k in range(thetas.shape[0]):
        spline_eval(table, thetas[k], d)
        for i in range(3):
            out[k, i] = d[order, i]


def spline_table(coef: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """The read-only float table of :func:`spline_eval`, shape (S, TABLE_COLUMNS).

    Row s: ``(b_s, then per coordinate i = x, y, z the Horner coefficients d0, d1, d2, d3,
    d4, 2 d2, 3 d3, 4 d4, 6 d3, 12 d4, 24 d4)`` of Eq. (3.65) in u = theta - b_s.

    Args:
        coef: monomial coefficients d_{j,s} in u = theta - b_s [m], shape (S, 5, 3).
        breaks: breakpoints b_0 = 0 < ... < b_S = 1, shape (S + 1,).
    """
    m = coef.shape[0]
    table = np.empty((m, TABLE_COLUMNS))
    table[:, 0] = breaks[:-1]
    for i in range(3):
        k = 1 + 11 * i
        table[:, k : k + 5] = coef[:, :, i]
        table[:, k + 5] = 2.0 * coef[:, 2, i]
        table[:, k + 6] = 3.0 * coef[:, 3, i]
        table[:, k + 7] = 4.0 * coef[:, 4, i]
        table[:, k + 8] = 6.0 * coef[:, 3, i]
        table[:, k + 9] = 12.0 * coef[:, 4, i]
        table[:, k + 10] = 24.0 * coef[:, 4, i]
    table.setflags(write=False)
    return table


class TabulatedCurve:
    """Base of the curves evaluated by :func:`spline_eval` on their :attr:`kernel_table`.

    :class:`~ropewind.path.projection.Projector` runs the whole Newton iteration of such a curve
    in one compiled call; any other Curve is evaluated through ``curve.derivatives``.
    """

    _table: np.ndarray

    @property
    def kernel_table(self) -> np.ndarray:
        """Read-only coefficient table of the compiled evaluation kernel (:func:`spline_table`),
        shape (S, TABLE_COLUMNS)."""
        return self._table
