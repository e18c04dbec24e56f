"""Speed of the robot layer: python benchmarks/bench_robot.py [--robot lwr4|iiwa7|iiwa14]

Prints median and p99 [us per call] (timed in blocks of ``INNER`` calls, so the clock overhead
is amortised) for every call twice: the raw Pinocchio call(s) it is built from ("pin") and the
validated ropewind wrapper ("ropewind"), with the wrapper overhead (difference of the medians).
Then the hot-path workspace against its raw Pinocchio floor, single-pose IK (first in the
fresh process, then warm; each with its ratio to one pin.computeAllTerms of the same run) and
batch IK (poses per second). The issues' targets (2 cores): fk/jacobian/dynamics terms <= 2 us,
single-pose IK <= 6x one pin.computeAllTerms (issue 18), batch IK >= 100,000 poses/s. On a
shared machine run it a few times and keep the quietest run.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ropewind.robot import iiwa7, iiwa14, lwr4

ROBOTS = {"lwr4": lwr4, "iiwa7": iiwa7, "iiwa14": iiwa14}

INNER = 20
REPEAT = 1000


def bench(f: Callable[[], object], repeat: int = REPEAT, inner: int = INNER) -> tuple[float, float]:
    """(median, p99) of the time per call [us]."""
    for _ in range(50):
        f()
    t = np.empty(repeat)
    for k in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(inner):
            f()
        t[k] = (time.perf_counter_ns() - t0) / inner / 1e3
    return float(np.median(t)), float(np.percentile(t, 99))


def line(name: str, med: float, p99: float, extra: str = "") -> None:
    print(f"{name:<52s} median {med:7.2f} us   p99 {p99:7.2f} us{extra}")


def ratio(us: float, ref_us: float) -> str:
    """The ratio to the reference call (issue 18: single-pose IK <= 6x computeAllTerms)."""
    return f"   = {us / ref_us:.1f}x computeAllTerms (goal <= 6x)"


def pair(name: str, raw: Callable[[], object], wrapped: Callable[[], object], target: str) -> None:
    """Raw Pinocchio vs ropewind wrapper of one call."""
    mr, pr = bench(raw)
    mw, pw = bench(wrapped)
    line(f"{name}  pin", mr, pr)
    line(f"{name}  ropewind", mw, pw, f"   (+{mw - mr:.2f} us)  target {target}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="lwr4", help="robot model")
    robot = ROBOTS[parser.parse_args().robot](tool_offset=0.1)
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.q_min, robot.q_max)
    dq = rng.normal(size=7)
    tau = rng.normal(size=7)
    z7 = np.zeros(7)
    m, d = robot.pin_model, robot.pin_model.createData()
    fid = robot.tcp_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    print(f"{robot.params.name}: pinocchio {pin.__version__}, numpy {np.__version__}")
    # Single-pose IK first, in the fresh process (before any other kernel ran), then the
    # reference call of issue 18 in the same run: one pin.computeAllTerms.
    T0, psi0 = robot.fk(q), robot.arm_angle(q)
    ik_fresh = bench(lambda: robot.ik(T0, psi0), 300, 10)
    cat = bench(lambda: pin.computeAllTerms(m, d, q, dq))
    print("-- single-pose IK in a fresh process, against one pin.computeAllTerms (same run)")
    line("robot.ik (fresh process, first call timed)", *ik_fresh, ratio(ik_fresh[0], cat[0]))
    line("pin.computeAllTerms (reference)", *cat)
    print("-- kinematics and dynamics: raw pinocchio vs validated wrapper")

    def fk_raw() -> np.ndarray:
        pin.forwardKinematics(m, d, q)
        return pin.updateFramePlacement(m, d, fid).homogeneous

    pair("fk", fk_raw, lambda: robot.fk(q), "<= 2 us")
    pair(
        "jacobian",
        lambda: pin.computeFrameJacobian(m, d, q, fid, lwa),
        lambda: robot.jacobian(q),
        "<= 2 us",
    )
    pair("mass_matrix (crba)", lambda: pin.crba(m, d, q), lambda: robot.mass_matrix(q), "<= 2 us")
    pair(
        "nonlinear_effects",
        lambda: pin.nonLinearEffects(m, d, q, dq),
        lambda: robot.nonlinear_effects(q, dq),
        "<= 2 us",
    )
    pair(
        "gravity",
        lambda: pin.computeGeneralizedGravity(m, d, q),
        lambda: robot.gravity(q),
        "<= 2 us",
    )
    pair(
        "coriolis (computeCoriolisMatrix)",
        lambda: pin.computeCoriolisMatrix(m, d, q, dq),
        lambda: robot.coriolis(q, dq),
        "<= 2 us",
    )
    pair(
        "inverse_dynamics (rnea)",
        lambda: pin.rnea(m, d, q, dq, tau),
        lambda: robot.inverse_dynamics(q, dq, tau),
        "<= 2 us",
    )
    pair(
        "forward_dynamics (aba, LOCAL)",
        lambda: pin.aba(m, d, q, dq, tau),
        lambda: robot.forward_dynamics(q, dq, tau),
        "<= 2 us",
    )
    world = pin.Convention.WORLD
    line(
        "  (reference, not used: pin.aba WORLD convention)",
        *bench(lambda: pin.aba(m, d, q, dq, tau, world)),
    )
    crba_world = bench(lambda: pin.crba(m, d, q, world))
    line("  (reference, not used: pin.crba WORLD convention)", *crba_world)

    print("-- hot path: RobotWorkspace.update (M, nle, J, dJdq, T)")
    line("pin.computeAllTerms alone", *bench(lambda: pin.computeAllTerms(m, d, q, dq)))

    def ws_raw() -> None:
        pin.computeAllTerms(m, d, q, dq)
        pin.getFrameJacobian(m, d, fid, lwa)
        pin.getFrameClassicalAcceleration(m, d, fid, lwa)

    def ws_alt() -> None:
        pin.forwardKinematics(m, d, q, dq, z7)
        pin.crba(m, d, q, world)
        pin.nonLinearEffects(m, d, q, dq)
        pin.getFrameJacobian(m, d, fid, lwa)
        pin.getFrameClassicalAcceleration(m, d, fid, lwa)

    line("pin floor: computeAllTerms + getFrameJacobian + FCA", *bench(ws_raw))
    line("pin alt: fk(q,v,0) + crba(WORLD) + nle + J + FCA", *bench(ws_alt))
    ws = robot.workspace()
    mw, pw = bench(lambda: ws.update(q, dq))
    line("workspace.update", mw, pw)

    print("-- inverse kinematics")
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    ik_warm = bench(lambda: robot.ik(T, psi), 300, 10)
    cat = bench(lambda: pin.computeAllTerms(m, d, q, dq))
    line("robot.ik (single pose, warm)", *ik_warm, ratio(ik_warm[0], cat[0]))
    q_ref = q + 0.01
    ik_ref = bench(lambda: robot.ik(T, psi, q_ref=q_ref), 300, 10)
    line("robot.ik (q_ref given, warm)", *ik_ref, ratio(ik_ref[0], cat[0]))
    ik_all = bench(lambda: robot.ik_all(T, psi), 300, 10)
    line("robot.ik_all (warm)", *ik_all, ratio(ik_all[0], cat[0]))
    line("pin.computeAllTerms (reference, same run)", *cat)
    line("robot.arm_angle", *bench(lambda: robot.arm_angle(q), 300, 10))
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
        f"{'robot.ik_batch (N = 10000, no psi search)':<52s} median {t_med * 1e3:7.2f} ms   "
        f"= {n / t_med:,.0f} poses/s (best {n / min(times):,.0f})   target >= 100,000 poses/s"
    )


if __name__ == "__main__":
    main()
