"""Integration: the frames and the spool orientation on a ropewind.path.QuarticSpline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.winding import SpoolOrientation

path = pytest.importorskip("ropewind.path")

TOL_ORTHO = 1e-12
FD_H = 1e-6


@pytest.fixture(scope="module")
def spline():
    phi = np.linspace(0.0, 2.0 * math.pi * 1.25, 60)
    pts = np.column_stack((0.45 + 0.08 * np.cos(phi), 0.3 + 0.08 * np.sin(phi), -0.16 + 0.0 * phi))
    line = np.linspace(pts[-1], [0.66, 0.0, -0.1], 8)[1:]
    return path.QuarticSpline(np.vstack((pts, line)))


def test_frames_on_quartic_spline(spline) -> None:
    pt = ParallelTransportFrame(spline)
    fs = FrenetSerretGenerator(spline)
    th = np.linspace(0.0, 1.0, 5001)
    fs.reset(0.0)
    prev = None
    for t in th:
        R = pt.frame(t)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL_ORTHO)
        assert abs(np.linalg.det(R) - 1.0) < TOL_ORTHO
        F = fs.step(t)
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=TOL_ORTHO)
        if prev is not None:
            assert np.abs(R - prev).max() < 0.05  # continuous along the path
        prev = R
    for t in np.linspace(0.01, 0.99, 23):
        de = (pt.frame(t + FD_H)[:, 1] - pt.frame(t - FD_H)[:, 1]) / (2 * FD_H)
        assert abs(de @ pt.frame(t)[:, 2]) < 1e-6 * (1.0 + np.linalg.norm(de))  # no twist
    # on the planar loop (z const) the FS binormal and the PT e_pitch are both vertical
    assert abs(fs.reset(0.3)[2, 2]) == pytest.approx(1.0, abs=1e-6)
    assert abs(pt.frame(0.3)[2, 2]) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("frame", ["fs", "pt"])
def test_spool_orientation_on_quartic_spline(spline, frame: str) -> None:
    s = SpoolOrientation(spline, frame=frame).run(np.linspace(0.0, 1.0, 3001))
    Bd = s.spool_axis_desired
    np.testing.assert_allclose(np.linalg.norm(Bd, axis=1), 1.0, atol=1e-12)
    assert np.all(Bd[:, 2] <= -math.sin(math.radians(10.0)) + 1e-12)
    # around the vertical-rod loop the spool points down
    loop = s.theta < spline.knots[50]
    np.testing.assert_allclose(Bd[loop, 2], -1.0, atol=1e-6)
