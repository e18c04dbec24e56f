"""Hot-path projection ``Projector.step``: same numbers as ``project``, derivatives reused."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.path import Helix, ProjectionState, Projector

SPEED_M_S = 0.07  # nominal traversal speed
DT_S = 1e-3
TOL_SAME = 1e-12


def test_step_equals_project_along_the_shipped_path(shipped_path) -> None:
    S = shipped_path
    dth = SPEED_M_S * DT_S / S.length
    offset = np.array([0.0, 0.003, -0.002])
    thetas = np.arange(0.01, 0.99, 50 * dth)  # a moving point, 50 control steps apart
    P_step, P_proj = Projector(S), Projector(S)
    st = P_step.step(S(thetas[0]) + offset, None)
    th_s = st.theta_star
    th_p = P_proj.project(S(thetas[0]) + offset).theta_star
    assert th_s == th_p
    state_id, buf_id = id(st), id(st.derivs)
    n_evals = []
    for t in thetas[1:]:
        y = S(t) + offset
        st = P_step.step(y, th_s)
        r = P_proj.project(y, th_p)
        assert id(st) == state_id and id(st.derivs) == buf_id  # reused, not allocated
        for name in ("theta_star", "alpha", "beta", "distance"):
            assert getattr(st, name) == pytest.approx(getattr(r, name), abs=TOL_SAME, rel=0)
        assert (st.feasible, st.iterations, st.at_end, st.converged) == (
            r.feasible,
            r.iterations,
            r.at_end,
            r.converged,
        )
        # the derivatives at theta* are exactly those of the curve there
        np.testing.assert_array_equal(st.derivs, S.derivatives(st.theta_star))
        assert st.derivs_flat == tuple(st.derivs.ravel().tolist())
        th_s, th_p = st.theta_star, r.theta_star
        n_evals.append(st.iterations + 1)
    assert st.feasible and np.median(n_evals) <= 3


def test_step_terminates_at_an_evaluated_iterate_within_tol(shipped_path) -> None:
    """(4.24): the returned iterate is where the last Newton step was computed (< tol)."""
    S = shipped_path
    P = Projector(S, tol=1e-10)
    y = S(0.4) + np.array([0.002, -0.001, 0.003])
    st = P.step(y, 0.4 - 2e-5)
    d = st.derivs
    r = y - d[0]
    g = -2.0 * r @ d[1]
    h = 2.0 * d[1] @ d[1] - 2.0 * r @ d[2]
    assert abs(g / h) < P.tol  # the untaken Newton step
    assert isinstance(st, ProjectionState) and st.converged


def test_step_on_a_generic_curve_and_at_the_ends() -> None:
    H = Helix(0.08, 0.02, 1.25)
    P = Projector(H)
    y = H(0.3) + 0.003
    st = P.step(y, 0.29)
    assert st.theta_star == pytest.approx(P.project(y, 0.29).theta_star, abs=TOL_SAME)
    np.testing.assert_allclose(st.derivs, H.derivatives(st.theta_star), atol=1e-14)
    st = P.step(H(0.0) - 0.05 * H(0.0, 1) / H.length, 0.01)  # before the start
    assert st.theta_star == 0.0 and st.at_end and st.converged
