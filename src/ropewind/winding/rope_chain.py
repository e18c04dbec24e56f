"""What a simulated rope's node chain says: wrap per rod, leave point, rope length, edge strain.

The MuJoCo check (:mod:`ropewind.winding.rope_mujoco`) records the rope as a chain of points
every output sample: the anchor, the rope nodes 1..N-1 and the feeder, where the nodes past
the last free one are stored at the feeder. :func:`chain_diagnostics` measures a batch of such
chains at once (vectorised over the samples: one call per batch instead of a dozen small NumPy
calls per sample, which were about half of the check's Python time):

* **wrap angle per rod**: the angle the rope's direction (segments projected on the plane
  normal to the rod axis) turns at the free nodes within ``margin_m`` of the rod surface. On a
  taut rope this is the angle between the tangent points where the rope meets and leaves the
  rod -- the geometric model's wrap angle; straight rope near the rod adds nothing, unlike
  counting the angle the nodes sweep about the axis.
* **leave point**: the last free node within the margin of a rod (else the anchor), and that
  rod; the rope length from the anchor to it along the nodes.
* **edge strain**: the largest relative deviation of a free edge from the spacing.

Stored nodes sit exactly at the feeder, so the edges between them have zero length: they turn
the rope by nothing, and they are masked out of the contact test, the length and the strain.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.winding.rods import RodLike, rod_coordinates

__all__ = ["ChainDiagnostics", "chain_diagnostics"]


@dataclass(frozen=True, eq=False)
class ChainDiagnostics:
    """The measurements of a batch of C chains (arrays, one row per chain).

    Attributes:
        wrap_deg: wrap angle per rod [deg], shape (C, n_rods).
        leave_index: index of the leave point in the chain (0: the anchor), shape (C,).
        leave_rod: rod index of the leave point (-1: the anchor), shape (C,).
        length_to_leave_m: rope from the anchor to the leave point along the nodes [m], (C,).
        strain_max: largest |edge length / spacing - 1| over the free edges [-], shape (C,).
    """

    wrap_deg: np.ndarray
    leave_index: np.ndarray
    leave_rod: np.ndarray
    length_to_leave_m: np.ndarray
    strain_max: np.ndarray


def chain_diagnostics(
    chains: np.ndarray,
    last_free: np.ndarray,
    rods: Sequence[RodLike],
    r_eff_m: np.ndarray,
    margin_m: float,
    spacing_m: float,
) -> ChainDiagnostics:
    """Measure C rope chains at once (see the module docstring).

    Args:
        chains: points [m], shape (C, M, 3): the anchor (index 0), nodes 1..M-2 and the feeder
            (index M-1); nodes past ``last_free`` are stored (at the feeder).
        last_free: index of the last free node of each chain, 1..M-2, shape (C,).
        rods: the rods, n_rods of them.
        r_eff_m: rod radius + rope radius per rod [m], shape (n_rods,): the rope centre line's
            distance from the axis in contact.
        margin_m: a node within this distance of a rod surface (and of its length) counts as
            on the rod [m].
        spacing_m: reference edge length [m].

    Returns:
        The :class:`ChainDiagnostics` of the C chains.

    Raises:
        InvalidInputError: a bad shape or a last free node out of range.
    """
    X = np.asarray(chains, dtype=float)
    last = np.asarray(last_free, dtype=np.int64).reshape(-1)
    if X.ndim != 3 or X.shape[2] != 3 or X.shape[1] < 3 or X.shape[0] != last.size:
        raise InvalidInputError(
            f"chains must have shape (C, M >= 3, 3) with C = len(last_free) = {last.size}, "
            f"got {X.shape}"
        )
    C, M, _ = X.shape
    if C and (last.min() < 1 or last.max() > M - 2):
        raise InvalidInputError(f"last_free must lie in 1..{M - 2}, got {last.min()}..{last.max()}")
    j = np.arange(M)
    # interior free points: nodes 1..last (they have a segment in and a segment out)
    interior = (j[None, :] >= 1) & (j[None, :] <= last[:, None])
    near = np.zeros((C, M, len(rods)), dtype=bool)
    flat = X.reshape(-1, 3)
    for i, rod in enumerate(rods):
        h, radial = rod_coordinates(flat, rod)
        on = (radial < r_eff_m[i] + margin_m) & (h > -margin_m) & (h < rod.length_m + margin_m)
        near[:, :, i] = on.reshape(C, M) & interior
    seg = np.diff(X, axis=1)  # (C, M-1, 3); segment e joins points e and e+1
    wrap = np.zeros((C, len(rods)))
    for i, rod in enumerate(rods):
        a = np.asarray(rod.axis, dtype=float)
        a = a / np.linalg.norm(a)
        c, p = np.nonzero(near[:, :, i])  # the points on the rod (interior: 1 <= p <= last)
        s_in, s_out = seg[c, p - 1], seg[c, p]
        s_in = s_in - (s_in @ a)[:, None] * a  # projected on the plane normal to the axis
        s_out = s_out - (s_out @ a)[:, None] * a
        turn = np.arctan2(np.cross(s_in, s_out) @ a, np.sum(s_in * s_out, axis=1))
        wrap[:, i] = np.abs(np.degrees(np.bincount(c, weights=turn, minlength=C)))
    on_any = near.any(axis=2)  # (C, M), interior only
    has = on_any.any(axis=1)
    leave = np.where(has, M - 1 - np.argmax(on_any[:, ::-1], axis=1), 0)
    rows = np.arange(C)
    leave_rod = np.where(has, np.argmax(near[rows, leave], axis=1), -1)
    seg_len = np.linalg.norm(seg, axis=2)  # (C, M-1); edge e joins points e and e+1
    e = j[None, :-1]
    length = np.sum(np.where(e < leave[:, None], seg_len, 0.0), axis=1)
    strain = np.max(np.where(e < last[:, None], np.abs(seg_len / spacing_m - 1.0), 0.0), axis=1)
    return ChainDiagnostics(wrap, leave, leave_rod, length, strain)
