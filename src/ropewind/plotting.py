"""Figures of a simulated or executed winding, matching thesis Figures 4.9–4.17 and 4.25–4.26.

Plots take results (data) and never compute control quantities themselves. Every function
returns a matplotlib Figure; :func:`save_all` writes them as PNG files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "save_all"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _t(res):
    return res["t"]


def fig_distance(res):
    """Fig. 4.9: distance of the TCP to the path d = ‖y_t − σ(ϑ*)‖ (4.28)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(_t(res), res["d"] * 1e3)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("distance d [mm]")
    ax.set_title("Distance of the TCP to the path (Fig. 4.9)")
    ax.grid(True, alpha=0.3)
    return fig


def fig_tangential(res):
    """Fig. 4.10: η₁, η₂ with desired values and η̈₁ᵈ."""
    plt = _plt()
    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    t = _t(res)
    axs[0].plot(t, res["eta1"], label="η₁")
    axs[0].plot(t, res["eta1_d"], "--", label="η₁ᵈ")
    axs[0].set_ylabel("η₁ [m]")
    axs[1].plot(t, res["eta2"], label="η₂")
    axs[1].plot(t, res["eta2_d"], "--", label="η₂ᵈ")
    axs[1].set_ylabel("η₂ [m/s]")
    axs[2].plot(t, res["eta1_dd"], label="η̈₁ᵈ")
    axs[2].set_ylabel("η̈₁ᵈ [m/s²]")
    axs[2].set_xlabel("time t [s]")
    for a in axs:
        a.legend(loc="best")
        a.grid(True, alpha=0.3)
    axs[0].set_title("Tangential coordinates (Fig. 4.10)")
    return fig


def fig_theta(res):
    """Fig. 4.11: the optimal path parameter ϑ*."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(_t(res), res["theta_star"])
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("ϑ* [-]")
    ax.set_title("Optimal path parameter (Fig. 4.11)")
    ax.grid(True, alpha=0.3)
    return fig


def fig_transversal(res):
    """Fig. 4.12: transversal coordinates ξ₁, ξ₃ and velocities ξ₂, ξ₄."""
    plt = _plt()
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = _t(res)
    xi = res["xi"]
    axs[0].plot(t, xi[:, 0] * 1e3, label="ξ₁")
    axs[0].plot(t, xi[:, 2] * 1e3, label="ξ₃")
    axs[0].set_ylabel("position [mm]")
    axs[1].plot(t, xi[:, 1] * 1e3, label="ξ₂")
    axs[1].plot(t, xi[:, 3] * 1e3, label="ξ₄")
    axs[1].set_ylabel("velocity [mm/s]")
    axs[1].set_xlabel("time t [s]")
    for a in axs:
        a.legend(loc="best")
        a.grid(True, alpha=0.3)
    axs[0].set_title("Transversal coordinates (Fig. 4.12)")
    return fig


def fig_path3d(res, n_arrows: int = 24, rods=None):
    """Figs. 4.13/4.14: the TCP path in 3D with the spool vector B and its desired B_d."""
    plt = _plt()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    y = res["y_t"]
    ax.plot(y[:, 0], y[:, 1], y[:, 2], lw=1.0, label="TCP path")
    trav = np.nonzero(res["phase"] >= 2.0)[0]
    if trav.size:
        idx = trav[np.linspace(0, trav.size - 1, n_arrows).astype(int)]
        L = 0.05
        B, Bd = res["B"][idx], res["B_d"][idx]
        P = y[idx]
        ax.quiver(
            P[:, 0], P[:, 1], P[:, 2], B[:, 0], B[:, 1], B[:, 2], length=L, color="C3", label="B"
        )
        ax.quiver(
            P[:, 0],
            P[:, 1],
            P[:, 2],
            Bd[:, 0],
            Bd[:, 1],
            Bd[:, 2],
            length=L,
            color="C2",
            label="B_d",
        )
    for rod in rods or ():
        b = np.asarray(rod.base)
        e = b + rod.length_m * np.asarray(rod.axis)
        ax.plot([b[0], e[0]], [b[1], e[1]], [b[2], e[2]], "k-", lw=4, alpha=0.6)
        ax.text(*e, rod.name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left")
    frame = res.meta.get("frame", "") if hasattr(res, "meta") else ""
    ax.set_title(f"Spool vector along the path ({str(frame).upper()}; Fig. 4.13/4.14)")
    try:
        ax.set_box_aspect((np.ptp(y[:, 0]) + 1e-3, np.ptp(y[:, 1]) + 1e-3, np.ptp(y[:, 2]) + 1e-3))
    except Exception:  # noqa: BLE001 - older matplotlib: keep default aspect
        pass
    return fig


def fig_orientation_error(res):
    """Fig. 4.15: the orientation error e_r (vector part of the quaternion error)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    e = res["e_r"]
    for i, c in enumerate("xyz"):
        ax.plot(_t(res), e[:, i], label=f"e_r,{c}")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("e_r [-]")
    ax.set_title("Orientation error (Fig. 4.15)")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return fig


def _joint_plot(t, vals, lims, ylabel, title):
    plt = _plt()
    fig, axs = plt.subplots(7, 1, figsize=(7, 10), sharex=True)
    for i in range(7):
        axs[i].plot(t, vals[:, i], lw=1.0)
        if lims is not None:
            lo, hi = lims
            axs[i].axhline(hi[i], color="r", ls="--", lw=0.8)
            axs[i].axhline(lo[i], color="r", ls="--", lw=0.8)
        axs[i].set_ylabel(f"{i + 1} {ylabel}")
        axs[i].grid(True, alpha=0.3)
    axs[-1].set_xlabel("time t [s]")
    axs[0].set_title(title)
    return fig


def fig_torques(res, robot=None):
    """Fig. 4.16: joint torques τ with their limits."""
    lims = None if robot is None else (-robot.tau_max, robot.tau_max)
    return _joint_plot(_t(res), res["tau"], lims, "τ [N m]", "Joint torques (Fig. 4.16)")


def fig_joints(res, robot=None):
    """Fig. 4.17: joint angles q with their limits [deg]."""
    lims = None if robot is None else (np.degrees(robot.q_min), np.degrees(robot.q_max))
    return _joint_plot(_t(res), np.degrees(res["q"]), lims, "q [°]", "Joint angles (Fig. 4.17)")


def fig_spool_motor(res):
    """Fig. 4.25: spool motor torque τ_m and its desired value."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(_t(res), res["tau_m"] * 1e3, label="τ_m")
    ax.plot(_t(res), res["tau_m_d"] * 1e3, "--", label="τ_mᵈ")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("torque [mN m]")
    ax.set_title("Spool motor torque (Fig. 4.25)")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    return fig


def fig_external_torques(res):
    """Fig. 4.26: (estimated) external joint torques."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for i in range(7):
        ax.plot(_t(res), res["tau_ext_hat"][:, i], label=f"τ_ext,{i + 1}")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("τ̂_ext [N m]")
    ax.set_title("Estimated external torques (Fig. 4.26)")
    ax.legend(loc="best", ncol=4, fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


#: name -> (function, needs robot)
FIGURES = {
    "fig4_09_distance": (fig_distance, False),
    "fig4_10_tangential": (fig_tangential, False),
    "fig4_11_theta": (fig_theta, False),
    "fig4_12_transversal": (fig_transversal, False),
    "fig4_13_path3d": (fig_path3d, False),
    "fig4_15_orientation_error": (fig_orientation_error, False),
    "fig4_16_torques": (fig_torques, True),
    "fig4_17_joints": (fig_joints, True),
    "fig4_25_spool_motor": (fig_spool_motor, False),
    "fig4_26_external_torques": (fig_external_torques, False),
}


def save_all(res, out_dir, robot=None, rods=None, dpi: int = 110) -> list[Path]:
    """Write every figure of :data:`FIGURES` as PNG into ``out_dir``; returns the paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (fn, needs_robot) in FIGURES.items():
        if fn is fig_path3d:
            fig = fn(res, rods=rods)
        else:
            fig = fn(res, robot) if needs_robot else fn(res)
        fig.tight_layout()
        p = out / f"{name}.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    return paths
