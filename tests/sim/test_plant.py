"""Plants: the rigid RK4 plant conserves energy; the flexible plant holds its equilibrium,
its compiled multirate integrator follows the RK4 reference to second order in the period and
keeps the energy of the unforced spring-motor system."""

import numpy as np
import pinocchio as pin
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.robot import lwr4
from ropewind.robot.flexible import FlexibleJointParams
from ropewind.sim.plant import FlexiblePlant, RigidPlant

TOL_ENERGY_REL = 1e-6  # relative energy drift of the unforced rigid plant over 1 s at 1 ms
TOL_HOLD_RAD = 1e-6  # drift of the flexible plant held by its equilibrium torque over 0.2 s
# The compiled multirate flexible plant (M(q), n(q, q̇) every 0.5 ms) against the RK4 reference
# at the same 50 µs sub-step, 0.3 s of a PD drive (0.2 rad at 1 Hz): measured 9.0e-8 rad,
# 2.1e-6 rad/s (the reference's own error against 25 µs: 2.1e-8 rad, 2.0e-7 rad/s).
TOL_FLEX_Q_RAD = 3e-7
TOL_FLEX_DQ_RADS = 6e-6
# The splitting error is second order in the segment between evaluations: halving it divides
# the error by 4 (measured 4.04 and 4.00 for 1 -> 0.5 -> 0.25 ms).
MIN_ORDER_RATIO = 3.5
# Unforced, no gravity, no torque loop: relaxed springs, slow link motion: the energy is kept
# to a measured 9.8e-10 over 1 s (the reference RK4: 6e-14).
TOL_FLEX_ENERGY_REL = 5e-9
# Springs deflected by 1 N m: RK4 at 50 µs damps the undamped fast modes (up to 9e3 rad/s):
# the energy falls by 4.9e-4 over 1 s (the reference RK4: 6.4e-4), and never grows.
MAX_FLEX_ENERGY_LOSS_REL = 1e-3
Q0 = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])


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


@pytest.mark.parametrize("integrator", ["multirate", "rk4"])
def test_flexible_plant_holds_static_equilibrium(integrator):
    robot = lwr4()
    plant = FlexiblePlant(robot, dt=1e-3, integrator=integrator)
    assert plant.integrator == integrator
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


def _pd_drive(plant, robot, dq0, t_end_s=0.3):
    """The state after a PD law to a moving target (what the loop sends: τ_d held per period)
    with an external torque, from Q0 at rest in the springs' equilibrium, velocity dq0."""
    plant.reset(Q0, dq0)
    for k in range(int(round(t_end_s / plant.dt))):
        t = k * plant.dt
        target = Q0 + 0.2 * np.sin(2.0 * np.pi * t + np.arange(7))
        tau = robot.gravity(plant.q) + 200.0 * (target - plant.q) - 20.0 * plant.dq
        plant.step(tau, 0.5 * np.cos(3.0 * t + np.arange(7)))
    return plant.x.copy()


def test_compiled_flexible_plant_follows_the_rk4_reference(rng):
    """The multirate plant (one compiled call per period) against the Python RK4 of the full
    model at the same sub-step, 300 periods; and its error is second order in the segment
    between evaluations of M(q) and n(q, q̇)."""
    robot = lwr4(tool_offset=0.05)
    dq0 = 0.3 * rng.normal(size=7)
    ref = _pd_drive(FlexiblePlant(robot, 1e-3, integrator="rk4"), robot, dq0)
    assert np.abs(ref[:7] - Q0).max() > 0.15  # it moved
    a = _pd_drive(FlexiblePlant(robot, 1e-3), robot, dq0)  # the default: 2 evaluations
    np.testing.assert_allclose(a[:7], ref[:7], rtol=0, atol=TOL_FLEX_Q_RAD)
    np.testing.assert_allclose(a[7:14], ref[7:14], rtol=0, atol=TOL_FLEX_DQ_RADS)
    np.testing.assert_allclose(a[14:21], ref[14:21], rtol=0, atol=TOL_FLEX_Q_RAD)
    np.testing.assert_allclose(a[21:], ref[21:], rtol=0, atol=TOL_FLEX_DQ_RADS)
    errors = []
    for evaluations in (1, 2, 4):  # segments of 1, 0.5, 0.25 ms; the same 50 µs sub-step
        b = _pd_drive(FlexiblePlant(robot, 1e-3, evaluations=evaluations), robot, dq0)
        errors.append(np.abs(b[:7] - ref[:7]).max())
    assert errors[0] / errors[1] > MIN_ORDER_RATIO, errors
    assert errors[1] / errors[2] > MIN_ORDER_RATIO, errors


def _free_energy(robot, params, x):
    """Link kinetic energy + spring energy + motor kinetic energy [J] (no gravity)."""
    q, dq, th, dth = x[:7], x[7:14], x[14:21], x[21:]
    K, B = params.stiffness, params.motor_inertia
    return robot.kinetic_energy(q, dq) + 0.5 * np.sum(K * (th - q) ** 2) + 0.5 * np.sum(B * dth**2)


@pytest.mark.parametrize("deflection_Nm", [0.0, 1.0])
def test_unforced_flexible_plant_keeps_its_energy(rng, deflection_Nm):
    """τ_m = 0 (torque loop off, τ_d = 0), no gravity, no external torque: the link-spring-motor
    system is conservative. With relaxed springs the energy is kept; with deflected springs
    the fast modes are damped by RK4 only, and the energy never grows (passive)."""
    robot = lwr4(tool_offset=0.05)
    robot.pin_model.gravity = pin.Motion.Zero()
    params = FlexibleJointParams(torque_gain=np.zeros(7), torque_damping=np.zeros(7))
    plant = FlexiblePlant(robot, 1e-3, params=params)
    plant.reset(Q0, 0.3 * rng.normal(size=7))
    plant.x[14:21] += deflection_Nm / params.stiffness
    e0 = _free_energy(robot, params, plant.x)
    zero = np.zeros(7)
    energies = []
    for _ in range(1000):
        plant.step(zero, zero)
        energies.append(_free_energy(robot, params, plant.x))
    rel = (np.array(energies) - e0) / e0
    assert np.abs(plant.q - Q0).max() > 0.1  # it moved
    if deflection_Nm == 0.0:
        assert np.abs(rel).max() < TOL_FLEX_ENERGY_REL
    else:
        assert rel.max() < 1e-12  # never more than it had
        assert -MAX_FLEX_ENERGY_LOSS_REL < rel[-1] < 0.0


def test_flexible_plant_refuses_bad_settings():
    robot = lwr4()
    with pytest.raises(InvalidInputError, match="integrator must be one of"):
        FlexiblePlant(robot, 1e-3, integrator="euler")
    with pytest.raises(InvalidInputError, match="substeps must be >= 1"):
        FlexiblePlant(robot, 1e-3, substeps=0)
    with pytest.raises(
        InvalidInputError, match=r"evaluations must be >= 1 and divide substeps \(20\)"
    ):
        FlexiblePlant(robot, 1e-3, evaluations=3)
    with pytest.raises(InvalidInputError, match="evaluations must be >= 1"):
        FlexiblePlant(robot, 1e-3, evaluations=0)
