"""The analytic IK along a sequence of poses, compiled: a branch followed sample by sample.

The planners (``ropewind.control.reference``) follow one IK branch along hundreds of poses for
dozens of arm angles. This module does what the scalar :meth:`AnalyticIK.ik
<ropewind.robot.ik.AnalyticIK.ik>` with ``q_ref`` and ``search_psi=False`` does at each sample,
operation for operation in the same order (the base solution of Eq. (2.17)-(2.28), the sign
flips of Eq. (2.29), the joint-limit test, the branch closest to the previous sample, the
clipping), so that the configurations are the scalar IK's to the last bit on this platform
(``math.hypot`` is CPython's own correctly rounded algorithm, ported; the other functions are
the C library's in both).

Joint 7 turns about z7, the spool axis, and the TCP lies on it: a rotation γ of the pose about
its own z axis changes neither the wrist centre nor z7, hence neither q1..q6 of any branch
(bit for bit: the third column of R Rz(γ) is the third column of R), only q7, by γ. So the base
solution of every sample is solved once per arm angle (:func:`path_bases`) and the follow
(:func:`follow_branch`) only recomputes q7 for the γ it steers (and q5 at a coupled wrist,
|sin q6| <= 1e-10, where q5 and q7 share the rotation).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numba import njit

__all__ = [
    "BRANCH_ORDER",
    "ik_params",
    "path_bases",
    "start_branches",
    "follow_branch",
    "pose_ik",
    "pose_branches",
    "plain_pose",
    "N_AUX",
]

#: Fallback branch order; bit 1 = flip of q2, bit 2 = flip of q4, bit 4 = flip of q6.
BRANCH_ORDER = (0, 1, 2, 4, 3, 5, 6, 7)

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_ORDER = np.array(BRANCH_ORDER, dtype=np.int64)
# The tolerances of ropewind.robot.ik (its module constants, restated: the kernels need them
# as compile-time constants; tests/robot/test_robot_ik.py checks that they agree).
EPS_SIN = 1e-10
EPS_AXIS = 1e-6
TOL_REACH = 1e-9
TOL_LIMIT = 1e-12
_T27 = 134217729.0  # 2**27 + 1, Dekker's split
#: Per sample and arm angle beside the base solution: R_0^4 (9, row-major) and cos q5,
#: sin q5, cos q6, sin q6 of the base branch, then the coupled-wrist flag (1.0 or 0.0).
N_AUX = 14


class _IKConstants(Protocol):
    d3: float
    d5: float
    tool_offset: float
    shoulder_height: float
    q_min: np.ndarray
    q_max: np.ndarray


def ik_params(ik: _IKConstants) -> np.ndarray:
    """The IK's constants as the kernels take them: d3, d5, tool offset, shoulder height,
    q_min (7), q_max (7) [m, rad], shape (18,)."""
    return np.concatenate(
        [[ik.d3, ik.d5, ik.tool_offset, ik.shoulder_height], ik.q_min, ik.q_max]
    ).astype(float)


@njit(cache=True, nogil=True)
def _hypot(x: float, y: float) -> float:
    """math.hypot of CPython 3.10 / 3.11 (vector_norm: lossless scaling and squaring, one
    differential correction), for finite x, y; libm's hypot differs in ~0.5 % of the last bits."""
    x = abs(x)
    y = abs(y)
    mx = x if x > y else y
    if mx == 0.0:
        return mx
    e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    f1 = 0.0
    f2 = 0.0
    f3 = 0.0
    for v in (x, y):
        v *= scale
        t = v * _T27
        hi = t - (t - v)
        lo = v - hi
        v = hi * hi
        old = csum
        csum += v
        f1 += (old - csum) + v
        v = 2.0 * hi * lo
        old = csum
        csum += v
        f2 += (old - csum) + v
        f3 += lo * lo
    h = math.sqrt(csum - 1.0 + (f1 + f2 + f3))
    t = h * _T27
    hi = t - (t - h)
    lo = h - hi
    v = -hi * hi
    old = csum
    csum += v
    f1 += (old - csum) + v
    v = -2.0 * hi * lo
    old = csum
    csum += v
    f2 += (old - csum) + v
    v = -lo * lo
    old = csum
    csum += v
    f3 += (old - csum) + v
    v = csum - 1.0 + (f1 + f2 + f3)
    return (h + v / (2.0 * h)) / scale


@njit(cache=True, nogil=True)
def _wrap(a: float) -> float:
    if -_PI < a <= _PI:
        return a
    a = np.fmod(a + _PI, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - _PI


@njit(cache=True, nogil=True)
def _base(T: np.ndarray, psi: float, prm: np.ndarray, q: np.ndarray, aux: np.ndarray) -> int:
    """AnalyticIK._base of the pose T (4, 4) into q (7,) and aux (N_AUX,); returns 0, or the
    failure: 1 beyond reach, 2 closer than |d3 - d5|, 3 wrist centre on the shoulder axis."""
    d3, d5, t, sh = prm[0], prm[1], prm[2], prm[3]
    r0, r2 = T[0, 0], T[0, 2]  # the second column does not enter
    r3, r5 = T[1, 0], T[1, 2]
    r6, r8 = T[2, 0], T[2, 2]
    x = T[0, 3] - t * r2
    y = T[1, 3] - t * r5
    z = T[2, 3] - t * r8 - sh
    L2 = x * x + y * y + z * z
    c4 = (L2 - d3 * d3 - d5 * d5) / (2.0 * d3 * d5)  # Eq. (2.17)
    if c4 > 1.0 + TOL_REACH:
        return 1
    if c4 < -1.0 - TOL_REACH:
        return 2
    c4 = min(1.0, max(-1.0, c4))
    q4 = math.acos(c4)
    rxy = _hypot(x, y)
    if rxy < EPS_AXIS:
        return 3
    s4 = math.sin(q4)
    q1o = math.atan2(y, x)
    q2o = math.atan2(-rxy, z) + math.atan2(d5 * s4, d3 + d5 * c4)  # Eq. (2.18)
    c1, s1 = math.cos(q1o), math.sin(q1o)
    c2, s2 = math.cos(q2o), math.sin(q2o)
    o0, o1, o2 = c1 * c2, c1 * s2, -s1
    o3, o4, o5 = s1 * c2, s1 * s2, c1
    o6, o7, o8 = s2, -c2, 0.0
    L = math.sqrt(L2)
    ex, ey, ez = x / L, y / L, z / L
    sp, cp = math.sin(psi), math.cos(psi)
    v = 1.0 - cp
    w0 = cp + v * ex * ex  # Eq. (2.11)
    w1 = v * ex * ey - sp * ez
    w2 = v * ex * ez + sp * ey
    w3 = v * ex * ey + sp * ez
    w4 = cp + v * ey * ey
    w5 = v * ey * ez - sp * ex
    w6 = v * ex * ez - sp * ey
    w7 = v * ey * ez + sp * ex
    w8 = cp + v * ez * ez
    # R_0^3(psi) = R_0^w R_0^{3,o}, Eq. (2.15)
    a0 = w0 * o0 + w1 * o3 + w2 * o6
    a1 = w0 * o1 + w1 * o4 + w2 * o7
    a2 = w0 * o2 + w1 * o5 + w2 * o8
    a3 = w3 * o0 + w4 * o3 + w5 * o6
    a4 = w3 * o1 + w4 * o4 + w5 * o7
    a5 = w3 * o2 + w4 * o5 + w5 * o8
    a6 = w6 * o0 + w7 * o3 + w8 * o6
    a7 = w6 * o1 + w7 * o4 + w8 * o7
    a8 = w6 * o2 + w7 * o5 + w8 * o8
    s2 = _hypot(a1, a4)
    q2 = math.atan2(s2, -a7)  # Eq. (2.23a)
    if s2 > EPS_SIN:
        q1 = math.atan2(a4, a1)  # Eq. (2.22)
    else:
        q1 = 0.5 * math.atan2(a3, a0)
        q2 = 0.0
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    q3 = math.atan2(-s1 * a0 + c1 * a3, c1 * c2 * a0 + s1 * c2 * a3 + s2 * a6)
    # R_0^4 = R_0^3 R_3^4
    b0 = a0 * c4 + a1 * s4
    b1 = a2
    b2 = a0 * s4 - a1 * c4
    b3 = a3 * c4 + a4 * s4
    b4 = a5
    b5 = a3 * s4 - a4 * c4
    b6 = a6 * c4 + a7 * s4
    b7 = a8
    b8 = a6 * s4 - a7 * c4
    # R_4^7 = (R_0^4)^T R_0^7, Eq. (2.24)
    m0 = b0 * r0 + b3 * r3 + b6 * r6
    m2 = b0 * r2 + b3 * r5 + b6 * r8
    m3 = b1 * r0 + b4 * r3 + b7 * r6
    m5 = b1 * r2 + b4 * r5 + b7 * r8
    m6 = b2 * r0 + b5 * r3 + b8 * r6
    m8 = b2 * r2 + b5 * r5 + b8 * r8
    s6 = _hypot(m2, m5)
    q6 = math.atan2(s6, m8)  # Eq. (2.28b)
    coupled = s6 <= EPS_SIN
    if not coupled:
        q5 = math.atan2(-m5, -m2)  # Eq. (2.28a)
    else:
        q5 = 0.5 * math.atan2(m3, m0)
        q6 = 0.0
    c5, s5, c6, s6 = math.cos(q5), math.sin(q5), math.cos(q6), math.sin(q6)
    q7 = math.atan2(-s5 * m0 + c5 * m3, c5 * c6 * m0 + s5 * c6 * m3 + s6 * m6)
    q[0], q[1], q[2], q[3], q[4], q[5], q[6] = q1, q2, q3, q4, q5, q6, q7
    aux[0], aux[1], aux[2], aux[3], aux[4] = b0, b1, b2, b3, b4
    aux[5], aux[6], aux[7], aux[8] = b5, b6, b7, b8
    aux[9], aux[10], aux[11], aux[12] = c5, s5, c6, s6
    aux[13] = 1.0 if coupled else 0.0
    return 0


@njit(cache=True, nogil=True)
def path_bases(Ts: np.ndarray, psis: np.ndarray, prm: np.ndarray):
    """Base solutions (q2, q4, q6 >= 0) of every pose at every arm angle.

    Args:
        Ts: poses T_base_tcp, shape (M, 4, 4) (valid homogeneous transforms).
        psis: arm angles [rad], shape (P,).
        prm: :func:`ik_params`.

    Returns:
        base (P, M, 7) [rad], aux (P, M, N_AUX), code (P, M) int64: 0 solved, 1 beyond reach,
        2 too close to the shoulder, 3 wrist centre on the shoulder axis.
    """
    M = Ts.shape[0]
    P = psis.shape[0]
    base = np.zeros((P, M, 7))
    aux = np.zeros((P, M, N_AUX))
    code = np.zeros((P, M), dtype=np.int64)
    for i in range(P):
        for k in range(M):
            code[i, k] = _base(Ts[k], psis[i], prm, base[i, k], aux[i, k])
    return base, aux, code


@njit(cache=True, nogil=True)
def _rotated(T: np.ndarray, gamma: float, base: np.ndarray, aux: np.ndarray, q: np.ndarray):
    """The base solution of T Rz(γ) into q (7,): q1..q6 of ``base``, q7 (and q5, q6 at a
    coupled wrist) from the rotated first column."""
    c = math.cos(gamma)
    s = math.sin(gamma)
    # first column of T[:3, :3] @ [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    r0 = T[0, 0] * c + T[0, 1] * s + T[0, 2] * 0.0
    r3 = T[1, 0] * c + T[1, 1] * s + T[1, 2] * 0.0
    r6 = T[2, 0] * c + T[2, 1] * s + T[2, 2] * 0.0
    m0 = aux[0] * r0 + aux[3] * r3 + aux[6] * r6
    m3 = aux[1] * r0 + aux[4] * r3 + aux[7] * r6
    m6 = aux[2] * r0 + aux[5] * r3 + aux[8] * r6
    for j in range(6):
        q[j] = base[j]
    if aux[13] == 0.0:
        c5, s5, c6, s6 = aux[9], aux[10], aux[11], aux[12]
    else:
        q5 = 0.5 * math.atan2(m3, m0)
        q[4] = q5
        q[5] = 0.0
        c5, s5, c6, s6 = math.cos(q5), math.sin(q5), 1.0, 0.0
    q[6] = math.atan2(-s5 * m0 + c5 * m3, c5 * c6 * m0 + s5 * c6 * m3 + s6 * m6)


@njit(cache=True, nogil=True)
def _flip(q: np.ndarray, bits: int, out: np.ndarray) -> None:
    """ropewind.robot.ik._flip of q (7,) into out (7,)."""
    coupled_sh = q[1] == 0.0 and math.copysign(1.0, q[1]) > 0
    coupled_wr = q[5] == 0.0 and math.copysign(1.0, q[5]) > 0
    for j in range(7):
        out[j] = q[j]
    if bits & 1:
        out[0] += _PI
        out[1] = -out[1]
        out[2] += _PI
    if bits & 2:
        out[2] += _PI
        out[3] = -out[3]
        out[4] += _PI
    if bits & 4:
        out[4] += _PI
        out[5] = -out[5]
        out[6] += _PI
    for j in (0, 2, 4, 6):
        out[j] = _wrap(out[j])
    if coupled_sh:
        h = 0.5 * _wrap(out[0] + out[2])
        out[0] = h
        out[2] = h
    if coupled_wr:
        h = 0.5 * _wrap(out[4] + out[6])
        out[4] = h
        out[6] = h


@njit(cache=True, nogil=True)
def _within(q: np.ndarray, prm: np.ndarray) -> bool:
    for j in range(7):
        if q[j] < prm[4 + j] - TOL_LIMIT or q[j] > prm[11 + j] + TOL_LIMIT:
            return False
    return True


@njit(cache=True, nogil=True)
def _clip(q: np.ndarray, prm: np.ndarray, out: np.ndarray) -> None:
    for j in range(7):
        out[j] = min(max(q[j], prm[4 + j]), prm[11 + j])


@njit(cache=True, nogil=True)
def start_branches(
    T: np.ndarray, gamma: float, base: np.ndarray, aux: np.ndarray, prm: np.ndarray
) -> np.ndarray:
    """``AnalyticIK.ik_all(T Rz(γ), ψ)`` from the base solution of T at ψ (:func:`path_bases`,
    which must have solved it): the branches within the limits, clipped, shape (K, 7), in
    BRANCH_ORDER."""
    q = np.empty(7)
    qb = np.empty(7)
    _rotated(T, gamma, base, aux, q)
    out = np.empty((8, 7))
    n = 0
    for i in range(8):
        _flip(q, _ORDER[i], qb)
        if _within(qb, prm):
            _clip(qb, prm, out[n])
            n += 1
    return out[:n].copy()


@njit(cache=True, nogil=True)
def _squared_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Σ (a_j − b_j)² over the 7 joints, summed in joint order (the branch choice's measure)."""
    d = 0.0
    for j in range(7):
        e = a[j] - b[j]
        d += e * e
    return d


@njit(cache=True, nogil=True)
def follow_branch(
    Ts: np.ndarray,
    base: np.ndarray,
    aux: np.ndarray,
    code: np.ndarray,
    prm: np.ndarray,
    q0: np.ndarray,
    gamma0: float,
    q7c: float,
    jump: float,
    qs: np.ndarray,
) -> int:
    """The branch of q0 followed along the poses, the rotation γ about the spool axis steered
    so that q7 stays near q7c: at each sample k, γ += q7c − q7[k−1], then the branch of
    T_k Rz(γ) within the limits closest to q[k−1] (all 7 joints), clipped.

    Args:
        Ts: poses, shape (M, 4, 4).
        base, aux, code: :func:`path_bases` of Ts at the arm angle, shapes (M, 7),
            (M, N_AUX), (M,).
        prm: :func:`ik_params`.
        q0: the configuration at sample 0 [rad], shape (7,), taken as it is.
        gamma0: the rotation about z7 of sample 0's pose [rad].
        q7c: the joint-7 value to steer to [rad].
        jump: a step of any of joints 1-6 above this [rad] is a branch change: a failure.
        qs: output, shape (M, 7); rows up to the failing sample are written.

    Returns:
        M when the whole path was followed, else the first failing sample (out of reach,
        singular, no branch within the limits, or a branch change).
    """
    M = Ts.shape[0]
    q = np.empty(7)
    qb = np.empty(7)
    best = np.empty(7)
    for j in range(7):
        qs[0, j] = q0[j]
    gamma = gamma0
    for k in range(1, M):
        gamma += q7c - qs[k - 1, 6]
        if code[k] != 0:
            return k
        _rotated(Ts[k], gamma, base[k], aux[k], q)
        found = False
        best_d = math.inf
        for i in range(8):
            _flip(q, _ORDER[i], qb)
            if _within(qb, prm):
                d = _squared_distance(qb, qs[k - 1])
                if d < best_d:
                    best_d = d
                    found = True
                    for j in range(7):
                        best[j] = qb[j]
        if not found:
            return k
        _clip(best, prm, qs[k])
        step = 0.0
        for j in range(6):
            step = max(step, abs(qs[k, j] - qs[k - 1, j]))
        if step > jump:
            return k
    return M


# ---------------------------------------------------------------- one pose (AnalyticIK.ik)
TOL_ROT_FAST = 0.5e-6  # the scalar pose check's fast path: half of its tolerance on R^T R - I
#: Codes of :func:`pose_ik` beside 1-3 of :func:`_base`.
NO_BRANCH = 4  # no branch within the limits at psi; q holds the base solution
NEAR_TIE = 5  # two branches as close to q_ref as rounding can tell; q holds the base solution
CHECK_POSE = 6  # not a clear rotation: the caller's full pose check decides


@njit(cache=True, nogil=True)
def plain_pose(T: np.ndarray) -> bool:
    """A finite T with last row exactly (0, 0, 0, 1) and a rotation clearly within the pose
    check's tolerance (det > 0, max |R^T R - I| <= TOL_ROT_FAST), else False (not an error)."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[i, j]):
                return False
    if T[3, 0] != 0.0 or T[3, 1] != 0.0 or T[3, 2] != 0.0 or T[3, 3] != 1.0:
        return False
    a, b, c = T[0, 0], T[0, 1], T[0, 2]
    d, e, f = T[1, 0], T[1, 1], T[1, 2]
    g, h, i = T[2, 0], T[2, 1], T[2, 2]
    if a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) <= 0.0:
        return False
    err = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )
    return err <= TOL_ROT_FAST


@njit(cache=True, nogil=True)
def _thesis_bits(q: np.ndarray, prm: np.ndarray, cur: np.ndarray, nxt: np.ndarray) -> int:
    """AnalyticIK's repair sequence of Eq. (2.29)-(2.30) for q1, q3, q5, q7 (each flip applied
    to the previous one's result, the limits without tolerance): the flip bits. ``cur`` and
    ``nxt`` (7,) are scratch."""
    for j in range(7):
        cur[j] = q[j]
    bits = 0
    for n in range(4):
        i = 2 * n
        bit = 4 if n == 3 else 1 << n
        if cur[i] < prm[4 + i] or cur[i] > prm[11 + i]:
            bits ^= bit
            _flip(cur, bit, nxt)
            for j in range(7):
                cur[j] = nxt[j]
    return bits


@njit(cache=True, nogil=True)
def pose_ik(T: np.ndarray, psi: float, prm: np.ndarray, q_ref, check: bool):
    """``AnalyticIK.ik(T, psi, q_ref=q_ref, search_psi=False)`` of one pose, compiled.

    Args:
        T: pose T_base_tcp, shape (4, 4), C order.
        psi: arm angle [rad], finite.
        prm: :func:`ik_params`.
        q_ref: reference configuration [rad], shape (7,), or None.
        check: test T first (:func:`plain_pose`); False for a pose already checked.

    Returns:
        (code, q): code 0 with q (7,) the chosen branch, clipped; 1-3 the failures of the base
        solution; NO_BRANCH or NEAR_TIE with q the base solution; CHECK_POSE.
        The branch closest to q_ref is the scalar IK's whenever its squared distance is
        smaller than every other feasible branch's by more than rounding (1e-12 relative);
        closer than that the caller decides with the scalar formula (NEAR_TIE).
    """
    out = np.empty(7)
    if check and not plain_pose(T):
        return CHECK_POSE, out
    w = np.empty(35 + N_AUX)  # scratch: base, branch, best, and the repair sequence's two
    q, qb, best = w[0:7], w[7:14], w[14:21]
    code = _base(T, psi, prm, q, w[35:])
    if code != 0:
        return code, out
    if q_ref is None:
        _flip(q, _thesis_bits(q, prm, w[21:28], w[28:35]), qb)
        if _within(qb, prm):
            _clip(qb, prm, out)
            return 0, out
        for i in range(8):
            _flip(q, _ORDER[i], qb)
            if _within(qb, prm):
                _clip(qb, prm, out)
                return 0, out
        return NO_BRANCH, q.copy()
    best_d = math.inf
    second_d = math.inf
    for i in range(8):
        _flip(q, _ORDER[i], qb)
        if _within(qb, prm):
            d = _squared_distance(qb, q_ref)
            if d < best_d:
                second_d = best_d
                best_d = d
                for j in range(7):
                    best[j] = qb[j]
            elif d < second_d:
                second_d = d
    if best_d == math.inf:
        return NO_BRANCH, q.copy()
    if second_d < math.inf and second_d - best_d <= 1e-12 * second_d:
        return NEAR_TIE, q.copy()
    _clip(best, prm, out)
    return 0, out


@njit(cache=True, nogil=True)
def pose_branches(T: np.ndarray, psi: float, prm: np.ndarray, check: bool, clip: bool):
    """The branches of one pose within the joint limits, in BRANCH_ORDER, clipped or not.

    Returns:
        (code, branches): code as :func:`pose_ik` (0, 1-3 or CHECK_POSE), branches (K, 7).
    """
    out = np.empty((8, 7))
    if check and not plain_pose(T):
        return CHECK_POSE, out[:0].copy()
    w = np.empty(7 + N_AUX)
    q = w[0:7]
    code = _base(T, psi, prm, q, w[7:])
    if code != 0:
        return code, out[:0].copy()
    n = 0
    for i in range(8):
        _flip(q, _ORDER[i], out[n])
        if _within(out[n], prm):
            if clip:
                _clip(out[n], prm, out[n])
            n += 1
    return 0, out[:n].copy()
