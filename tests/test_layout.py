"""Named buffer layouts (ropewind.layout): sizes, offsets and views follow from one declaration,
the same in Python and in compiled code, with clear errors for a bad declaration or buffer."""

import numpy as np
import pytest
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.layout import Dim, Layout, field_offset, field_view

n = Dim("n")
m = Dim("m")
# Two dimensions, a degree-2 field (m·n, m²), an affine one (n + 1) and a fixed one.
LAY = Layout("test buffer", dims=(m, n), a=(m, n), b=(n + 1, 4, 3), c=(m, m), d=(5,))
_S = LAY.spec
FIXED = Layout("fixed", G=(8, 3), B=(3,), flag=(1,))
_FIXED_FLAG = FIXED.spec.flag  # numba reads module-level tuples, not a Layout's attributes


@njit(cache=False)
def _compiled_views(buf, mm, nn):
    dims = (mm, nn)
    return (
        field_view(buf, _S.a, dims),
        field_view(buf, _S.b, dims),
        field_view(buf, _S.c, dims),
        field_view(buf, _S.d, dims),
    )


def _by_hand(mm, nn):
    """The offsets written by hand, as the kernels did before the declaration."""
    o_b = mm * nn
    o_c = o_b + 12 * (nn + 1)
    o_d = o_c + mm * mm
    return {"a": slice(0, o_b), "b": slice(o_b, o_c), "c": slice(o_c, o_d),
            "d": slice(o_d, o_d + 5)}  # fmt: skip


@pytest.mark.parametrize(("mm", "nn"), [(5, 7), (6, 7), (3, 2), (1, 1)])
def test_sizes_offsets_and_views_follow_from_the_declaration(mm, nn):
    assert LAY.size(m=mm, n=nn) == mm * nn + 12 * (nn + 1) + mm * mm + 5
    assert LAY.slices(m=mm, n=nn) == _by_hand(mm, nn)
    assert LAY.shapes(m=mm, n=nn) == {"a": (mm, nn), "b": (nn + 1, 4, 3), "c": (mm, mm),
                                      "d": (5,)}  # fmt: skip
    buf = np.arange(LAY.size(m=mm, n=nn), dtype=float)
    v = LAY.views(buf, m=mm, n=nn)
    for name, sl in _by_hand(mm, nn).items():
        view = getattr(v, name)
        np.testing.assert_array_equal(view.ravel(), buf[sl])
        assert np.shares_memory(view, buf)
    v.b[...] = -1.0  # a write through a view lands in the buffer
    assert np.all(buf[_by_hand(mm, nn)["b"]] == -1.0)


@pytest.mark.parametrize(("mm", "nn"), [(5, 7), (6, 7), (3, 2)])
def test_compiled_and_python_field_view_agree(mm, nn):
    buf = np.arange(LAY.size(m=mm, n=nn), dtype=float)
    v = LAY.views(buf, m=mm, n=nn)
    for name, got in zip(LAY.fields, _compiled_views(buf, mm, nn), strict=True):
        want = getattr(v, name)
        assert got.shape == want.shape
        assert got.strides == want.strides and got.flags.c_contiguous
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(field_view(buf, getattr(_S, name), (mm, nn)), want)
        assert np.shares_memory(got, buf)


@njit(cache=False)
def _compiled_offsets(mm, nn):
    dims = (mm, nn)
    return (field_offset(_S.a, dims), field_offset(_S.b, dims), field_offset(_S.c, dims),
            field_offset(_S.d, dims), field_offset(_FIXED_FLAG, ()))  # fmt: skip


@pytest.mark.parametrize(("mm", "nn"), [(5, 7), (3, 2)])
def test_field_offset_is_the_start_of_the_field(mm, nn):
    want = [sl.start for sl in LAY.slices(m=mm, n=nn).values()] + [FIXED.offset("flag")]
    assert list(_compiled_offsets(mm, nn)) == want
    assert [field_offset(getattr(_S, f), (mm, nn)) for f in LAY.fields] == want[:-1]


def test_a_layout_without_dimensions_gives_int_offsets_and_can_be_nested():
    assert [FIXED.offset(f) for f in FIXED.fields] == [0, 24, 27]
    assert FIXED.size() == 28
    outer = Layout("outer", dims=(m, n), head=(FIXED.size(),), inner=(LAY.size_expr,), tail=(n,))
    assert outer.slices(m=5, n=7)["inner"] == slice(28, 28 + LAY.size(m=5, n=7))
    assert outer.size(m=5, n=7) == 28 + LAY.size(m=5, n=7) + 7


def test_bad_declarations_and_buffers_are_refused_with_the_reason():
    with pytest.raises(InvalidInputError, match="not declared in dims"):
        Layout("x", dims=(n,), a=(m,))
    with pytest.raises(InvalidInputError, match="degree 3"):
        Layout("x", dims=(n,), a=(n, n, n))
    with pytest.raises(InvalidInputError, match="non-empty tuple"):
        Layout("x", a=3)
    with pytest.raises(InvalidInputError, match="int or a Dim"):
        Layout("x", a=(2.5,))
    with pytest.raises(InvalidInputError, match="plain Dim"):
        Layout("x", dims=(n + 1,), a=(n,))
    with pytest.raises(InvalidInputError, match="missing"):
        LAY.size(n=7)
    with pytest.raises(InvalidInputError, match="int >= 0"):
        LAY.size(m=-1, n=7)
    with pytest.raises(
        InvalidInputError, match=r"shape \(161,\), got float64 array of shape \(160,\)"
    ):
        LAY.views(np.zeros(160), m=5, n=7)
    with pytest.raises(InvalidInputError, match="use slices"):
        LAY.offset("a")
    with pytest.raises(InvalidInputError, match="no field 'z'"):
        FIXED.offset("z")
