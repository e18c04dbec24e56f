"""One frame of a report: simulate it and write its folder (log, summary, figures, rope check,
3D animation).

:func:`simulate_frame` runs in a worker process of the pipeline (or in-process with one job). It
reports its progress through a plain callback ``progress(stage, fraction)``: the stage
("simulating", "figures", "3D animation", "done") and the fraction of the frame's work done
[0, 1] (the simulation is :data:`SIMULATION_SHARE` of it). Nothing here draws a bar.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.report.results import FrameRun
from ropewind.sim.verdict import jsonable, summary_verdict

__all__ = [
    "SIMULATION_SHARE",
    "STAGE_FLOORS",
    "FrameProgress",
    "rope_check_available",
    "simulate_frame",
]

FrameProgress = Callable[[str, float], None]
"""``progress(stage, fraction)``: the stage of a frame's work and the fraction done, in [0, 1]."""

SIMULATION_SHARE = 0.70
"""The share of a frame's work that is the simulation [-] (figures and animation: the rest)."""

STAGE_FLOORS = {"simulating": 0.0, "figures": 0.70, "3D animation": 0.85, "done": 1.0}
"""The fraction of a frame's work done when a stage begins [-]."""


def rope_check_available() -> bool:
    """True if ``ropewind.winding.rope.check_rope`` can be imported."""
    try:
        from ropewind.winding.rope import check_rope  # noqa: F401
    except ImportError:
        return False
    return True


def _rope_check(res, scenario):
    """The rope check of a result for the figures and rope.json: the closed loop's own
    (:func:`ropewind.sim.rope_check.check_rope_signals` with the scenario's rods and rope) run
    again for its time series, which the summary does not hold; returns (RopeCheckResult or
    None, why there is none or ""). Where the closed loop's check could not run, its
    ``rope_error`` is the reason and the check is not repeated."""
    from ropewind.sim.rope_check import check_rope_signals

    err = res.summary.get("rope_error")
    if err:
        return None, str(err)
    if np.asarray(res["t"]).size < 2:
        return None, "rope check: fewer than 2 samples"
    return check_rope_signals(scenario, res.signals), ""


def _rope_details(rr, rods) -> list[dict]:
    """Per rod of a rope check: the fields rope.json and the report's table show."""
    from ropewind.sim.rope_check import rod_failure_reasons

    return [
        {
            "name": r.name,
            "final_wrap_deg": float(r.final_wrap_deg),
            "turns_required": float(r.turns_required),
            "first_contact_s": r.first_contact_s,
            "unwrap_events": jsonable(list(r.unwrap_events)),
            "slid_off": bool(r.slid_off),
            "snag_s": float(getattr(r, "snag_s", 0.0) or 0.0),
            "wound": bool(r.wound),
            "reasons": rod_failure_reasons(rr, i, rods),
        }
        for i, r in enumerate(rr.rods)
    ]


def _simulation_progress(progress: FrameProgress, t_end_s: float | None):
    """The run's callback (t_s, total_s) as the frame's: the simulation's share of the work,
    of the nominal duration or of ``t_end_s`` where the run is cut short there."""

    def report(t_s: float, total_s: float) -> None:
        if total_s > 0:
            total = min(total_s, t_end_s) if t_end_s else total_s
            progress("simulating", SIMULATION_SHARE * min(t_s / total, 1.0))

    return report


def simulate_frame(
    scenario,
    frame: str,
    out_dir,
    t_end_s: float | None = None,
    progress: FrameProgress | None = None,
    animation_frames: int = 30,
    simulate_fn=None,
) -> FrameRun:
    """Simulate one frame and write its folder: log, summary, figures, rope check, animation.

    Args:
        scenario: the scenario.
        frame: "fs" or "pt".
        out_dir: the frame's folder (created).
        t_end_s: stop the simulation at this time [s] (quick checks), or None for the full run.
        progress: called with (stage, fraction of this frame's work done), or None.
        animation_frames: frames of the arm animation (0: none).
        simulate_fn: what runs the winding, called like
            :func:`ropewind.sim.closed_loop.simulate` (default: it); ``ropewind execute``
            passes :func:`ropewind.rt.execute.execute` bound to a robot.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ropewind.plotting import fig_rope_wrap, fig_timing, save_all, save_figure
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.setup import build_path, robot_for
    from ropewind.viewer import render_gif, scene_from_result

    def stage(name: str) -> None:
        if progress is not None:
            progress(name, STAGE_FLOORS[name])

    wall0 = time.perf_counter()
    d = Path(out_dir)
    fig_dir = d / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    stage_s: dict[str, float] = {}
    t_stage = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t_stage
        now = time.perf_counter()
        stage_s[name] = now - t_stage
        t_stage = now

    stage("simulating")
    res = (simulate_fn or simulate)(
        scenario,
        frame=frame,
        log_path=d / "log.rwlog",
        progress=False if progress is None else _simulation_progress(progress, t_end_s),
        t_end_s=t_end_s,
    )
    if "verdict" not in res.summary:  # a run that ended before its summary was built
        res.summary = res.summary.replace(**summary_verdict(res.summary))
    (d / "summary.json").write_text(json.dumps(jsonable(res.summary), indent=2))
    lap("simulation")
    stage("figures")
    robot = robot_for(scenario)  # the scenario's model (its kinematics draw the arm)
    try:
        path_points = build_path(scenario)(np.linspace(0.0, 1.0, 2000))
    except Exception:  # noqa: BLE001 - the path was built by simulate(); keep the figures going
        path_points = None
    paths = save_all(res, fig_dir, robot=robot, rods=scenario.rods, path_points=path_points)
    figures = {p.stem: p for p in paths}
    if "cycle_us" in res.signals:  # a real-time run: its timing
        figures["timing"] = save_figure(fig_timing(res), fig_dir / "timing.png", 110)
    lap("figures")
    rr, note = _rope_check(res, scenario)
    rope_summary = None
    if rr is not None:
        rope_summary = jsonable(rr.to_summary())
        rope_summary["details"] = _rope_details(rr, scenario.rods)
        (d / "rope.json").write_text(json.dumps(rope_summary, indent=2))
        figures["rope_wrap"] = save_figure(
            fig_rope_wrap(rr, t=getattr(rr, "t", None)), fig_dir / "rope_wrap.png", 110
        )
        arrays: dict[str, Any] = {"t": np.asarray(getattr(rr, "t", res["t"]))}
        arrays |= {f"wrap_{r.name}": np.asarray(r.wrap_deg) for r in rr.rods}
        np.savez_compressed(d / "rope_wrap.npz", **arrays)
    lap("rope check")
    anim = None
    if animation_frames > 0:
        stage("3D animation")
        scene = scene_from_result(
            res,
            robot=robot,
            rods=scenario.rods,
            anchor=scenario.rope.anchor,
            path_points=path_points,
            rate_hz=10.0,
        )
        anim = fig_dir / "arm_3d.gif"
        render_gif(scene, anim, n_frames=animation_frames)
        lap("3D animation")
    stage("done")
    return FrameRun(
        frame=frame,
        out_dir=d,
        log_path=d / "log.rwlog",
        summary=dict(res.summary),
        figures=figures,
        animation=anim,
        rope_summary=rope_summary,
        rope_note=note,
        wall_s=time.perf_counter() - wall0,
        stage_s=stage_s,
    )
