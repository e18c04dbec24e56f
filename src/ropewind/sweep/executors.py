"""Where a sweep's runs execute: one small interface over this process, a local process pool and
a Ray cluster.

An executor maps a function over items and yields ``(item, outcome)`` as each one finishes,
the outcome being the function's return value or the exception it (or its worker) raised. The
sweep runner (:mod:`ropewind.sweep.runner`) does the rest the same way for every backend: it
writes each row of ``results.csv`` as the outcomes arrive, shows progress and resumes. The
executors know nothing of sweeps; the Ray one lives in :mod:`ropewind.sweep.ray_backend`, which
imports Ray only when a Ray executor is made (``import ropewind`` and the local backend never
import it).
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from ropewind.exceptions import InvalidInputError, RopewindError
from ropewind.kernel_cache import build, missing
from ropewind.workers import one_thread_per_worker

__all__ = [
    "BACKENDS",
    "Executor",
    "PoolExecutor",
    "SerialExecutor",
    "SweepRunError",
    "make_executor",
]

#: The values of ``--backend``.
BACKENDS = ("local", "ray")


class SweepRunError(RopewindError, RuntimeError):
    """The sweep could not go on (a worker process died); rerun with the same folder to resume."""


class Executor(Protocol):
    """Runs ``fn`` on items and yields each ``(item, result or exception)`` as it finishes.

    Attributes:
        workers: runs executing at once [-] (the CPUs of a Ray cluster, as far as known).
        shares_files: True when ``fn`` runs on this machine and writes where this process
            reads; False for a cluster, whose runs send their files back (the runner then
            writes them).
    """

    workers: int
    shares_files: bool

    def map_unordered(
        self, fn: Callable[[Any], Any], items: Sequence[Any]
    ) -> Iterator[tuple[Any, Any]]:
        """Yield ``(item, fn(item))``, or ``(item, exception)`` for a call that raised (or
        whose worker died), in the order the calls finish; stop everything left when the
        consumer stops (an exception, Ctrl-C)."""
        ...

    def close(self) -> None:
        """Release the workers (a Ray instance this executor started is shut down)."""
        ...


class SerialExecutor:
    """Every call in this process, one after the other (``--workers 1``)."""

    workers = 1
    shares_files = True

    def map_unordered(self, fn, items):
        for item in items:
            try:
                out = fn(item)
            except Exception as exc:  # noqa: BLE001 - handed to the caller, as a pool would
                out = exc
            yield item, out

    def close(self) -> None:
        pass


class PoolExecutor:
    """A pool of spawned worker processes on this machine, one thread each.

    Args:
        workers: worker processes, >= 1.
    """

    shares_files = True

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)

    def map_unordered(self, fn, items):
        ctx = multiprocessing.get_context("spawn")
        n = max(1, min(self.workers, len(items)))
        with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
            with one_thread_per_worker():  # spawned children inherit this environment
                if missing():  # a first run: every worker helps compile each kernel once
                    with tempfile.TemporaryDirectory() as claims:
                        for f in [pool.submit(build, claims) for _ in range(n)]:
                            f.result()
                futures = {pool.submit(fn, item): item for item in items}
            try:
                for f in as_completed(futures):
                    try:
                        out = f.result()
                    except BrokenProcessPool as exc:
                        raise SweepRunError(
                            f"a worker process died ({exc}); the runs so far are in "
                            "results.csv: rerun with the same --out to resume"
                        ) from None
                    except Exception as exc:  # noqa: BLE001 - e.g. a result that did not pickle
                        out = exc
                    yield futures[f], out
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise

    def close(self) -> None:
        pass


def make_executor(
    backend: str = "local", workers: int | None = None, ray_address: str | None = None
) -> Executor:
    """The executor of ``--backend`` / ``--workers`` / ``--ray-address``.

    Args:
        backend: ``"local"`` (this machine's cores) or ``"ray"``.
        workers: ``local``: worker processes (default: all cores; 1 runs in this process).
            ``ray`` without an address: the CPUs of the Ray instance started (default: all
            cores); with an address: at most this many runs at once (default: as many as the
            cluster schedules).
        ray_address: ``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"`` of a running Ray
            cluster; None starts a local Ray instance (``ray`` only).

    Raises:
        InvalidInputError: an unknown backend, workers < 1, an address without ``ray``, Ray
            not installed or an address that cannot be reached.
    """
    if backend not in BACKENDS:
        raise InvalidInputError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if workers is not None and int(workers) < 1:
        raise InvalidInputError(f"workers must be >= 1, got {workers}")
    if backend == "local":
        if ray_address is not None:
            raise InvalidInputError(
                f"--ray-address {ray_address} is given but the backend is 'local': add "
                "--backend ray to run on Ray, or drop --ray-address"
            )
        n = (os.cpu_count() or 1) if workers is None else int(workers)
        return SerialExecutor() if n == 1 else PoolExecutor(n)
    from ropewind.sweep.ray_backend import RayExecutor  # imports Ray itself, when it connects

    return RayExecutor(workers=workers, address=ray_address)
