"""Spool vector modification (§4.5.3), R_d (4.19), axis error (4.20) and its sign."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frames.frame_test_curves import Helix, line_arc_line
from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.rotations import quat_conjugate, quat_from_matrix, quat_multiply
from ropewind.winding import (
    SpoolOrientation,
    desired_rotation,
    modify_spool_vector,
    radial_vector,
    spool_axis_error,
    spool_orientation_samples,
    spool_vector,
)

TOL = 1e-12
TOL_ANGLE = 1e-12  # [rad]
Z = np.array([0.0, 0.0, 1.0])

unit_vectors = st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).filter(
    lambda v: np.linalg.norm(v) > 1e-3
)
points = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.5, 0.5)).filter(
    lambda p: math.hypot(p[0], p[1]) > 1e-3
)
alphas = st.floats(0.0, math.radians(80.0))


def _basis(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = radial_vector(p)
    return r, np.cross(Z, r)  # Eq. (4.15)


@settings(max_examples=300, deadline=None)
@given(B=unit_vectors, p=points, alpha=alphas)
def test_modified_vector_is_in_allowed_range(B, p, alpha) -> None:
    B, p = np.array(B), np.array(p)
    Bd = modify_spool_vector(B, p, alpha)
    r, kappa = _basis(p)
    assert abs(np.linalg.norm(Bd) - 1.0) < TOL
    assert abs(Bd @ kappa) < TOL  # in the r-z plane (4.16)
    assert Bd @ r >= 0.0  # reflected to the robot-averted side (4.18)
    assert Bd[2] <= 0.0  # between -z and r
    angle = math.atan2(-Bd[2], Bd @ r)
    assert angle >= alpha - TOL_ANGLE  # corrected Eq. (4.17)
    # B_d = normalise(|b_r| r - max(|b_z|, tan(alpha) |b_r|) z): closed form of the four steps
    b = B / np.linalg.norm(B)
    br, bz = abs(b @ r), abs(b[2])
    if math.hypot(br, bz) > 1e-6:
        ref = br * r - max(bz, math.tan(alpha) * br) * Z
        np.testing.assert_allclose(Bd, ref / np.linalg.norm(ref), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(B=unit_vectors, p=points, alpha=alphas)
def test_modification_is_idempotent(B, p, alpha) -> None:
    Bd = modify_spool_vector(B, p, alpha)
    np.testing.assert_allclose(modify_spool_vector(Bd, p, alpha), Bd, atol=1e-12)


def test_special_cases() -> None:
    p = np.array([0.6, 0.0, -0.1])
    r = np.array([1.0, 0, 0])
    a = math.radians(10.0)
    limit = math.cos(a) * r - math.sin(a) * Z
    np.testing.assert_allclose(modify_spool_vector(r, p, a), limit, atol=TOL)  # inclination
    np.testing.assert_allclose(modify_spool_vector(-r, p, a), limit, atol=TOL)  # reflection
    np.testing.assert_allclose(modify_spool_vector(-Z, p, a), -Z, atol=TOL)
    np.testing.assert_allclose(modify_spool_vector(Z, p, a), -Z, atol=TOL)  # z reversed
    # B parallel to kappa: projection vanishes -> documented fallback -z
    np.testing.assert_allclose(modify_spool_vector([0, 1.0, 0], p, a), -Z, atol=TOL)
    np.testing.assert_allclose(modify_spool_vector([0, -2.0, 0], p, a), -Z, atol=TOL)
    # tangential part removed: kappa = (0, 1, 0) at this p
    B = np.array([1.0, 5.0, -1.0])
    np.testing.assert_allclose(modify_spool_vector(B, p, 0.0), [1 / 2**0.5, 0, -1 / 2**0.5])


def test_printed_eq_4_17_misses_the_minimum_angle() -> None:
    """Why Eq. (4.17a) was corrected: clipping B_z at -arctan(alpha) (or -sin(alpha)) and then
    normalising (4.17b) leaves B closer to r than alpha; the corrected bound reaches alpha."""
    alpha = math.radians(10.0)
    B = np.array([1.0, 0.0, 0.0])  # along r, after the projection
    for bound in (-math.atan(alpha), -math.sin(alpha)):
        Bp = np.array([B[0], 0.0, min(B[2], bound)])
        Bp /= np.linalg.norm(Bp)
        assert math.atan2(-Bp[2], Bp[0]) < alpha - 1e-3
    Bd = modify_spool_vector(B, [0.6, 0.0, 0.0], alpha)
    assert math.atan2(-Bd[2], Bd[0]) == pytest.approx(alpha, abs=TOL_ANGLE)


@settings(max_examples=100, deadline=None)
@given(B=unit_vectors, p=points, alpha=alphas)
def test_desired_rotation_is_a_rotation(B, p, alpha) -> None:
    p = np.array(p)
    Bd = modify_spool_vector(B, p, alpha)
    R = desired_rotation(Bd, p)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=TOL)
    assert abs(np.linalg.det(R) - 1.0) < TOL
    np.testing.assert_allclose(R[:, 2], Bd, atol=TOL)
    np.testing.assert_allclose(R[:, 0], _basis(p)[1], atol=TOL)  # kappa, Eq. (4.19)


@settings(max_examples=200, deadline=None)
@given(B=unit_vectors, Bd=unit_vectors)
def test_axis_error_properties(B, Bd) -> None:
    B = np.array(B) / np.linalg.norm(B)
    Bd = np.array(Bd) / np.linalg.norm(Bd)
    e = spool_axis_error(B, Bd)
    phi = math.atan2(float(np.linalg.norm(np.cross(B, Bd))), float(B @ Bd))
    assert abs(e @ B) < 1e-12  # rotation about the spool axis stays free
    assert np.linalg.norm(e) == pytest.approx(math.sin(phi / 2), abs=1e-9)
    if np.linalg.norm(np.cross(B, Bd)) > 1e-6:
        # direction: along B_d x B (the vector part of the inverse of Eq. 4.20)
        u = np.cross(Bd, B)
        assert e @ u > 0.0
        assert np.linalg.norm(np.cross(e, u)) < 1e-9


def test_axis_error_antiparallel_and_aligned(rng: np.random.Generator) -> None:
    for _ in range(20):
        B = rng.normal(size=3)
        B /= np.linalg.norm(B)
        e = spool_axis_error(B, -B)
        assert np.linalg.norm(e) == pytest.approx(1.0, abs=1e-15 * 10)
        assert abs(e @ B) < 1e-15 * 10
        np.testing.assert_allclose(spool_axis_error(B, B), 0.0, atol=1e-16)
        np.testing.assert_allclose(spool_axis_error(B, 3.0 * B), 0.0, atol=1e-16)
        # nearly antiparallel: finite, magnitude ~ 1, continuous with the exact formula
        Bn = -B + 1e-9 * np.cross(B, [0.0, 0.0, 1.0])
        assert np.linalg.norm(spool_axis_error(B, Bn)) == pytest.approx(1.0, abs=1e-9)


def test_axis_error_equals_vector_part_of_eq_3_61(rng: np.random.Generator) -> None:
    """With R_d the minimal rotation of R that takes B onto B_d, e_r is the vector part of
    Delta Q = Q(q) (x) Q_d^{-1} of Eq. (3.61)/(3.63): the sign the control law (3.59) expects."""
    from ropewind.rotations import quat_from_axis_angle, quat_to_matrix

    for _ in range(20):
        R = random_rotation(rng)
        B = R[:, 2]
        Bd = random_rotation(rng)[:, 2]
        axis = np.cross(B, Bd)
        phi = math.acos(float(np.clip(B @ Bd, -1, 1)))
        Rd = quat_to_matrix(quat_from_axis_angle(axis, phi)) @ R
        np.testing.assert_allclose(Rd[:, 2], Bd, atol=1e-12)
        dq = quat_multiply(quat_from_matrix(R), quat_conjugate(quat_from_matrix(Rd)))
        dq = dq if dq[0] >= 0 else -dq
        np.testing.assert_allclose(spool_axis_error(B, Bd), dq[1:], atol=1e-12)


def _simulate(B0, Bd, law, t_end=4.0, dt=1e-3, a0=50.0, a1=10.0, sign=1.0):
    """Integrate the rotation of the spool axis under the control law (3.59):
    'p': omega = -a0 e_r (P-action as angular velocity); 'pd': omegadot = -a0 e_r - a1 omega
    (angular acceleration = v_r; |e_r| ~ phi/2, so for small angles s^2 + a1 s + a0/2: a double
    pole at -5 1/s). ``sign = -1`` uses the thesis' printed Eq. (4.20)."""
    R = np.column_stack((np.cross(np.cross(B0, [0.3, 0.1, 0.2]), B0), np.zeros(3), B0))
    R[:, 0] /= np.linalg.norm(R[:, 0])
    R[:, 1] = np.cross(R[:, 2], R[:, 0])
    w = np.zeros(3)
    for _ in range(int(t_end / dt)):
        e = sign * spool_axis_error(R[:, 2], Bd)
        if law == "p":
            w = -a0 * e  # Eq. (3.59), P-action
        else:
            w = w + dt * (-a0 * e - a1 * w)  # Eq. (3.59), v_r = angular acceleration
        W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        R = R + dt * W @ R  # dR/dt = [omega]x R (dB/dt = omega x B)
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R[:, 2]


@pytest.mark.parametrize("law", ["p", "pd"])
def test_control_law_turns_axis_towards_desired(law: str, rng: np.random.Generator) -> None:
    for _ in range(3):
        B0 = rng.normal(size=3)
        B0 /= np.linalg.norm(B0)
        Bd = rng.normal(size=3)
        Bd /= np.linalg.norm(Bd)
        assert np.linalg.norm(_simulate(B0, Bd, law) - Bd) < 1e-4
    # antiparallel start: the fallback axis gets it moving
    assert np.linalg.norm(_simulate(-Z, Z, law) - Z) < 1e-4


@pytest.mark.parametrize("law", ["p", "pd"])
def test_printed_eq_4_20_sign_diverges(law: str) -> None:
    """The thesis' vector part (B x B_d)/sqrt(2(1+c)) used as e_r in (3.59) turns B away."""
    Bd = np.array([0.0, 0.0, -1.0])
    B0 = np.array([math.sin(0.1), 0.0, -math.cos(0.1)])  # 0.1 rad from B_d
    B = _simulate(B0, Bd, law, sign=-1.0)
    assert math.acos(float(np.clip(B @ Bd, -1, 1))) > 2.0


def test_spool_vector_is_third_column() -> None:
    c = Helix()
    R = FrenetSerretGenerator(c).reset(0.3)
    np.testing.assert_array_equal(spool_vector(R), R[:, 2])  # binormal, Eq. (4.2c)
    R = ParallelTransportFrame(c, n_samples=11).frame(0.3)
    np.testing.assert_array_equal(spool_vector(R), R[:, 2])  # e_pitch, Eq. (4.12c)


@pytest.mark.parametrize(
    "call",
    [
        lambda: modify_spool_vector([1.0, 0, 0], [0.0, 0.0, 0.5], 0.1),  # p on the z axis
        lambda: modify_spool_vector([0.0, 0, 0], [0.5, 0.0, 0.0], 0.1),
        lambda: modify_spool_vector([1.0, 0, 0], [0.5, 0.0, 0.0], math.pi / 2),
        lambda: modify_spool_vector([1.0, 0, 0], [0.5, 0.0, 0.0], -0.1),
        lambda: modify_spool_vector([1.0, 0], [0.5, 0.0, 0.0], 0.1),
        lambda: modify_spool_vector([np.nan, 0, 0], [0.5, 0.0, 0.0], 0.1),
        lambda: desired_rotation([0.0, 1.0, 0.0], [0.5, 0.0, 0.0]),  # not orthogonal to kappa
        lambda: desired_rotation([2.0, 0.0, 0.0], [0.5, 0.0, 0.0]),  # not unit
        lambda: spool_axis_error([0.0, 0, 0], [1.0, 0, 0]),
        lambda: radial_vector([0.0, 0.0, 1.0]),
    ],
)
def test_invalid_input_raises(call) -> None:
    with pytest.raises(InvalidInputError):
        call()


# ---------------------------------------------------------------------------------------------
# stateful SpoolOrientation
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("frame", ["fs", "pt"])
@pytest.mark.parametrize("curve", [Helix(), line_arc_line()], ids=["helix", "line_arc_line"])
def test_spool_orientation_steps(frame: str, curve) -> None:
    so = SpoolOrientation(curve, frame=frame, inclination_deg=10.0, n_samples=501)
    th = np.linspace(0.0, 1.0, 3001)
    Bd0 = so.reset(0.0)
    samples = so.run(th)
    np.testing.assert_array_equal(samples.spool_axis_desired[0], Bd0)
    ref_frames = (
        FrenetSerretGenerator(curve) if frame == "fs" else ParallelTransportFrame(curve, 501)
    )
    if frame == "fs":
        ref = [ref_frames.reset(th[0])] + [ref_frames.step(t) for t in th[1:]]
    else:
        ref = list(ref_frames.frames(th))
    for k, t in enumerate(th):
        p = curve(t)
        np.testing.assert_allclose(samples.position[k], p, atol=1e-15)
        np.testing.assert_allclose(samples.spool_axis[k], ref[k][:, 2], atol=1e-15)
        np.testing.assert_allclose(
            samples.spool_axis_desired[k],
            modify_spool_vector(ref[k][:, 2], p, math.radians(10.0)),
            atol=1e-15,
        )
    # stepping gives the same as the batch; properties read back the last step
    so.reset(th[0])
    for k, t in enumerate(th[1:], start=1):
        np.testing.assert_array_equal(so.step(t), samples.spool_axis_desired[k])
    np.testing.assert_array_equal(so.spool_axis_raw, samples.spool_axis[-1])
    R_d = so.desired_rotation()
    np.testing.assert_allclose(R_d[:, 2], samples.spool_axis_desired[-1])
    assert not samples.spool_axis_desired.flags.writeable


def test_pt_spool_orientation_is_a_function_of_theta() -> None:
    so = SpoolOrientation(Helix(), frame="pt", n_samples=501)
    so.reset(0.0)
    a = so.step(0.7)
    so.reset(0.5)
    np.testing.assert_array_equal(so.step(0.7), a)


def test_batch_function_and_errors() -> None:
    c = Helix()
    s = spool_orientation_samples(c, np.linspace(0, 1, 11), frame="pt", n_samples=101)
    assert s.spool_axis_desired.shape == (11, 3)
    with pytest.raises(InvalidInputError):
        SpoolOrientation(c, frame="xyz")
    with pytest.raises(InvalidInputError):
        SpoolOrientation(c, inclination_deg=95.0)
    with pytest.raises(InvalidInputError):
        SpoolOrientation(c).step(0.5)  # before reset
    # a path through the base z axis: r undefined at that point
    so = SpoolOrientation(Helix(offset=(0.08, 0.0, 0.0)), frame="fs")
    with pytest.raises(InvalidInputError):
        so.reset(0.4)  # phi = pi: sigma = (0, ~1e-17, .)


# ---------------------------------------------------------------------------------------------
# hot path (step_at, axis_error_at) and the B_d rate bound, on the shipped three-rod path
# ---------------------------------------------------------------------------------------------
def _step_angles(B: np.ndarray) -> np.ndarray:
    c = np.einsum("ij,ij->i", B[1:], B[:-1])
    s = np.linalg.norm(np.cross(B[1:], B[:-1]), axis=1)
    return np.arctan2(s, c)


@pytest.mark.parametrize("frame", ["fs", "pt"])
def test_step_at_equals_step_along_the_shipped_path(shipped_path, frame: str) -> None:
    S = shipped_path
    dth = 0.07e-3 / S.length
    th = np.concatenate((np.arange(0.33, 0.37, dth), np.arange(0.6, 0.7, 20 * dth)))
    a = SpoolOrientation(S, frame=frame)
    b = SpoolOrientation(S, frame=frame)
    np.testing.assert_array_equal(a.reset(th[0]), b.reset(th[0]))
    B = np.array([0.1, 0.2, -0.97])
    out = b.step_at(th[1], S.derivatives(th[1]))
    a.step(th[1])
    for t in th[2:]:
        Bd_a = a.step(t)
        Bd_b = b.step_at(t, S.derivatives(t))
        assert Bd_b is out  # the owned buffer
        np.testing.assert_allclose(Bd_b, Bd_a, atol=1e-12, rtol=0)
        np.testing.assert_allclose(b.axis_error_at(B), spool_axis_error(B, Bd_a), atol=1e-12)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.spool_axis_raw, b.spool_axis_raw)


def test_fs_spool_vector_rate_is_bounded_on_the_shipped_path(shipped_path) -> None:
    S = shipped_path
    dt = 1e-3
    th = np.append(np.arange(0.0, 1.0, 0.07 * dt / S.length), 1.0)  # nominal speed
    so = SpoolOrientation(S, frame="fs", dt=dt, max_rate_rad_s=1.0)
    s = so.run(th)
    assert _step_angles(s.spool_axis_desired).max() <= 1.0 * dt * (1.0 + 1e-3)
    assert so.n_limited > 0
    # B_d stays a valid winding orientation (Eq. 4.19 needs B_d orthogonal to kappa)
    for k in range(0, th.size, 997):
        so.reset(th[k])
        R = desired_rotation(s.spool_axis_desired[k], s.position[k])
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    Bd = s.spool_axis_desired
    assert np.all(Bd[:, 2] <= -math.sin(math.radians(10.0)) + 1e-12)
    # the thesis frame (no bound) turns far faster there
    s0 = SpoolOrientation(S, frame="fs", dt=dt, max_rate_rad_s=None).run(th)
    assert _step_angles(s0.spool_axis_desired).max() > 10.0 * dt


@pytest.mark.parametrize("frame", ["fs", "pt"])
def test_compiled_controller_sequence_equals_public_api_on_the_whole_path(
    shipped_path, frame: str
) -> None:
    """The controller's hot path (Projector.step -> step_at with the projection's derivative
    buffer -> axis_error_at with a strided B) against the public batch API over the same theta*
    (FS: the same history) and against the kernels' source run by the interpreter."""
    from ropewind.path import Projector
    from ropewind.winding.spool_kernels import (
        SP_SIZE,
        spool_axis_error_kernel,
        spool_step_kernel,
    )

    S = shipped_path
    dth = 0.07e-3 / S.length
    P = Projector(S)
    offset = np.array([0.0, 0.003, -0.002])
    st = P.step(S(0.0) + offset, None)
    hot = SpoolOrientation(S, frame=frame)
    hot.reset(st.theta_star)
    twin = SpoolOrientation(S, frame=frame)  # stepped by the interpreted kernel source
    twin.reset(st.theta_star)
    sp = twin._sp
    assert sp.shape == (SP_SIZE,)
    Rtcp = np.array([[1.0, 0.0, 0.1], [0.0, 1.0, 0.2], [0.0, 0.0, -0.97]])
    B = Rtcp[:, 2]  # strided view, like R_base_tcp[:, 2]
    thetas, Bd_hot, er_hot = [st.theta_star], [hot.spool_axis_desired], []
    for t in np.arange(0.0, 1.0, dth).tolist():
        st = P.step(S(t) + offset, st.theta_star)
        th = st.theta_star
        Bd = hot.step_at(th, st.derivs)
        er = hot.axis_error_at(B)
        fs_state, pt_tab, _, rp, arena = twin.kernel_state
        p = st.derivs[0]
        assert spool_step_kernel.py_func(
            fs_state, pt_tab, sp, rp, arena, th, st.derivs, 0.0, p, p, B
        )
        spool_axis_error_kernel.py_func(B, sp)
        np.testing.assert_allclose(twin._Bd_out, Bd, atol=TOL, rtol=0)
        np.testing.assert_allclose(twin._er_out, er, atol=TOL, rtol=0)
        thetas.append(th)
        Bd_hot.append(Bd.copy())
        er_hot.append(er.copy())
    if frame == "fs":
        assert hot._fs.n_jumps > 0 and hot._fs.n_limited > 0 and hot.n_limited > 0
    th = np.array(thetas)
    assert np.all(np.diff(th) >= 0.0)  # run() takes non-decreasing theta*: the whole path
    s = SpoolOrientation(S, frame=frame).run(th)
    np.testing.assert_allclose(np.array(Bd_hot), s.spool_axis_desired, atol=TOL, rtol=0)
    err_ref = np.array([spool_axis_error(B, bd) for bd in s.spool_axis_desired[1:]])
    np.testing.assert_allclose(np.array(er_hot), err_ref, atol=TOL, rtol=0)


@pytest.mark.parametrize("frame", ["fs", "pt"])
@pytest.mark.parametrize("rope_plane", [True, False])
def test_run_on_a_spline_is_the_stepped_loop_bit_for_bit(frame, rope_plane):
    """``SpoolOrientation.run`` on a tabulated curve (one compiled call) gives exactly the
    samples of the Python loop it replaces (the same curve behind a plain wrapper)."""
    import dataclasses

    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_path, build_spool, plan_traversal

    sc = default_scenario().with_frame(frame)
    sc = sc.replace(orientation=dataclasses.replace(sc.orientation, rope_plane=rope_plane))
    curve = build_path(sc)
    theta = plan_traversal(sc, curve).theta[:20000]

    class Plain:  # the same curve, not a TabulatedCurve: the stepped loop runs
        def __init__(self, c):
            self.c = c

        def __call__(self, *a, **k):
            return self.c(*a, **k)

        def derivatives(self, th):
            return self.c.derivatives(th)

        def __getattr__(self, name):
            return getattr(self.c, name)

    fast = build_spool(sc, curve)
    slow = build_spool(sc, curve)
    slow.curve = Plain(curve)
    a, b = fast.run(theta), slow.run(theta)
    for name in ("position", "spool_axis", "spool_axis_desired"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for x, y in zip(fast.kernel_state, slow.kernel_state, strict=True):  # and the state after
        np.testing.assert_array_equal(x, y)
