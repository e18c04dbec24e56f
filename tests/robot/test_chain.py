"""The compiled serial chain (ropewind.robot.chain) against Pinocchio: ABA, CRBA, the
controller's dynamics terms and TCP kinematics; the Cholesky factorisation and solve against
numpy."""

import numpy as np
import pinocchio as pin
import pytest

from ropewind.robot import Payload, iiwa7, iiwa14, lwr4
from ropewind.robot.chain import (
    aba,
    cho_inverse,
    cholesky,
    crba,
    serial_chain,
    tcp_kinematics,
    tcp_placement,
)
from ropewind.robot.dynamics_terms import (
    chain_dynamics_buffer,
    dynamics_terms,
    forward_terms_packed,
    joint_torques_packed,
)

TOL_ABA_REL = 1e-12  # the compiled ABA against Pinocchio's (both exact; rounding only)
TOL_CRBA_REL = 1e-13  # the compiled CRBA against Pinocchio's (both exact; rounding only)
TOL_SOLVE_REL = 1e-12  # M⁻¹ b by the compiled Cholesky against numpy's solve (cond(M) ~ 1e4)
TOL_TERMS_REL = 1e-13  # dynamics_terms against computeAllTerms (both exact; rounding only)
TOL_KIN = 1e-13  # pose [m, -] and Jacobian [m, -] against Pinocchio (rounding only)


def _models():
    heavy = Payload(mass_kg=1.0, com_m=np.array([0.01, -0.02, 0.05]),
                    inertia_kgm2=np.diag([1e-3, 2e-3, 3e-3]))  # fmt: skip
    return {
        "lwr4": lwr4(),
        "tool 0.1 m": lwr4(tool_offset=0.1),
        "flange base": lwr4(base="flange", tool_offset=0.05),
        "armature": lwr4(armature=np.array([0.4, 0.4, 0.2, 0.2, 0.1, 0.05, 0.05])),
        "payload": lwr4(tool_offset=0.08, payload=heavy),
        "iiwa7": iiwa7(),
        "iiwa14 payload": iiwa14(tool_offset=0.1, payload=heavy),
    }


@pytest.mark.parametrize("name", list(_models()))
def test_compiled_aba_matches_pinocchio(rng, name):
    """The plant's articulated-body algorithm is Pinocchio's ABA to rounding."""
    robot = _models()[name]
    m = robot.pin_model
    d = m.createData()
    chain = serial_chain(m)
    assert chain is not None
    work, scr, out = np.zeros((4, 7, 6, 6)), np.zeros((3, 6, 6)), np.zeros(7)
    for _ in range(200):
        q = rng.uniform(robot.q_min, robot.q_max)
        dq = rng.normal(size=7)
        u = 20.0 * rng.normal(size=7)
        aba(q, dq, u, *chain, out, work, scr)
        ref = pin.aba(m, d, q, dq, u)
        err = np.abs(out - ref).max() / max(1.0, np.abs(ref).max())
        assert err < TOL_ABA_REL, err


@pytest.mark.parametrize("name", list(_models()))
def test_compiled_crba_matches_pinocchio(rng, name):
    """The plant's composite-rigid-body algorithm is Pinocchio's M(q) (armature included) to
    rounding, and M⁻¹ from its Cholesky factor is numpy's solve."""
    robot = _models()[name]
    m = robot.pin_model
    d = m.createData()
    E, p, inertia, arm, _ = serial_chain(m)
    work, scr = np.zeros((4, 7, 6, 6)), np.zeros((3, 6, 6))
    M, L = np.zeros((7, 7)), np.zeros((7, 7))
    Minv, Y = np.zeros((7, 7)), np.zeros((7, 7))
    for _ in range(200):
        q = rng.uniform(robot.q_min, robot.q_max)
        crba(q, E, p, inertia, arm, M, work, scr)
        ref = pin.crba(m, d, q)
        ref = np.triu(ref) + np.triu(ref, 1).T  # Pinocchio fills the upper triangle
        err = np.abs(M - ref).max() / np.abs(ref).max()
        assert err < TOL_CRBA_REL, err
        b = 10.0 * rng.normal(size=7)
        assert cholesky(M, L)
        C = np.tril(L, -1) + np.diag(1.0 / np.diag(L))  # the diagonal is stored inverted
        np.testing.assert_allclose(C @ C.T, M, rtol=0, atol=1e-14)
        x = np.linalg.solve(ref, b)
        cho_inverse(L, Minv, Y)
        assert np.abs(Minv @ b - x).max() < TOL_SOLVE_REL * np.abs(x).max()
        np.testing.assert_array_equal(Minv, Minv.T)


def test_cholesky_refuses_an_indefinite_matrix():
    L = np.zeros((3, 3))
    assert cholesky(np.diag([1.0, 2.0, 3.0]), L)
    assert not cholesky(np.diag([1.0, -2.0, 3.0]), L)
    assert not cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]), np.zeros((2, 2)))


@pytest.mark.parametrize("name", list(_models()))
def test_dynamics_terms_match_compute_all_terms(rng, name):
    """What the controller reads of computeAllTerms, from the compiled chain: M (both
    triangles, armature), nle, the WORLD joint Jacobians, the last joint's placement, spatial
    velocity and q̈ = 0 acceleration, to rounding (relative to each term's scale)."""
    robot = _models()[name]
    m = robot.pin_model
    d = m.createData()
    E, p, inertia, arm, a0 = serial_chain(m)
    n = m.nv
    M, Jw, R_j = (np.zeros(s, order="F") for s in ((n, n), (6, n), (3, 3)))
    nle, p_j, v_j, a_j = np.zeros(n), np.zeros(3), np.zeros(6), np.zeros(6)
    work, scr = np.full((4, n, 6, 6), np.nan), np.full((3, 6, 6), np.nan)  # no reads before writes
    for _ in range(100):
        q = rng.uniform(robot.q_min, robot.q_max)
        dq = 2.0 * rng.normal(size=n)
        dynamics_terms(q, dq, E, p, inertia, arm, a0, M, nle, Jw, R_j, p_j, v_j, a_j, work, scr)
        pin.computeAllTerms(m, d, q, dq)
        j = m.njoints - 1
        for got, ref in (
            (M, d.M), (nle, d.nle), (Jw, d.J), (R_j, d.oMi[j].rotation),
            (p_j, d.oMi[j].translation), (v_j, d.v[j].vector), (a_j, d.a[j].vector),
        ):  # fmt: skip
            err = np.abs(got - ref).max() / max(1.0, np.abs(ref).max())
            assert err < TOL_TERMS_REL, err
        np.testing.assert_array_equal(M, M.T)


@pytest.mark.parametrize("name", list(_models()))
def test_joint_torques_after_the_forward_pass_are_rnea(rng, name):
    """τ = M q̈ + C q̇ + g by RNEA completed after the forward pass (what the path follower's
    step uses instead of the CRBA) is Pinocchio's rnea (armature included) to rounding, and
    the forward pass alone gives the joint terms of dynamics_terms."""
    robot = _models()[name]
    m = robot.pin_model
    d = m.createData()
    n = m.nv
    buf = chain_dynamics_buffer(m)
    Jw, R_j = np.zeros((6, n), order="F"), np.zeros((3, 3), order="F")
    p_j, v_j, a_j, tau = np.zeros(3), np.zeros(6), np.zeros(6), np.zeros(n)
    for _ in range(100):
        q = rng.uniform(robot.q_min, robot.q_max)
        dq, ddq = 2.0 * rng.normal(size=n), 5.0 * rng.normal(size=n)
        forward_terms_packed(buf, q, dq, Jw, R_j, p_j, v_j, a_j)
        joint_torques_packed(buf, ddq, tau)
        ref = pin.rnea(m, d, q, dq, ddq)
        err = np.abs(tau - ref).max() / max(1.0, np.abs(ref).max())
        assert err < TOL_TERMS_REL, err
        pin.computeAllTerms(m, d, q, dq)
        j = m.njoints - 1
        np.testing.assert_allclose(Jw, d.J, rtol=0, atol=TOL_KIN)
        np.testing.assert_allclose(v_j, d.v[j].vector, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a_j, d.a[j].vector, rtol=0, atol=1e-11)


@pytest.mark.parametrize("name", list(_models()))
def test_tcp_kinematics_matches_pinocchio(rng, name):
    """TCP pose and LOCAL_WORLD_ALIGNED frame Jacobian equal Pinocchio's (and the robot
    model's workspace) at random configurations."""
    robot = _models()[name]
    m = robot.pin_model
    E, p, *_ = serial_chain(m)
    tcp = tcp_placement(m, robot.tcp_frame_id)
    assert tcp is not None
    ws = robot.workspace()
    T, J, scr = np.zeros((4, 4)), np.zeros((6, 7)), np.zeros((8, 4, 3))
    for _ in range(200):
        q = rng.uniform(robot.q_min, robot.q_max)
        tcp_kinematics(q, E, p, tcp, T, J, scr)
        ws.update_kinematics(q)
        np.testing.assert_allclose(T, ws.T, rtol=0, atol=TOL_KIN)
        np.testing.assert_allclose(J, ws.J, rtol=0, atol=TOL_KIN)
    # and the Jacobian is the derivative of the pose (central differences)
    q = rng.uniform(robot.q_min, robot.q_max)
    tcp_kinematics(q, E, p, tcp, T, J, scr)
    J0, T0 = J.copy(), T.copy()
    h = 1e-6
    Tp, Tm = np.zeros((4, 4)), np.zeros((4, 4))
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        tcp_kinematics(q + dq, E, p, tcp, Tp, J, scr)
        tcp_kinematics(q - dq, E, p, tcp, Tm, J, scr)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
        W = dR @ T0[:3, :3].T  # [ω]×
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(v, J0[:3, j], atol=1e-8)
        np.testing.assert_allclose(w, J0[3:, j], atol=1e-8)


def test_non_serial_or_foreign_frames_are_refused():
    robot = lwr4()
    m = robot.pin_model
    assert tcp_placement(m, m.getFrameId("dh3")) is None  # on joint 3, not the last
    free = pin.buildSampleModelHumanoidRandom()
    assert serial_chain(free) is None


def test_the_rk4_stages_rotations_by_the_addition_formulas_are_the_direct_ones(rng):
    """rk4_aba turns its stages' joints by cos(q + δ), sin(q + δ) from cos q, sin q and the
    series of δ (robot.chain._shifted_rotations): the same rotations as the direct cosine and
    sine to rounding, on both sides of the series' bound (0.03 rad: beyond, the direct ones)."""
    from ropewind.robot.chain import _shifted_rotations, joint_rotation

    E, *_ = serial_chain(lwr4().pin_model)
    n = E.shape[0]
    got, want = np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    for scale in (1e-4, 3e-3, 0.029, 0.2):
        for _ in range(200):
            q = rng.uniform(-3.0, 3.0, n)
            d = rng.uniform(-scale, scale, n)
            _shifted_rotations(E, q, np.cos(q), np.sin(q), d, got)
            for i in range(n):
                joint_rotation(E, i, q[i] + d[i], want[i])
            # the direct side rounds q + δ first: 2 ulp of |q| ≤ 3 rad (4.4e-16 each)
            assert np.abs(got - want).max() <= 1e-15, scale


@pytest.mark.parametrize("name", list(_models()))
def test_inertia_times_is_the_dense_product_to_the_last_bit(rng, name):
    """chain.inertia_times skips the structural zeros of a rigid body's spatial inertia and
    keeps the dense product's order: the same bits as Y @ v (a link whose inertia broke the
    structure, or a reordered sum, would differ)."""
    from ropewind.robot.chain import inertia_times

    _, _, inertia, _, _ = serial_chain(_models()[name].pin_model)
    for Y in inertia:
        for _ in range(50):
            v = rng.normal(size=6) * 10.0 ** rng.uniform(-3, 3, 6)
            dense = [sum(Y[r, c] * v[c] for c in range(6)) for r in range(6)]  # left to right
            got = inertia_times(Y, *v)
            assert list(got) == dense
