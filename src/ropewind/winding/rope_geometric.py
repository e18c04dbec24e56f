"""The geometric rope check: the taut-rope tracker run over a whole spool trajectory.

:func:`check_rope_geometric` is ``check_rope(..., method="geometric")`` of
:mod:`ropewind.winding.rope` (the model: there and in ``docs/rope.md``): one compiled pass of
the tracker (:func:`~ropewind.winding.tracker_kernels.run_tracker_kernel`) over the samples,
then the pass rule (:func:`~ropewind.winding.rope_result.assemble_result`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ropewind.exceptions import RopewindError
from ropewind.winding.rods import RodLike
from ropewind.winding.rope_result import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_UNWRAP_TOLERANCE_DEG,
    RopeCheckResult,
    as_trajectory,
    assemble_result,
)
from ropewind.winding.tracker import (
    RopeEvent,
    RopeTracker,
)
from ropewind.winding.tracker_kernels import run_tracker_kernel
from ropewind.winding.tracker_layout import MAX_WRAPS

__all__ = ["check_rope_geometric"]


def check_rope_geometric(
    t,
    p_spool,
    spool_axis,
    anchor,
    rods: Sequence[RodLike],
    *,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    unwrap_tolerance_deg: float = DEFAULT_UNWRAP_TOLERANCE_DEG,
    t_taut_s: float | None = None,
    **tracker_options: float,
) -> RopeCheckResult:
    """The taut-rope check of a spool trajectory: ``check_rope(..., method="geometric")`` of
    :func:`ropewind.winding.rope.check_rope` (the arguments are explained there).

    Args:
        t, p_spool, spool_axis, anchor, rods: the trajectory, the rope's anchor and the rods.
        tolerance_deg, unwrap_tolerance_deg, t_taut_s: the pass rule.
        **tracker_options: the rope (:class:`~ropewind.winding.tracker.RopeTracker`'s keyword
            arguments: ``rope_radius_m``, ``snag_angle_deg``, ``spool_radius_m``,
            ``housing_radius_m``, ``housing_offset_m``, ``friction_coefficient``).

    Returns:
        The :class:`~ropewind.winding.rope_result.RopeCheckResult` (method "geometric"); its
        ``options`` hold the options given.

    Raises:
        InvalidInputError: a bad trajectory, rod or option.
        RopewindError: more than ``MAX_WRAPS`` wraps (a degenerate trajectory).
    """
    t, P, B = as_trajectory(t, p_spool, spool_axis)
    tr = RopeTracker(anchor, rods, **tracker_options)
    options = dict(
        tracker_options, tolerance_deg=tolerance_deg, unwrap_tolerance_deg=unwrap_tolerance_deg,
        t_taut_s=t_taut_s,
    )  # fmt: skip
    K = t.size
    n = len(tr.rods)
    o_wrap = np.empty((K, n))
    o_free = np.empty(K)
    o_paid = np.empty(K)
    o_leave = np.empty((K, 3))
    o_elev = np.empty(K)
    o_snag = np.empty(K, dtype=np.bool_)
    o_arm = np.empty(K, dtype=np.bool_)
    o_last = np.empty(K, dtype=np.int64)
    o_ev = np.empty((max(64, K // 10), 4))
    n_ev, err = run_tracker_kernel(
        t, P, B, *tr.kernel_state,
        o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_arm, o_last, o_ev,
    )  # fmt: skip
    if err >= 0:
        raise RopewindError(f"rope check: more than {MAX_WRAPS} wraps at t = {t[err]:.3f} s")
    n_ev = min(n_ev, o_ev.shape[0])
    events = tuple(RopeEvent.from_row(e, tr.rod_names) for e in o_ev[:n_ev])
    return assemble_result(
        t, P, o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_last, events, tr.rods,
        tr.rod_names, tolerance_deg, unwrap_tolerance_deg, t_taut_s, options,
    )  # fmt: skip
