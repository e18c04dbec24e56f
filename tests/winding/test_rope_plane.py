"""The rope-plane spool orientation (ropewind.winding.rope_plane): B_d normal to the leaving rope,
its derivative against finite differences, and the prior against the thesis' law (§4.5.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.winding.rope import SimpleRod
from ropewind.winding.rope_plane import DEFAULT_MAX_RATE_RAD_S, FOLD_DEG, RopePlane
from ropewind.winding.spool import modify_spool_vector

ORTHO_TOL = 1e-12  # B_d . u and |B_d| - 1: exact up to rounding


def _upright(base=(0.45, 0.30, -0.31)):
    return SimpleRod("A", base=base, axis=(0, 0, 1), length_m=0.3, radius_m=0.015)


def _circle(t, centre, radius, omega, z):
    """Spool centre and velocity on a horizontal circle about a vertical axis."""
    a = math.pi + omega * t  # starts on the anchor side: the rope touches the rod later
    p = np.array([centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), z])
    v = np.array([-radius * omega * math.sin(a), radius * omega * math.cos(a), 0.0])
    return p, v


def _derivs(p, centre=None, radius=0.08):
    """Curve derivatives (4, 3) at p of a horizontal circle (curvature 1/radius) about a
    vertical axis through centre (None: a circle whose centre is 0.08 m off in -x)."""
    c = np.array([p[0] - radius, p[1], p[2]]) if centre is None else np.array([*centre, p[2]])
    r = p - c
    d1 = np.array([-r[1], r[0], 0.0])
    return np.array([p, d1, -r, -d1])


def _run_circle(rp, dt, n, anchor_z_offset_ok=True, z=-0.16):
    """Step the rope plane with the spool circling rod A; returns t, B_d, dB_d, u."""
    rod_xy = (0.45, 0.30)
    Bd, dBd, U, T = [], [], [], []
    for k in range(n):
        t = k * dt
        p, v = _circle(t, rod_xy, 0.08, 0.9, z)
        b = Bd[-1] if Bd else np.array([0.0, 0.0, -1.0])
        rp.step(t, np.array([0.0, 0.0, -1.0]), _derivs(p, rod_xy), p, v, b)
        Bd.append(rp.spool_axis_desired.copy())
        dBd.append(rp.spool_axis_desired_rate.copy())
        U.append(rp.leaving_direction.copy())
        T.append(t)
    return np.array(T), np.array(Bd), np.array(dBd), np.array(U)


def test_spool_axis_is_normal_to_the_leaving_rope_and_unit() -> None:
    # anchor below the winding height: the rope leaves the spool downwards, so the thesis'
    # B_d = -z would put it out of the spool plane; the rope plane tilts B_d
    rp = RopePlane([0.30, 0.30, -0.25], [_upright()], inclination_deg=10.0, dt=1e-3)
    _, Bd, _, U = _run_circle(rp, 1e-3, 9000)
    assert rp.tracker.wrap_deg[0] > 300.0  # the rope is wound around the rod meanwhile
    np.testing.assert_allclose(np.einsum("ij,ij->i", Bd, U), 0.0, atol=ORTHO_TOL)
    np.testing.assert_allclose(np.linalg.norm(Bd, axis=1), 1.0, atol=ORTHO_TOL)
    assert np.max(np.abs(Bd[:, 2] + 1.0)) > 0.01  # it really moved off -z


def test_rate_equals_finite_differences_of_the_axis() -> None:
    """Ḃ_d (analytic, module docstring) against the central difference of B_d. The prior is
    constant here (upright rod, frame B = -z), so only the derived rope-plane part acts, and
    the two agree to O(dt²), across the first contact with the rod too."""
    dt = 1e-4
    rp = RopePlane([0.30, 0.30, -0.25], [_upright()], inclination_deg=10.0, dt=dt)
    t, Bd, dBd, _ = _run_circle(rp, dt, 40000)
    fd = (Bd[2:] - Bd[:-2]) / (2.0 * dt)
    scale = np.max(np.linalg.norm(dBd, axis=1))
    assert scale > 0.2  # B_d really turns [1/s]
    err = np.linalg.norm(dBd[1:-1] - fd, axis=1)
    # leave out the two samples around each contact event (the rate has a kink there)
    t_contact = rp.tracker.first_contact_s[0]
    assert 0.0 < t_contact < t[-1], "the rope should touch the rod during the run"
    kinks = [int(round(t_contact / dt))]
    mask = np.ones(err.size, bool)
    for k in kinks:
        mask[max(k - 3, 0) : k + 2] = False
    assert np.max(err[mask]) < 1e-4 * scale
    # no jump at the contact: B_d turns by at most one step's worth there
    steps = np.linalg.norm(np.diff(Bd, axis=0), axis=1)
    for k in kinks:
        assert np.max(steps[max(k - 3, 0) : k + 3]) < 2.0 * scale * dt


def test_rate_with_a_moving_prior_is_first_order() -> None:
    """A prior that turns (PT-like frame B rotating): Ḃ_t is a backward difference, so Ḃ_d
    is off the central difference by O(dt) only."""
    dt = 1e-4
    rp = RopePlane([0.30, 0.30, -0.25], [_upright()], inclination_deg=10.0, dt=dt)
    Bd, dBd = [], []
    for k in range(20000):
        t = k * dt
        p, v = _circle(t, (0.45, 0.30), 0.08, 0.9, -0.16)
        a = 0.6 * math.sin(0.7 * t)  # the frame's B swings in the radial-z plane
        r = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
        B = math.sin(a) * r - math.cos(a) * np.array([0.0, 0.0, 1.0])
        rp.step(t, B, _derivs(p, (0.45, 0.30)), p, v, Bd[-1] if Bd else B)
        Bd.append(rp.spool_axis_desired.copy())
        dBd.append(rp.spool_axis_desired_rate.copy())
    Bd, dBd = np.array(Bd), np.array(dBd)
    fd = (Bd[2:] - Bd[:-2]) / (2.0 * dt)
    err = np.linalg.norm(dBd[1:-1] - fd, axis=1)[10:]
    for k in range(20000, 40000):  # on past the first contact
        t = k * dt
        p, v = _circle(t, (0.45, 0.30), 0.08, 0.9, -0.16)
        a = 0.6 * math.sin(0.7 * t)
        r = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
        B = math.sin(a) * r - math.cos(a) * np.array([0.0, 0.0, 1.0])
        rp.step(t, B, _derivs(p, (0.45, 0.30)), p, v, Bd[-1])
        Bd = np.vstack([Bd, rp.spool_axis_desired])
        dBd = np.vstack([dBd, rp.spool_axis_desired_rate])
    tc = rp.tracker.first_contact_s[0]
    assert np.isfinite(tc)
    fd = (Bd[2:] - Bd[:-2]) / (2.0 * dt)
    err = np.linalg.norm(dBd[1:-1] - fd, axis=1)[10:]
    k = int(round(tc / dt))  # the kink of the rate at contact
    err[max(k - 13, 0) : k - 8] = 0.0
    assert np.max(err) < 5e-3  # O(dt |B̈_t|) with |B̈_t| ~ 1 [1/s²]


@pytest.mark.parametrize("seed", range(5))
def test_prior_of_an_upright_rod_is_the_thesis_law(seed: int) -> None:
    """For a vertical rod and B in the r-z plane within FOLD_DEG of the axis the restated
    §4.5.3 is the thesis' own step (ropewind.winding.spool.modify_spool_vector, an independent
    implementation); a B farther from the axis, at tilt β, is folded back to the tilt
    FOLD + s (β − FOLD), s = −FOLD/(90° − FOLD) (blended over FOLD ± 5°) and then takes the
    thesis' step."""
    rng = np.random.default_rng(seed)
    rod = _upright()
    rp = RopePlane([0.1, 0.5, -0.2], [rod], inclination_deg=12.0, dt=1e-3)
    z = np.array([0.0, 0.0, 1.0])
    folded = 0
    for _ in range(50):
        p = np.array([rng.uniform(0.3, 0.6), rng.uniform(0.1, 0.5), rng.uniform(-0.3, 0.0)])
        r = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
        a = rng.uniform(-math.pi, math.pi)
        B = math.cos(a) * r + math.sin(a) * z
        rp.step(0.0, B, _derivs(p), p, np.zeros(3), B)
        beta = math.degrees(math.atan2(abs(math.cos(a)), abs(math.sin(a))))  # tilt from z
        slope = -FOLD_DEG / (90.0 - FOLD_DEG)
        if beta <= FOLD_DEG - 5.0:
            expected = modify_spool_vector(B, p, math.radians(12.0))
        elif beta < FOLD_DEG + 5.0:
            continue  # the blend: continuity is the next test's
        else:
            folded += 1
            f = math.radians(FOLD_DEG + slope * (beta - FOLD_DEG))
            B_fold = math.sin(f) * r - math.cos(f) * z
            expected = modify_spool_vector(B_fold, p, math.radians(12.0))
        np.testing.assert_allclose(rp.prior, expected, atol=1e-12)
    assert 0 < folded < 50  # both branches probed


def test_prior_is_continuous_in_the_frame_vector_and_axial_for_an_in_plane_one() -> None:
    """The fold is continuous (the identity at FOLD_DEG), and a frame vector in the loop plane (PT
    after a loop about another axis) gives the spool antiparallel to the rod, whichever way it
    points in the plane: no swing with the loop angle."""
    rod = _upright()
    rp = RopePlane([0.1, 0.5, -0.2], [rod], inclination_deg=0.0, dt=1e-3)
    p = np.array([0.5, 0.3, -0.15])
    r = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
    k = np.cross([0.0, 0.0, 1.0], r)
    priors = []
    fold = 90.0 - FOLD_DEG  # B's elevation above the loop plane at the fold
    for a in np.radians(np.linspace(fold - 5.0, fold + 5.0, 2001)):
        B = math.cos(a) * r - math.sin(a) * np.array([0.0, 0.0, 1.0])
        rp.step(0.0, B, _derivs(p), p, np.zeros(3), B)
        priors.append(rp.prior.copy())
    steps = np.linalg.norm(np.diff(np.array(priors), axis=0), axis=1)
    # no jump at the fold: the prior never turns faster than B (|f'| <= 1 with the inclination
    # clamp inactive), step 10°/2000
    assert steps.max() <= math.radians(10.0 / 2000) * (1.0 + 1e-6)
    for phi in np.radians(np.arange(0.0, 360.0, 15.0)):
        B = math.cos(phi) * r + math.sin(phi) * k
        rp.step(0.0, B, _derivs(p), p, np.zeros(3), B)
        np.testing.assert_allclose(rp.prior, [0.0, 0.0, -1.0], atol=1e-12)


def test_prior_of_a_rod_pointing_at_the_robot_and_of_a_tilted_rod() -> None:
    # horizontal rod, free end towards the robot: the spool faces away from the robot, alpha
    # below the horizontal (the thesis' B_d for its rod B)
    rod_b = SimpleRod("B", base=(0.8, 0.0, -0.1), axis=(-1, 0, 0), length_m=0.22, radius_m=0.015)
    rp = RopePlane([0.5, 0.3, -0.1], [rod_b], inclination_deg=10.0, dt=1e-3)
    p = np.array([0.65, 0.0, -0.02])
    for B in ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]):
        rp.step(0.0, np.array(B), _derivs(p), p, np.zeros(3), np.array(B))
        expected = np.array([math.cos(math.radians(10)), 0.0, -math.sin(math.radians(10))])
        np.testing.assert_allclose(rp.prior, expected, atol=1e-12)
    # a rod tilted 30 deg away from the robot, frame B along its axis (a loop normal to it):
    # the spool antiparallel to the rod, whichever sign the frame had
    a = np.array([math.sin(math.radians(30)), 0.0, math.cos(math.radians(30))])
    rod_t = SimpleRod("T", base=(0.5, -0.2, -0.31), axis=a, length_m=0.3, radius_m=0.015)
    rp = RopePlane([0.4, 0.1, -0.2], [rod_t], inclination_deg=10.0, dt=1e-3)
    p = np.array([0.5, -0.2, -0.31]) + 0.15 * a + np.array([0.0, 0.08, 0.0])
    for s in (1.0, -1.0):
        rp.step(0.0, s * a, _derivs(p), p, np.zeros(3), s * a)
        np.testing.assert_allclose(rp.prior, -a, atol=1e-12)


def test_prior_is_continuous_between_rods() -> None:
    """Along a straight line from an upright rod to a horizontal one, with a frame B that
    sweeps through the degenerate direction kappa_i, the prior never jumps."""
    rods = [
        _upright(),
        SimpleRod("B", base=(0.8, 0.0, -0.1), axis=(-1, 0, 0), length_m=0.22, radius_m=0.015),
    ]
    rp = RopePlane([0.5, 0.5, -0.16], rods, inclination_deg=10.0, dt=1e-3)
    prev = None
    for s in np.linspace(0.0, 1.0, 4001):
        p = (1 - s) * np.array([0.53, 0.30, -0.16]) + s * np.array([0.66, 0.0, -0.02])
        a = 4.0 * math.pi * s
        B = np.array([math.cos(a), math.sin(a), 0.3])
        B /= np.linalg.norm(B)
        rp.step(0.0, B, _derivs(p), p, np.zeros(3), B)
        if prev is not None:
            assert np.linalg.norm(rp.prior - prev) < 0.02  # ~1.1 deg per 0.04 mm of path
        prev = rp.prior.copy()


def test_invalid_arguments_are_clear_errors() -> None:
    with pytest.raises(InvalidInputError, match="inclination_deg"):
        RopePlane([0, 0, 0], [_upright()], inclination_deg=95.0, dt=1e-3)
    with pytest.raises(InvalidInputError, match="dt"):
        RopePlane([0, 0, 0], [_upright()], inclination_deg=10.0, dt=0.0)
    with pytest.raises(InvalidInputError, match="blend_length_m"):
        RopePlane([0, 0, 0], [_upright()], inclination_deg=10.0, dt=1e-3, blend_length_m=-1)
    with pytest.raises(InvalidInputError, match="straight_curvature_1_m"):
        RopePlane([0, 0, 0], [_upright()], inclination_deg=10.0, dt=1e-3, straight_curvature_1_m=0)


def test_on_a_straight_path_the_prior_is_antiparallel_to_the_rod() -> None:
    """No curvature, no osculating plane: whatever the frame's B, the prior is -a (here with
    the inclination, which -z meets)."""
    rp = RopePlane([0.3, 0.3, -0.16], [_upright()], inclination_deg=10.0, dt=1e-3)
    p = np.array([0.55, 0.30, -0.16])
    line = np.array([p, [0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for B in ([1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [0.0, 0.0, 1.0]):
        rp.step(0.0, np.array(B), line, p, np.zeros(3), np.array(B))
        np.testing.assert_allclose(rp.prior, [0.0, 0.0, -1.0], atol=1e-12)


def test_no_jump_when_a_wrap_is_released() -> None:
    """The spool winds onto the rod, then goes back the way it came until the rope unwinds
    and the wrap is released: B_d turns no faster at the release than elsewhere."""
    dt = 1e-4
    rp = RopePlane([0.30, 0.30, -0.25], [_upright()], inclination_deg=10.0, dt=dt)
    omega, n_fwd = 0.9, 50000  # 4.5 rad: touches the rod, wraps about 100 deg
    Bd, nw = [], []
    for k in list(range(n_fwd)) + list(range(n_fwd, -1, -1)):
        t = k * dt
        p, v = _circle(t, (0.45, 0.30), 0.08, omega, -0.16)
        if len(nw) >= n_fwd:
            v = -v  # travelling back
        b = Bd[-1] if Bd else np.array([0.0, 0.0, -1.0])
        rp.step(t, np.array([0.0, 0.0, -1.0]), _derivs(p, (0.45, 0.30)), p, v, b)
        Bd.append(rp.spool_axis_desired.copy())
        nw.append(rp.tracker.n_wraps)
    nw = np.array(nw)
    assert nw.max() == 1 and nw[-1] == 0  # wound, then released
    k_rel = int(np.flatnonzero(np.diff(nw) < 0)[0])  # the step of the release
    Bd = np.array(Bd)
    steps = 2.0 * np.arcsin(0.5 * np.linalg.norm(np.diff(Bd, axis=0), axis=1))  # angles [rad]
    bound = DEFAULT_MAX_RATE_RAD_S * dt
    assert np.max(steps) <= bound * (1 + 1e-6)  # B_d is Lipschitz: no step anywhere
    # the rope snaps straight at the release, and B_d follows it at the bound for a few steps
    assert np.max(steps[k_rel - 2 : k_rel + 3]) == pytest.approx(bound, rel=1e-6)
    # ... and is back in the rope's plane soon after (here within 50 ms)
    U = rp.leaving_direction
    assert abs(float(Bd[-1] @ U)) < 1e-9


def test_prior_under_a_hanging_rod_is_finite_and_below_the_horizontal() -> None:
    """A rod whose free end points down: -a is +z, which the inclination clamp (4.17, B at
    least alpha below the horizontal) leaves without a horizontal part; the prior is then the
    robot's radial line alpha below the horizontal (it once divided by zero)."""
    rod = SimpleRod("H", base=(0.5, 0.0, 0.25), axis=(0, 0, -1), length_m=0.35, radius_m=0.015)
    rp = RopePlane([0.4, 0.2, 0.05], [rod], inclination_deg=10.0, dt=1e-3)
    p = np.array([0.58, 0.0, 0.05])
    for B in ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]):
        rp.step(0.0, np.array(B), _derivs(p), p, np.zeros(3), np.array(B))
        t = math.tan(math.radians(10.0))
        expected = np.array([1.0, 0.0, -t]) / math.hypot(1.0, t)
        np.testing.assert_allclose(rp.prior, expected, atol=1e-12)
