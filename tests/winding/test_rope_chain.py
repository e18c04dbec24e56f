"""The batch measurement of rope node chains (ropewind.winding.rope_chain)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropewind.exceptions import InvalidInputError
from ropewind.winding.rods import SimpleRod, rod_coordinates
from ropewind.winding.rope_chain import chain_diagnostics

R_ROD = 0.015
R_ROPE = 0.002
R_EFF = R_ROD + R_ROPE
MARGIN = 0.004
SPACING = 0.01
TOL_DEG = 1e-9  # batch vs per-sample reference: the same sums, in another order
TOL_M = 1e-12


def rods():
    return [
        SimpleRod("A", base=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), length_m=0.3, radius_m=R_ROD),
        SimpleRod("B", base=(0.3, 0.1, 0.0), axis=(0.1, 0.0, 1.0), length_m=0.3, radius_m=R_ROD),
    ]


def reference(x, rods_, r_eff, margin, spacing):
    """The per-sample measurement the MuJoCo check made before the batch (one chain: the
    anchor, the free nodes and the feeder), restated plainly as the independent reference."""
    near = np.zeros((x.shape[0], len(rods_)), dtype=bool)
    for i, rod in enumerate(rods_):
        h, radial = rod_coordinates(x, rod)
        near[:, i] = (radial < r_eff[i] + margin) & (h > -margin) & (h < rod.length_m + margin)
    wrap = np.zeros(len(rods_))
    seg = np.diff(x, axis=0)
    for i, rod in enumerate(rods_):
        nr = near[1:-1, i]
        if not nr.any():
            continue
        a = np.asarray(rod.axis, dtype=float)
        a = a / np.linalg.norm(a)
        total = 0.0
        for k in np.nonzero(nr)[0]:  # interior point k + 1: segment k in, segment k + 1 out
            s_in = seg[k] - (seg[k] @ a) * a
            s_out = seg[k + 1] - (seg[k + 1] @ a) * a
            total += math.atan2(float(np.cross(s_in, s_out) @ a), float(s_in @ s_out))
        wrap[i] = abs(math.degrees(total))
    xs = x[:-1]  # without the feeder
    lengths = np.linalg.norm(np.diff(xs, axis=0), axis=1)
    touching = np.nonzero(near[1:-1].any(axis=1))[0]
    j_lp = int(touching[-1]) + 1 if touching.size else 0
    rod = int(np.argmax(near[j_lp])) if j_lp else -1
    return (
        wrap,
        j_lp,
        rod,
        float(lengths[:j_lp].sum()),
        float(np.max(np.abs(lengths / spacing - 1))),
    )


def wound_chain(rng, phi_rad, n_nodes, z0=0.1, dz=0.02):
    """A rope from an anchor on a tangent to rod A, wrapped by phi_rad about it (a helix rising
    dz per turn, nodes about SPACING apart on it), then straight on the exit tangent to a
    feeder, with node noise; returns the chain (anchor, nodes, feeder) and the exact wrap."""
    a0 = 0.3
    arc = R_EFF * phi_rad
    n_arc = max(2, int(arc / SPACING) + 1)
    alpha = a0 + np.linspace(0.0, phi_rad, n_arc)
    z = z0 + dz * (alpha - a0) / (2 * np.pi)
    ring = np.c_[R_EFF * np.cos(alpha), R_EFF * np.sin(alpha), z]
    t0 = np.array([-math.sin(alpha[0]), math.cos(alpha[0]), 0.0])  # tangent directions
    t1 = np.array([-math.sin(alpha[-1]), math.cos(alpha[-1]), 0.0])
    lead = ring[0] - t0 * SPACING * np.arange(8, 0, -1)[:, None]
    tail = ring[-1] + t1 * SPACING * np.arange(1, 9)[:, None]
    anchor = ring[0] - 0.25 * t0
    feeder = ring[-1] + 0.12 * t1
    nodes = np.vstack([lead, ring, tail])
    nodes[:, 2] += rng.normal(0.0, 2e-4, nodes.shape[0])  # along the axis: no turn
    x = np.vstack([anchor, nodes[:n_nodes], feeder])
    return x, math.degrees(phi_rad)


def pad(x, n_total):
    """The chain as the check stores it: n_total points, stored nodes at the feeder."""
    out = np.repeat(x[-1:], n_total, axis=0)
    out[: x.shape[0] - 1] = x[:-1]
    return out


@pytest.mark.parametrize("phi_deg", [40.0, 200.0, 390.0, 725.0])
def test_wrap_of_a_taut_rope_is_the_angle_between_its_tangents(rng, phi_deg):
    """Anchor and feeder on the tangents of an arc of phi: the rope turns by exactly phi."""
    x, exact = wound_chain(rng, math.radians(phi_deg), 10_000)
    r = rods()
    out = chain_diagnostics(pad(x, x.shape[0] + 5)[None], [x.shape[0] - 2], r,
                            np.full(2, R_EFF), MARGIN, SPACING)  # fmt: skip
    assert out.wrap_deg[0, 0] == pytest.approx(exact, abs=1e-7)
    assert out.wrap_deg[0, 1] == 0.0
    assert out.leave_rod[0] == 0


def test_batch_equals_the_per_sample_reference(rng):
    """Chains of different lengths and wraps, padded with stored nodes, measured together."""
    r = rods()
    r_eff = np.array([R_EFF, R_EFF])
    cases = []
    for k in range(12):
        phi = rng.uniform(0.1, 2.5 * np.pi)
        x, _ = wound_chain(rng, phi, int(rng.integers(3, 200)))
        x[1:-1] += rng.normal(0.0, 1e-3, x[1:-1].shape)  # kinks near and off the rod
        if k % 4 == 0:  # some chains far from every rod
            x[1:-1] += [0.0, 0.5, 0.0]
        cases.append(x)
    M = max(x.shape[0] for x in cases) + 7
    chains = np.stack([pad(x, M) for x in cases])
    last = np.array([x.shape[0] - 2 for x in cases])
    out = chain_diagnostics(chains, last, r, r_eff, MARGIN, SPACING)
    for c, x in enumerate(cases):
        wrap, j_lp, rod, length, strain = reference(x, r, r_eff, MARGIN, SPACING)
        np.testing.assert_allclose(out.wrap_deg[c], wrap, atol=TOL_DEG, rtol=0)
        assert out.leave_index[c] == j_lp
        assert out.leave_rod[c] == rod
        assert out.length_to_leave_m[c] == pytest.approx(length, abs=TOL_M)
        assert out.strain_max[c] == pytest.approx(strain, abs=TOL_M)
    assert (out.leave_rod == -1).any() and (out.leave_rod == 0).any()


def test_stored_nodes_change_nothing(rng):
    x, _ = wound_chain(rng, 3.0, 60)
    r = rods()
    outs = [chain_diagnostics(pad(x, M)[None], [x.shape[0] - 2], r, np.full(2, R_EFF), MARGIN,
                              SPACING) for M in (x.shape[0], x.shape[0] + 40)]  # fmt: skip
    for name in ("wrap_deg", "leave_index", "leave_rod", "length_to_leave_m", "strain_max"):
        np.testing.assert_array_equal(getattr(outs[0], name), getattr(outs[1], name))


def test_bad_input():
    r = rods()
    with pytest.raises(InvalidInputError, match="shape"):
        chain_diagnostics(np.zeros((2, 5, 2)), [1, 1], r, np.full(2, R_EFF), MARGIN, SPACING)
    with pytest.raises(InvalidInputError, match="last_free"):
        chain_diagnostics(np.zeros((1, 5, 3)), [4], r, np.full(2, R_EFF), MARGIN, SPACING)
