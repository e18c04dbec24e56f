"""The path-following cycle in one compiled call (control/pf_cycle.py) gives, bit for bit, what
its pieces give called one after the other: the η₁ᵈ filter, the path follower's step, the
supervisor's clip and check."""

import numpy as np
import pytest

from helpers import spline_path_controller, state_near_path
from ropewind.control.config import SafetyConfig
from ropewind.control.pf_cycle import PathFollowingCycle
from ropewind.control.setpoint_filter import SetpointFilter
from ropewind.control.supervisor import SafetySupervisor, StopReason


def _parts(frame, tau_max_scale=1.0):
    robot, curve, pf, q_ref = spline_path_controller(frame)
    filt = SetpointFilter(1, 1e-3, rate_limit=0.07)
    sup = SafetySupervisor(robot, SafetyConfig())
    sup.joint_limits[0] *= tau_max_scale  # τ_max row: small to make the clip work
    return robot, curve, pf, filt, sup, q_ref


def _start(robot, curve, q_ref, rng):
    return state_near_path(robot, curve, q_ref, rng)[0]


@pytest.mark.parametrize("frame", ["pt", "fs"])
@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("tau_max_scale", [1.0, 0.02])
def test_the_cycle_is_its_pieces(frame, fused, tau_max_scale, rng):
    robot, curve, pf, filt, sup, q_ref = _parts(frame, tau_max_scale)
    _, _, pf2, filt2, sup2, _ = _parts(frame, tau_max_scale)
    cyc = PathFollowingCycle(filt, pf, sup)
    if not fused:
        cyc.kernel_args = None  # the path taken for a curve whose projection runs in Python
    q0 = _start(robot, curve, q_ref, rng)
    a, w = 0.02 * rng.normal(size=7), 2.0 + rng.random(7)
    for c, f in ((pf, filt), (pf2, filt2)):
        c.reset(q0, np.zeros(7))
        f.reset(np.array([float(c.eta[0])]))
    codes = []
    for k in range(1, 120):
        t = 1e-3 * k
        q, dq = q0 + a * np.sin(w * t), a * w * np.cos(w * t)
        tau_ext = 0.3 * rng.normal(size=7)
        steps = 1 + (k % 3 == 0) * 2  # sometimes the robot stepped on: the filter catches up
        target = 1.0
        tension = None if k < 50 else 0.95
        code = cyc.step(q, dq, tau_ext, target, steps, tension, False)
        for _ in range(steps):
            e1, e2, e3 = filt2.step_scalar(target)
        tau = pf2.step(q, dq, tau_ext, e1, e2, e3)
        want = sup2.check(q, dq, tau, True, pf2.distance, pf2.feasible, tension, False, clip=True)
        assert code == want and sup.detail == sup2.detail
        assert (cyc.eta1_d, cyc.eta2_d, cyc.eta1_dd) == (e1, e2, e3)
        np.testing.assert_array_equal(pf.tau, pf2.tau)
        assert (pf.theta_star, pf.alpha, pf.distance, pf.feasible) == (
            pf2.theta_star, pf2.alpha, pf2.distance, pf2.feasible,
        )  # fmt: skip
        assert (sup.saturated_steps, sup.saturation_count) == (
            sup2.saturated_steps, sup2.saturation_count,
        )  # fmt: skip
        codes.append(code)
    if tau_max_scale < 1.0:  # the clip worked, and the supervisor counted it
        assert sup.saturation_count > 0
        assert StopReason.TORQUE_SATURATION in codes
    else:
        assert sup.saturation_count == 0 and StopReason.TORQUE_SATURATION not in codes


def test_a_joint_beyond_its_velocity_bound_stops(rng):
    robot, curve, pf, filt, sup, q_ref = _parts("pt")
    cyc = PathFollowingCycle(filt, pf, sup)
    q0 = _start(robot, curve, q_ref, rng)
    pf.reset(q0, np.zeros(7))
    filt.reset(np.array([float(pf.eta[0])]))
    dq = np.zeros(7)
    dq[3] = 1.01 * sup.joint_limits[1, 3]
    code = cyc.step(q0, dq, np.zeros(7), 1.0, 1, None, False)
    assert code == StopReason.JOINT_VELOCITY_LIMIT
    assert "joint 4" in sup.detail
