"""The machine's reference for the benchmarks: one ``pin.computeAllTerms`` of the LWR [µs].

This shared machine's speed drifts by 2x between days, so a benchmark reports its figure next
to this one, measured in the same run (the fastest of 20 blocks of 200 calls).
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ropewind.robot import lwr4


def compute_all_terms_us() -> float:
    """One ``pin.computeAllTerms`` of the LWR [µs], the fastest of 20 blocks of 200 calls."""
    r = lwr4()
    m, data = r.pin_model, r.pin_model.createData()
    q, v = np.full(7, 0.3), np.full(7, 0.1)
    best = np.inf
    for _ in range(20):
        t0 = time.perf_counter()
        for _ in range(200):
            pin.computeAllTerms(m, data, q, v)
        best = min(best, (time.perf_counter() - t0) / 200)
    return best * 1e6
