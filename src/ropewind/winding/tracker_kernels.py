"""Compiled kernels of the taut-rope wrap tracker (the model: :mod:`ropewind.winding.rope`).

One step (:func:`rope_step_kernel`) updates the last wrap, pops and pushes wraps, then the
free segment and the snag test; :func:`leave_velocity_kernel` is the velocity of the rope's
leave point (for the rope-plane law's feed-forward); :func:`run_tracker_kernel` runs the step
over a whole trajectory (the geometric rope check). The arrays they take are those of
:func:`ropewind.winding.tracker_layout.tracker_views` (G, W, IW, S, prm, EV, wrapdeg), their
columns named in :mod:`ropewind.winding.tracker_layout`. Allocation-free.
"""

from __future__ import annotations

import math

from numba import njit

from ropewind.winding.tracker_layout import (
    EVENT_PUSH,
    EVENT_SLIDE_OFF,
    EVENT_UNWRAP,
    G_AXIS,
    G_BASE,
    G_BLOCKED,
    G_E1,
    G_E2,
    G_FIRST_T,
    G_LEN,
    G_PREV_OK,
    G_PREV_SIG,
    G_R,
    G_SLID,
    P_ANCHOR,
    P_HOFF,
    P_HRAD,
    P_MAXW,
    P_MU,
    P_RROPE,
    P_RSPOOL,
    P_SNAG_SIN,
    S_ARM,
    S_ELEV,
    S_ERR,
    S_FREE,
    S_LEAVE,
    S_NEV,
    S_NW,
    S_PAID,
    S_SNAG,
    W_AE,
    W_AX,
    W_E,
    W_HE,
    W_HX,
    W_LP,
    W_LX,
    W_PHI,
    W_PSI,
    W_SIGN,
    W_T0,
    W_X,
)

__all__ = ["rope_step_kernel", "leave_velocity_kernel", "leave_point_view", "run_tracker_kernel"]

_TWO_PI = 2.0 * math.pi


@njit(cache=True, nogil=True, inline="always")
def _wrap_pi(a):
    """Angle wrapped to (−π, π]."""
    return (a + math.pi) % _TWO_PI - math.pi


@njit(cache=True, nogil=True)
def _leave_point(W, nw, prm, out):
    """Write the leave point of wrap nw−1 (or the anchor if nw == 0) into out (3,)."""
    if nw == 0:
        out[0] = prm[P_ANCHOR]
        out[1] = prm[P_ANCHOR + 1]
        out[2] = prm[P_ANCHOR + 2]
    else:
        out[0] = W[nw - 1, W_X]
        out[1] = W[nw - 1, W_X + 1]
        out[2] = W[nw - 1, W_X + 2]


@njit(cache=True, nogil=True)
def _local(G, i, x, y, z):
    """Coordinates (u, v, h) of the point (x, y, z) in the frame (e1, e2, axis) of rod i."""
    dx = x - G[i, G_BASE]
    dy = y - G[i, G_BASE + 1]
    dz = z - G[i, G_BASE + 2]
    u = dx * G[i, G_E1] + dy * G[i, G_E1 + 1] + dz * G[i, G_E1 + 2]
    v = dx * G[i, G_E2] + dy * G[i, G_E2 + 1] + dz * G[i, G_E2 + 2]
    h = dx * G[i, G_AXIS] + dy * G[i, G_AXIS + 1] + dz * G[i, G_AXIS + 2]
    return u, v, h


@njit(cache=True, nogil=True)
def _add_event(S, EV, t, kind, rod, value):
    n = int(S[S_NEV])
    if n < EV.shape[0]:
        EV[n, 0] = t
        EV[n, 1] = kind
        EV[n, 2] = rod
        EV[n, 3] = value
        S[S_NEV] = n + 1


@njit(cache=True, nogil=True)
def _pop(G, W, IW, S, EV, wrapdeg, t, kind):
    """Remove the last wrap; record an unwrap or slide-off event."""
    nw = int(S[S_NW])
    j = nw - 1
    rod = IW[j]
    wrapdeg[rod] -= math.degrees(W[j, W_PHI])
    if wrapdeg[rod] < 1e-9:
        wrapdeg[rod] = 0.0
    _add_event(S, EV, t, kind, rod, math.degrees(W[j, W_PHI]))
    if kind == EVENT_SLIDE_OFF:
        G[rod, G_BLOCKED] = 1.0
        G[rod, G_SLID] = 1.0
    S[S_NW] = j
    for i in range(G.shape[0]):
        G[i, G_PREV_OK] = 0.0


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
    nw = int(S[S_NW])
    j = nw - 1
    i = IW[j]
    r = G[i, G_R]
    L = G[i, G_LEN]
    rr = prm[P_RROPE]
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
    s = W[j, W_SIGN]
    a_e = math.atan2(pv, pu) + s * math.acos(r / rho_p)
    a_x = math.atan2(sv, su) - s * math.acos(r / rho_s)
    phi = W[j, W_PHI] + s * _wrap_pi(a_x - W[j, W_AX])
    if phi < 0.0:
        _pop(G, W, IW, S, EV, wrapdeg, t, EVENT_UNWRAP)
        return False
    # Along the axis (docs/rope.md): the tension T is uniform (the anchor holds the rope end).
    # The wrap slides along the rod as a whole when the net axial pull of its two free
    # segments exceeds the Coulomb friction μ·T·φ (normal load T per radian of wrap).
    l_in = math.sqrt(rho_p * rho_p - r * r)
    l_arc = r * phi
    l_out = math.sqrt(rho_s * rho_s - r * r)
    h_e = W[j, W_HE]
    h_x = W[j, W_HX]
    dphi = phi - W[j, W_PHI]
    if dphi > 0.0:
        # New rope is laid at the exit with slope ψ = dh/ds in the developed plane. Friction
        # lets the laid rope turn towards the free segment's slope by at most μ per radian
        # (geodesic curvature ≤ μ × normal curvature); μ = 0: a geodesic (constant ψ).
        lim = prm[P_MU] * dphi
        psi = W[j, W_PSI]
        sf = (sh - h_x) / l_out if l_out > 0.0 else psi
        psi = min(max(sf, psi - lim), psi + lim)
        W[j, W_PSI] = psi
        h_x += r * dphi * psi
    cap = prm[P_MU] * phi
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
    wrapdeg[i] += math.degrees(phi - W[j, W_PHI])
    W[j, W_AE] = a_e
    W[j, W_AX] = a_x
    W[j, W_PHI] = phi
    W[j, W_HE] = h_e
    W[j, W_HX] = h_x
    ce = math.cos(a_e)
    se = math.sin(a_e)
    cx = math.cos(a_x)
    sx = math.sin(a_x)
    for k in range(3):
        b = G[i, G_BASE + k]
        e1 = G[i, G_E1 + k]
        e2 = G[i, G_E2 + k]
        ax = G[i, G_AXIS + k]
        W[j, W_E + k] = b + r * (ce * e1 + se * e2) + h_e * ax
        W[j, W_X + k] = b + r * (cx * e1 + sx * e2) + h_x * ax
    seg_in = math.hypot(l_in, h_e - ph)
    seg_arc = math.hypot(l_arc, h_x - h_e)
    W[j, W_LX] = W[j, W_LP] + seg_in + seg_arc
    return True


@njit(cache=True, nogil=True)
def _detect(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
    """Push a wrap on the first rod (along the rope) that the free segment P -> p cuts.

    Returns True if a wrap was pushed.
    """
    nw = int(S[S_NW])
    last = IW[nw - 1] if nw > 0 else -1
    best = -1
    best_tau = 2.0
    best_sign = 0.0
    for i in range(G.shape[0]):
        if i == last:
            G[i, G_PREV_OK] = 0.0
            continue
        r = G[i, G_R]
        L = G[i, G_LEN]
        pu, pv, ph = _local(G, i, P[0], P[1], P[2])
        su, sv, sh = _local(G, i, p[0], p[1], p[2])
        du = su - pu
        dv = sv - pv
        dd = du * du + dv * dv
        if dd < 1e-18 or pu * pu + pv * pv <= r * r:
            G[i, G_PREV_OK] = 0.0
            continue
        sig = (pu * sv - pv * su) / math.sqrt(dd)  # signed distance of the axis from the line
        tau = -(pu * du + pv * dv) / dd  # foot of the perpendicular on P -> p
        hc = ph + tau * (sh - ph)
        in_range = tau > 0.0 and tau < 1.0 and hc >= 0.0 and hc <= L
        inside = in_range and abs(sig) < r
        prev_ok = G[i, G_PREV_OK] > 0.5
        prev = G[i, G_PREV_SIG]
        swept = in_range and prev_ok and abs(prev) >= r and abs(sig) >= r and prev * sig < 0.0
        if G[i, G_BLOCKED] > 0.5:
            if not (inside or swept):
                G[i, G_BLOCKED] = 0.0
            G[i, G_PREV_SIG] = sig
            G[i, G_PREV_OK] = 1.0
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
            G[i, G_PREV_SIG] = sig
            G[i, G_PREV_OK] = 1.0
    if best < 0:
        return False
    if nw >= int(prm[P_MAXW]):
        S[S_ERR] = 1.0
        return False
    i = best
    s = best_sign
    r = G[i, G_R]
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
    h_e = min(max(h_e, prm[P_RROPE]), G[i, G_LEN])
    j = nw
    IW[j] = i
    W[j, W_HE] = h_e
    W[j, W_HX] = h_e
    W[j, W_PSI] = (sh - ph) / (l_in + l_out)  # the caught segment's slope (a geodesic)
    W[j, W_SIGN] = s
    W[j, W_AE] = a_e
    W[j, W_AX] = a_x
    W[j, W_PHI] = phi
    wrapdeg[i] += math.degrees(phi)
    W[j, W_LP] = W[nw - 1, W_LX] if nw > 0 else 0.0
    W[j, W_T0] = t
    S[S_NW] = nw + 1
    if math.isnan(G[i, G_FIRST_T]):
        G[i, G_FIRST_T] = t
    _add_event(S, EV, t, EVENT_PUSH, i, s)
    for k in range(G.shape[0]):
        G[k, G_PREV_OK] = 0.0
    return True


@njit(cache=True, nogil=True)
def rope_step_kernel(t, p, b, G, W, IW, S, prm, EV, wrapdeg):
    """One sample: update the last wrap, pop/push, then the free segment and the snag test.

    Returns the number of events of this sample (rows of EV).
    """
    S[S_NEV] = 0.0
    P = S[S_LEAVE : S_LEAVE + 3]
    for _ in range(8):
        nw = int(S[S_NW])
        if nw > 0:
            _leave_point(W, nw - 1, prm, P)
            if not _update_last(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
                continue
        nw = int(S[S_NW])
        _leave_point(W, nw, prm, P)
        if not _detect(t, p, G, W, IW, S, prm, EV, wrapdeg, P):
            break
    nw = int(S[S_NW])
    _leave_point(W, nw, prm, P)
    # Free segment leave point -> spool; the rope meets the spool rim tangentially.
    dx = P[0] - p[0]
    dy = P[1] - p[1]
    dz = P[2] - p[2]
    d2 = dx * dx + dy * dy + dz * dz
    ra = prm[P_RSPOOL]
    free = math.sqrt(d2 - ra * ra) if d2 > ra * ra else 0.0
    S[S_FREE] = free
    S[S_PAID] = (W[nw - 1, W_LX] if nw > 0 else 0.0) + free
    # Snag: angle of the leaving rope to the spool plane, and contact with the housing.
    bn = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    d = math.sqrt(d2)
    if d > 1e-12 and bn > 1e-12:
        ab = (dx * b[0] + dy * b[1] + dz * b[2]) / bn  # along B [m]
        sin_e = ab / d
        S[S_ELEV] = math.degrees(math.asin(max(-1.0, min(1.0, sin_e))))
        radial = math.sqrt(max(d2 - ab * ab, 0.0))
        arm = False
        off = prm[P_HOFF]
        if -ab > off:  # the rope reaches behind the spool plane
            rad_at = ra + (radial - ra) * off / (-ab)
            arm = rad_at < prm[P_HRAD] + prm[P_RROPE]
        S[S_ARM] = 1.0 if arm else 0.0
        S[S_SNAG] = 1.0 if (abs(sin_e) > prm[P_SNAG_SIN] or arm) else 0.0
    else:
        S[S_ELEV] = 0.0
        S[S_ARM] = 0.0
        S[S_SNAG] = 1.0 if d <= ra else 0.0
    return int(S[S_NEV])


@njit(cache=True, nogil=True)
def leave_velocity_kernel(p, pdot, G, W, IW, S, prm, out):  # pragma: no cover - compiled
    """Velocity [m/s] of the rope's leave point (``S[S_LEAVE]``) for a spool moving at pdot.

    The anchor does not move: 0. The exit point of the last wrap on rod i is
    ``X = c + r (cos a_x e1 + sin a_x e2) + h_x a`` with ``a_x = atan2(s_v, s_u) − s acos(r/ρ_s)``
    (the tangent from the spool centre (s_u, s_v, s_h) in the rod frame, see ``_update_last``),
    so ``ȧ_x = (s_u ṡ_v − s_v ṡ_u)/ρ_s² − s r ρ̇_s / (ρ_s l_out)``, ``l_out = √(ρ_s² − r²)``.
    Along the axis, rope being laid (φ̇ = s ȧ_x > 0) climbs with the laid slope ψ:
    ``ḣ_x = r ψ φ̇``; a wrap that is not being laid keeps its height (the friction slide of a
    wrap along the rod is a rare, sudden event and is left out). Used by the rope-plane spool
    orientation for the feed-forward Ḃ_d (:mod:`ropewind.winding.rope_plane`).
    """
    nw = int(S[S_NW])
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if nw == 0:
        return
    j = nw - 1
    i = IW[j]
    r = G[i, G_R]
    su, sv, _ = _local(G, i, p[0], p[1], p[2])
    du = pdot[0] * G[i, G_E1] + pdot[1] * G[i, G_E1 + 1] + pdot[2] * G[i, G_E1 + 2]
    dv = pdot[0] * G[i, G_E2] + pdot[1] * G[i, G_E2 + 1] + pdot[2] * G[i, G_E2 + 2]
    rho2 = su * su + sv * sv
    if rho2 <= r * r * (1.0 + 1e-9):
        return  # the spool touches the rod: the tangent is degenerate
    rho = math.sqrt(rho2)
    l_out = math.sqrt(rho2 - r * r)
    s = W[j, W_SIGN]
    rho_dot = (su * du + sv * dv) / rho
    ax_dot = (su * dv - sv * du) / rho2 - s * r * rho_dot / (rho * l_out)
    phi_dot = s * ax_dot
    hx_dot = r * W[j, W_PSI] * phi_dot if phi_dot > 0.0 else 0.0
    cx = math.cos(W[j, W_AX])
    sx = math.sin(W[j, W_AX])
    for k in range(3):
        tang = -sx * G[i, G_E1 + k] + cx * G[i, G_E2 + k]
        out[k] = r * ax_dot * tang + hx_dot * G[i, G_AXIS + k]


@njit(cache=True, nogil=True)
def leave_point_view(S):  # pragma: no cover - compiled
    """The tracker's leave point (3,) as a view of its scalar state S (for compiled callers)."""
    return S[S_LEAVE : S_LEAVE + 3]


@njit(cache=True, nogil=True)
def run_tracker_kernel(
    t, P, B, G, W, IW, S, prm, EV, wrapdeg,
    o_wrap, o_free, o_paid, o_leave, o_elev, o_snag, o_arm, o_last, o_ev,
):  # fmt: skip
    """The tracker over K samples (t (K,), spool centres P (K, 3), axes B (K, 3)): writes the
    per-sample outputs o_* and the events into o_ev (rows beyond its size are counted, not
    written); returns (#events, the sample of a stack overflow or −1)."""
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
        o_free[k] = S[S_FREE]
        o_paid[k] = S[S_PAID]
        o_leave[k, 0] = S[S_LEAVE]
        o_leave[k, 1] = S[S_LEAVE + 1]
        o_leave[k, 2] = S[S_LEAVE + 2]
        o_elev[k] = S[S_ELEV]
        o_snag[k] = S[S_SNAG] > 0.5
        o_arm[k] = S[S_ARM] > 0.5
        nw = int(S[S_NW])
        o_last[k] = IW[nw - 1] if nw > 0 else -1
        if S[S_ERR] > 0.5:
            return n_ev, k
    return n_ev, -1
