"""Tests of teach-in import, point selection and flattening (§4.4)."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.path import Helix
from ropewind.path.teach import (
    TeachRecording,
    flatten,
    flatten_parameter_range,
    load_points_csv,
    load_teach_csv,
    rdp,
    save_teach_csv,
    select_points,
    smooth_positions,
)

FS = 100.0
JITTER_M = 0.0005  # allowance for what smoothing leaves of the tremor [m]


def _synthetic_recording(rng: np.random.Generator) -> tuple[TeachRecording, np.ndarray]:
    """A helix traversed at ~0.07 m/s with rests, 10 Hz tremor (0.4 mm) and white noise."""
    H = Helix(0.08, 0.03, 1.5, center=(0.45, 0.3, -0.16))
    T = H.length / 0.07
    t_move = np.arange(0.0, T, 1 / FS)
    u = t_move / T
    u = u**3 * (10 - 15 * u + 6 * u * u)  # min-jerk progress
    clean = np.concatenate((np.repeat(H(0.0)[None], 150, 0), H(u), np.repeat(H(1.0)[None], 150, 0)))
    t = np.arange(clean.shape[0]) / FS
    tremor = 0.0004 / np.sqrt(3) * np.sin(2 * np.pi * 10 * t[:, None] + rng.uniform(0, 6, 3))
    noisy = clean + tremor + rng.normal(scale=5e-5, size=clean.shape)
    return TeachRecording(t=t, positions=noisy), clean


def test_csv_roundtrip(tmp_path, rng):
    rec, _ = _synthetic_recording(rng)
    f = tmp_path / "rec.csv"
    save_teach_csv(f, rec, comment="test")
    back = load_teach_csv(f)
    np.testing.assert_allclose(back.t, rec.t, atol=1e-4)
    np.testing.assert_allclose(back.positions, rec.positions, atol=1e-6)
    assert back.source == str(f) and back.n_samples == rec.n_samples
    assert back.sample_rate == pytest.approx(FS)
    with pytest.raises(ValueError):
        back.positions[0, 0] = 1.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty"),
        ("# only a comment\n", "empty"),
        ("time,x,y,z\n0,0,0,0\n", "line 1: expected the header"),
        ("t,x,y,z\n0,0,0,0\n", "at least 2 data rows"),
        ("t,x,y,z\n0,0,0,0\n0.01,0,0\n", "line 3: expected 4"),
        ("t,x,y,z\n0,0,0,0\n0.01,0,abc,0\n", "line 3: not a number"),
        ("t,x,y,z\n0,0,0,0\n0.01,0,nan,0\n", "line 3: non-finite"),
        ("t,x,y,z\n0,0,0,0\n0.01,0,0,0\n0.01,0,0,0\n", "line 4: time"),
    ],
)
def test_malformed_csv(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InvalidInputError, match=match):
        load_teach_csv(f)


def test_missing_file(tmp_path):
    with pytest.raises(InvalidInputError, match="not found"):
        load_teach_csv(tmp_path / "nope.csv")


def test_recording_validation():
    with pytest.raises(InvalidInputError, match="shape"):
        TeachRecording(t=np.arange(3.0), positions=np.zeros((3, 2)))
    with pytest.raises(InvalidInputError, match="increase"):
        TeachRecording(t=np.array([0.0, 1.0, 1.0]), positions=np.zeros((3, 3)))


def test_smoothing_removes_tremor(rng):
    rec, clean = _synthetic_recording(rng)
    sm = smooth_positions(rec)
    err = np.linalg.norm(sm - clean, axis=1)[50:-50]
    assert np.sqrt(np.mean(err**2)) < 5e-5  # from 0.4 mm tremor to < 0.05 mm
    with pytest.raises(InvalidInputError, match="cutoff"):
        smooth_positions(rec, cutoff_hz=60.0)


def test_rdp_tolerance(rng):
    th = np.linspace(0, 1, 2000)
    pts = Helix(0.08, 0.0, 1.25)(th)
    idx = rdp(pts, 0.003)
    assert idx[0] == 0 and idx[-1] == th.size - 1
    # every dropped point is within tolerance of the simplified polyline
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        seg = pts[b] - pts[a]
        q = pts[a + 1 : b] - pts[a]
        u = np.clip(q @ seg / (seg @ seg), 0, 1)
        assert np.all(np.linalg.norm(q - u[:, None] * seg, axis=1) <= 0.003 + 1e-12)
    assert 10 <= idx.size <= 20  # ~11 points per turn at 3 mm on r = 0.08 m


def test_selection_spline_within_tolerance(rng):
    rec, clean = _synthetic_recording(rng)
    tol = 0.003
    sel = select_points(rec, tolerance=tol)
    S = sel.spline()
    # rests removed: no two selected points at the start/end coincide within 1 mm
    assert np.all(np.linalg.norm(np.diff(sel.points, axis=0), axis=1) > 1e-3)
    assert sel.points.shape[0] < rec.n_samples / 20
    assert sel.max_deviation <= tol
    # independent check: every moving sample of the clean path is near the spline
    dense = S(np.linspace(0, 1, 20001))
    moving = clean[150:-150:7]
    d = np.min(np.linalg.norm(moving[:, None] - dense[None], axis=2), axis=1)
    assert d.max() <= tol + JITTER_M
    np.testing.assert_allclose(S(0.0), clean[0], atol=tol)
    np.testing.assert_allclose(S(1.0), clean[-1], atol=tol)
    gaps = np.linalg.norm(np.diff(sel.points, axis=0), axis=1)
    assert gaps.max() <= sel.max_spacing * 1.05


def test_select_rejects_bad_arguments(rng):
    rec, _ = _synthetic_recording(rng)
    with pytest.raises(InvalidInputError, match="tolerance"):
        select_points(rec, tolerance=0.0)
    still = TeachRecording(t=rec.t, positions=np.zeros_like(rec.positions))
    with pytest.raises(InvalidInputError, match="never moves"):
        select_points(still)


def test_flatten():
    pts = np.c_[np.arange(6.0), np.zeros(6), np.array([0.0, 1, 2, 3, 4, 5])]
    out = flatten(pts, 1, 4)
    np.testing.assert_array_equal(out[:, 2], [0, 2, 2, 2, 4, 5])
    assert pts[1, 2] == 1.0  # input untouched
    out = flatten(pts, 0, 2, z=-0.16)
    np.testing.assert_array_equal(out[:2, 2], -0.16)
    with pytest.raises(InvalidInputError, match="index range"):
        flatten(pts, 3, 3)
    out = flatten_parameter_range(np.c_[np.arange(6.0), np.zeros((6, 2))], 0.2, 0.6, z=1.0)
    np.testing.assert_array_equal(out[:, 2], [0, 1, 1, 1, 0, 0])
    with pytest.raises(InvalidInputError, match="theta_start"):
        flatten_parameter_range(pts, 0.5, 0.4)


def test_load_points_csv(tmp_path):
    f = tmp_path / "pts.csv"
    f.write_text("# points\nx,y,z\n0,0,0\n0.1,0,0\n0.2,0.1,0\n")
    np.testing.assert_allclose(load_points_csv(f)[2], [0.2, 0.1, 0.0])
    f.write_text("x,y,z\n0,0,0\n0.1,0\n")
    with pytest.raises(InvalidInputError, match="line 3"):
        load_points_csv(f)
