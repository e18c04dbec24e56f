"""The sweep's page: ``DIR/report.html`` with its figures in ``DIR/figures/``, written at the end
of every sweep (a resumed one too) from ``results.csv``'s rows.

Sections, in order: the success rate per frame with its 95 % Wilson interval
(:func:`ropewind.sweep.stats.success_rates`); the key that separates success from failure most
and the statistics of every key (:mod:`ropewind.sweep.outcomes` says what they are); per varied
key a figure (left: the key's value against the max path distance, one dot per run, green for
a success, red for a failure, grey crosses at 0 for runs without one: they raised, or were cut
before the traversal; right: the binned success rate with its interval, one series per frame)
and the table of its bins; the worst runs with links to their
``runs/<sample>_<frame>/summary.json``; the abort reasons counted. The page uses the report's
style sheet (:data:`ropewind.report.html.PAGE_CSS`); the figures are PNG files next to it
(links relative to ``DIR``), drawn with matplotlib's object-oriented API (no pyplot state).

The numbers on the page carry ``data-`` attributes with their exact values (``repr``), so a
test can check them against :mod:`ropewind.sweep.stats`.
"""

from __future__ import annotations

import datetime as _dt
import html
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ropewind import __version__
from ropewind.plotting import FRAME_LABELS
from ropewind.report.html import PAGE_CSS
from ropewind.sweep.outcomes import (
    CHOICE,
    OFFSET,
    KeyOutcome,
    abort_counts,
    key_outcomes,
    separating_key,
    worst_runs,
)
from ropewind.sweep.spec import SweepSpec
from ropewind.sweep.stats import FrameRate, success_rates

__all__ = ["FIGURE_DPI", "figure_name", "write_report"]

#: Resolution of the figures [dots per inch].
FIGURE_DPI = 90
_COLOURS = {"fs": "#0969da", "pt": "#bf3989"}
_e = html.escape


def figure_name(key: str) -> str:
    """The file name of a key's figure in ``DIR/figures/`` (``key_rods_0_.base.png``)."""
    return "key_" + re.sub(r"[^A-Za-z0-9.]+", "_", key) + ".png"


def _key_figure(path: Path, key: str, outs: Sequence[KeyOutcome]) -> Path:
    """The key's figure: value vs max path distance, and the binned success rate."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 3.4), layout="constrained")
    ax_s, ax_r = fig.subplots(1, 2)
    kind = outs[0].kind
    xlabel = f"‖{key} − own point‖ [m]" if kind == OFFSET else key
    markers = {"fs": "o", "pt": "s"}
    for o in outs:
        x, d, ok = np.asarray(o.x), np.asarray(o.distance_mm), np.asarray(o.success, bool)
        jit = 0.08 * (list(FRAME_LABELS).index(o.frame) - 0.5) if kind == CHOICE else 0.0
        has = np.isfinite(d)
        m = markers.get(o.frame, "o")
        for sel, colour, what in ((ok & has, "#1a7f37", "success"),
                                  (~ok & has, "#cf222e", "failure")):  # fmt: skip
            if sel.any():
                ax_s.scatter(x[sel] + jit, d[sel], s=18, c=colour, marker=m, alpha=0.75,
                             label=f"{o.frame} {what}")  # fmt: skip
        if (~has).any():
            ax_s.scatter(x[~has] + jit, np.zeros((~has).sum()), s=24, c="#6e7781", marker="x",
                         label=f"{o.frame} no path distance")  # fmt: skip
        centres = [(b.lo + b.hi) / 2 for b in o.bins if b.runs]
        rates = np.array([b.rate for b in o.bins if b.runs])
        err = np.array([[max(0.0, b.rate - b.low), max(0.0, b.high - b.rate)]
                        for b in o.bins if b.runs]).T  # fmt: skip
        if len(rates):
            line = "" if kind == CHOICE else "-"  # a choice's values are not on a line
            ax_r.errorbar(np.asarray(centres) + jit, rates, yerr=err, fmt=m + line, capsize=3,
                          color=_COLOURS.get(o.frame), label=o.frame)  # fmt: skip
    if kind == CHOICE:
        labels = [b.label for b in outs[0].bins]
        for ax in (ax_s, ax_r):
            ax.set_xticks(range(len(labels)), [lab[:14] for lab in labels], fontsize=8)
    ax_s.set(xlabel=xlabel, ylabel="max path distance [mm]", title="each run")
    ax_r.set(xlabel=xlabel, ylabel="success rate [-]", ylim=(-0.05, 1.05),
             title="success rate per bin, 95 % Wilson interval")  # fmt: skip
    for ax in (ax_s, ax_r):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.savefig(path, dpi=FIGURE_DPI)
    return path


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _num(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _rate_cells(rate: float, low: float, high: float) -> str:
    return (
        f'<td class="num" data-rate="{rate!r}">{_pct(rate)}</td>'
        f'<td class="num" data-low="{low!r}" data-high="{high!r}">'
        f"{_pct(low)} – {_pct(high)}</td>"
    )


def _rates_table(rates: Sequence[FrameRate]) -> str:
    rows = "".join(
        f'<tr data-frame="{_e(r.frame)}"><td>{_e(FRAME_LABELS.get(r.frame, r.frame))}</td>'
        f'<td class="num" data-runs="{r.runs}">{r.runs}</td>'
        f'<td class="num" data-successes="{r.successes}">{r.successes}</td>'
        f'<td class="num">{r.errors}</td>{_rate_cells(r.rate, r.low, r.high)}</tr>'
        for r in rates
    )
    return (
        '<table id="rates"><tr><th>frame</th><th>runs</th><th>successes</th><th>errors</th>'
        f"<th>success rate</th><th>95 % Wilson interval</th></tr>{rows}</table>"
    )


def _separation(outs: Sequence[KeyOutcome]) -> str:
    best = separating_key(outs)
    head = ""
    if best is not None and best.separation > 0:
        how = (
            f"the success rates of its values differ by up to {_pct(best.spread)}"
            if best.kind == CHOICE
            else f"Somers' D of its value against success {best.separation:.2f}; its bins' "
            f"success rates differ by up to {_pct(best.spread)}"
        )
        head = (
            f'<p id="separating" data-key="{_e(best.key)}">The key that separates success from '
            f"failure most: <b><code>{_e(best.key)}</code></b> ({_e(best.frame)}): {how}.</p>"
        )
    elif best is not None:
        head = (
            '<p id="separating" data-key="">No key separates success from failure: within '
            "each frame every run succeeded or every run failed (as every run of a truncated "
            "sweep does), or no key matters. The rank correlation with the max path distance "
            f"is largest for <code>{_e(best.key)}</code> ({_e(best.frame)}).</p>"
            if best.rho is not None
            else '<p id="separating" data-key="">No key separates success from failure.</p>'
        )
    rows = "".join(
        f'<tr data-key="{_e(o.key)}" data-frame="{_e(o.frame)}"><td><code>{_e(o.key)}</code></td>'
        f"<td>{_e(o.frame)}</td><td>{_e(o.kind)}</td>"
        f'<td class="num" data-separation="{o.separation!r}">{o.separation:.2f}</td>'
        f'<td class="num" data-spread="{o.spread!r}">{_pct(o.spread)}</td>'
        f'<td class="num">{_num(o.rho)}</td></tr>'
        for o in outs
    )
    return (
        f'{head}<p class="note">separation: for a number (a jittered point: its offset norm) '
        "Somers' D = |2 AUC − 1|, AUC the probability that a success's value exceeds a "
        "failure's (1: a threshold on the key splits successes from failures; 0: the key does "
        "not matter); for a choice the spread. spread: the largest difference of two bins' "
        "success rates (up to 5 bins of equal counts for a number, one per value for a "
        "choice); noisy with few runs per bin. ρ: Spearman's rank correlation between the "
        "key's value and the run's max path distance (runs without one left out). The key of "
        "the largest separation is named, ties broken by |ρ|.</p>"
        '<table id="separation"><tr><th>key</th><th>frame</th><th>value</th>'
        "<th>separation</th><th>spread</th>"
        f"<th>ρ (value, max path distance)</th></tr>{rows}</table>"
    )


def _bins_table(outs: Sequence[KeyOutcome]) -> str:
    rows = "".join(
        f'<tr data-frame="{_e(o.frame)}"><td>{_e(o.frame)}</td><td>{_e(b.label)}</td>'
        f'<td class="num">{b.runs}</td><td class="num">{b.successes}</td>'
        f"{_rate_cells(b.rate, b.low, b.high)}</tr>"
        for o in outs
        for b in o.bins
    )
    return (
        '<table class="bins"><tr><th>frame</th><th>bin</th><th>runs</th><th>successes</th>'
        f"<th>success rate</th><th>95 % Wilson interval</th></tr>{rows}</table>"
    )


def _worst_table(out_dir: Path, rows: Sequence[Mapping[str, str]]) -> str:
    cells = []
    for w in worst_runs(out_dir, rows):
        r = w.row
        link = f'<a href="{_e(w.link)}">{_e(w.link)}</a>' if w.link else "–"
        why = r.get("abort_reason") or r.get("error") or ""
        cells.append(
            f"<tr><td>{_e(r['sample'])}</td><td>{_e(r['frame'])}</td><td>{_e(r['status'])}</td>"
            f"<td>{_e(r.get('verdict', ''))}</td><td>{_e(why[:160])}</td>"
            f'<td class="num">{_e(r.get("max_path_distance_mm") or "–")}</td><td>{link}</td></tr>'
        )
    return (
        '<table id="worst"><tr><th>sample</th><th>frame</th><th>status</th><th>verdict</th>'
        "<th>abort reason / error</th><th>max path distance [mm]</th><th>run</th></tr>"
        f"{''.join(cells)}</table>"
    )


def _aborts_table(rows: Sequence[Mapping[str, str]], frames: Sequence[str]) -> str:
    counts = abort_counts(rows, frames)
    reasons = sorted({k for c in counts.values() for k in c})
    if not reasons:
        return '<p id="aborts">No run failed.</p>'
    head = "".join(f"<th>{_e(fr)}</th>" for fr in frames)
    body = "".join(
        f"<tr><td>{_e(k)}</td>"
        + "".join(f'<td class="num">{counts[fr][k]}</td>' for fr in frames)
        + "</tr>"
        for k in reasons
    )
    return (
        "<p>Runs per way of failing: an abort by its check (the check's name), a run that "
        "raised by its status, and runs that completed without winding every rod.</p>"
        f'<table id="aborts"><tr><th>reason</th>{head}</tr>{body}</table>'
    )


def write_report(spec: SweepSpec, out_dir: str | Path, rows: Sequence[Mapping[str, str]]) -> Path:
    """Write ``DIR/report.html`` and ``DIR/figures/key_*.png`` from ``results.csv``'s rows.

    Args:
        spec: the sweep.
        out_dir: the sweep folder.
        rows: its ``results.csv`` rows (those recorded so far).

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    rates = success_rates(rows, spec.frames)
    outs = key_outcomes(spec, rows)
    n_runs = len(rows)
    parts = [
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
        f"<title>ropewind sweep: {_e(spec.scenario.name)}</title><style>{PAGE_CSS}</style>"
        "</head><body>",
        f"<h1>Sweep of {_e(spec.scenario.name)}</h1>",
        f'<p class="note">{n_runs} of {spec.runs} runs recorded ({spec.samples} samples x '
        f"{len(spec.frames)} frames, seed {spec.seed}"
        + (f", every run cut at t = {spec.t_end_s:g} s" if spec.t_end_s is not None else "")
        + f"); ropewind {_e(__version__)}, written "
        f"{_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}. Varied: "
        + ", ".join(f"<code>{_e(v.key)}</code> ({_e(v.describe())})" for v in spec.vary)
        + ".</p>",
        '<nav><a href="#rate">success rate</a><a href="#keys">keys</a>'
        '<a href="#worst-runs">worst runs</a><a href="#abort-reasons">abort reasons</a></nav>',
        '<h2 id="rate">Success rate</h2><p>A run succeeds when it completed and every rod is '
        "wound (<code>status = completed</code>, <code>wound_all = true</code>).</p>",
        _rates_table(rates),
        '<h2 id="keys">Outcome against each varied key</h2>',
        _separation(outs),
    ]
    for key in spec.keys:
        mine = [o for o in outs if o.key == key]
        parts.append(f'<h3 data-key="{_e(key)}"><code>{_e(key)}</code></h3>')
        if rows:
            png = _key_figure(fig_dir / figure_name(key), key, mine)
            parts.append(
                f'<figure><img src="figures/{_e(png.name)}" alt="{_e(key)}">'
                f"<figcaption>{_e(key)}: left, each run's max path distance; right, the "
                "success rate per bin with its 95 % Wilson interval.</figcaption></figure>"
            )
        parts.append(_bins_table(mine))
    parts += [
        '<h2 id="worst-runs">Worst runs</h2><p class="note">Failures first (runs that raised '
        "before the others), then by the largest max path distance.</p>",
        _worst_table(out, rows),
        '<h2 id="abort-reasons">Why runs failed</h2>',
        _aborts_table(rows, spec.frames),
        "</body></html>",
    ]
    page = out / "report.html"
    tmp = page.with_suffix(".html.tmp")
    tmp.write_text("\n".join(parts), encoding="utf-8")
    tmp.replace(page)
    return page
