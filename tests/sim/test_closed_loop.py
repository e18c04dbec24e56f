"""Closed loop: the computed-torque approach reaches the start; path following converges;
the log holds every signal and reads back."""

import dataclasses
import functools
from unittest import mock

import numpy as np
import pytest

from ropewind.robot import RobotModel, RobotWorkspace
from ropewind.sim import cell
from ropewind.sim.closed_loop import SIGNALS, load_result, simulate
from ropewind.sim.plant import FlexiblePlant
from ropewind.sim.scenario import default_scenario

START_TOL_MM = 12.0  # at t_on the TCP is at the start: d ≈ d0 = 10 mm plus the approach error
CONVERGED_MM = 0.5  # the path follower has pulled the TCP onto the path 1 s after switch-on
# The flexible plant's compiled multirate integrator against its RK4 reference in the closed
# loop (the first T_FLEX_S of the default PT run): joint angles and path distance.
T_FLEX_S = 3.5
TOL_FLEX_Q_RAD = 5e-8  # measured 1.5e-8 rad (the reference's own against 25 µs: 9.3e-8 over 6 s)
TOL_FLEX_D_M = 5e-9  # measured 1.3e-9 m
# The controller's dynamics compiled against Pinocchio's in the closed loop (the first 6 s of
# the default PT run; the terms agree to ~1e-14): torque, joint angles, path distance.
TOL_DYN_TAU_NM = 1e-9  # measured 1.3e-12 N m (FS: 1.5e-11)
TOL_DYN_Q_RAD = 1e-12  # measured 8.9e-16 rad
TOL_DYN_D_M = 1e-12  # measured 5.6e-16 m


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    log = tmp_path_factory.mktemp("run") / "log.rwlog"
    res = simulate(default_scenario(), frame="pt", log_path=log, t_end_s=6.0)
    return res, log


def test_phases_and_convergence(short_run):
    res, _ = short_run
    t, d = res["t"], res["d"]
    assert res.summary["status"] == "completed"
    i_on = np.searchsorted(t, 2.0)
    assert np.all(np.isnan(d[: i_on - 1]))  # path follower off
    assert d[i_on] * 1e3 <= START_TOL_MM
    assert d[np.searchsorted(t, 3.0)] * 1e3 <= CONVERGED_MM
    assert np.all(res["phase"][t >= 5.0] == 2.0)
    assert res["theta_star"][-1] > res["theta_star"][np.searchsorted(t, 5.0)]  # traversing


def test_spool_motor_switches_on(short_run):
    res, _ = short_run
    t = res["t"]
    assert np.all(res["tau_m"][t < 2.8] == 0.0)
    assert res["tau_m"][-1] == pytest.approx(6.0 * 0.03, rel=1e-3)  # Eq. (4.1), r_a F
    # The rope force is the tension towards the anchor.
    F = np.linalg.norm(res["rope_force"][-1])
    assert F == pytest.approx(6.0, rel=1e-3)


def test_log_round_trip(short_run):
    res, log = short_run
    back = load_result(log)
    assert set(back.signals) == set(SIGNALS) | {"wrap_deg"}
    assert back["wrap_deg"].shape == (res["t"].shape[0], 3)  # one column per rod
    np.testing.assert_array_equal(back["q"], res["q"])
    assert back.summary["status"] == "completed"
    assert back.meta["frame"] == "pt"


def test_limits_respected(short_run):
    res, _ = short_run
    s = res.summary
    assert s["max_torque_ratio"] <= 1.0
    assert s["max_joint_velocity_ratio"] <= 1.0
    assert s["min_joint_limit_margin_deg"] > 0.0


def test_external_torque_estimate_is_configurable():
    """With the estimate switched off (gain 0) the controller sees no external torque, while
    the plant still feels the rope: the estimate signal stays zero."""
    sc = default_scenario()
    sc = sc.replace(robot=dataclasses.replace(sc.robot, tau_ext_estimate_gain=0.0))
    res = simulate(sc, frame="pt", t_end_s=3.5)
    t = res["t"]
    assert np.max(np.abs(res["tau_ext"][t > 3.2])) > 0.1  # the rope pulls
    assert np.max(np.abs(res["tau_ext_hat"])) == 0.0


def test_flexible_plant_follows_the_path():
    """Flexible joints with the torque loop (Eq. 2.56, 2.58); the controller uses the reduced
    model M + B̃ (Eq. 2.60): the path follower still converges. The compiled multirate plant
    gives the run of the RK4 reference plant (Python, Pinocchio's ABA at every stage, the same
    50 µs sub-step)."""
    sc = default_scenario().with_plant("flexible")
    res = simulate(sc, frame="pt", t_end_s=T_FLEX_S)
    t, d = res["t"], res["d"]
    assert res.summary["status"] == "completed"
    assert d[np.searchsorted(t, 2.5)] * 1e3 <= CONVERGED_MM
    reference = functools.partial(FlexiblePlant, integrator="rk4")
    with mock.patch.object(cell, "FlexiblePlant", reference):
        ref = simulate(sc, frame="pt", t_end_s=T_FLEX_S)
    assert ref.summary["status"] == "completed"
    np.testing.assert_array_equal(t, ref["t"])
    assert np.abs(res["q"] - ref["q"]).max() < TOL_FLEX_Q_RAD
    on = ~np.isnan(ref["d"])
    assert on.sum() >= 1400  # the path follower was on for 1.4 s or more
    np.testing.assert_array_equal(np.isnan(res["d"]), ~on)
    assert np.abs(res["d"][on] - ref["d"][on]).max() < TOL_FLEX_D_M


def test_controller_on_pinocchio_gives_the_same_run(short_run):
    """The controller's dynamics come from the compiled chain (``robot.dynamics_terms``, as
    the plant's ABA does); the same run with the controller on Pinocchio's
    ``computeAllTerms`` is the same to rounding. A slip shared by the plant and the controller
    (both on ``robot/chain.py``) would cancel out of the simulation: this run against an
    independent implementation is what catches it."""
    res, _ = short_run
    assert res.summary["status"] == "completed"

    def on_pinocchio(self, dynamics=None):
        return RobotWorkspace(self, "pinocchio")

    with mock.patch.object(RobotModel, "workspace", on_pinocchio):
        ref = simulate(default_scenario(), frame="pt", t_end_s=6.0)
    assert ref.summary["status"] == "completed"
    np.testing.assert_array_equal(res["t"], ref["t"])
    assert np.abs(res["tau"] - ref["tau"]).max() < TOL_DYN_TAU_NM
    assert np.abs(res["q"] - ref["q"]).max() < TOL_DYN_Q_RAD
    on = ~np.isnan(ref["d"])
    assert on.sum() >= 3000  # the path follower was on for 3 s or more
    np.testing.assert_array_equal(np.isnan(res["d"]), ~on)
    assert np.abs(res["d"][on] - ref["d"][on]).max() < TOL_DYN_D_M
