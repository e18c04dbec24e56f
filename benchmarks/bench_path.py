"""Speed of the path hot paths: spline derivatives and one warm-started projection.

Run: ``python benchmarks/bench_path.py``. Prints the median time per call [µs].
"""

from __future__ import annotations

import statistics
import time
from importlib.resources import files

import numpy as np

from ropewind.path import Helix, Projector, QuarticSpline
from ropewind.path.teach import load_teach_csv, select_points


def median_us(fn, n: int = 2000, repeats: int = 7) -> float:
    """Median over ``repeats`` runs of the mean time of ``n`` calls [µs]."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(times)


def main() -> None:
    rec = load_teach_csv(str(files("ropewind") / "scenarios" / "three_rods_teach.csv"))
    t0 = time.perf_counter()
    sel = select_points(rec)
    t_sel = time.perf_counter() - t0
    t0 = time.perf_counter()
    S = QuarticSpline(sel.points)
    t_build = time.perf_counter() - t0
    print(
        f"three-rod teach-in: {rec.n_samples} samples -> {sel.points.shape[0]} points, "
        f"length {S.length:.4f} m (select {t_sel * 1e3:.0f} ms, spline {t_build * 1e3:.1f} ms)"
    )
    th = 0.4321
    print(f"spline.derivatives(theta) (orders 0-3): {median_us(lambda: S.derivatives(th)):7.2f} µs")
    print(f"spline(theta, order=1) (public, validated): {median_us(lambda: S(th, 1)):7.2f} µs")
    P = Projector(S)
    theta_star = P.project(S(th) + 0.004).theta_star
    y = S(th + 1e-4) + np.array([0.0, 0.003, -0.002])  # moved a little since the last step
    r = P.project(y, theta_star)
    print(
        f"warm-started projection ({r.iterations} Newton iterations): "
        f"{median_us(lambda: P.project(y, theta_star)):7.2f} µs"
    )
    print(f"global projection (no warm start): {median_us(lambda: P.project(y), n=200):7.2f} µs")
    H = Helix(0.08, 0.02, 1.25)
    PH = Projector(H)
    yh = H(0.3) + 0.003
    ts = PH.project(yh).theta_star
    print(
        f"helix.derivatives: {median_us(lambda: H.derivatives(0.3)):7.2f} µs; "
        f"warm projection: {median_us(lambda: PH.project(yh, ts)):7.2f} µs"
    )
    t0 = time.perf_counter()
    S.arc_length(np.linspace(0, 1, 100))
    t_arc = (time.perf_counter() - t0) / 100 * 1e6
    print(f"spline.arc_length (exact, per theta): {t_arc:7.1f} µs")


if __name__ == "__main__":
    main()
