"""The MuJoCo physics check of the rope (ropewind.winding.rope_mujoco) on a small case."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from ropewind.winding.rope import SimpleRod, check_rope, render_mujoco  # noqa: E402
from ropewind.winding.rope_mujoco import GATE_STRAIN, GATE_TENSION  # noqa: E402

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


def _failed(res):
    return {k: g["value"] for k, g in res.gates.items() if not g["passed"]}


def test_gates_are_reported_and_decide_validity(mj_result):
    res = mj_result
    assert res.method == "mujoco"
    assert set(res.gates) == GATES
    for g in res.gates.values():
        assert {"value", "limit", "passed"} <= set(g)
    assert res.valid == all(g["passed"] for g in res.gates.values())
    assert res.gates["edge_strain_max"]["limit"] == GATE_STRAIN == 0.05
    assert res.gates["tension_at_spool_N"]["limit"] == pytest.approx(
        [6.0 * (1 - GATE_TENSION), 6.0 * (1 + GATE_TENSION)]
    )
    s = res.to_summary()
    assert s["method"] == "mujoco" and s["valid"] == res.valid


def test_gates_pass_on_simple_winding(mj_result):
    res = mj_result
    assert res.valid, _failed(res)
    assert res.gates["no_warnings"]["value"] == {}
    assert 0.0 < res.gates["edge_strain_max"]["value"] < GATE_STRAIN
    tension = res.extras["tension_N"]
    assert np.all(np.isfinite(tension))
    assert abs(res.gates["tension_at_spool_N"]["value"] - 6.0) <= GATE_TENSION * 6.0


def test_rope_pays_out_through_the_feeder(mj_result):
    res = mj_result
    t, p, b, anchor, rods = small_case()
    geo = check_rope(t, p, b, anchor, rods)
    # the rope laid on the rod comes out of the store: nodes are released at the feeder
    assert res.extras["paid_out_nodes"] > 10
    assert res.paid_out_m[-1] > res.paid_out_m[0] + 0.1
    assert res.paid_out_m[-1] == pytest.approx(geo.paid_out_m[-1], rel=0.05)
    # the stored rope sits at the feeder and moves with it
    for k in (0, len(res.extras["frames_t"]) // 2, -1):
        x = res.extras["frames"][k]
        last = int(res.extras["frames_last"][k])
        spool = [np.interp(res.extras["frames_t"][k], t, p[:, c]) for c in range(3)]
        assert last < len(x) - 1
        np.testing.assert_allclose(x[last + 1 :], np.broadcast_to(spool, x[last + 1 :].shape))
        # and the free rope ends within 1.5 edges of it
        assert np.linalg.norm(x[last] - spool) <= 1.5 * 0.01 + 1e-9


def test_render_writes_pngs(mj_result, tmp_path):
    paths = render_mujoco(mj_result, [1.0, 4.0], tmp_path, width=160, height=120)
    assert len(paths) == 2
    for p in paths:
        assert p.exists() and p.read_bytes()[:4] == b"\x89PNG"


def test_methods_agree_on_simple_winding(mj_result):
    t, p, b, anchor, rods = small_case()
    geo = check_rope(t, p, b, anchor, rods)
    assert mj_result.valid, _failed(mj_result)
    assert mj_result.contact_order == geo.contact_order
    assert mj_result.rods[0].final_wrap_deg == pytest.approx(
        geo.rods[0].final_wrap_deg, rel=AGREE_REL
    )
    assert mj_result.rods[0].wound == geo.rods[0].wound


def test_light_soft_rope_fails_the_strain_gate():
    """The known pitfall: soft edge constraints on light nodes stretch the rope -> invalid."""
    t, p, b, anchor, rods = small_case(duration=1.0)
    res = check_rope(
        t, p, b, anchor, rods, method="mujoco", rope_length_m=0.8,
        node_mass_kg=0.0005, solimp_d=0.9,
    )  # fmt: skip
    assert not res.gates["edge_strain_max"]["passed"]
    assert not res.valid


def test_running_out_of_stored_rope_is_a_warning():
    t, p, b, anchor, rods = small_case(duration=2.0)
    res = check_rope(t, p, b, anchor, rods, method="mujoco", rope_length_m=0.25)
    assert res.gates["no_warnings"]["value"].get("rope_store_empty", 0) > 0
    assert not res.gates["no_warnings"]["passed"]
    assert not res.valid


@pytest.mark.slow
def test_methods_agree_on_default_scenario(tmp_path):
    """The acceptance case of the physics check: the full default winding, FS frame (~25 s;
    PT gives the same numbers, see docs/rope.md)."""
    frame = "fs"
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.rope_check import check_rope_log
    from ropewind.sim.scenario import default_scenario

    log = tmp_path / f"{frame}.rwlog"
    simulate(default_scenario(), frame=frame, log_path=log)
    geo = check_rope_log(log)
    mj = check_rope_log(log, method="mujoco")
    assert mj.valid, _failed(mj)
    assert mj.contact_order == geo.contact_order == ("A", "B", "C")
    for rm, rg in zip(mj.rods, geo.rods, strict=True):
        assert rm.final_wrap_deg == pytest.approx(rg.final_wrap_deg, rel=AGREE_REL), rm.name


def test_rope_that_misses_a_rod_does_not_wind_it():
    """Rod B moved out of the spool's reach: the physics check must not wind it (and agrees
    with the geometric one), while rod A is still wound; the run is valid, not all wound."""
    t, p, b, anchor, rods = small_case()
    far = SimpleRod("B", base=(0.0, 0.35, 0.0), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
    res = check_rope(t, p, b, anchor, [*rods, far], method="mujoco", rope_length_m=0.8)
    geo = check_rope(t, p, b, anchor, [*rods, far])
    assert res.valid, _failed(res)
    assert res.rod("B").final_wrap_deg < 1.0 and res.rod("B").first_contact_s is None
    assert not res.rod("B").wound and not geo.rod("B").wound
    assert res.rod("A").wound and geo.rod("A").wound
    assert res.contact_order == geo.contact_order == ("A",)
    assert not res.all_wound


STEP_CONVERGED_DEG = 1.5  # wrap, default 2 ms step vs 1 ms (1 ms vs 0.5 ms: 0.7 deg) [deg]


def test_default_step_is_converged(mj_result):
    """The default step (2 ms, solref 4 ms, solimp d = 0.9975) against the earlier default
    (1 ms, solref 2 ms, d = 0.99: the same static edge strain, about 0.5 %): the wrap agrees
    sample by sample, also while the rope lays on the rod (the spool 3x faster than the
    robot's), and the gates pass alike."""
    t, p, b, anchor, rods = small_case()
    fine = check_rope(
        t, p, b, anchor, rods, method="mujoco", rope_length_m=0.8,
        timestep_s=0.001, solref_s=0.002, solimp_d=0.99,
    )  # fmt: skip
    assert fine.valid, _failed(fine)
    np.testing.assert_array_equal(mj_result.t, fine.t)
    np.testing.assert_allclose(
        mj_result.rods[0].wrap_deg, fine.rods[0].wrap_deg, atol=STEP_CONVERGED_DEG, rtol=0
    )
    assert mj_result.gates["edge_strain_max"]["value"] == pytest.approx(
        fine.gates["edge_strain_max"]["value"], rel=0.2
    )


def test_spool_motor_as_an_applied_force_equals_a_tendon_motor():
    """The check pulls the last free node with the applied force T (F - x) / |F - x| on its
    slide joints; MuJoCo's constant-force motor on a tendon node -> feeder (the model it
    replaces) gives the same generalised force."""
    mujoco = pytest.importorskip("mujoco")
    x, feeder, tension = np.array([0.1, -0.05, 0.2]), np.array([0.13, 0.02, 0.17]), 6.0
    xml = f"""<mujoco><worldbody>
      <body mocap="true" pos="{feeder[0]} {feeder[1]} {feeder[2]}"><site name="f"/></body>
      <body pos="{x[0]} {x[1]} {x[2]}"><joint type="slide" axis="1 0 0"/>
        <joint type="slide" axis="0 1 0"/><joint type="slide" axis="0 0 1"/>
        <geom type="sphere" size="0.002" mass="0.04"/><site name="n"/></body>
      </worldbody><tendon><spatial name="g"><site site="n"/><site site="f"/></spatial></tendon>
      <actuator><motor tendon="g" gear="1"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.ctrl[0] = -tension
    mujoco.mj_forward(m, d)
    gap = feeder - x
    np.testing.assert_allclose(
        d.qfrc_actuator, gap * (tension / np.linalg.norm(gap)), rtol=1e-12, atol=1e-12
    )


def test_stored_rope_is_inert(mj_result):
    """Stored nodes are parked with no constraint, contact or force: a store twice as long
    (more parked nodes, elsewhere) changes nothing, to the last bit."""
    t, p, b, anchor, rods = small_case()
    longer = check_rope(t, p, b, anchor, rods, method="mujoco", rope_length_m=1.6)
    assert longer.extras["frames"].shape[1] > mj_result.extras["frames"].shape[1]
    np.testing.assert_array_equal(longer.rods[0].wrap_deg, mj_result.rods[0].wrap_deg)
    np.testing.assert_array_equal(longer.paid_out_m, mj_result.paid_out_m)
    np.testing.assert_array_equal(longer.extras["tension_N"], mj_result.extras["tension_N"])
