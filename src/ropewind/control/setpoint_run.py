"""The setpoint filter (Eq. 4.21) run from rest towards a fixed target in one compiled call.

:func:`approach` gives, step for step, what ``SetpointFilter.reset(0)`` followed by repeated
``step_scalar(target)`` gives (the same rate limiter and the same zero-order-hold update, in
the same order of operations), stopped once the output is within ``tol`` of the target: the
planned traversal (``ropewind.sim.setup.plan_traversal``) steps it ~50 000 times.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ropewind.control.setpoint_filter import SetpointFilter
from ropewind.exceptions import InvalidInputError

__all__ = ["approach"]


@njit(cache=True, nogil=True)
def _approach_kernel(A, b, du_max, target, n_max, tol):  # pragma: no cover - compiled
    out = np.empty(n_max + 1)
    out[0] = 0.0
    r = 0.0
    x0 = 0.0
    x1 = 0.0
    x2 = 0.0
    n = 1
    for _ in range(n_max):
        du = target - r
        if du > du_max:
            du = du_max
        elif du < -du_max:
            du = -du_max
        r += du
        y0 = A[0, 0] * x0 + A[0, 1] * x1 + A[0, 2] * x2 + b[0] * r
        y1 = A[1, 0] * x0 + A[1, 1] * x1 + A[1, 2] * x2 + b[1] * r
        y2 = A[2, 0] * x0 + A[2, 1] * x1 + A[2, 2] * x2 + b[2] * r
        x0, x1, x2 = y0, y1, y2
        out[n] = target if target < y0 else y0  # min(y, target)
        n += 1
        if target - y0 < tol:
            break
    return out[:n].copy()


def approach(f: SetpointFilter, target: float, n_max: int, tol: float) -> np.ndarray:
    """Outputs y of a one-channel filter from rest at 0 stepped towards ``target``.

    Args:
        f: the filter (its A_d, b_d, rate limit and dt; its own state is not used or changed).
        target: the target [unit], finite.
        n_max: at most this many steps, >= 0.
        tol: stop after the first step with ``target - y < tol`` [unit].

    Returns:
        ``[0, min(y_1, target), min(y_2, target), ...]``, shape (n + 1,) for n steps.
    """
    if f.n_channels != 1:
        raise InvalidInputError("approach is for a one-channel filter")
    du_max = float((f.rate_limit * f.dt)[0])  # the filter's own max input change per step
    return _approach_kernel(f.A_d, f.b_d, du_max, float(target), int(n_max), float(tol))
