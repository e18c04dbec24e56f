"""The path-following law by transverse feedback linearisation, in plain NumPy (thesis §3.3–3.4).

This is the statement of the law to read; the controller runs the compiled
:func:`ropewind.control._tfl_kernel.tfl_law_kernel`, which does the same arithmetic as scalar
loops into a preallocated buffer and is tested against this function to 1e-12
(``tests/control/test_tfl_law.py``). The derivation, and where the law departs from the thesis
(the null-space term at the acceleration level, the reference q_ref(ϑ*), the feed-forward ω_d,
the two-row orientation task), is in ``docs/path_following.md``.

Notation (``docs/notation.md``): y = TCP position, ẏ = J_v q̇, ω = J_ω q̇ (base frame); ϑ* the
projection parameter (3.20); σ, σ′, σ″, σ‴ the path and its ϑ-derivatives at ϑ*; d = y − σ;
(e∥, e⊥, e⋔) the parallel transport frame at ϑ* and e′ = de/dϑ.

Lines marked ``*`` depart from the printed equation, as ``docs/path_following.md`` explains:
η₁ is updated with the trapezoidal rule (4.27 uses the rectangle rule); the null-space term
(3.53) acts at the acceleration level towards q_ref(ϑ*) (3.54 adds it to τ, towards q = 0);
the orientation D-action is relative to ω_d = B_d × Ḃ_d (zero: the thesis' (3.59)); with
m = 5 the orientation task keeps the two components of ω normal to the spool axis.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["TflLawResult", "tfl_law"]


class TflLawResult(NamedTuple):
    """The law's outputs (those of :data:`ropewind.control._tfl_kernel.TFL_OUT`).

    Attributes:
        task_jacobian: Ĵ = L J (3.41), shape (m, n).
        v: virtual input (3.51), shape (m,).
        drift: Ĵ̇q̇, shape (m,).
        xi: transversal coordinates ξ₁..ξ₄ [m, m/s, m, m/s] (3.33)–(3.36), shape (4,).
        tau: joint torque command [N m], shape (n,).
        eta: tangential coordinates η₁ [m], η₂ [m/s] (3.25), (3.32), shape (2,).
        distance: ‖y − σ(ϑ*)‖ [m].
        theta_dot: ϑ̇* [1/s] (3.31).
        sigma_speed: ‖σ′(ϑ*)‖ [m].
    """

    task_jacobian: np.ndarray
    v: np.ndarray
    drift: np.ndarray
    xi: np.ndarray
    tau: np.ndarray
    eta: np.ndarray
    distance: float
    theta_dot: float
    sigma_speed: float


def tfl_law(
    M, nle, J, dJdq, T, q, dq, tau_ext, sigma, frame, frame_dtheta, e_r, omega_d, q_ref_table,
    gains, theta_star, theta_star_prev, alpha, eta1_prev, sigma_speed_prev, eta1_d, eta2_d,
    eta1_dd, m,
) -> TflLawResult:  # fmt: skip
    """One evaluation of the path-following law (3.25)–(3.63), written to be read.

    Args:
        M: mass matrix M(q) [kg m²], shape (n, n); nle: n(q, q̇) = C q̇ + g [N m], shape (n,).
        J: TCP Jacobian [J_v; J_ω], shape (6, n); dJdq: J̇q̇ [m/s², rad/s²], shape (6,).
        T: TCP pose T_base_tcp, shape (4, 4).
        q, dq: joint angles [rad], velocities [rad/s]; tau_ext: τ̂_ext [N m]; shape (n,).
        sigma: σ, σ′, σ″, σ‴ at ϑ* [m], shape (4, 3).
        frame: columns (e∥, e⊥, e⋔) at ϑ*, shape (3, 3); frame_dtheta: their ϑ-derivatives.
        e_r: spool-axis error (4.20), shape (3,); omega_d: ω_d [rad/s], shape (3,).
        q_ref_table: (2, K, n): q_ref at K points uniform in ϑ ∈ [0, 1], and dq_ref/dϑ per
            interval.
        gains: [a_η,0, a_η,1, a_ξ,0, a_ξ,1, a_r,0, a_r,1, K₀, K₁, B̃₁..B̃ₙ] (A.1, 3.53, 2.61).
        theta_star, theta_star_prev: ϑ* now and at the previous step; alpha: α (3.23).
        eta1_prev [m], sigma_speed_prev [m]: η₁ and ‖σ′(ϑ*)‖ of the previous step.
        eta1_d [m], eta2_d [m/s], eta1_dd [m/s²]: desired η₁, η₂, η̈₁.
        m: task rows, 5 (the rotation about the spool axis free) or 6 (the thesis).
    """
    n = q.shape[0]
    a0_eta, a1_eta, a0_xi, a1_xi, a0_r, a1_r, k0, k1 = gains[:8]
    B_added = np.diag(gains[8 : 8 + n])
    R, y = T[:3, :3], T[:3, 3]
    s0, s1, s2, s3 = sigma
    e_par, e_perp, e_pitch = frame.T
    de_par, de_perp, de_pitch = frame_dtheta.T

    ydot = J[:3] @ dq  # ẏ_t = ∇h_t q̇
    omega = J[3:] @ dq  # (3.60)
    d = y - s0  # y_t − σ_t(ϑ*), orthogonal to σ′ (3.21)
    speed = np.linalg.norm(s1)  # ‖σ′(ϑ*)‖
    beta = 1.0 / (1.0 - alpha) if alpha < 1.0 else 1e6  # (3.30), guarded outside (3.24)
    theta_dot = beta * (e_par @ ydot) / speed  # (3.31)

    # Coordinates
    eta1 = eta1_prev + 0.5 * (theta_star - theta_star_prev) * (speed + sigma_speed_prev)  # (4.27)*
    eta2 = beta * (e_par @ ydot)  # (3.32)
    xi = np.array([e_perp @ d, e_perp @ ydot, e_pitch @ d, e_pitch @ ydot])  # (3.33)-(3.36)

    # Transformed Jacobian and its drift, Ĵ̇q̇ = L̇ [ẏ; ω] + L J̇q̇ (3.41), (3.46)
    E = np.array([beta * e_par, e_perp, e_pitch])  # (3.42)
    d_dot = ydot - s1 * theta_dot
    alpha_dot = (d_dot @ s2 + (d @ s3) * theta_dot - 2.0 * alpha * (s1 @ s2) * theta_dot) / (
        speed**2
    )  # d/dt of (3.23)
    beta_dot = beta**2 * alpha_dot  # d/dt of (3.30)
    E_dot = np.array(
        [beta_dot * e_par + beta * theta_dot * de_par, theta_dot * de_perp, theta_dot * de_pitch]
    )
    L_r = R[:, :2].T if m == 5 else np.eye(3)  # (3.42)*: ω normal to the spool axis (m = 5)
    task_jacobian = np.vstack([E @ J[:3], L_r @ J[3:]])  # (3.41)-(3.42)
    drift = np.concatenate([E_dot @ ydot + E @ dJdq[:3], L_r @ dJdq[3:]])  # (3.45)-(3.46)

    # Virtual inputs: PD + feed-forward (3.57)-(3.58) with ξ₁ᵈ = ξ₃ᵈ = 0; orientation PD
    # (3.59) on e_r (4.20), its D-action relative to ω_d.
    v = np.concatenate(
        [
            [
                eta1_dd - a1_eta * (eta2 - eta2_d) - a0_eta * (eta1 - eta1_d),  # (3.57) v∥
                -a1_xi * xi[1] - a0_xi * xi[0],  # (3.57) v⊥
                -a1_xi * xi[3] - a0_xi * xi[2],  # (3.57) v⋔
            ],
            L_r @ (-a0_r * e_r - a1_r * (omega - omega_d)),  # (3.59)*
        ]
    )

    # Null space at the acceleration level: u_N = −K₁(q̇ − q̇_ref) − K₀(q − q_ref(ϑ*)) (3.53)*
    n_ref = q_ref_table.shape[1] - 1
    i = min(max(int(theta_star * n_ref), 0), n_ref - 1)
    slope = q_ref_table[1, i]
    q_ref = q_ref_table[0, i] + slope * (theta_star - i / n_ref)
    u_N = -k0 * (q - q_ref) - k1 * (dq - slope * theta_dot)  # (3.53)*

    # q̈_c = u_N + Ĵ†(v − Ĵ̇q̇ − Ĵ u_N), Ĵ† = Ĵᵀ(ĴĴᵀ)⁻¹ (3.52): Ĵ q̈_c = v − Ĵ̇q̇ (3.50)
    lam = np.linalg.solve(task_jacobian @ task_jacobian.T, v - drift - task_jacobian @ u_N)
    ddq_c = u_N + task_jacobian.T @ lam
    tau = (M + B_added) @ ddq_c + nle - tau_ext  # (3.49), (2.61)

    return TflLawResult(
        task_jacobian=task_jacobian, v=v, drift=drift, xi=xi, tau=tau,
        eta=np.array([eta1, eta2]), distance=float(np.linalg.norm(d)),
        theta_dot=float(theta_dot), sigma_speed=float(speed),
    )  # fmt: skip
