"""Speed of the joint-reference planning (plain script): ``plan_joint_reference`` on the
default path, the compiled follow against the scalar algorithm it replaced.

Run: ``python benchmarks/bench_reference.py [--runs N]``. Builds the default scenario's path
and its B_d at the run's timing (301 samples, as ``sim.setup.plan_reference``), then times
(median of N runs, default 3): the planner (``ropewind.control.reference``), the scalar
algorithm it replaced (each (arm angle, branch) followed with ``robot.ik`` sample by sample,
restated below as it was), and ``sim.setup.plan_traversal``; with, as the machine's reference
measured in the same run, one ``pin.computeAllTerms`` of the LWR (this machine's speed drifts
by 2x between days: compare ratios). Both plans are compared (arm angle, largest |Δq|).
Goal (issue 18 / 15): >= 5x faster with the same plan.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from machine_reference import compute_all_terms_us

from ropewind.control.reference import (
    BRANCH_JUMP_RAD,
    ELBOW_SINGULAR_RAD,
    WRIST_SINGULAR_RAD,
    plan_joint_reference,
)
from ropewind.exceptions import UnreachableError
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import REFERENCE_SAMPLES, build_path, plan_traversal, robot_for
from ropewind.winding.spool import spool_rotation


def _rot(T, gamma):
    c, s = math.cos(gamma), math.sin(gamma)
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return out


def _poses(curve, thetas, B_d):
    P = curve(thetas)
    T = np.zeros((thetas.size, 4, 4))
    for k in range(thetas.size):
        T[k, :3, :3] = spool_rotation(B_d[k], P[k])
        T[k, :3, 3] = P[k]
    T[:, 3, 3] = 1.0
    return T


def scalar_plan(robot, curve, B_d, sample_times, ratio):
    """The algorithm as it was before the compiled follow (score and choice the same)."""
    M = B_d.shape[0]
    thetas = np.linspace(0.0, 1.0, M)
    limit = ratio * np.diff(sample_times)[:, None] * robot.dq_max[None, :6]
    Ts = _poses(curve, thetas, B_d)
    q7c = 0.5 * (robot.q_min[6] + robot.q_max[6])
    span = robot.q_max - robot.q_min
    best = None
    for psi in np.radians(np.arange(-180.0, 180.0, 10.0)):
        for gamma0 in (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi):
            try:
                starts = robot.ik_all(_rot(Ts[0], gamma0), float(psi))
            except UnreachableError:
                continue
            if len(starts) == 0:
                continue
            for q0 in starts:
                qs = np.empty((M, 7))
                qs[0], gamma, ok = q0, gamma0, True
                for k in range(1, M):
                    gamma += q7c - qs[k - 1, 6]
                    try:
                        qs[k] = robot.ik(_rot(Ts[k], gamma), psi, q_ref=qs[k - 1], search_psi=False)
                    except UnreachableError:
                        ok = False
                        break
                    if np.max(np.abs(qs[k, :6] - qs[k - 1, :6])) > BRANCH_JUMP_RAD:
                        ok = False
                        break
                if not ok:
                    continue
                qs[:, 6] = q7c
                margin = np.minimum(qs - robot.q_min, robot.q_max - qs)[:, :6]
                score = float(np.min(margin / span[:6]))
                score -= float(np.min(np.abs(qs[:, 5])) < WRIST_SINGULAR_RAD)
                score -= float(np.min(np.abs(qs[:, 3])) < ELBOW_SINGULAR_RAD)
                score -= float(np.any(np.abs(np.diff(qs[:, :6], axis=0)) > limit))
                if best is None or score > best[0]:
                    best = (score, float(psi), qs)
            break
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    sc = default_scenario()
    robot, curve = robot_for(sc), build_path(sc)
    tr = plan_traversal(sc, curve)  # compiles what it needs
    t_tr = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        tr = plan_traversal(sc, curve)
        t_tr.append(time.perf_counter() - t0)
    thetas = np.linspace(0.0, 1.0, REFERENCE_SAMPLES)
    last = tr.theta.size - 1
    B_d = tr.spool.spool_axis_desired[
        np.clip(np.searchsorted(tr.theta, thetas, side="right") - 1, 0, last)
    ]
    times = tr.t[np.clip(np.searchsorted(tr.theta, thetas, side="left"), 0, last)]
    ratio = sc.safety.joint_velocity_ratio
    new = plan_joint_reference(robot, curve, B_d, sample_times=times, max_velocity_ratio=ratio)
    t_new, t_old = [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        new = plan_joint_reference(robot, curve, B_d, sample_times=times, max_velocity_ratio=ratio)
        t_new.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        old = scalar_plan(robot, curve, B_d, times, ratio)
        t_old.append(time.perf_counter() - t0)
    ref = compute_all_terms_us()
    mn, mo, mt = (statistics.median(t) for t in (t_new, t_old, t_tr))
    print(f"plan_joint_reference, default path ({REFERENCE_SAMPLES} samples, 36 arm angles), "
          f"median of {args.runs}:")  # fmt: skip
    print(f"  compiled follow (now)     {mn * 1e3:8.1f} ms  = {mn / ref * 1e6:9.0f} x reference")
    print(f"  scalar robot.ik (before)  {mo * 1e3:8.1f} ms  = {mo / ref * 1e6:9.0f} x reference")
    print(f"  speed-up {mo / mn:.1f}x (goal >= 5x); same arm angle: {new.psi == old[1]}, "
          f"max |q_new - q_old| = {np.abs(new.q - old[2]).max():.1e} rad")  # fmt: skip
    print(f"plan_traversal, default path: {mt * 1e3:.0f} ms = {mt / ref * 1e6:.0f} x reference")
    print(f"reference: one pin.computeAllTerms (LWR) {ref:.2f} us")


if __name__ == "__main__":
    main()
