"""Speed of the fused per-step path sequence of the 1 kHz controller (plain script).

Run: ``python benchmarks/bench_path_step.py``. Along the shipped three-rod path (the default
scenario) a point moves slowly, ``y = sigma(theta(t)) + offset`` with theta advancing by the
nominal speed (0.07 m/s -> ~2e-5 per 1 ms step), and every call does what the controller does
per step with the hot-path API:

1. ``state = projector.step(y, theta_prev)`` (warm-started Newton, derivatives at theta* kept),
2. ``pt.frame_and_derivative_at(theta*, state.derivs, R, dR)``,
3. ``B_d = spool.step_at(theta*, state.derivs)`` (FS or PT spool frame + §4.5.3),
4. ``e_r = spool.axis_error_at(B)`` (Eq. 4.20).

Prints median and p99 [µs] of each piece alone and of the whole sequence, for FS and PT, and
for comparison the same sequence through the public per-call API (each piece evaluating the
curve itself). Times are per call, measured with ``time.perf_counter_ns`` around each call
(the timer itself adds ~0.05-0.1 µs).
"""

from __future__ import annotations

import gc
import time

import numpy as np

from ropewind.frames import ParallelTransportFrame
from ropewind.path import Projector
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_path
from ropewind.winding.spool import SpoolOrientation, spool_axis_error

N_STEPS = 20000  # 20 s at 1 kHz
SPEED = 0.07  # nominal traversal speed [m/s]
DT = 1e-3
OFFSET = np.array([0.0, 0.003, -0.002])  # TCP a few mm off the path [m]


def _stats(ns: list[int]) -> tuple[float, float]:
    a = np.sort(np.asarray(ns, dtype=float)) * 1e-3
    return float(a[a.size // 2]), float(a[int(0.99 * a.size)])


def main() -> None:
    curve = build_path(default_scenario())
    dth = SPEED * DT / curve.length
    th0 = 0.30
    thetas = th0 + dth * np.arange(N_STEPS)
    ys = [np.ascontiguousarray(curve(float(t)) + OFFSET) for t in thetas]
    B = np.array([0.1, 0.2, -0.97])
    B /= np.linalg.norm(B)
    print(
        f"three-rod path: length {curve.length:.4f} m, {curve.n_segments} segments; "
        f"{N_STEPS} steps, dtheta = {dth:.3g} per step (theta {th0} -> {thetas[-1]:.3f})"
    )
    pc = time.perf_counter_ns
    rows: list[tuple[str, tuple[float, float]]] = []
    gc.disable()
    try:
        for kind in ("fs", "pt"):
            proj = Projector(curve)
            pt = ParallelTransportFrame(curve)
            spool = SpoolOrientation(curve, frame=kind, dt=DT)
            R = np.empty((3, 3))
            dR = np.empty((3, 3))
            th = proj.step(ys[0], None).theta_star
            spool.reset(th)
            t_proj, t_pt, t_sp, t_err, t_all = [], [], [], [], []
            iters = 0
            for y in ys:
                t0 = pc()
                st = proj.step(y, th)
                t1 = pc()
                th = st.theta_star
                pt.frame_and_derivative_at(th, st.derivs, R, dR)
                t2 = pc()
                spool.step_at(th, st.derivs)
                t3 = pc()
                spool.axis_error_at(B)
                t4 = pc()
                iters += st.iterations
                t_proj.append(t1 - t0)
                t_pt.append(t2 - t1)
                t_sp.append(t3 - t2)
                t_err.append(t4 - t3)
                t_all.append(t4 - t0)
            rows += [
                (
                    f"[{kind}] Projector.step ({iters / N_STEPS:.2f} Newton steps/call)",
                    _stats(t_proj),
                ),
                (f"[{kind}] PT frame_and_derivative_at", _stats(t_pt)),
                (f"[{kind}] SpoolOrientation.step_at", _stats(t_sp)),
                (f"[{kind}] SpoolOrientation.axis_error_at", _stats(t_err)),
                (f"[{kind}] fused step total (timed as one)", _stats(t_all)),
            ]
            # the same sequence with the fused loop timed as one block, no per-piece timers
            proj = Projector(curve)
            spool = SpoolOrientation(curve, frame=kind, dt=DT)
            th = proj.step(ys[0], None).theta_star
            spool.reset(th)
            step, fd, sp, er = (
                proj.step,
                pt.frame_and_derivative_at,
                spool.step_at,
                spool.axis_error_at,
            )
            t0 = pc()
            for y in ys:
                st = step(y, th)
                th = st.theta_star
                d = st.derivs
                fd(th, d, R, dR)
                sp(th, d)
                er(B)
            mean = (pc() - t0) * 1e-3 / N_STEPS
            rows.append((f"[{kind}] fused step total, loop mean", (mean, float("nan"))))
            # public per-call API (each piece evaluates the curve itself)
            proj = Projector(curve)
            spool = SpoolOrientation(curve, frame=kind, dt=DT)
            th = proj.project(ys[0]).theta_star
            spool.reset(th)
            t_der, t_pub = [], []
            for y in ys:
                t0 = pc()
                r = proj.project(y, th)
                th = r.theta_star
                curve.derivatives(th)
                pt.frame_and_derivative(th)
                Bd = spool.step(th)
                spool_axis_error(B, Bd)
                t1 = pc()
                curve.derivatives(th)
                t2 = pc()
                t_pub.append(t1 - t0)
                t_der.append(t2 - t1)
            rows.append(
                (f"[{kind}] public API sequence (project + derivatives + ...)", _stats(t_pub))
            )
            rows.append((f"[{kind}] curve.derivatives alone", _stats(t_der)))
    finally:
        gc.enable()
    print(f"{'piece':<62s} {'median':>8s} {'p99':>8s}  [µs]")
    for label, (med, p99) in rows:
        print(f"{label:<62s} {med:8.2f} {p99:8.2f}")


if __name__ == "__main__":
    main()
