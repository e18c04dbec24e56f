"""Layout of the taut-rope tracker's compiled state: the one declaration of its arrays.

The tracker (:class:`ropewind.winding.tracker.RopeTracker`) keeps all its state in one float64
**arena**, so that a compiled caller (the controller's rope-plane law, the plant's rope) passes
one array; :func:`tracker_views` unpacks it into the seven arrays of the compiled step
(:func:`ropewind.winding.tracker_kernels.rope_step_kernel`)::

    arena = [n_rods | G | W | IW | S | prm | EV | wrapdeg]     (ARENA)

=========  ==========================  ==============================================
array      shape                       content (columns: the constants below)
=========  ==========================  ==============================================
G          (n_rods, G_N)               a row per rod (ROD): geometry, tracking state
W          (MAX_WRAPS, W_N)            the wrap stack, anchor side first (a row: WRAP)
IW         (MAX_WRAPS,) int64          rod index of each wrap (stored bit for bit in float64)
S          (S_N,)                      scalars of the last step (SCALARS)
prm        (P_N,)                      parameters, set up once (PARAMS)
EV         (MAX_EVENTS_PER_STEP, 4)    events of the last step: (t [s], kind, rod, value)
wrapdeg    (n_rods,)                   current wrap angle per rod [deg]
=========  ==========================  ==============================================

Each is declared once as a :class:`~ropewind.layout.Layout`; the column offsets the kernels
index with (``G_BASE``, ``W_PHI``, ``S_LEAVE``, ``P_MU``, ...) and the sizes (``G_N``, ...)
follow from the declarations as plain module-level integers, which numba folds into the
compiled kernels (an offset costs nothing at run time).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ropewind.layout import Dim, Layout, field_view

__all__ = [
    "MAX_WRAPS",
    "MAX_EVENTS_PER_STEP",
    "EVENT_PUSH",
    "EVENT_UNWRAP",
    "EVENT_SLIDE_OFF",
    "EVENT_NAMES",
    "ROD",
    "WRAP",
    "SCALARS",
    "PARAMS",
    "ARENA",
    "ARENA_PARTS",
    "new_arena",
    "tracker_views",
]

MAX_WRAPS = 64
"""Depth of the wrap stack (a run pushing more raises
:class:`~ropewind.exceptions.RopewindError`)."""
MAX_EVENTS_PER_STEP = 16
"""Rows of the event buffer EV: events one step can record."""

EVENT_PUSH = 1
"""Event kind: a wrap was pushed (value: its winding sign)."""
EVENT_UNWRAP = 2
"""Event kind: the last wrap unwound below 0° and was popped (value: its angle [deg])."""
EVENT_SLIDE_OFF = 3
"""Event kind: the last wrap slid off its rod's free end (value: its angle [deg])."""
EVENT_NAMES = {EVENT_PUSH: "push", EVENT_UNWRAP: "unwrap", EVENT_SLIDE_OFF: "slide_off"}
"""Event kind -> the name in :class:`~ropewind.winding.tracker.RopeEvent`."""

ROD = Layout(
    "rope tracker rod",  # a row of the rod table G: geometry (set up once), then tracking state
    base=(3,),  # centre of the mounted end [m]
    axis=(3,),  # unit axis, base to free end; (e1, e2, axis) right-handed
    e1=(3,),
    e2=(3,),
    length=(1,),  # [m]
    radius=(1,),  # effective radius rod + rope [m]
    prev_sig=(1,),  # last signed distance of the free segment from the axis [m]
    prev_ok=(1,),  # 1.0: prev_sig holds a value
    blocked=(1,),  # 1.0: no new wrap until the rope is clear of the rod (after a slide-off)
    first_t=(1,),  # first contact time [s] (nan: none)
    slid=(1,),  # 1.0: the rope slid off the free end since reset
)
WRAP = Layout(
    "rope tracker wrap",  # a row of the wrap stack W
    sign=(1,),  # winding sign s = ±1
    entry_angle=(1,),  # tangent-point angles in the rod's (e1, e2) plane [rad]
    exit_angle=(1,),
    phi=(1,),  # wrap angle [rad]
    entry_h=(1,),  # heights of the tangent points along the axis [m]
    exit_h=(1,),
    exit_point=(3,),  # [m]
    entry_point=(3,),  # [m]
    length_prev=(1,),  # rope length anchor -> previous contact [m]
    length_exit=(1,),  # rope length anchor -> exit [m]
    t_start=(1,),  # push time [s]
    psi=(1,),  # slope dh/ds of the rope being laid at the exit (developed plane)
)
SCALARS = Layout(
    "rope tracker scalars",  # S
    n_wraps=(1,),
    free=(1,),  # free rope, last contact -> spool rim [m]
    paid=(1,),  # paid-out rope, anchor -> spool rim [m]
    snag=(1,),  # 1.0: snagging
    elevation=(1,),  # spool elevation [deg]
    arm=(1,),  # 1.0: the rope touches the housing / arm
    leave=(3,),  # leave point [m]
    n_events=(1,),  # events of the step
    error=(1,),  # 1.0: more than MAX_WRAPS wraps
)
PARAMS = Layout(
    "rope tracker parameters",  # prm
    anchor=(3,),  # [m]
    rope_radius=(1,),  # [m]
    spool_radius=(1,),  # [m]
    snag_sin=(1,),  # sine of the snag angle
    housing_radius=(1,),  # [m]
    housing_offset=(1,),  # [m]
    max_wraps=(1,),
    mu=(1,),  # friction coefficient [-]
)

# The column offsets as module-level ints (numba folds them into the kernels).
G_BASE, G_AXIS, G_E1, G_E2 = (
    ROD.offset("base"),
    ROD.offset("axis"),
    ROD.offset("e1"),
    ROD.offset("e2"),
)
G_LEN, G_R = ROD.offset("length"), ROD.offset("radius")
G_PREV_SIG, G_PREV_OK = ROD.offset("prev_sig"), ROD.offset("prev_ok")
G_BLOCKED, G_FIRST_T, G_SLID = ROD.offset("blocked"), ROD.offset("first_t"), ROD.offset("slid")
G_N = ROD.size()
W_SIGN, W_PHI, W_PSI = WRAP.offset("sign"), WRAP.offset("phi"), WRAP.offset("psi")
W_AE, W_AX = WRAP.offset("entry_angle"), WRAP.offset("exit_angle")
W_HE, W_HX = WRAP.offset("entry_h"), WRAP.offset("exit_h")
W_E, W_X = WRAP.offset("entry_point"), WRAP.offset("exit_point")
W_LP, W_LX, W_T0 = WRAP.offset("length_prev"), WRAP.offset("length_exit"), WRAP.offset("t_start")
W_N = WRAP.size()
S_NW, S_FREE, S_PAID = SCALARS.offset("n_wraps"), SCALARS.offset("free"), SCALARS.offset("paid")
S_SNAG, S_ARM, S_ELEV = SCALARS.offset("snag"), SCALARS.offset("arm"), SCALARS.offset("elevation")
S_LEAVE, S_NEV, S_ERR = SCALARS.offset("leave"), SCALARS.offset("n_events"), SCALARS.offset("error")
S_N = SCALARS.size()
P_ANCHOR, P_MU = PARAMS.offset("anchor"), PARAMS.offset("mu")
P_RROPE, P_RSPOOL = PARAMS.offset("rope_radius"), PARAMS.offset("spool_radius")
P_SNAG_SIN, P_MAXW = PARAMS.offset("snag_sin"), PARAMS.offset("max_wraps")
P_HRAD, P_HOFF = PARAMS.offset("housing_radius"), PARAMS.offset("housing_offset")
P_N = PARAMS.size()

_n_rods = Dim("n_rods")
ARENA = Layout(
    "rope tracker arena",
    dims=(_n_rods,),
    n_rods=(1,),
    G=(_n_rods, G_N),
    W=(MAX_WRAPS, W_N),
    IW=(MAX_WRAPS,),  # int64, stored bit for bit in float64 slots
    S=(S_N,),
    prm=(P_N,),
    EV=(MAX_EVENTS_PER_STEP, 4),
    wrapdeg=(_n_rods,),
)
"""The arena: the number of rods, then the seven arrays of :func:`tracker_views`."""
ARENA_PARTS = ARENA.fields[1:]
"""The arrays of an arena, in the order of :func:`tracker_views`."""
_A = ARENA.spec


def new_arena(n_rods: int) -> np.ndarray:
    """A zeroed tracker arena for n_rods rods (n_rods = 0: the arena of a switched-off rope
    model, for a compiled caller that needs an array of the right kind)."""
    a = ARENA.zeros(n_rods=n_rods)
    a[0] = n_rods
    return a


@njit(cache=True, nogil=True)
def tracker_views(a):  # pragma: no cover - compiled
    """The arrays (G, W, IW, S, prm, EV, wrapdeg) of
    :func:`~ropewind.winding.tracker_kernels.rope_step_kernel` as views of a tracker arena
    (:attr:`RopeTracker.arena <ropewind.winding.tracker.RopeTracker>`); called from Python it
    returns NumPy views of the same memory."""
    n = (int(a[0]),)
    return (field_view(a, _A.G, n), field_view(a, _A.W, n),
            field_view(a, _A.IW, n).view(np.int64), field_view(a, _A.S, n),
            field_view(a, _A.prm, n), field_view(a, _A.EV, n),
            field_view(a, _A.wrapdeg, n))  # fmt: skip
