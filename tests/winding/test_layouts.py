"""The declared layouts of the winding's compiled state (tracker arena, spool state, rope-plane
state): the views the kernels use tile their buffers exactly, and the named offsets are those of
the declarations."""

from __future__ import annotations

import numpy as np
import pytest

from ropewind.winding import tracker_layout as tl
from ropewind.winding.rods import SimpleRod
from ropewind.winding.rope_plane import (
    ROPE_PLANE_HEAD,
    ROPE_PLANE_ROD,
    ROPE_PLANE_STATE,
    RopePlane,
    rope_plane_layout,
)
from ropewind.winding.spool_kernels import SP_B, SP_BD, SP_R_SCR, SP_SIZE, SPOOL_STATE
from ropewind.winding.tracker import RopeTracker

RODS = [
    SimpleRod("A", base=(0.5, 0.0, 0.0), axis=(0, 0, 1), length_m=0.3, radius_m=0.015),
    SimpleRod("B", base=(0.5, 0.2, 0.0), axis=(0, 1, 1), length_m=0.2, radius_m=0.01),
]
ANCHOR = (0.3, -0.2, 0.1)


def _offsets_in(buf: np.ndarray, views) -> list[tuple[int, int]]:
    """(start, stop) of each view in buf, in float64 entries."""
    base = buf.__array_interface__["data"][0]
    out = []
    for v in views:
        assert np.shares_memory(v, buf) or v.size == 0
        s = (v.__array_interface__["data"][0] - base) // 8
        out.append((s, s + v.size))
    return out


@pytest.mark.parametrize("n_rods", [0, 1, 3])
def test_tracker_views_tile_the_arena(n_rods: int) -> None:
    """The seven arrays of tracker_views follow the count of rods without gap or overlap, to
    the arena's last entry, with the declared shapes; IW is int64 in the same memory."""
    a = tl.new_arena(n_rods)
    assert a[0] == n_rods and a.size == tl.ARENA.size(n_rods=n_rods)
    views = tl.tracker_views(a)
    shapes = tl.ARENA.shapes(n_rods=n_rods)
    assert [v.shape for v in views] == [shapes[k] for k in tl.ARENA_PARTS]
    assert views[2].dtype == np.int64
    spans = _offsets_in(a, views)
    assert spans[0][0] == 1 and spans[-1][1] == a.size
    assert all(p[1] == q[0] for p, q in zip(spans, spans[1:], strict=False))


def test_tracker_state_is_where_the_layout_says() -> None:
    """A tracker's parameters and rod rows, written through the named views, are read back at
    the module-level offsets the kernels index with."""
    tr = RopeTracker(ANCHOR, RODS, rope_radius_m=0.002, friction_coefficient=0.25)
    G, _, _, S, prm, _, _ = tr.kernel_state
    np.testing.assert_array_equal(prm[tl.P_ANCHOR : tl.P_ANCHOR + 3], ANCHOR)
    assert prm[tl.P_MU] == 0.25 and prm[tl.P_MAXW] == tl.MAX_WRAPS
    assert G[1, tl.G_R] == pytest.approx(0.012) and G[1, tl.G_LEN] == 0.2
    np.testing.assert_allclose(G[1, tl.G_AXIS : tl.G_AXIS + 3], np.array([0, 1, 1]) / 2**0.5)
    np.testing.assert_array_equal(tr.leave_point, ANCHOR)
    assert np.shares_memory(tr.leave_point, S)
    assert (tl.G_N, tl.W_N, tl.S_N, tl.P_N) == (
        tl.ROD.size(), tl.WRAP.size(), tl.SCALARS.size(), tl.PARAMS.size()
    )  # fmt: skip


def test_spool_state_offsets() -> None:
    """The spool state's offsets and size are the declaration's."""
    sl = SPOOL_STATE.slices()
    assert SP_SIZE == SPOOL_STATE.size() == sl["pt_scratch"].stop
    assert (SP_B, SP_BD, SP_R_SCR) == (sl["B"].start, sl["B_d"].start, sl["pt_scratch"].start)


def test_rope_plane_state_layout() -> None:
    """A RopePlane's state has the declared size; its rods' entries are at the declared
    offsets; rope_plane_layout names the head's slices."""
    rp = RopePlane(ANCHOR, RODS, inclination_deg=10.0, dt=0.001)
    assert rp.state.size == ROPE_PLANE_STATE.size(n_rods=2)
    rods = ROPE_PLANE_STATE.views(rp.state, n_rods=2).rods
    assert rods.shape == (2, ROPE_PLANE_ROD.size())
    row = ROPE_PLANE_ROD.views(rods[1])
    np.testing.assert_allclose(row.axis, np.array([0, 1, 1]) / 2**0.5)
    np.testing.assert_array_equal(row.base, RODS[1].base)
    assert row.length[0] == 0.2
    lay = rope_plane_layout(2)
    head = ROPE_PLANE_HEAD.slices()
    assert lay["spool_axis_desired"] == head["spool_axis_desired"]
    assert lay["rods"] == slice(ROPE_PLANE_HEAD.size(), rp.state.size)
    assert np.shares_memory(rp.spool_axis_desired, rp.state)
