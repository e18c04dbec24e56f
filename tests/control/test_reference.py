"""The planned null-space reference: inside the limits, on the path, with the desired spool axis."""

import numpy as np
import pytest

from ropewind.control.reference import plan_joint_reference
from ropewind.exceptions import UnreachableError
from ropewind.path import QuarticSpline
from ropewind.robot import lwr4

TOL_FK_M = 1e-9  # FK of a planned configuration against the path point [m]
TOL_AXIS = 1e-9  # spool axis of a planned configuration against B_d


@pytest.fixture(scope="module")
def planned():
    robot = lwr4()
    th = np.linspace(0.0, 2.0 * np.pi, 15)
    pts = np.c_[0.5 + 0.08 * np.cos(th), 0.2 + 0.08 * np.sin(th), np.full_like(th, -0.15)]
    curve = QuarticSpline(pts)
    B_d = np.tile([0.0, 0.0, -1.0], (61, 1))
    return robot, curve, B_d, plan_joint_reference(robot, curve, B_d)


def test_reference_reaches_the_path_with_the_desired_axis(planned):
    robot, curve, B_d, ref = planned
    for k, th in enumerate(ref.theta):
        T = robot.fk(ref.q[k])
        np.testing.assert_allclose(T[:3, 3], curve(th), atol=TOL_FK_M)
        np.testing.assert_allclose(T[:3, 2], B_d[k], atol=TOL_AXIS)


def test_reference_within_limits_and_q7_constant(planned):
    robot, _, _, ref = planned
    assert np.all(ref.q >= robot.q_min) and np.all(ref.q <= robot.q_max)
    assert ref.min_margin_rad > 0.0
    np.testing.assert_allclose(ref.q[:, 6], 0.0)


def test_interpolation_and_slope(planned):
    _, _, _, ref = planned
    q = np.empty(7)
    dq = np.empty(7)
    th = 0.5 * (ref.theta[10] + ref.theta[11])
    ref.evaluate(th, q, dq)
    np.testing.assert_allclose(q, 0.5 * (ref.q[10] + ref.q[11]), atol=1e-12)
    np.testing.assert_allclose(dq, (ref.q[11] - ref.q[10]) / (ref.theta[11] - ref.theta[10]))
    np.testing.assert_allclose(ref(1.0), ref.q[-1], atol=1e-12)


def test_unreachable_path_is_reported():
    robot = lwr4()
    pts = np.array([[1.5, 0.0, 0.0], [1.6, 0.1, 0.0], [1.7, 0.0, 0.0]])  # beyond 0.79 m reach
    curve = QuarticSpline(pts)
    with pytest.raises(UnreachableError, match="joint limits"):
        plan_joint_reference(robot, curve, np.tile([0.0, 0.0, -1.0], (11, 1)))


def _mean_speed_ratio(robot, ref, times):
    """max |Δq_k| / (Δt_k q̇_max) over the plan's intervals, joints 1-6 (independent of the
    planner's own check)."""
    dq = np.abs(np.diff(ref.q[:, :6], axis=0))
    return float(np.max(dq / (np.diff(times)[:, None] * robot.dq_max[:6])))


@pytest.fixture(scope="module")
def iiwa14_pt_plan():
    """The shipped three-rod path with the PT frame on the LBR iiwa 14: several arm angles tie
    on the joint-limit margin, and the first of them runs the wrist fastest."""
    import dataclasses

    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_path, plan_traversal, robot_for

    sc = default_scenario().with_frame("pt")
    sc = sc.replace(robot=dataclasses.replace(sc.robot, model="iiwa14"))
    robot, curve = robot_for(sc), build_path(sc)
    tr = plan_traversal(sc, curve)
    thetas = np.linspace(0.0, 1.0, 301)
    idx = np.clip(np.searchsorted(tr.theta, thetas, side="right") - 1, 0, tr.theta.size - 1)
    times = tr.t[np.clip(np.searchsorted(tr.theta, thetas), 0, tr.theta.size - 1)]
    return robot, curve, tr.spool.spool_axis_desired[idx], times


@pytest.mark.slow
def test_planner_keeps_the_joint_speeds_within_the_velocity_limits(iiwa14_pt_plan):
    robot, curve, B_d, times = iiwa14_pt_plan
    blind = plan_joint_reference(robot, curve, B_d)
    # a speed limit that the plan chosen without the timing breaks (the case this guards
    # against: with the rope-plane prior before its 20° fold the blind plan ran this path's
    # wrist at 1.14 x the iiwa 14's 130 deg/s; with it, 0.875 x)
    limit = _mean_speed_ratio(robot, blind, times) - 0.05
    ref = plan_joint_reference(robot, curve, B_d, sample_times=times, max_velocity_ratio=limit)
    assert _mean_speed_ratio(robot, ref, times) <= limit
    assert ref.psi != blind.psi
    # the margin to the joint limits is not given up for it
    assert ref.min_margin_rad == pytest.approx(blind.min_margin_rad, abs=1e-9)


def test_planner_rejects_bad_sample_times(planned):
    from ropewind.exceptions import InvalidInputError

    robot, curve, B_d, _ = planned
    with pytest.raises(InvalidInputError, match="sample_times"):
        plan_joint_reference(robot, curve, B_d, sample_times=np.linspace(1.0, 0.0, 61))
    with pytest.raises(InvalidInputError, match="sample_times"):
        plan_joint_reference(robot, curve, B_d, sample_times=np.zeros(5))


def test_follow_poses_reports_the_failing_sample(planned):
    """An unreachable pose in the middle: the error names its index and position."""
    from ropewind.control.reference import follow_poses

    robot, _, _, ref = planned
    Ts = np.array([robot.fk(q) for q in ref.q[:5]])
    Ts[3, :3, 3] = [2.0, 0.0, 0.0]  # beyond reach
    with pytest.raises(UnreachableError) as exc:
        follow_poses(robot, Ts, ref.psi, ref.q[0])
    assert exc.value.point_index == 3
    np.testing.assert_array_equal(exc.value.position, [2.0, 0.0, 0.0])
    assert "no continuous IK branch" in exc.value.reason


# ---------------------------------------------------------------------------------------------
# Equivalence with the scalar algorithm (issue 18): the planner follows each (ψ, branch) with
# the compiled kernels of ropewind.robot.ik_path; below, the algorithm as it was before, with
# the scalar robot.ik at every sample, kept as the reference.

from ropewind.control.reference import (  # noqa: E402
    BRANCH_JUMP_RAD,
    ELBOW_SINGULAR_RAD,
    WRIST_SINGULAR_RAD,
    JointReference,
    follow_poses,
)
from ropewind.robot.ik_path import (  # noqa: E402
    follow_branch,
    ik_params,
    path_bases,
    start_branches,
)
from ropewind.winding.spool import spool_rotation  # noqa: E402

GAMMA0 = (0.0, 0.5 * np.pi, np.pi, -0.5 * np.pi)
FOLLOW_PSIS = np.radians(np.arange(-180.0, 180.0, 30.0))  # arm angles of the follow checks
TOL_EQ_RAD = 1e-12  # new against old [rad] (bitwise on this machine; a tolerance for others)


def _old_rot_about_axis(T, gamma):
    c, s = np.cos(gamma), np.sin(gamma)
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return out


def _old_follow(robot, Ts, psi, q0, gamma0, q7c):
    M = Ts.shape[0]
    qs = np.empty((M, 7))
    qs[0] = q0
    gamma = gamma0
    for k in range(1, M):
        gamma += q7c - qs[k - 1, 6]
        try:
            qs[k] = robot.ik(
                _old_rot_about_axis(Ts[k], gamma), psi, q_ref=qs[k - 1], search_psi=False
            )
        except UnreachableError:
            return k, qs
        if np.max(np.abs(qs[k, :6] - qs[k - 1, :6])) > BRANCH_JUMP_RAD:
            return k, qs
    return M, qs


def _old_poses(curve, thetas, B_d):
    P = curve(thetas)
    T = np.zeros((thetas.size, 4, 4))
    for k in range(thetas.size):
        T[k, :3, :3] = spool_rotation(B_d[k], P[k])
        T[k, :3, 3] = P[k]
    T[:, 3, 3] = 1.0
    return T


def _old_plan(robot, curve, B_d, sample_times=None, max_velocity_ratio=1.0):
    """plan_joint_reference as it was (scalar robot.ik at each sample of each follow)."""
    M = B_d.shape[0]
    thetas = np.linspace(0.0, 1.0, M)
    speed_limit = None
    if sample_times is not None:
        speed_limit = max_velocity_ratio * np.diff(sample_times)[:, None] * robot.dq_max[None, :6]
    Ts = _old_poses(curve, thetas, B_d)
    psis = np.radians(np.arange(-180.0, 180.0, 10.0))
    q7c = 0.5 * (robot.q_min[6] + robot.q_max[6])
    span = robot.q_max - robot.q_min
    best, farthest = None, (-1, None)
    for psi in psis:
        for gamma0 in GAMMA0:
            try:
                starts = robot.ik_all(_old_rot_about_axis(Ts[0], gamma0), float(psi))
            except UnreachableError:
                continue
            if len(starts) == 0:
                continue
            for q0 in np.atleast_2d(starts):
                k, qs = _old_follow(robot, Ts, float(psi), q0, gamma0, q7c)
                if k < M:
                    if k > farthest[0]:
                        farthest = (k, Ts[k])
                    continue
                qs[:, 6] = q7c
                margin = np.minimum(qs - robot.q_min, robot.q_max - qs)[:, :6]
                score = float(np.min(margin / span[:6]))
                if np.min(np.abs(qs[:, 5])) < WRIST_SINGULAR_RAD:
                    score -= 1.0
                if np.min(np.abs(qs[:, 3])) < ELBOW_SINGULAR_RAD:
                    score -= 1.0
                if speed_limit is not None and np.any(
                    np.abs(np.diff(qs[:, :6], axis=0)) > speed_limit
                ):
                    score -= 1.0
                if best is None or score > best.score:
                    best = JointReference(thetas, qs, float(psi), float(np.min(margin)), score)
            break
    if best is None:
        k, T = farthest
        raise UnreachableError(
            "no arm angle and IK branch keeps the whole path within the joint limits "
            f"(the best plan failed at sample {k} of {M}, theta = {thetas[max(k, 0)]:.4f})",
            position=None if T is None else T[:3, 3],
            point_index=k if k >= 0 else None,
        )
    return best


def _assert_same_plan(robot, curve, B_d, **kw):
    """New plan_joint_reference against the old algorithm: the same plan, or the same error.
    Returns the new plan or the new error."""
    try:
        old = _old_plan(robot, curve, B_d, **kw)
    except UnreachableError as exc:
        with pytest.raises(UnreachableError) as new_exc:
            plan_joint_reference(robot, curve, B_d, **kw)
        assert new_exc.value.point_index == exc.point_index
        assert new_exc.value.reason == exc.reason
        np.testing.assert_array_equal(new_exc.value.position, exc.position)
        return new_exc.value
    new = plan_joint_reference(robot, curve, B_d, **kw)
    assert new.psi == old.psi
    np.testing.assert_allclose(new.q, old.q, rtol=0.0, atol=TOL_EQ_RAD)
    np.testing.assert_array_equal(np.sign(new.q[:, [1, 3, 5]]), np.sign(old.q[:, [1, 3, 5]]))
    assert new.score == pytest.approx(old.score, abs=TOL_EQ_RAD)
    assert new.min_margin_rad == pytest.approx(old.min_margin_rad, abs=TOL_EQ_RAD)
    return new


def _assert_same_follows(robot, curve, B_d, psis=FOLLOW_PSIS):
    """Every (ψ, start branch) followed by the kernel against the scalar follow: the same
    failing sample, the same configurations (q7 included) up to it."""
    M = B_d.shape[0]
    Ts = _old_poses(curve, np.linspace(0.0, 1.0, M), B_d)
    prm = ik_params(robot.analytic_ik)
    base, aux, code = path_bases(Ts, psis, prm)
    q7c = 0.5 * (robot.q_min[6] + robot.q_max[6])
    n = 0
    for i, psi in enumerate(psis):
        for gamma0 in GAMMA0:
            try:
                starts = robot.ik_all(_old_rot_about_axis(Ts[0], gamma0), float(psi))
            except UnreachableError:
                assert code[i, 0] != 0
                continue
            new_starts = start_branches(Ts[0], gamma0, base[i, 0], aux[i, 0], prm)
            np.testing.assert_allclose(new_starts, starts.reshape(-1, 7), atol=TOL_EQ_RAD)
            for q0 in starts:
                k_old, q_old = _old_follow(robot, Ts, float(psi), q0, gamma0, q7c)
                qs = np.empty((M, 7))
                k = follow_branch(
                    Ts, base[i], aux[i], code[i], prm, q0, gamma0, q7c, BRANCH_JUMP_RAD, qs
                )
                assert k == k_old
                np.testing.assert_allclose(qs[:k], q_old[:k], rtol=0.0, atol=TOL_EQ_RAD)
                n += 1
    return n


def _tilted_helix(tilt_deg=30.0, turns=2.0):
    """A helix of radius 0.08 m about an axis tilted by tilt_deg from z (about x), and the
    spool axis along that axis (a rod being wound)."""
    a = np.radians(tilt_deg)
    axis = np.array([0.0, -np.sin(a), np.cos(a)])
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(axis, u)
    t = np.linspace(0.0, 2.0 * np.pi * turns, 40)
    centre = np.array([0.55, 0.0, -0.3])
    pts = centre + 0.08 * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    pts += (0.03 * t / (2.0 * np.pi))[:, None] * axis
    return QuarticSpline(pts), axis


def test_same_plan_as_the_scalar_algorithm_on_a_circle(planned):
    robot, curve, B_d, _ = planned
    _assert_same_plan(robot, curve, B_d)
    assert _assert_same_follows(robot, curve, B_d) > 0


def test_same_plan_on_a_helix_about_a_tilted_axis():
    robot = lwr4()
    for tilt, sign in ((30.0, -1.0), (45.0, 1.0)):
        curve, axis = _tilted_helix(tilt)
        B_d = np.tile(sign * axis, (121, 1))
        assert isinstance(_assert_same_plan(robot, curve, B_d), JointReference)
        _assert_same_follows(robot, curve, B_d)


def test_same_error_on_a_path_that_leaves_the_workspace():
    """Reachable at its start, out of reach further on: the same failing sample and message."""
    robot = lwr4()
    pts = np.array([[0.45, 0.0, 0.1], [0.6, 0.1, 0.1], [0.75, 0.0, 0.1], [0.9, -0.1, 0.1]])
    curve = QuarticSpline(pts)
    B_d = np.tile([0.0, 0.0, -1.0], (81, 1))
    _assert_same_follows(robot, curve, B_d)
    err = _assert_same_plan(robot, curve, B_d)
    assert isinstance(err, UnreachableError) and 0 < err.point_index < B_d.shape[0]


def test_same_result_through_the_shoulder_axis():
    """A path over the shoulder (the wrist centre passes near z0: the branches change, no
    plan)."""
    robot = lwr4()
    pts = np.array([[0.35, 0.02, 0.45], [0.1, 0.01, 0.55], [-0.15, 0.0, 0.5], [-0.35, 0.0, 0.4]])
    curve = QuarticSpline(pts)
    B_d = np.tile([1.0, 0.0, 0.0], (101, 1))
    _assert_same_follows(robot, curve, B_d)
    _assert_same_plan(robot, curve, B_d)


def test_follow_poses_same_as_the_scalar_follow(planned):
    robot, _, _, ref = planned
    rng = np.random.default_rng(3)
    Ts = np.array([robot.fk(q) for q in ref.q])
    for k in range(Ts.shape[0]):  # a free, changing rotation about the spool axis
        Ts[k] = _old_rot_about_axis(Ts[k], rng.uniform(-0.3, 0.3) + 0.05 * k)
    q0 = ref.q[0]
    k_old, q_old = _old_follow(robot, Ts, ref.psi, q0, 0.0, float(q0[6]))
    assert k_old == Ts.shape[0]
    np.testing.assert_allclose(follow_poses(robot, Ts, ref.psi, q0), q_old, atol=TOL_EQ_RAD)


@pytest.fixture(scope="module")
def default_path_inputs():
    """The default scenario's path with B_d of both frames at the run's timing (301 samples)."""
    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_path, plan_traversal, robot_for

    out = {}
    for frame in ("pt", "fs"):
        sc = default_scenario().with_frame(frame)
        robot, curve = robot_for(sc), build_path(sc)
        tr = plan_traversal(sc, curve)
        thetas = np.linspace(0.0, 1.0, 301)
        idx = np.clip(np.searchsorted(tr.theta, thetas, side="right") - 1, 0, tr.theta.size - 1)
        times = tr.t[np.clip(np.searchsorted(tr.theta, thetas), 0, tr.theta.size - 1)]
        out[frame] = (sc, robot, curve, tr.spool.spool_axis_desired[idx], times)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("frame", ["pt", "fs"])
def test_same_plan_on_the_default_path(default_path_inputs, frame):
    sc, robot, curve, B_d, times = default_path_inputs[frame]
    r = sc.safety.joint_velocity_ratio
    _assert_same_plan(robot, curve, B_d, sample_times=times, max_velocity_ratio=r)
    _assert_same_follows(robot, curve, B_d)


@pytest.mark.slow
def test_same_plan_on_the_default_path_with_other_spool_axes(default_path_inputs):
    """The default path with B_d turned 40 deg about x from the PT frame's, and on the
    iiwa 14 (other lengths and limits)."""
    _, robot, curve, B_d, times = default_path_inputs["pt"]
    c, s = np.cos(np.radians(40.0)), np.sin(np.radians(40.0))
    B_tilted = B_d @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]).T
    _assert_same_plan(robot, curve, B_tilted, sample_times=times)
    from ropewind.robot import robot_model

    _assert_same_plan(robot_model("iiwa14"), curve, B_d, sample_times=times)


@pytest.mark.parametrize(
    ("dt", "v_max", "pole", "target"),
    [(1e-3, 0.07, -5.0, 0.9), (1e-3, 0.2, -20.0, 0.05), (2e-3, float("inf"), -3.0, 0.4)],
)
def test_setpoint_approach_is_the_filter_stepped(dt, v_max, pole, target):
    """control.setpoint_run.approach (the planned traversal's η₁ᵈ(t), sim.setup.plan_traversal)
    against SetpointFilter.reset(0) and step_scalar(target) until within 1 µm: bit for bit."""
    from ropewind.control.setpoint_filter import SetpointFilter
    from ropewind.control.setpoint_run import approach

    f = SetpointFilter(1, dt, rate_limit=v_max, pole=pole)
    n_max = 200000
    f.reset(np.array([0.0]))
    want = [0.0]
    for _ in range(n_max):
        y = f.step_scalar(target)[0]
        want.append(min(y, target))
        if target - y < 1e-6:
            break
    got = approach(SetpointFilter(1, dt, rate_limit=v_max, pole=pole), target, n_max, 1e-6)
    np.testing.assert_array_equal(got, np.array(want))
    short = approach(f, target, 10, 1e-6)  # capped at n_max steps
    np.testing.assert_array_equal(short, np.array(want[:11]))


def test_poses_are_spool_rotation_of_each_sample():
    """The planner's poses (compiled) against winding.spool.spool_rotation sample by sample,
    bit for bit, B_d along κ (the fallback to r) included; spool_rotation's own error."""
    from ropewind.control.reference import _poses
    from ropewind.exceptions import InvalidInputError

    curve = QuarticSpline(np.array([[0.5, -0.2, 0.1], [0.6, 0.1, 0.0], [0.4, 0.3, -0.1]]))
    th = np.linspace(0.0, 1.0, 201)
    rng = np.random.default_rng(4)
    B = rng.normal(size=(th.size, 3)) * rng.uniform(0.1, 3.0, (th.size, 1))
    P = curve(th)
    B[::7] = 2.0 * np.c_[-P[::7, 1], P[::7, 0], np.zeros(P[::7].shape[0])]  # along κ
    np.testing.assert_array_equal(_poses(curve, th, B), _old_poses(curve, th, B))
    B[50] = 0.0
    with pytest.raises(InvalidInputError, match="B_d must be a nonzero direction"):
        _poses(curve, th, B)
    from ropewind.control.reference import desired_poses

    with pytest.raises(InvalidInputError, match="shape"):
        desired_poses(P, B[:5])
