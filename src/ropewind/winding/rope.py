"""Rope check: does the rope wrap each rod, how far, and where does it snag (geometric model).

Given the spool trajectory of a winding (spool centre ``p_spool`` = TCP, spool axis B), this
module follows the taut rope from the fixed anchor to the spool and tells, rod by rod, whether
it is wound (``docs/rope.md`` has the model, its assumptions and the outputs).

Model (taut rope, rigid rods, thesis §4.3 assumptions: the rope does not stretch and is kept
taut by the constant spool tension):

* The rope runs from the anchor around a **stack of wraps** -- each a rod, a winding sign
  s = ±1 (right-handed about the rod axis, travelling from the anchor to the spool), an entry
  and an exit tangent angle and the wrap angle φ ≥ 0 -- and then free to the spool.
* Only the **last wrap** moves: its entry tangent point is fixed (the rope before it is held
  by friction), its exit tangent follows the spool. Along the rod axis the tension T is
  uniform; new rope is laid at the exit with a slope that turns towards the free segment's
  slope by at most μ per radian of wrap (friction bounds the geodesic curvature), and the wrap
  slides along the rod as a whole when the net axial pull exceeds μ·T·φ.
* A wrap that unwinds below 0° is **popped**; a wrap whose rope reaches beyond the rod's free
  end **slides off** and is popped too (the base end is mounted: the rope rests against it).
* A free segment (last contact -> spool) that cuts a rod (distance from the axis below
  rod radius + rope radius, between base and tip) **pushes** a new wrap with the segment's
  winding sign; a segment that sweeps across a rod within one sample is caught as well.
* The rope is a line at the rope's centre: each rod acts as a cylinder of radius
  ``radius_m + rope_radius_m``; layers of rope on a rod are not modelled.
* **Snag**: the rope leaves the spool more than ``snag_angle_deg`` off the plane normal to the
  spool axis (it rides over the spool flange), or it touches the spool housing / arm, modelled
  as a cylinder of radius ``housing_radius_m`` behind the spool (along −B from
  ``housing_offset_m`` on).

Two levels of API:

* :class:`RopeTracker` -- the 1 kHz hot path: ``step(t, p_spool, spool_axis)`` returns the
  point where the rope leaves its last contact; the pull direction on the spool is
  ``(leave − p_spool)/‖leave − p_spool‖``. Compiled with numba, allocation-free without events.
* :func:`check_rope` -- a whole trajectory at once -> :class:`RopeCheckResult` with per-rod
  :class:`RodResult`; ``method="mujoco"`` runs the physics check of
  :mod:`ropewind.winding.rope_mujoco` instead.

This module is the check's entry point and names the whole API; the parts live in modules of
one concept each, below it (lower ones never import higher ones):

* :mod:`~ropewind.winding.rods` -- :class:`RodLike`, :class:`SimpleRod`, :func:`rod_coordinates`;
* :mod:`~ropewind.winding.tracker_layout` -- the layout of the tracker's compiled state (arena);
* :mod:`~ropewind.winding.tracker_kernels` -- the compiled tracker step and its batch run;
* :mod:`~ropewind.winding.tracker` -- :class:`RopeTracker`, :class:`Wrap`, :class:`RopeEvent`;
* :mod:`~ropewind.winding.rope_result` -- :class:`RopeCheckResult`, :class:`RodResult`, the
  pass rule;
* :mod:`~ropewind.winding.rope_geometric` -- the geometric check (the tracker over a trajectory);
* :mod:`~ropewind.winding.rope_chain` -- the MuJoCo check's measurements of its node chains;
* :mod:`~ropewind.winding.rope_mujoco` -- the MuJoCo check.

Example:
    >>> import numpy as np
    >>> from ropewind.winding.rope import check_rope, SimpleRod
    >>> rod = SimpleRod("A", base=(0, 0, 0), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
    >>> t = np.linspace(0.0, 10.0, 2001)
    >>> ang = 2 * np.pi * 1.5 * t / 10.0            # the spool circles 1.5 turns, counter-clockwise
    >>> p = np.c_[0.1 * np.cos(ang), 0.1 * np.sin(ang), np.full_like(t, 0.15)]
    >>> res = check_rope(t, p, [0, 0, 1], anchor=(0.3, 0.0, 0.15), rods=[rod])
    >>> res.rods[0].wound, round(res.rods[0].final_wrap_deg), res.contact_order
    (True, 373, ('A',))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ropewind.exceptions import InvalidInputError
from ropewind.winding import rope_mujoco
from ropewind.winding.rods import RodLike, SimpleRod, rod_coordinates
from ropewind.winding.rope_geometric import check_rope_geometric
from ropewind.winding.rope_mujoco import render_mujoco
from ropewind.winding.rope_result import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_UNWRAP_TOLERANCE_DEG,
    RodResult,
    RopeCheckResult,
)
from ropewind.winding.tracker import (
    DEFAULT_FRICTION,
    DEFAULT_HOUSING_OFFSET_M,
    DEFAULT_HOUSING_RADIUS_M,
    DEFAULT_SNAG_ANGLE_DEG,
    RopeEvent,
    RopeTracker,
    Wrap,
)
from ropewind.winding.tracker_kernels import (
    leave_point_view,
    leave_velocity_kernel,
    rope_step_kernel,
)
from ropewind.winding.tracker_layout import (
    EVENT_PUSH,
    EVENT_SLIDE_OFF,
    EVENT_UNWRAP,
    MAX_WRAPS,
    new_arena,
    tracker_views,
)

__all__ = [
    "RodLike",
    "SimpleRod",
    "Wrap",
    "RopeEvent",
    "RopeTracker",
    "rope_step_kernel",
    "leave_velocity_kernel",
    "new_arena",
    "tracker_views",
    "leave_point_view",
    "rod_coordinates",
    "RodResult",
    "RopeCheckResult",
    "check_rope",
    "render_mujoco",
    "DEFAULT_SNAG_ANGLE_DEG",
    "DEFAULT_TOLERANCE_DEG",
    "DEFAULT_UNWRAP_TOLERANCE_DEG",
    "DEFAULT_HOUSING_RADIUS_M",
    "DEFAULT_HOUSING_OFFSET_M",
    "DEFAULT_FRICTION",
    "MAX_WRAPS",
    "EVENT_PUSH",
    "EVENT_UNWRAP",
    "EVENT_SLIDE_OFF",
]

_NOT_OPTIONS = frozenset(
    {"t", "p_spool", "spool_axis", "anchor", "rods", "method", "physics_options"}
)


def check_rope(
    t,
    p_spool,
    spool_axis,
    anchor,
    rods: Sequence[RodLike],
    *,
    method: str = "geometric",
    rope_radius_m: float = 0.002,
    snag_angle_deg: float = DEFAULT_SNAG_ANGLE_DEG,
    spool_radius_m: float = 0.03,
    housing_radius_m: float = DEFAULT_HOUSING_RADIUS_M,
    housing_offset_m: float = DEFAULT_HOUSING_OFFSET_M,
    friction_coefficient: float = DEFAULT_FRICTION,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    unwrap_tolerance_deg: float = DEFAULT_UNWRAP_TOLERANCE_DEG,
    t_taut_s: float | None = None,
    **physics_options: Any,
) -> RopeCheckResult:
    """Check a spool trajectory: per rod wrap angle, contact, unwinding, slide-off, snags.

    Args:
        t: sample times [s], shape (K,), non-decreasing.
        p_spool: spool centre (TCP) [m], shape (K, 3), base frame.
        spool_axis: spool axis B (unit), shape (K, 3) or (3,).
        anchor: fixed rope end [m], shape (3,).
        rods: the rods (:class:`RodLike`).
        method: "geometric" (default, the taut-rope model) or "mujoco" (physics check,
            :func:`ropewind.winding.rope_mujoco.check_rope_mujoco`; ``physics_options`` go there).
        rope_radius_m: rope radius [m].
        snag_angle_deg: largest tolerated angle of the rope to the spool plane [deg].
        spool_radius_m: spool radius r_a [m].
        housing_radius_m: housing/arm cylinder radius behind the spool [m].
        housing_offset_m: housing face distance behind the spool plane [m].
        friction_coefficient: Coulomb friction rope/rod μ [-].
        tolerance_deg: pass-rule tolerance on the wrap angle [deg].
        unwrap_tolerance_deg: drop below the running maximum that counts as unwinding [deg].
        t_taut_s: snags are counted only from this time on [s] (before it the rope is slack,
            e.g. the spool motor is off); None: from the start.
        **physics_options: options of the MuJoCo check only (``tension_N``, ...).

    Returns:
        The :class:`RopeCheckResult`.

    Raises:
        InvalidInputError: an unknown method or option, a bad trajectory, rod or value.
    """
    # the keyword options of this signature (the parameters, in their order), for either method
    options = {k: v for k, v in locals().items() if k not in _NOT_OPTIONS}
    if method == "mujoco":
        # looked up in its module at call time (a test or a caller may replace it there)
        return rope_mujoco.check_rope_mujoco(
            t, p_spool, spool_axis, anchor, rods, **options, **physics_options
        )
    if method != "geometric":
        raise InvalidInputError(f"method must be 'geometric' or 'mujoco', got {method!r}")
    if physics_options:
        raise InvalidInputError(
            f"unknown options for the geometric check: {sorted(physics_options)}"
        )
    return check_rope_geometric(t, p_spool, spool_axis, anchor, rods, **options)
