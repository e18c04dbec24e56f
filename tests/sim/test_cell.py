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


def test_the_cell_buffers_follow_their_declaration():
    """The cell's buffers have the sizes of their declarations (before: 49 n + 22 and
    175 n + 145 by hand) and the public arrays are views of them, in the log's order."""
    setup = build_setup(default_scenario())
    cell = SimulatedRobot(setup)
    n, k = 7, len(setup.scenario.rods)
    assert cell._const.shape == (49 * n + 22,)  # E, p, inertia, armature, a0, tcp
    assert cell._scr.shape == (cell_mod.CELL_SCRATCH.size(n=n),)
    assert cell.truth.shape == (3 * n + 6 + k,)
    truth = cell_mod.CELL_TRUTH.views(cell.truth, n=n, k=k)
    assert np.shares_memory(cell.rope_force, truth.rope_force)
    assert np.shares_memory(cell.tau_ext_true, truth.tau_ext)
    cell.reset()
    cell.send(setup.robot.gravity(cell.q), 0.1)
    np.testing.assert_array_equal(truth.q, cell.plant.q)
    np.testing.assert_array_equal(truth.p, cell.T[:3, 3])
    np.testing.assert_array_equal(truth.wrap_deg, cell.rope.wrap_deg)
    np.testing.assert_array_equal(cell.state.q, cell.plant.q)  # ideal faults: measured = true


ALLOC_SNIPPET = r"""
import numpy as np
from numba.core.runtime import rtsys
import ropewind.sim.cell as cell_mod
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_setup

setup = build_setup(default_scenario())
cell = cell_mod.SimulatedRobot(setup)
cell.reset()
tau = setup.robot.gravity(cell.q)
extra = np.zeros(7)
args = (tau, extra, cell._h, cell._substeps, 0.001, 1.0, -0.01, *cell._sense_args)
n_arrays = sum(isinstance(a, np.ndarray) for a in args)
cell_mod.rigid_period(*args)
before = rtsys.get_allocation_stats().alloc
for _ in range(200):
    cell_mod.rigid_period(*args)
print((rtsys.get_allocation_stats().alloc - before) / 200, n_arrays)
"""


def test_the_compiled_period_allocates_nothing():
    """Hot path: one period of the rigid plant (RK4, kinematics, rope tracker, rope torque)
    allocates no memory of its own. NRT counts one allocation per array argument at the call
    boundary, so a call must count exactly that many and not one more."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_NRT_STATS="1")
    res = subprocess.run([sys.executable, "-c", ALLOC_SNIPPET], env=env, capture_output=True,
                         text=True, timeout=600, check=True)  # fmt: skip
    per_call, n_arrays = res.stdout.split()
    # 16, then 10 before: the rope tracker passed its seven arrays, then the cell its eight
    # (now one table of their addresses, sim/cell.py: CELL_ARRAYS)
    assert float(n_arrays) == 3
    assert float(per_call) == float(n_arrays), f"{per_call} allocations per call > {n_arrays}"
