"""What the controller reads of the robot's dynamics, compiled for the same serial chain as
:mod:`ropewind.robot.chain` (every SRS model): RNEA's forward pass with the joint terms
Pinocchio's ``computeAllTerms`` leaves in its ``Data`` (the joint Jacobians, the last joint's
placement, velocity and acceleration), M(q) and C q̇ + g (:func:`dynamics_terms`, the
workspace's compiled pass, ``robot.workspace.RobotWorkspace``), and τ = M q̈ + C q̇ + g for a
q̈ after the forward pass (:func:`joint_torques`: the path follower's and the computed
torque's command by RNEA, without M). Tested against Pinocchio to rounding
(tests/robot/test_chain.py).

Why our own: a compiled caller (the path follower's step, the lockstep loop's stretches)
cannot call Pinocchio, and from Python each call costs more than its arithmetic. The plant
and the controller share :mod:`ropewind.robot.chain`'s transforms: the closed loop with the
controller on Pinocchio's ``computeAllTerms`` is run against this one
(tests/sim/test_closed_loop.py), so a slip shared by both cannot cancel out of a simulation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ropewind.layout import Dim, Layout, field_view
from ropewind.robot.chain import (
    add_force_to_parent,
    crba_rotated,
    inertia_times,
    joint_rotation,
    motion_from_parent,
    serial_chain,
    twist_column,
)

__all__ = [
    "CHAIN_DYNAMICS",
    "chain_dynamics_buffer",
    "dynamics_terms",
    "dynamics_terms_packed",
    "forward_terms_packed",
    "joint_torques",
    "joint_torques_packed",
]


@njit(cache=True, nogil=True)
def dynamics_terms(
    q, dq, E, p, inertia, arm, a0, M, nle, Jw, R_j, p_j, v_j, a_j, work, scr
):  # pragma: no cover - compiled
    """What the controller reads of Pinocchio's ``computeAllTerms`` (``RobotWorkspace``), for
    the same chain as :func:`aba`, in one pass:

    - M (n, n): :func:`crba`, both triangles, armature on the diagonal (Eq. 2.46);
    - nle (n,) = C(q, q̇) q̇ + g(q) (Eq. 2.46): the recursive Newton–Euler algorithm
      (Featherstone, RBDA Table 5.1) at q̈ = 0;
    - Jw (6, n): each joint's twist at the world origin, base axes, rows [v; ω] (Pinocchio's
      ``data.J``, WORLD): [o_i × z_i; z_i] for joint i at o_i with axis z_i;
    - R_j, p_j: the last joint's placement in the base (``data.oMi[n]``);
    - v_j, a_j: its spatial velocity and its acceleration at q̈ = 0 without gravity, in its
      own axes, [v; ω] (Pinocchio's order, ``data.v[n]``, ``data.a[n]``).

    Internally spatial vectors are [ω; v] (as :func:`aba`); gravity enters the forces as the
    base acceleration a0 = −g (RNEA's trick), not the accelerations a_j reports: in frame i
    it is a_g,i = [0; oR_iᵀ a0_v] (no angular part, so no transport term).
    work: (4, n, 6, 6) scratch (rotations work[0], composite inertias work[1], rows work[2]
    as :func:`crba`, base placements in work[3, i, :3, :3] and work[3, i, 3, :3], v, a, f in
    work[3, i, 4..5] and work[2, i, 2..]); scr: (3, 6, 6) scratch.
    """
    _forward_terms(q, dq, E, p, inertia, a0, Jw, R_j, p_j, v_j, a_j, work, scr)
    n = q.shape[0]
    Rs = work[0]
    for i in range(n - 1, -1, -1):
        f = work[2, i, 2]
        nle[i] = f[2]
        if i > 0:
            add_force_to_parent(f, Rs[i], p[i], work[2, i - 1, 2])
    # M last: CRBA overwrites work[1] and work[2, 0, 0..1] (not the rows used above)
    crba_rotated(p, inertia, arm, M, work, scr)


@njit(cache=True, nogil=True)
def _forward_terms(q, dq, E, p, inertia, a0, Jw, R_j, p_j, v_j, a_j, work, scr):  # pragma: no cover
    """The forward pass of :func:`dynamics_terms` (RNEA's, Featherstone RBDA Table 5.1, at
    q̈ = 0): the joint rotations (work[0]), base placements, velocities, accelerations and the
    link forces f_i = I_i (a_i + a_g,i) + v_i ×* I_i v_i (work[2, i, 2], not yet summed over
    the successors), the joint Jacobians and the last joint's terms."""
    n = q.shape[0]
    Rs = work[0]
    g0, g1, g2 = a0[3], a0[4], a0[5]
    for i in range(n):
        R = Rs[i]
        joint_rotation(E, i, q[i], R)
        W = work[3, i]  # oR_i in W[:3, :3], o_i in W[3, :3]
        v = work[3, i, 4]
        a = work[3, i, 5]
        f = work[2, i, 2]
        if i == 0:
            for r in range(3):
                for c in range(3):
                    W[r, c] = R[r, c]
                W[3, r] = p[0, r]
            for r in range(6):
                v[r] = 0.0
                a[r] = 0.0
        else:
            P = work[3, i - 1]
            for r in range(3):
                e0, e1, e2 = P[r, 0], P[r, 1], P[r, 2]
                for c in range(3):
                    W[r, c] = e0 * R[0, c] + e1 * R[1, c] + e2 * R[2, c]
                W[3, r] = P[3, r] + e0 * p[i, 0] + e1 * p[i, 1] + e2 * p[i, 2]
            motion_from_parent(P[4], R, p[i], v)
            motion_from_parent(P[5], R, p[i], a)
        # gravity in frame i: oR_iᵀ a0_v
        ag0 = W[0, 0] * g0 + W[1, 0] * g1 + W[2, 0] * g2
        ag1 = W[0, 1] * g0 + W[1, 1] * g1 + W[2, 1] * g2
        ag2 = W[0, 2] * g0 + W[1, 2] * g1 + W[2, 2] * g2
        d = dq[i]
        v[2] += d
        # a += v × (S q̇) (q̈ = 0; the joint's own velocity is in v already: ω × e_z d)
        a[0] += v[1] * d
        a[1] -= v[0] * d
        a[3] += v[4] * d
        a[4] -= v[3] * d
        # f = I (a + a_g) + v ×* (I v)
        w0, w1, w2, l0, l1, l2 = v[0], v[1], v[2], v[3], v[4], v[5]
        b0, b1, b2, b3, b4, b5 = a[0], a[1], a[2], a[3] + ag0, a[4] + ag1, a[5] + ag2
        Y = inertia[i]
        h0, h1, h2, k0, k1, k2 = inertia_times(Y, w0, w1, w2, l0, l1, l2)
        f[0], f[1], f[2], f[3], f[4], f[5] = inertia_times(Y, b0, b1, b2, b3, b4, b5)
        f[0] += w1 * h2 - w2 * h1 + l1 * k2 - l2 * k1
        f[1] += w2 * h0 - w0 * h2 + l2 * k0 - l0 * k2
        f[2] += w0 * h1 - w1 * h0 + l0 * k1 - l1 * k0
        f[3] += w1 * k2 - w2 * k1
        f[4] += w2 * k0 - w0 * k2
        f[5] += w0 * k1 - w1 * k0
        # Jw column i: [o_i × z_i; z_i] = [z_i × (0 − o_i); z_i]
        twist_column(Jw, i, W[0, 2], W[1, 2], W[2, 2], -W[3, 0], -W[3, 1], -W[3, 2])
    last = work[3, n - 1]
    for r in range(3):
        for c in range(3):
            R_j[r, c] = last[r, c]
        p_j[r] = last[3, r]
        v_j[r] = last[4, r + 3]
        v_j[r + 3] = last[4, r]
        a_j[r] = last[5, r + 3]
        a_j[r + 3] = last[5, r]


@njit(cache=True, nogil=True)
def joint_torques(p, inertia, arm, ddq, tau, work, scr):  # pragma: no cover - compiled
    """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) (Eq. 2.46) for this q̈ after :func:`_forward_terms` at
    (q, q̇) (the same ``work``): RNEA completed for q̈ without M. The motion is linear in q̈, so
    the accelerations add a_q̈,i = X_i a_q̈,i−1 + S q̈_i to those at q̈ = 0 and the forces
    add I_i a_q̈,i to the forward pass's; the backward pass sums them towards the base and
    τ_i = Sᵀ f_i + armature_i q̈_i (as Pinocchio's ``rnea``). One RNEA instead of the CRBA and
    M q̈ (the CRBA costs as much as an ABA here, measured)."""
    n = ddq.shape[0]
    Rs = work[0]
    prev = scr[1, 1]
    cur = scr[1, 2]
    for i in range(n):
        if i == 0:
            for r in range(6):
                cur[r] = 0.0
        else:
            motion_from_parent(prev, Rs[i], p[i], cur)
        cur[2] += ddq[i]
        f0 = work[2, i, 2]
        f = work[2, i, 3]
        y = inertia_times(inertia[i], cur[0], cur[1], cur[2], cur[3], cur[4], cur[5])
        for r in range(6):
            f[r] = f0[r] + y[r]
        for r in range(6):
            prev[r] = cur[r]
    for i in range(n - 1, -1, -1):
        f = work[2, i, 3]
        tau[i] = f[2] + arm[i] * ddq[i]
        if i > 0:
            add_force_to_parent(f, Rs[i], p[i], work[2, i - 1, 3])


_n = Dim("n")

#: :func:`dynamics_terms`' constants (:func:`serial_chain`) and scratch in one buffer, so that a
#: compiled caller passes one array (a call costs ~130 ns per array argument).
CHAIN_DYNAMICS = Layout(
    "chain dynamics", dims=(_n,), E=(_n, 3, 3), p=(_n, 3), inertia=(_n, 6, 6), armature=(_n,),
    a0=(6,), work=(4, _n, 6, 6), scr=(3, 6, 6),
)  # fmt: skip
_D = CHAIN_DYNAMICS.spec


def chain_dynamics_buffer(model) -> np.ndarray | None:
    """The :data:`CHAIN_DYNAMICS` buffer of a Pinocchio model for
    :func:`dynamics_terms_packed`, or None if the model is not a chain :func:`serial_chain`
    takes."""
    chain = serial_chain(model)
    if chain is None:
        return None
    n = model.nv
    buf = CHAIN_DYNAMICS.zeros(n=n)
    v = CHAIN_DYNAMICS.views(buf, n=n)
    for name, src in zip(("E", "p", "inertia", "armature", "a0"), chain, strict=True):
        getattr(v, name)[...] = src
    return buf


@njit(cache=True, nogil=True)
def forward_terms_packed(buf, q, dq, Jw, R_j, p_j, v_j, a_j):  # pragma: no cover - compiled
    """:func:`dynamics_terms`' forward pass alone (the joint terms, no M, no nle), for
    :func:`joint_torques_packed` after the law's q̈; one :data:`CHAIN_DYNAMICS` buffer."""
    nk = (q.shape[0],)
    _forward_terms(
        q, dq, field_view(buf, _D.E, nk), field_view(buf, _D.p, nk),
        field_view(buf, _D.inertia, nk), field_view(buf, _D.a0, nk), Jw, R_j, p_j, v_j, a_j,
        field_view(buf, _D.work, nk), field_view(buf, _D.scr, nk),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def joint_torques_packed(buf, ddq, tau):  # pragma: no cover - compiled
    """:func:`joint_torques` after :func:`forward_terms_packed` (the same buffer)."""
    nk = (ddq.shape[0],)
    joint_torques(
        field_view(buf, _D.p, nk), field_view(buf, _D.inertia, nk),
        field_view(buf, _D.armature, nk), ddq, tau, field_view(buf, _D.work, nk),
        field_view(buf, _D.scr, nk),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def dynamics_terms_packed(buf, q, dq, M, nle, Jw, R_j, p_j, v_j, a_j):  # pragma: no cover
    """:func:`dynamics_terms` with its constants and scratch in one :data:`CHAIN_DYNAMICS`
    buffer."""
    nk = (q.shape[0],)
    dynamics_terms(
        q, dq, field_view(buf, _D.E, nk), field_view(buf, _D.p, nk),
        field_view(buf, _D.inertia, nk), field_view(buf, _D.armature, nk),
        field_view(buf, _D.a0, nk), M, nle, Jw, R_j, p_j, v_j, a_j,
        field_view(buf, _D.work, nk), field_view(buf, _D.scr, nk),
    )  # fmt: skip
