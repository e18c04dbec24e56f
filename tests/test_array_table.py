"""Named tables of arrays (array_table.py): the checks at binding, and the compiled views read
and write the arrays themselves."""

import gc

import numpy as np
import pytest
from numba import njit

from ropewind.array_table import (
    ArrayTable,
    table_c1,
    table_c1r,
    table_c2,
    table_c2r,
    table_c3,
    table_f2,
    table_f2r,
)
from ropewind.exceptions import InvalidInputError

TABLE = ArrayTable("test arrays", v="C1", A="C2", K="C3", M="F2")
_I = TABLE.index
READ_ONLY = ArrayTable("read-only arrays", a="C1r", B="C2r", M="F2r")
_R = READ_ONLY.index


@njit(cache=True)
def _touch(tab):
    """Read one element of each view and write one: v[0] += A[1, 2] + K[1, 2, 3] + M[2, 1]."""
    v, A = table_c1(tab, _I.v), table_c2(tab, _I.A)
    K, M = table_c3(tab, _I.K), table_f2(tab, _I.M)
    s = A[1, 2] + K[1, 2, 3] + M[2, 1]
    v[0] += s
    M[0, 1] = -1.0
    return s, v.shape[0], A.shape[1], K.shape[2], M.shape[0]


def _arrays():
    return dict(
        v=np.zeros(5), A=np.arange(12.0).reshape(3, 4), K=np.arange(60.0).reshape(3, 4, 5),
        M=np.asfortranarray(np.arange(12.0).reshape(4, 3)),
    )  # fmt: skip


def test_the_views_are_the_arrays():
    a = _arrays()
    bound = TABLE.bind(**a)
    s, nv, na, nk, nm = _touch(bound.addresses)
    assert s == a["A"][1, 2] + a["K"][1, 2, 3] + a["M"][2, 1]
    assert (nv, na, nk, nm) == (5, 4, 5, 4)  # the shapes come through
    assert a["v"][0] == s  # written in place
    assert a["M"][0, 1] == -1.0  # Fortran order: (0, 1) is the element of that index
    assert list(_I) == [0, 1, 2, 3] and TABLE.index._fields == ("v", "A", "K", "M")


def test_the_table_keeps_its_arrays_alive():
    bound = TABLE.bind(**_arrays())  # no other reference to the arrays
    gc.collect()
    _touch(bound.addresses)
    _touch(bound.addresses)
    assert bound.arrays[0][0] == 2 * (6.0 + 33.0 + 7.0)


@pytest.mark.parametrize(
    "change, words",
    [
        (dict(v=np.zeros(5, dtype=np.float32)), ["'v'", "float32"]),
        (dict(A=np.zeros(12)), ["'A'", "C2", "ndim 1"]),
        (dict(A=np.zeros((4, 3)).T), ["'A'", "C-contiguous False"]),  # F order where C is due
        (dict(M=np.zeros((4, 3))), ["'M'", "F2", "F-contiguous False"]),
        (dict(K=np.zeros((3, 4, 10))[:, :, ::2]), ["'K'", "C3"]),  # strided
        (dict(v=[0.0, 1.0]), ["'v'", "list"]),
    ],
)
def test_bind_rejects_an_array_of_another_kind(change, words):
    a = _arrays()
    a.update(change)
    with pytest.raises(InvalidInputError) as e:
        TABLE.bind(**a)
    for w in words:
        assert w in str(e.value)


def test_bind_names_missing_and_unknown_entries():
    a = _arrays()
    del a["K"]
    a["extra"] = np.zeros(2)
    with pytest.raises(InvalidInputError, match=r"missing \['K'\], unknown \['extra'\]"):
        TABLE.bind(**a)


def test_a_declaration_with_an_unknown_kind_is_refused():
    with pytest.raises(InvalidInputError, match=r"'q' has kind 'C4'"):
        ArrayTable("bad", q="C4")
    with pytest.raises(InvalidInputError, match="no entries"):
        ArrayTable("empty")


def test_a_bound_table_is_not_pickled():
    """Its addresses mean nothing in another process: pickling is refused with a reason."""
    import pickle

    with pytest.raises(TypeError, match="memory addresses of this process"):
        pickle.dumps(TABLE.bind(**_arrays()))


@njit(cache=True)
def _read(tab):
    a, B, M = table_c1r(tab, _R.a), table_c2r(tab, _R.B), table_f2r(tab, _R.M)
    return a[1] + B[1, 0] + M[0, 1]


@njit
def _b10(x):
    return x[1, 0]


@njit
def _b10_via_table(tab):
    return _b10(table_c2r(tab, _R.B))


def test_read_only_views_have_the_read_only_type():
    """The "r" kinds give read-only views: a kernel called from Python with a read-only array
    and from a table's view gets one type (compiled once), and reads the same values."""
    a = np.arange(3.0)
    B = np.arange(6.0).reshape(3, 2)
    B.setflags(write=False)
    M = np.asfortranarray(np.arange(6.0).reshape(2, 3))
    bound = READ_ONLY.bind(a=a, B=B, M=M)
    assert _read(bound.addresses) == a[1] + B[1, 0] + M[0, 1]
    assert _b10(B) == _b10_via_table(bound.addresses) == B[1, 0]
    assert len(_b10.signatures) == 1  # a writable view would have compiled a second one
