"""The taut-rope wrap tracker: the rope from the anchor around the rods to the spool, stepped
sample by sample (the model: :mod:`ropewind.winding.rope` and ``docs/rope.md``).

:class:`RopeTracker` sets up the compiled state (:mod:`ropewind.winding.tracker_layout`) from
the rods and the rope, steps it with
:func:`~ropewind.winding.tracker_kernels.rope_step_kernel` (the 1 kHz hot path: allocation-free
without events) and reads it out; :class:`Wrap` and :class:`RopeEvent` are its snapshots.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from ropewind.exceptions import InvalidInputError, RopewindError
from ropewind.winding import tracker_layout as layout
from ropewind.winding.rods import RodLike
from ropewind.winding.tracker_kernels import rope_step_kernel

__all__ = [
    "DEFAULT_SNAG_ANGLE_DEG",
    "DEFAULT_HOUSING_RADIUS_M",
    "DEFAULT_HOUSING_OFFSET_M",
    "DEFAULT_FRICTION",
    "Wrap",
    "RopeEvent",
    "RopeTracker",
    "ROPE_OPTION_DEFAULTS",
]

DEFAULT_SNAG_ANGLE_DEG = 20.0
"""Largest angle [deg] between the leaving rope and the spool plane (normal to B) that the spool
flanges tolerate. Not in the thesis (which assumes 0°, §4.3); a rope that leaves a flanged spool
much steeper rides over the flange edge."""
DEFAULT_HOUSING_RADIUS_M = 0.045
"""Radius of the motor housing behind the spool [m] (EC 90 flat: Ø90 mm, thesis Fig. 4.3)."""
DEFAULT_HOUSING_OFFSET_M = 0.015
"""Distance from the spool plane to the housing face along −B [m] (half the spool width)."""
DEFAULT_FRICTION = 0.3
"""Coulomb friction coefficient rope on rod [-] (braided polyester on steel/aluminium 0.2-0.4;
not in the thesis). 0: frictionless, each wrap slides to the geodesic position."""


class Wrap(NamedTuple):
    """One entry of the wrap stack (a read-only snapshot).

    Attributes:
        rod: rod name; rod_index: its index in the tracker's rods.
        sign: winding sign, +1 counter-clockwise about the rod axis (anchor -> spool), −1 clockwise.
        angle_deg: wrap angle φ [deg], ≥ 0.
        entry_angle_rad, exit_angle_rad: tangent-point angles in the rod's (e1, e2) plane [rad].
        entry_point, exit_point: rope centre at the entry / exit tangent point [m], (3,).
        entry_h_m, exit_h_m: their height along the rod axis from the base [m].
        t_start: time the wrap was pushed [s].
    """

    rod: str
    rod_index: int
    sign: int
    angle_deg: float
    entry_angle_rad: float
    exit_angle_rad: float
    entry_point: np.ndarray
    exit_point: np.ndarray
    entry_h_m: float
    exit_h_m: float
    t_start: float


class RopeEvent(NamedTuple):
    """A change of the wrap stack: kind "push" (value: sign), "unwrap" or "slide_off"
    (value: the wrap angle [deg] that was removed)."""

    t: float
    kind: str
    rod: str
    value: float

    @classmethod
    def from_row(cls, row: np.ndarray, rod_names: Sequence[str]) -> RopeEvent:
        """The event of a row (t [s], kind, rod index, value) of the compiled event buffer."""
        return cls(
            float(row[0]), layout.EVENT_NAMES[int(row[1])], rod_names[int(row[2])], float(row[3])
        )


def _rod_table(rods: Sequence[RodLike], rope_radius_m: float) -> tuple[np.ndarray, list[str]]:
    """The rod geometry of the table G (rows in the order of rods) and the rod names; raises
    :class:`InvalidInputError` naming the rod for a missing attribute or a bad value."""
    if len(rods) == 0:
        raise InvalidInputError("rope check: at least one rod is needed, got none")
    G = np.zeros((len(rods), layout.G_N))
    names = []
    for i, rod in enumerate(rods):
        for attr in ("name", "base", "axis", "length_m", "radius_m", "turns"):
            if not hasattr(rod, attr):
                raise InvalidInputError(
                    f"rope check: rod {i} has no attribute '{attr}' (RodLike needs name, base, "
                    "axis, length_m, radius_m, turns)"
                )
        base = np.asarray(rod.base, dtype=float)
        axis = np.asarray(rod.axis, dtype=float)
        if base.shape != (3,) or axis.shape != (3,) or not np.all(np.isfinite(base)):
            raise InvalidInputError(f"rod '{rod.name}': base and axis must be finite 3-vectors")
        n = float(np.linalg.norm(axis))
        if not n > 0.0 or not math.isfinite(n):
            raise InvalidInputError(f"rod '{rod.name}': axis must be non-zero, got {axis}")
        if not (rod.length_m > 0.0 and rod.radius_m > 0.0 and rod.turns >= 0.0):
            raise InvalidInputError(
                f"rod '{rod.name}': need length_m > 0, radius_m > 0, turns >= 0; got "
                f"{rod.length_m}, {rod.radius_m}, {rod.turns}"
            )
        a = axis / n
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(a, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        row = layout.ROD.views(G[i])
        row.base[:] = base
        row.axis[:] = a
        row.e1[:] = e1
        row.e2[:] = e2
        row.length[0] = float(rod.length_m)
        row.radius[0] = float(rod.radius_m) + rope_radius_m
        names.append(str(rod.name))
    if len(set(names)) != len(names):
        raise InvalidInputError(f"rope check: rod names must be unique, got {names}")
    return G, names


def _scalar(offset: int, kind: type, doc: str) -> property:
    """A read-only property: the scalar state ``S[offset]`` of the tracker as ``kind``."""
    return property(lambda self: kind(self._S[offset]), doc=doc)


class RopeTracker:
    """The taut-rope wrap tracker (hot path of the closed loop, one ``step`` per sample).

    Args:
        anchor: fixed rope end [m], shape (3,), base frame.
        rods: the rods (:class:`RodLike`), any orientation.
        rope_radius_m: rope radius [m], ≥ 0 (rods act with radius + rope radius).
        snag_angle_deg: largest angle between the leaving rope and the spool plane [deg].
        spool_radius_m: spool radius r_a [m] (the rope meets the rim tangentially).
        housing_radius_m: radius of the housing/arm cylinder behind the spool [m].
        housing_offset_m: distance of the housing face behind the spool plane along −B [m].
        friction_coefficient: Coulomb friction rope/rod μ [-] (axial hold of a wrap: μ·T·φ).

    After :meth:`step`: ``wraps`` (tuple of :class:`Wrap`, anchor side first), ``wrap_deg``
    (per-rod current wrap [deg], shape (n_rods,), updated in place), ``free_length_m``,
    ``paid_out_m``, ``snagging``, ``touching_arm``, ``spool_elevation_deg``, ``leave_point``
    and ``events`` (list of :class:`RopeEvent` since :meth:`reset`).
    """

    def __init__(
        self,
        anchor,
        rods: Sequence[RodLike],
        rope_radius_m: float = 0.002,
        snag_angle_deg: float = DEFAULT_SNAG_ANGLE_DEG,
        spool_radius_m: float = 0.03,
        housing_radius_m: float = DEFAULT_HOUSING_RADIUS_M,
        housing_offset_m: float = DEFAULT_HOUSING_OFFSET_M,
        friction_coefficient: float = DEFAULT_FRICTION,
    ) -> None:
        anchor = np.asarray(anchor, dtype=float)
        if not friction_coefficient >= 0.0:
            raise InvalidInputError(
                f"friction_coefficient must be >= 0, got {friction_coefficient}"
            )
        if anchor.shape != (3,) or not np.all(np.isfinite(anchor)):
            raise InvalidInputError(f"rope anchor must be a finite 3-vector, got {anchor!r}")
        if not (rope_radius_m >= 0.0 and spool_radius_m >= 0.0):
            raise InvalidInputError("rope_radius_m and spool_radius_m must be >= 0")
        if not 0.0 < snag_angle_deg <= 90.0:
            raise InvalidInputError(f"snag_angle_deg must be in (0, 90], got {snag_angle_deg}")
        self.rods = tuple(rods)
        self._G0, self.rod_names = _rod_table(self.rods, float(rope_radius_m))
        self.anchor = anchor.copy()
        self.anchor.flags.writeable = False
        self.rope_radius_m = float(rope_radius_m)
        self.snag_angle_deg = float(snag_angle_deg)
        self.spool_radius_m = float(spool_radius_m)
        n = len(self.rods)
        # All state in one float64 arena (layout: tracker_layout), the arrays below are views
        # of it, so that a compiled caller passes one array (tracker_views unpacks it).
        self.arena = layout.new_arena(n)
        views = layout.tracker_views(self.arena)
        self._G, self._W, self._IW, self._S, self._prm, self._EV, self.wrap_deg = views
        prm = layout.PARAMS.views(self._prm)
        prm.anchor[:] = anchor
        prm.rope_radius[0] = rope_radius_m
        prm.spool_radius[0] = spool_radius_m
        prm.snag_sin[0] = math.sin(math.radians(snag_angle_deg))
        prm.housing_radius[0] = housing_radius_m
        prm.housing_offset[0] = housing_offset_m
        prm.max_wraps[0] = layout.MAX_WRAPS
        prm.mu[0] = friction_coefficient
        self.leave_point = self._S[layout.S_LEAVE : layout.S_LEAVE + 3]
        # The arrays of the compiled step rope_step_kernel after (t, p, b), the same objects
        # for the tracker's lifetime (reset() works in place), for step() and for a caller
        # that steps the tracker from its own compiled code; that caller must then call
        # record() with the kernel's return value when it is not 0.
        self.kernel_state = (self._G, self._W, self._IW, self._S, self._prm, self._EV,
                             self.wrap_deg)  # fmt: skip
        self.events: list[RopeEvent] = []
        self.reset()

    def reset(self) -> None:
        """Start again: no wraps, the rope straight from the anchor."""
        self._G[:] = self._G0
        self._G[:, layout.G_FIRST_T] = np.nan
        self._W[:] = 0.0
        self._IW[:] = 0
        self._S[:] = 0.0
        self._S[layout.S_LEAVE : layout.S_LEAVE + 3] = self.anchor
        self.wrap_deg[:] = 0.0
        self.events = []

    def step(self, t: float, p_spool: np.ndarray, spool_axis: np.ndarray) -> np.ndarray:
        """Advance to time t with the spool at p_spool.

        Args:
            t: time [s] (only recorded with events).
            p_spool: spool centre (TCP) [m], float64 array (3,), base frame.
            spool_axis: spool axis B (unit), float64 array (3,).

        Returns:
            The point where the rope leaves its last contact (the anchor or the exit point of
            the last wrap) [m], shape (3,): a view of the tracker's state, overwritten by the
            next step (copy it to keep it).

        Raises:
            RopewindError: more than ``MAX_WRAPS`` wraps (a degenerate trajectory).
        """
        ne = rope_step_kernel(t, p_spool, spool_axis, *self.kernel_state)
        if ne:
            self.record(ne)
        return self.leave_point

    def record(self, ne: int) -> None:
        """Keep the ``ne`` events of the last compiled step (and raise for too many wraps)."""
        for e in range(ne):
            self.events.append(RopeEvent.from_row(self._EV[e], self.rod_names))
        if self._S[layout.S_ERR]:
            t = self._EV[ne - 1, 0]
            raise RopewindError(f"rope check: more than {layout.MAX_WRAPS} wraps at t = {t:.3f} s")

    # ------------------------------------------------------------------ read-outs
    free_length_m = _scalar(
        layout.S_FREE,
        float,
        "Free rope from the last contact to the spool rim (tangent length) [m].",
    )
    paid_out_m = _scalar(layout.S_PAID, float, "Rope length from the anchor to the spool rim [m].")
    snagging = _scalar(
        layout.S_SNAG,
        bool,
        "True if the rope leaves the spool too steeply or touches the housing/arm.",
    )
    touching_arm = _scalar(
        layout.S_ARM,
        bool,
        "True if the free rope touches the housing/arm cylinder behind the spool.",
    )
    spool_elevation_deg = _scalar(
        layout.S_ELEV,
        float,
        "Signed angle of the leaving rope to the spool plane [deg] (+: towards +B).",
    )
    n_wraps = _scalar(layout.S_NW, int, "Depth of the wrap stack.")

    @property
    def wraps(self) -> tuple[Wrap, ...]:
        """The wrap stack, anchor side first (snapshots; allocates)."""
        out = []
        for j in range(int(self._S[layout.S_NW])):
            w = self._W[j]
            i = int(self._IW[j])
            L = layout
            out.append(
                Wrap(
                    self.rod_names[i], i, int(w[L.W_SIGN]), math.degrees(w[L.W_PHI]),
                    float(w[L.W_AE]), float(w[L.W_AX]), w[L.W_E : L.W_E + 3].copy(),
                    w[L.W_X : L.W_X + 3].copy(), float(w[L.W_HE]), float(w[L.W_HX]),
                    float(w[L.W_T0]),
                )
            )  # fmt: skip
        return tuple(out)

    @property
    def first_contact_s(self) -> np.ndarray:
        """First contact time of each rod [s], nan if never touched, shape (n_rods,)."""
        return self._G[:, layout.G_FIRST_T].copy()

    @property
    def slid_off(self) -> np.ndarray:
        """Whether the rope has slid off each rod's free end since reset, shape (n_rods,)."""
        return self._G[:, layout.G_SLID] > 0.5


ROPE_OPTION_DEFAULTS = MappingProxyType(
    {
        name: p.default
        for name, p in inspect.signature(RopeTracker.__init__).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
)
"""The rope's options (the keyword arguments of :class:`RopeTracker`: ``rope_radius_m``,
``snag_angle_deg``, ``spool_radius_m``, ``housing_radius_m``, ``housing_offset_m``,
``friction_coefficient``) with their defaults, read-only: declared once, in the signature."""
