"""Compiled path kernels (numba): the same numbers as the public API and as their own source
run by the interpreter, along the shipped three-rod path."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.path import Projector, QuarticSpline
from ropewind.path.spline_table import spline_eval

TOL_SAME = 1e-12
SPEED_M_S = 0.07
DT_S = 1e-3
_FIELDS = (
    "theta_star",
    "alpha",
    "beta",
    "distance",
    "iterations",
    "feasible",
    "at_end",
    "converged",
)


class _Wrapped:
    """The spline behind the bare Curve protocol: the Projector drives the same compiled Newton
    iteration from Python (one ``derivatives`` call per evaluation)."""

    def __init__(self, curve: QuarticSpline) -> None:
        self._c = curve
        self.length = curve.length

    def __call__(self, theta, order: int = 0):
        return self._c(theta, order)

    def derivatives(self, theta: float) -> np.ndarray:
        return self._c.derivatives(theta)


def test_spline_kernel_equals_interpreted_source_and_public_api(shipped_path) -> None:
    S = shipped_path
    thetas = np.concatenate((np.linspace(0.0, 1.0, 4001), S.breakpoints, [-1e-3, 1.0 + 1e-3]))
    out, ref = np.empty((4, 3)), np.empty((4, 3))
    for t in thetas.tolist():
        spline_eval(S.kernel_table, t, out)
        spline_eval.py_func(S.kernel_table, t, ref)  # the kernel's source, interpreted
        np.testing.assert_allclose(out, ref, atol=TOL_SAME, rtol=0)
        np.testing.assert_array_equal(S.derivatives(t), out)
    inside = np.clip(thetas, 0.0, 1.0)
    batch = np.stack([S(inside, k) for k in range(4)], axis=1)  # the batch API loops the kernel
    single = np.array([S.derivatives(t) for t in inside.tolist()])
    np.testing.assert_array_equal(batch, single)


def test_compiled_projection_equals_python_driven_iteration(shipped_path) -> None:
    """Projector.step on a QuarticSpline (one compiled call) and on the same curve behind the
    bare protocol (the iteration driven from Python) give identical results along the path."""
    S = shipped_path
    dth = SPEED_M_S * DT_S / S.length
    offset = np.array([0.0, 0.003, -0.002])
    thetas = np.arange(0.0, 1.0, 10 * dth)
    fast, slow = Projector(S), Projector(_Wrapped(S))
    y = S(0.0) + offset
    a, b = fast.step(y, None), slow.step(y, None)
    th_a, th_b = a.theta_star, b.theta_star
    for k, t in enumerate(thetas.tolist()):
        y = S(t) + offset + 1e-4 * np.sin(0.05 * k)
        a, b = fast.step(y, th_a), slow.step(y, th_b)
        va, vb = ([getattr(s, n) for n in _FIELDS] for s in (a, b))
        assert va == pytest.approx(vb, abs=TOL_SAME, rel=0)
        np.testing.assert_allclose(a.derivs, b.derivs, atol=TOL_SAME, rtol=0)
        th_a, th_b = a.theta_star, b.theta_star
    r = fast.project(S(0.5) + offset)  # the public call, global start
    assert r.theta_star == pytest.approx(slow.project(S(0.5) + offset).theta_star, abs=TOL_SAME)
