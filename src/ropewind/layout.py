"""Named layouts of flat float64 buffers: one declaration gives sizes, offsets and views.

The compiled kernels keep their state in a few flat float64 buffers, because numba's dispatch
costs 55–130 ns per array argument (40 arrays would cost 2–5 µs per 1 kHz step; arrays of
many owners go as one table of addresses instead, :mod:`ropewind.array_table`). A :class:`Layout`
declares such a buffer once, as named fields with shapes; the shapes may depend on named
dimensions (:class:`Dim`, e.g. the number of joints n), polynomially up to degree 2 (m·n, m²)::

    n = Dim("n")
    STATE = Layout("plant state", dims=(n,), q=(n,), dq=(n,), work=(n + 1, 4, 3))
    buf = STATE.zeros(n=7)                 # size from the declaration
    v = STATE.views(buf, n=7)              # a NamedTuple of views: v.q, v.dq, v.work
    STATE.slices(n=7)["dq"]                # slice(7, 14)

In compiled code, :func:`field_view` gives the same views; its first argument is a field's
entry of :attr:`Layout.spec` (a module-level NamedTuple of int tuples, which numba reads as
compile-time constants, so the offsets fold to the arithmetic one would write by hand)::

    _S = STATE.spec

    @njit
    def kernel(buf):
        n = ...
        dq = field_view(buf, _S.dq, (n,))  # dims in the order of ``dims=``

A layout without dimensions gives plain int offsets (:meth:`Layout.offset`) for module-level
constants. A layout's total size is itself a polynomial (:attr:`Layout.size_expr`), so one
layout can hold another as a field.

This module is the bottom layer: it imports nothing of ropewind but the exceptions.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Mapping
from itertools import combinations_with_replacement
from typing import Any

import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

from ropewind.exceptions import InvalidInputError

__all__ = ["Dim", "Layout", "field_view", "field_offset", "camel_identifier"]

_MAX_DEGREE = 2  # the compiled evaluation (field_view) knows monomials up to degree 2


class Dim:
    """A polynomial with integer coefficients in named dimensions: a buffer dimension such
    as ``Dim("n")`` (joints), or an expression of them (``n + 1``, ``m * n``, ``9 * n``).

    Args:
        name: the dimension's name (a Python identifier); omit it to build an expression
            from ``terms``.
        terms: monomial (a sorted tuple of dimension names) → integer coefficient.
    """

    __slots__ = ("terms",)

    def __init__(self, name: str | None = None, terms: Mapping[tuple[str, ...], int] | None = None):
        if name is not None:
            if not name.isidentifier():
                raise InvalidInputError(f"a dimension's name must be an identifier, got {name!r}")
            terms = {(name,): 1}
        self.terms: dict[tuple[str, ...], int] = {k: v for k, v in (terms or {}).items() if v}

    @staticmethod
    def of(x: Dim | int) -> Dim:
        """``x`` as a :class:`Dim` (an int is a constant)."""
        if isinstance(x, Dim):
            return x
        if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
            return Dim(terms={(): int(x)})
        raise InvalidInputError(f"a shape entry must be an int or a Dim, got {x!r}")

    def __add__(self, other: Dim | int) -> Dim:
        t = dict(self.terms)
        for k, v in Dim.of(other).terms.items():
            t[k] = t.get(k, 0) + v
        return Dim(terms=t)

    __radd__ = __add__

    def __mul__(self, other: Dim | int) -> Dim:
        t: dict[tuple[str, ...], int] = {}
        for ka, va in self.terms.items():
            for kb, vb in Dim.of(other).terms.items():
                k = tuple(sorted(ka + kb))
                t[k] = t.get(k, 0) + va * vb
        return Dim(terms=t)

    __rmul__ = __mul__

    @property
    def names(self) -> set[str]:
        """The dimensions this expression depends on."""
        return {d for k in self.terms for d in k}

    @property
    def degree(self) -> int:
        return max((len(k) for k in self.terms), default=0)

    def __call__(self, values: Mapping[str, int]) -> int:
        """The value for the dimensions ``values`` (name → int)."""
        return sum(c * math.prod(values[d] for d in k) for k, c in self.terms.items())

    def __repr__(self) -> str:
        if not self.terms:
            return "0"
        parts = [
            "*".join(([str(c)] if c != 1 or not k else []) + list(k))
            for k, c in sorted(self.terms.items(), key=lambda kv: (len(kv[0]), kv[0]))
        ]
        return " + ".join(parts)


def _monomials(dims: tuple[str, ...]) -> list[tuple[str, ...]]:
    """The monomial basis of degree ≤ 2 in ``dims``, in the order :func:`field_view` uses:
    1, d₀, d₁, …, d₀d₀, d₀d₁, …, d₁d₁, … (matches ``_mono_values``)."""
    out: list[tuple[str, ...]] = [()]
    for deg in range(1, _MAX_DEGREE + 1):
        out += [tuple(sorted(c)) for c in combinations_with_replacement(dims, deg)]
    return out


def _mono_values(dims: tuple) -> tuple:
    """The values of :func:`_monomials` for dimension values ``dims`` (same order)."""
    out = [1]
    for deg in range(1, _MAX_DEGREE + 1):
        out += [math.prod(c) for c in combinations_with_replacement(dims, deg)]
    return tuple(out)


class Layout:
    """The declaration of a flat float64 buffer: named fields, each of a shape, in order.

    Args:
        name: what the buffer is (for error messages).
        dims: the dimensions the shapes may use (:class:`Dim`), in the order that the
            compiled :func:`field_view` takes their values.
        **fields: field name → shape, a tuple of ints and :class:`Dim` expressions
            (degree ≤ 2 in ``dims``). The fields lie one after the other in this order.

    Raises:
        InvalidInputError: a shape uses a dimension not in ``dims``, has degree > 2, or is
            not a tuple of ints and Dims; a field name is not an identifier.
    """

    def __init__(self, name: str, dims: tuple[Dim, ...] = (), **fields: tuple) -> None:
        self.name = name
        dim_names = []
        for d in dims:
            if not (isinstance(d, Dim) and d.degree == 1 and len(d.terms) == 1):
                raise InvalidInputError(f"layout {name!r}: dims must be plain Dim('x'), got {d!r}")
            dim_names.append(next(iter(d.terms))[0])
        self.dims: tuple[str, ...] = tuple(dim_names)
        self._fields: dict[str, tuple[Dim, ...]] = {}
        for fname, shape in fields.items():
            if not isinstance(shape, tuple) or not shape:
                raise InvalidInputError(
                    f"layout {name!r}, field {fname!r}: the shape must be a non-empty tuple, "
                    f"got {shape!r}"
                )
            sh = tuple(Dim.of(s) for s in shape)
            for s in sh:
                extra = s.names - set(self.dims)
                if extra:
                    raise InvalidInputError(
                        f"layout {name!r}, field {fname!r}: the shape uses {sorted(extra)}, "
                        f"not declared in dims={list(self.dims)}"
                    )
            self._fields[fname] = sh
        # Offsets and sizes as polynomials; sizes must stay within degree 2.
        self._offsets: dict[str, Dim] = {}
        o = Dim.of(0)
        for fname, sh in self._fields.items():
            size = math.prod(sh, start=Dim.of(1))
            if size.degree > _MAX_DEGREE:
                raise InvalidInputError(
                    f"layout {name!r}, field {fname!r}: size {size!r} has degree "
                    f"{size.degree}, at most {_MAX_DEGREE} is supported"
                )
            self._offsets[fname] = o
            o = o + size
        self.size_expr: Dim = o
        basis = _monomials(self.dims)
        type_name = camel_identifier(name)
        spec_type = namedtuple(f"{type_name}Spec", list(self._fields))  # type: ignore[misc]
        self._views_type = namedtuple(f"{type_name}Views", list(self._fields))  # type: ignore[misc]
        self.spec = spec_type(
            *(
                tuple(p.terms.get(b, 0) for p in (self._offsets[f], *sh) for b in basis)
                for f, sh in self._fields.items()
            )
        )

    @property
    def fields(self) -> tuple[str, ...]:
        """The field names, in buffer order."""
        return tuple(self._fields)

    def _values(self, dims: Mapping[str, int]) -> dict[str, int]:
        missing = set(self.dims) - set(dims)
        unknown = set(dims) - set(self.dims)
        if missing or unknown:
            raise InvalidInputError(
                f"layout {self.name!r} takes the dimensions {list(self.dims)}; "
                f"missing {sorted(missing)}, unknown {sorted(unknown)}"
            )
        for k, v in dims.items():
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0):
                raise InvalidInputError(
                    f"layout {self.name!r}: dimension {k} must be an int >= 0, got {v!r}"
                )
        return {k: int(v) for k, v in dims.items()}

    def size(self, **dims: int) -> int:
        """The number of float64 entries of the buffer for these dimensions."""
        return self.size_expr(self._values(dims))

    def shapes(self, **dims: int) -> dict[str, tuple[int, ...]]:
        """Field name → shape for these dimensions."""
        v = self._values(dims)
        return {f: tuple(s(v) for s in sh) for f, sh in self._fields.items()}

    def slices(self, **dims: int) -> dict[str, slice]:
        """Field name → slice of the flat buffer for these dimensions."""
        v = self._values(dims)
        out = {}
        for f, sh in self._fields.items():
            o = self._offsets[f](v)
            out[f] = slice(o, o + math.prod(s(v) for s in sh))
        return out

    def offset(self, field: str) -> int:
        """The offset of ``field`` in a layout without dimensions (for module-level constants)."""
        if self.dims:
            raise InvalidInputError(
                f"layout {self.name!r} depends on {list(self.dims)}: use slices(...) instead"
            )
        return self._offsets[self._field(field)]({})

    def _field(self, field: str) -> str:
        if field not in self._fields:
            raise InvalidInputError(
                f"layout {self.name!r} has no field {field!r}; fields: {list(self._fields)}"
            )
        return field

    def zeros(self, **dims: int) -> np.ndarray:
        """A new zero buffer of this layout."""
        return np.zeros(self.size(**dims))

    def views(self, buf: np.ndarray, **dims: int) -> Any:
        """A NamedTuple of views of ``buf``, one per field with its shape (writes go to ``buf``).

        Raises:
            InvalidInputError: ``buf`` is not a contiguous 1-D float64 array of the layout's size.
        """
        size = self.size(**dims)
        if not (
            isinstance(buf, np.ndarray)
            and buf.dtype == np.float64
            and buf.ndim == 1
            and buf.flags.c_contiguous
            and buf.shape[0] == size
        ):
            got = (
                f"{buf.dtype} array of shape {buf.shape}"
                if isinstance(buf, np.ndarray)
                else type(buf).__name__
            )
            raise InvalidInputError(
                f"layout {self.name!r} with {dims}: expected a contiguous float64 array of "
                f"shape ({size},), got {got}"
            )
        sl = self.slices(**dims)
        shapes = self.shapes(**dims)
        return self._views_type(*(buf[sl[f]].reshape(shapes[f]) for f in self._fields))

    def __repr__(self) -> str:
        body = ", ".join(f"{f}={sh!r}" for f, sh in self._fields.items())
        return f"Layout({self.name!r}, dims={self.dims}, {body})"


def camel_identifier(name: str) -> str:
    """``"path follower buffer"`` → ``"PathFollowerBuffer"``: a name's words as a Python
    identifier (for the NamedTuple types of a declaration)."""
    out = "".join(w.capitalize() for w in "".join(c if c.isalnum() else " " for c in name).split())
    return out if out.isidentifier() else "Layout" + out


def field_offset(spec: tuple, dims: tuple) -> int:
    """The offset of a field in its buffer (Python and numba-compiled code): for a scalar
    field, ``buf[field_offset(spec, dims)]`` reads it without making a view (a view costs a
    reference count update in compiled code; a few of them are measurable at 1 kHz).

    Args: as :func:`field_view`.
    """
    mono = _mono_values(tuple(dims))
    return sum(spec[j] * mono[j] for j in range(len(mono)))


@overload(field_offset, jit_options={"nogil": True})
def _field_offset_compiled(spec, dims):  # pragma: no cover - compiled
    """The compiled :func:`field_offset`, unrolled as :func:`_field_view_compiled`."""
    if not isinstance(spec, types.BaseTuple) or not isinstance(dims, types.BaseTuple):
        raise TypingError("field_offset(spec, dims): spec and dims must be tuples")
    mono = _mono_source(len(dims))
    terms = " + ".join(f"spec[{j}] * {mono[j]}" for j in range(len(mono)))
    ns: dict[str, Any] = {}
    exec(f"def impl(spec, dims):\n    return {terms}", ns)  # noqa: S102 - ints only
    return ns["impl"]


def _mono_source(k: int) -> list[str]:
    """The monomials of :func:`_monomials` for ``k`` dims as source (``dims[i]*dims[j]``)."""
    return ["1"] + [
        "*".join(f"dims[{i}]" for i in c)
        for deg in range(1, _MAX_DEGREE + 1)
        for c in combinations_with_replacement(range(k), deg)
    ]


def field_view(buf: np.ndarray, spec: tuple, dims: tuple) -> np.ndarray:
    """The view of one field of a flat buffer (Python and numba-compiled code).

    Args:
        buf: the buffer, contiguous float64, shape (layout size,).
        spec: the field's entry of :attr:`Layout.spec` (a module-level constant in kernels).
        dims: the dimension values, in the layout's ``dims`` order (``()`` for none).

    Not validated (compiled hot path): :meth:`Layout.views` checks the buffer's size.
    """
    mono = _mono_values(tuple(dims))
    b = len(mono)
    vals = [sum(spec[i + j] * mono[j] for j in range(b)) for i in range(0, len(spec), b)]
    start, shape = vals[0], tuple(vals[1:])
    view = buf[start : start + math.prod(shape)]
    return view if len(shape) == 1 else view.reshape(shape)


@overload(field_view, jit_options={"nogil": True})
def _field_view_compiled(buf, spec, dims):  # pragma: no cover - compiled
    """The compiled :func:`field_view`: the monomials and the dot products unrolled; with a
    constant ``spec`` they fold to the offset arithmetic one would write by hand."""
    if not isinstance(spec, types.BaseTuple) or not isinstance(dims, types.BaseTuple):
        raise TypingError("field_view(buf, spec, dims): spec and dims must be tuples")
    k = len(dims)
    b = len(_monomials(tuple(f"d{i}" for i in range(k))))
    ndim = len(spec) // b - 1
    if len(spec) != b * (ndim + 1) or ndim < 1:
        raise TypingError(f"field_view: spec of length {len(spec)} does not fit {k} dims")
    # The source of the implementation, unrolled for this (k, ndim): no loops, no tuples
    # built at run time. Monomials in the order of _monomials.
    mono = _mono_source(k)
    lines = ["def impl(buf, spec, dims):"]
    for r in range(ndim + 1):
        terms = " + ".join(f"spec[{r * b + j}] * {mono[j]}" for j in range(b))
        lines.append(f"    v{r} = {terms}")
    if ndim == 1:
        lines.append("    return buf[v0 : v0 + v1]")
    else:
        shape = ", ".join(f"v{r}" for r in range(1, ndim + 1))
        lines.append(f"    return _c_view(buf, v0, ({shape},))")
    ns: dict[str, Any] = {"_c_view": _c_view}
    exec("\n".join(lines), ns)  # noqa: S102 - source built above from ints only
    return ns["impl"]


@intrinsic
def _c_view(typingctx, buf, start, shape):  # pragma: no cover - compiled
    """A C-contiguous view of ``shape`` (a tuple of ints) from element ``start`` of the 1-D
    contiguous ``buf``, sharing its memory (and its reference count, as a slice does).

    Why not ``buf[a:b].reshape(shape)``: numba's reshape calls a C helper that costs ~33 ns
    per call, a slice costs nothing; with ~20 views per 1 kHz step that is measurable. No
    bounds check: :meth:`Layout.views` checks the buffer's size where it is made.
    """
    if not (isinstance(buf, types.Array) and buf.ndim == 1 and buf.layout == "C"):
        raise TypingError("field_view: the buffer must be a contiguous 1-D array")
    ndim = len(shape)
    view_type = types.Array(buf.dtype, ndim, "C")
    sig = view_type(buf, start, shape)

    def codegen(context, builder, sig, args):
        buf_v, start_v, shape_v = args
        src = make_array(sig.args[0])(context, builder, buf_v)
        dst = make_array(view_type)(context, builder)
        item = context.get_abi_sizeof(context.get_data_type(buf.dtype))
        itemsize = context.get_constant(types.intp, item)
        dims = cgutils.unpack_tuple(builder, shape_v, ndim)
        strides = [itemsize]  # C order: the last axis is contiguous
        for d in reversed(dims[1:]):
            strides.insert(0, builder.mul(strides[0], d))
        data = cgutils.gep_inbounds(builder, src.data, start_v)
        populate_array(dst, data=data, shape=dims, strides=strides, itemsize=itemsize,
                       meminfo=src.meminfo, parent=src.parent)  # fmt: skip
        return impl_ret_borrowed(context, builder, view_type, dst._getvalue())

    return sig, codegen
