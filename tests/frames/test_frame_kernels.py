"""Compiled frame kernels (numba) along the shipped three-rod path: the hot path, the public API
and the kernels' own source run by the interpreter agree to 1e-12 (FS: with its history)."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.frames.frenet_serret import fs_step
from ropewind.frames.parallel_transport import pt_frame_and_derivative_kernel
from ropewind.path import Projector

TOL_SAME = 1e-12
DT_S = 1e-3


def _controller_thetas(S, step: int = 1) -> tuple[np.ndarray, list[np.ndarray]]:
    """theta* and the derivative buffers of Projector.step along the path at 0.07 m/s."""
    dth = 0.07 * DT_S / S.length
    P = Projector(S)
    offset = np.array([0.0, 0.003, -0.002])
    th = P.step(S(0.0) + offset, None).theta_star
    thetas, derivs = [], []
    for t in np.arange(0.0, 1.0, step * dth).tolist():
        st = P.step(S(t) + offset, th)
        th = st.theta_star
        thetas.append(th)
        derivs.append(st.derivs.copy())
    return np.array(thetas), derivs


def test_pt_hot_path_equals_public_and_interpreted_kernel(shipped_path) -> None:
    S = shipped_path
    pt = ParallelTransportFrame(S)
    thetas, derivs = _controller_thetas(S, step=7)
    R, dR, R1, dR1 = (np.empty((3, 3)) for _ in range(4))
    tab = pt.kernel_table.copy()
    for t, d in zip(thetas.tolist(), derivs, strict=True):
        pt.frame_and_derivative_at(t, d, R, dR)
        R0, dR0 = pt.frame_and_derivative(t)
        np.testing.assert_array_equal(R, R0)
        np.testing.assert_array_equal(dR, dR0)
        pt_frame_and_derivative_kernel.py_func(tab, t, d, R1, dR1)
        np.testing.assert_allclose(R1, R, atol=TOL_SAME, rtol=0)
        np.testing.assert_allclose(dR1, dR, atol=TOL_SAME * 100, rtol=0)  # |dR| ~ 1e2
        assert pt.last_position == tuple(d[0].tolist())
    np.testing.assert_array_equal(
        pt.frames(np.sort(thetas[:500])), [pt.frame(t) for t in np.sort(thetas[:500])]
    )


@pytest.mark.parametrize("max_rate", [None, 1.0])
def test_fs_compiled_step_equals_interpreted_source_with_history(shipped_path, max_rate) -> None:
    """The whole path at the nominal speed: the compiled step and its source interpreted, on
    twin states, stay equal to 1e-12 including the hold/flip/jump/rate history."""
    S = shipped_path
    thetas, derivs = _controller_thetas(S)
    a = FrenetSerretGenerator(S, max_rate_rad_s=max_rate)
    a.reset(float(thetas[0]))
    st = a.state.copy()
    for t, d in zip(thetas[1:].tolist(), derivs[1:], strict=True):
        Ra = a.step_at_tuple(t, d)
        fs_step.py_func(st, d)
        np.testing.assert_allclose(st, a.state, atol=TOL_SAME, rtol=0)
    assert a.n_jumps > 0 and a.n_holds > 0
    if max_rate is not None:
        assert a.n_fast > 0 and a.n_limited > 0
    np.testing.assert_array_equal(np.array(Ra).reshape(3, 3), a.frame)
    # (the batch function frenet_serret runs its own dense run: tests/frames/test_frenet_batch.py)
