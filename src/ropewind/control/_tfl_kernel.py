"""Compiled kernel of the path-following law (one call per 1 kHz step).

The law in NumPy costs ~60 small array operations, ~0.7 µs each in interpreter overhead
(measured: ~60 µs of an ~85 µs step), for ~700 floating-point operations of actual work. This
kernel does the same arithmetic compiled with numba (``benchmarks/bench_controller.py``). It is
the only implementation of the law; ``control/_pf_step.pf_step`` (the controller's step after
the Pinocchio update, one compiled call) gathers the inputs (projection, frames, spool axis) and
calls it. Derivation: ``docs/path_following.md``.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["tfl_law", "out_layout"]


def _work_size(m, n):
    """Scratch of :func:`tfl_law` in its output buffer: ẏ, ω, d (3 each), u_N (n), rhs (m),
    A and its Cholesky factor (m² each), λ (m), q̈_c (n)."""
    return 9 + 2 * n + 2 * m + 2 * m * m


def out_layout(m: int, n: int = 7) -> dict[str, slice]:
    """Slices of the flat output buffer of :func:`tfl_law` (Ĵ is stored row-major); ``work``
    is the law's scratch (no allocation per call), the scalars ``scal`` come last."""
    sizes = {"Jh": m * n, "v": m, "drift": m, "xi": 4, "tau": n, "work": _work_size(m, n),
             "scal": 5}  # fmt: skip
    out, o = {}, 0
    for k, w in sizes.items():
        out[k] = slice(o, o + w)
        o += w
    return out


@njit(cache=True, fastmath=False, nogil=True)
def tfl_law(
    M,
    nle,
    J,
    dJdq,
    T,
    q,
    dq,
    tau_ext,  # robot model terms (RobotWorkspace) and state
    D,
    G,  # σ..σ‴ at ϑ* (4, 3); G (8, 3): rows 0-2 PT frame, 3-5 its ϑ-derivative, 6 e_r,
    # 7 ω_d (desired angular velocity feed-forward, zeros for the thesis law 3.59)
    ref,
    params,  # reference table (2, K, 7): q_ref rows, dq_ref/dϑ; params (15,)
    th,
    th_prev,
    alpha,
    eta1_prev,
    n1_prev,
    eta1_d,
    eta2_d,
    eta1_dd,
    m,
    out,  # flat outputs, see out_layout()
):
    """Evaluate Eq. (3.25)-(3.63) as in ``docs/path_following.md``; see the module docstring.

    Few array arguments on purpose: numba's dispatch costs ~0.1 µs per array.
    ``params`` = [a0η, a1η, a0ξ, a1ξ, a0r, a1r, K0, K1, B̃₁..B̃₇]; ``ref`` is uniform in ϑ;
    ``m`` task rows (5: rotation about the spool axis free, 6: thesis). Outputs in ``out``:
    Ĵ (m·7), v (m), Ĵ̇q̇ (m), ξ₁..ξ₄ (4), τ (7), [η₁, η₂, d, ϑ̇*, ‖σ′(ϑ*)‖] (5).
    """
    n = q.shape[0]
    R = T[:3, :3]
    p = T[:3, 3]
    F = G[0:3]
    dF = G[3:6]
    e_r = G[6]
    omega_d = G[7]
    gains = params
    added = params[8:]
    ref_q = ref[0]
    ref_slope = ref[1]
    o = 0
    Jh = out[o : o + m * n].reshape((m, n))
    o += m * n
    v = out[o : o + m]
    o += m
    drift = out[o : o + m]
    o += m
    xi = out[o : o + 4]
    o += 4
    tau = out[o : o + n]
    o += n
    # scratch (out_layout "work"): views, no allocation per call
    ydot = out[o : o + 3]
    omega = out[o + 3 : o + 6]
    d = out[o + 6 : o + 9]
    o += 9
    uN = out[o : o + n]
    o += n
    rhs = out[o : o + m]
    o += m
    A = out[o : o + m * m].reshape((m, m))
    o += m * m
    Lc = out[o : o + m * m].reshape((m, m))
    o += m * m
    lam = out[o : o + m]
    o += m
    ddq = out[o : o + n]
    o += n
    scal = out[o : o + 5]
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
    a0e, a1e, a0x, a1x, a0r, a1r, k0, k1 = (
        gains[0],
        gains[1],
        gains[2],
        gains[3],
        gains[4],
        gains[5],
        gains[6],
        gains[7],
    )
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
    for i in range(n):
        a = nle[i] - tau_ext[i] + added[i] * ddq[i]
        for j in range(n):
            a += M[i, j] * ddq[j]
        tau[i] = a

    scal[0] = eta1
    scal[1] = eta2
    scal[2] = math.sqrt(ddist)
    scal[3] = thdot
    scal[4] = n1
