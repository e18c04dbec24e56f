"""Speed of the robot layer: python benchmarks/bench_robot.py

Prints median and p99 [us per call] (timed in blocks of ``INNER`` calls, so the clock overhead
is amortised) for the raw Pinocchio calls and for the validated ropewind wrappers, the
hot-path workspace, single-pose IK and batch IK (poses per second).
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ropewind.robot import lwr4

INNER = 20
REPEAT = 1000


def bench(name: str, f, repeat: int = REPEAT, inner: int = INNER) -> None:
    for _ in range(50):
        f()
    t = np.empty(repeat)
    for k in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(inner):
            f()
        t[k] = (time.perf_counter_ns() - t0) / inner / 1e3
    print(f"{name:<44s} median {np.median(t):8.2f} us   p99 {np.percentile(t, 99):8.2f} us")


def main() -> None:
    robot = lwr4(tool_offset=0.1)
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.q_min, robot.q_max)
    dq = rng.normal(size=7)
    tau = rng.normal(size=7)
    m, d = robot.pin_model, robot.pin_model.createData()
    fid = robot.tcp_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}")
    print("-- raw pinocchio calls")
    bench(
        "pin.forwardKinematics + updateFramePlacement",
        lambda: (pin.forwardKinematics(m, d, q), pin.updateFramePlacement(m, d, fid)),
    )
    bench("pin.computeFrameJacobian (LWA)", lambda: pin.computeFrameJacobian(m, d, q, fid, lwa))
    bench("pin.crba", lambda: pin.crba(m, d, q))
    bench("pin.nonLinearEffects", lambda: pin.nonLinearEffects(m, d, q, dq))
    bench("pin.computeGeneralizedGravity", lambda: pin.computeGeneralizedGravity(m, d, q))
    bench("pin.computeCoriolisMatrix", lambda: pin.computeCoriolisMatrix(m, d, q, dq))
    bench("pin.aba", lambda: pin.aba(m, d, q, dq, tau))
    bench("pin.computeAllTerms", lambda: pin.computeAllTerms(m, d, q, dq))
    print("-- ropewind wrappers (validated)")
    bench("robot.fk", lambda: robot.fk(q))
    bench("robot.jacobian", lambda: robot.jacobian(q))
    bench("robot.mass_matrix", lambda: robot.mass_matrix(q))
    bench("robot.nonlinear_effects", lambda: robot.nonlinear_effects(q, dq))
    bench("robot.gravity", lambda: robot.gravity(q))
    bench("robot.coriolis", lambda: robot.coriolis(q, dq))
    bench("robot.forward_dynamics", lambda: robot.forward_dynamics(q, dq, tau))
    ws = robot.workspace()
    bench("workspace.update (M, nle, J, dJdq, T)", lambda: ws.update(q, dq))
    print("-- inverse kinematics")
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    bench("robot.ik (single pose)", lambda: robot.ik(T, psi), repeat=300, inner=10)
    bench("robot.arm_angle", lambda: robot.arm_angle(q), repeat=300, inner=10)
    n = 10_000
    qs = rng.uniform(robot.q_min, robot.q_max, size=(n, 7))
    Ts = np.array([robot.fk(x) for x in qs])
    psis = np.array([robot.arm_angle(x) for x in qs])
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        robot.ik_batch(Ts, psis, on_failure="mask", search_psi=False)
        times.append(time.perf_counter() - t0)
    t_med = float(np.median(times))
    print(
        f"{'robot.ik_batch (N = 10000, no psi search)':<44s} median {t_med * 1e3:8.2f} ms   "
        f"= {n / t_med:,.0f} poses/s (best {n / min(times):,.0f})"
    )


if __name__ == "__main__":
    main()
