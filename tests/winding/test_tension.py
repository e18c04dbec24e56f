"""Tests of ropewind.winding.tension (thesis Eq. 4.1, §4.3, Table A.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ropewind.exceptions import InvalidInputError
from ropewind.winding.tension import (
    DEFAULT_TIME_CONSTANT_S,
    EC90_TORQUE_LIMIT_NM,
    SpoolMotor,
    desired_motor_torque,
    max_tension_N,
    rope_force_on_tcp,
)

DT = 1e-3


def test_desired_torque_thesis_values() -> None:
    # Eq. (4.1): 6 N on the 0.03 m spool -> 0.18 N m, well below the 0.56 N m of Table A.3
    assert desired_motor_torque(6.0, 0.03) == pytest.approx(0.18)
    assert desired_motor_torque(0.0, 0.03) == 0.0


@pytest.mark.parametrize(
    "tension, radius", [(-1.0, 0.03), (math.nan, 0.03), (6.0, 0.0), (6.0, -0.03), (6.0, math.inf)]
)
def test_desired_torque_rejects_bad_input(tension: float, radius: float) -> None:
    with pytest.raises(InvalidInputError):
        desired_motor_torque(tension, radius)


def test_max_tension() -> None:
    assert max_tension_N(0.03) == pytest.approx(0.56 / 0.03)
    assert max_tension_N(0.05, 1.0) == pytest.approx(20.0)
    assert desired_motor_torque(max_tension_N(0.03), 0.03) == pytest.approx(EC90_TORQUE_LIMIT_NM)
    with pytest.raises(InvalidInputError):
        max_tension_N(0.0)
    with pytest.raises(InvalidInputError):
        max_tension_N(0.03, -1.0)


def test_motor_first_order_step_response_exact() -> None:
    T = 2e-3
    m = SpoolMotor(time_constant_s=T, dt=DT)
    m.reset()
    taus = np.array([m.step(0.18) for _ in range(20)])
    t = DT * np.arange(1, 21)
    np.testing.assert_allclose(taus, 0.18 * (1.0 - np.exp(-t / T)), rtol=1e-12)
    assert not m.saturated


def test_motor_default_time_constant_and_settling() -> None:
    m = SpoolMotor(dt=DT)
    assert m.time_constant_s == DEFAULT_TIME_CONSTANT_S == 1e-3
    for _ in range(20):
        tau = m.step(0.18)
    assert tau == pytest.approx(0.18, rel=1e-8)


def test_motor_saturation_flag_and_reset() -> None:
    m = SpoolMotor(torque_limit_Nm=0.56, time_constant_s=0.0, dt=DT)
    assert m.step(1.0) == pytest.approx(0.56)
    assert m.saturated
    assert m.step(-2.0) == pytest.approx(-0.56)
    assert m.saturated
    assert m.step(0.3) == pytest.approx(0.3)
    assert not m.saturated
    m.step(5.0)
    m.reset()
    assert m.torque == 0.0 and not m.saturated


@given(st.lists(st.floats(min_value=-10, max_value=10), min_size=1, max_size=50))
def test_motor_never_exceeds_limit(cmds: list[float]) -> None:
    m = SpoolMotor(dt=DT)
    for c in cmds:
        assert abs(m.step(c)) <= EC90_TORQUE_LIMIT_NM + 1e-15


@pytest.mark.parametrize(
    "kwargs",
    [
        {"torque_limit_Nm": 0.0},
        {"time_constant_s": -1e-3},
        {"dt": 0.0},
        {"time_constant_s": math.nan},
    ],
)
def test_motor_rejects_bad_parameters(kwargs: dict) -> None:
    with pytest.raises(InvalidInputError):
        SpoolMotor(**kwargs)


def test_rope_force_direction_and_magnitude(rng: np.random.Generator) -> None:
    for _ in range(20):
        p_tcp = rng.normal(size=3)
        p_leave = rng.normal(size=3)
        f = rope_force_on_tcp(p_tcp, p_leave, 6.0)
        assert f.shape == (3,)
        assert np.linalg.norm(f) == pytest.approx(6.0)
        u = (p_leave - p_tcp) / np.linalg.norm(p_leave - p_tcp)
        np.testing.assert_allclose(f, 6.0 * u, rtol=1e-12)
    # rope pulls the TCP towards the anchor
    f = rope_force_on_tcp(np.zeros(3), np.array([0.0, 0.0, -2.0]), 6.0)
    np.testing.assert_allclose(f, [0.0, 0.0, -6.0])


def test_rope_force_zero_length_and_shape() -> None:
    with pytest.raises(InvalidInputError, match="rope length"):
        rope_force_on_tcp(np.ones(3), np.ones(3), 6.0)
    with pytest.raises(InvalidInputError):
        rope_force_on_tcp(np.zeros(2), np.ones(2), 6.0)
    with pytest.raises(InvalidInputError):
        rope_force_on_tcp(np.zeros(3), np.array([np.nan, 0.0, 0.0]), 6.0)


def test_compiled_motor_step_is_the_python_one():
    """SpoolMotor.step and the lockstep loop's compiled motor step are one rule, bit for bit."""
    from ropewind.winding.tension import motor_step, motor_step_kernel

    rng = np.random.default_rng(3)
    for _ in range(200):
        torque, cmd = rng.uniform(-1.0, 1.0, 2)
        limit, phi = rng.uniform(0.1, 0.8), rng.uniform(0.0, 1.0)
        assert motor_step_kernel(torque, cmd, limit, phi) == motor_step(torque, cmd, limit, phi)
    assert motor_step(0.0, 2.0, 0.5, 0.0) == (0.5, True)
    assert motor_step(0.0, -2.0, 0.5, 0.0) == (-0.5, True)
    assert motor_step(0.2, 0.1, 0.5, 0.5) == (0.5 * 0.2 + 0.5 * 0.1, False)
