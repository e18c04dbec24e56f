"""WindingTask: the log row it fills holds the controller's signals of the step."""

import numpy as np

from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup
from ropewind.sim.task import SIGNALS, WindingTask, signal_offsets


def test_fill_row_holds_the_signals_of_the_step():
    setup = build_setup(default_scenario())
    cell, task = SimulatedRobot(setup), WindingTask(setup, t_end_s=5.3)
    offs = signal_offsets(dict(SIGNALS, wrap_deg=3))
    width = offs["wrap_deg"].stop
    state = cell.reset()
    task.start(state)
    checked = 0
    while not task.finished:
        tau = task.step(state)
        row = np.full(width, -7.0)
        task.fill_row(row, offs, state)
        pf = task.pf
        if task.pf_started:
            expect = {
                "t": state.t, "phase": task.phase, "theta_star": pf.theta_star,
                "alpha": pf.alpha, "eta1": pf.eta[0], "eta2": pf.eta[1], "eta1_d": task.eta1_d,
                "eta2_d": task.eta2_d, "eta1_dd": task.eta1_dd, "d": pf.distance,
                "tau_m": state.tau_m, "tau_m_d": task.motor_cmd, "step_us": task.step_us,
                "tau": task.tau, "tau_ext_hat": state.tau_ext, "xi": pf.xi, "B": pf.spool_axis,
                "B_d": pf.spool_axis_desired, "e_r": pf.e_r,
            }  # fmt: skip
            for name, value in expect.items():
                np.testing.assert_array_equal(row[offs[name]], value, err_msg=name)
            # the robot side is left to the caller
            assert np.all(row[offs["q"].start :] == -7.0)
            checked += 1
        cell.send(tau, task.motor_cmd)
    assert checked > 3000  # path following from 2 s, traversal from 5 s
    assert task.phase == 2.0 and abs(task.pf.xi).max() > 0.0


def test_prewarm_of_the_switch_on_leaves_the_run_unchanged(monkeypatch):
    """The dry run of the path follower in the last approach cycles (WindingTask._prewarm)
    only warms caches: the run is bit for bit the one without it."""
    import ropewind.sim.task as task_mod
    from ropewind.sim.closed_loop import simulate

    sc = default_scenario()
    warm = simulate(sc, t_end_s=2.5).signals
    monkeypatch.setattr(task_mod, "_PREWARM_CYCLES", 0)
    cold = simulate(sc, t_end_s=2.5).signals
    assert warm.keys() == cold.keys()
    for name in warm:
        if name != "step_us":  # the wall-clock time of the steps
            np.testing.assert_array_equal(warm[name], cold[name], err_msg=name)
    assert np.isfinite(warm["xi"][-1]).all()  # the path follower ran
