"""The report as a user sees it: ``ropewind run`` writes report.html, summary.json and the
per-frame folders; the page is self-contained and every figure loads in headless Chromium.

A truncated run (``--t-end``) keeps this fast; one end-to-end test runs the default scenario.
"""

from __future__ import annotations

import ast
import contextlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ropewind import cli, report
from ropewind.plotting import COMPARISON_FIGURES

T_END_S = 6.5  # [s]: approach, switch-on and 1.5 s of traversal (starts at 5 s)
REQUIRED_SUMMARY_KEYS = {
    "status",
    "final_theta",
    "max_path_distance_mm",
    "max_torque_ratio",
    "max_joint_velocity_ratio",
    "min_joint_limit_margin_deg",
    "wall_time_s",
    "version",
}
CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


PROGRESS = []  # (text, fraction) as quick_report's run reported them through the callback


@contextlib.contextmanager
def _recording_bar(desc, off):
    """Stands in for the command line's bar: records what the pipeline's callback is told."""
    yield lambda text, fraction: PROGRESS.append((text, fraction))


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "out"
    with pytest.MonkeyPatch.context() as mp:  # the bar as the CLI draws it, recorded
        mp.setattr(cli, "_progress_bar", _recording_bar)
        code = cli.main(["run", "--out", str(out), "--t-end", str(T_END_S)])
    return out, code


def expected_figures() -> set[str]:
    """The data-figure names report.html must show (independent of report.expected_images)."""
    names = set(COMPARISON_FIGURES) | {"fig4_13_path3d", "arm_3d"}
    if report.rope_check_available():
        names.add("rope_wrap")
    return names


def expected_image_count() -> int:
    # comparison figures once; the 3D path (Fig. 4.13/4.14) and the animation once per frame
    return len(COMPARISON_FIGURES) + 2 + 2 + (1 if report.rope_check_available() else 0)


def test_run_writes_the_report_folder(quick_report):
    out, code = quick_report
    assert code == cli.EXIT_INCOMPLETE  # cut short: the checks so far pass, the rope unchecked
    for f in ("report.html", "summary.json"):
        assert (out / f).is_file()
    for fr in ("fs", "pt"):
        d = out / fr
        assert (d / "log.rwlog").is_file() and (d / "summary.json").is_file()
        pngs = {p.stem for p in (d / "figures").glob("*.png")}
        assert {"fig4_09_distance", "fig4_13_path3d", "fig4_16_torques"} <= pngs
        assert (d / "figures" / "arm_3d.gif").read_bytes()[:3] == b"GIF"


def test_the_workers_progress_reaches_the_callback(quick_report):
    """The run's progress comes through the callback (from the worker processes): what each
    frame is doing and the fraction of the run done, rising to 1."""
    quick_report  # noqa: B018 - the run that recorded PROGRESS
    assert PROGRESS, "no progress reported"
    fractions = [f for _, f in PROGRESS]
    assert all(0.0 <= f <= 1.0 for f in fractions)
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    texts = [t for t, _ in PROGRESS]
    assert any("fs: simulating" in t for t in texts) and any("figures" in t for t in texts)
    # the simulation's own progress (t of t_end) between its start and the figures
    assert any(0.0 < f < 0.7 / 2 for t, f in PROGRESS if "simulating" in t)
    assert texts[-1] == "comparison figures"


def test_run_report_refuses_a_progress_that_is_not_a_callback(tmp_path):
    from ropewind.exceptions import InvalidInputError
    from ropewind.sim.scenario import default_scenario

    with pytest.raises(InvalidInputError, match="progress must be a callable"):
        report.run_report(default_scenario(), tmp_path / "out", progress=True)
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_progress_bar_of_a_run():
    from ropewind.sim.progress import CallbackBar, progress_bar

    seen = []
    bar = progress_bar(lambda t, total: seen.append((t, total)), 46.54, "simulate fs", "s sim")
    assert isinstance(bar, CallbackBar) and bar.total == 46.5
    bar.n = 12.3
    bar.refresh()
    bar.close()
    assert seen == [(12.3, 46.5), (12.3, 46.5)]
    assert progress_bar(False, 46.5, "simulate fs", "s sim") is None


LOWER_LAYERS = ("sim", "rt", "control", "winding", "path", "frames", "robot")
TOP_LAYER = ("ropewind.report", "ropewind.sweep", "ropewind.cli", "ropewind.cli_parser",
             "ropewind.viewer", "ropewind.plotting")  # fmt: skip


def test_lower_layers_do_not_import_the_report_cli_viewer_or_plotting():
    """sim/, rt/ and below never import the top layer, not even inside a function."""
    root = Path(report.__file__).parent.parent
    found = []
    for layer in LOWER_LAYERS:
        for path in (root / layer).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module:
                    names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                for n in names:
                    if any(n == t or n.startswith(t + ".") for t in TOP_LAYER):
                        found.append(f"{path.relative_to(root)}:{node.lineno} imports {n}")
    assert not found, found


def test_summary_json_has_both_frames(quick_report):
    out, _ = quick_report
    s = json.loads((out / "summary.json").read_text())
    assert set(s) == {"fs", "pt"}
    for fr in ("fs", "pt"):
        assert REQUIRED_SUMMARY_KEYS <= set(s[fr])
        assert s[fr]["frame"] == fr
        per_frame = json.loads((out / fr / "summary.json").read_text())
        assert s[fr] == per_frame  # the same keys and values as `ropewind simulate` writes


def test_report_is_self_contained(quick_report):
    out, _ = quick_report
    text = (out / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'<img[^>]*\ssrc="([^"]*)"', text)
    assert len(srcs) == expected_image_count()
    assert all(s.startswith(("data:image/png;base64,", "data:image/gif;base64,")) for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', text)  # no external URLs
    assert "<link" not in text and "<script" not in text
    # the table at the top: every limit, the scenario, version and time
    for lim in report.LIMITS:
        assert lim.label in text
    assert "Scenario parameters" in text and "rope.tension_N" in text
    assert "ropewind 0" in text and "wall time" in text
    assert "Truncated run" in text and "the rope was not checked" in text
    # the banner: incomplete, never PASS for a run whose rope was not checked
    # (in the page's words: an embedded image's base64 may spell anything, "PASS" included)
    words = re.sub(r"data:image/[a-z]+;base64,[A-Za-z0-9+/=]+", "", text)
    assert 'data-verdict="INCOMPLETE"' in text and "PASS" not in words
    for rod in ("A", "B", "C"):
        assert f"rope wound on rod {rod}" in text


def _chromium_or_skip():
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the Python package selenium (pip install -e '.[test]')")
    if missing:
        msg = (
            "the headless-browser test of report.html needs " + ", ".join(missing) + " (Debian: "
            "apt-get install chromium chromium-driver; .ci/run installs them)"
        )
        if os.environ.get("CI"):
            pytest.fail("CI is set but " + msg)
        pytest.skip(msg)


def test_report_figures_load_in_headless_chromium(quick_report, tmp_path):
    _chromium_or_skip()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.support.ui import WebDriverWait

    out, _ = quick_report
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    for a in CHROMIUM_ARGS:
        opts.add_argument(a)
    opts.add_argument(f"--user-data-dir={tmp_path / 'chromium-profile'}")
    drv = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=opts)
    try:
        drv.set_page_load_timeout(60)
        drv.get((out / "report.html").as_uri())
        WebDriverWait(drv, 30).until(
            lambda d: d.execute_script(
                "return document.readyState === 'complete' && "
                "Array.from(document.images).every(i => i.complete)"
            )
        )
        imgs = drv.execute_script(
            "return Array.from(document.images).map(i => "
            "[i.dataset.figure, i.complete, i.naturalWidth, i.naturalHeight])"
        )
        title = drv.title
    finally:
        drv.quit()
    assert "ropewind report" in title
    assert len(imgs) == expected_image_count()
    broken = [name for name, complete, w, h in imgs if not (complete and w > 0 and h > 0)]
    assert not broken, f"images that did not load: {broken}"
    assert {name for name, *_ in imgs} == expected_figures()


# --------------------------------------------------------------------------- the limits
def _rods(*reasons):
    """Rope summary rods A, B, ...: wound if its reasons are empty."""
    return [
        {"name": n, "wrap_deg": 350.0 if r else 380.0, "turns_required": 1.0, "wound": not r,
         "min_wrap_deg": 345.0, "slid_off": False, "reasons": list(r)}
        for n, r in zip("ABCDEF"[: len(reasons)], reasons, strict=True)
    ]  # fmt: skip


def _good_summary(**changes):
    s = {
        "status": "completed",
        "max_path_distance_mm": 0.05,
        "max_torque_ratio": 0.3,
        "max_joint_velocity_ratio": 0.7,
        "min_joint_limit_margin_deg": 5.0,
        "final_theta": 1.0,
        "rods": _rods((), ()),
    }
    s.update(changes)
    return s


def test_limit_constants():
    assert report.MAX_PATH_DISTANCE_MM == 1.0
    assert report.MAX_TORQUE_RATIO == 1.0 and report.MAX_JOINT_VELOCITY_RATIO == 1.0
    assert report.MIN_JOINT_LIMIT_MARGIN_DEG == 0.0 and report.MIN_FINAL_THETA == 0.999
    assert report.REQUIRED_STATUS == "completed"


@pytest.mark.parametrize(
    ("key", "bad", "edge_ok"),
    [
        ("max_path_distance_mm", 1.001, 1.0),
        ("max_torque_ratio", 1.01, 1.0),
        ("max_joint_velocity_ratio", 1.2, 1.0),
        ("min_joint_limit_margin_deg", 0.0, 0.01),
        ("final_theta", 0.998, 0.999),
        ("status", "aborted", "completed"),
    ],
)
def test_check_summary_each_limit(key, bad, edge_ok):
    assert all(c.passed for c in report.check_summary(_good_summary(**{key: edge_ok})))
    checks = {c.limit.key: c for c in report.check_summary(_good_summary(**{key: bad}))}
    assert checks[key].passed is False
    assert all(c.passed for k, c in checks.items() if k != key)


def test_check_summary_truncated_and_missing():
    checks = {c.limit.key: c for c in report.check_summary(_good_summary(final_theta=0.1), True)}
    assert checks["final_theta"].passed is None and checks["final_theta"].verdict == "n/a"
    checks = {c.limit.key: c for c in report.check_summary(_good_summary(max_torque_ratio=None))}
    assert checks["max_torque_ratio"].passed is False


def test_the_rope_is_a_check():
    checks = report.check_summary(_good_summary())
    assert [c.limit.key for c in checks][-2:] == ["rope.A", "rope.B"]
    assert report.verdict_of(checks) == report.VERDICT_PASS
    bad = report.check_summary(_good_summary(rods=_rods((), ["snag 2.5 s (51.50-54.00 s)"])))
    rope_b = bad[-1]
    assert rope_b.passed is False and rope_b.note == "snag 2.5 s (51.50-54.00 s)"
    assert rope_b.describe() == "rope on rod B (350 deg): NOT wound: snag 2.5 s (51.50-54.00 s)"
    assert report.verdict_of(bad) == report.VERDICT_FAIL
    # the summary's truncated flag applies when no argument is given
    cut = report.check_summary(_good_summary(truncated=True))
    assert [c.passed for c in cut if c.is_rope] == [None, None]
    assert report.verdict_of(cut) == report.VERDICT_INCOMPLETE


@pytest.mark.parametrize(
    ("changes", "note"),
    [
        ({"rods": []}, "no rope check in the summary"),
        ({"rope_error": "rope check failed: ValueError: x"}, "rope check failed: ValueError: x"),
    ],
)
def test_a_rope_that_was_not_checked_fails_a_whole_run(changes, note):
    checks = report.check_summary(_good_summary(**changes))
    assert checks[-1].limit.key == "rope" and checks[-1].passed is False
    assert checks[-1].note == note
    v = report.summary_verdict(_good_summary(**changes))
    assert v["verdict"] == "FAIL" and v["wound_all"] is False
    cut = report.check_summary(_good_summary(truncated=True, **changes))
    assert cut[-1].passed is None and report.verdict_of(cut) == report.VERDICT_INCOMPLETE


def test_an_invalid_physics_result_fails_the_rope():
    v = report.summary_verdict(_good_summary(rope_method="mujoco", rope_valid=False))
    assert v["verdict"] == "FAIL" and v["wound_all"] is False
    notes = [c["note"] for c in v["checks"] if c["key"].startswith("rope.")]
    assert notes == ["the physics check is invalid (its gates failed)"] * 2


def _fake_report(tmp_path, summaries, truncated=False):
    runs = {fr: report.FrameRun(fr, tmp_path / fr, tmp_path / fr / "log.rwlog", s)
            for fr, s in summaries.items()}  # fmt: skip
    return report.Report(tmp_path, tmp_path / "report.html", tmp_path / "summary.json", runs,
                         {fr: report.check_summary(s) for fr, s in summaries.items()}, 1.0,
                         truncated, {})  # fmt: skip


def _banner(html_text):
    m = re.search(r'<span class="verdict (\w+)" data-verdict="(\w+)">([^<]*)</span>(<ul '
                  r'class="failed">.*?</ul>)?', html_text, re.S)  # fmt: skip
    assert m, "no verdict banner"
    return m.group(1), m.group(2), m.group(3), re.findall(r"<li>([^<]*)</li>", m.group(4) or "")


def test_html_banner_names_each_rod_that_is_not_wound(tmp_path):
    from ropewind.sim.scenario import default_scenario

    fs = _good_summary(frame="fs", rods=_rods((), ["snag 6.4 s (25.10-30.60 s)"]))
    pt = _good_summary(frame="pt", rods=_rods(["short by 40 deg (320 of 360 deg)"], ()))
    rep = _fake_report(tmp_path, {"fs": fs, "pt": pt})
    text = report.write_html(rep, default_scenario()).read_text(encoding="utf-8")
    cls, verdict, head, items = _banner(text)
    assert (cls, verdict) == ("fail", "FAIL")
    assert head == "FAIL: 2 checks failed (2 rods not wound)"
    assert items == [
        "[fs] rope on rod B (350 deg): NOT wound: snag 6.4 s (25.10-30.60 s)",
        "[pt] rope on rod A (350 deg): NOT wound: short by 40 deg (320 of 360 deg)",
    ]
    assert "PASS" not in text


def test_html_banner_pass_and_incomplete(tmp_path):
    from ropewind.sim.scenario import default_scenario

    ok = _fake_report(tmp_path, {"pt": _good_summary(frame="pt")})
    text = report.write_html(ok, default_scenario()).read_text(encoding="utf-8")
    assert _banner(text) == ("pass", "PASS", "PASS: every check within its limit, every rod "
                             "wound", [])  # fmt: skip
    cut = _fake_report(tmp_path, {"pt": _good_summary(frame="pt", truncated=True,
                                                      duration_s=8.0)}, truncated=True)  # fmt: skip
    text = report.write_html(cut, default_scenario()).read_text(encoding="utf-8")
    cls, verdict, head, items = _banner(text)
    assert (cls, verdict, items) == ("na", "INCOMPLETE", [])
    assert head == ("INCOMPLETE: run cut short at t = 8.0 s: the rope (rods A, B) and final ϑ* "
                    "were not checked; every check that ran passed")  # fmt: skip
    assert "PASS" not in text and "the rope was not checked" in text


# --------------------------------------------------------------------------- end to end
@pytest.mark.slow
def test_ropewind_run_default_scenario_end_to_end(tmp_path):
    """The README's first command: the full default scenario, FS and PT, in ~40-90 s."""
    out = tmp_path / "ropewind-out"
    exe = shutil.which("ropewind")
    cmd = [exe] if exe else [sys.executable, "-m", "ropewind.cli"]
    p = subprocess.run(
        [*cmd, "run", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert "Traceback" not in p.stderr
    s = json.loads((out / "summary.json").read_text())
    for fr in ("fs", "pt"):
        assert s[fr]["status"] == "completed" and s[fr]["truncated"] is False
        assert s[fr]["final_theta"] >= report.MIN_FINAL_THETA
        # a whole run: every check is judged, the rope included (PASS or FAIL, never n/a)
        assert all(c["passed"] in (True, False) for c in s[fr]["checks"]), s[fr]["checks"]
        assert s[fr]["verdict"] in ("PASS", "FAIL")
        assert s[fr]["wound_all"] == all(r["wound"] for r in s[fr]["rods"])
    # whether the rope winds is the scenario's business; the exit code and the banner must say
    # what the summaries say
    passed = all(s[fr]["verdict"] == "PASS" for fr in ("fs", "pt"))
    assert p.returncode == (0 if passed else 1), p.stdout + p.stderr
    text = (out / "report.html").read_text(encoding="utf-8")
    assert _banner(text)[1] == ("PASS" if passed else "FAIL") and "Truncated run" not in text
    assert (p.stdout.splitlines()[-1].startswith("PASS: ") if passed
            else "FAIL: " in p.stdout.splitlines()[-1])  # fmt: skip
    for fr in ("fs", "pt"):
        for r in s[fr]["rods"]:
            if not r["wound"]:  # each rod that is not wound is named, with its reasons
                assert f"[{fr}] rope on rod {r['name']}" in p.stdout
                assert "; ".join(r["reasons"]) in p.stdout
    assert len(re.findall(r"<img ", text)) == expected_image_count()
