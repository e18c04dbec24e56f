"""RunSummary (frozen, to/from JSON with the keys of summary.json), the run's states (Phase,
RunStatus, StopReason) and how a task is aborted (WindingTask.abort / request_stop)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from ropewind.control.supervisor import StopReason
from ropewind.exceptions import InvalidInputError
from ropewind.sim.result import SimulationResult, load_result
from ropewind.sim.states import Phase, RunStatus
from ropewind.sim.summary import RealtimeTiming, RodSummary, RunSummary

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "default_run_summaries.json"


@pytest.fixture(scope="module")
def summary_json() -> dict:
    return json.loads(GOLDEN.read_text())["pt"]


def test_json_round_trip_keeps_every_key_and_value(summary_json):
    s = RunSummary.from_dict(summary_json)
    assert s.to_dict() == summary_json
    assert json.loads(json.dumps(s.to_dict())) == summary_json
    assert RunSummary.from_dict(s.to_dict()) == s


def test_attributes_are_typed(summary_json):
    s = RunSummary.from_dict(summary_json)
    assert s.status is RunStatus.COMPLETED and s.completed
    assert s.max_path_distance_mm == summary_json["max_path_distance_mm"]
    assert all(isinstance(r, RodSummary) for r in s.rods)
    assert [r.name for r in s.rods] == [r["name"] for r in summary_json["rods"]]
    assert s.rods[0].wound is summary_json["rods"][0]["wound"]
    assert s.timing is None and s.extra == {}


def test_frozen_and_read_only(summary_json):
    s = RunSummary.from_dict(summary_json)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.status = RunStatus.ABORTED  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.preflight["ok"] = False  # type: ignore[index]
    with pytest.raises(TypeError):
        s["status"] = "aborted"  # type: ignore[index]
    changed = s.replace(verdict="FAIL")
    assert changed.verdict == "FAIL" and s.verdict == "PASS" and changed["verdict"] == "FAIL"


def test_mapping_view_is_the_json_form(summary_json):
    s = RunSummary.from_dict(summary_json)
    assert dict(s) == summary_json
    assert s["rods"] == summary_json["rods"] and s.get("no such key") is None
    assert set(s) == set(summary_json)


def test_timing_and_unknown_keys_survive(summary_json):
    timing = {k: 1 for k in RealtimeTiming.keys()}
    d = summary_json | timing | {"from_a_newer_version": [1, 2]}
    s = RunSummary.from_dict(d)
    assert s.timing == RealtimeTiming(**timing)
    assert s.extra["from_a_newer_version"] == (1, 2)
    assert s.to_dict() == d


def test_a_bare_summary_has_none_figures_and_a_bad_status_is_refused():
    s = RunSummary.from_dict({"abort_reason": "log truncated (the run did not finish)"})
    assert s.status is RunStatus.ABORTED and s.max_path_distance_mm is None and s.rods is None
    assert s.to_dict()["status"] == "aborted"
    with pytest.raises(InvalidInputError, match="'finished' is not one of"):
        RunSummary(status="finished")  # type: ignore[arg-type]


def test_result_reads_a_dict_summary_and_a_killed_log(tmp_path):
    res = SimulationResult({"t": np.zeros(1)}, {"status": "completed"})
    assert isinstance(res.summary, RunSummary) and res.summary.status is RunStatus.COMPLETED
    from ropewind.sim.log import LogWriter

    w = LogWriter(tmp_path / "k.rwlog", {"t": 1}, {})
    w.row[0] = 0.0
    w.commit()
    w.flush()  # never closed: a killed run
    back = load_result(tmp_path / "k.rwlog")
    assert back.summary.status is RunStatus.ABORTED
    assert "did not finish" in back.summary.abort_reason


def test_states():
    assert [int(p) for p in Phase] == [0, 1, 2, 3]
    assert json.dumps({"s": RunStatus.ABORTED}) == '{"s": "aborted"}'
    assert StopReason(5) is StopReason.PATH_DISTANCE and StopReason.PATH_DISTANCE == 5
    assert StopReason.DEADLINE_MISSED.key == "deadline_missed"
    assert StopReason.NON_FINITE.describe("plant state") == "non_finite: plant state"
    assert StopReason.OK.describe() == "ok" and "Eq. 3.24" in StopReason(6).text


def test_abort_keeps_the_first_reason_and_a_lost_link_supersedes(rt_task):
    task = rt_task
    assert task.status is RunStatus.COMPLETED and task.abort_reason == ""
    with pytest.raises(AttributeError):
        task.status = RunStatus.ABORTED  # read-only: abort() ends a run
    task.request_stop(StopReason.DEADLINE_MISSED, "20 consecutive cycles", 1.5)
    task.abort("interrupted", 2.0)
    assert task.status is RunStatus.ABORTED and task.abort_time == 1.5
    assert task.abort_reason == "deadline_missed: 20 consecutive cycles"
    task.abort("robot link lost: x", 3.0, supersede=True)
    assert task.abort_reason == "robot link lost: x (after deadline_missed: 20 consecutive cycles)"
    assert task.abort_time == 1.5


@pytest.fixture
def rt_task():
    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_setup
    from ropewind.sim.task import WindingTask

    return WindingTask(build_setup(default_scenario()))
