"""Tests of ropewind.control.poles (thesis Eq. A.1, Table A.5)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
from hypothesis import given
from hypothesis import strategies as st

from ropewind.control.poles import THESIS_EXPERIMENT, THESIS_SIMULATION, PoleSet, pd_gains
from ropewind.exceptions import InvalidInputError

ROOT_RTOL = 1e-6  # numpy.roots of a double root is accurate only to ~sqrt(eps)


@given(st.floats(min_value=-1e3, max_value=-1e-3))
def test_double_root_at_pole(lam: float) -> None:
    a0, a1 = pd_gains(lam)
    assert a0 == pytest.approx(lam**2)
    assert a1 == pytest.approx(-2.0 * lam)
    roots = np.roots([1.0, a1, a0])
    np.testing.assert_allclose(roots.real, [lam, lam], rtol=ROOT_RTOL)
    np.testing.assert_allclose(roots.imag, 0.0, atol=ROOT_RTOL * abs(lam))


@pytest.mark.parametrize("lam", [-4.0, -10.0, -20.0])
def test_closed_loop_decays_critically(lam: float) -> None:
    """ë + a1 ė + a0 e = 0 from e(0)=1, ė(0)=0 follows (1 − λt) e^{λt}: no overshoot, decays."""
    a0, a1 = pd_gains(lam)
    t = np.linspace(0.0, 10.0 / abs(lam), 400)
    sol = scipy.integrate.solve_ivp(
        lambda _t, x: [x[1], -a1 * x[1] - a0 * x[0]],
        (0, t[-1]),
        [1.0, 0.0],
        t_eval=t,
        rtol=1e-10,
        atol=1e-12,
    )
    e = sol.y[0]
    np.testing.assert_allclose(e, (1.0 - lam * t) * np.exp(lam * t), atol=1e-8)
    assert np.all(e >= -1e-9), "a critically damped error must not overshoot"
    assert np.all(np.diff(e) <= 1e-12)
    assert abs(e[-1]) < 1e-3


@pytest.mark.parametrize("bad", [0.0, 1.0, math.nan, math.inf, -math.inf, "x", None, True])
def test_bad_pole_rejected(bad: object) -> None:
    with pytest.raises(InvalidInputError):
        pd_gains(bad)  # type: ignore[arg-type]


def test_thesis_table_a5() -> None:
    assert THESIS_SIMULATION["fs"] == PoleSet(-10.0, -20.0, -10.0)
    assert THESIS_SIMULATION["pt"] == PoleSet(-5.0, -12.0, -4.0)
    assert THESIS_EXPERIMENT["fs"] == PoleSet(-5.0, -12.0, -4.0)
    assert THESIS_EXPERIMENT["pt"] == PoleSet(-5.0, -12.0, -4.0)
    with pytest.raises(TypeError):
        THESIS_SIMULATION["fs"] = PoleSet(-1, -1, -1)  # type: ignore[index]


def test_poleset_frozen_and_validated() -> None:
    ps = PoleSet(-10, -20, -10)
    assert isinstance(ps.tangential, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ps.tangential = -1.0  # type: ignore[misc]
    with pytest.raises(InvalidInputError, match="transversal"):
        PoleSet(-1.0, 0.0, -1.0)
    gains = ps.gains()
    assert gains["transversal"] == (400.0, 40.0)
