"""ropewind.clock: the compiled clock reads the same monotonic clock as Python, in order."""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from ropewind.clock import AVAILABLE, clock_ns, monotonic


@njit(cache=False)
def _readings(n):
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = clock_ns()
    return out


def test_compiled_readings_lie_between_python_readings_and_never_go_back():
    assert AVAILABLE  # Linux CI: the lockstep loop's stretches depend on it
    _readings(1)  # compile first
    before = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    got = _readings(1000)
    after = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    assert before <= got[0] and got[-1] <= after
    assert np.all(np.diff(got) >= 0)


def test_monotonic_is_the_same_clock_in_seconds():
    a = monotonic()
    b = _readings(1)[0] * 1e-9
    c = monotonic()
    assert a <= b + 1e-9 and b <= c + 1e-9
