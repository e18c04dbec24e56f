"""The report's page: ``report.html``, self-contained (figures as base64 data URIs, inline CSS,
no URLs), from a :class:`~ropewind.report.results.Report`.

Layout of the page: ``docs/report.md``. The table's pass/fail cells are the report's checks
(:mod:`ropewind.sim.verdict`); nothing here judges a run.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.plotting import COMPARISON_FIGURES, FRAME_LABELS
from ropewind.report.comparison import rod_infos
from ropewind.report.results import FrameRun, Report
from ropewind.sim.verdict import LIMITS, ROPE_RULE, VERDICT_FAIL, VERDICT_PASS, Check, jsonable

__all__ = ["PAGE_CSS", "SUMMARY_LABELS", "expected_images", "write_html"]

#: summary key -> (label, unit, digits)
SUMMARY_LABELS: dict[str, tuple[str, str, int]] = {
    "verdict": ("verdict", "", 0),
    "wound_all": ("every rod wound (at the end of the log)", "", 0),
    "truncated": ("truncated (--t-end)", "", 0),
    "status": ("status", "", 0),
    "abort_reason": ("abort reason", "", 0),
    "abort_time_s": ("abort time", "s", 3),
    "duration_s": ("simulated duration", "s", 2),
    "traversal_time_s": ("traversal time", "s", 2),
    "final_theta": ("final ϑ*", "-", 5),
    "path_length_m": ("path length", "m", 4),
    "max_path_distance_mm": ("max path distance (traversal)", "mm", 4),
    "rms_path_distance_mm": ("RMS path distance (traversal)", "mm", 4),
    "max_orientation_error_deg": ("max orientation error ∠(B, B_d)", "deg", 2),
    "rms_orientation_error_deg": ("RMS orientation error ∠(B, B_d)", "deg", 2),
    "max_torque_ratio": ("max |τᵢ|/τ_max,i", "-", 3),
    "max_joint_velocity_ratio": ("max |q̇ᵢ|/q̇_max,i", "-", 3),
    "min_joint_limit_margin_deg": ("min joint-limit margin", "deg", 2),
    "controller_step_us_median": ("controller step, median", "µs", 1),
    "controller_step_us_p99": ("controller step, 99th percentile", "µs", 1),
    "realtime_factor": ("real-time factor", "x", 1),
    "wall_time_s": ("simulation wall time", "s", 2),
    "scenario": ("scenario", "", 0),
    "frame": ("frame", "", 0),
    "plant": ("plant", "", 0),
    "version": ("ropewind version", "", 0),
    "rope_method": ("rope check method", "", 0),
    "rope_valid": ("rope check result valid", "", 0),
    "rope_tolerance_deg": ("rope check tolerance on the wrap", "deg", 1),
    "rope_error": ("rope check error", "", 0),
}

#: The style sheet of the report pages (the run report, the sweep report).
PAGE_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0 auto;
max-width:1320px;padding:0 1.2em 3em;color:#1b1f24;line-height:1.4}
h1{margin:.6em 0 .2em}h2{border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #d0d7de;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f5f7}td.num{text-align:right;font-variant-numeric:tabular-nums}
.pass{background:#dafbe1;color:#116329;font-weight:600}
.fail{background:#ffebe9;color:#a40e26;font-weight:600}
.na{background:#f6f8fa;color:#57606a}
.verdict{display:inline-block;padding:.3em .9em;border-radius:6px;font-size:1.1em}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{color:#57606a;font-size:.92em}.row{display:flex;gap:1em;flex-wrap:wrap}
.row{align-items:flex-start}.row figure{flex:1 1 560px}nav a{margin-right:.8em}
code{background:#f6f8fa;padding:0 .25em}
.note{color:#57606a}
"""


def _fmt(v: Any, digits: int) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int | float):
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        return f"{v:.{digits}f}" if digits else f"{v:g}"
    return str(v)


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}.get(
        path.suffix.lower(), "application/octet-stream"
    )
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _img(path: Path, alt: str, caption: str) -> str:
    e = html.escape
    return (
        f'<figure><img src="{_data_uri(path)}" alt="{e(alt)}" data-figure="{e(path.stem)}">'
        f"<figcaption>{e(caption)}</figcaption></figure>"
    )


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            out += _flatten(v, key)
        elif k == "rods":
            continue
        else:
            out.append((key, v))
    return out


def expected_images(report: Report) -> int:
    """Number of <img> elements :func:`write_html` puts into the page of ``report``."""
    n = len(report.comparison)
    n += sum(1 for r in report.runs.values() if "fig4_13_path3d" in r.figures)
    n += sum(1 for r in report.runs.values() if r.animation is not None)
    n += sum(1 for r in report.runs.values() if "timing" in r.figures)
    return n


def write_html(report: Report, scenario, n_jobs: int = 1) -> Path:
    """Write ``report.html``: self-contained, every image a base64 data URI."""
    e = html.escape
    runs, checks = report.runs, report.checks
    frames = list(runs)
    cls = {VERDICT_PASS: "pass", VERDICT_FAIL: "fail"}.get(report.verdict, "na")
    verdict = (
        f'<span class="verdict {cls}" data-verdict="{e(report.verdict)}">'
        f"{e(report.headline)}</span>"
    )
    failed = report.problems()
    if failed:  # every failed check by name, the rods with their reasons
        verdict += '<ul class="failed">' + "".join(f"<li>{e(x)}</li>" for x in failed) + "</ul>"
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>ropewind report: {e(scenario.name)}</title><style>{PAGE_CSS}</style></head><body>",
        f"<h1>ropewind report: {e(scenario.name)}</h1>",
        f"<p>{verdict}</p>",
        "<p>"
        + " vs ".join(e(FRAME_LABELS.get(f, f)) for f in frames)
        + f" &middot; ropewind {e(__version__)} &middot; {e(now)} &middot; "
        f"whole run {report.elapsed_s:.1f} s wall time ({n_jobs} worker process"
        f"{'es' if n_jobs > 1 else ''}, {os.cpu_count()} cores, Python "
        f"{e(platform.python_version())})</p>",
    ]
    if report.truncated:
        t_end = max((r.summary.get("duration_s") or 0.0) for r in runs.values())
        parts.append(
            f'<p class="note"><b>Truncated run</b> (stopped at t ≈ {t_end:.1f} s with '
            "<code>--t-end</code>, a quick check): the path was not traversed to its end; checks "
            "that need the whole run (the final ϑ*, the rope on every rod) are n/a: "
            "<b>the rope was not checked</b>.</p>"
        )
    parts.append(
        '<nav><a href="#summary">summary</a><a href="#scenario">scenario</a>'
        '<a href="#animation">3D</a><a href="#figures">figures</a><a href="#rope">rope</a>'
        '<a href="#files">files</a></nav>'
    )
    # --- summary table
    head = "".join(f"<th>{e(f.upper())}</th>" for f in frames)
    chk_head = "".join(f"<th>{e(f.upper())} check</th>" for f in frames)
    rows = [
        f'<h2 id="summary">Summary: {" vs ".join(f.upper() for f in frames)}</h2>',
        '<p class="note">Spool orientation: '
        + (
            "the rope-plane law (<code>[orientation] rope_plane = true</code>): the spool axis "
            "kept normal to the rope that leaves the spool, from the thesis' §4.5.3 restated "
            "about each rod's axis"
            if scenario.orientation.rope_plane
            else "the thesis' law (§4.5.3, <code>[orientation] rope_plane = false</code>): the "
            "spool axis from the path alone"
        )
        + f", inclination {scenario.orientation.inclination_deg:g}°.</p>",
        f"<table><tr><th>quantity</th><th>unit</th>{head}<th>limit</th>{chk_head}</tr>",
    ]
    by_key = {fr: {c.limit.key: c for c in checks[fr]} for fr in frames}
    keys = [k for k in SUMMARY_LABELS if any(k in r.summary for r in runs.values())]
    keys += sorted({k for r in runs.values() for k in r.summary} - set(keys))
    # Lists and tables (rods, snag intervals, pre-flight) have their own sections and rows.
    keys = [
        k for k in keys
        if not any(isinstance(r.summary.get(k), list | dict) for r in runs.values())
    ]  # fmt: skip
    for k in keys:
        label, unit, digits = SUMMARY_LABELS.get(k, (k, "", 4))
        vals = "".join(
            f'<td class="num">{e(_fmt(runs[fr].summary.get(k), digits))}</td>' for fr in frames
        )
        lim = next((li for li in LIMITS if li.key == k), None)
        if lim is None:
            cells = "<td></td>" + "".join("<td></td>" for _ in frames)
        else:
            cells = f"<td>{e(lim.text)}</td>"
            for fr in frames:
                c = by_key[fr][k]
                cls = {True: "pass", False: "fail", None: "na"}[c.passed]
                note = f" ({e(c.note)})" if c.note else ""
                cells += f'<td class="{cls}">{c.verdict}{note}</td>'
        rows.append(f"<tr><td>{e(label)}</td><td>{e(unit)}</td>{vals}{cells}</tr>")
    rows += _rope_rows(runs, frames, checks)
    stages = "".join(
        '<td class="num">'
        + e(", ".join(f"{k} {v:.1f}" for k, v in runs[fr].stage_s.items()) or "–")
        + "</td>"
        for fr in frames
    )
    rows.append(
        "<tr><td>worker wall time</td><td>s</td>"
        + "".join(f'<td class="num">{runs[fr].wall_s:.1f}</td>' for fr in frames)
        + "<td></td>" * (1 + len(frames))
        + f"</tr><tr><td>worker stages</td><td>s</td>{stages}"
        + "<td></td>" * (1 + len(frames))
        + "</tr></table>"
    )
    rows.append(
        '<p class="note">Limits (constants in <code>ropewind.report</code>): '
        + "; ".join(e(f"{li.label} {li.text}") for li in LIMITS)
        + "; rope on each rod "
        + e(ROPE_RULE)
        + " (<code>ropewind.winding.rope.check_rope</code>, geometric model).</p>"
    )
    parts += rows
    # --- scenario
    sd = scenario.to_dict()
    parts.append('<h2 id="scenario">Scenario parameters</h2>')
    src = scenario.source_file
    parts.append(f"<p>file: <code>{e(str(src) if src else 'in memory')}</code></p>")
    parts.append("<div class='row'><table><tr><th>key</th><th>value</th></tr>")
    for k, v in _flatten(sd):
        parts.append(f"<tr><td><code>{e(k)}</code></td><td>{e(json.dumps(jsonable(v)))}</td></tr>")
    parts.append(
        "</table><table><tr><th>rod</th><th>base [m]</th><th>axis</th>"
        "<th>length [m]</th><th>radius [m]</th><th>turns</th></tr>"
    )
    for r in scenario.rods:
        parts.append(
            f"<tr><td>{e(r.name)}</td><td>{e(np.array2string(np.asarray(r.base), precision=4))}"
            f"</td><td>{e(np.array2string(np.asarray(r.axis), precision=3))}</td>"
            f'<td class="num">{r.length_m:g}</td><td class="num">{r.radius_m:g}</td>'
            f'<td class="num">{r.turns:g}</td></tr>'
        )
    parts.append("</table></div>")
    # --- 3D
    parts.append('<h2 id="animation">3D: arm, rods, path and rope</h2>')
    parts.append(
        '<p class="note">Offscreen-rendered animation: capsule links from the link poses of the '
        "logged joint angles, the rods, the desired path (dotted), the TCP trace so far (blue) "
        "and the free rope from the anchor to the spool (red). Interactive: "
        "<code>ropewind view DIR/fs/log.rwlog</code>.</p><div class='row'>"
    )
    for fr in frames:
        anim = runs[fr].animation
        if anim is not None:
            parts.append(_img(anim, f"3D animation {fr}", f"{FRAME_LABELS.get(fr, fr)}."))
    parts.append("</div>")
    # --- figures
    side = " (" + " and ".join(f.upper() for f in frames) + " side by side)"
    parts.append(f'<h2 id="figures">Figures{side if len(frames) > 1 else ""}</h2>')
    first = ["fig4_09_distance", "fig4_10_tangential", "fig4_11_theta", "fig4_12_transversal"]
    for name in first:
        if name in report.comparison:
            parts.append(_img(report.comparison[name], name, COMPARISON_FIGURES[name][2]))
    parts.append("<div class='row'>")
    for fr in frames:
        p = runs[fr].figures.get("fig4_13_path3d")
        if p is not None:
            num = {"fs": "4.13", "pt": "4.14"}.get(fr, "4.13/4.14")
            parts.append(
                _img(
                    p,
                    f"path3d {fr}",
                    f"The path in 3D with the spool vector B and its desired "
                    f"B_d at exemplary points, {FRAME_LABELS.get(fr, fr)} (Fig. {num}).",
                )
            )
    parts.append("</div>")
    for name in COMPARISON_FIGURES:
        if name not in first and name in report.comparison:
            parts.append(_img(report.comparison[name], name, COMPARISON_FIGURES[name][2]))
    # --- real-time timing (ropewind execute)
    timed = [fr for fr in frames if "timing" in runs[fr].figures]
    if timed:
        parts.append('<h2 id="timing">Real-time execution: cycle times</h2>')
        for fr in timed:
            s = runs[fr].summary
            parts.append(
                f"<p>{e(fr.upper())}: {s.get('cycles')} cycles, "
                f"{s.get('deadline_misses')} deadline misses "
                f"({100 * (s.get('deadline_miss_ratio') or 0.0):.3f} %), cycle p99 "
                f"{e(_fmt(s.get('cycle_us_p99'), 1))} µs, round trip p99 "
                f"{e(_fmt(s.get('rtt_us_p99'), 1))} µs, {s.get('packets_lost')} packets "
                "lost.</p>"
            )
            parts.append(
                _img(
                    runs[fr].figures["timing"],
                    f"timing {fr}",
                    "Histogram of the cycle computation time (state taken to command "
                    "sent) and of the round trip (command sent to the state it produced "
                    "received), log scale; the period is the deadline.",
                )
            )
    # --- rope
    parts.append('<h2 id="rope">Rope wrap per rod</h2>')
    if "rope_wrap" in report.comparison:
        parts.append(
            _img(
                report.comparison["rope_wrap"],
                "rope wrap",
                "Rope wrap angle per rod (ropewind.winding.rope.check_rope, geometric).",
            )
        )
    else:
        notes = {r.rope_note for r in runs.values() if r.rope_note}
        parts.append(
            '<p class="note">No rope check in this report: '
            + e("; ".join(sorted(notes)) or "not available")
            + ".</p>"
        )
    # --- files
    parts.append('<h2 id="files">Files</h2><ul>')
    parts.append('<li><a href="summary.json">summary.json</a></li>')
    for fr in frames:
        rel = (
            runs[fr].out_dir.relative_to(report.out_dir)
            if _is_rel(runs[fr].out_dir, report.out_dir)
            else None
        )
        if rel is not None:
            parts.append(
                f'<li>{e(fr.upper())}: <a href="{e(rel.as_posix())}/log.rwlog">log.rwlog</a>, '
                f'<a href="{e(rel.as_posix())}/summary.json">summary.json</a>, '
                f'<a href="{e(rel.as_posix())}/figures/">figures/</a></li>'
            )
    parts.append("</ul></body></html>")
    report.html_path.write_text("\n".join(parts), encoding="utf-8")
    return report.html_path


def _is_rel(p: Path, base: Path) -> bool:
    try:
        p.relative_to(base)
    except ValueError:
        return False
    return True


def _rope_rows(runs: Mapping[str, FrameRun], frames: list[str],
               checks: Mapping[str, Sequence[Check]]) -> list[str]:  # fmt: skip
    """Table rows of the rope check: per rod the final wrap and its state, the rule and the
    verdict per frame with the reasons of a rod that is not wound."""
    e = html.escape
    rope = {fr: [c for c in checks[fr] if c.is_rope] for fr in frames}
    infos = {fr: rod_infos(runs[fr].summary) for fr in frames}
    keys: list[str] = []
    for fr in frames:
        for c in rope[fr]:
            if c.limit.key not in keys:
                keys.append(c.limit.key)
    out = []
    for key in keys:
        name = key.split(".", 1)[-1]
        by_fr = {fr: next((c for c in rope[fr] if c.limit.key == key), None) for fr in frames}
        first = next(c for c in by_fr.values() if c is not None)
        vals = ""
        for fr in frames:
            i = infos[fr].get(name)
            if i is None:
                vals += '<td class="num">–</td>'
                continue
            w = i.get("final_wrap_deg")
            state = (
                "wound" if i.get("wound") else ("slid off" if i.get("slid_off") else "not wound")
            )
            w_txt = "–" if w is None else f"{float(w):.0f}°"
            vals += f'<td class="num">{e(w_txt)} ({e(state)})</td>'
        cells = ""
        for fr in frames:
            check = by_fr[fr]
            if check is None:
                cells += '<td class="na">–</td>'
                continue
            cls = {True: "pass", False: "fail", None: "na"}[check.passed]
            note = f" ({e(check.note)})" if check.note else ""
            cells += f'<td class="{cls}">{check.verdict}{note}</td>'
        label = f"rope wound on rod {name} (final wrap)" if key != "rope" else first.limit.label
        out.append(
            f"<tr><td>{e(label)}</td><td>deg</td>{vals}<td>{e(first.limit.text)}</td>{cells}</tr>"
        )
    return out
