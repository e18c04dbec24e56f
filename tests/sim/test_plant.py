"""Plants: the rigid RK4 plant conserves energy; the flexible plant holds its equilibrium."""

import numpy as np

from ropewind.robot import lwr4
from ropewind.sim.plant import FlexiblePlant, RigidPlant

TOL_ENERGY_REL = 1e-6  # relative energy drift of the unforced rigid plant over 1 s at 1 ms
TOL_HOLD_RAD = 1e-6  # drift of the flexible plant held by its equilibrium torque over 0.2 s


def test_rigid_plant_conserves_energy(rng):
    robot = lwr4()
    plant = RigidPlant(robot, dt=1e-3)
    q0 = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    plant.reset(q0, 0.5 * rng.normal(size=7))
    E0 = robot.kinetic_energy(plant.q, plant.dq) + robot.potential_energy(plant.q)
    for _ in range(1000):
        plant.step(np.zeros(7), np.zeros(7))
    E1 = robot.kinetic_energy(plant.q, plant.dq) + robot.potential_energy(plant.q)
    assert abs(E1 - E0) <= TOL_ENERGY_REL * max(abs(E0), 1.0)
    assert np.linalg.norm(plant.q - q0) > 1e-2  # it did move


def test_flexible_plant_holds_static_equilibrium():
    robot = lwr4()
    plant = FlexiblePlant(robot, dt=1e-3)
    q0 = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    plant.reset(q0)
    g = robot.gravity(q0)
    np.testing.assert_allclose(plant.joint_torque, g, atol=1e-9)
    for _ in range(200):
        plant.step(g, np.zeros(7))
    np.testing.assert_allclose(plant.q, q0, atol=TOL_HOLD_RAD)


def test_compiled_and_pinocchio_rk4_plants_agree(rng):
    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import robot_for

    robot = robot_for(default_scenario())  # with the armature B̃ (reduced inertia)
    a, b = RigidPlant(robot, dt=1e-3), RigidPlant(robot, dt=1e-3)
    b._chain = None  # the Pinocchio path
    q0 = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    dq0 = 0.3 * rng.normal(size=7)
    a.reset(q0, dq0)
    b.reset(q0, dq0)
    for k in range(500):
        tau = robot.gravity(a.q) + np.sin(0.01 * k + np.arange(7))
        a.step(tau, np.zeros(7))
        b.step(tau, np.zeros(7))
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-11)
    np.testing.assert_allclose(a.ddq, b.ddq, rtol=0, atol=1e-9)
