"""The compiled kernels a run needs: compiled once, ahead of the run, by all its workers.

ropewind's hot paths are numba kernels cached on disk (``cache=True``). On a fresh clone none is
cached: the first ``ropewind run`` compiles about a minute of kernels (one core's time), and
each of its frame workers used to compile all of them side by side, the same work twice.

Here every kernel of the main job is a task of a build: ``kernels.json`` lists each kernel
with its argument types and the kernels it calls (recorded from the main job by
``python tools/record_kernels.py``, on an empty cache). The workers of a run whose cache lacks
some of them build them together before the run starts (:func:`build`): each takes the next
task whose callees are all in the cache, claims it with a file in a folder they share, and
compiles it; numba then loads those callees from the cache instead of compiling them again.
So each kernel is compiled by one process, and the two cores compile side by side.

Nothing here can make a result wrong: numba's own cache check (its index, keyed by the
function's bytecode and the machine) decides what is cached, a kernel missing from the list
is compiled when first called, and a stale list only costs time. ``tests/test_kernel_cache.py``
checks that the list holds what a run calls.
"""

from __future__ import annotations

import importlib
import json
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "MANIFEST_PATH",
    "Recorder",
    "Task",
    "build",
    "decode_type",
    "encode_type",
    "load_manifest",
    "missing",
    "write_manifest",
]

MANIFEST_PATH = Path(__file__).with_name("kernels.json")
"""The kernels of the main job (``ropewind run`` of the default scenario, both frames)."""

_STALE = "stale"  # what a claim file holds once its task was found stale

PATIENCE_S = 300.0
"""How long a worker waits for a kernel another worker claimed before compiling it itself
(that worker may have died) [s]."""


@dataclass(frozen=True)
class Task:
    """One kernel with one signature.

    Attributes:
        module: the module that defines it, e.g. ``"ropewind.robot.chain"``.
        name: its name in the module.
        args: the encoded argument types (:func:`encode_type`).
        own_s: its compile time when recorded, its callees' not included [s] (a figure of
            the recording machine, for the docs and the order; not a promise).
        deps: the indices of the tasks it calls (earlier in the list), directly or not.
    """

    module: str
    name: str
    args: tuple
    own_s: float = 0.0
    deps: tuple[int, ...] = ()

    def dispatcher(self):
        """The numba dispatcher (imports the module)."""
        return getattr(importlib.import_module(self.module), self.name)

    def signature(self) -> tuple:
        """The argument types as numba types."""
        return tuple(decode_type(a) for a in self.args)

    def key(self) -> str:
        """A file name that names this task (for the claims)."""
        import hashlib

        h = hashlib.sha1(json.dumps(self.args).encode()).hexdigest()[:12]
        return f"{self.module}.{self.name}.{h}"


# ------------------------------------------------------------------------ types <-> JSON
def encode_type(t) -> object:
    """A numba type as JSON: a scalar by name (``"float64"``), an array as ``["array", dtype,
    ndim, layout, readonly]``, a tuple as ``["tuple", [...]]``.

    Raises:
        TypeError: a type these forms do not cover (a literal, a record, ...): such a
            kernel is not listed; it is compiled within its callers.
    """
    from numba.core import types

    if isinstance(t, types.Literal):  # before the scalars: Literal[int] is an Integer
        raise TypeError(f"literal type {t} is not listed")
    if isinstance(t, types.Array):
        if not t.aligned:
            raise TypeError(f"unaligned array {t} is not listed")
        return ["array", encode_type(t.dtype), t.ndim, t.layout, not t.mutable]
    if isinstance(t, types.BaseTuple):
        return ["tuple", [encode_type(x) for x in t.types]]
    if isinstance(t, (types.Integer, types.Float, types.Boolean, types.Complex)):
        return str(t)
    raise TypeError(f"type {t} ({type(t).__name__}) is not listed")


def decode_type(obj):
    """The numba type of :func:`encode_type`'s JSON form.

    Raises:
        ValueError: not such a form.
    """
    from numba.core import types

    if isinstance(obj, str):
        t = getattr(types, obj, None)
        if not isinstance(t, types.Type):
            raise ValueError(f"unknown scalar type {obj!r}")
        return t
    kind = obj[0] if isinstance(obj, list) and obj else None
    if kind == "array" and len(obj) == 5:
        _, dtype, ndim, layout, readonly = obj
        return types.Array(decode_type(dtype), int(ndim), str(layout), readonly=bool(readonly))
    if kind == "tuple" and len(obj) == 2:
        return types.BaseTuple.from_types([decode_type(x) for x in obj[1]])
    raise ValueError(f"unknown type form {obj!r}")


# ------------------------------------------------------------------------ the list
def load_manifest(path: str | Path = MANIFEST_PATH) -> list[Task]:
    """The listed tasks, callees before their callers."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    return [
        Task(
            t["module"],
            t["name"],
            tuple(t["args"]),
            float(t.get("own_s", 0.0)),
            tuple(int(d) for d in t.get("deps", ())),
        )  # fmt: skip
        for t in data["tasks"]
    ]


def write_manifest(tasks: Iterable[Task], path: str | Path = MANIFEST_PATH) -> None:
    """Write the tasks (JSON, a task per line for readable diffs)."""
    lines = [
        json.dumps(
            {
                "module": t.module,
                "name": t.name,
                "own_s": round(t.own_s, 2),
                "deps": list(t.deps),
                "args": list(t.args),
            },
            separators=(",", ":"),
        )  # fmt: skip
        for t in tasks
    ]
    text = (
        '{"about": "kernels compiled ahead of a run; written by python tools/record_kernels.py",\n'
        ' "tasks": [\n  ' + ",\n  ".join(lines) + "\n]}\n"
    )
    Path(path).write_text(text, encoding="utf-8")


def _is_cached(task: Task) -> bool:
    """Whether numba's on-disk cache holds ``task`` for this machine and this source.

    Reads the kernel's cache index the way numba's own lookup does (same key: signature,
    machine, bytecode hash); any doubt counts as missing (compiling it is then a load).
    """
    try:
        disp = task.dispatcher()
        cache = disp._cache  # numba's FunctionCache of a cache=True kernel
        key = cache._index_key(task.signature(), disp.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - an internal of numba changed: build it, safely
        return False


def missing(tasks: Sequence[Task] | None = None) -> list[int]:
    """The indices of the tasks (default: the list's) not in the on-disk cache."""
    tasks = load_manifest() if tasks is None else tasks
    return [i for i, t in enumerate(tasks) if not _is_cached(t)]


# ------------------------------------------------------------------------ the build
def build(claims_dir: str | Path, tasks: Sequence[Task] | None = None,
          patience_s: float = PATIENCE_S) -> dict[str, float]:  # fmt: skip
    """Compile the missing tasks together with the other workers given the same folder.

    Each worker calls this once (a pool task). It takes the next task that is neither cached
    nor claimed and whose callees are all cached, claims it (a file created exclusively in
    ``claims_dir``) and compiles it; the next is the one with the longest chain of recorded
    compile time above it (list scheduling by critical path: on the main job's list, two
    workers then need about half the time of one, where the list's own order needed 0.59,
    by the recorded times). When every remaining task waits for another worker's, it waits
    for them (polling the cache); a claim older than ``patience_s`` is taken over. Returns
    when every task is cached.

    Args:
        claims_dir: an existing folder shared by the workers of one build (empty at first).
        tasks: the tasks (default: the list).
        patience_s: how long to wait for another worker's claim [s].

    Returns:
        ``{"compiled": n, "compile_s": s, "wait_s": s}`` of this worker.
    """
    tasks = load_manifest() if tasks is None else list(tasks)
    claims = Path(claims_dir)
    # A listed kernel that is gone (renamed, removed) has nothing to build: done for every
    # worker at once, so that none waits for it (or for its callers) to appear in the cache.
    done = {i for i, t in enumerate(tasks) if _gone(t) or _is_cached(t)}
    rank = _critical_path(tasks)
    todo = sorted((i for i in range(len(tasks)) if i not in done), key=lambda i: -rank[i])
    n_compiled, t_compile, t_wait = 0, 0.0, 0.0

    def ready(i: int) -> bool:  # cached (or found stale) by the worker that claimed it
        if i not in done and (_is_cached(tasks[i]) or _stale_mark(claims / tasks[i].key())):
            done.add(i)
        return i in done

    while todo:
        progressed = False
        for i in list(todo):
            if i in done:
                todo.remove(i)
                progressed = True
                continue
            if not all(d >= len(tasks) or d in done or ready(d) for d in tasks[i].deps):
                continue
            if not _claim(claims / tasks[i].key(), patience_s):  # another worker's
                if ready(i):
                    todo.remove(i)
                    progressed = True
                continue
            t0 = time.perf_counter()
            if not _compile(tasks[i]):  # a stale entry: tell the other workers not to wait
                (claims / tasks[i].key()).write_text(_STALE, encoding="utf-8")
            t_compile += time.perf_counter() - t0
            n_compiled += 1
            done.add(i)  # numba saved it before compile returned
            todo.remove(i)
            progressed = True
            break  # back to the front: its callers may be ready now
        if todo and not progressed:
            t0 = time.perf_counter()
            time.sleep(0.05)  # another worker compiles what the rest waits for
            t_wait += time.perf_counter() - t0
    return {"compiled": n_compiled, "compile_s": t_compile, "wait_s": t_wait}


def _critical_path(tasks: Sequence[Task]) -> list[float]:
    """Per task: its own recorded time plus the longest chain of its callers' [s]."""
    users: list[list[int]] = [[] for _ in tasks]
    for i, t in enumerate(tasks):
        for d in t.deps:
            if d < len(tasks):
                users[d].append(i)
    rank = [0.0] * len(tasks)
    for i in reversed(range(len(tasks))):  # callers come after their callees
        rank[i] = tasks[i].own_s + max((rank[u] for u in users[i]), default=0.0)
    return rank


def _claim(path: Path, patience_s: float) -> bool:
    """Claim a task: create ``path`` exclusively; or take over a claim older than patience."""
    try:
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        return True
    except FileExistsError:
        try:
            return time.time() - path.stat().st_mtime > patience_s
        except OSError:
            return False


def _gone(task: Task) -> bool:
    """The task's kernel or one of its argument types no longer exists (a stale entry)."""
    try:
        task.dispatcher()
        task.signature()
    except (ImportError, AttributeError, ValueError):
        return True
    return False


def _stale_mark(path: Path) -> bool:
    """The claim file at ``path`` says its task could not be compiled (a stale entry)."""
    try:
        return path.read_text(encoding="utf-8") == _STALE
    except OSError:
        return False


def _compile(task: Task) -> bool:
    """Compile (or load) one task in this process; False for a stale entry: its kernel gone,
    or its recorded signature no longer the kernel's (e.g. an argument added). Such a kernel
    is compiled at its first call instead, as without the list."""
    if _gone(task):
        return False
    disp = task.dispatcher()
    if not hasattr(disp, "compile"):
        return False
    try:
        disp.compile(task.signature())
    except Exception:  # noqa: BLE001 - numba's typing errors have no one base class
        return False
    return True


# ------------------------------------------------------------------------ recording
class Recorder:
    """Records every ropewind kernel compiled while it is installed (a context manager), in
    the order compiled (callees first), with its own compile time and the kernels it links.

    Install it on an empty cache to see every kernel (a cached kernel is loaded, not
    compiled, and its callees are not seen). A kernel whose argument types
    :func:`encode_type` cannot write is left out: it is compiled within its callers.
    """

    def __init__(self) -> None:
        self._stack: list[list[float]] = []  # [start, time of the compiles within]
        self._seen: list[tuple] = []  # (module, name, args, own_s, library, linked libraries)

    def __enter__(self) -> Recorder:
        from numba.core import event

        rec = self

        class _Listener(event.Listener):
            def on_start(self, ev):
                rec._stack.append([time.perf_counter(), 0.0])

            def on_end(self, ev):
                t0, inner = rec._stack.pop()
                dt = time.perf_counter() - t0
                if rec._stack:
                    rec._stack[-1][1] += dt
                disp = ev.data.get("dispatcher")
                if disp is not None:
                    rec._compiled(disp, tuple(ev.data["args"]), dt - inner)

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)

    def _compiled(self, disp, args: tuple, own: float) -> None:
        ov = disp.overloads.get(args)  # None if the compile failed
        lib = getattr(ov, "library", None)
        if lib is None:
            return
        linked = []
        todo, seen = list(getattr(lib, "_linking_libraries", ())), set()
        while todo:  # every library it links, transitively
            x = todo.pop()
            if id(x) not in seen:
                seen.add(id(x))
                linked.append(x)
                todo += getattr(x, "_linking_libraries", ())
        mod, name = str(disp.py_func.__module__), disp.py_func.__name__
        self._seen.append((mod, name, args, own, lib, linked, disp))

    def tasks(self) -> list[Task]:
        """The recorded kernels as tasks, callees first."""
        out: list[Task] = []
        index_of_lib: dict[int, int] = {}
        for mod, name, args, own, lib, linked, disp in self._seen:
            if not mod.startswith("ropewind.") or not _cached(disp):
                continue
            if getattr(importlib.import_module(mod), name, None) is not disp:
                continue  # not reachable by name: compiled within its callers
            try:
                enc = tuple(encode_type(a) for a in args)
            except TypeError:
                continue
            deps = sorted({index_of_lib[id(x)] for x in linked if id(x) in index_of_lib})
            index_of_lib[id(lib)] = len(out)
            out.append(Task(mod, name, enc, own, tuple(deps)))
        return out


def _cached(disp) -> bool:
    """Whether ``disp`` is a ``cache=True`` kernel."""
    from numba.core.caching import NullCache

    return not isinstance(getattr(disp, "_cache", NullCache()), NullCache)
