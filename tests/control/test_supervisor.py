"""Safety supervisor: the clipping check of the 1 kHz step against its two separate calls."""

import numpy as np

from ropewind.control.config import SafetyConfig
from ropewind.control.supervisor import SafetySupervisor
from ropewind.robot import lwr4


def test_check_with_clip_is_clip_torque_then_check(rng):
    robot = lwr4()
    limits = SafetyConfig(torque_saturation_steps=3)
    one, two = SafetySupervisor(robot, limits), SafetySupervisor(robot, limits)
    tau_max = np.array(robot.tau_max)
    mid = 0.5 * (np.array(robot.q_min) + np.array(robot.q_max))
    seen = set()
    for k in range(400):
        q = mid + 0.3 * rng.normal(size=7)
        dq = 0.2 * rng.normal(size=7)
        if k % 50 == 7:
            q[3] = robot.q_max[3]  # past the position margin
        if k % 50 == 11:
            dq[1] = 10.0  # over the velocity bound
        tau = tau_max * rng.uniform(-1.3, 1.3, size=7) if k % 5 else 0.5 * tau_max
        if k % 97 == 13:
            tau[2] = np.nan
        args = (True, 0.001 * (k % 30), k % 61 != 5, 1.0 if k % 71 else 0.2, k % 83 == 3)
        t1, t2 = tau.copy(), tau.copy()
        one.clip_torque(t1)
        c1 = one.check(q, dq, t1, *args)
        c2 = two.check(q, dq, t2, *args, clip=True)
        np.testing.assert_array_equal(t1, t2)
        assert (c1, one.detail, one.saturated_steps, one.saturation_count) == (
            c2, two.detail, two.saturated_steps, two.saturation_count
        )  # fmt: skip
        seen.add(c1)
    assert seen >= {0, 1, 2, 3, 4, 5, 6, 7, 8}  # every stop reason of the step was exercised


def test_path_and_rope_rules_compiled_are_the_python_ones():
    """judge's checks after the joints' and their compiled twin (the lockstep loop's) agree on
    every combination, in judge's order of precedence."""
    import itertools

    from ropewind.control.supervisor import (
        StopReason,
        path_and_rope_code,
        path_and_rope_code_kernel,
    )

    for active, feasible, far, motor, checked, low in itertools.product((False, True), repeat=6):
        args = (active, feasible, 0.03 if far else 0.01, 0.02, motor, checked,
                0.2 if low else 0.9, 0.5)  # fmt: skip
        code = path_and_rope_code(*args)
        assert path_and_rope_code_kernel(*args) == code
        want = (
            StopReason.PROJECTION_INFEASIBLE if active and not feasible
            else StopReason.PATH_DISTANCE if active and far
            else StopReason.SPOOL_MOTOR_SATURATED if motor
            else StopReason.ROPE_TENSION_LOST if checked and low
            else StopReason.OK
        )  # fmt: skip
        assert code == want
