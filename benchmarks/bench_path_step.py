"""Speed of the fused per-step path sequence of the 1 kHz controller (plain script).

Run: ``python benchmarks/bench_path_step.py``. Along the shipped three-rod path (the default
scenario) a point moves slowly, ``y = sigma(theta(t)) + offset`` with theta advancing by the
nominal speed (0.07 m/s -> ~2e-5 per 1 ms step), and every call does what the controller does
per step with the hot-path API:

1. ``state = projector.step(y, theta_prev)`` (warm-started Newton, derivatives at theta* kept),
2. ``pt.frame_and_derivative_at(theta*, state.derivs, R, dR)``,
3. ``B_d = spool.step_at(theta*, state.derivs)`` (FS or PT spool frame + §4.5.3),
4. ``e_r = spool.axis_error_at(B)`` (Eq. 4.20).

Every piece is one compiled numba call (the spline evaluation and the Newton iteration inside
``Projector.step``, the PT frame, the FS generator step with the spool-vector modification inside
``step_at``, Eq. 4.20 in ``axis_error_at``); the budget of the issue is <= 10 µs median for the
four together. Prints median and p99 [µs] of each piece alone and of the whole sequence, for FS
and PT; further the spline evaluation (orders 0-3 at one theta, ``curve.derivatives``) and the FS
generator step (``FrenetSerretGenerator.step_at_tuple``) alone, and for comparison the same
sequence through the public per-call API (each piece evaluating the curve itself). Times are per
call, measured with ``time.perf_counter_ns`` around each call (the timer itself adds ~0.05-0.1
µs). The first calls (JIT compilation, or loading from numba's cache) are not timed.
"""

from __future__ import annotations

import gc
import time

import numpy as np

from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.path import Projector
from ropewind.sim.scenario import default_scenario
from ropewind.sim.setup import build_path
from ropewind.winding.spool import SpoolOrientation, spool_axis_error

N_STEPS = 20000  # 20 s at 1 kHz
SPEED = 0.07  # nominal traversal speed [m/s]
DT = 1e-3
OFFSET = np.array([0.0, 0.003, -0.002])  # TCP a few mm off the path [m]


def _stats(ns: list[int] | np.ndarray) -> tuple[float, float]:
    a = np.sort(np.asarray(ns, dtype=float)) * 1e-3
    return float(a[a.size // 2]), float(a[int(0.99 * a.size)])


def _warm_up(proj, pt, spool, y, th, R, dR, B) -> None:
    """Call every piece once (compilation / cache load), then restore the start state."""
    st = proj.step(y, th)
    pt.frame_and_derivative_at(st.theta_star, st.derivs, R, dR)
    spool.step_at(st.theta_star, st.derivs)
    spool.axis_error_at(B)
    spool.reset(th)


def _single_pieces(curve, thetas: np.ndarray) -> list[tuple[str, tuple[float, float]]]:
    """Spline evaluation (orders 0-3) and the FS generator step alone, along the same thetas."""
    pc = time.perf_counter_ns
    der = curve.derivatives
    gen = FrenetSerretGenerator(curve, max_rate_rad_s=1.0)
    gen.reset(float(thetas[0]))
    D = [der(float(t)) for t in thetas]
    gen.step_at_tuple(float(thetas[1]), D[1])
    gen.reset(float(thetas[0]))
    t_der, t_fs = np.zeros((2, thetas.size - 1), dtype=np.int64)
    for k, (t, d) in enumerate(zip(thetas[1:].tolist(), D[1:], strict=True)):
        t0 = pc()
        der(t)
        t1 = pc()
        gen.step_at_tuple(t, d)
        t2 = pc()
        t_der[k] = t1 - t0
        t_fs[k] = t2 - t1
    return [
        ("spline derivatives orders 0-3 at one theta (curve.derivatives)", _stats(t_der)),
        ("FS generator step alone (step_at_tuple, 1 rad/s rate bound)", _stats(t_fs)),
    ]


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
            _warm_up(proj, pt, spool, ys[0], th, R, dR, B)
            # timings into preallocated arrays: appending to lists would allocate (and page-fault
            # on fresh arenas) inside the measured loop, which shows up in the p99
            T = np.zeros((5, N_STEPS), dtype=np.int64)
            t_proj, t_pt, t_sp, t_err, t_all = T
            iters = 0
            for k, y in enumerate(ys):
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
                t_proj[k] = t1 - t0
                t_pt[k] = t2 - t1
                t_sp[k] = t3 - t2
                t_err[k] = t4 - t3
                t_all[k] = t4 - t0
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
        rows += _single_pieces(curve, thetas)
    finally:
        gc.enable()
    print(f"{'piece':<62s} {'median':>8s} {'p99':>8s}  [µs]")
    for label, (med, p99) in rows:
        print(f"{label:<62s} {med:8.2f} {p99:8.2f}")


if __name__ == "__main__":
    main()
