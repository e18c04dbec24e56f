"""Worker processes: the environment the spawned workers of ``ropewind run`` and
``ropewind sweep`` start with.

The workers already use the cores, one each; thread pools inside them (BLAS, OpenMP, numba)
would oversubscribe the cores and slow every worker down. A spawned child inherits the parent's
environment at the time it starts, so the pools are limited while the workers start.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping

__all__ = ["THREAD_VARS", "one_thread_per_worker", "worker_environment"]

THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)
"""The thread pools limited to one thread in the workers."""


@contextlib.contextmanager
def worker_environment(env: Mapping[str, str]) -> Iterator[None]:
    """Within the block, the variables of ``env`` are set (start the workers here);
    afterwards every one of them is as it was."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def one_thread_per_worker() -> contextlib.AbstractContextManager[None]:
    """Within the block, :data:`THREAD_VARS` are "1" (start the workers here); afterwards
    they are as they were."""
    return worker_environment(dict.fromkeys(THREAD_VARS, "1"))
