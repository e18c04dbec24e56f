"""Compiled kernels of the spool orientation: the only implementation of Eq. (4.13)-(4.18),
(4.20) and the B_d rate limit (the math and its corrections: :mod:`ropewind.winding.spool`).

The plain functions of :mod:`ropewind.winding.spool` and :class:`~ropewind.winding.spool.
SpoolOrientation` call these; the path follower's fused step calls :func:`spool_step_kernel`,
:func:`spool_outputs` and :func:`spool_axis_error_kernel` itself. The state ``sp`` of a
:class:`~ropewind.winding.spool.SpoolOrientation` is one float64 array, its parts at the
offsets ``SP_*`` that follow from its declaration :data:`SPOOL_STATE`. Allocation-free.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.frames.frenet_serret import FS_FRAME, fs_step
from ropewind.frames.parallel_transport import pt_frame_kernel
from ropewind.layout import Layout
from ropewind.path.spline_table import spline_eval
from ropewind.winding.rope_plane import (
    rope_plane_on,
    rope_plane_outputs,
    rope_plane_step_kernel,
)

__all__ = [
    "P_AXIS_TOL",
    "PROJECTION_TOL",
    "ANTIPARALLEL_TOL",
    "SPOOL_STATE",
    "SP_SIZE",
    "radial_kernel",
    "modify_kernel",
    "axis_error_kernel",
    "spool_finish_kernel",
    "spool_frame_kernel",
    "spool_rope_finish_kernel",
    "spool_step_kernel",
    "spool_run_kernel",
    "spool_outputs",
    "spool_axis_error_kernel",
    "point_on_axis_error",
]

#: Minimum distance [m] of the path point from the base z axis; r (4.13) is undefined below.
P_AXIS_TOL = 1e-9
#: Minimum length of the r-z projection (4.16a) of the unit spool vector; below: B_d = -z.
PROJECTION_TOL = 1e-9
#: ``|B x B_d|`` below this with ``B . B_d < 0``: antiparallel case of (4.20).
ANTIPARALLEL_TOL = 1e-12


SPOOL_STATE = Layout(
    "spool orientation state",  # sp of a SpoolOrientation
    tan_alpha=(1,),  # tan(alpha), alpha the inclination of Eq. (4.17)
    rate_limit_on=(1,),  # 1.0: the B_d rate limit is on
    max_turn=(1,),  # largest turn of B_d per step [rad]
    r_phi=(3,),  # (r_x, r_y, phi) of the last step (rate limit)
    n_limited=(1,),  # steps since reset with a rate-limited B_d
    B=(3,),  # raw spool vector of the last step
    B_d=(3,),  # B_d of the last step
    p=(3,),  # sigma(theta*) of the last step [m]
    B_d_out=(3,),  # output buffer of step_at
    e_r_out=(3,),  # output buffer of axis_error_at
    pt_scratch=(9,),  # the PT frame of a step (no allocation in the hot path)
)
"""The state of a :class:`~ropewind.winding.spool.SpoolOrientation`: one float64 array."""
# Its offsets as module-level ints (numba folds them into the kernels).
SP_TAN_A = SPOOL_STATE.offset("tan_alpha")
SP_LIM = SPOOL_STATE.offset("rate_limit_on")
SP_MAXA = SPOOL_STATE.offset("max_turn")
SP_RPHI = SPOOL_STATE.offset("r_phi")
SP_NLIM = SPOOL_STATE.offset("n_limited")
SP_B = SPOOL_STATE.offset("B")
SP_BD = SPOOL_STATE.offset("B_d")
SP_P = SPOOL_STATE.offset("p")
SP_BD_OUT = SPOOL_STATE.offset("B_d_out")
SP_ER_OUT = SPOOL_STATE.offset("e_r_out")
SP_R_SCR = SPOOL_STATE.offset("pt_scratch")
SP_SIZE = SPOOL_STATE.size()


@njit(cache=True, nogil=True)
def radial_kernel(px, py):  # pragma: no cover - compiled
    """(rho, r_x, r_y) of Eq. (4.13), rho = |(p_x, p_y)|; r_z = 0. r is undefined (and the
    caller raises) if rho < P_AXIS_TOL."""
    rho = math.sqrt(px * px + py * py)
    if not rho >= P_AXIS_TOL:
        return rho, 0.0, 0.0
    return rho, px / rho, py / rho


@njit(cache=True, nogil=True)
def modify_kernel(bx, by, bz, px, py, tan_alpha):  # pragma: no cover - compiled
    """Modified unit spool vector B_d (§4.5.3) from a unit B and the point p:
    ``(ok, B_d)``; ok is False (B_d undefined) if p lies on the base z axis."""
    rho, rx, ry = radial_kernel(px, py)  # Eq. (4.13)
    if not rho >= P_AXIS_TOL:
        return False, 0.0, 0.0, -1.0
    # Eq. (4.15): kappa = z x r = (-r_y, r_x, 0); Eq. (4.16a) removes the kappa component, leaving
    # B_p = b_r r + b_z z  (r, z, kappa orthonormal)
    br = bx * rx + by * ry
    n = math.sqrt(br * br + bz * bz)
    if n < PROJECTION_TOL:
        return True, 0.0, 0.0, -1.0  # B parallel to kappa: documented fallback -z
    br, bz = br / n, bz / n  # Eq. (4.16b)
    if bz > 0.0:
        bz = -bz  # range between -z and r: reverse a positive z-component
    # Eq. (4.17a) corrected (see module docstring): B_z <= -tan(alpha) |b_r|, then (4.17b)
    lim = -tan_alpha * abs(br)
    if bz > lim:
        bz = lim
        n = math.sqrt(br * br + bz * bz)
        br, bz = br / n, bz / n
    if br < 0.0:
        br = -br  # Eq. (4.18a): B_r = B - 2 r r^T B (reflection through the kappa-z plane)
    return True, br * rx, br * ry, bz


@njit(cache=True, nogil=True)
def axis_error_kernel(bx, by, bz, dx, dy, dz):  # pragma: no cover - compiled
    """Spool axis error e_r for unit B (current) and B_d (desired). See
    :func:`spool_axis_error`."""
    c = bx * dx + by * dy + bz * dz
    # B_d x B  (the thesis' B x B_d with the sign reversed, see spool_axis_error)
    ux = dy * bz - dz * by
    uy = dz * bx - dx * bz
    uz = dx * by - dy * bx
    if c > 0.0:
        k = 1.0 / math.sqrt(2.0 * (1.0 + c))  # Eq. (4.20), well conditioned for c > 0
        return (k * ux, k * uy, k * uz)
    s = math.sqrt(ux * ux + uy * uy + uz * uz)
    if s > ANTIPARALLEL_TOL:
        # Eq. (4.20) with |eps| = sqrt((1 - c)/2) = sin(phi/2) = |B - B_d|/2 computed from the
        # chord (no cancellation in 1 + c near the antiparallel case)
        ex, ey, ez = bx - dx, by - dy, bz - dz
        k = 0.5 * math.sqrt(ex * ex + ey * ey + ez * ez) / s
        return (k * ux, k * uy, k * uz)
    # antiparallel, c -> -1: (4.20) divides by zero. Rotate by 180 deg about an axis orthogonal
    # to B: the world axis least aligned with B crossed with B, normalised; |e_r| = 1.
    ax, ay, az = abs(bx), abs(by), abs(bz)
    if ax <= ay and ax <= az:
        ux, uy, uz = 0.0, bz, -by  # B x e_x
    elif ay <= az:
        ux, uy, uz = -bz, 0.0, bx  # B x e_y
    else:
        ux, uy, uz = by, -bx, 0.0  # B x e_z
    s = math.sqrt(ux * ux + uy * uy + uz * uz)
    return (ux / s, uy / s, uz / s)


@njit(cache=True, nogil=True)
def _limit_rate(sp, dx, dy, dz, px, py, limit):  # pragma: no cover - compiled
    """Rate limit of B_d (FS only): at most ``max_rate_rad_s * dt`` of rotation per step.

    After §4.5.3, B_d = cos(phi) r - sin(phi) z with r = r(p) and the elevation phi in
    [alpha, pi/2]: phi is its only degree of freedom. The limit acts on phi, so B_d stays
    exactly in the r-z plane of the current point (Eq. 4.19 needs B_d orthogonal to kappa)
    and in the allowed range. The turn of r itself (path driven, ~v / |p_xy|) is counted:
    |dphi| <= sqrt(delta_max² - (cos(phi) dpsi)²). ``limit`` False: only record phi (reset).
    """
    rho = math.hypot(px, py)
    rx, ry = px / rho, py / rho
    dr = math.hypot(dx, dy)  # = cos(phi) >= 0
    phi = math.atan2(-dz, dr)
    prx, pry, phi_prev = sp[SP_RPHI], sp[SP_RPHI + 1], sp[SP_RPHI + 2]
    sp[SP_RPHI], sp[SP_RPHI + 1], sp[SP_RPHI + 2] = rx, ry, phi
    if not limit:
        return dx, dy, dz
    dphi = phi - phi_prev
    dpsi = math.atan2(abs(prx * ry - pry * rx), prx * rx + pry * ry)
    c = math.cos(phi_prev) * dpsi
    allowed = math.sqrt(max(sp[SP_MAXA] * sp[SP_MAXA] - c * c, 0.0))
    if abs(dphi) <= allowed:
        return dx, dy, dz
    phi = phi_prev + math.copysign(allowed, dphi)
    sp[SP_RPHI + 2] = phi
    sp[SP_NLIM] += 1.0
    cp = math.cos(phi)
    return cp * rx, cp * ry, -math.sin(phi)


@njit(cache=True, nogil=True)
def spool_finish_kernel(sp, bx, by, bz, px, py, pz, limit):  # pragma: no cover - compiled
    """B_d from the frame's spool vector B and the path point p (§4.5.3, then the rate limit);
    records B, p, B_d in the state. False: p on the base z axis (the caller raises)."""
    sp[SP_B], sp[SP_B + 1], sp[SP_B + 2] = bx, by, bz
    sp[SP_P], sp[SP_P + 1], sp[SP_P + 2] = px, py, pz
    ok, dx, dy, dz = modify_kernel(bx, by, bz, px, py, sp[SP_TAN_A])
    if not ok:
        return False
    if sp[SP_LIM] != 0.0:
        dx, dy, dz = _limit_rate(sp, dx, dy, dz, px, py, limit)
    sp[SP_BD], sp[SP_BD + 1], sp[SP_BD + 2] = dx, dy, dz
    sp[SP_BD_OUT], sp[SP_BD_OUT + 1], sp[SP_BD_OUT + 2] = dx, dy, dz
    return True


@njit(cache=True, nogil=True)
def spool_frame_kernel(fs_state, pt_tab, sp, theta, d):  # pragma: no cover - compiled
    """The frame's spool vector B (third column) at theta*: the FS generator's step
    (:func:`~ropewind.frames.frenet_serret.fs_step`) if ``fs_state`` is not empty, else the PT
    frame at theta (:func:`~ropewind.frames.parallel_transport.pt_frame_kernel`, into the
    scratch of the spool state sp), from the curve derivatives d (4, 3) at theta*."""
    if fs_state.shape[0] > 0:
        fs_step(fs_state, d)
        k = FS_FRAME
        return fs_state[k + 2], fs_state[k + 5], fs_state[k + 8]
    R = sp[SP_R_SCR : SP_R_SCR + 9].reshape((3, 3))
    pt_frame_kernel(pt_tab, theta, d, R)
    return R[0, 2], R[1, 2], R[2, 2]


@njit(cache=True, nogil=True)
def spool_rope_finish_kernel(sp, rp, arena, bx, by, bz, d, t, p, pdot, b):  # pragma: no cover
    """B_d of the rope-plane law (:mod:`ropewind.winding.rope_plane`) from the frame's B, the
    path point ``d[0]`` and the spool (centre p, velocity pdot, axis b); records B, sigma, B_d."""
    rope_plane_step_kernel(rp, arena, t, bx, by, bz, d, p, pdot, b)
    sp[SP_B], sp[SP_B + 1], sp[SP_B + 2] = bx, by, bz
    sp[SP_P], sp[SP_P + 1], sp[SP_P + 2] = d[0, 0], d[0, 1], d[0, 2]
    bd = rope_plane_outputs(rp)[0]
    for i in range(3):
        sp[SP_BD + i] = bd[i]
        sp[SP_BD_OUT + i] = bd[i]


@njit(cache=True, nogil=True)
def spool_step_kernel(fs_state, pt_tab, sp, rp, arena, theta, d, t, p, pdot, b):  # pragma: no cover
    """Hot path: the step of either frame and either law (arrays of
    :attr:`SpoolOrientation.kernel_state`): the frame's B (:func:`spool_frame_kernel`), then
    §4.5.3 as in the thesis (:func:`spool_finish_kernel`) or, if the rope plane (``rp``, its
    tracker's ``arena``) is on,
    :func:`spool_rope_finish_kernel` (which needs the spool centre p [m], its velocity pdot
    [m/s] and axis b, and steps the rope model at time t [s]). False: the thesis' law with p on
    the base z axis (the caller raises)."""
    bx, by, bz = spool_frame_kernel(fs_state, pt_tab, sp, theta, d)
    if rope_plane_on(rp):
        spool_rope_finish_kernel(sp, rp, arena, bx, by, bz, d, t, p, pdot, b)
        return True
    return spool_finish_kernel(sp, bx, by, bz, d[0, 0], d[0, 1], d[0, 2], True)


@njit(cache=True, nogil=True)
def spool_run_kernel(
    fs_state, pt_tab, sp, rp, arena, table, th, inv_dt, P, B, Bd
):  # pragma: no cover
    """Batch form of the steps after a reset (``SpoolOrientation.run`` on a tabulated curve, in
    one compiled call): for k = 1 .. M-1 the curve's derivatives at th[k] (:func:`spline_eval`
    of ``table``) and :func:`spool_step_kernel`, with exactly the arguments the Python loop
    passes (rope plane: the spool on the path, σ(ϑ), moving at σ′ (ϑ_k − ϑ_{k−1})·inv_dt, its
    axis the previous B_d, at time k / inv_dt; thesis law: at rest, t = 0), so the samples are
    bit for bit the loop's. Fills rows 1.. of P, B, Bd (M, 3); returns -1, or the index of the
    first sample whose path point lies on the base z axis (thesis law; the caller raises)."""
    d = np.empty((4, 3))
    pdot = np.zeros(3)
    b = np.empty(3)
    rope = rope_plane_on(rp)
    for k in range(1, th.size):
        spline_eval(table, th[k], d)
        if rope:
            s = (th[k] - th[k - 1]) * inv_dt
            for i in range(3):
                pdot[i] = d[1, i] * s
                b[i] = Bd[k - 1, i]
            spool_step_kernel(fs_state, pt_tab, sp, rp, arena, th[k], d, float(k) / inv_dt,
                              d[0], pdot, b)  # fmt: skip
        else:
            for i in range(3):
                pdot[i] = 0.0
                b[i] = sp[SP_BD + i]
            if not spool_step_kernel(fs_state, pt_tab, sp, rp, arena, th[k], d, 0.0, d[0],
                                     pdot, b):  # fmt: skip
                return k
        for i in range(3):
            Bd[k, i] = sp[SP_BD_OUT + i]
            B[k, i] = sp[SP_B + i]
            P[k, i] = sp[SP_P + i]
    return -1


@njit(cache=True, nogil=True)
def spool_outputs(sp):  # pragma: no cover - compiled
    """Views of B_d of the last step and of the last e_r in the state (for compiled callers:
    what :meth:`SpoolOrientation.step_at` and :meth:`~SpoolOrientation.axis_error_at`
    return)."""
    return sp[SP_BD_OUT : SP_BD_OUT + 3], sp[SP_ER_OUT : SP_ER_OUT + 3]


@njit(cache=True, nogil=True)
def spool_axis_error_kernel(B, sp):  # pragma: no cover - compiled
    """Hot path: e_r between the current axis B (3,) and the last B_d into the state."""
    bx, by, bz = B[0], B[1], B[2]
    n = math.sqrt(bx * bx + by * by + bz * bz)
    dx, dy, dz = sp[SP_BD], sp[SP_BD + 1], sp[SP_BD + 2]
    m = math.sqrt(dx * dx + dy * dy + dz * dz)
    e = axis_error_kernel(bx / n, by / n, bz / n, dx / m, dy / m, dz / m)
    sp[SP_ER_OUT], sp[SP_ER_OUT + 1], sp[SP_ER_OUT + 2] = e


def point_on_axis_error(px: float, py: float) -> InvalidInputError:
    """The error for a point p = (px, py, .) [m] on the base z axis, where r of Eq. (4.13) is
    undefined (the kernels return False there; their callers raise this)."""
    rho = math.sqrt(px * px + py * py)
    return InvalidInputError(
        f"point p = ({px:.6g}, {py:.6g}, .) [m] lies on the base z axis (distance "
        f"{rho:.3g} m < {P_AXIS_TOL:g} m): the radial vector r of Eq. (4.13) is undefined"
    )
