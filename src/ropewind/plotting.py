"""Figures of a simulated winding, matching thesis Figures 4.9–4.17 and 4.25–4.26.

Plots take results (data) and never compute control quantities themselves. Every ``fig_*``
function returns a matplotlib Figure and accepts either one result (a
:class:`~ropewind.sim.closed_loop.SimulationResult`, or any object indexable by signal name with
a ``meta`` dict) or a mapping ``{"fs": result_fs, "pt": result_pt}``: then the runs are drawn
side by side, one column each with shared y axes, as the thesis compares the two frames.

:func:`save_all` writes the figures of one run as PNG files; :func:`save_comparison` the
FS-vs-PT figures of the report (``ropewind run``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ropewind.sim.states import Phase

__all__ = [
    "FIGURES",
    "COMPARISON_FIGURES",
    "FRAME_LABELS",
    "save_all",
    "save_figure",
    "save_comparison",
    "fig_distance",
    "fig_tangential",
    "fig_theta",
    "fig_transversal",
    "fig_path3d",
    "fig_orientation_error",
    "fig_torques",
    "fig_joints",
    "fig_spool_motor",
    "fig_external_torques",
    "fig_rope_wrap",
    "fig_plan",
    "fig_timing",
]

FRAME_LABELS = {"fs": "Frenet–Serret (FS)", "pt": "parallel transport (PT)"}
_COL_W = 6.0  # width of one column [in]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _is_result(x: Any) -> bool:
    return hasattr(x, "signals") or (isinstance(x, Mapping) and "t" in x)


def _runs(x: Any) -> list[tuple[str, Any]]:
    """``[(label, result), ...]`` from one result or a mapping label -> result."""
    if _is_result(x):
        return [(_frame_of(x), x)]
    if isinstance(x, Mapping):
        return [(str(k), v) for k, v in x.items()]
    raise TypeError(f"expected a result or a mapping of results, got {type(x).__name__}")


def _frame_of(res: Any) -> str:
    meta = getattr(res, "meta", None) or {}
    return str(meta.get("frame", ""))


def _col_title(label: str) -> str:
    return FRAME_LABELS.get(label, label.upper() if label else "")


def _grid(runs, nrows: int, row_h: float, sharey: bool = True):
    plt = _plt()
    ncols = len(runs)
    fig, axs = plt.subplots(
        nrows,
        ncols,
        figsize=(_COL_W * ncols + 0.6, row_h * nrows + 0.9),
        sharex="col",
        sharey="row" if sharey else False,
        squeeze=False,
    )
    for j, (label, _) in enumerate(runs):
        if label:
            axs[0, j].set_title(_col_title(label), fontsize=10)
    return fig, axs


def _finish(fig, axs, title: str, xlabel: str = "time t [s]"):
    for a in axs[-1]:
        a.set_xlabel(xlabel)
    for a in axs.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def _t(res) -> np.ndarray:
    return np.asarray(res["t"])


ENVELOPE_BINS = 2000
"""A time series longer than twice this is drawn as its min/max envelope over this many bins
(a 56 s run at 1 kHz has 56 000 samples; a figure is ~800 pixels wide, so a bin is well under
a pixel and the drawing is the same, peaks included, at a fraction of the drawing time)."""


def _series(t, y, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) to draw: y itself, or its min and max in each of ``bins`` equal bins, both at
    the bin's first time (every sample's value stays inside the drawn band, and the global
    extremes are drawn)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k = t.size
    if k <= 2 * bins or y.shape != t.shape:
        return t, y
    start = np.linspace(0, k, bins + 1).astype(int)[:-1]
    out = np.empty(2 * bins)
    out[0::2] = np.minimum.reduceat(y, start)
    out[1::2] = np.maximum.reduceat(y, start)
    return np.repeat(t[start], 2), out


# --------------------------------------------------------------------------- time series
class _Line(NamedTuple):
    """One labelled line of :func:`_line_panels`: ``r[signal][:, column] * scale`` over t."""

    signal: str
    label: str
    dashed: bool = False
    column: int | None = None  # None: the signal itself (shape (K,))
    scale: float | None = None  # None: as logged


def _line_panels(res, panels, row_h: float, title: str):
    """One row per panel ``(y label, lines)``, a legend in each panel, one column per run."""
    runs = _runs(res)
    fig, axs = _grid(runs, len(panels), row_h)
    for j, (_, r) in enumerate(runs):
        t = _t(r)
        for i, (_, lines) in enumerate(panels):
            for ln in lines:
                y = r[ln.signal]
                if ln.column is not None:
                    y = np.asarray(y)[:, ln.column]
                if ln.scale is not None:
                    y = np.asarray(y) * ln.scale
                axs[i, j].plot(*_series(t, y), *(("--",) if ln.dashed else ()), label=ln.label)
        for a in axs[:, j]:
            a.legend(loc="best", fontsize=8)
    for i, (ylabel, _) in enumerate(panels):
        axs[i, 0].set_ylabel(ylabel)
    return _finish(fig, axs, title)


def fig_distance(res):
    """Fig. 4.9: distance of the TCP to the path d = ‖y_t − σ(ϑ*)‖ (Eq. 4.28) [mm], log scale."""
    runs = _runs(res)
    fig, axs = _grid(runs, 1, 3.0)
    for j, (_, r) in enumerate(runs):
        d = np.asarray(r["d"]) * 1e3
        axs[0, j].semilogy(_t(r), np.where(d > 0, d, np.nan), lw=1.0)
    axs[0, 0].set_ylabel("distance d [mm]")
    return _finish(fig, axs, "Distance of the TCP to the path (Fig. 4.9)")


def fig_tangential(res):
    """Fig. 4.10: η₁, η₂ with their desired values η₁ᵈ, η₂ᵈ and the desired η̈₁ᵈ."""
    panels = (
        ("η₁ [m]", (_Line("eta1", "η₁"), _Line("eta1_d", "η₁ᵈ", dashed=True))),
        ("η₂ [m/s]", (_Line("eta2", "η₂"), _Line("eta2_d", "η₂ᵈ", dashed=True))),
        ("η̈₁ᵈ [m/s²]", (_Line("eta1_dd", "η̈₁ᵈ"),)),
    )
    return _line_panels(res, panels, 2.0, "Tangential coordinate and velocity (Fig. 4.10)")


def fig_theta(res):
    """Fig. 4.11: the optimal path parameter ϑ* [-] over time."""
    runs = _runs(res)
    fig, axs = _grid(runs, 1, 3.0)
    for j, (_, r) in enumerate(runs):
        axs[0, j].plot(*_series(_t(r), r["theta_star"]))
    axs[0, 0].set_ylabel("ϑ* [-]")
    return _finish(fig, axs, "Optimal path parameter (Fig. 4.11)")


def fig_transversal(res):
    """Fig. 4.12: transversal coordinates ξ₁, ξ₃ [mm] and velocities ξ₂, ξ₄ [mm/s]."""
    xi = [_Line("xi", f"ξ{sub}", column=i, scale=1e3) for i, sub in enumerate("₁₂₃₄")]
    panels = (("ξ₁, ξ₃ [mm]", (xi[0], xi[2])), ("ξ₂, ξ₄ [mm/s]", (xi[1], xi[3])))
    return _line_panels(res, panels, 2.5, "Transversal coordinates and velocities (Fig. 4.12)")


def fig_orientation_error(res):
    """Fig. 4.15: the orientation error e_r, vector part of the quaternion error [-]."""
    runs = _runs(res)
    fig, axs = _grid(runs, 1, 3.0)
    for j, (_, r) in enumerate(runs):
        e = np.asarray(r["e_r"])
        for i, c in enumerate("xyz"):
            axs[0, j].plot(*_series(_t(r), e[:, i]), label=f"e_r,{c}")
        axs[0, j].legend(loc="best", fontsize=8)
    axs[0, 0].set_ylabel("e_r [-]")
    return _finish(fig, axs, "Orientation error (Fig. 4.15)")


def _joint_plot(res, signal: str, scale: float, lims, symbol: str, unit: str, title: str):
    runs = _runs(res)
    fig, axs = _grid(runs, 7, 1.15)
    for j, (_, r) in enumerate(runs):
        t, v = _t(r), np.asarray(r[signal]) * scale
        for i in range(7):
            axs[i, j].plot(*_series(t, v[:, i]), lw=1.0)
            if lims is not None:
                lo, hi = lims
                axs[i, j].axhline(hi[i], color="r", ls="--", lw=0.8)
                axs[i, j].axhline(lo[i], color="r", ls="--", lw=0.8)
    for i in range(7):
        axs[i, 0].set_ylabel(f"{symbol}{i + 1} [{unit}]", fontsize=8)
    fig = _finish(fig, axs, title)
    if lims is not None:
        fig.text(0.99, 0.005, "dashed red: limits", ha="right", va="bottom", fontsize=8)
    return fig


def fig_torques(res, robot=None):
    """Fig. 4.16: joint torques τ [N m] with their limits ±τ_max (dashed)."""
    lims = None if robot is None else (-robot.tau_max, robot.tau_max)
    return _joint_plot(res, "tau", 1.0, lims, "τ", "N m", "Joint torques (Fig. 4.16)")


def fig_joints(res, robot=None):
    """Fig. 4.17: joint angles q [deg] with their limits (dashed)."""
    lims = None if robot is None else (np.degrees(robot.q_min), np.degrees(robot.q_max))
    return _joint_plot(res, "q", 180.0 / np.pi, lims, "q", "°", "Joint angles (Fig. 4.17)")


def fig_spool_motor(res):
    """Fig. 4.25: spool motor torque τ_m and its desired value τ_mᵈ [mN m]."""
    lines = (_Line("tau_m", "τ_m", scale=1e3), _Line("tau_m_d", "τ_mᵈ", dashed=True, scale=1e3))
    return _line_panels(res, (("τ_m [mN m]", lines),), 3.0, "Spool motor torque (Fig. 4.25)")


def fig_external_torques(res):
    """Fig. 4.26: the controller's estimate of the external joint torques τ̂_ext [N m]."""
    runs = _runs(res)
    fig, axs = _grid(runs, 1, 3.4)
    for j, (_, r) in enumerate(runs):
        v = np.asarray(r["tau_ext_hat"])
        for i in range(7):
            axs[0, j].plot(*_series(_t(r), v[:, i]), label=f"τ̂_ext,{i + 1}")
        axs[0, j].legend(loc="best", ncol=4, fontsize=7)
    axs[0, 0].set_ylabel("τ̂_ext [N m]")
    return _finish(fig, axs, "Estimated external torques (Fig. 4.26)")


# --------------------------------------------------------------------------- 3D path
def _draw_rods(ax, rods) -> None:
    for rod in rods or ():
        b = np.asarray(rod.base, dtype=float)
        e = b + float(rod.length_m) * np.asarray(rod.axis, dtype=float)
        ax.plot([b[0], e[0]], [b[1], e[1]], [b[2], e[2]], "-", color="0.35", lw=5, alpha=0.7)
        ax.text(*e, f" {rod.name}", fontsize=9)


def _equal_aspect(ax, pts: np.ndarray) -> None:
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        return
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + 0.02
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))


def fig_path3d(res, n_arrows: int = 24, rods=None, path_points=None, arrow_length_m=0.05):
    """Figs. 4.13/4.14: the TCP path in 3D with the spool vector B and its desired B_d.

    Args:
        res: one result (a mapping of results draws one 3D panel per run).
        n_arrows: number of exemplary points along the traversal.
        rods: the scenario's rods (drawn as grey bars), or None.
        path_points: the desired path σ(ϑ) sampled [m], shape (M, 3), or None.
        arrow_length_m: drawn length of B and B_d [m].
    """
    plt = _plt()
    runs = _runs(res)
    fig = plt.figure(figsize=(6.4 * len(runs), 6.0))
    for j, (label, r) in enumerate(runs):
        ax = fig.add_subplot(1, len(runs), j + 1, projection="3d")
        y = np.asarray(r["y_t"])
        if path_points is not None:
            P0 = np.asarray(path_points)
            ax.plot(P0[:, 0], P0[:, 1], P0[:, 2], ":", color="0.5", lw=1.0, label="path σ")
        ax.plot(y[:, 0], y[:, 1], y[:, 2], lw=1.0, color="C0", label="TCP y_t")
        trav = np.nonzero(np.asarray(r["phase"]) >= Phase.TRAVERSAL)[0]  # and a stop after it
        if trav.size:
            idx = trav[np.linspace(0, trav.size - 1, n_arrows).astype(int)]
            P, B, Bd = y[idx], np.asarray(r["B"])[idx], np.asarray(r["B_d"])[idx]
            kw = {"length": arrow_length_m, "arrow_length_ratio": 0.25, "linewidth": 1.2}
            ax.quiver(*P.T, *B.T, color="C3", label="B", **kw)
            ax.quiver(*P.T, *Bd.T, color="C2", label="B_d", **kw)
        _draw_rods(ax, rods)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.legend(loc="upper left", fontsize=8)
        num = {"fs": "4.13", "pt": "4.14"}.get(label, "4.13/4.14")
        ax.set_title(f"Spool vector along the path, {_col_title(label)} (Fig. {num})", fontsize=10)
        _equal_aspect(ax, y)
        ax.view_init(elev=30, azim=-125)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.95)
    return fig


# --------------------------------------------------------------------------- rope and plan
def fig_rope_wrap(rope_result, t=None):
    """The rope wrap angle per rod over time, with the wrap each rod requires.

    Args:
        rope_result: a ``ropewind.winding.rope.RopeCheckResult`` (``.rods``: list of
            ``RodResult(name, wrap_deg (K,), final_wrap_deg, turns_required, first_contact_s,
            unwrap_events, slid_off, wound)``), or a mapping label -> such a result (side by
            side).
        t: sample times [s], shape (K,) (or a mapping label -> times); default: the result's
            ``t`` attribute, else the sample index.
    """
    if hasattr(rope_result, "rods"):
        runs = [("", rope_result)]
        times = {"": t}
    else:
        runs = [(str(k), v) for k, v in rope_result.items()]
        times = t if isinstance(t, Mapping) else dict.fromkeys((k for k, _ in runs), t)
    fig, axs = _grid(runs, 1, 3.4)
    have_t = False
    for j, (label, rr) in enumerate(runs):
        ax = axs[0, j]
        tt = times.get(label)
        if tt is None:
            tt = getattr(rr, "t", None)
        have_t |= tt is not None
        if tt is not None:  # the snags: why a rod with enough wrap may still fail
            for k, (a, b) in enumerate(getattr(rr, "snag_intervals", None) or []):
                ax.axvspan(a, b, color="0.5", alpha=0.25, lw=0, label="snag" if k == 0 else None)
        for i, rod in enumerate(rr.rods):
            w = np.asarray(rod.wrap_deg, dtype=float)
            x = np.arange(w.size) if tt is None else np.asarray(tt)[: w.size]
            ax.plot(x, w, color=f"C{i}", label=f"{rod.name}: {rod.final_wrap_deg:.0f}° "
                    f"({_rod_verdict(rod)})")  # fmt: skip
            if rod.turns_required:
                ax.axhline(360.0 * rod.turns_required, color=f"C{i}", ls="--", lw=0.8)
            if rod.first_contact_s is not None and tt is not None:
                ax.axvline(rod.first_contact_s, color=f"C{i}", ls=":", lw=0.8)
        ax.legend(loc="best", fontsize=8)
    axs[0, 0].set_ylabel("wrap angle [°]")
    xlabel = "time t [s]" if have_t else "sample [-]"
    return _finish(
        fig,
        axs,
        "Rope wrap per rod (dashed: required; dotted: first contact; grey: snags)",
        xlabel,
    )


def _rod_verdict(rod) -> str:
    """'wound', or why not: slid off, short of the turns required, unwound, snagged."""
    if rod.wound:
        return "wound"
    if getattr(rod, "slid_off", False):
        return "slid off"
    why = []
    need = 360.0 * rod.turns_required
    if rod.final_wrap_deg < need:
        why.append(f"{need - rod.final_wrap_deg:.0f}° short")
    # Results read back from files (the report) may carry only name, wrap and verdict.
    unwound = sum(d for _, d in (getattr(rod, "unwrap_events", None) or []))
    if unwound:
        why.append(f"unwound {unwound:.0f}°")
    snag = getattr(rod, "snag_s", 0.0) or 0.0
    if snag > 0.0:
        why.append(f"snag {snag:.1f} s")
    return "not wound: " + ", ".join(why) if why else "not wound"


def fig_plan(
    points,
    path_points,
    spool_positions=None,
    spool_axis=None,
    spool_axis_desired=None,
    rods=None,
    unreachable_at=None,
    title: str = "Planned path",
    arrow_length_m: float = 0.05,
):
    """The path before a run (``ropewind plan``): selected points, spline and spool vectors.

    Args:
        points: the selected spline points [m], shape (N, 3).
        path_points: the spline σ(ϑ) sampled [m], shape (M, 3).
        spool_positions: where the spool vectors are drawn [m], shape (K, 3), or None.
        spool_axis: raw spool vectors B from the frame, shape (K, 3), or None.
        spool_axis_desired: desired spool vectors B_d, shape (K, 3), or None.
        rods: rods to draw, or None.
        unreachable_at: position of the first unreachable sample [m], shape (3,), or None.
        title: figure title.
        arrow_length_m: drawn length of B and B_d [m].
    """
    plt = _plt()
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    P0 = np.asarray(path_points)
    ax.plot(*P0.T, lw=1.2, color="C0", label="spline σ(ϑ)")
    pts = np.asarray(points)
    ax.scatter(*pts.T, s=8, color="k", label=f"selected points ({len(pts)})")
    kw = {"length": arrow_length_m, "arrow_length_ratio": 0.25, "linewidth": 1.0}
    if spool_positions is not None and spool_axis is not None:
        ax.quiver(
            *np.asarray(spool_positions).T,
            *np.asarray(spool_axis).T,
            color="C3",
            label="B (frame)",
            **kw,
        )
    if spool_positions is not None and spool_axis_desired is not None:
        ax.quiver(
            *np.asarray(spool_positions).T,
            *np.asarray(spool_axis_desired).T,
            color="C2",
            label="B_d (desired)",
            **kw,
        )
    if unreachable_at is not None:
        u = np.asarray(unreachable_at, dtype=float)
        ax.scatter(*u, s=80, color="r", marker="x", label="first unreachable sample")
    _draw_rods(ax, rods)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title, fontsize=10)
    _equal_aspect(ax, P0)
    ax.view_init(elev=30, azim=-125)
    return fig


# --------------------------------------------------------------------------- batch writers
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

#: The FS-vs-PT figures of the report: name -> (function, needs robot, caption).
COMPARISON_FIGURES = {
    "fig4_09_distance": (fig_distance, False, "Distance of the TCP to the path (Fig. 4.9)."),
    "fig4_10_tangential": (
        fig_tangential,
        False,
        "Tangential coordinate η₁ and velocity η₂ with their desired values and the desired "
        "tangential acceleration η̈₁ᵈ (Fig. 4.10).",
    ),
    "fig4_11_theta": (fig_theta, False, "Optimal path parameter ϑ* over time (Fig. 4.11)."),
    "fig4_12_transversal": (
        fig_transversal,
        False,
        "Transversal coordinates ξ₁, ξ₃ and velocities ξ₂, ξ₄ (Fig. 4.12).",
    ),
    "fig4_15_orientation_error": (
        fig_orientation_error,
        False,
        "Orientation error e_r, the vector part of the quaternion error (Fig. 4.15).",
    ),
    "fig4_16_torques": (fig_torques, True, "Joint torques τ with their limits (Fig. 4.16)."),
    "fig4_17_joints": (fig_joints, True, "Joint angles q with their limits (Fig. 4.17)."),
    "fig4_25_spool_motor": (
        fig_spool_motor,
        False,
        "Spool motor torque τ_m and its desired value τ_mᵈ (Fig. 4.25).",
    ),
    "fig4_26_external_torques": (
        fig_external_torques,
        False,
        "The controller's estimate of the external joint torques τ̂_ext (Fig. 4.26).",
    ),
}


def fig_timing(res, deadline_us: float | None = None):
    """Timing of a real-time run (``ropewind execute``): histograms of the cycle computation
    time and the round trip (log count), and the cycle time over the run with the missed
    deadlines marked.

    Args:
        res: a result whose signals include ``cycle_us``, ``rtt_us`` and ``missed``.
        deadline_us: the deadline [µs] (default: the control period of the log).
    """
    plt = _plt()
    s = res.signals if hasattr(res, "signals") else res
    if deadline_us is None:
        dt = (getattr(res, "meta", {}) or {}).get("dt_s", 1e-3)
        deadline_us = 1e6 * float(dt)
    cyc = np.asarray(s["cycle_us"], dtype=float)
    rtt = np.asarray(s["rtt_us"], dtype=float)
    t = np.asarray(s["t"], dtype=float)
    missed = np.asarray(s["missed"], dtype=float) > 0.5
    fig, axs = plt.subplots(1, 2, figsize=(12, 3.8))
    top = max(deadline_us, float(np.nanmax(cyc)) if cyc.size else 1.0,
              float(np.nanmax(rtt)) if np.any(np.isfinite(rtt)) else 1.0)  # fmt: skip
    bins = np.geomspace(1.0, max(top, 10.0) * 1.05, 80)
    for a, label in ((cyc, "cycle computation"), (rtt, "round trip")):
        a = a[np.isfinite(a)]
        if a.size:
            p99 = np.percentile(a, 99)
            text = f"{label}: median {np.median(a):.0f} µs, p99 {p99:.0f} µs"
            axs[0].hist(a, bins=bins, histtype="step", lw=1.5, label=text)
    axs[0].axvline(deadline_us, color="k", ls="--", lw=1, label=f"deadline {deadline_us:.0f} µs")
    axs[0].set_xscale("log")
    axs[0].set_yscale("log")
    axs[0].set_xlabel("time [µs]")
    axs[0].set_ylabel("cycles")
    axs[0].legend(fontsize=8)
    axs[0].grid(True, which="both", alpha=0.3)
    axs[1].plot(*_series(t, cyc), lw=0.5, label="cycle computation")
    if np.any(missed):
        axs[1].plot(t[missed], cyc[missed], "rx", ms=4, label=f"missed ({int(missed.sum())})")
    axs[1].axhline(deadline_us, color="k", ls="--", lw=1)
    axs[1].set_yscale("log")
    axs[1].set_xlabel("time t [s]")
    axs[1].set_ylabel("cycle [µs]")
    axs[1].legend(fontsize=8)
    axs[1].grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Real-time execution: {cyc.size} cycles logged")
    fig.tight_layout()
    return fig


def save_figure(fig, path: Path, dpi: int) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) at ``dpi`` [dots per inch] and close
    it; tight layout first unless the figure opted out. Returns ``path``."""
    plt = _plt()
    if not getattr(fig, "_rw_no_tight", False):
        try:
            fig.tight_layout()
        except Exception:  # noqa: BLE001 - 3D axes may refuse; the layout is still usable
            pass
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def save_all(res, out_dir, robot=None, rods=None, dpi: int = 110, path_points=None) -> list[Path]:
    """Write every figure of :data:`FIGURES` for one run as PNG into ``out_dir``.

    Args:
        res: the result of one run.
        out_dir: output folder (created).
        robot: the robot model (for the joint limits), or None.
        rods: the scenario's rods for the 3D path, or None.
        dpi: resolution [dots per inch].
        path_points: the desired path sampled [m], shape (M, 3), or None.

    Returns:
        The written files.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (fn, needs_robot) in FIGURES.items():
        if fn is fig_path3d:
            fig = fn(res, rods=rods, path_points=path_points)
            fig._rw_no_tight = True
        else:
            fig = fn(res, robot) if needs_robot else fn(res)
        paths.append(save_figure(fig, out / f"{name}.png", dpi))
    return paths


def save_comparison(
    results: Mapping[str, Any],
    out_dir,
    robot=None,
    dpi: int = 100,
    only: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Write the FS-vs-PT figures of :data:`COMPARISON_FIGURES` as PNG into ``out_dir``.

    Args:
        results: label ("fs", "pt") -> result, drawn side by side in this order.
        out_dir: output folder (created).
        robot: the robot model (for the joint limits), or None.
        dpi: resolution [dots per inch].
        only: names of the figures to write (default: all).

    Returns:
        name -> written file.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, (fn, needs_robot, _) in COMPARISON_FIGURES.items():
        if only is not None and name not in only:
            continue
        fig = fn(results, robot) if needs_robot else fn(results)
        written[name] = save_figure(fig, out / f"{name}.png", dpi)
    return written
