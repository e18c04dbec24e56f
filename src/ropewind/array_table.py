"""Named tables of arrays: many float64 arrays passed to a compiled function as one argument.

numba's dispatcher unboxes each array argument of a call from Python: measured here, ~130 ns
per array (a call with 31 arrays costs 4.6 µs, with 4 arrays 1.0 µs, for the same nothing).
The path follower's step takes ~36 arrays from a dozen owners (Pinocchio's Data, the spline
table, the frames, the spool law, the filter, the supervisor) and runs 1000 times per second:
its arguments cost more than its arithmetic. :class:`ArrayTable` declares such a set once, by
name, ndim and memory order; :meth:`ArrayTable.bind` checks the arrays and gives a
:class:`BoundTable` whose ``addresses`` (one int64 array: address and shape per entry) is the
one argument; in compiled code :func:`table_c1`, :func:`table_c2`, :func:`table_c3`,
:func:`table_f2` and their read-only forms give the views back, at the cost of a load::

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
is in use, and refuses to be pickled (its addresses are this process's). The compiled views
own nothing and are not bounds-checked; they must not leave the kernel (returned to Python
they would say nothing of their owner).

This module is the bottom layer: it imports nothing of ropewind but the exceptions and the
layouts' name helper.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.core.imputils import impl_ret_untracked
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from ropewind.exceptions import InvalidInputError
from ropewind.layout import camel_identifier

__all__ = [
    "ArrayTable",
    "BoundTable",
    "KINDS",
    "table_c1",
    "table_c1r",
    "table_c2",
    "table_c2r",
    "table_c3",
    "table_f2",
    "table_f2r",
]

#: The kinds of entry: memory order ("C" row-major, "F" column-major), ndim, and "r" for a
#: read-only view (what a kernel must not write; the type numba sees for a read-only array,
#: so that the kernels it calls are compiled once for both callers).
KINDS = ("C1", "C1r", "C2", "C2r", "C3", "F2", "F2r")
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

    def __reduce__(self):
        # Addresses are this process's: a copy elsewhere (another process, a file) would point
        # into foreign memory. Refused, so that the mistake is an error, not a crash.
        raise TypeError(
            f"a BoundTable of {self.table.name!r} holds memory addresses of this process and "
            "cannot be pickled; bind the arrays again where they are used"
        )


class ArrayTable:
    """A declaration of named float64 arrays by kind: ``"C1"``, ``"C2"``, ``"C3"`` (C order, 1
    to 3 dimensions) or ``"F2"`` (Fortran order, 2 dimensions: Eigen's matrices in Pinocchio);
    with ``"r"`` (``"C1r"``, ``"C2r"``, ``"F2r"``) the compiled view is read-only. A kernel
    takes each entry with the accessor of its kind (``table_c2r`` for ``"C2r"``).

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
            order, ndim = kind[0], int(kind[1])  # "r" (read-only) is the view's, not checked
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


def _table_view(layout: str, ndim: int, readonly: bool):
    """The compiled accessor ``(tab, i) -> view`` of entries of one kind: it reads row ``i``
    of the bound table's addresses (address, extents) and makes the array view there.

    An intrinsic, not an ``njit`` function: it is generated into each kernel that uses it, so
    the accessors add nothing to the kernels compiled on a first run. Why not
    ``numba.carray``: its views are always writable, and a kernel also called from Python with
    a read-only array (Pinocchio's M, a spline table, a filter's matrices) would then be
    compiled twice, once per type."""
    view_type = types.Array(types.float64, ndim, layout, readonly=readonly)

    @intrinsic
    def view(typingctx, tab, i):  # pragma: no cover - compiled
        if not (
            isinstance(tab, types.Array) and tab.dtype == types.int64 and tab.ndim == 2
            and tab.layout == "C" and isinstance(i, types.Integer)
        ):  # fmt: skip
            raise TypingError("table view: (the int64 addresses of a BoundTable, int) expected")
        sig = view_type(tab, i)

        def codegen(context, builder, sig, args):
            tab_v, i_v = args
            row = make_array(sig.args[0])(context, builder, tab_v).data
            start = builder.mul(context.cast(builder, i_v, sig.args[1], types.intp),
                                context.get_constant(types.intp, _COLUMNS))  # fmt: skip

            def cell(k):
                at = builder.add(start, context.get_constant(types.intp, k))
                return builder.load(cgutils.gep_inbounds(builder, row, at))

            dims = [cell(1 + k) for k in range(ndim)]
            item = context.get_constant(types.intp, 8)
            strides, off = [], item
            for d in dims if layout == "F" else reversed(dims):
                strides.append(off)
                off = builder.mul(off, d)
            if layout == "C":
                strides.reverse()
            data = builder.inttoptr(cell(0), context.get_data_type(types.float64).as_pointer())
            ary = make_array(view_type)(context, builder)
            populate_array(ary, data=data, shape=dims, strides=strides, itemsize=item,
                           meminfo=None)  # fmt: skip
            return impl_ret_untracked(context, builder, view_type, ary._getvalue())

        return sig, codegen

    return view


#: Entry ``i`` (kind ``"C1"``) of a bound table's ``addresses``: a 1-D array view.
table_c1 = _table_view("C", 1, False)
#: Entry ``i`` (kind ``"C1r"``): a read-only 1-D array view.
table_c1r = _table_view("C", 1, True)
#: Entry ``i`` (kind ``"C2"``): a 2-D C-order array view.
table_c2 = _table_view("C", 2, False)
#: Entry ``i`` (kind ``"C2r"``): a read-only 2-D C-order array view.
table_c2r = _table_view("C", 2, True)
#: Entry ``i`` (kind ``"C3"``): a 3-D C-order array view.
table_c3 = _table_view("C", 3, False)
#: Entry ``i`` (kind ``"F2"``): a 2-D Fortran-order array view.
table_f2 = _table_view("F", 2, False)
#: Entry ``i`` (kind ``"F2r"``): a read-only 2-D Fortran-order array view.
table_f2r = _table_view("F", 2, True)
