"""Named tables of arrays: many float64 arrays passed to a compiled function as one argument.

numba's dispatcher unboxes each array argument of a call from Python: measured here, ~130 ns
per array (a call with 31 arrays costs 4.6 µs, with 4 arrays 1.0 µs, for the same nothing).
The path follower's step takes ~36 arrays from a dozen owners (Pinocchio's Data, the spline
table, the frames, the spool law, the filter, the supervisor) and runs 1000 times per second:
its arguments cost more than its arithmetic. :class:`ArrayTable` declares such a set once, by
name, ndim and memory order; :meth:`ArrayTable.bind` checks the arrays and gives a
:class:`BoundTable` whose ``addresses`` (one int64 array: address and shape per entry) is the
one argument; in compiled code :func:`table_c1`, :func:`table_c2`, :func:`table_c3` and
:func:`table_f2` give the views back, at the cost of a load::

    ARRAYS = ArrayTable("plant arrays", q="C1", inertia="C3", M="F2")
    _A = ARRAYS.index                       # a NamedTuple of ints, module level

    @njit
    def kernel(tab):
        q = table_c1(tab, _A.q)
        M = table_f2(tab, _A.M)

    bound = ARRAYS.bind(q=q, inertia=inertia, M=data.M)
    kernel(bound.addresses)

The arrays stay where they are, owned by their objects, and are updated in place as before
(the owners already keep them for their lifetime: every kernel call passed the same objects).
A :class:`BoundTable` holds a reference to each array, so that none is freed while its address
is in use. The compiled views own nothing and are not bounds-checked; they must not leave the
kernel (returned to Python they would outlive nothing, but say nothing of their owner either).

This module is the bottom layer: it imports nothing of ropewind but the exceptions and the
layouts' name helper.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np
from numba import carray, farray, njit, types
from numba.core.errors import TypingError
from numba.extending import intrinsic

from ropewind.exceptions import InvalidInputError
from ropewind.layout import camel_identifier

__all__ = ["ArrayTable", "BoundTable", "table_c1", "table_c2", "table_c3", "table_f2"]

#: The kinds of entry: memory order ("C" row-major, "F" column-major) and ndim.
KINDS = ("C1", "C2", "C3", "F2")
_COLUMNS = 4  # address, then up to three extents


class BoundTable:
    """The arrays of an :class:`ArrayTable`, checked, and their addresses.

    Attributes:
        table: the declaration.
        arrays: the arrays, in the declaration's order (references: they stay alive).
        addresses: int64 (entries, 4): per entry its data address and its shape (padded
            with 1), the argument of the compiled function.
    """

    def __init__(self, table: ArrayTable, arrays: tuple[np.ndarray, ...]) -> None:
        self.table = table
        self.arrays = arrays
        self.addresses = np.ones((len(arrays), _COLUMNS), dtype=np.int64)
        for i, a in enumerate(arrays):
            self.addresses[i, 0] = a.ctypes.data
            self.addresses[i, 1 : 1 + a.ndim] = a.shape


class ArrayTable:
    """A declaration of named float64 arrays by kind: ``"C1"``, ``"C2"``, ``"C3"`` (C order, 1
    to 3 dimensions) or ``"F2"`` (Fortran order, 2 dimensions: Eigen's matrices in Pinocchio).

    Args:
        name: what the table is for (in error messages).
        **entries: name → kind, in the order of the table.
    """

    def __init__(self, name: str, **entries: str) -> None:
        if not entries:
            raise InvalidInputError(f"ArrayTable {name!r}: no entries")
        for key, kind in entries.items():
            if kind not in KINDS:
                raise InvalidInputError(
                    f"ArrayTable {name!r}: entry {key!r} has kind {kind!r}; allowed: {KINDS}"
                )
        self.name = name
        self.entries = dict(entries)
        #: The position of each entry, a NamedTuple of ints (module-level constant in kernels).
        index_type = namedtuple(f"{camel_identifier(name)}Index", list(entries))  # type: ignore[misc]
        self.index: Any = index_type(*range(len(entries)))

    def bind(self, **arrays: np.ndarray) -> BoundTable:
        """The table of these arrays, checked: each entry given once, float64, of its ndim and
        contiguous in its order.

        Raises:
            InvalidInputError: an entry missing or unknown, or an array of another dtype,
                ndim or memory layout (which one, what it is, what the entry allows).
        """
        missing = [k for k in self.entries if k not in arrays]
        extra = [k for k in arrays if k not in self.entries]
        if missing or extra:
            raise InvalidInputError(
                f"ArrayTable {self.name!r}: missing {missing}, unknown {extra}; "
                f"the entries are {list(self.entries)}"
            )
        out = []
        for key, kind in self.entries.items():
            a = arrays[key]
            order, ndim = kind[0], int(kind[1])
            contiguous = isinstance(a, np.ndarray) and (
                a.flags.c_contiguous if order == "C" else a.flags.f_contiguous
            )
            if not (contiguous and a.dtype == np.float64 and a.ndim == ndim):
                got = (
                    f"{a.dtype} ndim {a.ndim}, C-contiguous {a.flags.c_contiguous}, "
                    f"F-contiguous {a.flags.f_contiguous}"
                    if isinstance(a, np.ndarray)
                    else type(a).__name__
                )
                raise InvalidInputError(
                    f"ArrayTable {self.name!r}: entry {key!r} must be a float64 array of "
                    f"kind {kind} ({ndim}-D, {order}-contiguous); got {got}"
                )
            out.append(a)
        return BoundTable(self, tuple(out))

    def __repr__(self) -> str:
        return f"ArrayTable({self.name!r}, {self.entries})"


@intrinsic
def _float64_ptr(typingctx, address):  # pragma: no cover - compiled
    """The int64 ``address`` as a float64 pointer (for numba.carray / farray)."""
    if not isinstance(address, types.Integer):
        raise TypingError("_float64_ptr: the address must be an integer")
    ptr = types.CPointer(types.float64)
    sig = ptr(address)

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return sig, codegen


@njit(cache=True, nogil=True)
def table_c1(tab, i):  # pragma: no cover - compiled
    """Entry ``i`` of a bound table's ``addresses``: a 1-D C array view."""
    return carray(_float64_ptr(tab[i, 0]), (tab[i, 1],))


@njit(cache=True, nogil=True)
def table_c2(tab, i):  # pragma: no cover - compiled
    """Entry ``i``: a 2-D C-order array view."""
    return carray(_float64_ptr(tab[i, 0]), (tab[i, 1], tab[i, 2]))


@njit(cache=True, nogil=True)
def table_c3(tab, i):  # pragma: no cover - compiled
    """Entry ``i``: a 3-D C-order array view."""
    return carray(_float64_ptr(tab[i, 0]), (tab[i, 1], tab[i, 2], tab[i, 3]))


@njit(cache=True, nogil=True)
def table_f2(tab, i):  # pragma: no cover - compiled
    """Entry ``i``: a 2-D Fortran-order array view."""
    return farray(_float64_ptr(tab[i, 0]), (tab[i, 1], tab[i, 2]))
