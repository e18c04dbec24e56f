"""The Ray backend of a sweep (``ropewind sweep --backend ray``): the runs as Ray tasks, on a
local Ray instance or on a running cluster.

Ray is an optional extra (``pip install 'ropewind[ray]'``) imported here only when a
:class:`RayExecutor` is made. Each call is one remote task (one CPU) of the same function the
local pool calls; its argument is put into Ray's object store once (``ray.put``), and the
results are collected with ``ray.wait`` as they finish, so that the runner writes the rows,
shows progress and resumes exactly as with the local pool. A task that raises hands its
exception back; a task whose worker died (``WorkerCrashedError``, a node lost, ...) hands back
Ray's error; neither is retried (``max_retries = 0``: a run that kills its worker would kill the
next one too), and the sweep goes on.

The workers get the driver's ``NUMBA_CACHE_DIR`` and ``MPLBACKEND`` and one thread per pool
(:data:`ropewind.workers.THREAD_VARS`), so that the workers of one machine share the compiled
kernels (numba's ``cache=True`` files) instead of each compiling them: a local instance
inherits them from the environment it is started in, a cluster gets them through the job's
``runtime_env`` (``env_vars``). On a cluster of several machines every node needs ropewind (the
same version) and its dependencies installed; each node compiles once into its own cache. A
local instance's workers first compile the kernels missing from the cache together, each
kernel once (:func:`ropewind.kernel_cache.build`), as the local pool's do.
"""

from __future__ import annotations

import collections
import os
import socket
import tempfile
from collections.abc import Callable, Sequence
from typing import Any

from ropewind.exceptions import InvalidInputError
from ropewind.kernel_cache import build, missing
from ropewind.workers import THREAD_VARS, worker_environment

__all__ = ["INSTALL_HINT", "RayExecutor", "worker_env"]

INSTALL_HINT = "pip install 'ropewind[ray]'"
"""How to install the optional Ray dependency."""
#: Seconds to wait for a TCP connection to a ``HOST:PORT`` head before calling it unreachable
#: (Ray itself retries for minutes).
CONNECT_TIMEOUT_S = 10.0
#: Variables of the driver's environment handed on to the workers when set.
PASSED_VARS = ("NUMBA_CACHE_DIR", "MPLBACKEND")


def _ray():
    """The ``ray`` module, or bad input that says how to install it."""
    try:
        import ray
    except ImportError as exc:
        raise InvalidInputError(
            f"--backend ray needs the Ray package, which is not installed ({exc}): "
            f"{INSTALL_HINT}, or run with --backend local"
        ) from None
    return ray


def worker_env() -> dict[str, str]:
    """The environment variables every Ray worker of a sweep gets: this process's
    :data:`PASSED_VARS` (``MPLBACKEND`` defaults to ``Agg``) and one thread per pool."""
    env = {k: os.environ[k] for k in PASSED_VARS if os.environ.get(k)}
    env.setdefault("MPLBACKEND", "Agg")
    env.update(dict.fromkeys(THREAD_VARS, "1"))
    return env


def _unreachable(address: str, reason: str) -> InvalidInputError:
    return InvalidInputError(
        f"--ray-address {address}: cannot connect to a Ray cluster there ({reason}). Start "
        "one (`ray start --head` on the head node) and give its address as HOST:PORT (the "
        "GCS port, 6379 by default), ray://HOST:PORT (Ray Client, port 10001) or auto (the "
        "cluster started on this machine); or leave --ray-address out to start a local Ray "
        "instance"
    )


def _check_reachable(address: str) -> None:
    """A ``HOST:PORT`` or ``ray://HOST:PORT`` address must accept a TCP connection."""
    if address == "auto":
        return
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise InvalidInputError(
            f"--ray-address {address!r}: not an address; allowed: auto, HOST:PORT or "
            "ray://HOST:PORT"
        )
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise _unreachable(address, f"{type(exc).__name__}: {exc}") from None


class RayExecutor:
    """Runs calls as Ray tasks; connects (or starts a local instance) when made.

    Args:
        workers: without ``address``: the CPUs of the local instance started (default: all
            cores). With ``address``: at most this many tasks at once (default: all tasks are
            submitted and the cluster schedules them on its CPUs).
        address: ``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"`` of a running cluster,
            or None for a local instance (shut down again by :meth:`close`). If this process
            is already connected to Ray (``ray.init`` was called), that connection is used
            and left open (an address given must still be reachable).

    Raises:
        InvalidInputError: Ray is not installed, or the address cannot be reached (the
            message says which and Ray's reason).
    """

    shares_files = False

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        ray = self._ray = _ray()
        self._owned = False
        self._limit: int | None = None
        if address is not None:
            _check_reachable(address)
        if ray.is_initialized():
            pass
        elif address is None:
            n = (os.cpu_count() or 1) if workers is None else int(workers)
            # A local instance's raylet, and so its workers, inherit this environment; a job
            # runtime_env would cost ~6 s here (the workers started with the instance would
            # not match it, new ones would be started for the first tasks).
            with worker_environment(worker_env()):
                ray.init(num_cpus=n, **self._init_kwargs())
            self._owned = True
        else:
            try:
                runtime_env = {"env_vars": worker_env()}  # the nodes do not inherit it
                ray.init(address=address, runtime_env=runtime_env, **self._init_kwargs())
            except Exception as exc:  # noqa: BLE001 - Ray's reason, in one message
                raise _unreachable(address, f"{type(exc).__name__}: {exc}") from None
        if address is not None:
            self._limit = None if workers is None else int(workers)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = min(cpus, self._limit) if self._limit else cpus

    @staticmethod
    def _init_kwargs() -> dict[str, Any]:
        return {
            "include_dashboard": False,
            "log_to_driver": False,
            "configure_logging": False,
        }

    def map_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]):
        ray = self._ray
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        if self._owned and missing():
            # A local instance shares this machine's numba cache: its workers compile each
            # missing kernel once, together (a cluster's nodes each compile what they run).
            with tempfile.TemporaryDirectory() as claims:
                ray.get([remote.remote(build, claims) for _ in range(self.workers)])
        fn_ref = ray.put(fn)  # shipped once, not with every task
        pending: dict[Any, Any] = {}
        queue = collections.deque(items)
        limit = self._limit or len(queue)
        try:
            while queue or pending:
                while queue and len(pending) < limit:
                    item = queue.popleft()
                    pending[remote.remote(fn_ref, ray.put(item))] = item
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    item = pending.pop(ref)
                    try:
                        out = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:  # the call raised: its error
                        out = exc.cause if isinstance(exc.cause, BaseException) else exc
                    except ray.exceptions.RayError as exc:  # the worker died, a node lost, ...
                        out = exc
                    yield item, out
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False


def _call(fn: Callable[[Any], Any], item: Any) -> Any:
    """The remote task: one call (Ray resolves both object references before it runs)."""
    return fn(item)
