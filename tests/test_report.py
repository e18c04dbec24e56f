"""The report as a user sees it: ``ropewind run`` writes report.html, summary.json and the
per-frame folders; the page is self-contained and every figure loads in headless Chromium.

A truncated run (``--t-end``) keeps this fast; one end-to-end test runs the default scenario.
"""

from __future__ import annotations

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


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "out"
    code = cli.main(["run", "--out", str(out), "--t-end", str(T_END_S), "--no-progress"])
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
    assert code == 0
    for f in ("report.html", "summary.json"):
        assert (out / f).is_file()
    for fr in ("fs", "pt"):
        d = out / fr
        assert (d / "log.rwlog").is_file() and (d / "summary.json").is_file()
        pngs = {p.stem for p in (d / "figures").glob("*.png")}
        assert {"fig4_09_distance", "fig4_13_path3d", "fig4_16_torques"} <= pngs
        assert (d / "figures" / "arm_3d.gif").read_bytes()[:3] == b"GIF"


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
    assert "Truncated run" in text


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
def _good_summary(**changes):
    s = {
        "status": "completed",
        "max_path_distance_mm": 0.05,
        "max_torque_ratio": 0.3,
        "max_joint_velocity_ratio": 0.7,
        "min_joint_limit_margin_deg": 5.0,
        "final_theta": 1.0,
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
    assert p.returncode == 0, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    s = json.loads((out / "summary.json").read_text())
    for fr in ("fs", "pt"):
        assert s[fr]["status"] == "completed"
        assert s[fr]["final_theta"] >= report.MIN_FINAL_THETA
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "PASS" in text and "Truncated run" not in text
    assert len(re.findall(r"<img ", text)) == expected_image_count()
