"""The shipped teach-in example of the default three-rod scenario (docs/architecture.md)."""

from __future__ import annotations

from importlib.resources import files

import numpy as np
import pytest

from ropewind.path import QuarticSpline
from ropewind.path.teach import load_teach_csv, select_points

REACH_M = 0.75
Z_MIN, Z_MAX = -0.26, 0.10
LENGTH_RANGE_M = (3.2, 3.8)
ROD_A_XY = np.array([0.45, 0.30])
ROD_C_XY = np.array([0.45, -0.30])
ROD_B_YZ = np.array([0.0, -0.10])
ROD_RADIUS_M = 0.015


@pytest.fixture(scope="module")
def spline_and_recording():
    path = files("ropewind") / "scenarios" / "three_rods_teach.csv"
    rec = load_teach_csv(str(path))
    sel = select_points(rec)
    return QuarticSpline(sel.points), rec, sel


def _winding_number(plane_pts: np.ndarray, centre: np.ndarray) -> float:
    d = plane_pts - centre
    ang = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return abs(ang[-1] - ang[0]) / (2 * np.pi)


def _near_run(mask: np.ndarray) -> slice:
    """The longest contiguous run of True."""
    best, start = (0, 0), None
    for i, m in enumerate(np.append(mask, False)):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    return slice(*best)


def test_recording_shape(spline_and_recording):
    _, rec, sel = spline_and_recording
    assert rec.sample_rate == pytest.approx(100.0)
    assert rec.n_samples > 4000
    assert 30 <= sel.points.shape[0] <= 200


def test_length_regularity_and_bounds(spline_and_recording):
    S, rec, _ = spline_and_recording
    assert LENGTH_RANGE_M[0] <= S.length <= LENGTH_RANGE_M[1]
    vmin, _ = S.min_speed()
    assert vmin > 0.5 * S.length  # chord-length parametrisation: nearly uniform speed
    for pts in (S(np.linspace(0, 1, 20001)), rec.positions):
        assert np.linalg.norm(pts, axis=1).max() <= REACH_M
        assert pts[:, 2].min() > Z_MIN and pts[:, 2].max() < Z_MAX


def test_start_and_end(spline_and_recording):
    S, _, _ = spline_and_recording
    p0 = S(0.0)
    assert np.linalg.norm(p0[:2] - ROD_A_XY) == pytest.approx(0.10, abs=0.015)
    assert p0[2] == pytest.approx(-0.16, abs=0.01)


def test_loops_encircle_the_rods(spline_and_recording):
    S, _, _ = spline_and_recording
    P = S(np.linspace(0, 1, 40001))
    # rods A and C: vertical axes, project to the x-y plane
    for centre in (ROD_A_XY, ROD_C_XY):
        near = np.linalg.norm(P[:, :2] - centre, axis=1) < 0.12
        run = P[_near_run(near)]
        assert _winding_number(run[:, :2], centre) >= 1.0
        # the loop stays clear of the rod surface
        assert np.linalg.norm(run[:, :2] - centre, axis=1).min() > 2 * ROD_RADIUS_M
    # rod B: horizontal axis along x, project to the y-z plane, only beyond its free end
    near = (np.linalg.norm(P[:, 1:] - ROD_B_YZ, axis=1) < 0.12) & (P[:, 0] > 0.58)
    run = P[_near_run(near)]
    assert _winding_number(run[:, 1:], ROD_B_YZ) >= 1.0
    assert run[:, 0].min() > 0.58 and run[:, 0].max() < 0.80
