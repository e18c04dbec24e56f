"""The lockstep loop's compiled stretches (``sim.lockstep``) against the Python loop: the
same log bit for bit but for the cycle times (``step_us``), the same end (completed, or the
supervisor's stop at the same step for the same reason), and the stretches did run."""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest

from ropewind.sim import lockstep
from ropewind.sim.closed_loop import run
from ropewind.sim.scenario import Scenario, default_scenario
from ropewind.sim.setup import build_setup

WALL_CLOCK = {"controller_step_us_median", "controller_step_us_p99", "realtime_factor",
              "wall_time_s"}  # fmt: skip


def _scenario(frame: str, changes: dict | None = None) -> Scenario:
    """The default scenario with ``changes``: table name → {key: value}."""
    sc = default_scenario().with_frame(frame)
    if not changes:
        return sc
    d = sc.to_dict()
    for table, values in changes.items():
        d[table] = {**d[table], **values}
    return Scenario.from_dict(d, source_file=sc.source_file, base_dir=sc.base_dir)


def _both(sc: Scenario, t_end_s: float | None):
    """The Python loop's result, the compiled one's, and the periods the stretches ran."""
    setup = build_setup(sc)
    ref = run(setup, t_end_s=t_end_s, compiled=False)
    periods = []
    original = lockstep.LockstepStretch.run_periods

    def counted(self, state, n):
        how, done = original(self, state, n)
        periods.append((how, done))
        return how, done

    with mock.patch.object(lockstep.LockstepStretch, "run_periods", counted):
        got = run(setup, t_end_s=t_end_s, compiled=True)
    return ref, got, periods


def _assert_same(ref, got) -> None:
    assert list(ref.signals) == list(got.signals)
    for name in ref.signals:
        if name == "step_us":
            continue
        np.testing.assert_array_equal(got[name], ref[name], err_msg=name)  # NaN == NaN here
    a, b = ref.summary, got.summary
    for key in a:
        if key not in WALL_CLOCK:
            assert b[key] == a[key] or (
                isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key])
            ), key


@pytest.mark.parametrize("frame", ["fs", "pt"])
def test_whole_default_run_is_the_python_loops(frame):
    ref, got, periods = _both(_scenario(frame), None)
    assert ref.summary["status"] == "completed"
    _assert_same(ref, got)
    compiled = sum(done for _, done in periods)
    assert compiled >= 0.95 * ref["t"].size  # nearly every period, the approach's too
    exits = {how for how, _ in periods}
    assert {lockstep.EXIT_LIMIT, lockstep.EXIT_ROPE, lockstep.EXIT_BEFORE} <= exits
    # the logged cycle time is measured in the stretches too
    assert np.all(got["step_us"] > 0.0)


# name, scenario changes, end [s], expected end (status, reason prefix)
CASES = [
    ("cut short", {}, 6.0, ("completed", "")),
    (
        "weak spool motor",
        {"faults": {"spool_torque_limit_Nm": 0.1}},
        4.0,
        ("aborted", "spool_motor_saturated"),
    ),  # fmt: skip
    ("mass mismatch", {"faults": {"mass_scale": 1.2}}, 5.0, ("aborted", "path_distance")),
    ("payload", {"faults": {"payload_kg": 1.0}}, 9.0, ("completed", "")),
]


@pytest.mark.parametrize("name,changes,t_end,expected", CASES, ids=[c[0] for c in CASES])
def test_stops_and_ends_are_the_python_loops(name, changes, t_end, expected):
    ref, got, periods = _both(_scenario("pt", changes), t_end)
    status, reason = expected
    assert ref.summary["status"] == status
    assert ref.summary["abort_reason"].startswith(reason)
    _assert_same(ref, got)
    if name != "mass mismatch":  # it stops at the switch to the path follower
        assert periods  # the stretches ran before the end and handed it over


def test_faults_that_need_python_keep_the_python_loop():
    """Noise, delay, friction, a rope break: no stretch (the cell's period needs Python)."""
    setup = build_setup(_scenario("pt", {"faults": {"delay_steps": 2}}))
    with mock.patch.object(lockstep.LockstepStretch, "run_periods") as spy:
        res = run(setup, t_end_s=4.0)
    assert res.summary["status"] == "completed"
    spy.assert_not_called()


def _both_limited(row: int, scale: float, t_s: float):
    """Both loops with the supervisor's joint limits' row ``row`` (τ_max, |q̇| bound) scaled
    by ``scale`` from the first progress report at or after ``t_s`` (the same period in both:
    a stretch ends at each report)."""
    from ropewind.control import supervisor as sup_mod

    made = []  # the supervisors of one run: its task's first, then the warm-up's
    original_init = sup_mod.SafetySupervisor.__init__

    def keep(self, *a, **kw):
        original_init(self, *a, **kw)
        made.append(self)

    squeezed = []

    def squeeze(t, total):
        if t >= t_s and not squeezed:
            made[0].joint_limits[row] *= scale
            squeezed.append(t)

    setup = build_setup(_scenario("pt"))
    results, periods = [], []
    original_run = lockstep.LockstepStretch.run_periods

    def counted(self, state, n):
        how, done = original_run(self, state, n)
        periods.append((how, done))
        return how, done

    with mock.patch.object(sup_mod.SafetySupervisor, "__init__", keep), \
            mock.patch.object(lockstep.LockstepStretch, "run_periods", counted):  # fmt: skip
        for compiled in (False, True):
            made.clear()
            squeezed.clear()
            results.append(run(setup, t_end_s=30.0, progress=squeeze, compiled=compiled))
            assert squeezed and squeezed[0] < t_s + 0.6
    return results[0], results[1], periods


def test_clipped_torques_mid_traversal_are_the_python_loops():
    """τ_max cut to 20 % at 20 s: every cycle clips (each handed to Python and counted by the
    supervisor) until the supervisor stops for torque saturation."""
    ref, got, periods = _both_limited(0, 0.2, 20.0)
    assert ref.summary["status"] == "aborted"
    assert ref.summary["abort_reason"].startswith("torque_saturation")
    assert ref.summary["abort_time_s"] > 20.0
    _assert_same(ref, got)
    assert lockstep.EXIT_PENDING in {how for how, _ in periods}


def test_a_joint_velocity_stop_mid_traversal_is_the_python_loops():
    """The |q̇| bound cut to 1 % at 20 s: the next cycle's joint check stops the run."""
    ref, got, periods = _both_limited(1, 0.01, 20.0)
    assert ref.summary["abort_reason"].startswith("joint_velocity_limit")
    assert 20.0 < ref.summary["abort_time_s"] < 20.6
    _assert_same(ref, got)
    assert lockstep.EXIT_PENDING in {how for how, _ in periods}


@pytest.mark.parametrize(("row", "scale", "reason"), [
    (0, 0.05, "torque_saturation"), (1, 0.01, "joint_velocity_limit"),
])  # fmt: skip
def test_a_stop_in_the_approach_is_the_python_loops(row, scale, reason):
    """The limits cut at 1 s, in the computed-torque approach: its stretch hands the clipped
    or limited cycles back, and the supervisor stops the run as in the Python loop."""
    ref, got, periods = _both_limited(row, scale, 1.0)
    assert ref.summary["abort_reason"].startswith(reason)
    assert 1.0 < ref.summary["abort_time_s"] < 1.6
    _assert_same(ref, got)
    assert lockstep.EXIT_PENDING in {how for how, _ in periods}
