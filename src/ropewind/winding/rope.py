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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError, RopewindError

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
    "EVENT_PUSH",
    "EVENT_UNWRAP",
    "EVENT_SLIDE_OFF",
]

DEFAULT_SNAG_ANGLE_DEG = 20.0
"""Largest angle [deg] between the leaving rope and the spool plane (normal to B) that the spool
flanges tolerate. Not in the thesis (which assumes 0°, §4.3); a rope that leaves a flanged spool
much steeper rides over the flange edge."""
DEFAULT_TOLERANCE_DEG = 15.0
"""Pass rule: a rod is wound if its final wrap ≥ 360°·turns − this [deg]."""
DEFAULT_UNWRAP_TOLERANCE_DEG = 10.0
"""An unwrap event is a drop of a rod's wrap angle by more than this [deg] below its running
maximum (smaller drops are the exit tangent receding while the spool moves on)."""
DEFAULT_HOUSING_RADIUS_M = 0.045
"""Radius of the motor housing behind the spool [m] (EC 90 flat: Ø90 mm, thesis Fig. 4.3)."""
DEFAULT_HOUSING_OFFSET_M = 0.015
"""Distance from the spool plane to the housing face along −B [m] (half the spool width)."""
DEFAULT_FRICTION = 0.3
"""Coulomb friction coefficient rope on rod [-] (braided polyester on steel/aluminium 0.2-0.4;
not in the thesis). 0: frictionless, each wrap slides to the geodesic position."""
MAX_WRAPS = 64
"""Depth of the wrap stack (a run pushing more raises :class:`RopewindError`)."""

EVENT_PUSH = 1
EVENT_UNWRAP = 2
EVENT_SLIDE_OFF = 3
_EVENT_NAMES = {EVENT_PUSH: "push", EVENT_UNWRAP: "unwrap", EVENT_SLIDE_OFF: "slide_off"}

# ----------------------------------------------------------------------------- state layout
# Rod table G (n_rods, _G_N): geometry (set up once) then per-rod tracking state.
_G_BASE, _G_AXIS, _G_E1, _G_E2 = 0, 3, 6, 9  # (3,) each; (e1, e2, axis) right-handed
_G_LEN, _G_R = 12, 13  # length [m], effective radius rod + rope [m]
_G_PREV_SIG, _G_PREV_OK, _G_BLOCKED = 14, 15, 16  # last signed distance of the free segment
_G_FIRST_T, _G_SLID = 17, 18  # first contact time [s] (nan), slid-off flag
_G_N = 19
# Wrap stack W (MAX_WRAPS, _W_N), rod index in IW.
_W_SIGN, _W_AE, _W_AX, _W_PHI, _W_HE, _W_HX = 0, 1, 2, 3, 4, 5
_W_X, _W_E = 6, 9  # exit / entry point (3,) [m]
_W_LP, _W_LX, _W_T0 = 12, 13, 14  # rope length anchor->previous contact, anchor->exit; push time
_W_PSI = 15  # slope dh/ds of the rope being laid at the exit (developed plane)
_W_N = 16
# Scalars S.
_S_NW, _S_FREE, _S_PAID, _S_SNAG, _S_ELEV, _S_ARM, _S_LEAVE, _S_NEV = 0, 1, 2, 3, 4, 5, 6, 9
_S_ERR = 10
_S_N = 11
# Parameters PRM.
_P_ANCHOR, _P_RROPE, _P_RSPOOL, _P_SNAG_SIN, _P_HRAD, _P_HOFF, _P_MAXW = 0, 3, 4, 5, 6, 7, 8
_P_MU = 9
_P_N = 10
_MAX_EV_STEP = 16  # event buffer rows per step: (t, kind, rod, value)
_TWO_PI = 2.0 * math.pi


# ----------------------------------------------------------------------------- kernel
@njit(cache=True, nogil=True, inline="always")
def _wrap_pi(a):
    """Angle wrapped to (−π, π]."""
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True, nogil=True)
def _leave_point(W, nw, prm, out):
    """Write the leave point of wrap nw−1 (or the anchor if nw == 0) into out (3,)."""
    if nw == 0:
        out[0] = prm[_P_ANCHOR]
        out[1] = prm[_P_ANCHOR + 1]
        out[2] = prm[_P_ANCHOR + 2]
    else:
        out[0] = W[nw - 1, _W_X]
        out[1] = W[nw - 1, _W_X + 1]
        out[2] = W[nw - 1, _W_X + 2]


@njit(cache=True, nogil=True)
def _local(G, i, x, y, z):
    """Coordinates (u, v, h) of the point (x, y, z) in the frame (e1, e2, axis) of rod i."""
    dx = x - G[i, _G_BASE]
    dy = y - G[i, _G_BASE + 1]
    dz = z - G[i, _G_BASE + 2]
    u = dx * G[i, _G_E1] + dy * G[i, _G_E1 + 1] + dz * G[i, _G_E1 + 2]
    v = dx * G[i, _G_E2] + dy * G[i, _G_E2 + 1] + dz * G[i, _G_E2 + 2]
    h = dx * G[i, _G_AXIS] + dy * G[i, _G_AXIS + 1] + dz * G[i, _G_AXIS + 2]
    return u, v, h


@njit(cache=True, nogil=True)
def _add_event(S, EV, t, kind, rod, value):
    n = int(S[_S_NEV])
    if n < EV.shape[0]:
        EV[n, 0] = t
        EV[n, 1] = kind
        EV[n, 2] = rod
        EV[n, 3] = value
        S[_S_NEV] = n + 1


@njit(cache=True, nogil=True)
def _pop(G, W, IW, S, EV, wrapdeg, t, kind):
    """Remove the last wrap; record an unwrap or slide-off event."""
    nw = int(S[_S_NW])
    j = nw - 1
    rod = IW[j]
    wrapdeg[rod] -= math.degrees(W[j, _W_PHI])
    if wrapdeg[rod] < 1e-9:
        wrapdeg[rod] = 0.0
    _add_event(S, EV, t, kind, rod, math.degrees(W[j, _W_PHI]))
    if kind == EVENT_SLIDE_OFF:
        G[rod, _G_BLOCKED] = 1.0
        G[rod, _G_SLID] = 1.0
    S[_S_NW] = j
    for i in range(G.shape[0]):
        G[i, _G_PREV_OK] = 0.0


@njit(cache=True, nogil=True)
def _axial_pull(d, h_e, h_x, ph, sh, l_in, l_out):
    """Net axial pull [T] on a wrap shifted by d along the rod (free segments in and out)."""
    u_out = sh - (h_x + d)
    u_in = ph - (h_e + d)
    return u_out / math.sqrt(l_out * l_out + u_out * u_out + 1e-30) + u_in / math.sqrt(
        l_in * l_in + u_in * u_in + 1e-30
    )


@njit(cache=True, nogil=True)
def _update_last(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
    """Move the exit of the last wrap with the spool; pop it if it unwinds or slides off.

    Returns True if the last wrap is (still) valid, False if it was popped.
    """
    nw = int(S[_S_NW])
    j = nw - 1
    i = IW[j]
    r = G[i, _G_R]
    L = G[i, _G_LEN]
    rr = prm[_P_RROPE]
    pu, pv, ph = _local(G, i, P[0], P[1], P[2])
    su, sv, sh = _local(G, i, p[0], p[1], p[2])
    rho_p = math.hypot(pu, pv)
    rho_s = math.hypot(su, sv)
    if rho_p < r * (1.0 + 1e-12):
        rho_p = r * (1.0 + 1e-12)
    if rho_s < r * (1.0 + 1e-12):
        if sh > L:  # the spool is beyond the free end, right over the rod: the rope slides off
            _pop(G, W, IW, S, EV, wrapdeg, t, EVENT_SLIDE_OFF)
            return False
        rho_s = r * (1.0 + 1e-12)
    s = W[j, _W_SIGN]
    a_e = math.atan2(pv, pu) + s * math.acos(r / rho_p)
    a_x = math.atan2(sv, su) - s * math.acos(r / rho_s)
    phi = W[j, _W_PHI] + s * _wrap_pi(a_x - W[j, _W_AX])
    if phi < 0.0:
        _pop(G, W, IW, S, EV, wrapdeg, t, EVENT_UNWRAP)
        return False
    # Along the axis (docs/rope.md): the tension T is uniform (the anchor holds the rope end).
    # The wrap slides along the rod as a whole when the net axial pull of its two free
    # segments exceeds the Coulomb friction μ·T·φ (normal load T per radian of wrap).
    l_in = math.sqrt(rho_p * rho_p - r * r)
    l_arc = r * phi
    l_out = math.sqrt(rho_s * rho_s - r * r)
    h_e = W[j, _W_HE]
    h_x = W[j, _W_HX]
    dphi = phi - W[j, _W_PHI]
    if dphi > 0.0:
        # New rope is laid at the exit with slope ψ = dh/ds in the developed plane. Friction
        # lets the laid rope turn towards the free segment's slope by at most μ per radian
        # (geodesic curvature ≤ μ × normal curvature); μ = 0: a geodesic (constant ψ).
        lim = prm[_P_MU] * dphi
        psi = W[j, _W_PSI]
        sf = (sh - h_x) / l_out if l_out > 0.0 else psi
        psi = min(max(sf, psi - lim), psi + lim)
        W[j, _W_PSI] = psi
        h_x += r * dphi * psi
    cap = prm[_P_MU] * phi
    f0 = _axial_pull(0.0, h_e, h_x, ph, sh, l_in, l_out)
    if f0 > cap or f0 < -cap:
        target = cap if f0 > 0.0 else -cap
        lo = 0.0
        hi = 0.5 if f0 > 0.0 else -0.5
        while (_axial_pull(hi, h_e, h_x, ph, sh, l_in, l_out) - target) * (f0 - target) > 0.0:
            hi *= 2.0
            if abs(hi) > 1e6:
                break
        for _ in range(50):  # bisection: the pull decreases monotonically with the shift
            mid = 0.5 * (lo + hi)
            if (_axial_pull(mid, h_e, h_x, ph, sh, l_in, l_out) - target) * (f0 - target) > 0.0:
                lo = mid
            else:
                hi = mid
        h_e += 0.5 * (lo + hi)
        h_x += 0.5 * (lo + hi)
    low = min(h_e, h_x)
    if low < rr:  # the base end is mounted: the wrap rests against it
        h_e += rr - low
        h_x += rr - low
    if h_e > L or h_x > L:
        _pop(G, W, IW, S, EV, wrapdeg, t, EVENT_SLIDE_OFF)
        return False
    wrapdeg[i] += math.degrees(phi - W[j, _W_PHI])
    W[j, _W_AE] = a_e
    W[j, _W_AX] = a_x
    W[j, _W_PHI] = phi
    W[j, _W_HE] = h_e
    W[j, _W_HX] = h_x
    ce = math.cos(a_e)
    se = math.sin(a_e)
    cx = math.cos(a_x)
    sx = math.sin(a_x)
    for k in range(3):
        b = G[i, _G_BASE + k]
        e1 = G[i, _G_E1 + k]
        e2 = G[i, _G_E2 + k]
        ax = G[i, _G_AXIS + k]
        W[j, _W_E + k] = b + r * (ce * e1 + se * e2) + h_e * ax
        W[j, _W_X + k] = b + r * (cx * e1 + sx * e2) + h_x * ax
    seg_in = math.hypot(l_in, h_e - ph)
    seg_arc = math.hypot(l_arc, h_x - h_e)
    W[j, _W_LX] = W[j, _W_LP] + seg_in + seg_arc
    return True


@njit(cache=True, nogil=True)
def _detect(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
    """Push a wrap on the first rod (along the rope) that the free segment P -> p cuts.

    Returns True if a wrap was pushed.
    """
    nw = int(S[_S_NW])
    last = IW[nw - 1] if nw > 0 else -1
    best = -1
    best_tau = 2.0
    best_sign = 0.0
    for i in range(G.shape[0]):
        if i == last:
            G[i, _G_PREV_OK] = 0.0
            continue
        r = G[i, _G_R]
        L = G[i, _G_LEN]
        pu, pv, ph = _local(G, i, P[0], P[1], P[2])
        su, sv, sh = _local(G, i, p[0], p[1], p[2])
        du = su - pu
        dv = sv - pv
        dd = du * du + dv * dv
        if dd < 1e-18 or pu * pu + pv * pv <= r * r:
            G[i, _G_PREV_OK] = 0.0
            continue
        sig = (pu * sv - pv * su) / math.sqrt(dd)  # signed distance of the axis from the line
        tau = -(pu * du + pv * dv) / dd  # foot of the perpendicular on P -> p
        hc = ph + tau * (sh - ph)
        in_range = tau > 0.0 and tau < 1.0 and hc >= 0.0 and hc <= L
        inside = in_range and abs(sig) < r
        prev_ok = G[i, _G_PREV_OK] > 0.5
        prev = G[i, _G_PREV_SIG]
        swept = in_range and prev_ok and abs(prev) >= r and abs(sig) >= r and prev * sig < 0.0
        if G[i, _G_BLOCKED] > 0.5:
            if not (inside or swept):
                G[i, _G_BLOCKED] = 0.0
            G[i, _G_PREV_SIG] = sig
            G[i, _G_PREV_OK] = 1.0
            continue
        if inside or swept:
            if tau < best_tau:
                best = i
                best_tau = tau
                if prev_ok and prev != 0.0:
                    best_sign = 1.0 if prev > 0.0 else -1.0
                else:
                    best_sign = 1.0 if sig >= 0.0 else -1.0
        else:
            G[i, _G_PREV_SIG] = sig
            G[i, _G_PREV_OK] = 1.0
    if best < 0:
        return False
    if nw >= int(prm[_P_MAXW]):
        S[_S_ERR] = 1.0
        return False
    i = best
    s = best_sign
    r = G[i, _G_R]
    pu, pv, ph = _local(G, i, P[0], P[1], P[2])
    su, sv, sh = _local(G, i, p[0], p[1], p[2])
    rho_p = max(math.hypot(pu, pv), r * (1.0 + 1e-12))
    rho_s = max(math.hypot(su, sv), r * (1.0 + 1e-12))
    a_e = math.atan2(pv, pu) + s * math.acos(r / rho_p)
    a_x = math.atan2(sv, su) - s * math.acos(r / rho_s)
    phi = (s * (a_x - a_e)) % _TWO_PI  # the rope has just been caught: φ ∈ [0, 2π)
    l_in = math.sqrt(rho_p * rho_p - r * r)
    l_out = math.sqrt(rho_s * rho_s - r * r)
    h_e = ph + (sh - ph) * (l_in / (l_in + l_out))  # height of the tangent point
    h_e = min(max(h_e, prm[_P_RROPE]), G[i, _G_LEN])
    j = nw
    IW[j] = i
    W[j, _W_HE] = h_e
    W[j, _W_HX] = h_e
    W[j, _W_PSI] = (sh - ph) / (l_in + l_out)  # the caught segment's slope (a geodesic)
    W[j, _W_SIGN] = s
    W[j, _W_AE] = a_e
    W[j, _W_AX] = a_x
    W[j, _W_PHI] = phi
    wrapdeg[i] += math.degrees(phi)
    W[j, _W_LP] = W[nw - 1, _W_LX] if nw > 0 else 0.0
    W[j, _W_T0] = t
    S[_S_NW] = nw + 1
    if math.isnan(G[i, _G_FIRST_T]):
        G[i, _G_FIRST_T] = t
    _add_event(S, EV, t, EVENT_PUSH, i, s)
    for k in range(G.shape[0]):
        G[k, _G_PREV_OK] = 0.0
    return True


@njit(cache=True, nogil=True)
def rope_step_kernel(t, p, b, G, W, IW, S, prm, EV, wrapdeg):
    """One sample: update the last wrap, pop/push, then the free segment and the snag test.

    Returns the number of events of this sample (rows of EV).
    """
    S[_S_NEV] = 0.0
    P = S[_S_LEAVE : _S_LEAVE + 3]
    for _ in range(8):
        nw = int(S[_S_NW])
        if nw > 0:
            _leave_point(W, nw - 1, prm, P)
            if not _update_last(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
                continue
        nw = int(S[_S_NW])
        _leave_point(W, nw, prm, P)
        if not _detect(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
            break
    nw = int(S[_S_NW])
    _leave_point(W, nw, prm, P)
    # Free segment leave point -> spool; the rope meets the spool rim tangentially.
    dx = P[0] - p[0]
    dy = P[1] - p[1]
    dz = P[2] - p[2]
    d2 = dx * dx + dy * dy + dz * dz
    ra = prm[_P_RSPOOL]
    free = math.sqrt(d2 - ra * ra) if d2 > ra * ra else 0.0
    S[_S_FREE] = free
    S[_S_PAID] = (W[nw - 1, _W_LX] if nw > 0 else 0.0) + free
    # Snag: angle of the leaving rope to the spool plane, and contact with the housing.
    bn = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    d = math.sqrt(d2)
    if d > 1e-12 and bn > 1e-12:
        ab = (dx * b[0] + dy * b[1] + dz * b[2]) / bn  # along B [m]
        sin_e = ab / d
        S[_S_ELEV] = math.degrees(math.asin(max(-1.0, min(1.0, sin_e))))
        radial = math.sqrt(max(d2 - ab * ab, 0.0))
        arm = False
        off = prm[_P_HOFF]
        if -ab > off:  # the rope reaches behind the spool plane
            rad_at = ra + (radial - ra) * off / (-ab)
            arm = rad_at < prm[_P_HRAD] + prm[_P_RROPE]
        S[_S_ARM] = 1.0 if arm else 0.0
        S[_S_SNAG] = 1.0 if (abs(sin_e) > prm[_P_SNAG_SIN] or arm) else 0.0
    else:
        S[_S_ELEV] = 0.0
        S[_S_ARM] = 0.0
        S[_S_SNAG] = 1.0 if d <= ra else 0.0
    return int(S[_S_NEV])


@njit(cache=True, nogil=True)
def leave_velocity_kernel(p, pdot, G, W, IW, S, prm, out):  # pragma: no cover - compiled
    """Velocity [m/s] of the rope's leave point (``S[_S_LEAVE]``) for a spool moving at pdot.

    The anchor does not move: 0. The exit point of the last wrap on rod i is
    ``X = c + r (cos a_x e1 + sin a_x e2) + h_x a`` with ``a_x = atan2(s_v, s_u) − s acos(r/ρ_s)``
    (the tangent from the spool centre (s_u, s_v, s_h) in the rod frame, see ``_update_last``),
    so ``ȧ_x = (s_u ṡ_v − s_v ṡ_u)/ρ_s² − s r ρ̇_s / (ρ_s l_out)``, ``l_out = √(ρ_s² − r²)``.
    Along the axis, rope being laid (φ̇ = s ȧ_x > 0) climbs with the laid slope ψ:
    ``ḣ_x = r ψ φ̇``; a wrap that is not being laid keeps its height (the friction slide of a
    wrap along the rod is a rare, sudden event and is left out). Used by the rope-plane spool
    orientation for the feed-forward Ḃ_d (:mod:`ropewind.winding.rope_plane`).
    """
    nw = int(S[_S_NW])
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if nw == 0:
        return
    j = nw - 1
    i = IW[j]
    r = G[i, _G_R]
    su, sv, _ = _local(G, i, p[0], p[1], p[2])
    du = pdot[0] * G[i, _G_E1] + pdot[1] * G[i, _G_E1 + 1] + pdot[2] * G[i, _G_E1 + 2]
    dv = pdot[0] * G[i, _G_E2] + pdot[1] * G[i, _G_E2 + 1] + pdot[2] * G[i, _G_E2 + 2]
    rho2 = su * su + sv * sv
    if rho2 <= r * r * (1.0 + 1e-9):
        return  # the spool touches the rod: the tangent is degenerate
    rho = math.sqrt(rho2)
    l_out = math.sqrt(rho2 - r * r)
    s = W[j, _W_SIGN]
    rho_dot = (su * du + sv * dv) / rho
    ax_dot = (su * dv - sv * du) / rho2 - s * r * rho_dot / (rho * l_out)
    phi_dot = s * ax_dot
    hx_dot = r * W[j, _W_PSI] * phi_dot if phi_dot > 0.0 else 0.0
    cx = math.cos(W[j, _W_AX])
    sx = math.sin(W[j, _W_AX])
    for k in range(3):
        tang = -sx * G[i, _G_E1 + k] + cx * G[i, _G_E2 + k]
        out[k] = r * ax_dot * tang + hx_dot * G[i, _G_AXIS + k]


@njit(cache=True, nogil=True)
def leave_point_view(S):  # pragma: no cover - compiled
    """The tracker's leave point (3,) as a view of its scalar state S (for compiled callers)."""
    return S[_S_LEAVE : _S_LEAVE + 3]


_A_HEAD = 8  # arena header: the number of rods, then the offsets of the seven arrays
_A_PARTS = ("G", "W", "IW", "S", "prm", "EV", "wrapdeg")


def _arena_layout(n_rods: int) -> tuple[dict[str, tuple[int, int]], int]:
    """Offsets (start, stop) of each array of a tracker with n_rods rods in its arena, and the
    arena's size. IW (int64) is stored bit for bit in float64 slots."""
    sizes = (n_rods * _G_N, MAX_WRAPS * _W_N, MAX_WRAPS, _S_N, _P_N, _MAX_EV_STEP * 4, n_rods)
    out, o = {}, _A_HEAD
    for name, size in zip(_A_PARTS, sizes, strict=True):
        out[name] = (o, o + size)
        o += size
    return out, o


def new_arena(n_rods: int) -> np.ndarray:
    """A zeroed tracker arena for n_rods rods (n_rods = 0: the arena of a switched-off rope
    model, for a compiled caller that needs an array of the right kind)."""
    offs, size = _arena_layout(n_rods)
    a = np.zeros(size)
    a[0] = n_rods
    for i, name in enumerate(_A_PARTS):
        a[1 + i] = offs[name][0]
    return a


def _views(a: np.ndarray) -> tuple:
    """NumPy views (G, W, IW, S, prm, EV, wrapdeg) of an arena (the layout of tracker_views)."""
    n = int(a[0])
    o = [int(x) for x in a[1:_A_HEAD]]
    return (a[o[0] : o[0] + n * _G_N].reshape(n, _G_N),
            a[o[1] : o[1] + MAX_WRAPS * _W_N].reshape(MAX_WRAPS, _W_N),
            a[o[2] : o[2] + MAX_WRAPS].view(np.int64), a[o[3] : o[3] + _S_N],
            a[o[4] : o[4] + _P_N], a[o[5] : o[5] + _MAX_EV_STEP * 4].reshape(_MAX_EV_STEP, 4),
            a[o[6] : o[6] + n])  # fmt: skip


@njit(cache=True, nogil=True)
def tracker_views(a):  # pragma: no cover - compiled
    """The arrays (G, W, IW, S, prm, EV, wrapdeg) of :func:`rope_step_kernel` as views of a
    tracker arena (:attr:`RopeTracker.arena`)."""
    n = int(a[0])
    oG, oW, oI, oS = int(a[1]), int(a[2]), int(a[3]), int(a[4])
    oP, oE, oR = int(a[5]), int(a[6]), int(a[7])
    return (a[oG : oG + n * _G_N].reshape((n, _G_N)),
            a[oW : oW + MAX_WRAPS * _W_N].reshape((MAX_WRAPS, _W_N)),
            a[oI : oI + MAX_WRAPS].view(np.int64), a[oS : oS + _S_N], a[oP : oP + _P_N],
            a[oE : oE + _MAX_EV_STEP * 4].reshape((_MAX_EV_STEP, 4)), a[oR : oR + n])  # fmt: skip


@njit(cache=True, nogil=True)
def _run(
    t, P, B, G, W, IW, S, prm, EV, wrapdeg,
    o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_arm, o_last, o_ev,
):  # fmt: skip
    """Run _step over K samples and write the outputs; returns (#events, error flag)."""
    n_ev = 0
    for k in range(t.shape[0]):
        ne = rope_step_kernel(t[k], P[k], B[k], G, W, IW, S, prm, EV, wrapdeg)
        for e in range(ne):
            if n_ev < o_ev.shape[0]:
                for c in range(4):
                    o_ev[n_ev, c] = EV[e, c]
            n_ev += 1
        for i in range(wrapdeg.shape[0]):
            o_wrap[k, i] = wrapdeg[i]
        o_free[k] = S[_S_FREE]
        o_paid[k] = S[_S_PAID]
        o_leave[k, 0] = S[_S_LEAVE]
        o_leave[k, 1] = S[_S_LEAVE + 1]
        o_leave[k, 2] = S[_S_LEAVE + 2]
        o_elev[k] = S[_S_ELEV]
        o_snag[k] = S[_S_SNAG] > 0.5
        o_arm[k] = S[_S_ARM] > 0.5
        nw = int(S[_S_NW])
        o_last[k] = IW[nw - 1] if nw > 0 else -1
        if S[_S_ERR] > 0.5:
            return n_ev, k
    return n_ev, -1


# ----------------------------------------------------------------------------- Python API
@runtime_checkable
class RodLike(Protocol):
    """What the rope check needs of a rod (e.g. :class:`ropewind.sim.scenario.Rod`).

    Attributes:
        name: unique name.
        base: centre of the mounted end [m], shape (3,).
        axis: unit vector from the base to the free end, shape (3,).
        length_m: length [m], > 0.
        radius_m: radius [m], > 0.
        turns: required number of turns, ≥ 0.
    """

    name: str
    base: Any
    axis: Any
    length_m: float
    radius_m: float
    turns: float


@dataclass(frozen=True)
class SimpleRod:
    """A minimal :class:`RodLike` (for tests and scripts; scenarios use ``sim.scenario.Rod``)."""

    name: str
    base: tuple[float, float, float] | np.ndarray
    axis: tuple[float, float, float] | np.ndarray
    length_m: float
    radius_m: float
    turns: float = 1.0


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


def _rod_table(rods: Sequence[RodLike], rope_radius_m: float) -> tuple[np.ndarray, list[str]]:
    if len(rods) == 0:
        raise InvalidInputError("rope check: at least one rod is needed, got none")
    G = np.zeros((len(rods), _G_N))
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
        G[i, _G_BASE : _G_BASE + 3] = base
        G[i, _G_AXIS : _G_AXIS + 3] = a
        G[i, _G_E1 : _G_E1 + 3] = e1
        G[i, _G_E2 : _G_E2 + 3] = e2
        G[i, _G_LEN] = float(rod.length_m)
        G[i, _G_R] = float(rod.radius_m) + rope_radius_m
        names.append(str(rod.name))
    if len(set(names)) != len(names):
        raise InvalidInputError(f"rope check: rod names must be unique, got {names}")
    return G, names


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
        prm = np.zeros(_P_N)
        prm[_P_ANCHOR : _P_ANCHOR + 3] = anchor
        prm[_P_RROPE] = rope_radius_m
        prm[_P_RSPOOL] = spool_radius_m
        prm[_P_SNAG_SIN] = math.sin(math.radians(snag_angle_deg))
        prm[_P_HRAD] = housing_radius_m
        prm[_P_HOFF] = housing_offset_m
        prm[_P_MAXW] = MAX_WRAPS
        prm[_P_MU] = friction_coefficient
        n = len(self.rods)
        # All state in one float64 arena (layout: _arena_layout), the arrays below are views
        # of it, so that a compiled caller passes one array (tracker_views unpacks it).
        self.arena = new_arena(n)
        self._G, self._W, self._IW, self._S, self._prm, self._EV, self.wrap_deg = _views(self.arena)
        self._prm[:] = prm
        self.leave_point = self._S[_S_LEAVE : _S_LEAVE + 3]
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
        self._G[:, _G_FIRST_T] = np.nan
        self._W[:] = 0.0
        self._IW[:] = 0
        self._S[:] = 0.0
        self._S[_S_LEAVE : _S_LEAVE + 3] = self.anchor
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
            t, kind, rod, value = self._EV[e]
            self.events.append(
                RopeEvent(float(t), _EVENT_NAMES[int(kind)], self.rod_names[int(rod)], float(value))
            )
        if self._S[_S_ERR]:
            raise RopewindError(f"rope check: more than {MAX_WRAPS} wraps at t = {t:.3f} s")

    # ------------------------------------------------------------------ read-outs
    @property
    def free_length_m(self) -> float:
        """Free rope from the last contact to the spool rim (tangent length) [m]."""
        return float(self._S[_S_FREE])

    @property
    def paid_out_m(self) -> float:
        """Rope length from the anchor to the spool rim [m]."""
        return float(self._S[_S_PAID])

    @property
    def snagging(self) -> bool:
        """True if the rope leaves the spool too steeply or touches the housing/arm."""
        return bool(self._S[_S_SNAG])

    @property
    def touching_arm(self) -> bool:
        """True if the free rope touches the housing/arm cylinder behind the spool."""
        return bool(self._S[_S_ARM])

    @property
    def spool_elevation_deg(self) -> float:
        """Signed angle of the leaving rope to the spool plane [deg] (+: towards +B)."""
        return float(self._S[_S_ELEV])

    @property
    def n_wraps(self) -> int:
        """Depth of the wrap stack."""
        return int(self._S[_S_NW])

    @property
    def wraps(self) -> tuple[Wrap, ...]:
        """The wrap stack, anchor side first (snapshots; allocates)."""
        out = []
        for j in range(int(self._S[_S_NW])):
            w = self._W[j]
            i = int(self._IW[j])
            out.append(
                Wrap(
                    self.rod_names[i], i, int(w[_W_SIGN]), math.degrees(w[_W_PHI]),
                    float(w[_W_AE]), float(w[_W_AX]), w[_W_E : _W_E + 3].copy(),
                    w[_W_X : _W_X + 3].copy(), float(w[_W_HE]), float(w[_W_HX]), float(w[_W_T0]),
                )
            )  # fmt: skip
        return tuple(out)

    @property
    def first_contact_s(self) -> np.ndarray:
        """First contact time of each rod [s], nan if never touched, shape (n_rods,)."""
        return self._G[:, _G_FIRST_T].copy()

    @property
    def slid_off(self) -> np.ndarray:
        """Whether the rope has slid off each rod's free end since reset, shape (n_rods,)."""
        return self._G[:, _G_SLID] > 0.5


# ----------------------------------------------------------------------------- results
def rod_coordinates(x: np.ndarray, rod: RodLike) -> tuple[np.ndarray, np.ndarray]:
    """Points x [m], shape (N, 3), in a rod's cylinder coordinates: the height along its axis
    from its base h [m] and the distance from its axis [m], each shape (N,)."""
    base = np.asarray(rod.base, dtype=float)
    a = np.asarray(rod.axis, dtype=float)
    a = a / np.linalg.norm(a)
    d = np.asarray(x, dtype=float) - base
    h = d @ a
    return h, np.linalg.norm(d - h[:, None] * a, axis=1)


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


def _intervals(t: np.ndarray, flag: np.ndarray) -> list[tuple[float, float]]:
    """(t0, t1) of the runs of True in flag (t1 = time of the last True sample)."""
    if flag.size == 0 or not flag.any():
        return []
    f = flag.astype(np.int8)
    d = np.diff(np.concatenate(([0], f, [0])))
    starts = np.nonzero(d == 1)[0]
    stops = np.nonzero(d == -1)[0] - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, stops, strict=True)]


def _unwrap_events(t, w, tol_deg) -> list[tuple[float, float]]:
    """Episodes in which w drops more than tol_deg below its running maximum."""
    runmax = np.maximum.accumulate(w)
    deficit = runmax - w
    out = []
    for a, b in _intervals_idx(deficit > tol_deg):
        out.append((float(t[a]), float(deficit[a : b + 1].max())))
    return out


def _intervals_idx(flag: np.ndarray) -> list[tuple[int, int]]:
    if flag.size == 0 or not flag.any():
        return []
    d = np.diff(np.concatenate(([0], flag.astype(np.int8), [0])))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1, strict=True))


def _as_traj(t, p_spool, spool_axis) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

    Returns:
        The :class:`RopeCheckResult`.
    """
    t, P, B = _as_traj(t, p_spool, spool_axis)
    options = dict(
        rope_radius_m=rope_radius_m, snag_angle_deg=snag_angle_deg,
        spool_radius_m=spool_radius_m, housing_radius_m=housing_radius_m,
        housing_offset_m=housing_offset_m, friction_coefficient=friction_coefficient,
        tolerance_deg=tolerance_deg, unwrap_tolerance_deg=unwrap_tolerance_deg, t_taut_s=t_taut_s,
    )  # fmt: skip
    if method == "mujoco":
        from ropewind.winding.rope_mujoco import check_rope_mujoco

        return check_rope_mujoco(t, P, B, anchor, rods, **options, **physics_options)
    if method != "geometric":
        raise InvalidInputError(f"method must be 'geometric' or 'mujoco', got {method!r}")
    if physics_options:
        raise InvalidInputError(
            f"unknown options for the geometric check: {sorted(physics_options)}"
        )
    tr = RopeTracker(
        anchor, rods, rope_radius_m=rope_radius_m, snag_angle_deg=snag_angle_deg,
        spool_radius_m=spool_radius_m, housing_radius_m=housing_radius_m,
        housing_offset_m=housing_offset_m, friction_coefficient=friction_coefficient,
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
    n_ev, err = _run(
        t, P, B, tr._G, tr._W, tr._IW, tr._S, tr._prm, tr._EV, tr.wrap_deg,
        o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_arm, o_last, o_ev,
    )  # fmt: skip
    if err >= 0:
        raise RopewindError(f"rope check: more than {MAX_WRAPS} wraps at t = {t[err]:.3f} s")
    n_ev = min(n_ev, o_ev.shape[0])
    events = tuple(
        RopeEvent(float(e[0]), _EVENT_NAMES[int(e[1])], tr.rod_names[int(e[2])], float(e[3]))
        for e in o_ev[:n_ev]
    )
    return _assemble(
        t, P, o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_last, events, tr.rods,
        tr.rod_names, tolerance_deg, unwrap_tolerance_deg, t_taut_s, options,
    )  # fmt: skip


def _assemble(
    t, P, wrap, free, paid, leave, elev, snag, last, events, rods, names, tolerance_deg,
    unwrap_tolerance_deg, t_taut_s, options, method="geometric", valid=True, gates=None,
) -> RopeCheckResult:  # fmt: skip
    """Per-rod results and intervals from the per-sample outputs (shared by both methods)."""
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


def render_mujoco(result_or_inputs, times, out_dir, **options: Any):
    """Offscreen MuJoCo images of the rope on the rods at the given times, saved as PNG.

    See :func:`ropewind.winding.rope_mujoco.render_mujoco` (this is a re-export).
    """
    from ropewind.winding.rope_mujoco import render_mujoco as _render

    return _render(result_or_inputs, times, out_dir, **options)
