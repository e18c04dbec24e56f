"""Hot-path frame evaluation from given curve derivatives: same numbers as the public calls."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.path import Projector

TOL_SAME = 1e-12


def test_pt_frame_and_derivative_at_equals_public(shipped_path) -> None:
    S = shipped_path
    pt = ParallelTransportFrame(S)
    R, dR = np.empty((3, 3)), np.empty((3, 3))
    for t in np.concatenate((np.linspace(0.0, 1.0, 1501), pt.sample_thetas[::97])):
        R0, dR0 = pt.frame_and_derivative(t)
        pt.frame_and_derivative_at(t, S.derivatives(t), R, dR)
        np.testing.assert_allclose(R, R0, atol=TOL_SAME, rtol=0)
        np.testing.assert_allclose(dR, dR0, atol=TOL_SAME * 100, rtol=0)  # |dR| ~ 1e2
        R2, dR2 = np.empty((3, 3)), np.empty((3, 3))
        pt.frame_and_derivative_at(t, tuple(S.derivatives(t).ravel().tolist()), R2, dR2)
        np.testing.assert_array_equal(R2, R)
        np.testing.assert_array_equal(dR2, dR)


def test_pt_at_with_projection_state(shipped_path) -> None:
    S = shipped_path
    pt = ParallelTransportFrame(S)
    P = Projector(S)
    R, dR = np.empty((3, 3)), np.empty((3, 3))
    st = P.step(S(0.5) + 0.002, None)
    pt.frame_and_derivative_at(st.theta_star, st.derivs, R, dR)
    R0, dR0 = pt.frame_and_derivative(st.theta_star)
    np.testing.assert_array_equal(R, R0)
    np.testing.assert_array_equal(dR, dR0)
    # a non-contiguous derivative array is read correctly as well
    D = np.asfortranarray(S.derivatives(0.25))
    pt.frame_and_derivative_at(0.25, D, R, dR)
    np.testing.assert_array_equal(R, pt.frame(0.25))


@pytest.mark.parametrize("max_rate", [None, 1.0])
def test_fs_step_at_equals_step_with_history(shipped_path, max_rate) -> None:
    S = shipped_path
    dth = 0.07e-3 / S.length
    th = np.arange(0.33, 0.37, dth)  # across a fast turn of the osculating plane
    a = FrenetSerretGenerator(S, max_rate_rad_s=max_rate)
    b = FrenetSerretGenerator(S, max_rate_rad_s=max_rate)
    a.reset(th[0])
    b.reset(th[0])
    for t in th[1:]:
        Ra = a.step(t)
        Rb = np.array(b.step_at_tuple(t, S.derivatives(t))).reshape(3, 3)
        np.testing.assert_allclose(Rb, Ra, atol=TOL_SAME, rtol=0)
    assert (a.n_jumps, a.n_fast, a.n_limited) == (b.n_jumps, b.n_fast, b.n_limited)
    if max_rate is not None:
        assert a.n_fast > 0 and a.n_limited > 0  # the window exercises the rate repair
