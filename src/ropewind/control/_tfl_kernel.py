"""Compiled kernel of the path-following law (one call per 1 kHz step).

The law in NumPy costs ~60 small array operations, ~0.7 µs each in interpreter overhead
(measured: ~60 µs of an ~85 µs step), for ~700 floating-point operations of actual work. This
kernel does the same arithmetic compiled with numba (``benchmarks/bench_controller.py``), as
scalar loops that write into the caller's buffer (no allocation per call). The law itself, in
plain NumPy with the thesis' equation on each line, is :func:`ropewind.control.tfl_law.tfl_law`;
the tests hold this kernel to it to 1e-12 (``tests/control/test_tfl_law.py``).
``control/_pf_step.pf_step`` (the controller's step after the Pinocchio update, one compiled
call) gathers the inputs (projection, frames, spool axis) and calls it. Derivation:
``docs/path_following.md``.

The kernel's buffers are declared once, below, with :class:`ropewind.layout.Layout`:
:data:`TFL_GAINS` (its parameters), :data:`PATH_FRAME` (the path frame at ϑ* and the
orientation terms) and :data:`TFL_OUT` (its outputs and scratch).
"""

from __future__ import annotations

import math

from numba import njit

from ropewind.layout import Dim, Layout, field_offset, field_view

__all__ = ["tfl_law_kernel", "TFL_GAINS", "PATH_FRAME", "TFL_OUT"]

_m = Dim("m")  # task rows: 5 (rotation about the spool axis free) or 6 (thesis)
_n = Dim("n")  # joints

#: The law's parameters: the pole-placement gains (A.1) [a₀, a₁] of the tangential (η),
#: transversal (ξ) and rotational (r) loops, the null-space gains [K₀ [1/s²], K₁ [1/s]]
#: (3.53) and the added inertia B̃ (2.61) [kg m²] per joint.
TFL_GAINS = Layout(
    "tfl_law gains", dims=(_n,), a_eta=(2,), a_xi=(2,), a_r=(2,), k_null=(2,),
    added_inertia=(_n,),
)  # fmt: skip

#: The path frame at ϑ* (columns e∥, e⊥, e⋔; parallel transport, (3.11)-(3.19)), its
#: ϑ-derivative (columns e∥′, e⊥′, e⋔′), the spool-axis error e_r (4.20) and the desired
#: angular velocity ω_d [rad/s] (zeros for the thesis' law (3.59)), base frame.
PATH_FRAME = Layout("path frame terms", frame=(3, 3), frame_dtheta=(3, 3), e_r=(3,), omega_d=(3,))

#: The law's outputs: Ĵ (3.41), v (3.51), Ĵ̇q̇, ξ₁..ξ₄, τ; its scratch (ẏ, ω, d = y − σ, u_N,
#: rhs, A = ĴĴᵀ, its Cholesky factor L, λ, q̈_c); last the scalars η₁, η₂, the distance
#: ‖d‖ [m], ϑ̇* [1/s] and ‖σ′(ϑ*)‖ [m], which the next step reads (η₁ and ‖σ′‖ for the
#: trapezoidal η₁ update, ϑ̇* for the rope-plane law).
TFL_OUT = Layout(
    "tfl_law output", dims=(_m, _n),
    task_jacobian=(_m, _n), v=(_m,), drift=(_m,), xi=(4,), tau=(_n,),
    ydot=(3,), omega=(3,), d=(3,), u_N=(_n,), rhs=(_m,), A=(_m, _m), L=(_m, _m), lam=(_m,),
    ddq=(_n,),
    eta=(2,), distance=(1,), theta_dot=(1,), sigma_speed=(1,),
)  # fmt: skip
_G = TFL_GAINS.spec
_F = PATH_FRAME.spec
_O = TFL_OUT.spec


@njit(cache=True, fastmath=False, nogil=True)
def tfl_law_kernel(
    M,
    nle,
    J,
    dJdq,
    T,
    q,
    dq,
    tau_ext,
    sigma,
    path_frame,
    q_ref_table,
    gains,
    theta_star,
    theta_star_prev,
    alpha,
    eta1_prev,
    sigma_speed_prev,
    eta1_d,
    eta2_d,
    eta1_dd,
    m,
    out,
):  # pragma: no cover - compiled
    """Evaluate Eq. (3.25)-(3.63) as :func:`ropewind.control.tfl_law.tfl_law` does.

    Few array arguments on purpose: numba's dispatch costs ~0.1 µs per array.

    Args:
        M, nle, J, dJdq, T: the robot's terms at (q, q̇) (``RobotWorkspace``): mass matrix
            (n, n) [kg m²], n(q, q̇) (n,) [N m], TCP Jacobian (6, n), J̇q̇ (6,), pose (4, 4).
            M of shape (0, 0) (and nle unused): the law stops at q̈_c (``out``'s ``ddq``) and
            the caller completes τ = (M + B̃) q̈_c + n − τ̂_ext itself (by RNEA).
        q, dq, tau_ext: joint angles [rad], velocities [rad/s], estimated external torque
            [N m], shape (n,).
        sigma: σ, σ′, σ″, σ‴ at ϑ*, shape (4, 3).
        path_frame: :data:`PATH_FRAME` buffer (24,).
        q_ref_table: null-space reference (2, K, n): q_ref at K points uniform in ϑ, and the
            slope dq_ref/dϑ of each interval.
        gains: :data:`TFL_GAINS` buffer (8 + n,).
        theta_star, theta_star_prev: ϑ* of this and the previous step; alpha: α (3.23).
        eta1_prev, sigma_speed_prev: η₁ [m] and ‖σ′(ϑ*)‖ [m] of the previous step.
        eta1_d, eta2_d, eta1_dd: desired η₁ [m], η₂ [m/s], η̈₁ [m/s²].
        m: task rows (5: rotation about the spool axis free, 6: thesis).
        out: :data:`TFL_OUT` buffer for (m, n), written.
    """
    n = q.shape[0]
    dims = (m, n)
    th = theta_star
    th_prev = theta_star_prev
    n1_prev = sigma_speed_prev
    D = sigma
    R = T[:3, :3]
    p = T[:3, 3]
    F = field_view(path_frame, _F.frame, ())
    dF = field_view(path_frame, _F.frame_dtheta, ())
    e_r = field_view(path_frame, _F.e_r, ())
    omega_d = field_view(path_frame, _F.omega_d, ())
    added = field_view(gains, _G.added_inertia, (n,))
    ref_q = q_ref_table[0]
    ref_slope = q_ref_table[1]
    Jh = field_view(out, _O.task_jacobian, dims)
    v = field_view(out, _O.v, dims)
    drift = field_view(out, _O.drift, dims)
    xi = field_view(out, _O.xi, dims)
    tau = field_view(out, _O.tau, dims)
    ydot = field_view(out, _O.ydot, dims)  # scratch: views, no allocation per call
    omega = field_view(out, _O.omega, dims)
    d = field_view(out, _O.d, dims)
    uN = field_view(out, _O.u_N, dims)
    rhs = field_view(out, _O.rhs, dims)
    A = field_view(out, _O.A, dims)
    Lc = field_view(out, _O.L, dims)
    lam = field_view(out, _O.lam, dims)
    ddq = field_view(out, _O.ddq, dims)
    for i in range(3):
        a = 0.0
        b = 0.0
        for j in range(n):
            a += J[i, j] * dq[j]
            b += J[3 + i, j] * dq[j]
        ydot[i] = a
        omega[i] = b
    beta = 1.0 / (1.0 - alpha) if alpha < 1.0 else 1e6  # Eq. (3.30), guarded

    ddist = 0.0
    n1sq = 0.0
    s1s2 = 0.0
    ypar = 0.0
    for i in range(3):
        d[i] = p[i] - D[0, i]
        ddist += d[i] * d[i]
        n1sq += D[1, i] * D[1, i]
        s1s2 += D[1, i] * D[2, i]
        ypar += F[i, 0] * ydot[i]
    n1 = math.sqrt(n1sq)
    thdot = beta * ypar / n1  # Eq. (3.31)

    # Coordinates (3.25), (3.32)-(3.36); η₁ by the trapezoidal form of the update (4.27).
    eta1 = eta1_prev + 0.5 * (th - th_prev) * (n1 + n1_prev)
    eta2 = beta * ypar
    xi1 = xi2 = xi3 = xi4 = 0.0
    for i in range(3):
        xi1 += F[i, 1] * d[i]
        xi2 += F[i, 1] * ydot[i]
        xi3 += F[i, 2] * d[i]
        xi4 += F[i, 2] * ydot[i]
    xi[0] = xi1
    xi[1] = xi2
    xi[2] = xi3
    xi[3] = xi4

    # L̇[ẏ; ω]: β̇ = β² α̇, α̇ from σ‴ (why the path is C³).
    ddot_s2 = 0.0
    d_s3 = 0.0
    dpar_y = dperp_y = dpit_y = 0.0
    for i in range(3):
        ddot_s2 += (ydot[i] - D[1, i] * thdot) * D[2, i]
        d_s3 += d[i] * D[3, i]
        dpar_y += dF[i, 0] * ydot[i]
        dperp_y += dF[i, 1] * ydot[i]
        dpit_y += dF[i, 2] * ydot[i]
    alpha_dot = (ddot_s2 + d_s3 * thdot - 2.0 * alpha * s1s2 * thdot) / n1sq
    beta_dot = beta * beta * alpha_dot

    # Ĵ = L J (3.41)-(3.42); with m = 5 the rotational rows are (Rᵀ J_ω)[0:2].
    for j in range(n):
        r0 = r1 = r2 = 0.0
        for i in range(3):
            r0 += F[i, 0] * J[i, j]
            r1 += F[i, 1] * J[i, j]
            r2 += F[i, 2] * J[i, j]
        Jh[0, j] = beta * r0
        Jh[1, j] = r1
        Jh[2, j] = r2
        if m == 5:
            for k in range(2):
                a = 0.0
                for i in range(3):
                    a += R[i, k] * J[3 + i, j]
                Jh[3 + k, j] = a
        else:
            for k in range(3):
                Jh[3 + k, j] = J[3 + k, j]

    # Virtual inputs (3.57), (3.59) and the drift Ĵ̇q̇ = L̇[ẏ; ω] + L J̇q̇.
    o_eta = field_offset(_G.a_eta, (n,))  # [a₀, a₁] of (A.1); offsets: no views
    o_xi = field_offset(_G.a_xi, (n,))
    o_r = field_offset(_G.a_r, (n,))
    o_k = field_offset(_G.k_null, (n,))  # [K₀, K₁] of (3.53)
    a0e, a1e, a0x, a1x = gains[o_eta], gains[o_eta + 1], gains[o_xi], gains[o_xi + 1]
    a0r, a1r, k0, k1 = gains[o_r], gains[o_r + 1], gains[o_k], gains[o_k + 1]
    v[0] = eta1_dd - a1e * (eta2 - eta2_d) - a0e * (eta1 - eta1_d)
    v[1] = -a1x * xi2 - a0x * xi1
    v[2] = -a1x * xi4 - a0x * xi3
    par_a = perp_a = pit_a = 0.0
    for i in range(3):
        par_a += F[i, 0] * dJdq[i]
        perp_a += F[i, 1] * dJdq[i]
        pit_a += F[i, 2] * dJdq[i]
    drift[0] = beta_dot * ypar + beta * thdot * dpar_y + beta * par_a
    drift[1] = thdot * dperp_y + perp_a
    drift[2] = thdot * dpit_y + pit_a
    if m == 5:
        for k in range(2):
            vr = 0.0
            dr = 0.0
            for i in range(3):
                vr += R[i, k] * (-a0r * e_r[i] - a1r * (omega[i] - omega_d[i]))
                dr += R[i, k] * dJdq[3 + i]
            v[3 + k] = vr
            drift[3 + k] = dr
    else:
        for k in range(3):
            v[3 + k] = -a0r * e_r[k] - a1r * (omega[k] - omega_d[k])
            drift[3 + k] = dJdq[3 + k]

    # Null-space acceleration u_N = −K₁(q̇ − q̇_ref) − K₀(q − q_ref(ϑ*)) (3.53, see docs).
    nref = ref_q.shape[0] - 1
    idx = int(th * nref)
    if idx >= nref:
        idx = nref - 1
    elif idx < 0:
        idx = 0
    th_i = idx / nref
    for j in range(n):
        slope = ref_slope[idx, j]
        qr = ref_q[idx, j] + slope * (th - th_i)
        uN[j] = -k0 * (q[j] - qr) - k1 * (dq[j] - slope * thdot)

    # rhs = v − Ĵ̇q̇ − Ĵ u_N ; solve (Ĵ Ĵᵀ) λ = rhs by Cholesky (SPD away from singularities).
    for r in range(m):
        a = 0.0
        for j in range(n):
            a += Jh[r, j] * uN[j]
        rhs[r] = v[r] - drift[r] - a
    for r in range(m):
        for c in range(r + 1):
            a = 0.0
            for j in range(n):
                a += Jh[r, j] * Jh[c, j]
            A[r, c] = a
    Lc[:] = 0.0
    for r in range(m):
        for c in range(r + 1):
            a = A[r, c]
            for k in range(c):
                a -= Lc[r, k] * Lc[c, k]
            if r == c:
                Lc[r, r] = math.sqrt(a) if a > 0.0 else 1e-300
            else:
                Lc[r, c] = a / Lc[c, c]
    for r in range(m):  # forward substitution
        a = rhs[r]
        for k in range(r):
            a -= Lc[r, k] * lam[k]
        lam[r] = a / Lc[r, r]
    for r in range(m - 1, -1, -1):  # back substitution
        a = lam[r]
        for k in range(r + 1, m):
            a -= Lc[k, r] * lam[k]
        lam[r] = a / Lc[r, r]

    # q̈_c = u_N + Ĵᵀλ ;  τ = (M + B̃) q̈_c + n − τ̂_ext  (3.49, 2.61).
    for j in range(n):
        a = uN[j]
        for r in range(m):
            a += Jh[r, j] * lam[r]
        ddq[j] = a
    for i in range(n if M.shape[0] else 0):  # M empty: the caller completes τ (by RNEA)
        a = nle[i] - tau_ext[i] + added[i] * ddq[i]
        for j in range(n):
            a += M[i, j] * ddq[j]
        tau[i] = a

    o = field_offset(_O.eta, dims)
    out[o] = eta1
    out[o + 1] = eta2
    out[field_offset(_O.distance, dims)] = math.sqrt(ddist)
    out[field_offset(_O.theta_dot, dims)] = thdot
    out[field_offset(_O.sigma_speed, dims)] = n1
