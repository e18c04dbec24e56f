"""The MuJoCo physics check of the rope (ropewind.winding.rope_mujoco) on a small case."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from ropewind.winding.rope import SimpleRod, check_rope, render_mujoco  # noqa: E402

GATES = {"no_warnings", "edge_strain_max", "tension_at_spool_N", "finished"}
AGREE_REL = 0.10  # wrap angles of the two methods within 10 %


def small_case(duration=4.0):
    rod = SimpleRod("A", base=(0, 0, 0), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
    t = np.linspace(0.0, duration, int(duration * 100) + 1)
    ang = np.radians(10.0) + 2 * np.pi * 1.5 * t / duration
    p = np.c_[0.1 * np.cos(ang), 0.1 * np.sin(ang), np.full_like(t, 0.15)]
    return t, p, np.array([0.0, 0.0, 1.0]), np.array([0.3, 0.0, 0.15]), [rod]


@pytest.fixture(scope="module")
def mj_result():
    t, p, b, anchor, rods = small_case()
    return check_rope(t, p, b, anchor, rods, method="mujoco", rope_length_m=0.8)


def test_gates_are_reported_and_decide_validity(mj_result):
    res = mj_result
    assert res.method == "mujoco"
    assert set(res.gates) == GATES
    for g in res.gates.values():
        assert {"value", "limit", "passed"} <= set(g)
    assert res.valid == all(g["passed"] for g in res.gates.values())
    assert res.gates["edge_strain_max"]["limit"] == 0.05
    s = res.to_summary()
    assert s["method"] == "mujoco" and s["valid"] == res.valid


def test_render_writes_pngs(mj_result, tmp_path):
    paths = render_mujoco(mj_result, [1.0, 4.0], tmp_path, width=160, height=120)
    assert len(paths) == 2
    for p in paths:
        assert p.exists() and p.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.xfail(
    reason="MuJoCo rope model not yet tuned: the feeder's storage tube overstretches the "
    "rope, the gates fail and the result is marked invalid (see docs/rope.md)",
    strict=False,
)
def test_methods_agree_on_simple_winding(mj_result):
    t, p, b, anchor, rods = small_case()
    geo = check_rope(t, p, b, anchor, rods)
    assert mj_result.valid
    assert mj_result.contact_order == geo.contact_order
    assert mj_result.rods[0].final_wrap_deg == pytest.approx(
        geo.rods[0].final_wrap_deg, rel=AGREE_REL
    )
