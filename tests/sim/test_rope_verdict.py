"""The rope verdict on small synthetic windings: the reasons of a rod that is not wound (short,
unwound, snag from t1 to t2, slid off), the scenario's rope reaching every rope check (the set
tension of the MuJoCo check), and ``check-rope`` on complete, cut-short and killed logs."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest

from ropewind import cli
from ropewind.report import VERDICT_FAIL, VERDICT_INCOMPLETE, VERDICT_PASS, summary_verdict
from ropewind.sim.log import LogWriter
from ropewind.sim.rope_check import (
    check_rope_log_file,
    check_rope_signals,
    rod_failure_reasons,
    rope_summary,
    scenario_rope_options,
)
from ropewind.sim.scenario import Rod, RopeConfig, default_scenario

T_S = 10.0  # [s] of synthetic winding, 500 Hz
CENTRE = np.array([0.5, 0.0, -0.15])  # the rod's axis passes here; the spool circles it
ANCHOR = (0.8, 0.0, -0.15)


@pytest.fixture(scope="module")
def scenario():
    """One vertical rod, a rope with a tension and spool radius other than the defaults."""
    rod = Rod("A", base=(0.5, 0.0, -0.3), axis=(0.0, 0.0, 1.0), length_m=0.3, radius_m=0.015)
    rope = RopeConfig(anchor=ANCHOR, tension_N=4.0, spool_radius_m=0.025)
    return default_scenario().replace(rods=(rod,), rope=rope)


def _signals(turns, tilt=None, n=5001):
    """The spool circling the rod counter-clockwise at 0.1 m, ``turns(s)`` (s = t/T in [0, 1])
    turns so far; spool axis along the rod (the rope in the spool plane) except in the time
    window ``tilt`` = (t0, t1), where it lies horizontal (the rope leaves 90° off the plane)."""
    t = np.linspace(0.0, T_S, n)
    a = 2.0 * np.pi * np.asarray(turns(t / T_S))
    p = CENTRE + 0.1 * np.c_[np.cos(a), np.sin(a), np.zeros_like(a)]
    B = np.tile([0.0, 0.0, 1.0], (n, 1))
    if tilt is not None:
        w = (t >= tilt[0]) & (t <= tilt[1])
        B[w] = np.c_[np.cos(a[w]), np.sin(a[w]), np.zeros(w.sum())]
    return {"t": t, "y_t": p, "B": B}


def test_scenario_rope_options_hold_the_scenarios_rope(scenario):
    t_on = scenario.motion.t_spool_on_s
    assert scenario_rope_options(scenario) == {"spool_radius_m": 0.025, "t_taut_s": t_on}
    assert scenario_rope_options(scenario, "mujoco") == {
        "spool_radius_m": 0.025,
        "tension_N": 4.0,
        "t_taut_s": t_on,
    }


def test_a_wound_rod_has_no_reasons(scenario):
    res = check_rope_signals(scenario, _signals(lambda s: 1.5 * s))
    assert res.rods[0].wound
    assert rod_failure_reasons(res, 0, scenario.rods) == []
    s = rope_summary(res, scenario.rods)
    assert s["rods"][0]["reasons"] == [] and s["rods"][0]["min_wrap_deg"] == 345.0
    assert s["rope_method"] == "geometric" and s["rope_valid"] is True


def test_short_rod(scenario):
    res = check_rope_signals(scenario, _signals(lambda s: 1.0 * s))
    rod = res.rods[0]
    assert not rod.wound and rod.final_wrap_deg < 345.0
    (reason,) = rod_failure_reasons(res, 0, scenario.rods)
    assert (
        reason
        == f"short by {360 - rod.final_wrap_deg:.0f} deg ({rod.final_wrap_deg:.0f} of 360 deg)"
    )


def test_unwound_after_reaching_the_wrap(scenario):
    # 1.6 turns out, back to 1.3 (below the required wrap), out to 1.6 again
    turns = lambda s: np.interp(s, [0.0, 0.5, 0.7, 1.0], [0.0, 1.6, 1.3, 1.6])  # noqa: E731
    res = check_rope_signals(scenario, _signals(turns))
    rod = res.rods[0]
    assert rod.final_wrap_deg >= 345.0 and not rod.wound
    (reason,) = rod_failure_reasons(res, 0, scenario.rods)
    assert reason.startswith("unwound below 345 deg at t = ") and "after reaching it" in reason


def test_snag_names_its_interval_and_matches_the_snag_time(scenario):
    res = check_rope_signals(scenario, _signals(lambda s: 1.5 * s, tilt=(6.0, 7.0)))
    rod = res.rods[0]
    assert rod.final_wrap_deg >= 345.0 and not rod.wound and rod.snag_s > 0.9
    s = rope_summary(res, scenario.rods)["rods"][0]
    ((a, b),) = s["snag_intervals"]
    assert a == pytest.approx(6.0, abs=0.01) and b == pytest.approx(7.0, abs=0.01)
    assert s["snag_s"] == pytest.approx(rod.snag_s, abs=1e-4)
    assert s["reasons"] == [f"snag {rod.snag_s:.1f} s ({a:.2f}-{b:.2f} s)"]


def test_no_snag_before_the_spool_motor_is_on(scenario):
    # the rope is slack before motion.t_spool_on_s: a tilted spool there is no snag
    assert scenario.motion.t_spool_on_s > 2.0
    res = check_rope_signals(scenario, _signals(lambda s: 1.5 * s, tilt=(1.0, 2.0)))
    assert res.rods[0].wound and res.rods[0].snag_s == 0.0


def test_slid_off_and_invalid_physics_are_reasons(scenario):
    res = check_rope_signals(scenario, _signals(lambda s: 1.0 * s))
    rod = dataclasses.replace(res.rods[0], slid_off=True, slide_off_times_s=(4.25,))
    slid = dataclasses.replace(res, rods=(rod,), valid=False, method="mujoco")
    reasons = rod_failure_reasons(slid, 0, scenario.rods)
    assert reasons[0].startswith("short by ")
    assert "slid off its free end at t = 4.2 s" in reasons
    assert reasons[-1] == "the mujoco check is invalid (its gates failed)"


def _summary(scenario, signals, **extra):
    s = {
        "status": "completed",
        "max_path_distance_mm": 0.1,
        "max_torque_ratio": 0.5,
        "max_joint_velocity_ratio": 0.5,
        "min_joint_limit_margin_deg": 5.0,
        "final_theta": 1.0,
        **rope_summary(check_rope_signals(scenario, signals), scenario.rods),
        **extra,
    }
    s.update(summary_verdict(s))
    return s


def test_summary_verdict_of_synthetic_windings(scenario):
    ok = _summary(scenario, _signals(lambda s: 1.5 * s))
    assert ok["verdict"] == VERDICT_PASS and ok["wound_all"] is True
    rope = [c for c in ok["checks"] if c["key"] == "rope.A"]
    assert rope == [{"name": "rope wound on rod A", "key": "rope.A", "value": ok["rods"][0][
        "wrap_deg"], "limit": "≥ 345 deg, kept once reached, no snag", "passed": True,
        "note": ""}]  # fmt: skip
    short = _summary(scenario, _signals(lambda s: 1.0 * s))
    assert short["verdict"] == VERDICT_FAIL and short["wound_all"] is False
    (c,) = [c for c in short["checks"] if c["key"] == "rope.A"]
    assert c["passed"] is False and c["note"].startswith("short by ")
    # cut short with --t-end: the rope is not checked, even though this rod is wound
    cut = _summary(scenario, _signals(lambda s: 1.5 * s), truncated=True)
    assert cut["verdict"] == VERDICT_INCOMPLETE and cut["wound_all"] is True
    (c,) = [c for c in cut["checks"] if c["key"] == "rope.A"]
    assert c["passed"] is None and "not checked" in c["note"]
    assert json.loads(json.dumps(cut)) == cut  # JSON-ready


# --------------------------------------------------------------------------- the MuJoCo check
def test_mujoco_check_gets_the_scenarios_tension(scenario, monkeypatch):
    """check_rope(method="mujoco") hands its options to check_rope_mujoco: a spy there sees
    the scenario's tension and spool radius (it used to get the 6 N default)."""
    import ropewind.winding.rope_mujoco as rm

    seen = {}

    @functools.wraps(rm.check_rope_mujoco)  # keeps the signature the options are read from
    def spy(t, P, B, anchor, rods, **kw):
        seen.update(kw, anchor=np.asarray(anchor), rods=rods)
        raise _Stop

    monkeypatch.setattr(rm, "check_rope_mujoco", spy)
    with pytest.raises(_Stop):
        check_rope_signals(scenario, _signals(lambda s: 1.5 * s), method="mujoco")
    assert seen["tension_N"] == 4.0 and seen["spool_radius_m"] == 0.025
    assert seen["t_taut_s"] == scenario.motion.t_spool_on_s
    assert np.array_equal(seen["anchor"], ANCHOR) and seen["rods"] == scenario.rods
    # an explicit option still overrides the scenario
    with pytest.raises(_Stop):
        check_rope_signals(scenario, _signals(lambda s: 1.5 * s), method="mujoco", tension_N=5.0)
    assert seen["tension_N"] == 5.0


def test_mujoco_rope_store_is_sized_with_the_same_rope(scenario, monkeypatch):
    """The MuJoCo check sizes its rope store with a geometric check of the same rope (spool
    radius, friction), not the defaults."""
    import ropewind.winding.rope_mujoco as rm

    seen = {}

    def spy(*a, **kw):
        seen.update(kw)
        raise _Stop

    monkeypatch.setattr(rm, "check_rope_geometric", spy)
    from ropewind.winding.rope_mujoco import check_rope_mujoco

    sig = _signals(lambda s: 1.5 * s)
    with pytest.raises(_Stop):
        check_rope_mujoco(
            sig["t"], sig["y_t"], sig["B"], ANCHOR, scenario.rods, rope_radius_m=0.003,
            spool_radius_m=0.025, friction_coefficient=0.1,
        )  # fmt: skip
    assert seen == {"rope_radius_m": 0.003, "spool_radius_m": 0.025, "friction_coefficient": 0.1}


class _Stop(Exception):
    """Raised by a spy: what it was called with is all the test needs."""


# --------------------------------------------------------------------------- check-rope
def _write_log(path, scenario, signals, summary=None, close=True):
    """A log as the simulation writes it (only the signals the rope check reads)."""
    w = LogWriter(path, {"t": 1, "y_t": 3, "B": 3}, {"scenario": scenario.to_dict()})
    for k in range(signals["t"].size):
        row = w.row
        row[0] = signals["t"][k]
        row[1:4] = signals["y_t"][k]
        row[4:7] = signals["B"][k]
        w.commit()
    if close:
        w.close({"summary": summary or {"status": "completed"}})
    else:
        w.flush()  # the writer "dies": no trailer
    return path


def test_check_rope_of_a_complete_log(scenario, tmp_path, capsys):
    good = _write_log(tmp_path / "good.rwlog", scenario, _signals(lambda s: 1.5 * s))
    assert cli.main(["check-rope", str(good)]) == 0
    out = capsys.readouterr().out
    assert "rod A:" in out and ": wound" in out and "verdict: PASS" in out
    short = _write_log(tmp_path / "short.rwlog", scenario, _signals(lambda s: 1.0 * s))
    assert cli.main(["check-rope", str(short)]) == 1
    out = capsys.readouterr().out
    assert "NOT wound: short by " in out and "verdict: FAIL" in out
    assert cli.main(["check-rope", str(short), "--json"]) == 1
    j = json.loads(capsys.readouterr().out)
    assert j["verdict"] == "FAIL" and j["wound_all"] is False and j["log"]["complete"] is True
    assert j["rods"][0]["reasons"][0].startswith("short by ")


def test_check_rope_of_a_killed_log_reads_the_valid_prefix(scenario, tmp_path, capsys):
    """A run that was killed after 4 s: the check says it read only the valid prefix, up to
    which time, and gives no verdict (not "NOT wound" as if the run had ended there)."""
    sig = _signals(lambda s: 1.5 * s)
    k = int(np.searchsorted(sig["t"], 4.0))
    cut = {key: v[:k] for key, v in sig.items()}
    log = _write_log(tmp_path / "killed.rwlog", scenario, cut, close=False)
    with open(log, "ab") as f:
        f.write(b"\x00" * 13)  # half a row: the writer died mid-write
    chk = check_rope_log_file(log)
    assert not chk.complete and chk.rows == k and chk.t_last_s == pytest.approx(cut["t"][-1])
    assert cli.main(["check-rope", str(log)]) == 3
    out = capsys.readouterr().out
    assert "log incomplete" in out and "valid prefix" in out
    assert f"t = 0.000 to {cut['t'][-1]:.3f} s" in out
    assert "NOT wound" not in out and "PASS" not in out
    assert "verdict: INCOMPLETE: the log ends at t = 4.0 s" in out
    assert cli.main(["check-rope", str(log), "--json"]) == 3
    j = json.loads(capsys.readouterr().out)
    assert j["verdict"] == "INCOMPLETE" and j["log"]["complete"] is False
    assert j["log"]["rows"] == k


def test_check_rope_of_a_run_cut_short_with_t_end(scenario, tmp_path, capsys):
    log = _write_log(tmp_path / "cut.rwlog", scenario, _signals(lambda s: 1.5 * s),
                     summary={"status": "completed", "truncated": True})  # fmt: skip
    assert cli.main(["check-rope", str(log)]) == 3
    out = capsys.readouterr().out
    assert "cut short with --t-end" in out and "not checked" in out and "PASS" not in out


def test_check_rope_mujoco_cli_uses_the_logs_tension(scenario, tmp_path, monkeypatch, capsys):
    """``check-rope --method mujoco`` of a log whose scenario sets 4 N: the MuJoCo check gets
    4 N (spy; the result is the geometric check's, to keep the test fast)."""
    import ropewind.winding.rope_mujoco as rm
    from ropewind.winding.rope import check_rope

    seen = {}

    @functools.wraps(rm.check_rope_mujoco)
    def spy(t, P, B, anchor, rods, **kw):
        seen.update(kw)
        geo = {k: kw[k] for k in ("spool_radius_m", "t_taut_s")}
        return check_rope(t, P, B, anchor, rods, **geo)

    monkeypatch.setattr(rm, "check_rope_mujoco", spy)
    log = _write_log(tmp_path / "m.rwlog", scenario, _signals(lambda s: 1.5 * s))
    assert cli.main(["check-rope", str(log), "--method", "mujoco", "--json"]) == 0
    assert seen["tension_N"] == 4.0 and seen["spool_radius_m"] == 0.025
    assert json.loads(capsys.readouterr().out)["verdict"] == "PASS"
