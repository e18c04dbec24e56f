"""Flexible-joint model Eq. (2.56)-(2.58) approaches the reduced model (2.60) for stiff joints."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.robot import lwr4
from ropewind.robot.flexible import FlexibleJointModel, FlexibleJointParams, reduced_inertia
from ropewind.robot.params import THESIS_REDUCED_INERTIA_KGM2

T_END = 0.3  # s
DT = 2e-5  # s, RK4 sub-step (fast mode of the stiffest case ~ 2.4e3 rad/s)


def _rk4(f, x0: np.ndarray, dt: float, n: int) -> np.ndarray:
    x = x0.copy()
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_stiff_flexible_model_approaches_reduced_model() -> None:
    robot = lwr4(tool_offset=0.1)
    q0 = np.array([0.2, 0.5, -0.3, 1.1, 0.2, -0.6, 0.3])
    tau_d = robot.gravity(q0) + np.array([2.0, 3.0, 1.0, 2.0, 0.5, 0.3, 0.1])
    n = int(round(T_END / DT))
    base = FlexibleJointParams()
    # reduced model, Eq. (2.60)
    red = FlexibleJointModel(robot, base)

    def f_red(y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[7:], red.reduced_derivative(y[:7], y[7:], tau_d)])

    y = _rk4(f_red, np.concatenate([q0, np.zeros(7)]), DT, n)
    errors = []
    for factor in (1.0, 10.0, 100.0):
        flex = FlexibleJointModel(robot, base.scaled_stiffness(factor))
        x = _rk4(lambda s, fl=flex: fl.derivative(s, tau_d), flex.equilibrium_state(q0), DT, n)
        errors.append(np.abs(x[:7] - y[:7]).max())
    assert np.abs(y[:7] - q0).max() > 1e-2  # the arm moved
    assert errors[0] > errors[1] > errors[2]
    # singular perturbation: error O(eps) = O(K^-1/2), i.e. a factor ~sqrt(10) per decade of K
    assert errors[2] < 0.15 * errors[0]
    assert errors[2] < 1e-3


def test_equilibrium_is_static() -> None:
    robot = lwr4()
    flex = FlexibleJointModel(robot)
    q0 = np.array([0.1, 0.7, 0.2, -1.0, 0.3, 0.8, 0.0])
    x = flex.equilibrium_state(q0)
    dx = flex.derivative(x, robot.gravity(q0))
    np.testing.assert_allclose(dx, 0.0, atol=1e-9)
    np.testing.assert_allclose(flex.joint_torque(x), robot.gravity(q0), atol=1e-9)


def test_reduced_inertia_and_parameters() -> None:
    p = FlexibleJointParams()
    np.testing.assert_allclose(reduced_inertia(p), p.motor_inertia / 3.0)
    assert lwr4().reduced_inertia.tolist() == list(THESIS_REDUCED_INERTIA_KGM2)
    assert lwr4().reduced_inertia[1] == 0.0  # thesis: B~_22 = 0
    with pytest.raises(ValueError):
        p.stiffness[0] = 1.0
    with pytest.raises(InvalidInputError, match="stiffness"):
        FlexibleJointParams(stiffness=np.zeros(7))
    with pytest.raises(InvalidInputError, match=r"shape \(7,\)"):
        FlexibleJointParams(motor_inertia=np.ones(3))
