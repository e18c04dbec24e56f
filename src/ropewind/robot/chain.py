"""Compiled dynamics and kinematics of a serial chain of revolute joints (every SRS model).

Pinocchio is the robot model of ropewind; this module repeats some of its algorithms in numba,
because the 1 kHz loops call them thousands of times per second and each call of Pinocchio from
Python costs more than its arithmetic (~2 µs for ABA, ~1.6 µs for a frame Jacobian, measured),
and a compiled caller cannot call Pinocchio at all: the articulated-body algorithm with a
classical RK4 step around it (the rigid plant), the composite-rigid-body algorithm M(q) with a
Cholesky factorisation and inverse (the flexible plant, ``sim.plant.flexible_period``), the TCP
pose and Jacobian, and the spatial transforms the controller's compiled dynamics share
(:mod:`ropewind.robot.dynamics_terms`). All are tested against Pinocchio (or numpy) to
rounding (tests/robot/test_chain.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "serial_chain",
    "tcp_placement",
    "aba",
    "rk4_aba",
    "crba",
    "cholesky",
    "cho_inverse",
    "tcp_kinematics",
    "add_force_to_parent",
    "crba_rotated",
    "inertia_times",
    "joint_rotation",
    "motion_from_parent",
    "twist_column",
]


def serial_chain(model):
    """The data of :func:`aba` for a Pinocchio model that is a serial chain of revolute joints
    about their local z axes (joint i's parent is i − 1), or None for any other model.

    Returns (E, p, inertia, armature, a0): joint placements in the parent (rotations (n, 3, 3),
    translations (n, 3)), spatial inertias at the joint frames ((n, 6, 6), order [ω; v]), the
    armature (n,), and the base acceleration [ω; v] that stands for gravity, −g.
    """
    n = model.nv
    if model.njoints != n + 1 or any(model.parents[i] != i - 1 for i in range(1, n + 1)):
        return None
    if any(model.joints[i].shortname() != "JointModelRZ" for i in range(1, n + 1)):
        return None
    if np.any(np.asarray(model.damping)) or np.any(np.asarray(model.friction)):
        return None  # not part of this ABA
    E = np.array([model.jointPlacements[i].rotation for i in range(1, n + 1)])
    p = np.array([model.jointPlacements[i].translation for i in range(1, n + 1)])
    inertia = np.zeros((n, 6, 6))
    for i in range(1, n + 1):
        Y = model.inertias[i]
        m, c, Ic = float(Y.mass), np.array(Y.lever), np.array(Y.inertia)
        cx = _skew(c)
        inertia[i - 1, :3, :3] = Ic + m * cx @ cx.T
        inertia[i - 1, :3, 3:] = m * cx
        inertia[i - 1, 3:, :3] = m * cx.T
        inertia[i - 1, 3:, 3:] = m * np.eye(3)
    a0 = np.zeros(6)
    a0[3:] = -np.array(model.gravity.linear)
    return E, p, inertia, np.array(model.armature, dtype=float), a0


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@njit(cache=True, nogil=True, inline="always")
def joint_rotation(E, i, qi, R):  # pragma: no cover - compiled
    """R = E_i Rz(q_i): the rotation of joint i's frame in its parent's."""
    _rotation_cs(E, i, np.cos(qi), np.sin(qi), R)


@njit(cache=True, nogil=True, inline="always")
def _rotate_symmetric(R, s00, s01, s02, s11, s12, s22):  # pragma: no cover - compiled
    """The upper triangle (00, 01, 02, 11, 12, 22) of R S Rᵀ for the symmetric S given by its
    upper triangle: T = R S, then only the entries of T Rᵀ on and above the diagonal."""
    t00 = R[0, 0] * s00 + R[0, 1] * s01 + R[0, 2] * s02
    t01 = R[0, 0] * s01 + R[0, 1] * s11 + R[0, 2] * s12
    t02 = R[0, 0] * s02 + R[0, 1] * s12 + R[0, 2] * s22
    t10 = R[1, 0] * s00 + R[1, 1] * s01 + R[1, 2] * s02
    t11 = R[1, 0] * s01 + R[1, 1] * s11 + R[1, 2] * s12
    t12 = R[1, 0] * s02 + R[1, 1] * s12 + R[1, 2] * s22
    t20 = R[2, 0] * s00 + R[2, 1] * s01 + R[2, 2] * s02
    t21 = R[2, 0] * s01 + R[2, 1] * s11 + R[2, 2] * s12
    t22 = R[2, 0] * s02 + R[2, 1] * s12 + R[2, 2] * s22
    return (
        t00 * R[0, 0] + t01 * R[0, 1] + t02 * R[0, 2],
        t00 * R[1, 0] + t01 * R[1, 1] + t02 * R[1, 2],
        t00 * R[2, 0] + t01 * R[2, 1] + t02 * R[2, 2],
        t10 * R[1, 0] + t11 * R[1, 1] + t12 * R[1, 2],
        t10 * R[2, 0] + t11 * R[2, 1] + t12 * R[2, 2],
        t20 * R[2, 0] + t21 * R[2, 1] + t22 * R[2, 2],
    )


@njit(cache=True, nogil=True, inline="always")
def inertia_times(Y, w0, w1, w2, l0, l1, l2):  # pragma: no cover - compiled
    """Y [ω; v] for a rigid body's spatial inertia Y at a frame, Y = [Ī m[c]×; −m[c]× m 1]
    (:func:`serial_chain`'s): the product without the structural zeros (the diagonal of
    m[c]×, the off-diagonal of m 1), the other terms in the dense product's order, so the
    result is the dense product's to the last bit; 24 products instead of 36. Not for an
    articulated inertia (dense)."""
    return (
        Y[0, 0] * w0 + Y[0, 1] * w1 + Y[0, 2] * w2 + Y[0, 4] * l1 + Y[0, 5] * l2,
        Y[1, 0] * w0 + Y[1, 1] * w1 + Y[1, 2] * w2 + Y[1, 3] * l0 + Y[1, 5] * l2,
        Y[2, 0] * w0 + Y[2, 1] * w1 + Y[2, 2] * w2 + Y[2, 3] * l0 + Y[2, 4] * l1,
        Y[3, 1] * w1 + Y[3, 2] * w2 + Y[3, 3] * l0,
        Y[4, 0] * w0 + Y[4, 2] * w2 + Y[4, 4] * l1,
        Y[5, 0] * w0 + Y[5, 1] * w1 + Y[5, 5] * l2,
    )


_NO_U = np.zeros(6)  # _add_congruence's U for a plain inertia (no rank-one term)


@njit(cache=True, nogil=True, inline="always")
def _add_pair(out, base, r, c, t):  # pragma: no cover - compiled
    """out[r, c] = base[r, c] + t and out[c, r] = base[c, r] + t (an off-diagonal entry of a
    symmetric result)."""
    out[r, c] = base[r, c] + t
    out[c, r] = base[c, r] + t


@njit(cache=True, nogil=True, inline="always")
def _add_congruence(I, U, inv_d, R, pi, base, out, scr):  # pragma: no cover - compiled
    """out = base + Xᵀ Ia X with Ia = I − U Uᵀ·inv_d (the articulated inertia ABA passes to
    the parent; U = 0 passes I itself), for the motion transform X = [Rᵀ 0; −Rᵀ[p]× Rᵀ] of a
    joint (rotation R, origin p in the parent): a symmetric spatial inertia (6, 6) of the child
    moved to the parent. Ia is never formed: each entry it needs is I_rc − U_r U_c·inv_d.

    In 3×3 blocks (X is never formed either), for Ia = [A B; Bᵀ C]:
    Xᵀ Ia X = [A' + V + Vᵀ − W P, B' + W; (B' + W)ᵀ, C'] with A' = R A Rᵀ (same for B', C'),
    P = [p]×, W = P C', V = P B'ᵀ. A', C' and W P (= P C' P) are symmetric: only their upper
    triangles are computed (from those of A and C), and the result is written symmetric.
    The blocks live in local variables (registers), not in scratch arrays: measured 35-40 %
    faster than the same formulas through scratch memory. Every entry of ``out`` is written
    once (base = out adds in place; ABA starts from the parent's rigid inertia). scr: (3, 6, 6)
    scratch, of which only scr[0, 0:3, 0:3] (B') is used.

    Inlined into its callers, as :func:`add_force_to_parent`: a compiled call passes each
    array as a struct and costs more than the arithmetic here (the plant's RK4 step, 12 such
    calls per ABA, measured 0.73x the time with both inlined).
    """
    px, py, pz = pi[0], pi[1], pi[2]
    u0, u1, u2, u3, u4, u5 = U[0], U[1], U[2], U[3], U[4], U[5]
    g0, g1, g2, g3, g4, g5 = u0 * inv_d, u1 * inv_d, u2 * inv_d, u3 * inv_d, u4 * inv_d, u5 * inv_d
    a00, a01, a02, a11, a12, a22 = _rotate_symmetric(
        R, I[0, 0] - u0 * g0, I[0, 1] - u0 * g1, I[0, 2] - u0 * g2, I[1, 1] - u1 * g1,
        I[1, 2] - u1 * g2, I[2, 2] - u2 * g2,
    )  # fmt: skip
    c00, c01, c02, c11, c12, c22 = _rotate_symmetric(
        R, I[3, 3] - u3 * g3, I[3, 4] - u3 * g4, I[3, 5] - u3 * g5, I[4, 4] - u4 * g4,
        I[4, 5] - u4 * g5, I[5, 5] - u5 * g5,
    )  # fmt: skip
    b = scr[0, 0:3, 0:3]  # B' = R B Rᵀ
    for r in range(3):
        t0 = (R[r, 0] * (I[0, 3] - u0 * g3) + R[r, 1] * (I[1, 3] - u1 * g3)
              + R[r, 2] * (I[2, 3] - u2 * g3))  # fmt: skip
        t1 = (R[r, 0] * (I[0, 4] - u0 * g4) + R[r, 1] * (I[1, 4] - u1 * g4)
              + R[r, 2] * (I[2, 4] - u2 * g4))  # fmt: skip
        t2 = (R[r, 0] * (I[0, 5] - u0 * g5) + R[r, 1] * (I[1, 5] - u1 * g5)
              + R[r, 2] * (I[2, 5] - u2 * g5))  # fmt: skip
        for c in range(3):
            b[r, c] = t0 * R[c, 0] + t1 * R[c, 1] + t2 * R[c, 2]
    # W = P C': column c is p × C'[:, c]
    w00, w10, w20 = py * c02 - pz * c01, pz * c00 - px * c02, px * c01 - py * c00
    w01, w11, w21 = py * c12 - pz * c11, pz * c01 - px * c12, px * c11 - py * c01
    w02, w12, w22 = py * c22 - pz * c12, pz * c02 - px * c22, px * c12 - py * c02
    # V = P B'ᵀ: column c is p × B'[c, :]
    b00, b01, b02 = b[0, 0], b[0, 1], b[0, 2]
    b10, b11, b12 = b[1, 0], b[1, 1], b[1, 2]
    b20, b21, b22 = b[2, 0], b[2, 1], b[2, 2]
    v00, v10, v20 = py * b02 - pz * b01, pz * b00 - px * b02, px * b01 - py * b00
    v01, v11, v21 = py * b12 - pz * b11, pz * b10 - px * b12, px * b11 - py * b10
    v02, v12, v22 = py * b22 - pz * b21, pz * b20 - px * b22, px * b21 - py * b20
    # W P, upper triangle: row r is W[r, :] × p
    m00, m01, m02 = w01 * pz - w02 * py, w02 * px - w00 * pz, w00 * py - w01 * px
    m11, m12 = w12 * px - w10 * pz, w10 * py - w11 * px
    m22 = w20 * py - w21 * px
    out[0, 0] = base[0, 0] + (a00 + 2.0 * v00 - m00)
    out[1, 1] = base[1, 1] + (a11 + 2.0 * v11 - m11)
    out[2, 2] = base[2, 2] + (a22 + 2.0 * v22 - m22)
    _add_pair(out, base, 0, 1, a01 + v01 + v10 - m01)
    _add_pair(out, base, 0, 2, a02 + v02 + v20 - m02)
    _add_pair(out, base, 1, 2, a12 + v12 + v21 - m12)
    _add_pair(out, base, 0, 3, b00 + w00)  # B' + W and its transpose
    _add_pair(out, base, 0, 4, b01 + w01)
    _add_pair(out, base, 0, 5, b02 + w02)
    _add_pair(out, base, 1, 3, b10 + w10)
    _add_pair(out, base, 1, 4, b11 + w11)
    _add_pair(out, base, 1, 5, b12 + w12)
    _add_pair(out, base, 2, 3, b20 + w20)
    _add_pair(out, base, 2, 4, b21 + w21)
    _add_pair(out, base, 2, 5, b22 + w22)
    out[3, 3] = base[3, 3] + c00
    out[4, 4] = base[4, 4] + c11
    out[5, 5] = base[5, 5] + c22
    _add_pair(out, base, 3, 4, c01)
    _add_pair(out, base, 3, 5, c02)
    _add_pair(out, base, 4, 5, c12)


@njit(cache=True, nogil=True, inline="always")
def add_force_to_parent(f, R, pi, out):  # pragma: no cover - compiled
    """out += Xᵀ f: a spatial force f = [n; f] of the child in the parent's axes,
    f_p = R f, n_p = R n + p × f_p."""
    px, py, pz = pi[0], pi[1], pi[2]
    fx = R[0, 0] * f[3] + R[0, 1] * f[4] + R[0, 2] * f[5]
    fy = R[1, 0] * f[3] + R[1, 1] * f[4] + R[1, 2] * f[5]
    fz = R[2, 0] * f[3] + R[2, 1] * f[4] + R[2, 2] * f[5]
    out[0] += R[0, 0] * f[0] + R[0, 1] * f[1] + R[0, 2] * f[2] + py * fz - pz * fy
    out[1] += R[1, 0] * f[0] + R[1, 1] * f[1] + R[1, 2] * f[2] + pz * fx - px * fz
    out[2] += R[2, 0] * f[0] + R[2, 1] * f[1] + R[2, 2] * f[2] + px * fy - py * fx
    out[3] += fx
    out[4] += fy
    out[5] += fz


@njit(cache=True, nogil=True, inline="always")
def motion_from_parent(m, R, pi, out):  # pragma: no cover - compiled
    """out = X m: a spatial motion [ω; v] of the parent in the child's axes,
    ω = Rᵀ ω_p, v = Rᵀ (v_p + ω_p × p)."""
    px, py, pz = pi[0], pi[1], pi[2]
    lx = m[3] + m[1] * pz - m[2] * py
    ly = m[4] + m[2] * px - m[0] * pz
    lz = m[5] + m[0] * py - m[1] * px
    for r in range(3):
        out[r] = R[0, r] * m[0] + R[1, r] * m[1] + R[2, r] * m[2]
        out[r + 3] = R[0, r] * lx + R[1, r] * ly + R[2, r] * lz


@njit(cache=True, nogil=True)
def aba(q, dq, u, E, p, inertia, arm, a0, ddq, work, scr):  # pragma: no cover - compiled
    """Articulated-body algorithm (Featherstone, RBDA Table 7.1) for a serial chain of
    revolute-z joints, spatial vectors [ω; v]: ddq = M(q)⁻¹ (u − C(q, dq) dq − g(q)), with the
    armature added to each joint's articulated inertia (as Pinocchio's ABA does).

    The motion transform parent → i is X = [Rᵀ 0; −Rᵀ[p]× Rᵀ] (R = E_i Rz(q_i), p the joint's
    origin in the parent); it is never formed: X v, Xᵀ f and Xᵀ I X are done with R and p in
    3×3 blocks, which halves the arithmetic of dense 6×6 products. For I = [A B; Bᵀ C],
    Xᵀ I X = [A' + V + Vᵀ − W P, B' + W; (B' + W)ᵀ, C'] with A' = R A Rᵀ (same for B', C'),
    P = [p]×, W = P C', V = P B'ᵀ.

    work: (4, n, 6, 6) scratch: rotations R (work[0, i, :3, :3]), articulated inertias
    (work[1]), and rows for v, c, pA, U, a (work[2, i, 0..4]); scr: (3, 6, 6) scratch.
    """
    for i in range(q.shape[0]):
        joint_rotation(E, i, q[i], work[0, i])
    _aba_rotated(dq, u, p, inertia, arm, a0, ddq, work, scr)


@njit(cache=True, nogil=True)
def _aba_rotated(dq, u, p, inertia, arm, a0, ddq, work, scr):  # pragma: no cover - compiled
    """:func:`aba` after the joint rotations are in work[0]."""
    n = dq.shape[0]
    Rs = work[0]
    IA = work[1]
    vec = work[2]  # vec[i, 0] = v_i, vec[i, 1] = c_i, vec[i, 2] = pA_i, vec[i, 3] = U_i,
    #                vec[i, 4] = a_i
    D = work[3, :, 0, 0]
    uu = work[3, :, 0, 1]
    tmp = scr[1, 0]
    for i in range(n):
        R = Rs[i]
        v = vec[i, 0]
        if i == 0:
            for r in range(6):
                v[r] = 0.0
        else:
            motion_from_parent(vec[i - 1, 0], R, p[i], v)
        v[2] += dq[i]
        # c = v × (S dq): motion cross product with S dq = dq e_ωz.
        cvec = vec[i, 1]
        w0, w1, w2, l0, l1, l2 = v[0], v[1], v[2], v[3], v[4], v[5]
        d = dq[i]
        cvec[0], cvec[1], cvec[2] = w1 * d, -w0 * d, 0.0
        cvec[3], cvec[4], cvec[5] = l1 * d, -l0 * d, 0.0
        # pA = v ×* (I v); IA starts as I (the last link's below, the others in the backward
        # pass as I + the child's articulated inertia moved here).
        h0, h1, h2, f0, f1, f2 = inertia_times(inertia[i], w0, w1, w2, l0, l1, l2)
        pa = vec[i, 2]
        # force cross: [ω×h + v×f; ω×f]
        pa[0] = w1 * h2 - w2 * h1 + l1 * f2 - l2 * f1
        pa[1] = w2 * h0 - w0 * h2 + l2 * f0 - l0 * f2
        pa[2] = w0 * h1 - w1 * h0 + l0 * f1 - l1 * f0
        pa[3] = w1 * f2 - w2 * f1
        pa[4] = w2 * f0 - w0 * f2
        pa[5] = w0 * f1 - w1 * f0
    for r in range(6):
        for c in range(6):
            IA[n - 1, r, c] = inertia[n - 1, r, c]
    for i in range(n - 1, -1, -1):
        U = vec[i, 3]
        Ia = IA[i]
        for r in range(6):
            U[r] = Ia[r, 2]  # IA S, S = e_ωz
        D[i] = U[2] + arm[i]
        uu[i] = u[i] - vec[i, 2, 2]
        if i == 0:
            break
        # Ia = IA − U Uᵀ / D and pa = pA + Ia c + U u / D, to the parent. Ia is not formed:
        # Ia c = IA c − U (Uᵀ c)/D, and c = v × S q̇ has c_ωz = c_vz = 0 (above).
        cvec = vec[i, 1]
        c0, c1, c3, c4 = cvec[0], cvec[1], cvec[3], cvec[4]
        invD = 1.0 / D[i]
        k = (uu[i] - (U[0] * c0 + U[1] * c1 + U[3] * c3 + U[4] * c4)) * invD
        pa = vec[i, 2]
        for r in range(6):
            tmp[r] = (
                pa[r] + Ia[r, 0] * c0 + Ia[r, 1] * c1 + Ia[r, 3] * c3 + Ia[r, 4] * c4 + U[r] * k
            )
        R = Rs[i]
        _add_congruence(Ia, U, invD, R, p[i], inertia[i - 1], IA[i - 1], scr)
        add_force_to_parent(tmp, R, p[i], vec[i - 1, 2])
    for i in range(n):
        a = vec[i, 4]
        cvec = vec[i, 1]
        ap = a0 if i == 0 else vec[i - 1, 4]
        motion_from_parent(ap, Rs[i], p[i], a)  # a = X a_p + c
        for r in range(6):
            a[r] += cvec[r]
        U = vec[i, 3]
        ua = 0.0
        for r in range(6):
            ua += U[r] * a[r]
        ddq[i] = (uu[i] - ua) / D[i]
        a[2] += ddq[i]


@njit(cache=True, nogil=True)
def rk4_aba(q, dq, u, h, substeps, E, p, inertia, arm, a0, ddq, work, scr, st):  # pragma: no cover
    """``substeps`` classical RK4 steps of h [s] of the chain's forward dynamics, in place
    (st: (10, n) scratch for the stages, and the joint angles' cosines and sines).

    The stages' angles are q + δ with δ = (h/2) q̇, (h/2) v₂, h v₃: their rotations come from
    cos q, sin q by the addition formulas (:func:`_shifted_rotations`), not from three more
    sines and cosines per joint (measured: the RK4 step 0.96-0.97x the time of the direct
    ones, both compiled in one process, alternating blocks at the arm's speeds)."""
    n = q.shape[0]
    k1, k2, k3, k4 = st[0], st[1], st[2], st[3]
    d, v2, v3, v4 = st[4], st[5], st[6], st[7]
    c0, s0 = st[8], st[9]
    Rs = work[0]
    for _ in range(substeps):
        for i in range(n):
            c0[i] = np.cos(q[i])
            s0[i] = np.sin(q[i])
            _rotation_cs(E, i, c0[i], s0[i], Rs[i])
        _aba_rotated(dq, u, p, inertia, arm, a0, k1, work, scr)
        for i in range(n):
            d[i] = 0.5 * h * dq[i]
            v2[i] = dq[i] + 0.5 * h * k1[i]
        _shifted_rotations(E, q, c0, s0, d, Rs)
        _aba_rotated(v2, u, p, inertia, arm, a0, k2, work, scr)
        for i in range(n):
            d[i] = 0.5 * h * v2[i]
            v3[i] = dq[i] + 0.5 * h * k2[i]
        _shifted_rotations(E, q, c0, s0, d, Rs)
        _aba_rotated(v3, u, p, inertia, arm, a0, k3, work, scr)
        for i in range(n):
            d[i] = h * v3[i]
            v4[i] = dq[i] + h * k3[i]
        _shifted_rotations(E, q, c0, s0, d, Rs)
        _aba_rotated(v4, u, p, inertia, arm, a0, k4, work, scr)
        w = h / 6.0
        for i in range(n):
            q[i] += w * (dq[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
            dq[i] += w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(n):
        ddq[i] = k4[i]


_SHIFT_SERIES_MAX = 0.03  # |δ| [rad] up to which the series below are exact to rounding


@njit(cache=True, nogil=True, inline="always")
def _rotation_cs(E, i, cq, sq, R):  # pragma: no cover - compiled
    """R = E_i Rz(q_i) from cos q_i, sin q_i (:func:`joint_rotation`'s formula)."""
    for r in range(3):
        R[r, 0] = E[i, r, 0] * cq + E[i, r, 1] * sq
        R[r, 1] = -E[i, r, 0] * sq + E[i, r, 1] * cq
        R[r, 2] = E[i, r, 2]


@njit(cache=True, nogil=True)
def _shifted_rotations(E, q, c0, s0, d, Rs):  # pragma: no cover - compiled
    """Rs[i] = E_i Rz(q_i + δ_i) from c0 = cos q, s0 = sin q and δ = ``d``:
    cos(q + δ) = cos q cos δ − sin q sin δ, sin(q + δ) = sin q cos δ + cos q sin δ, with cos δ
    and sin δ by their Taylor series to δ⁸ and δ⁷ (the next terms are below 2e-18 of them for
    |δ| ≤ 0.03 rad: exact to rounding; δ = h q̇ is ~1e-3 rad at the arm's speeds); a larger δ
    (a diverging plant) takes the direct cosine and sine."""
    for i in range(q.shape[0]):
        x = d[i]
        if abs(x) <= _SHIFT_SERIES_MAX:
            x2 = x * x
            sd = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0)))
            cd = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0)))
            cq = c0[i] * cd - s0[i] * sd
            sq = s0[i] * cd + c0[i] * sd
        else:
            cq = np.cos(q[i] + x)
            sq = np.sin(q[i] + x)
        _rotation_cs(E, i, cq, sq, Rs[i])


@njit(cache=True, nogil=True)
def crba(q, E, p, inertia, arm, M, work, scr):  # pragma: no cover - compiled
    """Composite-rigid-body algorithm (Featherstone, RBDA Table 6.2) for the same chain as
    :func:`aba`: the joint-space inertia matrix M(q) (n, n) [kg m²] of Eq. (2.46), with the
    armature on its diagonal (as Pinocchio's ``crba``).

    The composite inertia of link i and its successors, I_c,i = I_i + X_{i+1}ᵀ I_c,i+1 X_{i+1},
    gives M_ii = Sᵀ I_c,i S; the force F = I_c,i S carried to the parents j < i gives
    M_ij = M_ji = Sᵀ F (S = e_ωz). work: (4, n, 6, 6) scratch as :func:`aba`'s (rotations in
    work[0], composite inertias in work[1], forces in work[2, :, 0]); scr: (3, 6, 6) scratch.
    """
    n = q.shape[0]
    for i in range(n):
        joint_rotation(E, i, q[i], work[0, i])
    crba_rotated(p, inertia, arm, M, work, scr)


@njit(cache=True, nogil=True)
def crba_rotated(p, inertia, arm, M, work, scr):  # pragma: no cover - compiled
    """:func:`crba` after the joint rotations are in work[0]."""
    n = p.shape[0]
    Rs = work[0]
    Ic = work[1]
    for i in range(n):
        for r in range(6):
            for c in range(6):
                Ic[i, r, c] = inertia[i, r, c]
    for i in range(n - 1, 0, -1):
        _add_congruence(Ic[i], _NO_U, 0.0, Rs[i], p[i], Ic[i - 1], Ic[i - 1], scr)
    f = work[2, 0, 0]  # F = I_c,i S in the frame of joint j
    g = work[2, 0, 1]  # F in the frame of joint j − 1
    for i in range(n):
        for r in range(6):
            f[r] = Ic[i, r, 2]
        M[i, i] = f[2] + arm[i]
        for j in range(i, 0, -1):
            for r in range(6):
                g[r] = 0.0
            add_force_to_parent(f, Rs[j], p[j], g)
            for r in range(6):
                f[r] = g[r]
            M[i, j - 1] = f[2]
            M[j - 1, i] = f[2]


@njit(cache=True, nogil=True)
def cholesky(A, L):  # pragma: no cover - compiled
    """The Cholesky factor of a symmetric positive-definite A (n, n), A = C Cᵀ, for
    :func:`cho_inverse`: L's strict lower triangle is C's, its diagonal holds 1 / C_jj (a
    substitution then multiplies instead of dividing); the upper triangle is not written.
    False if A is not positive definite to working precision (L then unspecified)."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = 1.0 / np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * d
    return True


@njit(cache=True, nogil=True)
def cho_inverse(L, out, Y):  # pragma: no cover - compiled
    """out = A⁻¹ (n, n) for A = C Cᵀ factored by :func:`cholesky`: Y = C⁻¹ by forward
    substitution (Y: (n, n) scratch), A⁻¹ = Yᵀ Y. For many solves with one A: a product with
    A⁻¹ has no chain of dependent operations, two triangular solves have one."""
    n = L.shape[0]
    for j in range(n):
        for i in range(n):
            if i < j:
                Y[i, j] = 0.0
                continue
            s = 1.0 if i == j else 0.0
            for k in range(j, i):
                s -= L[i, k] * Y[k, j]
            Y[i, j] = s * L[i, i]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s += Y[k, i] * Y[k, j]
            out[i, j] = s
            out[j, i] = s


def tcp_placement(model, frame_id: int) -> np.ndarray | None:
    """The homogeneous placement (4, 4) of frame ``frame_id`` in the frame of the chain's last
    joint, for :func:`tcp_kinematics`; None if the frame is not attached to the last joint."""
    f = model.frames[frame_id]
    if f.parentJoint != model.njoints - 1:
        return None
    return np.array(f.placement.homogeneous)


@njit(cache=True, nogil=True)
def tcp_kinematics(q, E, p, tcp, T, J, scr):  # pragma: no cover - compiled
    """Forward kinematics of the chain to a frame fixed on its last link: the pose T (4, 4)
    and the frame Jacobian J (6, n), rows [v; ω], in base axes (Pinocchio's
    LOCAL_WORLD_ALIGNED). scr: (n + 1, 4, 3) scratch (joint frames: rotation, origin).

    oR_i = oR_{i−1} E_i Rz(q_i), o_i = o_{i−1} + oR_{i−1} p_i; column j of J is
    [z_j × (p_tcp − o_j); z_j], z_j the axis of joint j in base axes.
    """
    n = q.shape[0]
    for r in range(3):  # the base
        for c in range(3):
            scr[0, r, c] = 1.0 if r == c else 0.0
        scr[0, 3, r] = 0.0
    for i in range(n):
        cq, sq = np.cos(q[i]), np.sin(q[i])
        P = scr[i]
        C = scr[i + 1]
        for r in range(3):
            # A = oR_{i-1} E_i (row r), then C = A Rz(q_i).
            a0 = P[r, 0] * E[i, 0, 0] + P[r, 1] * E[i, 1, 0] + P[r, 2] * E[i, 2, 0]
            a1 = P[r, 0] * E[i, 0, 1] + P[r, 1] * E[i, 1, 1] + P[r, 2] * E[i, 2, 1]
            a2 = P[r, 0] * E[i, 0, 2] + P[r, 1] * E[i, 1, 2] + P[r, 2] * E[i, 2, 2]
            C[r, 0] = a0 * cq + a1 * sq
            C[r, 1] = -a0 * sq + a1 * cq
            C[r, 2] = a2
            C[3, r] = P[3, r] + P[r, 0] * p[i, 0] + P[r, 1] * p[i, 1] + P[r, 2] * p[i, 2]
    L = scr[n]
    for r in range(3):
        for c in range(3):
            T[r, c] = L[r, 0] * tcp[0, c] + L[r, 1] * tcp[1, c] + L[r, 2] * tcp[2, c]
        T[r, 3] = L[3, r] + L[r, 0] * tcp[0, 3] + L[r, 1] * tcp[1, 3] + L[r, 2] * tcp[2, 3]
        T[3, r] = 0.0
    T[3, 3] = 1.0
    for j in range(n):
        F = scr[j + 1]
        twist_column(
            J, j, F[0, 2], F[1, 2], F[2, 2], T[0, 3] - F[3, 0], T[1, 3] - F[3, 1], T[2, 3] - F[3, 2]
        )


@njit(cache=True, nogil=True, inline="always")
def twist_column(J, j, zx, zy, zz, dx, dy, dz):  # pragma: no cover - compiled
    """Column j of a Jacobian for a revolute joint with axis z: [z × d; z], d from the joint's
    origin to the point whose velocity the rows give."""
    J[0, j] = zy * dz - zz * dy
    J[1, j] = zz * dx - zx * dz
    J[2, j] = zx * dy - zy * dx
    J[3, j] = zx
    J[4, j] = zy
    J[5, j] = zz
