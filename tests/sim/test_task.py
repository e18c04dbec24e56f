"""WindingTask: the log row it fills holds the controller's signals of the step."""

import numpy as np

from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.lifecycle import log_cell
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup
from ropewind.sim.task import SIGNALS, WindingTask, signal_offsets


def _started(t_end_s: float):
    """A task and a cell of the default scenario, started: (cell, task, offsets, width, state)."""
    setup = build_setup(default_scenario())
    cell, task = SimulatedRobot(setup), WindingTask(setup, t_end_s=t_end_s)
    offs = signal_offsets(dict(SIGNALS, wrap_deg=len(setup.scenario.rods)))
    state = cell.reset()
    task.start(state)
    return cell, task, offs, offs["wrap_deg"].stop, state


def test_fill_row_holds_the_signals_of_the_step():
    cell, task, offs, width, state = _started(5.3)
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
    monkeypatch.setattr(task_mod, "PREWARM_CYCLES", 0)
    cold = simulate(sc, t_end_s=2.5).signals
    assert warm.keys() == cold.keys()
    for name in warm:
        if name != "step_us":  # the wall-clock time of the steps
            np.testing.assert_array_equal(warm[name], cold[name], err_msg=name)
    assert np.isfinite(warm["xi"][-1]).all()  # the path follower ran


def test_fill_row_with_the_cells_truth_writes_the_row_of_fill_row_and_log_cell():
    # The simulation passes the cell's truth block, copied in the same compiled call: the row
    # must be the one the task's signals and the robot side's own columns make.
    cell, task, offs, width, state = _started(2.5)
    fused = 0
    while not task.finished:
        tau = task.step(state)
        apart, joint = np.full(width, -7.0), np.full(width, -7.0)
        assert task.fill_row(apart, offs, state) is False
        log_cell(apart, offs, cell, task.pf_started)
        if task.fill_row(joint, offs, state, cell.truth):
            fused += 1
        else:  # before the path follower, without the cell's pose: the caller's robot side
            log_cell(joint, offs, cell, task.pf_started)
        np.testing.assert_array_equal(joint, apart)
        assert not np.any(joint == -7.0)  # every column written
        # with the cell's pose (WindingRun.log_row), the robot side in the same call from 0 s
        posed = np.full(width, -7.0)
        assert task.fill_row(posed, offs, state, cell.truth, cell.T) is True
        np.testing.assert_array_equal(posed, apart)
        cell.send(tau, task.motor_cmd)
    assert fused > 400  # the path follower is on from 2 s
