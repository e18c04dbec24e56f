"""Fault injection against the default scenario: each fault either completes within stated
bounds or is stopped safely by the supervisor with the right reason (fixed seeds).

The runs are truncated to keep CI short; ``benchmarks/fault_matrix.py`` runs them in full and
writes docs/faults.md. Bounds are stated per case: they say what the controller must achieve
with that fault, not what it happened to achieve.
"""

import dataclasses

import numpy as np
import pytest

from ropewind.robot import lwr4
from ropewind.sim.closed_loop import simulate
from ropewind.sim.faults import FaultInjector, plant_robot
from ropewind.sim.scenario import FaultsConfig, Scenario, default_scenario

T_SHORT_S = 9.0  # start, hold, spool on, 4 s of traversal


def _with(faults: dict, frame: str = "pt"):
    sc = default_scenario().with_frame(frame)
    d = sc.to_dict()
    d["faults"] = {**d["faults"], **faults}
    return Scenario.from_dict(d, source_file=sc.source_file, base_dir=sc.base_dir)


# name, [faults], expected: ("completed", max path distance during traversal [mm]) or
# ("aborted", reason prefix, earliest and latest abort time [s])
CASES = [
    ("none", {}, ("completed", 1.0)),
    ("friction", {"friction_coulomb_Nm": 1.0, "friction_viscous_Nms_rad": 0.5}, ("completed", 5.0)),
    ("noise", {"noise_q_rad": 1e-4, "noise_dq_rad_s": 1e-3, "seed": 7}, ("completed", 1.0)),
    ("tau_ext noise", {"tau_ext_noise_Nm": 0.5, "seed": 7}, ("completed", 1.0)),
    ("delay 2", {"delay_steps": 2}, ("completed", 1.0)),
    ("payload", {"payload_kg": 1.0}, ("completed", 20.0)),
    ("rope break", {"rope_break_s": 7.0}, ("aborted", "rope_tension_lost", 7.0, 7.1)),
    (
        "weak spool motor",
        {"spool_torque_limit_Nm": 0.1},
        ("aborted", "spool_motor_saturated", 2.8, 2.9),
    ),
    ("huge noise", {"noise_q_rad": 1e-2, "seed": 7}, ("aborted", "path_distance", 2.0, 3.0)),
    # the plant 20 % heavier than the controller's model: the approach ends > 20 mm off the
    # path and the supervisor stops at the switch to the path follower (the start pose follows
    # the planned reference; with the thesis' spool law it was another one, and the stop came
    # from joint 2's limit at 2.7 s)
    ("mass mismatch", {"mass_scale": 1.2}, ("aborted", "path_distance", 2.0, 4.0)),
]


@pytest.mark.parametrize("name,faults,expected", CASES, ids=[c[0] for c in CASES])
def test_fault_outcome(name, faults, expected):
    res = simulate(_with(faults), t_end_s=T_SHORT_S)
    s = res.summary
    if expected[0] == "completed":
        assert s["status"] == "completed", s["abort_reason"]
        assert s["max_path_distance_mm"] <= expected[1]
        assert s["max_torque_ratio"] <= 1.0
    else:
        _, reason, t_lo, t_hi = expected
        assert s["status"] == "aborted"
        assert s["abort_reason"].startswith(reason), s["abort_reason"]
        assert t_lo <= s["abort_time_s"] <= t_hi
        # The stop: damped gravity compensation held, the arm comes to rest, nothing diverges.
        t, dq, phase = res["t"], res["dq"], res["phase"]
        assert np.all(phase[t > s["abort_time_s"] + 1e-9] == 3.0)
        assert np.all(np.isfinite(res["q"]))
        assert np.max(np.abs(dq[-1])) < 0.05  # rad/s at the end of the hold
        assert s["max_torque_ratio"] <= 1.0


def test_plant_robot_mismatch():
    robot = lwr4()
    same = plant_robot(robot, FaultsConfig())
    assert same is robot
    heavy = plant_robot(robot, dataclasses.replace(FaultsConfig(), mass_scale=1.5, payload_kg=1.0))
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    assert abs(heavy.gravity(q)[1]) > 1.5 * abs(robot.gravity(q)[1])  # heavier links + payload
    np.testing.assert_allclose(heavy.fk(q), robot.fk(q))  # kinematics unchanged


def test_fault_injector_delay_and_friction():
    f = dataclasses.replace(
        FaultsConfig(), delay_steps=2, friction_coulomb_Nm=np.full(7, 2.0),
        friction_viscous_Nms_rad=np.full(7, 0.5),
    )  # fmt: skip
    inj = FaultInjector(f)
    out = [inj.delayed(np.full(7, float(k))).copy() for k in range(5)]
    np.testing.assert_array_equal(out[0], 0.0)
    np.testing.assert_array_equal(out[1], 0.0)
    np.testing.assert_array_equal(out[4], 2.0)  # the command of two cycles before
    dq = np.array([1.0, -1.0, 0.0, 0.5, -0.5, 2.0, -2.0])
    fr = inj.joint_friction(dq)
    np.testing.assert_allclose(fr, -2.0 * np.tanh(dq / 0.01) - 0.5 * dq)
    assert fr[2] == 0.0
