"""The FS-vs-PT figures of a report, drawn from the frames' files (logs, rope.json, npz).

They are drawn from what each frame's worker wrote (its log, its rope summary and
``rope_wrap.npz``), not from objects in memory, so that the pipeline can split them over the
worker processes (:func:`split_figures`): the FS-vs-PT comparison of thesis Fig. 4.9–4.17, 4.25,
4.26 and the rope wrap per rod.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.report.results import FrameRun

__all__ = ["COMPARISON_NAMES", "comparison_figures", "rod_infos", "rope_inputs", "split_figures"]

COMPARISON_NAMES = (
    "fig4_09_distance",
    "fig4_10_tangential",
    "fig4_11_theta",
    "fig4_12_transversal",
    "fig4_15_orientation_error",
    "fig4_16_torques",
    "fig4_17_joints",
    "fig4_25_spool_motor",
    "fig4_26_external_torques",
)
"""The FS-vs-PT figures of the report (keys of ``ropewind.plotting.COMPARISON_FIGURES``)."""


FIGURE_COST_S = {
    "fig4_16_torques": 0.95,
    "fig4_17_joints": 0.85,
    "fig4_10_tangential": 0.73,
    "fig4_26_external_torques": 0.54,
    "fig4_12_transversal": 0.53,
    "fig4_09_distance": 0.43,
    "fig4_15_orientation_error": 0.39,
    "fig4_25_spool_motor": 0.28,
    "fig4_11_theta": 0.27,
    "rope_wrap": 1.0,
}
"""Drawing time of each comparison figure, measured on the default run (quiet machine) [s]:
only their ratios matter, to split the figures evenly over the workers."""


def split_figures(n: int) -> list[list[str]]:
    """The comparison figures in n groups of similar cost (:data:`FIGURE_COST_S`; the
    costliest first to the least loaded group)."""
    names = [*COMPARISON_NAMES, "rope_wrap"]
    n = max(1, int(n))
    groups: list[list[str]] = [[] for _ in range(n)]
    load = [0.0] * n
    for k in sorted(names, key=lambda k: -FIGURE_COST_S.get(k, 0.5)):
        g = min(range(n), key=load.__getitem__)
        groups[g].append(k)
        load[g] += FIGURE_COST_S.get(k, 0.5)
    return [g for g in groups if g]


def rope_inputs(runs: Mapping[str, FrameRun]) -> dict[str, tuple[Path, Any, Path | None]]:
    """frame -> (log, rope summary, rope_wrap.npz or None): what the comparison figures need."""
    out = {}
    for fr, r in runs.items():
        npz = r.out_dir / "rope_wrap.npz"
        out[fr] = (r.log_path, r.rope_summary, npz if npz.is_file() else None)
    return out


def comparison_figures(robot_config, inputs, fig_dir: Path, only) -> dict[str, Path]:
    """Write the FS-vs-PT figures named in ``only`` (None: all) from the logs; name -> PNG.

    ``robot_config``: the scenario's ``[robot]`` table (``RobotConfig``): the model and tool
    offset that draw the arm."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from ropewind.plotting import fig_rope_wrap, save_comparison, save_figure
    from ropewind.robot import robot_model
    from ropewind.sim.closed_loop import load_result

    names = [k for k in COMPARISON_NAMES if only is None or k in only]
    written: dict[str, Path] = {}
    if names:
        results = {fr: load_result(log) for fr, (log, _, _) in inputs.items()}
        robot = robot_model(robot_config.model, tool_offset=robot_config.tool_offset_m)
        written = save_comparison(results, fig_dir, robot=robot, only=names)
    if only is None or "rope_wrap" in only:
        rope = {
            fr: _RopeFromFiles(summ, np.load(npz))
            for fr, (_, summ, npz) in inputs.items()
            if summ is not None and npz is not None
        }
        if rope and len(rope) == len(inputs):
            fig = fig_rope_wrap(rope, t={fr: v.t for fr, v in rope.items()})
            written["rope_wrap"] = save_figure(fig, Path(fig_dir) / "rope_wrap.png", 100)
    return written


class _RodFromFiles:
    def __init__(self, name: str, wrap: np.ndarray, info: Mapping[str, Any]) -> None:
        self.name = name
        self.wrap_deg = wrap
        self.final_wrap_deg = float(info.get("final_wrap_deg", wrap[-1] if wrap.size else 0.0))
        self.turns_required = info.get("turns_required", 0.0) or 0.0
        self.first_contact_s = info.get("first_contact_s")
        self.slid_off = bool(info.get("slid_off", False))
        self.wound = bool(info.get("wound", False))
        self.unwrap_events = [tuple(e) for e in info.get("unwrap_events", [])]
        self.snag_s = float(info.get("snag_s", 0.0) or 0.0)


class _RopeFromFiles:
    """The parts of a RopeCheckResult that fig_rope_wrap reads, rebuilt from rope.json + npz."""

    def __init__(self, summary: Mapping[str, Any], npz) -> None:
        self.t = np.asarray(npz["t"])
        self.snag_intervals = [tuple(iv) for iv in summary.get("snag_intervals", [])]
        info = rod_infos(summary)
        self.rods = [
            _RodFromFiles(k[len("wrap_") :], np.asarray(npz[k]), info.get(k[len("wrap_") :], {}))
            for k in npz.files
            if k.startswith("wrap_")
        ]


def rod_infos(summary: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """name -> per-rod fields of a rope summary written by :func:`simulate_frame`."""
    if not isinstance(summary, Mapping):
        return {}
    rods = summary.get("details") or summary.get("rods") or []
    out: dict[str, Mapping[str, Any]] = {}
    for r in rods:
        if isinstance(r, Mapping):
            r = dict(r)
            r.setdefault("final_wrap_deg", r.get("wrap_deg"))
            out[str(r.get("name"))] = r
    return out
