"""Layout of the taut-rope tracker's compiled state: the one declaration of its arrays.

The tracker (:class:`ropewind.winding.tracker.RopeTracker`) keeps all its state in one float64
**arena**, so that a compiled caller (the controller's rope-plane law, the plant's rope) passes
one array; :func:`tracker_views` unpacks it into the seven arrays of the compiled step
(:func:`ropewind.winding.tracker_kernels.rope_step_kernel`)::

    arena = [n_rods, offset of G, W, IW, S, prm, EV, wrapdeg | G | W | IW | S | prm | EV | wrapdeg]

=========  ==========================  ==============================================
array      shape                       content (columns: the constants below)
=========  ==========================  ==============================================
G          (n_rods, G_N)               rod geometry (set up once), per-rod tracking state
W          (MAX_WRAPS, W_N)            the wrap stack, anchor side first
IW         (MAX_WRAPS,) int64          rod index of each wrap (stored bit for bit in float64)
S          (S_N,)                      scalars of the last step
prm        (P_N,)                      parameters (set up once)
EV         (MAX_EVENTS_PER_STEP, 4)    events of the last step: (t [s], kind, rod, value)
wrapdeg    (n_rods,)                   current wrap angle per rod [deg]
=========  ==========================  ==============================================

The constants are plain module-level integers: numba folds them into the compiled kernels
(an offset costs nothing at run time).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "MAX_WRAPS",
    "MAX_EVENTS_PER_STEP",
    "EVENT_PUSH",
    "EVENT_UNWRAP",
    "EVENT_SLIDE_OFF",
    "EVENT_NAMES",
    "ARENA_PARTS",
    "arena_layout",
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

# Rod table G (n_rods, G_N): geometry (set up once) then per-rod tracking state.
G_BASE, G_AXIS, G_E1, G_E2 = 0, 3, 6, 9  # (3,) each [m], [-]; (e1, e2, axis) right-handed
G_LEN, G_R = 12, 13  # length [m], effective radius rod + rope [m]
G_PREV_SIG, G_PREV_OK, G_BLOCKED = 14, 15, 16  # last signed distance of the free segment
G_FIRST_T, G_SLID = 17, 18  # first contact time [s] (nan), slid-off flag
G_N = 19
# Wrap stack W (MAX_WRAPS, W_N), the rod index of each wrap in IW.
W_SIGN, W_AE, W_AX, W_PHI, W_HE, W_HX = 0, 1, 2, 3, 4, 5  # sign, entry/exit angle [rad], phi
W_X, W_E = 6, 9  # exit / entry point (3,) [m]
W_LP, W_LX, W_T0 = 12, 13, 14  # rope length anchor->previous contact, anchor->exit; push time
W_PSI = 15  # slope dh/ds of the rope being laid at the exit (developed plane)
W_N = 16
# Scalars S: number of wraps, free and paid-out rope [m], snag flag, spool elevation [deg],
# arm flag, leave point (3,) [m], number of events of the step, error flag (too many wraps).
S_NW, S_FREE, S_PAID, S_SNAG, S_ELEV, S_ARM, S_LEAVE, S_NEV = 0, 1, 2, 3, 4, 5, 6, 9
S_ERR = 10
S_N = 11
# Parameters prm: anchor (3,) [m], rope and spool radius [m], sin of the snag angle, housing
# radius and offset [m], the depth of the wrap stack, friction coefficient mu [-].
P_ANCHOR, P_RROPE, P_RSPOOL, P_SNAG_SIN, P_HRAD, P_HOFF, P_MAXW = 0, 3, 4, 5, 6, 7, 8
P_MU = 9
P_N = 10

ARENA_HEAD = 8  # arena header: the number of rods, then the offsets of the seven arrays
ARENA_PARTS = ("G", "W", "IW", "S", "prm", "EV", "wrapdeg")
"""The arrays of an arena, in the order of :func:`tracker_views`."""


def arena_layout(n_rods: int) -> tuple[dict[str, tuple[int, int]], int]:
    """Offsets (start, stop) of each array of a tracker with n_rods rods in its arena, and the
    arena's size. IW (int64) is stored bit for bit in float64 slots."""
    sizes = (n_rods * G_N, MAX_WRAPS * W_N, MAX_WRAPS, S_N, P_N, MAX_EVENTS_PER_STEP * 4, n_rods)
    out, o = {}, ARENA_HEAD
    for name, size in zip(ARENA_PARTS, sizes, strict=True):
        out[name] = (o, o + size)
        o += size
    return out, o


def new_arena(n_rods: int) -> np.ndarray:
    """A zeroed tracker arena for n_rods rods (n_rods = 0: the arena of a switched-off rope
    model, for a compiled caller that needs an array of the right kind)."""
    offs, size = arena_layout(n_rods)
    a = np.zeros(size)
    a[0] = n_rods
    for i, name in enumerate(ARENA_PARTS):
        a[1 + i] = offs[name][0]
    return a


@njit(cache=True, nogil=True)
def tracker_views(a):  # pragma: no cover - compiled
    """The arrays (G, W, IW, S, prm, EV, wrapdeg) of
    :func:`~ropewind.winding.tracker_kernels.rope_step_kernel` as views of a tracker arena
    (:attr:`RopeTracker.arena <ropewind.winding.tracker.RopeTracker>`); called from Python it
    returns NumPy views of the same memory."""
    n = int(a[0])
    oG, oW, oI, oS = int(a[1]), int(a[2]), int(a[3]), int(a[4])
    oP, oE, oR = int(a[5]), int(a[6]), int(a[7])
    return (a[oG : oG + n * G_N].reshape((n, G_N)),
            a[oW : oW + MAX_WRAPS * W_N].reshape((MAX_WRAPS, W_N)),
            a[oI : oI + MAX_WRAPS].view(np.int64), a[oS : oS + S_N], a[oP : oP + P_N],
            a[oE : oE + MAX_EVENTS_PER_STEP * 4].reshape((MAX_EVENTS_PER_STEP, 4)),
            a[oR : oR + n])  # fmt: skip
