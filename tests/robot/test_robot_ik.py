"""Analytic IK of thesis §2.2: round trips, branches, batch form, arm-angle search, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from helpers import assert_pose_close
from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.robot import lwr4

TOL_POS = 1e-9  # m
TOL_ROT = 1e-9
TOL_PSI = 1e-9  # rad
N_BATCH = 5000

ROBOTS = {
    "plain": lwr4(),
    "tool": lwr4(tool_offset=0.12),
    "flange": lwr4(tool_offset=0.05, base="flange"),
}
QMAX = ROBOTS["plain"].q_max


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def _within_limits(robot, q: np.ndarray) -> bool:
    return bool(np.all(q >= robot.q_min) and np.all(q <= robot.q_max))


LIMIT_MARGIN = 1e-6  # rad; at the limit itself rounding may push the IK result just outside
q_strategy = st.tuples(
    *[st.floats(-float(m) + LIMIT_MARGIN, float(m) - LIMIT_MARGIN, allow_nan=False) for m in QMAX]
).map(np.array)


def _well_conditioned(robot, q: np.ndarray) -> bool:
    """Away from the arm-angle singularity (wrist near the shoulder axis z0), from the
    stretched arm (q4 = 0), where psi and q4 are ill-conditioned functions of the pose, and
    from the nearly coupled shoulder (0 < |sin q2| < 1e-6, not the exact q2 = 0 of the split
    branch), where q1 and q3 are each known only to ~1e-16 / |sin q2| rad (hypothesis found
    q2 = 1e-10 with q3 at its limit: the computed q3 lies 2e-5 rad beyond it; the scalar IK
    before the compiled one gave the same)."""
    p_w = robot.link_poses(q)[7][:3, 3] - robot.T_base_shoulder[:3, 3]
    s2 = abs(math.sin(q[1]))
    return bool(
        np.hypot(p_w[0], p_w[1]) > 1e-3 and abs(math.sin(q[3])) > 1e-3 and (s2 == 0.0 or s2 > 1e-6)
    )


@settings(max_examples=1500, deadline=None)
@given(q=q_strategy, name=st.sampled_from(sorted(ROBOTS)))
def test_fk_ik_round_trip(q: np.ndarray, name: str) -> None:
    robot = ROBOTS[name]
    assume(_well_conditioned(robot, q))
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    q_ik = robot.ik(T, psi, search_psi=False)
    assert _within_limits(robot, q_ik)
    assert_pose_close(robot.fk(q_ik), T, TOL_POS, TOL_ROT)
    assert _angle_diff(robot.arm_angle(q_ik), psi) < TOL_PSI
    # the original configuration is one of the branches (unless q2 = 0 or q6 = 0, where
    # only q1 + q3 or q5 + q7 is determined)
    sols = robot.ik_all(T, psi)
    if min(abs(math.sin(q[1])), abs(math.sin(q[5]))) > 1e-6:
        assert np.min(np.abs(sols - q).max(axis=1)) < 1e-7


def test_round_trip_thousands_of_random_poses(rng: np.random.Generator) -> None:
    robot = ROBOTS["tool"]
    qs = rng.uniform(robot.q_min, robot.q_max, size=(N_BATCH, 7))
    Ts = np.array([robot.fk(q) for q in qs])
    psis = np.array([robot.arm_angle(q) for q in qs])
    q_ik, valid = robot.ik_batch(Ts, psis, on_failure="raise", search_psi=False)
    assert valid.all()
    for k in range(N_BATCH):
        assert_pose_close(robot.fk(q_ik[k]), Ts[k], TOL_POS, TOL_ROT)
        assert _angle_diff(robot.arm_angle(q_ik[k]), psis[k]) < TOL_PSI
    assert np.all(q_ik >= robot.q_min) and np.all(q_ik <= robot.q_max)


def test_ik_all_branches_reproduce_pose(rng: np.random.Generator) -> None:
    robot = ROBOTS["tool"]
    counts = []
    for _ in range(300):
        q = rng.uniform(robot.q_min, robot.q_max)
        T, psi = robot.fk(q), robot.arm_angle(q)
        sols = robot.ik_all(T, psi)
        counts.append(len(sols))
        assert 1 <= len(sols) <= 8
        assert len({tuple(np.round(s, 9)) for s in sols}) == len(sols)  # distinct
        for s in sols:
            assert _within_limits(robot, s)
            assert_pose_close(robot.fk(s), T, TOL_POS, TOL_ROT)
            assert _angle_diff(robot.arm_angle(s), psi) < TOL_PSI
    assert max(counts) == 8


def test_batch_equals_single_including_psi_search(rng: np.random.Generator) -> None:
    robot = ROBOTS["flange"]
    qs = rng.uniform(robot.q_min, robot.q_max, size=(400, 7))
    Ts = np.array([robot.fk(q) for q in qs])
    psis = rng.uniform(-np.pi, np.pi, size=400)  # arbitrary: some need the psi search
    q_b, valid = robot.ik_batch(Ts, psis, on_failure="mask")
    n_search = 0
    for k in range(400):
        try:
            q_s, psi_used = robot.ik(Ts[k], psis[k], return_psi=True)
        except UnreachableError:
            assert not valid[k] and np.isnan(q_b[k]).all()
            continue
        n_search += psi_used != psis[k]
        assert valid[k]
        np.testing.assert_allclose(q_b[k], q_s, atol=1e-12)
    assert n_search > 0  # the search path was exercised


def test_psi_search_when_requested_arm_angle_violates_limits() -> None:
    robot = ROBOTS["plain"]
    q = np.array([0.1, 1.9, -2.1, 1.9, -1.1, -0.3, 1.9])  # q2, q4 near their 120 deg limits
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    bad = [p for p in np.linspace(-np.pi, np.pi, 73) if not len(robot.ik_all(T, p))]
    assert bad, "expected some arm angles without a feasible branch"
    with pytest.raises(UnreachableError, match="arm angle"):
        robot.ik(T, bad[0], search_psi=False)
    q2, psi2 = robot.ik(T, bad[0], return_psi=True)
    assert psi2 != bad[0] and _within_limits(robot, q2)
    assert_pose_close(robot.fk(q2), T, TOL_POS, TOL_ROT)
    assert _angle_diff(robot.arm_angle(q2), psi2) < TOL_PSI
    assert len(robot.ik_all(T, psi)) >= 1


def test_q_ref_selects_nearest_branch(rng: np.random.Generator) -> None:
    robot = ROBOTS["tool"]
    for _ in range(50):
        q = rng.uniform(robot.q_min, robot.q_max)
        T, psi = robot.fk(q), robot.arm_angle(q)
        np.testing.assert_allclose(robot.ik(T, psi, q_ref=q), q, atol=1e-7)


def test_unreachable_poses_raise_with_reason_and_pose() -> None:
    robot = ROBOTS["tool"]
    T = np.eye(4)
    T[:3, 3] = [1.2, 0.0, 0.3]
    with pytest.raises(UnreachableError, match="beyond the reach") as exc:
        robot.ik(T, 0.0)
    assert exc.value.pose is not None and exc.value.position is not None
    np.testing.assert_allclose(exc.value.position, [1.2, 0.0, 0.3])
    assert isinstance(exc.value, ValueError)
    T[:3, 3] = [0.1, 0.1, 0.2 + 0.12]  # wrist 0.14..0.25 m from the shoulder: q4 > 120 deg
    with pytest.raises(UnreachableError, match="q4"):
        robot.ik(T, 0.0)
    T[:3, 3] = [0.0, 0.0, 0.5 + 0.12]  # wrist centre on the shoulder axis
    with pytest.raises(UnreachableError, match="singular"):
        robot.ik(T, 0.0)
    with pytest.raises(UnreachableError, match="singular"):
        robot.ik_all(T, 0.0)
    with pytest.raises(UnreachableError, match="singular"):
        robot.arm_angle(np.array([0.3, 0.0, 0.2, 0.0, 0.5, 0.1, 0.0]))


def test_batch_failure_modes() -> None:
    robot = ROBOTS["plain"]
    Ts = np.array([robot.fk(np.full(7, 0.3))] * 5)
    Ts[3, :3, 3] = [2.0, 0.0, 0.0]
    q, valid = robot.ik_batch(Ts, 0.0, on_failure="mask")
    assert valid.tolist() == [True, True, True, False, True]
    assert np.isnan(q[3]).all() and np.isfinite(q[[0, 1, 2, 4]]).all()
    with pytest.raises(UnreachableError) as exc:
        robot.ik_batch(Ts, 0.0)
    assert exc.value.point_index == 3
    assert "pose 3" in str(exc.value)


@pytest.mark.parametrize(
    "T,match",
    [
        (np.eye(3), r"shape \(4, 4\)"),
        (np.full((4, 4), np.nan), "finite"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "rotation"),
    ],
)
def test_ik_invalid_input(T: np.ndarray, match: str) -> None:
    with pytest.raises(InvalidInputError, match=match):
        ROBOTS["plain"].ik(T, 0.0)


def test_ik_invalid_psi_and_batch_shapes() -> None:
    robot = ROBOTS["plain"]
    T = robot.fk(np.full(7, 0.3))
    with pytest.raises(InvalidInputError, match="psi"):
        robot.ik(T, float("nan"))
    with pytest.raises(InvalidInputError, match=r"\(N, 4, 4\)"):
        robot.ik_batch(T, 0.0)
    with pytest.raises(InvalidInputError, match=r"shape \(2,\)"):
        robot.ik_batch(np.array([T, T]), np.zeros(3))
    with pytest.raises(InvalidInputError, match="on_failure"):
        robot.ik_batch(np.array([T]), 0.0, on_failure="ignore")


@pytest.mark.parametrize(
    "q",
    [
        [0.3, 0.0, 0.4, 1.0, 0.2, 0.5, 0.1],  # q2 = 0: q1 + q3 coupled
        [0.3, 0.7, 0.4, 1.0, 0.2, 0.0, 0.1],  # q6 = 0: q5 + q7 coupled
        [0.3, 0.7, 0.4, 0.0, 0.2, 0.5, 0.1],  # q4 = 0: stretched arm
        [0.0, 0.0, 0.0, 1.0, 0.0, 1e-9, 2.0],  # q2 = 0 and q6 = 1e-9
        [0.3, 0.0, 0.4, 1.0, 0.2, 0.0, 0.1],  # both coupled
    ],
)
def test_singular_configurations_reproduce_pose(q: list[float]) -> None:
    robot = ROBOTS["tool"]
    q = np.array(q)
    T, psi = robot.fk(q), robot.arm_angle(q)
    for s in [robot.ik(T, psi), *robot.ik_all(T, psi)]:
        assert_pose_close(robot.fk(s), T, TOL_POS, TOL_ROT)
        assert _within_limits(robot, s)


# ---------------------------------------------------------------------------------------------
# The compiled IK along a path (ropewind.robot.ik_path): the scalar IK's operations, in order.


def test_ik_path_constants_are_the_scalar_ik_constants():
    from ropewind.robot import ik as ik_mod
    from ropewind.robot import ik_path

    assert ik_path.EPS_SIN == ik_mod._EPS_SIN
    assert ik_path.EPS_AXIS == ik_mod._EPS_AXIS
    assert ik_path.TOL_REACH == ik_mod._TOL_REACH
    assert ik_path.TOL_LIMIT == ik_mod._TOL_LIMIT


def test_ik_path_hypot_is_pythons():
    """The port of CPython's math.hypot: bit for bit on 3.10 / 3.11 (whose algorithm it is),
    within one ulp elsewhere (libm's hypot differs in the last bit in ~0.5 % of the cases)."""
    import sys

    from ropewind.robot.ik_path import _hypot

    rng = np.random.default_rng(5)
    x = rng.normal(size=20000) * 10.0 ** rng.uniform(-12, 2, 20000)
    y = rng.normal(size=20000)
    got = np.array([_hypot(a, b) for a, b in zip(x, y, strict=True)])
    want = np.array([math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)])
    if sys.version_info[:2] in ((3, 10), (3, 11)):
        np.testing.assert_array_equal(got, want)
    else:  # pragma: no cover - other interpreters
        np.testing.assert_array_max_ulp(got, want, maxulp=1)
