"""Results of a rope check and their assembly from per-sample outputs (both methods).

The geometric check (:mod:`ropewind.winding.rope_geometric`) and the MuJoCo check
(:mod:`ropewind.winding.rope_mujoco`) produce the same per-sample outputs (wrap angle per rod,
free and paid-out rope, leave point, spool elevation, snag flag, last contact);
:func:`assemble_result` turns them into a :class:`RopeCheckResult` with per-rod
:class:`RodResult` by the one pass rule (``docs/rope.md``). :func:`as_trajectory` validates
the trajectory both take.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.winding.rods import RodLike
from ropewind.winding.tracker import RopeEvent

__all__ = [
    "DEFAULT_TOLERANCE_DEG",
    "DEFAULT_UNWRAP_TOLERANCE_DEG",
    "RodResult",
    "RopeCheckResult",
    "as_trajectory",
    "assemble_result",
]

DEFAULT_TOLERANCE_DEG = 15.0
"""Pass rule: a rod is wound if its final wrap ≥ 360°·turns − this [deg]."""
DEFAULT_UNWRAP_TOLERANCE_DEG = 10.0
"""An unwrap event is a drop of a rod's wrap angle by more than this [deg] below its running
maximum (smaller drops are the exit tangent receding while the spool moves on)."""


def _ro(a) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RodResult:
    """What the rope check says about one rod.

    Attributes:
        name: rod name.
        wrap_deg: wrap angle over time [deg], shape (K,).
        final_wrap_deg: wrap angle at the end [deg].
        turns_required: required turns (the rod's ``turns``).
        first_contact_s: first time the rope touched the rod [s], or None.
        unwrap_events: (t [s], deg) of each unwinding (drop below the running maximum by more
            than the unwrap tolerance; deg = the largest drop of the episode).
        slid_off: the rope slid off the rod's free end at least once.
        wound: the pass rule: final ≥ 360°·turns − tolerance; once reached, the wrap never
            drops below it again (no unwinding afterwards); no snag while the rope's last
            contact was this rod.
        snag_s: time snagging while this rod was the last contact [s].
        slide_off_times_s: times of slide-off events [s].
    """

    name: str
    wrap_deg: np.ndarray
    final_wrap_deg: float
    turns_required: float
    first_contact_s: float | None
    unwrap_events: tuple[tuple[float, float], ...]
    slid_off: bool
    wound: bool
    snag_s: float = 0.0
    slide_off_times_s: tuple[float, ...] = ()


@dataclass(frozen=True, eq=False)
class RopeCheckResult:
    """The rope check of one trajectory (read-only arrays).

    Attributes:
        rods: per-rod results, in the order of the rods given.
        t: sample times [s], shape (K,).
        free_length_m: free rope from the last contact to the spool rim [m], (K,).
        paid_out_m: rope from the anchor to the spool rim [m], (K,).
        pull_direction: unit direction in which the rope pulls the spool, (K, 3).
        leave_point: where the rope leaves its last contact [m], (K, 3).
        spool_elevation_deg: signed angle of the rope to the spool plane [deg], (K,).
        snagging: snag flag per sample, (K,).
        snag_intervals: (t0, t1) [s] of the snag episodes.
        contact_order: rod names by first contact time (untouched rods left out).
        method: "geometric" or "mujoco".
        valid: False if the physics check failed its gates (then do not use the result).
        gates: gate name -> {"value", "limit", "passed"} (empty for the geometric check).
        events: the wrap-stack events (:class:`RopeEvent`).
        options: the options used.
        extras: method-specific data (MuJoCo: node frames for :func:`render_mujoco`, tension).
    """

    rods: tuple[RodResult, ...]
    t: np.ndarray
    free_length_m: np.ndarray
    paid_out_m: np.ndarray
    pull_direction: np.ndarray
    leave_point: np.ndarray
    spool_elevation_deg: np.ndarray
    snagging: np.ndarray
    snag_intervals: tuple[tuple[float, float], ...]
    contact_order: tuple[str, ...]
    method: str = "geometric"
    valid: bool = True
    gates: dict[str, Any] = field(default_factory=dict)
    events: tuple[RopeEvent, ...] = ()
    options: dict[str, Any] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)

    @property
    def all_wound(self) -> bool:
        """True if the result is valid and every rod passes."""
        return self.valid and all(r.wound for r in self.rods)

    def rod(self, name: str) -> RodResult:
        """The result of the rod called name."""
        for r in self.rods:
            if r.name == name:
                return r
        raise KeyError(f"no rod '{name}' (rods: {[r.name for r in self.rods]})")

    def to_summary(self) -> dict[str, Any]:
        """JSON-ready digest for summary.json."""
        out: dict[str, Any] = {
            "rods": [
                {
                    "name": r.name,
                    "wrap_deg": round(float(r.final_wrap_deg), 3),
                    "turns_required": float(r.turns_required),
                    "wound": bool(r.wound),
                }
                for r in self.rods
            ],
            "snag_intervals": [[round(a, 4), round(b, 4)] for a, b in self.snag_intervals],
        }
        if self.method != "geometric" or not self.valid:
            out["method"] = self.method
            out["valid"] = bool(self.valid)
        return out


def _runs(flag: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample index of each run of True in flag."""
    if flag.size == 0 or not flag.any():
        return []
    d = np.diff(np.concatenate(([0], flag.astype(np.int8), [0])))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1, strict=True))


def _intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """(t0, t1) of the runs of True in flag (t1 = time of the last True sample)."""
    return [(float(t[a]), float(t[b])) for a, b in _runs(flag)]


def _unwrap_events(t, w, tol_deg) -> list[tuple[float, float]]:
    """Episodes in which w drops more than tol_deg below its running maximum."""
    runmax = np.maximum.accumulate(w)
    deficit = runmax - w
    return [(float(t[a]), float(deficit[a : b + 1].max())) for a, b in _runs(deficit > tol_deg)]


def as_trajectory(t, p_spool, spool_axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trajectory of a rope check as contiguous float64 arrays: t (K,), p_spool (K, 3) and
    spool_axis (K, 3) (a (3,) axis is repeated); raises :class:`InvalidInputError` for a bad
    shape, a non-finite sample (naming it) or decreasing times."""
    t = np.ascontiguousarray(t, dtype=float).reshape(-1)
    K = t.size
    P = np.ascontiguousarray(p_spool, dtype=float)
    if P.shape != (K, 3):
        raise InvalidInputError(f"p_spool must have shape ({K}, 3) like t, got {P.shape}")
    B = np.asarray(spool_axis, dtype=float)
    if B.shape == (3,):
        B = np.broadcast_to(B, (K, 3))
    if B.shape != (K, 3):
        raise InvalidInputError(f"spool_axis must have shape (3,) or ({K}, 3), got {B.shape}")
    B = np.ascontiguousarray(B)
    bad = ~(np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(B), axis=1))
    if bad.any():
        k = int(np.argmax(bad))
        raise InvalidInputError(
            f"p_spool / spool_axis not finite at sample {k} (t = {t[k]:.3f} s); "
            "cut the trajectory to its finite part"
        )
    if K and np.any(np.diff(t) < 0.0):
        raise InvalidInputError("t must be non-decreasing")
    return t, P, B


def assemble_result(
    t, P, wrap, free, paid, leave, elev, snag, last, events: Sequence[RopeEvent],
    rods: Sequence[RodLike], names, tolerance_deg, unwrap_tolerance_deg, t_taut_s, options,
    method="geometric", valid=True, gates=None,
) -> RopeCheckResult:  # fmt: skip
    """Per-rod results and intervals from the per-sample outputs (shared by both methods).

    Args:
        t: sample times [s], (K,); P: spool centre [m], (K, 3).
        wrap: wrap angle per rod [deg], (K, n_rods); free, paid: free and paid-out rope [m],
            (K,); leave: leave point [m], (K, 3); elev: spool elevation [deg], (K,);
            snag: snag flag, (K,); last: index of the last contact's rod (−1: the anchor), (K,).
        events: the wrap-stack events; rods, names: the rods and their names.
        tolerance_deg, unwrap_tolerance_deg, t_taut_s: as :func:`ropewind.winding.rope.check_rope`.
        options: the options used (kept in the result); method, valid, gates: of the check.
    """
    d = leave - P
    nrm = np.linalg.norm(d, axis=1, keepdims=True)
    pull = np.divide(d, nrm, out=np.zeros_like(d), where=nrm > 1e-12)
    snag = snag.copy()
    if t_taut_s is not None:
        snag &= t >= t_taut_s
    dt = np.diff(t, append=t[-1]) if t.size else t
    first: dict[str, float] = {}
    for e in events:
        if e.kind == "push" and e.rod not in first:
            first[e.rod] = e.t
    results = []
    for i, rod in enumerate(rods):
        w = wrap[:, i]
        need = 360.0 * float(rod.turns)
        final = float(w[-1]) if w.size else 0.0
        unw = _unwrap_events(t, w, unwrap_tolerance_deg)
        ok = w >= need - tolerance_deg
        reached = np.nonzero(ok)[0]
        # Unwound afterwards: below the required wrap again after having reached it.
        unwound_after = bool(reached.size) and not bool(ok[reached[0] :].all())
        snag_s = float(np.sum(dt[snag & (last == i)]))
        slides = tuple(e.t for e in events if e.kind == "slide_off" and e.rod == names[i])
        wound = final >= need - tolerance_deg and not unwound_after and snag_s == 0.0
        results.append(
            RodResult(
                name=names[i], wrap_deg=_ro(w), final_wrap_deg=final,
                turns_required=float(rod.turns), first_contact_s=first.get(names[i]),
                unwrap_events=tuple(unw), slid_off=bool(slides), wound=bool(wound),
                snag_s=snag_s, slide_off_times_s=slides,
            )
        )  # fmt: skip
    order = tuple(sorted(first, key=lambda k: first[k]))
    return RopeCheckResult(
        rods=tuple(results), t=_ro(t), free_length_m=_ro(free), paid_out_m=_ro(paid),
        pull_direction=_ro(pull), leave_point=_ro(leave), spool_elevation_deg=_ro(elev),
        snagging=_ro(snag), snag_intervals=tuple(_intervals(t, snag)), contact_order=order,
        method=method, valid=valid, gates=dict(gates or {}), events=tuple(events),
        options=options,
    )  # fmt: skip
