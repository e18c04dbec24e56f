"""Rate-aware Frenet-Serret smoothing (``max_rate_rad_s``): bounded spool-vector rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frames.frame_test_curves import Helix, PlanarS, line_arc_line
from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.frames import FrenetSerretGenerator, FrenetSerretParams

TOL_EXACT = 1e-12
RATE_SLACK = 1e-9  # relative slack of the per-step bound (rounding of the rotation)
DT_S = 1e-3


def _step_angles(B: np.ndarray) -> np.ndarray:
    c = np.einsum("ij,ij->i", B[1:], B[:-1])
    s = np.linalg.norm(np.cross(B[1:], B[:-1]), axis=1)
    return np.arctan2(s, c)


def test_helix_is_exact_with_the_rate_bound() -> None:
    helix = Helix(radius=0.08, pitch=0.02, turns=1.25)  # B turns at ~0.5 rad/s here
    gen = FrenetSerretGenerator(helix, max_rate_rad_s=1.0)
    th = np.linspace(0.0, 1.0, 4001)
    gen.reset(0.0)
    for t in th[1:]:
        np.testing.assert_allclose(gen.step(t), helix.frenet(t), atol=TOL_EXACT)
    assert (gen.n_jumps, gen.n_fast, gen.n_limited) == (0, 0, 0)


@pytest.mark.parametrize(
    "curve", [PlanarS(R0=random_rotation(np.random.default_rng(7))), line_arc_line()]
)
def test_inflection_and_straight_pieces_unchanged(curve) -> None:
    th = np.linspace(0.0, 1.0, 6001)
    a = FrenetSerretGenerator(curve)
    b = FrenetSerretGenerator(curve, max_rate_rad_s=1.0)
    a.reset(0.0)
    b.reset(0.0)
    for t in th[1:]:
        np.testing.assert_array_equal(b.step(t), a.step(t))
    assert b.n_fast == 0 and b.n_limited == 0


@pytest.mark.parametrize("max_rate", [1.0, 2.0])
def test_spool_vector_rate_is_bounded_on_the_shipped_path(shipped_path, max_rate) -> None:
    S = shipped_path
    th = np.append(np.arange(0.0, 1.0, 0.07 * DT_S / S.length), 1.0)  # nominal speed
    gen = FrenetSerretGenerator(S, dt=DT_S, max_rate_rad_s=max_rate)
    B = np.empty((th.size, 3))
    B[0] = gen.reset(th[0])[:, 2]
    for k in range(1, th.size):
        B[k] = gen.step_tuple(float(th[k]))[2::3]
    assert _step_angles(B).max() <= max_rate * DT_S * (1.0 + RATE_SLACK)
    assert gen.n_fast > 0  # the thesis frame turns faster than that somewhere on this path
    # without the bound the frame turns at up to tens of rad/s (the defect)
    gen0 = FrenetSerretGenerator(S, dt=DT_S)
    B0 = np.empty_like(B)
    B0[0] = gen0.reset(th[0])[:, 2]
    for k in range(1, th.size):
        B0[k] = gen0.step_tuple(float(th[k]))[2::3]
    assert _step_angles(B0).max() > 10.0 * DT_S


def test_output_converges_to_raw_frame_after_a_fast_turn(shipped_path) -> None:
    S = shipped_path
    gen = FrenetSerretGenerator(S, dt=DT_S, max_rate_rad_s=1.0)
    th = np.arange(0.33, 0.40, 0.07 * DT_S / S.length)
    gen.reset(th[0])
    for t in th[1:]:
        gen.step(t)
    assert gen.n_fast > 0
    for _ in range(20000):  # stand still at the last theta: the transient decays (4.9)-(4.11)
        gen.step(th[-1])
    assert not gen.smoothing
    np.testing.assert_allclose(gen.frame, gen.raw_frame, atol=1e-9)


def test_invalid_rate_raises() -> None:
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(InvalidInputError):
            FrenetSerretParams(max_rate_rad_s=bad)
    assert FrenetSerretParams().max_rate_rad_s is None  # the thesis' frame by default
