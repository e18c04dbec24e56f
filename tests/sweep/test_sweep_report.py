"""DIR/report.html: written at the end of every sweep, it names every varied key, its rates and
intervals are stats.py's for the rows, its links resolve; the outcome statistics against
independent references (scipy's Spearman, counts by hand, the scenario's own rod position)."""

from __future__ import annotations

import html
import json
import math
import re

import numpy as np
import pytest
from scipy.stats import mannwhitneyu, spearmanr

from ropewind.sim.summary import RunSummary
from ropewind.sweep import load_sweep, read_results, run_sweep, success_rates
from ropewind.sweep import runner as runner_module
from ropewind.sweep.outcomes import abort_counts, key_outcomes, separating_key, worst_runs
from ropewind.sweep.report import figure_name

SWEEP = """\
scenario = "default"
samples = 12
seed = 5
frames = ["fs", "pt"]
[vary]
"rope.tension_N" = { uniform = [5.0, 7.0] }
"rods[0].base" = { jitter_m = 0.004 }
"motion.v_max_m_s" = { choice = [0.05, 0.07] }
"""
THRESHOLD_N = 6.0


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """A sweep with ``simulate`` replaced: a run winds iff its tension > 6 N (else it aborts
    with the path distance, the larger the lower the tension); the sample of the lowest tension
    raises with PT. Returns (spec, folder, outcome)."""
    d = tmp_path_factory.mktemp("report")
    (d / "sweep.toml").write_text(SWEEP)
    spec = load_sweep(d / "sweep.toml")
    tensions = [s.rope.tension_N for s in spec.scenarios]
    lowest = int(np.argmin(tensions))

    def fake(scenario, frame, log_path, t_end_s):
        i = tensions.index(scenario.rope.tension_N)
        if (i, frame) == (lowest, "pt"):
            raise ZeroDivisionError("a bug in one run")
        ok = scenario.rope.tension_N > THRESHOLD_N
        dist = 1.0 + 10.0 * (7.0 - scenario.rope.tension_N)

        class Result:
            summary = RunSummary(status="completed" if ok else "aborted", frame=frame,
                                 abort_reason="" if ok else "path_distance",
                                 verdict="PASS" if ok else "FAIL", wound_all=ok,
                                 max_path_distance_mm=dist)  # fmt: skip

        return Result()

    mp = pytest.MonkeyPatch()
    mp.setattr(runner_module, "simulate", fake)
    try:
        res = run_sweep(spec, d / "out", workers=1)
    finally:
        mp.undo()
    return spec, d / "out", res


def page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_the_report_is_written_and_names_every_varied_key_with_its_figure(swept):
    spec, out, _ = swept
    text = page(out)
    for key in spec.keys:
        assert f'<h3 data-key="{html.escape(key)}">' in text
        assert (out / "figures" / figure_name(key)).is_file()
        assert f'src="figures/{figure_name(key)}"' in text
    assert "path_distance" in text  # the abort reasons counted


def test_the_rates_and_intervals_in_it_are_those_of_stats_for_the_rows(swept):
    spec, out, res = swept
    table = page(out).split('<table id="rates">')[1].split("</table>")[0]
    rates = success_rates(read_results(out), spec.frames)
    assert rates == list(res.rates)
    for r in rates:
        row = table.split(f'<tr data-frame="{r.frame}">')[1].split("</tr>")[0]
        assert f'data-runs="{r.runs}"' in row and f'data-successes="{r.successes}"' in row
        assert f'data-rate="{r.rate!r}"' in row
        assert f'data-low="{r.low!r}" data-high="{r.high!r}"' in row
    assert 0 < rates[0].successes < rates[0].runs  # the fixture made both outcomes


def test_every_link_resolves_to_an_existing_file(swept):
    _, out, _ = swept
    text = page(out)
    links = re.findall(r'(?:href|src)="([^"#]+)"', text)
    assert any(lk.endswith("summary.json") for lk in links)
    assert any(lk.endswith("error.txt") for lk in links)  # the run that raised
    for lk in links:
        assert (out / html.unescape(lk)).is_file(), lk


def test_the_worst_runs_are_failures_first_then_by_the_largest_distance(swept):
    _, out, _ = swept
    rows = read_results(out)
    worst = worst_runs(out, rows, n=len(rows))
    assert worst[0].row["status"] == "error" and worst[0].link.endswith("error.txt")
    ok = [w.row["status"] == "completed" for w in worst]
    assert ok == sorted(ok)  # every failure before every success
    fails = [
        float(w.row["max_path_distance_mm"]) for w in worst[1:] if w.row["status"] != "completed"
    ]
    assert fails == sorted(fails, reverse=True)


def test_the_tension_separates_success_from_failure(swept):
    spec, out, _ = swept
    rows = read_results(out)
    best = separating_key(key_outcomes(spec, rows))
    assert best.key == "rope.tension_N" and best.separation == 1.0 and best.spread == 1.0
    assert '<p id="separating" data-key="rope.tension_N">' in page(out)


def test_the_key_statistics_against_independent_references(swept):
    spec, out, _ = swept
    rows = read_results(out)
    outs = {(o.key, o.frame): o for o in key_outcomes(spec, rows)}
    for fr in spec.frames:
        mine = [r for r in rows if r["frame"] == fr]
        # Spearman's rho of tension vs distance, by scipy
        t = [float(r["rope.tension_N"]) for r in mine]
        d = [float(r["max_path_distance_mm"] or "nan") for r in mine]
        keep = [i for i in range(len(t)) if math.isfinite(d[i])]
        ref = spearmanr([t[i] for i in keep], [d[i] for i in keep]).statistic
        assert outs[("rope.tension_N", fr)].rho == pytest.approx(ref, abs=1e-12)
        # Somers' D from scipy's Mann-Whitney U: |2 U / (n_success n_fail) - 1|
        ok = [r["status"] == "completed" and r["wound_all"] == "true" for r in mine]
        for key in ("rope.tension_N", "rods[0].base"):
            o = outs[(key, fr)]
            wins = [v for v, s in zip(o.x, ok, strict=True) if s]
            losses = [v for v, s in zip(o.x, ok, strict=True) if not s]
            u = mannwhitneyu(wins, losses).statistic
            ref = abs(2 * u / (sum(ok) * (len(ok) - sum(ok))) - 1)
            assert o.separation == pytest.approx(ref, abs=1e-12)
        # the numeric bins cover every run once
        assert sum(b.runs for b in outs[("rope.tension_N", fr)].bins) == len(mine)
        # a choice key: one bin per value, its rate counted by hand
        for b in outs[("motion.v_max_m_s", fr)].bins:
            sel = [r for r in mine if r["motion.v_max_m_s"] == b.label]
            wins = sum(r["status"] == "completed" and r["wound_all"] == "true" for r in sel)
            assert (b.runs, b.successes) == (len(sel), wins)
        # a jittered point: the distance from the scenario's own rod base
        own = np.asarray(spec.scenario.rods[0].base, dtype=float)
        norms = [np.linalg.norm(np.asarray(json.loads(r["rods[0].base"])) - own) for r in mine]
        assert outs[("rods[0].base", fr)].x == pytest.approx(norms, abs=1e-15)
        assert max(norms) <= 0.004
    counts = abort_counts(rows, spec.frames)
    by_hand = sum(r["abort_reason"] == "path_distance" for r in rows if r["frame"] == "fs")
    assert counts["fs"]["path_distance"] == by_hand and counts["pt"]["error"] == 1


def test_a_resumed_sweep_writes_the_report_again(swept):
    spec, out, _ = swept
    (out / "report.html").unlink()
    res = run_sweep(load_sweep(spec.source_file), out, workers=1)
    assert res.ran == 0 and (out / "report.html").is_file()


def test_failures_are_counted_by_their_kind():
    """Aborts by their check's name (not the run's own figures), raised runs by their status,
    and completed runs that did not wind every rod."""
    rows = [
        {"frame": "fs", "status": "aborted", "abort_reason": "path_distance: 20.1 mm > 20.0 mm",
         "wound_all": "false"},
        {"frame": "fs", "status": "aborted", "abort_reason": "path_distance: 26.7 mm > 20.0 mm",
         "wound_all": "false"},
        {"frame": "fs", "status": "aborted",
         "abort_reason": "joint_velocity_limit: joint 3: |dq| = 2.191 rad/s", "wound_all": "false"},
        {"frame": "fs", "status": "completed", "abort_reason": "", "wound_all": "false"},
        {"frame": "fs", "status": "completed", "abort_reason": "", "wound_all": "true"},
        {"frame": "fs", "status": "preflight_failed", "abort_reason": "", "wound_all": ""},
    ]  # fmt: skip
    c = abort_counts(rows, ["fs"])["fs"]
    assert c == {"path_distance": 2, "joint_velocity_limit": 1, "preflight_failed": 1,
                 "completed, a rod not wound": 1}  # fmt: skip
