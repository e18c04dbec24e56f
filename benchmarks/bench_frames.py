"""Speed of the moving frames and the spool orientation per controller step (plain script).

Run: ``python benchmarks/bench_frames.py``. Prints the median time [us] of one call for:
the curve evaluation alone (reference, written elsewhere), the parallel transport frame and
derivative at one theta, one Frenet-Serret generator step, the spool-vector modification and the
axis error, and a full ``SpoolOrientation.step``. The path is a taught-like QuarticSpline if
``ropewind.path`` is available, else an analytic helix defined here.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable

import numpy as np

from ropewind.frames import FrenetSerretGenerator, ParallelTransportFrame
from ropewind.winding import SpoolOrientation, modify_spool_vector, spool_axis_error
from ropewind.winding.spool import axis_error_kernel, modify_kernel


class _Helix:
    """Fallback Curve: helix of radius 0.08 m, 1.25 turns, centred at (0.5, 0.2)."""

    length = 2.0 * math.pi * 1.25 * math.hypot(0.08, 0.01)

    def derivatives(self, theta: float) -> np.ndarray:
        P = 2.0 * math.pi * 1.25
        c, s = math.cos(P * theta), math.sin(P * theta)
        return np.array(
            [
                [0.5 + 0.08 * c, 0.2 + 0.08 * s, 0.01 * P * theta],
                [-0.08 * s * P, 0.08 * c * P, 0.01 * P],
                [-0.08 * c * P**2, -0.08 * s * P**2, 0.0],
                [0.08 * s * P**3, -0.08 * c * P**3, 0.0],
            ]
        )

    def __call__(self, theta, order: int = 0):
        if np.ndim(theta) == 0:
            return self.derivatives(float(theta))[order]
        return np.array([self.derivatives(float(t))[order] for t in np.asarray(theta)])


def _curve():
    try:
        from ropewind.path import QuarticSpline
    except ImportError:
        return _Helix(), "analytic helix (ropewind.path not available)"
    phi = np.linspace(0.0, 2.0 * math.pi * 1.25, 60)
    pts = np.column_stack((0.5 + 0.08 * np.cos(phi), 0.2 + 0.08 * np.sin(phi), 0.01 * phi))
    return QuarticSpline(pts), "QuarticSpline through 60 helix points"


def _median_us(f: Callable[[float], object], thetas: list[float], repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for th in thetas:
            f(th)
        times.append((time.perf_counter() - t0) / len(thetas))
    return 1e6 * statistics.median(times)


def main() -> None:
    curve, name = _curve()
    n = 20000
    thetas = np.linspace(0.0, 1.0, n).tolist()  # ~20 s of path at 1 kHz steps
    pt = ParallelTransportFrame(curve)
    fs = FrenetSerretGenerator(curve)
    so_fs = SpoolOrientation(curve, frame="fs")
    so_pt = SpoolOrientation(curve, frame="pt")
    B = np.array([0.3, -0.2, 0.9])
    B /= np.linalg.norm(B)
    p = np.array([0.5, 0.2, -0.1])
    Bq = np.array([0.1, 0.2, -0.97])
    alpha = math.radians(10.0)
    tan_a = math.tan(alpha)
    bl, pl, bql = B.tolist(), p.tolist(), (Bq / np.linalg.norm(Bq)).tolist()

    def fs_step(th: float) -> object:
        return fs.step_tuple(th)

    def fs_step_np(th: float) -> object:
        return fs.step(th)

    def so_fs_step(th: float) -> object:
        return so_fs.step_tuple(th)

    def so_pt_step(th: float) -> object:
        return so_pt.step_tuple(th)

    def mod_err_public(th: float) -> object:
        Bd = modify_spool_vector(B, p, alpha)
        return spool_axis_error(Bq, Bd)

    def mod_err_floats(th: float) -> object:
        _, dx, dy, dz = modify_kernel(bl[0], bl[1], bl[2], pl[0], pl[1], tan_a)
        return axis_error_kernel(bql[0], bql[1], bql[2], dx, dy, dz)

    rows = [("curve.derivatives(theta) [reference, path layer]", curve.derivatives)]
    rows += [
        ("PT frame_and_derivative_tuple(theta)", pt.frame_and_derivative_tuple),
        ("PT frame_and_derivative(theta) -> 2 arrays", pt.frame_and_derivative),
        ("PT frame_tuple(theta)", pt.frame_tuple),
    ]
    fs.reset(0.0)
    so_fs.reset(0.0)
    so_pt.reset(0.0)
    for f in (fs_step, fs_step_np, so_fs_step, so_pt_step, mod_err_public, mod_err_floats):
        f(0.0)  # compile or load the kernels before timing
    fs.reset(0.0)
    so_fs.reset(0.0)
    results = [(label, _median_us(f, thetas)) for label, f in rows]
    for label, f in [
        ("FS generator step_tuple(theta)", fs_step),
        ("FS generator step(theta) -> array", fs_step_np),
    ]:
        fs.reset(0.0)
        results.append((label, _median_us(f, thetas, repeat=1)))
    results += [
        ("spool modification + axis error (public, arrays)", _median_us(mod_err_public, thetas)),
        ("spool modification + axis error (compiled kernels)", _median_us(mod_err_floats, thetas)),
    ]
    so_fs.reset(0.0)
    results.append(
        ("SpoolOrientation('fs').step_tuple (frame + B_d)", _median_us(so_fs_step, thetas, 1))
    )
    results.append(
        ("SpoolOrientation('pt').step_tuple (frame + B_d)", _median_us(so_pt_step, thetas))
    )
    print(f"path: {name}; median over {n} thetas")
    for label, us in results:
        print(f"{label:<55s} {us:7.2f} us")


if __name__ == "__main__":
    main()
