"""The simulated cell: its compiled period equals the same period assembled from Pinocchio,
the plant's step and the rope tracker in Python (the fallback path)."""

import numpy as np

import ropewind.sim.cell as cell_mod
from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup

TOL_Q = 1e-10  # rad, after 3 s: the two paths differ by rounding only


def _drive(cell, setup, steps):
    """Gravity compensation plus a smooth push, with the spool on; returns the logs."""
    st = cell.reset()
    robot = setup.robot
    out = []
    for k in range(steps):
        tau = robot.gravity(st.q) - 2.0 * st.dq + 3.0 * np.sin(0.003 * k + np.arange(7))
        cell.send(tau, 0.18 if k > 100 else 0.0)
        out.append(np.concatenate([cell.truth, st.q, st.dq, st.tau_ext, [st.tension, st.tau_m]]))
    return np.array(out)


def test_compiled_period_equals_the_pinocchio_path(monkeypatch):
    setup = build_setup(default_scenario())
    fused = SimulatedRobot(setup)
    assert fused._fused
    a = _drive(fused, setup, 3000)
    monkeypatch.setattr(cell_mod, "tcp_placement", lambda *args: None)  # no compiled chain
    slow = SimulatedRobot(setup)
    assert not slow._fused and not slow._kin
    b = _drive(slow, setup, 3000)
    assert np.isfinite(a).all()
    assert np.abs(a[-1, :7] - a[0, :7]).max() > 0.05  # the arm moved
    assert np.abs(a[:, 21:24] - a[0, 21:24]).max() > 0.01  # and the TCP with it
    np.testing.assert_allclose(a, b, rtol=0, atol=TOL_Q * max(1.0, np.abs(a).max()))
    assert [e.kind for e in fused.rope.events] == [e.kind for e in slow.rope.events]


def test_diverged_plant_is_reported():
    setup = build_setup(default_scenario())
    cell = SimulatedRobot(setup)
    cell.reset()
    assert not cell.diverged
    cell.send(np.full(7, 1e300), 0.0)
    for _ in range(3):
        cell.send(np.full(7, 1e300), 0.0)
    assert cell.diverged
