"""Repaired Frenet-Serret frame: analytic helix, inflection flip, hold, jump smoothing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frames.frame_test_curves import Helix, PlanarS, line_arc_line, two_plane_arcs
from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.frames import FrenetSerretGenerator, FrenetSerretParams, frenet_serret
from ropewind.rotations import quat_angle, quat_conjugate, quat_from_matrix, quat_multiply

TOL_ORTHO = 1e-12
TOL_EXACT = 1e-12  # generator vs closed-form frame where no repair is active
RATE_RTOL = 0.01  # relative tolerance of the measured smoothing rate

HELIX = Helix(radius=0.08, pitch=0.02, turns=1.25)
S_CURVE = PlanarS(R0=random_rotation(np.random.default_rng(7)))
LAL = line_arc_line()
CURVES = {"helix": HELIX, "s_curve": S_CURVE, "line_arc_line": LAL, "jump": two_plane_arcs()}


def _check_rotation(R: np.ndarray) -> None:
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL_ORTHO)
    assert abs(np.linalg.det(R) - 1.0) < TOL_ORTHO


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = 0.5 * (np.trace(Ra @ Rb.T) - 1.0)
    s = 0.5 * np.linalg.norm(
        [
            Ra[2] @ Rb[1] - Ra[1] @ Rb[2],
            Ra[0] @ Rb[2] - Ra[2] @ Rb[0],
            Ra[1] @ Rb[0] - Ra[0] @ Rb[1],
        ]
    )
    return math.atan2(s, c)


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(sorted(CURVES)),
    thetas=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=60),
    k_q=st.floats(0.5, 50.0),
)
def test_every_output_is_a_rotation(name: str, thetas: list[float], k_q: float) -> None:
    F = frenet_serret(CURVES[name], np.sort(thetas), k_q=k_q)
    for R in F:
        _check_rotation(R)


def test_helix_equals_analytic_frenet_frame() -> None:
    gen = FrenetSerretGenerator(HELIX)
    th = np.linspace(0.0, 1.0, 4001)
    np.testing.assert_allclose(gen.reset(0.0), HELIX.frenet(0.0), atol=TOL_EXACT)
    for t in th[1:]:
        np.testing.assert_allclose(gen.step(t), HELIX.frenet(t), atol=TOL_EXACT)
    assert (gen.n_holds, gen.n_flips, gen.n_jumps) == (0, 0, 0)


def test_coarse_sampling_counts_as_jumps_unless_threshold_raised() -> None:
    """A documented consequence of the per-step jump criterion."""
    th = np.linspace(0.0, 1.0, 41)  # ~0.2 rad of frame rotation per sample
    gen = FrenetSerretGenerator(HELIX, jump_angle_rad=0.5)
    gen.reset(0.0)
    for t in th[1:]:
        np.testing.assert_allclose(gen.step(t), HELIX.frenet(t), atol=TOL_EXACT)
    gen = FrenetSerretGenerator(HELIX)  # default 0.05 rad per step
    gen.reset(0.0)
    for t in th[1:]:
        gen.step(t)
    assert gen.n_jumps == th.size - 1


def test_s_curve_binormal_stays_continuous_through_inflection() -> None:
    th = np.linspace(0.0, 1.0, 10001)
    F = frenet_serret(S_CURVE, th)
    B = F[:, :, 2]
    n = S_CURVE.plane_normal
    np.testing.assert_allclose(np.abs(B @ n), 1.0, atol=1e-12)
    np.testing.assert_allclose(B, np.broadcast_to(B[0], B.shape), atol=1e-12)

    # the raw Eq. (4.6) binormal does flip there
    def raw_B(t: float) -> np.ndarray:
        d = S_CURVE.derivatives(t)
        return np.cross(d[1], d[2]) / np.linalg.norm(np.cross(d[1], d[2]))

    assert raw_B(0.4) @ raw_B(0.6) == pytest.approx(-1.0, abs=1e-12)
    gen = FrenetSerretGenerator(S_CURVE)
    gen.reset(0.0)
    for t in th[1:]:
        gen.step(t)
    assert gen.n_flips == 1 and gen.n_jumps == 0


def test_frame_is_held_on_straight_pieces() -> None:
    (a0, a1), (c0, c1), (b0, b1) = LAL.piece_bounds()
    th = np.linspace(0.0, 1.0, 6001)
    F = frenet_serret(LAL, th)
    first = (th >= a0) & (th <= a1)
    arc = (th > c0 + 1e-9) & (th < c1 - 1e-9)
    last = (th >= b0 + 1e-9) & (th <= b1)
    # straight start: held at the frame where the arc begins (look-ahead at reset)
    np.testing.assert_allclose(
        F[first], np.broadcast_to(LAL.frenet(c0 + 1e-12), F[first].shape), atol=1e-10
    )
    # on the arc: the exact Frenet frame
    for R, t in zip(F[arc], th[arc], strict=True):
        np.testing.assert_allclose(R, LAL.frenet(t), atol=TOL_EXACT)
    # straight end: the last arc frame is held
    np.testing.assert_allclose(
        F[last], np.broadcast_to(LAL.frenet(c1 - 1e-12), F[last].shape), atol=1e-9
    )
    gen = FrenetSerretGenerator(LAL)
    gen.reset(0.0)
    for t in th[1:]:
        gen.step(t)
    assert gen.n_holds > 0 and gen.n_jumps == 0 and gen.n_flips == 0


def _run_jump(beta: float, k_q: float, dt: float = 1e-3, **kw) -> tuple[np.ndarray, np.ndarray]:
    """Step across an osculating-plane jump of ``beta``; returns times after the jump and the
    angle between the output and the exact Frenet frame after the jump."""
    c = two_plane_arcs(beta)
    gen = FrenetSerretGenerator(c, k_q=k_q, dt=dt, **kw)
    th = np.linspace(0.0, 1.0, 20001)
    gen.reset(0.0)
    ts, angles = [], []
    prev = gen.frame
    for k, t in enumerate(th[1:], start=1):
        R = gen.step(t)
        if t > 0.5:
            if not ts:
                # the output does not jump: it moved by one step's smooth rotation (< 1e-3)
                # plus one integration step (k_q dt sin(beta/2))
                assert _angle(R, prev) < 1e-3 + k_q * dt * math.sin(beta / 2)
                k0 = k
            ts.append((k - k0) * dt)
            angles.append(_angle(R, c.frenet(t)))
        prev = R
    assert gen.n_jumps == 1
    return np.array(ts), np.array(angles)


@pytest.mark.parametrize("k_q", [2.0, 5.0, 20.0])
def test_jump_smoothed_with_expected_rate(k_q: float) -> None:
    beta = math.radians(60.0)
    ts, ang = _run_jump(beta, k_q)
    assert ang[0] == pytest.approx(beta, abs=k_q * 1e-3)  # one integration step done
    # exact law of the integration (4.9)-(4.11): tan(phi/4) = tan(phi0/4) exp(-k_q t / 2)
    m = (ang > 1e-8) & (ts < 8.0 / k_q)
    slope = np.polyfit(ts[m], np.log(np.tan(ang[m] / 4.0)), 1)[0]
    assert slope == pytest.approx(-0.5 * k_q, rel=RATE_RTOL)
    # monotone decay, and after the transient the output is the exact Frenet frame again
    assert np.all(np.diff(ang[m]) < 0.0)
    if k_q * ts[-1] > 60.0:  # transient over (angle < 2e-10 rad): output snapped to raw frame
        assert ang[-1] < 1e-9


def test_large_jump_is_smoothed_the_short_way() -> None:
    """170 deg jump (flip repair disabled by a threshold close to 2): quaternion sign handling
    must take the short way, so the exact law holds from 170 deg on."""
    beta = math.radians(170.0)
    ts, ang = _run_jump(beta, 5.0, flip_threshold=1.999)
    assert ang[0] == pytest.approx(beta, abs=5.0 * 1e-3)
    m = (ang > 1e-8) & (ts < 2.0)
    assert np.all(np.diff(ang[m]) < 0.0)
    pred = 4.0 * np.arctan(np.tan(beta / 4.0) * np.exp(-2.5 * ts[m]))
    np.testing.assert_allclose(ang[m], pred, rtol=0.02)


def _integrate_thesis(q_a: np.ndarray, q_b: np.ndarray, k_q: float, sign: float) -> float:
    """Integrate Eq. (4.7)-(4.11) from Q_a to a fixed Q_b with omega = sign * k_q * Delta eps;
    return the final angle between Q and Q_b."""
    q = q_a.copy()
    dt = 1e-3
    for _ in range(4000):  # 4 s
        dq = quat_multiply(q, quat_conjugate(q_b))  # Eq. (4.7)
        if dq[0] < 0.0:
            dq = -dq
        omega = sign * k_q * dq[1:]  # Eq. (4.9)
        qdot = 0.5 * quat_multiply(np.concatenate(([0.0], omega)), q)  # Eq. (4.10)
        q = q + dt * qdot  # Eq. (4.11)
        q /= np.linalg.norm(q)
    return quat_angle(quat_multiply(q, quat_conjugate(q_b)))


def test_printed_sign_of_eq_4_9_diverges_and_fixed_sign_converges(
    rng: np.random.Generator,
) -> None:
    for _ in range(5):
        q_a = quat_from_matrix(random_rotation(rng))
        q_b = quat_from_matrix(random_rotation(rng))
        phi0 = quat_angle(quat_multiply(q_a, quat_conjugate(q_b)))
        assert _integrate_thesis(q_a, q_b, 5.0, -1.0) < 1e-3 * phi0  # fixed: converges
        # as printed (omega = +k_q Delta eps): moves away, towards the 180 deg opposite
        assert _integrate_thesis(q_a, q_b, 5.0, +1.0) > max(phi0, 3.0)


def test_reset_clears_history() -> None:
    gen = FrenetSerretGenerator(CURVES["jump"])
    gen.reset(0.45)
    for t in np.linspace(0.45, 0.55, 50):
        gen.step(t)
    assert gen.smoothing and gen.smoothing_angle > 0.1
    R = gen.reset(0.55)
    assert not gen.smoothing and gen.n_jumps == 0
    np.testing.assert_allclose(R, CURVES["jump"].frenet(0.55), atol=TOL_EXACT)


@pytest.mark.parametrize(
    "call",
    [
        lambda: FrenetSerretParams(k_q=0.0),
        lambda: FrenetSerretParams(dt=-1e-3),
        lambda: FrenetSerretParams(min_curvature=0.0),
        lambda: FrenetSerretParams(flip_threshold=2.5),
        lambda: FrenetSerretParams(jump_angle_rad=0.0),
        lambda: FrenetSerretParams(lookahead_samples=1),
        lambda: FrenetSerretGenerator(object()),
        lambda: FrenetSerretGenerator(HELIX).step(0.5),  # before reset
        lambda: FrenetSerretGenerator(HELIX).reset(1.2),
        lambda: frenet_serret(HELIX, [0.3, 0.1]),
        lambda: frenet_serret(HELIX, []),
    ],
)
def test_invalid_input_raises(call) -> None:
    with pytest.raises(InvalidInputError):
        call()


def test_params_are_frozen() -> None:
    p = FrenetSerretParams()
    with pytest.raises(AttributeError):
        p.k_q = 1.0  # type: ignore[misc]
