"""Tests of the geometric rope check (ropewind.winding.rope) on synthetic trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.winding.rope import (
    RodLike,
    RopeTracker,
    SimpleRod,
    check_rope,
)

R_ROD = 0.015
R_ROPE = 0.002
R_EFF = R_ROD + R_ROPE
RHO_SPOOL = 0.10  # radius of the spool's circle about the rod [m]
RHO_ANCHOR = 0.30
H = 0.15  # height of the circle on the rod [m]
TOL_WRAP_DEG = 0.5  # analytic wrap angle vs tracker (sampling of the tangent geometry)
MAX_STEP_JUMP_DEG = 5.0  # largest change of a wrap angle in one fine sample without an event


def vertical_rod(name="A", base=(0.0, 0.0, 0.0), turns=1.0, length=0.30):
    return SimpleRod(name, base=base, axis=(0.0, 0.0, 1.0), length_m=length, radius_m=R_ROD,
                     turns=turns)  # fmt: skip


def circle(turn_deg, n=4001, start_deg=10.0, back=False):
    """Spool circling the z axis counter-clockwise from start_deg by turn_deg (then back)."""
    th = np.radians(start_deg + np.linspace(0.0, turn_deg, n))
    if back:
        th = np.concatenate([th, th[::-1][1:]])
    t = np.linspace(0.0, 0.005 * (th.size - 1), th.size)
    p = np.c_[RHO_SPOOL * np.cos(th), RHO_SPOOL * np.sin(th), np.full(th.size, H)]
    return t, p, th


def analytic_wrap_deg(theta_final_rad):
    """Wrap of a rope from the anchor on +x around the rod to the spool at angle θ (> contact)."""
    return math.degrees(
        theta_final_rad - math.acos(R_EFF / RHO_SPOOL) - math.acos(R_EFF / RHO_ANCHOR)
    )


ANCHOR = np.array([RHO_ANCHOR, 0.0, H])


@pytest.mark.parametrize("turn_deg", [360.0, 540.0])
def test_circle_once_and_one_and_a_half(turn_deg):
    t, p, th = circle(turn_deg)
    res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod()], rope_radius_m=R_ROPE)
    rod = res.rods[0]
    assert rod.final_wrap_deg == pytest.approx(analytic_wrap_deg(th[-1]), abs=TOL_WRAP_DEG)
    assert rod.first_contact_s is not None
    assert [e.kind for e in res.events] == ["push"]
    assert res.events[0].value == 1.0  # counter-clockwise about +z
    assert rod.wound == (turn_deg == 540.0)  # 1 turn required: 193° fails, 373° passes
    assert res.contact_order == ("A",)
    assert not rod.slid_off
    # the wrap starts where the straight rope first touches the rod
    th_contact = math.acos(R_EFF / RHO_SPOOL) + math.acos(R_EFF / RHO_ANCHOR)
    k = int(np.searchsorted(t, rod.first_contact_s))
    assert th[k] == pytest.approx(th_contact, abs=2e-3)


def test_circle_and_back_unwinds():
    t, p, _ = circle(540.0, back=True)
    res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod()], rope_radius_m=R_ROPE)
    rod = res.rods[0]
    assert rod.final_wrap_deg == 0.0
    assert [e.kind for e in res.events] == ["push", "unwrap"]
    assert len(rod.unwrap_events) == 1
    assert rod.unwrap_events[0][1] == pytest.approx(rod.wrap_deg.max(), abs=1.0)
    assert not rod.wound
    # unwinding retraces winding: wrap is symmetric in time
    np.testing.assert_allclose(rod.wrap_deg, rod.wrap_deg[::-1], atol=TOL_WRAP_DEG)


def test_unwinding_after_reaching_fails_pass_rule():
    # 1.5 turns (373°), back by 90° (283°), forward again to 1.5 turns: final passes the
    # threshold but the wrap dropped below it after reaching it -> not wound.
    th = np.radians(10.0 + np.concatenate([np.linspace(0, 540, 3001), np.linspace(540, 450, 500),
                                           np.linspace(450, 540, 500)]))  # fmt: skip
    t = np.linspace(0.0, 20.0, th.size)
    p = np.c_[RHO_SPOOL * np.cos(th), RHO_SPOOL * np.sin(th), np.full(th.size, H)]
    res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod()], rope_radius_m=R_ROPE)
    rod = res.rods[0]
    assert rod.final_wrap_deg > 345.0
    assert len(rod.unwrap_events) == 1
    assert rod.unwrap_events[0][1] == pytest.approx(90.0, abs=2.0)
    assert not rod.wound


def test_pass_rule_turns():
    t, p, _ = circle(540.0)
    for turns, wound in [(0.5, True), (1.0, True), (1.2, False), (2.0, False)]:
        res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod(turns=turns)])
        assert res.rods[0].wound is wound, turns
    res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod(turns=1.2)], tolerance_deg=60.0)
    assert res.rods[0].wound


def test_clockwise_gives_negative_sign_same_angle():
    t, p, th = circle(540.0)
    p_cw = p * np.array([1.0, -1.0, 1.0])
    res = check_rope(t, p_cw, [0, 0, 1], ANCHOR, [vertical_rod()], rope_radius_m=R_ROPE)
    assert res.events[0].value == -1.0
    assert res.rods[0].final_wrap_deg == pytest.approx(analytic_wrap_deg(th[-1]), abs=TOL_WRAP_DEG)


def test_rotated_scene_is_invariant(rng):
    """Rotating and shifting the scene (rods, anchor, trajectory, spool axis) changes nothing."""
    rods = [vertical_rod("A"), vertical_rod("B", base=(0.30, 0.24, 0.0))]
    t, p, _ = circle(540.0)
    p = np.vstack([p, p[-1] + np.linspace(0, 1, 800)[:, None] * (np.array([0.5, 0.4, H]) - p[-1])])
    t = np.linspace(0.0, 30.0, p.shape[0])
    B = np.tile([0.0, 0.0, 1.0], (p.shape[0], 1))
    ref = check_rope(t, p, B, ANCHOR, rods)
    for _ in range(3):
        Rm = random_rotation(rng)
        off = rng.normal(size=3)
        rods_r = [SimpleRod(r.name, Rm @ np.asarray(r.base) + off, Rm @ np.asarray(r.axis),
                            r.length_m, r.radius_m, r.turns) for r in rods]  # fmt: skip
        res = check_rope(t, p @ Rm.T + off, B @ Rm.T, Rm @ ANCHOR + off, rods_r)
        for a, b in zip(ref.rods, res.rods, strict=True):
            np.testing.assert_allclose(a.wrap_deg, b.wrap_deg, atol=1e-6)
        assert [(e.kind, e.rod) for e in ref.events] == [(e.kind, e.rod) for e in res.events]
        np.testing.assert_allclose(ref.free_length_m, res.free_length_m, atol=1e-6)
        np.testing.assert_allclose(ref.paid_out_m, res.paid_out_m, atol=1e-6)
        np.testing.assert_allclose(ref.spool_elevation_deg, res.spool_elevation_deg, atol=1e-2)
        np.testing.assert_allclose(res.pull_direction, ref.pull_direction @ Rm.T, atol=1e-4)
    assert ref.contact_order == ("A", "B")


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_free_segment_sweeping_across_second_rod(direction):
    """The straight rope anchor -> spool is swept across a rod: a new wrap with the right sign."""
    anchor = np.array([0.0, 0.0, H])
    rod = vertical_rod("X", base=(0.2, 0.0, 0.0))
    y = direction * np.linspace(-0.1, 0.1, 2001)
    p = np.c_[np.full_like(y, 0.4), y, np.full_like(y, H)]
    t = np.linspace(0.0, 2.0, y.size)
    res = check_rope(t, p, [0, 0, 1], anchor, [rod], rope_radius_m=R_ROPE)
    assert [e.kind for e in res.events] == ["push"]
    # moving +y the rope is caught on the rod's -y side: counter-clockwise about +z
    assert res.events[0].value == direction
    # exact taut-rope wrap: turning angle between the tangents anchor -> rod and rod -> spool
    s = direction
    a_e = math.atan2(0.0, -0.2) + s * math.acos(R_EFF / 0.2)
    d = np.array([0.2, 0.1 * direction])
    a_x = math.atan2(d[1], d[0]) - s * math.acos(R_EFF / np.hypot(*d))
    expected = math.degrees((s * (a_x - a_e)) % (2 * math.pi))
    assert res.rods[0].final_wrap_deg == pytest.approx(expected, abs=TOL_WRAP_DEG)
    assert res.leave_point[-1][1] == pytest.approx(-direction * R_EFF, abs=0.01)


def test_sweep_within_one_sample_is_caught():
    anchor = np.array([0.0, 0.0, H])
    rod = vertical_rod("X", base=(0.2, 0.0, 0.0))
    p = np.array([[0.4, -0.1, H], [0.4, 0.1, H]])
    res = check_rope([0.0, 1.0], p, [0, 0, 1], anchor, [rod])
    assert [(e.kind, e.value) for e in res.events] == [("push", 1.0)]


def test_sweep_beyond_the_tip_does_not_wrap():
    anchor = np.array([0.0, 0.0, 0.40])  # rope above the rod tip (0.30)
    rod = vertical_rod("X", base=(0.2, 0.0, 0.0))
    y = np.linspace(-0.1, 0.1, 501)
    p = np.c_[np.full_like(y, 0.4), y, np.full_like(y, 0.40)]
    res = check_rope(np.linspace(0, 1, y.size), p, [0, 0, 1], anchor, [rod])
    assert res.events == ()
    assert res.rods[0].first_contact_s is None
    assert res.contact_order == ()


def test_slides_off_the_free_end():
    """Half a turn around a rod, then the spool goes up past the tip: the rope slides off."""
    th = np.radians(np.linspace(10.0, 280.0, 1500))
    p1 = np.c_[RHO_SPOOL * np.cos(th), RHO_SPOOL * np.sin(th), np.full(th.size, H)]
    z = np.linspace(H, 0.6, 1500)
    p2 = np.c_[np.full_like(z, p1[-1, 0]), np.full_like(z, p1[-1, 1]), z]
    p = np.vstack([p1, p2])
    t = np.linspace(0.0, 10.0, p.shape[0])
    anchor = np.array([RHO_ANCHOR, 0.0, 0.28])
    res = check_rope(t, p, [0, 0, 1], anchor, [vertical_rod()])
    rod = res.rods[0]
    assert rod.slid_off
    assert [e.kind for e in res.events] == ["push", "slide_off"]
    assert rod.final_wrap_deg == 0.0
    assert not rod.wound
    # rope straight to the anchor again afterwards
    np.testing.assert_allclose(res.leave_point[-1], anchor)


def test_spool_passing_over_the_tip_slides_off():
    rod = vertical_rod(length=0.2)
    th = np.radians(np.linspace(10.0, 300.0, 1500))
    p1 = np.c_[RHO_SPOOL * np.cos(th), RHO_SPOOL * np.sin(th), np.full(th.size, 0.15)]
    # up over the rod and across its axis, above the tip
    s = np.linspace(0.0, 1.0, 1500)[:, None]
    p2 = p1[-1] + s * (np.array([-p1[-1, 0], -p1[-1, 1], 0.4]) - p1[-1])
    p = np.vstack([p1, p2])
    res = check_rope(np.linspace(0, 10, p.shape[0]), p, [0, 0, 1], ANCHOR, [rod])
    assert res.rods[0].slid_off


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_axial_force_balance_of_the_wrap(mu):
    """Along the rod the wrap holds while the net axial pull of its two free segments is at
    most μ·T·φ; μ = 0: it slides until the pull balances (the in and out slopes are equal)."""
    th = np.radians(np.linspace(10.0, 540.0, 4000))
    z = np.linspace(0.15, 0.25, th.size)
    p = np.c_[RHO_SPOOL * np.cos(th), RHO_SPOOL * np.sin(th), z]
    h_anchor = 0.05
    tr = RopeTracker([RHO_ANCHOR, 0.0, h_anchor], [vertical_rod()], friction_coefficient=mu)
    for k in range(th.size):
        tr.step(0.0, p[k], np.array([0.0, 0.0, 1.0]))
    w = tr.wraps[0]
    l_in = math.sqrt(RHO_ANCHOR**2 - R_EFF**2)
    l_out = math.sqrt(RHO_SPOOL**2 - R_EFF**2)
    u_in, u_out = h_anchor - w.entry_h_m, z[-1] - w.exit_h_m
    pull = u_in / math.hypot(l_in, u_in) + u_out / math.hypot(l_out, u_out)
    if mu == 0.0:
        assert pull == pytest.approx(0.0, abs=1e-6)
    else:
        assert abs(pull) <= mu * math.radians(w.angle_deg) + 1e-9
        # friction: the rope being laid climbs towards the spool height
        assert w.exit_h_m > w.entry_h_m


def test_snag_when_rope_leaves_far_off_the_spool_plane():
    t, p, _ = circle(540.0)
    up = np.tile([0.0, 0.0, 1.0], (t.size, 1))
    res = check_rope(t, p, up, ANCHOR, [vertical_rod()])
    assert res.snag_intervals == ()
    assert np.all(np.abs(res.spool_elevation_deg) < 1e-6)
    # tilt the spool by 40° about its radial direction in the second half: rope 40° off plane
    tilt = np.radians(40.0)
    B = up.copy()
    half = t.size // 2
    for k in range(half, t.size):
        d = res.leave_point[k] - p[k]
        d /= np.linalg.norm(d)
        B[k] = math.cos(tilt) * up[k] + math.sin(tilt) * d  # rope now 40° off the spool plane
    res2 = check_rope(t, p, B, ANCHOR, [vertical_rod()], snag_angle_deg=20.0)
    assert len(res2.snag_intervals) == 1
    t0, t1 = res2.snag_intervals[0]
    assert t0 == pytest.approx(t[half]) and t1 == pytest.approx(t[-1])
    assert np.abs(res2.spool_elevation_deg[half:]).min() == pytest.approx(40.0, abs=0.1)
    assert not res2.rods[0].wound and res2.rods[0].snag_s > 0.0
    # a looser flange angle tolerates it (the housing is not touched at +40°: rope towards +B)
    res3 = check_rope(t, p, B, ANCHOR, [vertical_rod()], snag_angle_deg=45.0)
    assert res3.snag_intervals == () and res3.rods[0].wound
    # snags before t_taut_s (slack rope) are ignored
    res4 = check_rope(t, p, B, ANCHOR, [vertical_rod()], t_taut_s=t[-1] + 1.0)
    assert res4.snag_intervals == ()


def test_rope_touching_the_arm_snags():
    anchor = np.array([0.0, 0.0, 0.0])
    rod = vertical_rod("far", base=(5.0, 5.0, 0.0))
    tr = RopeTracker(anchor, [rod], snag_angle_deg=89.0)
    p = np.array([0.0, 0.0, 0.3])
    tr.step(0.0, p, np.array([0.0, 0.0, 1.0]))  # rope straight down, behind the spool (−B)
    assert tr.touching_arm and tr.snagging
    tr.step(0.0, p, np.array([0.0, 0.0, -1.0]))  # arm on the other side: rope leaves along +B
    assert not tr.touching_arm


def test_tracker_matches_batch_and_lengths():
    t, p, _ = circle(540.0)
    rods = [vertical_rod()]
    res = check_rope(t, p, [0, 0, 1], ANCHOR, rods)
    tr = RopeTracker(ANCHOR, rods)
    B = np.array([0.0, 0.0, 1.0])
    for k in range(t.size):
        leave = tr.step(t[k], p[k], B)
        assert tr.wrap_deg[0] == res.rods[0].wrap_deg[k]
        assert tr.free_length_m == res.free_length_m[k]
        np.testing.assert_array_equal(leave, res.leave_point[k])
    assert len(tr.wraps) == 1 and tr.wraps[0].rod == "A" and tr.wraps[0].sign == 1
    assert tr.paid_out_m > np.linalg.norm(ANCHOR - p[-1])
    # pull direction: towards the leave point
    d = res.leave_point[-1] - p[-1]
    np.testing.assert_allclose(res.pull_direction[-1], d / np.linalg.norm(d))
    tr.reset()
    assert tr.wraps == () and tr.events == [] and tr.wrap_deg[0] == 0.0


def test_paid_out_grows_by_wound_length():
    t, p, th = circle(540.0)
    res = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod()])
    wound_len = R_EFF * np.radians(res.rods[0].final_wrap_deg)
    free = math.sqrt(RHO_SPOOL**2 - R_EFF**2)
    l_in = math.sqrt(RHO_ANCHOR**2 - R_EFF**2)
    # rope: anchor -> rod (tangent), around, rod -> spool rim (tangent to the 0.03 m rim)
    expected = l_in + wound_len + math.sqrt(free**2 + 0.0 - 0.03**2 + 0.0)
    assert res.paid_out_m[-1] == pytest.approx(expected, rel=1e-3)


def test_to_summary():
    t, p, _ = circle(540.0)
    s = check_rope(t, p, [0, 0, 1], ANCHOR, [vertical_rod()]).to_summary()
    assert set(s) == {"rods", "snag_intervals"}
    assert s["rods"][0]["name"] == "A" and s["rods"][0]["wound"] is True
    assert set(s["rods"][0]) == {"name", "wrap_deg", "turns_required", "wound"}
    import json

    json.dumps(s)


def test_scenario_rod_is_rodlike():
    from ropewind.sim.scenario import default_scenario

    rods = default_scenario(check_files=False).rods
    assert all(isinstance(r, RodLike) for r in rods)
    RopeTracker([0.36, 0.40, -0.28], rods)


def test_bad_inputs():
    rod = vertical_rod()
    with pytest.raises(InvalidInputError):
        check_rope([0, 1], np.zeros((3, 3)), [0, 0, 1], ANCHOR, [rod])
    with pytest.raises(InvalidInputError):
        check_rope([0, 1], np.full((2, 3), np.nan), [0, 0, 1], ANCHOR, [rod])
    with pytest.raises(InvalidInputError):
        check_rope([0, 1], np.zeros((2, 3)), [0, 0, 1], ANCHOR, [rod], method="fem")
    with pytest.raises(InvalidInputError):
        RopeTracker(ANCHOR, [])
    with pytest.raises(InvalidInputError):
        RopeTracker(ANCHOR, [rod, rod])
    with pytest.raises(InvalidInputError):
        RopeTracker(ANCHOR, [SimpleRod("z", (0, 0, 0), (0, 0, 0), 0.3, 0.01)])


# ----------------------------------------------------------------------------- properties
@settings(max_examples=40, deadline=None)
@given(
    turn=st.floats(-720.0, 720.0),
    radius=st.floats(0.04, 0.3),
    z0=st.floats(0.0, 0.35),
    dz=st.floats(-0.2, 0.2),
    back=st.floats(0.0, 1.0),
    mu=st.floats(0.0, 0.6),
    wobble=st.floats(0.0, 0.03),
)
def test_invariants(turn, radius, z0, dz, back, mu, wobble):
    """Wrap angles continuous (no jump without an event), φ ≥ 0, taut rope not shorter
    than the straight line, free length ≤ distance to the last contact."""
    n = 3000
    s = np.linspace(0.0, 1.0, n)
    prof = np.where(s < 0.7, s / 0.7, 1.0 - back * (s - 0.7) / 0.3)
    th = np.radians(10.0) + np.radians(turn) * prof
    rr = radius + wobble * np.sin(7 * th)
    p = np.c_[rr * np.cos(th), rr * np.sin(th), z0 + dz * s]
    rods = [vertical_rod("A"), vertical_rod("B", base=(0.12, 0.2, 0.0))]
    for r in rods:  # the spool must not run into a rod (then the rope has no tangent)
        assume(np.hypot(*(p[:, :2] - np.asarray(r.base)[:2]).T).min() > R_EFF + 0.01)
    t = np.linspace(0.0, 30.0, n)
    res = check_rope(t, p, [0, 0, 1], ANCHOR, rods, friction_coefficient=mu)
    dist_leave = np.linalg.norm(res.leave_point - p, axis=1)
    assert np.all(res.free_length_m <= dist_leave + 1e-12)
    assert np.all(res.free_length_m >= dist_leave - 0.03 - 1e-12)
    straight = np.linalg.norm(p - ANCHOR, axis=1)
    assert np.all(res.paid_out_m >= straight - 0.03 - 1e-9)
    event_k = {int(np.searchsorted(t, e.t)) for e in res.events}
    for r in res.rods:
        assert np.all(r.wrap_deg >= 0.0)
        jumps = np.nonzero(np.abs(np.diff(r.wrap_deg)) > MAX_STEP_JUMP_DEG)[0] + 1
        assert set(jumps.tolist()) <= event_k
