"""A monotonic clock that compiled code can read: the cycle time of a step timed inside a
compiled loop (``sim.lockstep``), on the clock Python's ``time.perf_counter`` reads on Linux.

numba has no clock of its own, and a ctypes function in a kernel keeps the kernel out of the
cache (its address is the process's). :func:`clock_ns` is an intrinsic that declares the C
library's ``clock_gettime`` by name, so the linker resolves it and the kernel is cached; one
reading costs ~30 ns (measured). :func:`monotonic` reads the same clock from Python.

This module is a bottom layer: it imports nothing of ropewind.
"""

from __future__ import annotations

import sys
import time

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["AVAILABLE", "clock_ns", "monotonic"]

#: The clock exists on this platform (POSIX ``clock_gettime`` with ``CLOCK_MONOTONIC``, 64-bit
#: ``timespec``): Linux and macOS on 64-bit machines; elsewhere the compiled loop that needs
#: it is not used.
AVAILABLE = hasattr(time, "CLOCK_MONOTONIC") and sys.platform != "win32" and sys.maxsize > 2**32
_MONOTONIC = getattr(time, "CLOCK_MONOTONIC", 1)


def monotonic() -> float:
    """The clock of :func:`clock_ns` from Python [s]."""
    return time.clock_gettime(_MONOTONIC)


@intrinsic
def clock_ns(typingctx):  # pragma: no cover - compiled
    """``clock_gettime(CLOCK_MONOTONIC)`` in nanoseconds (int64), in compiled code only."""
    sig = types.int64()

    def codegen(context, builder, sig, args):
        i64, i32 = ir.IntType(64), ir.IntType(32)
        timespec = ir.LiteralStructType([i64, i64])  # tv_sec, tv_nsec (64-bit POSIX)
        ts = cgutils.alloca_once(builder, timespec)
        fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
        builder.call(fn, [ir.Constant(i32, _MONOTONIC), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen
