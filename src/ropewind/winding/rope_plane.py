"""Rope-plane spool orientation: the spool axis normal to the rope that leaves the spool.

The thesis derives B_d from the path alone (§4.5) and assumes "the stretched rope is orthogonal
to the spool axis" (§4.3). Nothing in its law keeps that true: the rope leaves the spool towards
its last contact (the anchor, or the exit tangent of the last wrap), and on the default path it
leaves 40-74° out of the spool plane, rides over the flange and does not wind. This module
supplies the missing constraint (derivation in ``docs/frames.md``, "Rope-plane orientation"):

1. **Prior** B_t: the frame's spool vector B (FS binormal or PT e⋔) modified as in §4.5.3,
   with Eq. (4.13)-(4.18) restated about the axis of a rod instead of the base z axis, so that
   a horizontal or tilted rod is treated like the thesis' vertical one. For rod i with unit
   axis a (base to free end): a replaces z (4.14'), r_i is the robot's radial direction (4.13)
   made normal to a, κ_i = a × r_i (4.15'); projection onto the r_i-a plane (4.16'), the range
   between −a and r_i (a positive a-component reversed, 4.17'), and the reflection of a
   negative r_i-component (4.18'). For an upright rod this is the thesis' step. The thesis
   normalises the projection B_p (4.16b), which is undefined for B along κ_i (its fallback -z,
   here −a) and jumps near it - and between two rods the frame's B is often near κ_i; r_i
   vanishes for a rod pointing at the robot. So the fallback is blended in:
   ``m_i = normalise(ρ (|B·r_i| r_i − |B·a| a) − (1 − ρ ‖B_p‖) a)``, ρ the length of the robot's
   radial direction normal to a: continuous in B and p, and −a for a rod pointing at the robot
   (the thesis' "spool antiparallel to the rod", §4.5). A B more than ``FOLD_DEG`` (20°) off
   the axis is first folded back towards it (tilt β → FOLD + s(β − FOLD), s = −FOLD/(90° −
   FOLD), blended C¹ over FOLD ± 5°, −a for B normal to the axis): it is the frame's
   history, not this rod's winding (the PT vector after a loop about another axis, the FS
   binormal after a straight piece), and taken as it was it swung the prior with the loop
   angle (``docs/frames.md``). Where the path
   hardly curves (curvature κ < κ₀) the frame's B has no meaning (no osculating plane; the
   thesis keeps the previous frame there) and counts by κ/κ₀ only:
   ``m_i ← normalise((κ/κ₀) m_i − (1 − κ/κ₀) a)``.
   The rods are blended by their distance d_i from the path point,
   ``w_i = exp(−(d_i − min d)/ℓ)``, ``B_t = normalise(Σ w_i m_i)``: B_t turns towards the
   next rod as the path approaches it (before the rope touches it; the thesis names a late turn
   as the PT frame's weakness, §4.9), and is continuous along the path (no switch).
   Last, the inclination of Eq. (4.17) (corrected as in :mod:`ropewind.winding.spool`) about
   the base z axis: B_t at least α below the horizontal - the thesis' margin from the wrist
   singularity, which is about the arm (its forearm reaches out near the horizontal radial
   line), not about a rod.
2. **Rope plane**: with u the unit vector from the spool centre p to the rope's leave point P
   (from the taut-rope tracker run on the controller's side, :class:`ropewind.winding.tracker.
   RopeTracker`, fed with the spool on the path, σ(ϑ*) - no truth from a plant, and no sensor
   noise: the TCP is within the path distance d of it), B_d is the unit vector
   normal to u closest to B_t: ``B_d = normalise(B_t − (B_t·u) u)``. The inclination is kept
   as far as the rope allows: where the rope runs straight down to a horizontal rod the spool
   plane must be vertical, whatever α asks. B_t along u (the spool would face the rope, not
   seen on a winding path): the last B_d is kept, projected.

At contact events (first contact with a rod, a wrap released) the leave point is continuous
(the rope touches the rod on the straight segment, and unwinds to a straight segment), so B_d
is continuous there; only a slide off a rod's free end (a failure) moves P at once.

Rate: ``Ḃ_d`` for the angular-velocity feed-forward ω_d = B_d × Ḃ_d is derived from the map
above: ``u̇ = (I − uuᵀ)(Ṗ − ṗ)/‖P − p‖`` with ṗ = σ′(ϑ*) ϑ̇* and Ṗ from
:func:`~ropewind.winding.tracker_kernels.leave_velocity_kernel`; the prior's rate Ḃ_t is the
backward difference of B_t over one step (the FS frame is itself a discrete-time filter,
Eq. 4.9-4.11; B_t has no jumps). Tested against finite differences of B_d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.layout import Dim, Layout
from ropewind.winding.rods import RodLike
from ropewind.winding.tracker import RopeTracker
from ropewind.winding.tracker_kernels import (
    leave_point_view,
    leave_velocity_kernel,
    rope_step_kernel,
)
from ropewind.winding.tracker_layout import new_arena, tracker_views

__all__ = [
    "DEFAULT_BLEND_LENGTH_M",
    "DEFAULT_MAX_RATE_RAD_S",
    "DEFAULT_STRAIGHT_CURVATURE_1_M",
    "RopePlane",
    "ROPE_PLANE_HEAD",
    "ROPE_PLANE_ROD",
    "ROPE_PLANE_STATE",
    "rope_plane_layout",
    "prior_kernel",
    "rope_plane_kernel",
    "rope_plane_step_kernel",
    "disabled_rope_plane_state",
    "rope_plane_on",
    "rope_plane_outputs",
]

DEFAULT_STRAIGHT_CURVATURE_1_M = 5.0
"""κ₀ [1/m]: on a path curving less than this the frame's B counts only by κ/κ₀, the rest is
−a (a straight path has no osculating plane; the loops about a rod curve 10-15 1/m)."""
DEFAULT_MAX_RATE_RAD_S = 3.0
"""Rate bound of B_d [rad/s]: above what it needs on a winding path (the default path: 1.4 rad/s
at most), within what the wrist joints can follow (LWR: 2-3.6 rad/s; LBR iiwa 14: 2.3-2.4
rad/s); it acts only where the rope's leave point moves at once."""
DEFAULT_BLEND_LENGTH_M = 0.05
"""ℓ of the rod blend [m]: a rod 3ℓ farther from the path point than the nearest weighs 5 %."""

_TINY = 1e-9
FOLD_DEG = 20.0
"""A frame vector farther than this from a rod's axis is folded back (``prior_kernel``): its
tilt β becomes f(β) = FOLD + s (β − FOLD), s = −FOLD/(90° − FOLD), so B normal to the axis
gives −a, with a quadratic blend over FOLD ± 5° that keeps f C¹ (no jump of Ḃ_d) [deg]. A fold
back about 45° still let the PT prior swing by up to 45° with the loop angle on a five-rod arc
(B_d at 3 rad/s, the closed loop's self-motion drifted into joint 2's limit); at 20° every
layout of ``benchmarks/planner_matrix.py`` passes with both frames, and the default run's
figures move little (docs/frames.md)."""
_FOLD_RAD = math.radians(FOLD_DEG)
_FOLD_W = math.radians(5.0)  # half-width of the blend about FOLD_DEG
_FOLD_TAN = math.tan(_FOLD_RAD - _FOLD_W)
_FOLD_S = -_FOLD_RAD / (0.5 * math.pi - _FOLD_RAD)  # slope of the fold: f(90°) = 0


ROPE_PLANE_HEAD = Layout(
    "rope plane head",
    on=(1,),  # 1.0: rope-plane law on (0.0: the thesis' law, rp unused)
    tan_alpha=(1,),  # tan(alpha), alpha = inclination (Eq. 4.17)
    blend_length=(1,),  # ell of the rod blend [m]
    n_rods=(1,),
    inv_dt=(1,),  # 1/dt [1/s] (backward difference of the prior)
    prior=(3,),  # prior B_t of the step
    prior_prev=(3,),  # prior of the previous step
    prior_ok=(1,),  # 1.0 once prior_prev holds a value
    spool_axis_desired=(3,),  # B_d of the step
    spool_axis_desired_rate=(3,),  # its time derivative [1/s]
    leaving_direction=(3,),  # unit leaving direction u, spool centre -> leave point
    nearest=(1,),  # index of the rod nearest to the path point
    degenerate=(1,),  # 1.0 if the prior pointed along the rope (last B_d kept)
    pdot=(3,),  # scratch, TCP velocity [m/s]
    ldot=(3,),  # scratch, leave point velocity [m/s]
    kappa0=(1,),  # curvature [1/m] from which on the frame's B counts fully
    max_turn=(1,),  # largest turn of B_d per step [rad] (its rate bound times dt)
    spool_axis_desired_ok=(1,),  # 1.0 once B_d holds a B_d of this run (the bound applies)
)
"""The head of the rope-plane state ``rp``: parameters, outputs and scratch of a step."""
ROPE_PLANE_ROD = Layout(
    "rope plane rod",
    axis=(3,),  # unit axis, base to free end
    base=(3,),  # [m]
    length=(1,),  # [m]
    distance=(1,),  # scratch: distance of the path point from the rod [m]
)
"""A rod's entries of the rope-plane state."""
_n_rods = Dim("n_rods")
ROPE_PLANE_STATE = Layout(
    "rope plane state",
    dims=(_n_rods,),
    head=(ROPE_PLANE_HEAD.size(),),
    rods=(_n_rods, ROPE_PLANE_ROD.size()),
)
"""The rope-plane state ``rp`` (float64): the head, then a :data:`ROPE_PLANE_ROD` per rod."""

# The offsets as module-level ints (numba folds them into the kernels).
_H = ROPE_PLANE_HEAD.offset
_RP_ON, _RP_TAN_A, _RP_ELL = _H("on"), _H("tan_alpha"), _H("blend_length")
_RP_N_RODS, _RP_INV_DT = _H("n_rods"), _H("inv_dt")
_RP_BT, _RP_BT_PREV, _RP_BT_OK = _H("prior"), _H("prior_prev"), _H("prior_ok")
_RP_BD, _RP_BD_DOT, _RP_BD_OK = (
    _H("spool_axis_desired"), _H("spool_axis_desired_rate"), _H("spool_axis_desired_ok")
)  # fmt: skip
_RP_U, _RP_NEAREST, _RP_DEGENERATE = _H("leaving_direction"), _H("nearest"), _H("degenerate")
_RP_PDOT, _RP_LDOT = _H("pdot"), _H("ldot")
_RP_KAPPA0, _RP_MAXA = _H("kappa0"), _H("max_turn")
_RP_HEAD = ROPE_PLANE_HEAD.size()
_RP_ROD_AXIS, _RP_ROD_BASE = ROPE_PLANE_ROD.offset("axis"), ROPE_PLANE_ROD.offset("base")
_RP_ROD_LEN, _RP_ROD_D = ROPE_PLANE_ROD.offset("length"), ROPE_PLANE_ROD.offset("distance")
_RP_ROD_N = ROPE_PLANE_ROD.size()


def rope_plane_layout(n_rods: int) -> dict[str, slice]:
    """Named slices of the state array of :class:`RopePlane` for ``n_rods`` rods."""
    head = ROPE_PLANE_HEAD.slices()
    names = ("prior", "spool_axis_desired", "spool_axis_desired_rate", "leaving_direction")
    out = {k: head[k] for k in names}
    out["rods"] = ROPE_PLANE_STATE.slices(n_rods=n_rods)["rods"]
    return out


# ---------------------------------------------------------------------------------------------
# kernels
# ---------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _rod_distance(rp, i, px, py, pz):  # pragma: no cover - compiled
    """(distance of p from the axis segment of rod i, radial vector q_r from the axis)."""
    o = _RP_HEAD + _RP_ROD_N * i
    a, b = o + _RP_ROD_AXIS, o + _RP_ROD_BASE
    ax, ay, az = rp[a], rp[a + 1], rp[a + 2]
    qx, qy, qz = px - rp[b], py - rp[b + 1], pz - rp[b + 2]
    h = qx * ax + qy * ay + qz * az
    rx, ry, rz = qx - h * ax, qy - h * ay, qz - h * az
    hc = min(max(h, 0.0), rp[o + _RP_ROD_LEN])
    dx, dy, dz = qx - hc * ax, qy - hc * ay, qz - hc * az
    return math.sqrt(dx * dx + dy * dy + dz * dz), rx, ry, rz


@njit(cache=True, nogil=True)
def prior_kernel(rp, bx, by, bz, px, py, pz, kappa):  # pragma: no cover - compiled
    """Prior B_t from the frame's unit spool vector B at the path point p where the path's
    curvature is kappa [1/m] (module docstring, step 1: Eq. 4.13-4.18 restated about each rod's
    axis, blended by distance); into rp[BT]."""
    conf = min(kappa / rp[_RP_KAPPA0], 1.0)
    n = int(rp[_RP_N_RODS])
    dmin = 1e300
    for i in range(n):
        d, _, _, _ = _rod_distance(rp, i, px, py, pz)
        rp[_RP_HEAD + _RP_ROD_N * i + _RP_ROD_D] = d
        if d < dmin:
            dmin = d
            rp[_RP_NEAREST] = i
    ell = rp[_RP_ELL]
    # the robot's radial direction (4.13), horizontal
    hxy = math.sqrt(px * px + py * py)
    gx, gy = (px / hxy, py / hxy) if hxy > _TINY else (0.0, 0.0)
    sx = sy = sz = 0.0
    for i in range(n):
        o = _RP_HEAD + _RP_ROD_N * i
        a = o + _RP_ROD_AXIS
        ax, ay, az = rp[a], rp[a + 1], rp[a + 2]
        x = (rp[o + _RP_ROD_D] - dmin) / ell
        if x > 40.0:  # weight below 1e-17: nothing to add
            continue
        w = math.exp(-x)
        # (4.13') r_i: the robot's radial direction made normal to the rod axis a (which takes
        # the place of z, 4.14'); kappa_i = a x r_i (4.15'). For an upright rod this is the
        # thesis' r; for a rod pointing at the robot r_i vanishes (rho -> 0).
        ga = gx * ax + gy * ay
        rx, ry, rz = gx - ga * ax, gy - ga * ay, -ga * az
        rho = math.sqrt(rx * rx + ry * ry + rz * rz)
        if rho > _TINY:
            rx, ry, rz = rx / rho, ry / rho, rz / rho
        # (4.16'): the kappa_i component dropped; (4.18'): b_r >= 0; (4.17'): the a-component
        # <= 0. The thesis normalises the projection (4.16b), undefined for B along kappa_i
        # (its fallback: -z, here -a) and jumping near it - and between two rods the frame's
        # B is often near kappa_i. So the fallback -a is blended in by how short the
        # projection is and by how defined r_i is: m_i = rho (|b_r| r_i - |b_a| a)
        # - (1 - rho |B_p|) a, continuous, and the thesis' step for an upright rod with B in
        # the r-z plane.
        br = bx * rx + by * ry + bz * rz
        ba = bx * ax + by * ay + bz * az
        nn = math.sqrt(br * br + ba * ba)
        abr, aba = abs(br), abs(ba)
        if abr > _FOLD_TAN * aba:  # beyond FOLD - w
            # B farther than FOLD_DEG from the rod's axis: folded back (tilt β -> FOLD + s (β -
            # FOLD), C¹, -a for B normal to the axis; see FOLD_DEG). Such a B is the frame's
            # history, not this rod's winding: the PT vector after a loop about another axis
            # lies in or near this loop's plane, the FS binormal after a straight piece points
            # anywhere. Taken as it was, the prior swung with the loop angle (planned three-rod
            # layout, PT: B_d at its rate bound, wrist torque 2.1x its limit; folded about 45°
            # still 3 rad/s on a five-rod arc and 17° of self-motion drift into joint 2's
            # limit). Within FOLD_DEG of the axis: the thesis' step.
            beta = math.atan2(abr, aba)
            if beta >= _FOLD_RAD + _FOLD_W:
                fold = _FOLD_RAD + _FOLD_S * (beta - _FOLD_RAD)
            else:  # the quadratic blend of slope 1 into slope s over FOLD ± w: C¹
                x = beta - _FOLD_RAD + _FOLD_W
                fold = beta - (1.0 - _FOLD_S) * x * x / (4.0 * _FOLD_W)
            abr, aba = nn * math.sin(fold), nn * math.cos(fold)
        br = rho * abr
        ba = rho * aba + (1.0 - rho * nn)
        mx = br * rx - ba * ax
        my = br * ry - ba * ay
        mz = br * rz - ba * az
        nn = math.sqrt(mx * mx + my * my + mz * mz)
        if conf < 1.0:
            # a path that hardly curves has no osculating plane (the thesis keeps the previous
            # frame on straight segments, §4.5.1): the frame's B fades out towards -a there
            mx, my, mz = (
                conf * mx / nn - (1.0 - conf) * ax,
                conf * my / nn - (1.0 - conf) * ay,
                (conf * mz / nn - (1.0 - conf) * az),
            )
            nn = math.sqrt(mx * mx + my * my + mz * mz)
        w /= nn
        sx += w * mx
        sy += w * my
        sz += w * mz
    if sx * sx + sy * sy + sz * sz < _TINY:  # opposing priors cancel (two antiparallel rods
        sx, sy, sz = bx, by, bz  # at one distance): keep B
    # Eq. (4.17) about the base z axis (corrected as in ropewind.winding.spool): B at least
    # alpha below the horizontal, the thesis' margin from the wrist singularity (the forearm
    # of an arm reaching out to a rod is near the horizontal radial line).
    lim = -rp[_RP_TAN_A] * math.sqrt(sx * sx + sy * sy)
    if sz > lim:
        sz = lim
    nn = math.sqrt(sx * sx + sy * sy + sz * sz)
    if nn < _TINY:
        # B_t straight up (a rod hanging from above, its -a is +z) has no horizontal part for
        # the clamp to keep: the thesis' fallback direction instead, the robot's radial line,
        # alpha below the horizontal (any nearby B would be clamped close to it); a spool
        # pointing up under such a rod is mostly out of the arm's reach, which the planner
        # and the pre-flight then say, instead of dividing by zero.
        sx, sy = (gx, gy) if gx * gx + gy * gy > _TINY else (1.0, 0.0)
        sz = -rp[_RP_TAN_A]
        nn = math.sqrt(sx * sx + sy * sy + sz * sz)
    rp[_RP_BT] = sx / nn
    rp[_RP_BT + 1] = sy / nn
    rp[_RP_BT + 2] = sz / nn


@njit(cache=True, nogil=True)
def rope_plane_kernel(rp, p, pdot, leave, ldot):  # pragma: no cover - compiled
    """B_d and Ḃ_d from the prior rp[BT] (and its backward difference), the spool centre p and
    its velocity pdot, the leave point and its velocity (module docstring, steps 2-3)."""
    # the prior's rate: backward difference over one step (0 on the first step)
    tx, ty, tz = rp[_RP_BT], rp[_RP_BT + 1], rp[_RP_BT + 2]
    if rp[_RP_BT_OK] != 0.0:
        k = rp[_RP_INV_DT]
        tdx, tdy, tdz = (
            (tx - rp[_RP_BT_PREV]) * k,
            (ty - rp[_RP_BT_PREV + 1]) * k,
            (tz - rp[_RP_BT_PREV + 2]) * k,
        )
    else:
        tdx = tdy = tdz = 0.0
    rp[_RP_BT_PREV], rp[_RP_BT_PREV + 1], rp[_RP_BT_PREV + 2] = tx, ty, tz
    rp[_RP_BT_OK] = 1.0
    # leaving direction u and its rate
    wx, wy, wz = leave[0] - p[0], leave[1] - p[1], leave[2] - p[2]
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn < _TINY:  # leave point at the spool centre: no constraint
        rp[_RP_DEGENERATE] = 0.0
        _store_bounded(rp, tx, ty, tz, tdx, tdy, tdz)
        return
    ux, uy, uz = wx / wn, wy / wn, wz / wn
    rx_, ry_, rz_ = ldot[0] - pdot[0], ldot[1] - pdot[1], ldot[2] - pdot[2]
    c = rx_ * ux + ry_ * uy + rz_ * uz
    udx, udy, udz = (rx_ - c * ux) / wn, (ry_ - c * uy) / wn, (rz_ - c * uz) / wn
    rp[_RP_U], rp[_RP_U + 1], rp[_RP_U + 2] = ux, uy, uz
    # step 2: projection of the prior onto the plane normal to u
    kt = tx * ux + ty * uy + tz * uz
    vx, vy, vz = tx - kt * ux, ty - kt * uy, tz - kt * uz
    nv = math.sqrt(vx * vx + vy * vy + vz * vz)
    rp[_RP_DEGENERATE] = 1.0 if nv < 1e-6 else 0.0
    if nv < 1e-6:  # the prior points along the rope: keep the last B_d, projected
        tx, ty, tz = rp[_RP_BD], rp[_RP_BD + 1], rp[_RP_BD + 2]
        tdx = tdy = tdz = 0.0
        kt = tx * ux + ty * uy + tz * uz
        vx, vy, vz = tx - kt * ux, ty - kt * uy, tz - kt * uz
        nv = max(math.sqrt(vx * vx + vy * vy + vz * vz), _TINY)
    ktd = tdx * ux + tdy * uy + tdz * uz + tx * udx + ty * udy + tz * udz
    vdx = tdx - ktd * ux - kt * udx
    vdy = tdy - ktd * uy - kt * udy
    vdz = tdz - ktd * uz - kt * udz
    bx, by, bz = vx / nv, vy / nv, vz / nv
    kb = bx * vdx + by * vdy + bz * vdz
    bdx, bdy, bdz = (vdx - kb * bx) / nv, (vdy - kb * by) / nv, (vdz - kb * bz) / nv
    _store_bounded(rp, bx, by, bz, bdx, bdy, bdz)


@njit(cache=True, nogil=True)
def _store_bounded(rp, bx, by, bz, bdx, bdy, bdz):  # pragma: no cover - compiled
    """Store B_d and Ḃ_d, B_d turning by at most rp[MAXA] per step from the last one: where the
    leave point moves at once (a wrap released: the rope through it snaps straight in 3D, up
    to a few degrees; a slide off a rod's end) B_d follows at the bound, Ḃ_d is that turn."""
    if rp[_RP_BD_OK] != 0.0:
        px, py, pz = rp[_RP_BD], rp[_RP_BD + 1], rp[_RP_BD + 2]
        c = min(max(px * bx + py * by + pz * bz, -1.0), 1.0)
        ang = math.acos(c)
        maxa = rp[_RP_MAXA]
        if ang > maxa:
            # the great circle from the last B_d towards the new one: unit tangent w at it
            wx, wy, wz = bx - c * px, by - c * py, bz - c * pz
            wn = math.sqrt(wx * wx + wy * wy + wz * wz)
            if wn > _TINY:
                wx, wy, wz = wx / wn, wy / wn, wz / wn
                ca, sa = math.cos(maxa), math.sin(maxa)
                bx, by, bz = ca * px + sa * wx, ca * py + sa * wy, ca * pz + sa * wz
                k = maxa * rp[_RP_INV_DT]  # rate [rad/s] along the circle
                bdx, bdy, bdz = (
                    k * (ca * wx - sa * px),
                    k * (ca * wy - sa * py),
                    k * (ca * wz - sa * pz),
                )
    rp[_RP_BD_OK] = 1.0
    rp[_RP_BD], rp[_RP_BD + 1], rp[_RP_BD + 2] = bx, by, bz
    rp[_RP_BD_DOT], rp[_RP_BD_DOT + 1], rp[_RP_BD_DOT + 2] = bdx, bdy, bdz


@njit(cache=True, nogil=True)
def rope_plane_step_kernel(rp, arena, t, bx, by, bz, d, p, pdot, b):  # pragma: no cover
    """One step of the rope-plane law: the controller's rope tracker at the spool (p, axis b),
    the prior from the frame's B at the path point with the curve derivatives d (4, 3) (rows
    σ, σ′, σ″, σ‴), then B_d and Ḃ_d into rp."""
    # curvature |σ′ × σ″| / |σ′|³
    cx = d[1, 1] * d[2, 2] - d[1, 2] * d[2, 1]
    cy = d[1, 2] * d[2, 0] - d[1, 0] * d[2, 2]
    cz = d[1, 0] * d[2, 1] - d[1, 1] * d[2, 0]
    s1 = math.sqrt(d[1, 0] * d[1, 0] + d[1, 1] * d[1, 1] + d[1, 2] * d[1, 2])
    kappa = math.sqrt(cx * cx + cy * cy + cz * cz) / max(s1 * s1 * s1, 1e-300)
    G, W, IW, S, prm, EV, wrapdeg = tracker_views(arena)
    rope_step_kernel(t, p, b, G, W, IW, S, prm, EV, wrapdeg)
    leave = leave_point_view(S)
    ldot = rp[_RP_LDOT : _RP_LDOT + 3]
    leave_velocity_kernel(p, pdot, G, W, IW, S, prm, ldot)
    prior_kernel(rp, bx, by, bz, d[0, 0], d[0, 1], d[0, 2], kappa)
    rope_plane_kernel(rp, p, pdot, leave, ldot)


@njit(cache=True, nogil=True)
def rope_plane_on(rp):  # pragma: no cover - compiled
    """Whether the rope-plane state ``rp`` has the law switched on."""
    return rp[_RP_ON] != 0.0


@njit(cache=True, nogil=True)
def rope_plane_outputs(rp):  # pragma: no cover - compiled
    """Views (B_d, Ḃ_d, scratch TCP velocity) of the rope-plane state, for compiled callers."""
    return rp[_RP_BD : _RP_BD + 3], rp[_RP_BD_DOT : _RP_BD_DOT + 3], rp[_RP_PDOT : _RP_PDOT + 3]


def disabled_rope_plane_state() -> tuple:
    """``(rp, arena)`` of a switched-off rope plane (the thesis' law)."""
    return ROPE_PLANE_STATE.zeros(n_rods=0), new_arena(0)


# ---------------------------------------------------------------------------------------------
# the object
# ---------------------------------------------------------------------------------------------
class RopePlane:
    """The rope model of the rope-plane law on the controller's side (set up once).

    Args:
        anchor: fixed rope end [m], shape (3,), base frame.
        rods: the rods (:class:`~ropewind.winding.rods.RodLike`), any orientation.
        inclination_deg: inclination α [deg] (Eq. 4.17), in [0, 90).
        dt: control period [s] (backward difference of the prior).
        blend_length_m: ℓ of the rod blend [m], > 0.
        straight_curvature_1_m: κ₀ [1/m], > 0: below this path curvature the frame's B is
            faded out towards −a.
        max_rate_rad_s: rate bound of B_d [rad/s], > 0 (it acts where the rope's leave point
            moves at once: a wrap released, a slide off a rod).
        **tracker_options: options of :class:`~ropewind.winding.tracker.RopeTracker`
            (``spool_radius_m``, ``rope_radius_m``, ``snag_angle_deg``, ...).

    Attributes:
        dt: control period [s].
        tracker: the controller's :class:`~ropewind.winding.tracker.RopeTracker` (a model: fed
            with the spool on the path, never with a plant's truth).
        state: the float64 state array (layout :func:`rope_plane_layout`).
    """

    def __init__(
        self,
        anchor,
        rods: Sequence[RodLike],
        *,
        inclination_deg: float,
        dt: float,
        blend_length_m: float = DEFAULT_BLEND_LENGTH_M,
        straight_curvature_1_m: float = DEFAULT_STRAIGHT_CURVATURE_1_M,
        max_rate_rad_s: float = DEFAULT_MAX_RATE_RAD_S,
        **tracker_options,
    ) -> None:
        a = float(inclination_deg)
        if not 0.0 <= a < 90.0:
            raise InvalidInputError(f"inclination_deg must lie in [0, 90), got {inclination_deg!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
        if not (math.isfinite(blend_length_m) and blend_length_m > 0.0):
            raise InvalidInputError(f"blend_length_m must be > 0 [m], got {blend_length_m!r}")
        self.tracker = RopeTracker(anchor, rods, **tracker_options)
        self.dt = float(dt)
        n = len(self.tracker.rods)
        rp = ROPE_PLANE_STATE.zeros(n_rods=n)
        rp[_RP_ON] = 1.0
        rp[_RP_TAN_A] = math.tan(math.radians(a))
        rp[_RP_ELL] = float(blend_length_m)
        if not (math.isfinite(straight_curvature_1_m) and straight_curvature_1_m > 0.0):
            raise InvalidInputError(
                f"straight_curvature_1_m must be > 0 [1/m], got {straight_curvature_1_m!r}"
            )
        rp[_RP_KAPPA0] = float(straight_curvature_1_m)
        if not (math.isfinite(max_rate_rad_s) and max_rate_rad_s > 0.0):
            raise InvalidInputError(f"max_rate_rad_s must be > 0 [rad/s], got {max_rate_rad_s!r}")
        rp[_RP_MAXA] = float(max_rate_rad_s) * float(dt)
        rp[_RP_N_RODS] = n
        rp[_RP_INV_DT] = 1.0 / float(dt)
        rods = ROPE_PLANE_STATE.views(rp, n_rods=n).rods
        for i, rod in enumerate(self.tracker.rods):
            entry = ROPE_PLANE_ROD.views(rods[i])
            axis = np.asarray(rod.axis, dtype=float)
            entry.axis[:] = axis / np.linalg.norm(axis)
            entry.base[:] = np.asarray(rod.base, dtype=float)
            entry.length[0] = float(rod.length_m)
        self.state = rp
        lay = rope_plane_layout(n)
        self.prior = rp[lay["prior"]]
        self.spool_axis_desired = rp[lay["spool_axis_desired"]]
        self.spool_axis_desired_rate = rp[lay["spool_axis_desired_rate"]]
        self.leaving_direction = rp[lay["leaving_direction"]]
        self.reset()

    @property
    def kernel_state(self) -> tuple:
        """``(rp, arena)``: the arrays of :func:`rope_plane_step_kernel`, this object's state
        and the tracker's arena (the same objects for the object's lifetime)."""
        return self.state, self.tracker.arena

    @property
    def nearest_rod(self) -> int:
        """Index of the rod nearest to the path point in the last step (the prior's main
        rod)."""
        return int(self.state[_RP_NEAREST])

    def reset(self) -> None:
        """Start again: the rope straight from the anchor, no prior history."""
        self.tracker.reset()
        rp = self.state
        rp[_RP_BT_OK] = 0.0
        rp[_RP_BD_OK] = 0.0
        rp[_RP_BD : _RP_BD + 3] = (0.0, 0.0, -1.0)
        rp[_RP_BD_DOT : _RP_BD_DOT + 3] = 0.0

    def free_next_step(self) -> None:
        """Do not rate bound the next step's B_d (after a start whose B_d was taken at another
        spool position: the path point instead of the spool, e.g. ``SpoolOrientation.reset``)."""
        self.state[_RP_BD_OK] = 0.0

    def step(self, t, B_frame, derivs, p, pdot, b) -> np.ndarray:
        """One step (library form of the compiled call; no validation beyond numba's).

        Args:
            t: time [s] (recorded with the tracker's events).
            B_frame: the frame's unit spool vector B, shape (3,).
            derivs: the curve derivatives at ϑ*, shape (4, 3): rows σ, σ′, σ″, σ‴ (the prior is
                a function of the path point and its curvature).
            p: the spool centre (the controller's TCP) [m], shape (3,).
            pdot: its velocity [m/s], shape (3,).
            b: the current spool axis (for the tracker's snag test), shape (3,).

        Returns:
            B_d, shape (3,): a view of the state, overwritten by the next step.
        """
        f = np.asarray
        rope_plane_step_kernel(*self.kernel_state, float(t), float(B_frame[0]),
                               float(B_frame[1]), float(B_frame[2]),
                               np.ascontiguousarray(derivs, float), f(p, float), f(pdot, float),
                               f(b, float))  # fmt: skip
        return self.spool_axis_desired
