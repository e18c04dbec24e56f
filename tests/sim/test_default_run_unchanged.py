"""The default run does not change unnoticed: its summaries equal the pinned ones to 1e-9.

``tests/data/default_run_summaries.json`` was first the ``summary.json`` that ``ropewind run``
wrote at commit dfbb3b9, before the architecture redesign (issue 14), which this test showed to
change no behaviour. It was re-pinned once, on purpose, when the rope-plane prior began to
fold back a frame vector more than 20° off a rod's axis (issue 15, ``docs/frames.md``): PT max
d 0.174 -> 0.180 mm, max |dq|/dq_max FS 0.458 -> 0.508 and PT 0.597 -> 0.519, max orientation
error FS 1.69 -> 1.95 deg and PT 6.22 -> 6.07 deg, the same wraps, both runs PASS (pinned from
a fresh copy of the tree with an empty numba cache: a stale cache of a changed kernel's callers
gives other figures). A
change of these figures must be deliberate: re-pin the file (the summaries of ``simulate`` for
both frames) and say why in the commit. It is a regression pin, not a correctness reference:
the figures in it are checked against independent physics by the other tests. Wall-clock
figures (step times, real-time factor) and the version are not compared.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ropewind.sim.closed_loop import simulate
from ropewind.sim.scenario import default_scenario

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "default_run_summaries.json"
WALL_CLOCK = {
    "controller_step_us_median",
    "controller_step_us_p99",
    "realtime_factor",
    "wall_time_s",
    "version",
}


def differences(want, got, where: str) -> list[str]:
    """Every place where ``got`` differs from ``want`` (floats to 1e-9, the rest exactly)."""
    if isinstance(want, dict):
        if not isinstance(got, dict) or set(want) != set(got):
            return [f"{where}: keys differ: {sorted(set(want) ^ set(got or {}))}"]
        return [d for k in want if k not in WALL_CLOCK
                for d in differences(want[k], got[k], f"{where}.{k}")]  # fmt: skip
    if isinstance(want, list):
        if not isinstance(got, list) or len(want) != len(got):
            return [f"{where}: {got!r} is not a list of {len(want)}"]
        return [d for i, (w, g) in enumerate(zip(want, got, strict=True))
                for d in differences(w, g, f"{where}[{i}]")]  # fmt: skip
    if isinstance(want, float) and isinstance(got, (int, float)) and not isinstance(got, bool):
        if math.isclose(want, got, rel_tol=1e-9, abs_tol=1e-9):
            return []
    elif want == got and type(want) is type(got):
        return []
    return [f"{where}: {got!r}, was {want!r}"]


def test_differences_finds_a_change():
    want = {"a": 1.0, "b": [{"c": "x"}], "wall_time_s": 3.0}
    assert differences(want, {"a": 1.0 + 1e-12, "b": [{"c": "x"}], "wall_time_s": 9.0}, "s") == []
    changed = {"a": 1.0 + 1e-6, "b": [{"c": "y"}], "wall_time_s": 3.0}
    assert len(differences(want, changed, "s")) == 2
    assert differences(want, {"a": 1.0, "b": []}, "s")


@pytest.mark.parametrize("frame", ["fs", "pt"])
def test_default_run_summary_is_unchanged(frame):
    want = json.loads(GOLDEN.read_text())[frame]
    summary = simulate(default_scenario(), frame=frame).summary
    got = summary if isinstance(summary, dict) else summary.to_dict()
    got = json.loads(json.dumps(got))  # as summary.json holds it
    assert differences(want, got, frame) == []
