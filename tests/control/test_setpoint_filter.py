"""Tests of ropewind.control.setpoint_filter (rate limiter + Eq. 4.21 with unit DC gain)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from ropewind.control.setpoint_filter import (
    SetpointFilter,
    triple_pole_coefficients,
    velocity_bound_factor,
)
from ropewind.exceptions import InvalidInputError

DT = 1e-3
V_MAX = 0.07  # thesis path speed limit [m/s]
LSIM_RTOL = 1e-9  # exact ZOH discretisation vs. scipy.signal.lsim (ZOH) of the continuous filter
SETTLE_TOL = 1e-9


def _run(filt: SetpointFilter, target, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    out = np.empty((n + 1, 3, filt.n_channels))
    out[0] = np.stack([filt.y, filt.dy, filt.ddy])
    for k in range(n):
        y, dy, ddy = filt.step(target)
        out[k + 1, 0], out[k + 1, 1], out[k + 1, 2] = y, dy, ddy
    return out[:, 0], out[:, 1], out[:, 2]


def test_coefficients_triple_pole() -> None:
    a0, a1, a2 = triple_pole_coefficients(-5.0)
    assert (a0, a1, a2) == (125.0, 75.0, 15.0)
    np.testing.assert_allclose(np.roots([1, a2, a1, a0]).real, -5.0, rtol=1e-4)


def test_unit_dc_gain_settles_at_target() -> None:
    f = SetpointFilter(3, DT, rate_limit=1.0, pole=-5.0)
    f.reset([0.0, 1.0, -2.0])
    target = np.array([1.5, -0.5, 3.0])
    y, dy, ddy = _run(f, target, 12000)
    np.testing.assert_allclose(y[-1], target, atol=SETTLE_TOL)
    np.testing.assert_allclose(dy[-1], 0.0, atol=SETTLE_TOL)
    np.testing.assert_allclose(ddy[-1], 0.0, atol=SETTLE_TOL)


def test_reset_is_at_rest_and_stays() -> None:
    f = SetpointFilter(2, DT, rate_limit=V_MAX)
    f.reset(0.3)
    y, dy, ddy = _run(f, 0.3, 100)
    np.testing.assert_allclose(y, 0.3, atol=1e-15)
    np.testing.assert_allclose(dy, 0.0, atol=1e-15)
    np.testing.assert_allclose(ddy, 0.0, atol=1e-15)


@pytest.mark.parametrize("pole", [-2.0, -5.0, -20.0])
@pytest.mark.parametrize("amplitude", [3.5, -1.0, 0.01])
def test_velocity_within_rate_limit(pole: float, amplitude: float) -> None:
    """For real poles the impulse response g ≥ 0, so ẏ = g * ṙ has the sign of the ramp and
    (in continuous time) |ẏ| ≤ u̇_max exactly: no velocity overshoot. With the discrete rate
    limiter's staircase the bound is u̇_max·(1 + 2λ_f e⁻² dt), see velocity_bound_factor."""
    f = SetpointFilter(1, DT, rate_limit=V_MAX, pole=pole)
    f.reset(0.0)
    n = int((abs(amplitude) / V_MAX + 20.0 / abs(pole)) / DT)
    y, dy, _ = _run(f, amplitude, n)
    bound = V_MAX * velocity_bound_factor(pole, DT)
    assert np.max(np.abs(dy)) <= bound
    assert np.all(np.sign(amplitude) * dy >= -1e-15), "velocity never reverses"
    # position is monotone and does not overshoot the target
    assert np.all(np.sign(amplitude) * np.diff(y[:, 0]) >= -1e-15)
    assert np.max(np.sign(amplitude) * y) <= abs(amplitude) + 1e-12
    if abs(amplitude) > 1.0:  # a long ramp reaches the limit
        assert np.max(np.abs(dy)) > 0.999 * V_MAX
    # the bound factor is small at 1 ms
    assert velocity_bound_factor(pole, DT) - 1.0 < 0.01


def test_derivatives_consistent_by_finite_differences() -> None:
    f = SetpointFilter(1, DT, rate_limit=V_MAX, pole=-5.0)
    f.reset(0.0)
    y, dy, ddy = _run(f, 0.5, 9000)
    y, dy, ddy = y[:, 0], dy[:, 0], ddy[:, 0]
    fd_dy = (y[2:] - y[:-2]) / (2 * DT)
    fd_ddy = (dy[2:] - dy[:-2]) / (2 * DT)
    # central-difference error ~ dt² max|y'''| / 6 for ẏ; ÿ is C¹ only (y''' jumps with r)
    np.testing.assert_allclose(fd_dy, dy[1:-1], atol=1e-7)
    np.testing.assert_allclose(fd_ddy, ddy[1:-1], atol=1e-4 * np.max(np.abs(ddy)) + 1e-6)
    # also trapezoidal integration of the derivatives reproduces the signal
    np.testing.assert_allclose(y[0] + np.cumsum((dy[1:] + dy[:-1]) / 2) * DT, y[1:], atol=1e-6)


def test_continuous_start() -> None:
    """The third-order filter makes y C²: ẏ(0) = ÿ(0) = 0 and they grow continuously."""
    f = SetpointFilter(1, DT, rate_limit=V_MAX, pole=-5.0)
    f.reset(0.0)
    assert f.dy[0] == 0.0 and f.ddy[0] == 0.0
    y, dy, ddy = f.step(3.0)
    # after one step with the held input r = V_MAX·dt the jerk is a0·r, so
    # ÿ ≈ a0 r dt, ẏ ≈ a0 r dt²/2, y ≈ a0 r dt³/6 -- all vanish with dt (no jump at t = 0)
    a0 = f.coefficients[0]
    r = V_MAX * DT
    assert ddy[0] == pytest.approx(a0 * r * DT, rel=1e-2)
    assert dy[0] == pytest.approx(a0 * r * DT**2 / 2, rel=1e-2)
    assert y[0] == pytest.approx(a0 * r * DT**3 / 6, rel=1e-2)


def test_matches_lsim_of_continuous_filter() -> None:
    """The discrete filter equals the continuous filter driven by the held rate-limited input."""
    f = SetpointFilter(1, DT, rate_limit=V_MAX, pole=-5.0)
    f.reset(0.0)
    n = 5000
    target = 0.1
    r = np.empty(n)
    y = np.empty((n + 1, 3))
    y[0] = 0.0
    for k in range(n):
        out = f.step(target)
        r[k] = f.limited_input[0]
        y[k + 1] = [o[0] for o in out]
    a0, a1, a2 = f.coefficients
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a0, -a1, -a2]])
    B = np.array([[0.0], [0.0], [a0]])
    sys = scipy.signal.StateSpace(A, B, np.eye(3), np.zeros((3, 1)))
    t = np.arange(n + 1) * DT
    u = np.append(r, r[-1])  # r[k] is held over [t_k, t_k+1]
    _, yout, _ = scipy.signal.lsim(sys, u, t, interp=False)
    np.testing.assert_allclose(y, yout, rtol=LSIM_RTOL, atol=LSIM_RTOL * target)
    # the rate limiter itself
    np.testing.assert_allclose(
        np.diff(np.concatenate([[0.0], r]))[: int(target / V_MAX / DT)], V_MAX * DT, rtol=1e-12
    )


def test_matches_lsim_without_rate_limit_step() -> None:
    f = SetpointFilter(1, DT, rate_limit=None, pole=-3.0)
    f.reset(0.0)
    n = 3000
    y = np.array([f.step(1.0)[0][0] for _ in range(n)])
    a0, a1, a2 = f.coefficients
    t = np.arange(n + 1) * DT
    _, yout, _ = scipy.signal.lsim(([a0], [1, a2, a1, a0]), np.ones(n + 1), t, interp=False)
    np.testing.assert_allclose(y, yout[1:], rtol=LSIM_RTOL, atol=LSIM_RTOL)


def test_step_returns_views_without_allocating_new_buffers() -> None:
    f = SetpointFilter(7, DT, rate_limit=1.0)
    f.reset(np.zeros(7))
    y1, _, _ = f.step(np.ones(7))
    y1_copy = y1.copy()
    y2, _, _ = f.step(np.ones(7))
    assert np.shares_memory(y1, y2)
    assert not np.array_equal(y1_copy, y2)
    assert np.array_equal(y1, y2)  # the view was overwritten: copy to keep values


def test_trajectory_equals_stepping_and_keeps_state() -> None:
    f = SetpointFilter(2, DT, rate_limit=[0.07, 0.5], pole=-5.0)
    f.reset([9.0, 9.0])
    t = np.array([0.0, 0.5, 1.0, 0.25, 3.0])
    y, dy, ddy = f.trajectory([0.0, 1.0], [1.0, -1.0], t)
    assert y.shape == (5, 2)
    np.testing.assert_array_equal(f.y, [9.0, 9.0])  # trajectory does not touch the state
    g = SetpointFilter(2, DT, rate_limit=[0.07, 0.5], pole=-5.0)
    g.reset([0.0, 1.0])
    ys, dys, ddys = _run(g, np.array([1.0, -1.0]), 3000)
    idx = np.rint(t / DT).astype(int)
    np.testing.assert_allclose(y, ys[idx], rtol=0, atol=1e-14)
    np.testing.assert_allclose(dy, dys[idx], atol=1e-14)
    np.testing.assert_allclose(ddy, ddys[idx], atol=1e-14)
    np.testing.assert_array_equal(y[0], [0.0, 1.0])
    with pytest.raises(InvalidInputError):
        f.trajectory(0.0, 1.0, [0.0005])
    with pytest.raises(InvalidInputError):
        f.trajectory(0.0, 1.0, [-1.0])


def test_custom_coefficients_and_validation() -> None:
    f = SetpointFilter(1, DT, coefficients=(8.0, 12.0, 6.0))  # (s + 2)^3
    assert f.coefficients == (8.0, 12.0, 6.0)
    with pytest.raises(InvalidInputError, match="Hurwitz"):
        SetpointFilter(1, DT, coefficients=(10.0, 1.0, 1.0))
    for kwargs in (
        {"n_channels": 0},
        {"n_channels": 1.5},
        {"n_channels": 1, "dt": 0.0},
        {"n_channels": 1, "dt": math.nan},
        {"n_channels": 1, "rate_limit": 0.0},
        {"n_channels": 1, "rate_limit": -1.0},
        {"n_channels": 1, "pole": 1.0},
        {"n_channels": 1, "pole": math.inf},
    ):
        with pytest.raises(InvalidInputError):
            SetpointFilter(**kwargs)  # type: ignore[arg-type]


def test_step_scalar_is_step_of_a_one_channel_filter() -> None:
    a = SetpointFilter(1, DT, rate_limit=V_MAX, pole=-5.0)
    b = SetpointFilter(1, DT, rate_limit=V_MAX, pole=-5.0)
    a.reset(0.2)
    b.reset(0.2)
    for k in range(3000):
        target = 0.5 if k < 2000 else 0.1
        y, dy, ddy = a.step(np.array([target]))
        assert b.step_scalar(target) == [y[0], dy[0], ddy[0]]  # bit for bit, floats
    with pytest.raises(InvalidInputError, match="one-channel"):
        SetpointFilter(2, DT).step_scalar(1.0)
