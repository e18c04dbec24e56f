"""Frenet-Serret frame with the thesis' three repairs, thesis §4.5.1, Eq. (4.2)-(4.11).

Column order of every frame matrix: ``(T, N, B)`` - unit tangent, principal normal, binormal
(Eq. 4.2); B is the spool vector.

The raw frame (Eq. 4.2a, 4.6, 4.2c) is undefined on straight pieces and flips at inflection
points, and the osculating plane can jump. The repairs depend on the history, so the frame is
produced by a stateful :class:`FrenetSerretGenerator` stepped along theta* (the controller calls
:meth:`~FrenetSerretGenerator.step` once per sample). :func:`frenet_serret` gives the frames at
any array of parameters: it runs the generator densely (``dt`` apart at a path speed, as the
controller does) and reports the frames at the requested parameters, so the result does not
depend on how the parameters are spaced.

Repairs (thresholds in :class:`FrenetSerretParams`):

1. **Hold** where the curvature vanishes: if ``kappa = |sigma' x sigma''| / |sigma'|^3 <
   min_curvature`` [1/m] (default ``1e-6 / curve.length``, i.e. relative to the path length:
   a radius of curvature a million path lengths is "straight"), N is undefined and the previous N
   is kept (re-orthogonalised against the current tangent, which on a straight piece is the same
   tangent, so the whole previous frame is held). At :meth:`~FrenetSerretGenerator.reset` on a
   straight piece there is no previous frame: the generator looks ahead along the curve for the
   first point with curvature and uses its N (so a straight start blends into the first arc
   without a jump); on a curve with no curvature at all the default normal
   ``(T x z)/|T x z|`` is used (as for the parallel transport frame).
2. **Flip** at inflection points: if ``|N_k - N_{k-1}| > flip_threshold`` the sign of N is
   reversed. The default ``sqrt(2)`` means "N turned by more than 90 deg in one step", which a
   sign flip (180 deg) always exceeds and a resolved smooth rotation never does.
3. **Smooth** jumps of the osculating plane by quaternion integration (Eq. 4.7-4.11). A *jump*
   is a step in which the repaired raw frame rotates by more than ``jump_angle_rad`` (default
   0.05 rad: at 1 kHz this is a frame rate of 50 rad/s, far above the ~1 rad/s of smooth winding
   paths). At a jump the output frame
   stays where it was, and the error quaternion ``Delta Q = Q_a (x) Q_b^{-1}`` between the output
   (Q_a) and the raw frame (Q_b) (Eq. 4.7) is driven to the identity by ``omega = -k_q
   Delta eps`` (Eq. 4.9, **sign fixed**, see below), ``Qdot = 1/2 {0, omega} (x) Q_a`` (4.10),
   ``Q_k = Q_{k-1} + T_s Qdot`` and normalisation (4.11). Between jumps the output also follows
   the raw frame's own rotation (feed-forward), so that after a jump only the jump part decays
   and on jump-free paths the output *is* the raw frame (no lag). The error angle phi then obeys
   ``dphi/dt = -k_q sin(phi/2)``, i.e. ``tan(phi/4) = tan(phi_0/4) exp(-k_q t / 2)``: for small
   errors the angle decays exponentially with rate ``k_q / 2`` (the vector part of a unit
   quaternion is ``sin(phi/2)``, half the angle). Quaternion signs are kept continuous (the raw
   quaternion takes the sign nearest to the previous one; the error is taken with scalar part
   >= 0, the short way round).

**Sign of Eq. (4.7)/(4.9).** With ``Delta Q = Q_a (x) Q_b^{-1}`` the rotation ``Delta R = R_a
R_b^T`` carries b onto a, so its vector part points along the axis *from Q_b to Q_a*; the
printed ``omega = +k_q Delta eps`` in (4.10) (world-frame angular velocity) therefore turns Q_a
*away* from Q_b and diverges (``dphi/dt = +k_q sin(phi/2)``). The same error definition is used
correctly in Eq. (3.61)/(3.59), where the control law carries the minus sign. We use
``omega = -k_q Delta eps``; ``tests/frames/test_frenet_serret.py`` shows the printed sign
diverging and the fixed one converging.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.frames.common import (
    as_derivs,
    check_curve,
    check_theta,
    check_thetas,
    default_normal,
)
from ropewind.layout import Layout
from ropewind.rotations import quat_from_matrix_f, quat_multiply_f, quat_to_matrix_f

__all__ = ["FrenetSerretParams", "FrenetSerretGenerator", "frenet_serret", "DEFAULT_PATH_SPEED_M_S"]

#: Below this error-quaternion vector norm the smoothing transient is over (angle < 2e-10 rad)
#: and the output snaps to the raw frame.
_SMOOTHING_DONE = 1e-10

#: Path speed [m/s] of the dense run behind :func:`frenet_serret`, the speed at which the
#: controller steps the generator on most of the path: it is the scenario's default maximum path
#: speed ``motion.v_max_m_s`` (``sim.config.MotionConfig`` declares its default as this).
DEFAULT_PATH_SPEED_M_S = 0.07
#: Most generator steps one :func:`frenet_serret` call runs (about 20 s of Python at ~2 us/step);
#: beyond it the call refuses instead of running for minutes.
MAX_DENSE_STEPS = 10_000_000

# ---------------------------------------------------------------------------------------------
# compiled kernels: the generator step (raw frame, hold, flip, smoothing, rate limit)
# ---------------------------------------------------------------------------------------------
# State of a FrenetSerretGenerator: one float64 array, declared once.
FS_STATE = Layout(
    "Frenet-Serret generator state",
    # parameters (set once)
    min_curvature=(1,),  # [1/m]
    flip_threshold_sq=(1,),
    cos_half_jump=(1,),  # cos(jump_angle_rad / 2)
    half_kq_dt=(1,),  # k_q dt / 2
    rate_limit_on=(1,),  # 1.0 if max_rate_rad_s is set
    max_step_angle=(1,),  # largest B turn per step [rad]
    max_step_chord_sq=(1,),  # its chord^2 4 sin^2(angle / 2)
    # history
    normal=(3,),  # N of the last step (hold / flip history)
    normal_sign=(1,),  # sign applied to the Eq. (4.6) normal (flipped at inflection points)
    raw_quat=(4,),  # quaternion of the last raw frame (sign continuous)
    error_quat=(4,),  # error quaternion output (x) raw^-1 of the smoothing
    smoothing=(1,),  # 1.0 while smoothing
    frame=(9,),  # output frame, row-major
    raw_frame=(9,),  # raw frame (hold and flip repairs), row-major
    ready=(1,),  # 1.0 after reset
    # counters since reset
    n_holds=(1,),
    n_flips=(1,),
    n_jumps=(1,),
    n_fast=(1,),
    n_limited=(1,),
    position=(3,),  # sigma(theta) of the last step
)
_o = FS_STATE.offset
_KMIN, _FLIP_SQ, _COS_HALF_JUMP = _o("min_curvature"), _o("flip_threshold_sq"), _o("cos_half_jump")
_HALF_KDT, _LIMIT = _o("half_kq_dt"), _o("rate_limit_on")
_MAX_ANGLE, _CHORD2 = _o("max_step_angle"), _o("max_step_chord_sq")
_N, _SIGN, _Q, _E = _o("normal"), _o("normal_sign"), _o("raw_quat"), _o("error_quat")
_ACTIVE, _R, _RRAW, _READY = _o("smoothing"), _o("frame"), _o("raw_frame"), _o("ready")
_NHOLDS, _NFLIPS, _NJUMPS = _o("n_holds"), _o("n_flips"), _o("n_jumps")
_NFAST, _NLIMITED, _POS = _o("n_fast"), _o("n_limited"), _o("position")
FS_STATE_SIZE = FS_STATE.size()
FS_FRAME = _R  # offset of the output frame in the state (for the compiled spool step)


@njit(cache=True, nogil=True)
def fs_normal(s1x, s1y, s1z, s2x, s2y, s2z, kmin):  # pragma: no cover - compiled
    """Eq. (4.6) principal normal from sigma', sigma'': ``(ok, N_x, N_y, N_z)``; ``ok`` is
    False (N undefined) if the curvature ``|sigma' x sigma''| / |sigma'|^3 < kmin``."""
    n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
    # c = sigma' x sigma''
    cx = s1y * s2z - s1z * s2y
    cy = s1z * s2x - s1x * s2z
    cz = s1x * s2y - s1y * s2x
    nc = math.sqrt(cx * cx + cy * cy + cz * cz)
    if nc < kmin * n1 * n1 * n1:
        return (False, 0.0, 0.0, 0.0)
    # Eq. (4.6): N = sigma' x (sigma'' x sigma') / (|sigma'| |sigma'' x sigma'|)
    #              = (sigma' x sigma'') x sigma' / (|sigma'| |sigma' x sigma''|)
    k = 1.0 / (nc * n1)
    return (True, (cy * s1z - cz * s1y) * k, (cz * s1x - cx * s1z) * k, (cx * s1y - cy * s1x) * k)


@njit(cache=True, nogil=True)
def fs_orthonormalise(nx, ny, nz, tx, ty, tz):  # pragma: no cover - compiled
    """N made orthogonal to the unit tangent t and normalised (default normal if ~parallel)."""
    d = nx * tx + ny * ty + nz * tz
    nx, ny, nz = nx - d * tx, ny - d * ty, nz - d * tz
    s = math.sqrt(nx * nx + ny * ny + nz * nz)
    if s < 1e-9:
        return default_normal(tx, ty, tz)
    return (nx / s, ny / s, nz / s)


@njit(cache=True, nogil=True)
def _fs_raw_step(st, d):  # pragma: no cover - compiled
    """Raw frame with the hold and flip repairs from the curve derivatives d (4, 3); updates
    the N history. Returns the frame row-major (9 floats)."""
    st[_POS], st[_POS + 1], st[_POS + 2] = d[0, 0], d[0, 1], d[0, 2]
    s1x, s1y, s1z = d[1, 0], d[1, 1], d[1, 2]
    n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
    tx, ty, tz = s1x / n1, s1y / n1, s1z / n1  # Eq. (4.2a)
    ok, mx, my, mz = fs_normal(s1x, s1y, s1z, d[2, 0], d[2, 1], d[2, 2], st[_KMIN])
    if not ok:
        # repair 1: curvature vanishes -> hold the previous frame
        nx, ny, nz = fs_orthonormalise(st[_N], st[_N + 1], st[_N + 2], tx, ty, tz)
        st[_NHOLDS] += 1.0
    else:
        sg = st[_SIGN]
        nx, ny, nz = sg * mx, sg * my, sg * mz
        ex, ey, ez = nx - st[_N], ny - st[_N + 1], nz - st[_N + 2]
        if ex * ex + ey * ey + ez * ez > st[_FLIP_SQ]:
            # repair 2: inflection point -> reverse N (and keep it reversed afterwards)
            nx, ny, nz = -nx, -ny, -nz
            st[_SIGN] = -sg
            st[_NFLIPS] += 1.0
    st[_N], st[_N + 1], st[_N + 2] = nx, ny, nz
    # Eq. (4.2c): B = T x N
    bx, by, bz = ty * nz - tz * ny, tz * nx - tx * nz, tx * ny - ty * nx
    return (tx, nx, bx, ty, ny, by, tz, nz, bz)


@njit(cache=True, nogil=True)
def _fs_store(st, k, R):  # pragma: no cover - compiled
    for i in range(9):
        st[k + i] = R[i]


@njit(cache=True, nogil=True)
def fs_start(st, d):  # pragma: no cover - compiled
    """Initial frame of a reset (N history already set): no transient, counters cleared."""
    R = _fs_raw_step(st, d)
    st[_NHOLDS] = 0.0
    st[_NFLIPS] = 0.0
    st[_Q], st[_Q + 1], st[_Q + 2], st[_Q + 3] = quat_from_matrix_f(
        R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8]
    )
    _fs_store(st, _R, R)
    _fs_store(st, _RRAW, R)
    st[_READY] = 1.0


@njit(cache=True, nogil=True)
def fs_step(st, d):  # pragma: no cover - compiled
    """One generator step from the curve derivatives d (4, 3) at theta*: the output frame
    into ``st[_R:_R + 9]`` (row-major). Repairs 1-3 and the rate limit (module docstring)."""
    R = _fs_raw_step(st, d)
    # change of the raw spool vector B (third column) in this step, for the rate criterion
    ex, ey, ez = R[2] - st[_RRAW + 2], R[5] - st[_RRAW + 5], R[8] - st[_RRAW + 8]
    _fs_store(st, _RRAW, R)
    q0, q1, q2, q3 = quat_from_matrix_f(R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8])
    p0, p1, p2, p3 = st[_Q], st[_Q + 1], st[_Q + 2], st[_Q + 3]
    dot = q0 * p0 + q1 * p1 + q2 * p2 + q3 * p3
    if dot < 0.0:  # sign continuity: q and -q are the same rotation
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
        dot = -dot
    st[_Q], st[_Q + 1], st[_Q + 2], st[_Q + 3] = q0, q1, q2, q3
    limit = st[_LIMIT] != 0.0
    jump = dot < st[_COS_HALF_JUMP]
    if jump:
        st[_NJUMPS] += 1.0
    elif limit:
        # rate criterion: the raw spool vector B turned faster than max_rate_rad_s in this step
        # (chord |B_k - B_{k-1}| > 2 sin(max_rate dt / 2))
        if ex * ex + ey * ey + ez * ez > st[_CHORD2]:
            jump = True
            st[_NFAST] += 1.0
    if jump:
        # repair 3: a jump of the osculating plane. Keep the output where it was:
        # Q_out = E_new (x) q = E (x) q_prev  ->  E_new = E (x) q_prev (x) q^{-1}
        e0, e1, e2, e3 = quat_multiply_f(st[_E], st[_E + 1], st[_E + 2], st[_E + 3], p0, p1, p2, p3)
        st[_E], st[_E + 1], st[_E + 2], st[_E + 3] = quat_multiply_f(
            e0, e1, e2, e3, q0, -q1, -q2, -q3
        )
        st[_ACTIVE] = 1.0
    if st[_ACTIVE] == 0.0:
        _fs_store(st, _R, R)
        return
    # Eq. (4.7): Delta Q = Q_a (x) Q_b^{-1} with Q_a = E (x) q (output), Q_b = q (raw): = E
    w, x, y, z = st[_E], st[_E + 1], st[_E + 2], st[_E + 3]
    if w < 0.0:  # shortest way round
        w, x, y, z = -w, -x, -y, -z
    # Eq. (4.9) with the sign FIXED: omega = -k_q Delta eps (the printed + diverges).
    # Eq. (4.10): Qdot = 1/2 {0, omega} (x) Q; in terms of E (feed-forward of the raw
    # rotation removed): Edot = 1/2 {0, omega} (x) E = 1/2 k_q {|eps|^2, -w eps}.
    # Eq. (4.11): E_k = E_{k-1} + T_s Edot, then normalise.
    h = st[_HALF_KDT]
    ee = x * x + y * y + z * z
    f = 1.0 - h * w
    w = w + h * ee
    x, y, z = x * f, y * f, z * f
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    if x * x + y * y + z * z < _SMOOTHING_DONE * _SMOOTHING_DONE:
        st[_E], st[_E + 1], st[_E + 2], st[_E + 3] = 1.0, 0.0, 0.0, 0.0
        st[_ACTIVE] = 0.0
        _fs_store(st, _R, R)
        return
    ow, ox, oy, oz = quat_multiply_f(w, x, y, z, q0, q1, q2, q3)
    if limit:
        # rate limit of the output spool vector: B_out may turn by at most max_rate dt per
        # step. If the candidate turns further, rotate it back about B_prev x B_cand (a
        # rotation orthogonal to B: the rotation about B is left as it is) onto the circle
        # of angle max_rate dt around B_prev; the error E keeps the difference and is
        # integrated away by (4.9)-(4.11) in the following steps.
        px, py, pz = st[_R + 2], st[_R + 5], st[_R + 8]
        # third column of quat_to_matrix_f(qo): the candidate B
        cx = 2.0 * (ox * oz + ow * oy)
        cy = 2.0 * (oy * oz - ow * ox)
        cz = 1.0 - 2.0 * (ox * ox + oy * oy)
        ex, ey, ez = cx - px, cy - py, cz - pz
        if ex * ex + ey * ey + ez * ez > st[_CHORD2]:
            ax, ay, az = py * cz - pz * cy, pz * cx - px * cz, px * cy - py * cx
            sn = math.sqrt(ax * ax + ay * ay + az * az)
            if sn < 1e-12:  # candidate opposite to B_prev: turn about the previous T
                ax, ay, az, sn = st[_R], st[_R + 3], st[_R + 6], 1.0
            excess = math.atan2(sn, px * cx + py * cy + pz * cz) - st[_MAX_ANGLE]
            hs = -math.sin(0.5 * excess) / sn
            w, x, y, z = quat_multiply_f(
                math.cos(0.5 * excess), hs * ax, hs * ay, hs * az, w, x, y, z
            )
            ow, ox, oy, oz = quat_multiply_f(w, x, y, z, q0, q1, q2, q3)
            st[_NLIMITED] += 1.0
    _fs_store(st, _R, quat_to_matrix_f(ow, ox, oy, oz))
    st[_E], st[_E + 1], st[_E + 2], st[_E + 3] = w, x, y, z


@njit(cache=True, nogil=True)
def fs_fraction_step(st, d, f, side):  # pragma: no cover - compiled
    """A step of ``f`` (in (0, 1]) sampling times from the state ``st`` into its copy ``side``.

    For the frame of a dense run at a parameter between two of its samples: the per-step
    quantities of the repairs scale with the time of the step (smoothing ``k_q f dt / 2``,
    jump angle ``f jump_angle_rad``, rate bound ``f max_rate dt``); the geometric ones (hold,
    flip) do not. ``st`` is left unchanged; the output frame is ``side[FS_FRAME:FS_FRAME + 9]``.
    """
    for i in range(st.size):
        side[i] = st[i]
    side[_HALF_KDT] = f * st[_HALF_KDT]
    side[_COS_HALF_JUMP] = math.cos(f * math.acos(st[_COS_HALF_JUMP]))
    a = f * st[_MAX_ANGLE]
    side[_MAX_ANGLE] = a
    side[_CHORD2] = 4.0 * math.sin(0.5 * a) ** 2
    fs_step(side, d)


@dataclass(frozen=True)
class FrenetSerretParams:
    """Parameters of the repaired Frenet-Serret frame.

    Attributes:
        k_q: gain of the jump smoothing, Eq. (4.9) [1/s] (> 0). The error angle decays as
            ``exp(-k_q t / 2)`` for small angles.
        dt: sampling time T_s of the integration, Eq. (4.11) [s] (> 0); the time between two
            calls of ``step``.
        min_curvature: curvature [1/m] below which N is undefined and the frame is held, or None
            for ``1e-6 / curve.length``.
        flip_threshold: threshold on ``|N_k - N_{k-1}|`` (dimensionless, in (0, 2)) above which N
            is reversed (inflection point).
        jump_angle_rad: rotation of the raw frame in one step [rad] above which the step counts
            as a jump of the osculating plane and is smoothed, in (0, pi].
        lookahead_samples: number of samples scanned ahead at reset on a straight start (>= 2).
        max_rate_rad_s: rate bound [rad/s] of the spool vector B (the binormal), or None (off,
            the thesis' behaviour). When set, (a) a step in which the *raw* B turns faster than
            this (by more than ``max_rate_rad_s * dt``) is treated as a jump (repair 3), so a
            fast but continuous turn of the osculating plane is smoothed by (4.9)-(4.11) like a
            jump, and (b) the *output* B never turns by more than ``max_rate_rad_s * dt`` per
            step. Only B is limited; the rotation about B (the tangent turning in the
            osculating plane) is free. Choose it below what the wrist can follow (e.g. 1 rad/s;
            ``SpoolOrientation`` uses 1 rad/s by default).
    """

    k_q: float = 5.0
    dt: float = 0.001
    min_curvature: float | None = None
    flip_threshold: float = math.sqrt(2.0)
    jump_angle_rad: float = 0.05
    lookahead_samples: int = 1000
    max_rate_rad_s: float | None = None

    def __post_init__(self) -> None:
        def positive(name: str, v: float) -> None:
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise InvalidInputError(f"FrenetSerretParams.{name} must be > 0, got {v!r}")

        positive("k_q", self.k_q)
        positive("dt", self.dt)
        if self.min_curvature is not None:
            positive("min_curvature", self.min_curvature)
        if not (0.0 < self.flip_threshold < 2.0):
            raise InvalidInputError(
                f"FrenetSerretParams.flip_threshold must lie in (0, 2), got {self.flip_threshold!r}"
            )
        if not (0.0 < self.jump_angle_rad <= math.pi):
            raise InvalidInputError(
                "FrenetSerretParams.jump_angle_rad must lie in (0, pi], "
                f"got {self.jump_angle_rad!r}"
            )
        if self.max_rate_rad_s is not None:
            positive("max_rate_rad_s", self.max_rate_rad_s)
        if int(self.lookahead_samples) != self.lookahead_samples or self.lookahead_samples < 2:
            raise InvalidInputError(
                "FrenetSerretParams.lookahead_samples must be an integer >= 2, "
                f"got {self.lookahead_samples!r}"
            )


def _counter(k: int, doc: str) -> property:
    """Read-only int view of the counter at index k of the generator state."""
    return property(lambda self: int(self._st[k]), doc=doc)


class FrenetSerretGenerator:
    """Stateful repaired Frenet-Serret frame (T, N, B), stepped along theta*.

    Setup: ``FrenetSerretGenerator(curve, k_q, dt, ...)``, then ``reset(theta0)``; then
    ``step(theta)`` once per controller sample (``dt`` apart). See the module docstring for the
    repairs and their thresholds.

    Args:
        curve: a Curve on [0, 1]; only the protocol is used (``curve.derivatives(theta)``).
        k_q: smoothing gain, Eq. (4.9) [1/s].
        dt: sampling time T_s [s].
        min_curvature: hold threshold [1/m] or None (``1e-6 / curve.length``).
        flip_threshold: inflection threshold on ``|N_k - N_{k-1}|``.
        jump_angle_rad: jump threshold [rad per step].
        max_rate_rad_s: rate bound of the spool vector B [rad/s] or None (off).
        params: a complete :class:`FrenetSerretParams` instead of the keyword arguments.

    Attributes:
        params: the parameters (frozen).
        n_holds: number of steps since reset that held the frame (no curvature).
        n_flips: number of sign reversals of N since reset (inflection points passed).
        n_jumps: number of smoothing transients started since reset (jumps detected).
        n_fast: steps since reset treated as jumps by the rate criterion (``max_rate_rad_s``).
        n_limited: steps since reset in which the output B was rate limited.
        last_position: sigma(theta) of the last step [m], 3 floats.
    """

    def __init__(
        self,
        curve: Any,
        k_q: float = 5.0,
        dt: float = 0.001,
        *,
        min_curvature: float | None = None,
        flip_threshold: float = math.sqrt(2.0),
        jump_angle_rad: float = 0.05,
        max_rate_rad_s: float | None = None,
        params: FrenetSerretParams | None = None,
    ) -> None:
        check_curve(curve)
        if params is None:
            params = FrenetSerretParams(
                k_q=k_q,
                dt=dt,
                min_curvature=min_curvature,
                flip_threshold=flip_threshold,
                jump_angle_rad=jump_angle_rad,
                max_rate_rad_s=max_rate_rad_s,
            )
        elif not isinstance(params, FrenetSerretParams):
            raise InvalidInputError(
                f"params must be FrenetSerretParams, got {type(params).__name__}"
            )
        self.params = params
        self.curve = curve
        kmin = (
            params.min_curvature if params.min_curvature is not None else 1e-6 / float(curve.length)
        )
        limit = params.max_rate_rad_s is not None
        max_step_angle = min(params.max_rate_rad_s * params.dt, math.pi) if limit else math.pi
        st = np.zeros(FS_STATE_SIZE)
        st[_KMIN] = kmin
        st[_FLIP_SQ] = params.flip_threshold**2
        st[_COS_HALF_JUMP] = math.cos(0.5 * params.jump_angle_rad)
        st[_HALF_KDT] = 0.5 * params.k_q * params.dt
        st[_LIMIT] = 1.0 if limit else 0.0
        st[_MAX_ANGLE] = max_step_angle
        st[_CHORD2] = 4.0 * math.sin(0.5 * max_step_angle) ** 2
        self._kmin = kmin
        self._st = st
        self._reset_state()

    def _reset_state(self) -> None:
        st = self._st
        st[_N:] = 0.0
        st[_SIGN] = 1.0
        st[_Q] = 1.0
        st[_E] = 1.0
        st[_R : _R + 9 : 4] = 1.0  # identity
        st[_RRAW : _RRAW + 9 : 4] = 1.0

    @property
    def state(self) -> np.ndarray:
        """The generator state, float64 array (``FS_STATE_SIZE``,) updated in place by the
        compiled :func:`fs_step` (layout: :data:`FS_STATE`)."""
        return self._st

    n_holds = _counter(_NHOLDS, "Steps since reset that held the frame (no curvature).")
    n_flips = _counter(_NFLIPS, "Sign reversals of N since reset (inflection points passed).")
    n_jumps = _counter(_NJUMPS, "Smoothing transients started since reset (jumps detected).")
    n_fast = _counter(_NFAST, "Steps since reset treated as jumps by the rate criterion.")
    n_limited = _counter(_NLIMITED, "Steps since reset in which the output B was rate limited.")

    @property
    def last_position(self) -> tuple[float, float, float]:
        """sigma(theta) of the last step [m], 3 floats."""
        return tuple(self._st[_POS : _POS + 3].tolist())

    def _derivs(self, theta: float) -> np.ndarray:
        return as_derivs(self.curve.derivatives(theta))

    # -- public ----------------------------------------------------------------------------------
    def reset(self, theta0: float) -> np.ndarray:
        """Start a new run at theta0 (no smoothing transient, counters cleared).

        Args:
            theta0: initial path parameter in [0, 1].

        Returns:
            The initial frame, shape (3, 3), columns (T, N, B).
        """
        th0 = check_theta(theta0)
        self._reset_state()
        d = self._derivs(th0)
        s1x, s1y, s1z = d[1].tolist()
        n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
        if not n1 > 0.0:
            raise InvalidInputError(f"curve is singular at theta = {th0} (sigma' = 0)")
        tx, ty, tz = s1x / n1, s1y / n1, s1z / n1
        ok, *N = fs_normal(*d[1].tolist(), *d[2].tolist(), self._kmin)
        if not ok:
            # straight start: look ahead for the first point with curvature
            for th in np.linspace(th0, 1.0, self.params.lookahead_samples)[1:].tolist():
                dd = self._derivs(th)
                ok, *N = fs_normal(*dd[1].tolist(), *dd[2].tolist(), self._kmin)
                if ok:
                    break
        if not ok:
            N = default_normal(tx, ty, tz)
        self._st[_N : _N + 3] = fs_orthonormalise(*N, tx, ty, tz)
        fs_start(self._st, d)
        return self.frame

    def step_tuple(self, theta: float) -> tuple[float, ...]:
        """Step: the repaired frame at theta as 9 floats, row-major.

        Args:
            theta: path parameter theta* in [0, 1] of this sample.

        Returns:
            ``R[0,0], R[0,1], ..., R[2,2]`` of the frame (columns T, N, B).
        """
        if self._st[_READY] == 0.0:
            raise InvalidInputError("FrenetSerretGenerator.step called before reset(theta0)")
        theta = float(theta)
        if not (0.0 <= theta <= 1.0):
            check_theta(theta)
        fs_step(self._st, self._derivs(theta))
        return tuple(self._st[_R : _R + 9].tolist())

    def step_at_tuple(self, theta: float, derivs: Any) -> tuple[float, ...]:
        """Like :meth:`step_tuple` but from given curve derivatives at theta.

        Same numbers as ``step_tuple(theta)`` (and the same state update); no validation.

        Args:
            theta: path parameter theta* in [0, 1] of this sample.
            derivs: sigma to sigma''' at theta [m] (4 rows): a float64 array of shape (4, 3)
                (e.g. ``ProjectionState.derivs``) or the same 12 floats as a row-major tuple.

        Returns:
            The frame (columns T, N, B) as 9 floats, row-major.
        """
        fs_step(self._st, as_derivs(derivs))
        return tuple(self._st[_R : _R + 9].tolist())

    def step(self, theta: float) -> np.ndarray:
        """Advance one sample and return the repaired frame at theta.

        Args:
            theta: path parameter theta* in [0, 1] of this sample (``dt`` after the last one).

        Returns:
            Rotation matrix, shape (3, 3), columns (T, N, B) in the base frame.

        Raises:
            InvalidInputError: if theta is outside [0, 1] or reset was not called.
        """
        return np.array(self.step_tuple(theta)).reshape(3, 3)

    @property
    def frame(self) -> np.ndarray:
        """The last output frame, shape (3, 3), columns (T, N, B)."""
        return self._st[_R : _R + 9].reshape(3, 3).copy()

    @property
    def raw_frame(self) -> np.ndarray:
        """The last raw frame (hold and flip repairs, no smoothing), shape (3, 3)."""
        return self._st[_RRAW : _RRAW + 9].reshape(3, 3).copy()

    @property
    def smoothing(self) -> bool:
        """True while a jump is being smoothed (output differs from the raw frame)."""
        return bool(self._st[_ACTIVE] != 0.0)

    @property
    def smoothing_angle(self) -> float:
        """Rotation angle [rad] between the output and the raw frame (0 when not smoothing)."""
        w, x, y, z = self._st[_E : _E + 4].tolist()
        return 2.0 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w))


def frenet_serret(
    curve: Any,
    thetas: Any,
    params: FrenetSerretParams | None = None,
    *,
    speed_m_s: float = DEFAULT_PATH_SPEED_M_S,
    **options: Any,
) -> np.ndarray:
    """Repaired Frenet-Serret frames at given parameters (batch form), on any sampling.

    The repairs are stateful and their thresholds are per controller step (a jump is a turn of
    more than ``jump_angle_rad`` in one ``dt``, smoothing decays with ``k_q`` per second, the
    rate bound is per second), so stepping the generator over a coarse ``thetas`` would treat
    samples far apart as ``dt`` apart and return other frames (on a helix with 161 samples,
    every step counts as a jump and the frames end up flipped). Instead this runs the
    generator as the controller does: ``reset(thetas[0])``, then steps ``dt`` apart while the
    path point moves at ``speed_m_s`` (``theta_{j+1} = theta_j + speed_m_s dt /
    |sigma'(theta_j)|``, the controller's ``theta* = eta_1 / |sigma'|`` at constant speed),
    up to ``thetas[-1]``. The frame at a requested theta between two steps of that run is one
    step of the fraction of ``dt`` from the step before (:func:`fs_fraction_step`). The
    frame at a theta therefore depends on ``thetas[0]``, theta, the parameters and the speed,
    never on the other entries of ``thetas``.

    To reproduce a controller run sample by sample (its own theta* sequence), step a
    :class:`FrenetSerretGenerator` with that sequence instead.

    Args:
        curve: a Curve on [0, 1], regular (``sigma' != 0``) on ``[thetas[0], thetas[-1]]``.
        thetas: path parameters in [0, 1], shape (M,), non-decreasing (any spacing).
        params: the generator's parameters, or None to build them from ``options``.
        speed_m_s: path speed of the dense run [m/s], > 0 (default: the default scenario's
            ``v_max_m_s``).
        **options: fields of :class:`FrenetSerretParams` (``k_q``, ``dt``, ``min_curvature``,
            ``flip_threshold``, ``jump_angle_rad``, ``lookahead_samples``, ``max_rate_rad_s``)
            when ``params`` is None.

    Returns:
        Frames, shape (M, 3, 3), columns (T, N, B).

    Raises:
        InvalidInputError: thetas not a non-decreasing array in [0, 1]; both ``params`` and
            ``options``, or an unknown option; ``speed_m_s`` not > 0; the curve singular on the
            way; more than :data:`MAX_DENSE_STEPS` steps needed.
    """
    th = check_thetas(thetas)
    if not (isinstance(speed_m_s, int | float) and math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise InvalidInputError(f"frenet_serret: speed_m_s must be > 0 [m/s], got {speed_m_s!r}")
    if params is None:
        try:
            params = FrenetSerretParams(**options)
        except TypeError as exc:
            raise InvalidInputError(
                f"frenet_serret: unknown option in {sorted(options)}; allowed: the fields of "
                f"FrenetSerretParams ({', '.join(FrenetSerretParams.__dataclass_fields__)})"
            ) from exc
    elif options:
        raise InvalidInputError(
            f"frenet_serret: give either params or options, not both (options {sorted(options)})"
        )
    gen = FrenetSerretGenerator(curve, params=params)
    step_s = speed_m_s * params.dt  # arc length per controller step [m]
    out = np.empty((th.size, 9))
    st, side = gen.state, np.empty(FS_STATE_SIZE)
    theta = float(th[0])
    gen.reset(theta)
    derivatives = curve.derivatives
    d = as_derivs(derivatives(theta))
    i, steps, thl = 0, 0, th.tolist()
    while True:
        s1x, s1y, s1z = d[1].tolist()
        speed = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)  # |sigma'| [m per unit theta]
        if not speed > 0.0:
            raise InvalidInputError(
                f"frenet_serret: curve is singular at theta = {theta} (sigma' = 0)"
            )
        theta_next = theta + step_s / speed
        while i < th.size and thl[i] < theta_next:
            if thl[i] == theta:
                out[i] = st[_R : _R + 9]
            else:
                f = (thl[i] - theta) / (theta_next - theta)
                fs_fraction_step(st, as_derivs(derivatives(thl[i])), f, side)
                out[i] = side[_R : _R + 9]
            i += 1
        if i == th.size:
            return out.reshape(-1, 3, 3)
        steps += 1
        if steps > MAX_DENSE_STEPS:
            raise InvalidInputError(
                f"frenet_serret: the dense run from theta = {thl[0]} to {thl[-1]} needs more than "
                f"{MAX_DENSE_STEPS} steps of speed_m_s * dt = {step_s} m; raise speed_m_s or dt"
            )
        theta = theta_next
        d = as_derivs(derivatives(theta))
        fs_step(st, d)
