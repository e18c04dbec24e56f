"""Physics check of the rope with MuJoCo (optional, slower, more faithful than the taut model).

``check_rope(..., method="mujoco")`` lands here. The scene (``docs/rope.md``):

* **rope**: a chain of point-mass nodes ``node_spacing_m`` apart (bodies with three slide
  joints -- what a MuJoCo ``flexcomp`` makes of its vertices), node 0 fixed at the anchor.
  Each edge is a two-site spatial tendon held at its length by its own tendon equality
  constraint. Not a ``flexcomp`` (MuJoCo 4 removed the cable composite; a 1D flex was the first
  choice) because a flex switches its edge constraints and its collisions only as a whole; the
  pay-out below needs them per edge and per node. Gravity is off and the nodes are heavy
  (``node_mass_kg``): a soft equality constraint stretches in proportion to its force over the
  node mass, so a light rope would stretch under the tension (a known pitfall).
* **rods**: cylinder geoms; every rope node carries a sphere geom of the rope radius that
  collides with the rods (friction ``friction_coefficient``), never with other nodes. Elliptic
  friction cones with ``impratio`` 10: MuJoCo's soft friction creeps under a steady load with
  its defaults (pyramidal, 1), enough to walk the wrap on rod B of the default scenario off
  its free end.
* **spool / feeder**: a mocap body following the trajectory (drawn by :func:`render_mujoco`),
  the feeder (rope exit) at the spool centre. The rope between the anchor and the feeder is
  the simulated rope; the stored rope is not simulated: its nodes are parked with their edge
  constraints and their collisions off (geom and body filters: the broadphase tests bodies)
  and no force on them, so nothing acts on them and they are not moved (the recorded frames
  show them at the feeder). The last free node is pulled towards the feeder by the set
  tension, applied as its generalised force T (F - x)/|F - x| on its slide joints -- the
  spool motor in torque mode (thesis Eq. 4.1); this is exactly what a constant-force
  ``motor`` on a tendon node -> feeder gives, without one tendon and one actuator per node.
  **Pay-out**: when the last free node is more than 1.5 edges from the feeder, the next
  stored node is released on the line to the feeder one edge further on (its edge constraint
  and collisions switched on, the pull moved to it); **take-up**: a last node closer than
  0.25 edges is stored again.

The per-rod wrap angle is measured from the node chain (anchor, free nodes, feeder) by
:func:`~ropewind.winding.rope_chain.chain_diagnostics`, a batch of output samples at a time:
the angle the rope's direction turns about the rod axis at the nodes within
``contact_margin_m`` of the rod surface -- the angle between the tangent points, as the
geometric model's. The leave point is the last node within the margin of a rod; free and
paid-out length, spool elevation and snags follow from it as in the geometric check.

Acceptance gates (``RopeCheckResult.gates``), else ``valid=False``: no warning (``data.warning``
of MuJoCo: instability / bad qacc, contact or constraint buffer full, ...; and the check's own
``rope_store_empty``), largest edge strain < 5 %, the median tension of the rope at the feeder
(force of the last edge constraint) within 10 % of the set value, and the run finished. The
run stops at the first output sample (or kept frame) after an instability warning.

Speed (``docs/rope.md``): 2 ms steps (solref 4 ms, solimp d = 0.9975: the static edge strain
of the earlier 1 ms / 2 ms / 0.99, about 0.5 %), no per-node tendons or actuators, stored
nodes out of the broadphase and untouched, and the measurements vectorised.

Renders: :func:`render_mujoco` draws the rope on the rods (offscreen; set ``MUJOCO_GL=egl``
on a headless machine) and saves PNGs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.exceptions import InvalidInputError, RopewindError
from ropewind.winding.rods import RodLike
from ropewind.winding.rope_chain import chain_diagnostics
from ropewind.winding.rope_geometric import check_rope_geometric
from ropewind.winding.rope_result import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_UNWRAP_TOLERANCE_DEG,
    RopeCheckResult,
    as_trajectory,
    assemble_result,
)
from ropewind.winding.tension import TENSION_DEFAULT_N
from ropewind.winding.tracker import ROPE_OPTION_DEFAULTS, RopeEvent

__all__ = ["check_rope_mujoco", "render_mujoco", "build_scene", "GATE_STRAIN", "GATE_TENSION"]

GATE_STRAIN = 0.05  # largest allowed edge strain [-]
GATE_TENSION = 0.10  # allowed relative deviation of the tension at the feeder [-]

PAY_OUT_EDGES = 1.5  # release a stored node when the last free node is this far from the feeder
TAKE_UP_EDGES = 0.25  # store the last free node when it is this close to the feeder
_UNSTABLE = ("mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL")
_CHAIN_BATCH = 256  # output samples measured together (rope_chain.chain_diagnostics)


def _mujoco():
    # Offscreen rendering needs a headless GL backend chosen before mujoco is first imported;
    # an empty value counts as unset.
    if not os.environ.get("MUJOCO_GL"):
        os.environ["MUJOCO_GL"] = "egl"
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - optional dependency
        raise RopewindError(
            "the MuJoCo rope check needs the 'mujoco' package (pip install mujoco)"
        ) from e
    return mujoco


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def build_scene(anchor, rods, p0, *, n_nodes, node_spacing_m, rope_radius_m, node_mass_kg,
                timestep_s, solref_s, solimp_d, damping, friction, spool_radius_m=0.03,
                cone="elliptic", impratio=10.0, noslip_iterations=0):  # fmt: skip
    """The MJCF text of the scene and the reference node positions (n_nodes, 3).

    Node 0 is the anchor (a world site); nodes 1.. are bodies at the reference positions, a
    straight line from the anchor through p0 with every edge exactly ``node_spacing_m`` long
    (tendon equality constraints hold each edge at its reference length). Slide-joint
    ``qpos`` of a node is its displacement from its reference position.
    """
    anchor = np.asarray(anchor, dtype=float)
    p0 = np.asarray(p0, dtype=float)
    L0 = float(node_spacing_m)
    d0 = p0 - anchor
    u = d0 / np.linalg.norm(d0) if np.linalg.norm(d0) > 1e-9 else np.array([1.0, 0.0, 0.0])
    ref = anchor + np.arange(n_nodes)[:, None] * L0 * u
    r = float(rope_radius_m)
    rope_rgba = "0.85 0.3 0.1 1"
    fr = f"{friction:.9g} 0.005 0.0001"
    geoms = []
    for rod in rods:
        base = np.asarray(rod.base, dtype=float)
        ax = np.asarray(rod.axis, dtype=float)
        ax = ax / np.linalg.norm(ax)
        tip = base + rod.length_m * ax
        geoms.append(
            f'<geom name="rod_{rod.name}" type="cylinder" fromto="{_fmt(base)} {_fmt(tip)}" '
            f'size="{rod.radius_m:.9g}" rgba="0.6 0.6 0.65 1" contype="1" conaffinity="0" '
            f'friction="{fr}"/>'
        )
    bodies, tendons, equalities = [], [], []
    for j in range(1, n_nodes):
        bodies.append(
            f'<body name="n{j}" pos="{_fmt(ref[j])}">'
            '<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>'
            '<joint type="slide" axis="0 0 1"/>'
            f'<geom type="sphere" size="{r:.9g}" mass="{node_mass_kg:.9g}" contype="0" '
            f'conaffinity="1" condim="3" friction="{fr}" rgba="{rope_rgba}"/>'
            f'<site name="s{j}" size="{0.5 * r:.9g}"/></body>'
        )
        prev = "anchor" if j == 1 else f"s{j - 1}"
        tendons.append(
            f'<spatial name="e{j}" width="{r:.9g}" rgba="{rope_rgba}">'
            f'<site site="{prev}"/><site site="s{j}"/></spatial>'
        )
        equalities.append(f'<tendon name="q{j}" tendon1="e{j}" polycoef="0 0 0 0 0"/>')
    low = min(float(np.min(ref[:, 2])), float(p0[2]), *(float(rod.base[2]) for rod in rods))
    nl = "\n    "
    xml = f"""<mujoco model="ropewind-rope">
  <option gravity="0 0 0" timestep="{timestep_s:.9g}" integrator="implicitfast"
          cone="{cone}" impratio="{impratio:.9g}" noslip_iterations="{int(noslip_iterations)}"/>
  <size memory="64M"/>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <default>
    <joint damping="{damping:.9g}"/>
    <geom solref="{solref_s:.9g} 1"/>
    <equality solref="{solref_s:.9g} 1" solimp="{solimp_d:.9g} {solimp_d:.9g} 0.001"/>
  </default>
  <worldbody>
    <light pos="0.5 0 1.5" dir="0 0 -1" directional="true"/>
    <geom type="plane" size="1.5 1.5 0.01" pos="0 0 {low - 0.05:.6g}"
          rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
    <site name="anchor" pos="{_fmt(anchor)}" size="0.008" rgba="1 0 0 1"/>
    {nl.join(geoms)}
    <body name="spool" mocap="true" pos="{_fmt(p0)}">
      <geom type="cylinder" size="{spool_radius_m:.9g} 0.01" rgba="0.2 0.4 0.8 0.5"
            contype="0" conaffinity="0"/>
      <site name="feeder" size="0.003" rgba="0 0 1 1"/>
    </body>
    {nl.join(bodies)}
  </worldbody>
  <tendon>
    {nl.join(tendons)}
  </tendon>
  <equality>
    {nl.join(equalities)}
  </equality>
</mujoco>"""
    return xml, ref


def check_rope_mujoco(
    t,
    p_spool,
    spool_axis,
    anchor,
    rods: Sequence[RodLike],
    *,
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
    unwrap_tolerance_deg: float = DEFAULT_UNWRAP_TOLERANCE_DEG,
    t_taut_s: float | None = None,
    tension_N: float = TENSION_DEFAULT_N,
    node_spacing_m: float = 0.01,
    node_mass_kg: float = 0.01,
    timestep_s: float = 0.002,
    solref_s: float = 0.004,
    solimp_d: float = 0.9975,
    sample_dt_s: float = 0.01,
    rope_length_m: float | None = None,
    contact_margin_m: float = 0.004,
    damping: float = 0.05,
    frame_dt_s: float = 0.1,
    cone: str = "elliptic",
    impratio: float = 10.0,
    noslip_iterations: int = 0,
    **rope_options: Any,
) -> RopeCheckResult:
    """Physics check of a spool trajectory (see the module docstring).

    Args:
        t, p_spool, spool_axis, anchor, rods: as :func:`ropewind.winding.rope.check_rope`.
        tolerance_deg, unwrap_tolerance_deg, t_taut_s: the pass rule, as there.
        tension_N: the set tension of the spool motor [N].
        node_spacing_m: edge length of the rope [m].
        node_mass_kg: mass per node [kg] (heavy: see the module docstring).
        timestep_s: MuJoCo time step [s] (2 ms: within 1.1° of 1 ms, ``docs/rope.md``).
        solref_s: time constant of the edge and contact constraints [s] (≥ 2 time steps).
        solimp_d: impedance of the edge constraints (0..1; closer to 1 = stiffer). The static
            edge strain is about (1 − d)/d · 2·T/m · solref² / spacing (0.5 % by default).
        sample_dt_s: output sampling [s].
        rope_length_m: total rope (free + stored) [m]; default: 1.3 × the geometric check's
            largest paid-out length + 0.3 m. Running out of stored rope is a warning.
        contact_margin_m: distance from a rod surface within which nodes count as wrapped [m].
        damping: velocity damping of every node, relative to the world [N s/m].
        frame_dt_s: node positions are kept every this often (for :func:`render_mujoco`) [s].
        cone, impratio, noslip_iterations: MuJoCo friction options (see the module docstring).
        **rope_options: the rope, as :func:`~ropewind.winding.rope.check_rope` takes it
            (``rope_radius_m``, ``snag_angle_deg``, ``spool_radius_m``, ``housing_radius_m``,
            ``housing_offset_m``, ``friction_coefficient``; defaults
            :data:`~ropewind.winding.tracker.ROPE_OPTION_DEFAULTS`; friction: of the rope/rod
            contacts; snags: from the leave point as there). Other options are ignored.

    Returns:
        A :class:`~ropewind.winding.rope_result.RopeCheckResult` with method "mujoco", ``gates`` and
        ``valid``; ``extras`` holds the node frames for rendering, the tension at the feeder
        per sample, the edge strain per sample and the warnings.
    """
    rope = dict(ROPE_OPTION_DEFAULTS)
    rope.update((k, v) for k, v in rope_options.items() if k in rope)
    rope_radius_m, snag_angle_deg = rope["rope_radius_m"], rope["snag_angle_deg"]
    spool_radius_m, friction_coefficient = rope["spool_radius_m"], rope["friction_coefficient"]
    housing_radius_m, housing_offset_m = rope["housing_radius_m"], rope["housing_offset_m"]
    mujoco = _mujoco()
    t, P, B = as_trajectory(t, p_spool, spool_axis)
    if t.size < 2:
        raise InvalidInputError("the MuJoCo check needs at least 2 samples")
    if not solref_s >= 2.0 * timestep_s:
        raise InvalidInputError(
            f"solref_s ({solref_s}) must be at least 2 time steps ({2.0 * timestep_s})"
        )
    Bn = B / np.linalg.norm(B, axis=1, keepdims=True)
    anchor = np.asarray(anchor, dtype=float)
    if rope_length_m is None:
        # the same rope as this check: its paid-out length sizes the store
        geo = check_rope_geometric(
            t, P, B, anchor, rods, rope_radius_m=rope_radius_m, spool_radius_m=spool_radius_m,
            friction_coefficient=friction_coefficient,
        )  # fmt: skip
        rope_length_m = 1.3 * float(np.max(geo.paid_out_m)) + 0.3
    L0 = float(node_spacing_m)
    N = int(math.ceil(rope_length_m / L0)) + 1  # nodes, the anchor included
    xml, ref = build_scene(
        anchor, rods, P[0], n_nodes=N, node_spacing_m=L0, rope_radius_m=rope_radius_m,
        node_mass_kg=node_mass_kg, timestep_s=timestep_s, solref_s=solref_s, solimp_d=solimp_d,
        damping=damping, friction=friction_coefficient, spool_radius_m=spool_radius_m,
        cone=cone, impratio=impratio, noslip_iterations=noslip_iterations,
    )  # fmt: skip
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    # node j (1..N-1): qpos/qvel [3(j-1), 3j), sphere geom, edge equality j-1
    if not (m.nq == m.nv == 3 * (N - 1) and m.neq == N - 1):  # pragma: no cover
        raise RopewindError("rope scene: unexpected layout of joints/equalities")
    node_body = np.array([m.body(f"n{j}").id for j in range(1, N)])
    node_geom = m.body_geomadr[node_body]
    qpos = d.qpos.reshape(N - 1, 3)  # views into MjData
    qvel = d.qvel.reshape(N - 1, 3)
    ref1 = ref[1:]
    r_eff = np.array([rod.radius_m + rope_radius_m for rod in rods])
    EQ = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    warn_names = [
        k for k, v in sorted(mujoco.mjtWarning.__members__.items(), key=lambda kv: int(kv[1]))
        if k != "mjNWARNING"
    ][: len(d.warning)]  # fmt: skip
    unstable = [d.warning[i] for i, k in enumerate(warn_names) if k in _UNSTABLE]  # live views

    n_steps = int(math.floor((t[-1] - t[0]) / timestep_s)) + 1
    ts = t[0] + np.arange(n_steps) * timestep_s
    Pi = np.column_stack([np.interp(ts, t, P[:, k]) for k in range(3)])
    every = max(1, int(round(sample_dt_s / timestep_s)))
    frame_every = max(1, int(round(frame_dt_s / timestep_s)))

    # initial state: the free rope straight from the anchor to the feeder, the rest stored
    F = Pi[0]
    free = float(np.linalg.norm(F - anchor))
    last = int(min(max(1, math.floor(free / L0 - 0.5)), N - 1))  # last free node
    d.eq_active[:] = False
    d.eq_active[:last] = True
    m.geom_conaffinity[node_geom] = 0
    m.geom_conaffinity[node_geom[:last]] = 1
    m.body_conaffinity[node_body] = 0
    m.body_conaffinity[node_body[:last]] = 1
    force = d.qfrc_applied.reshape(N - 1, 3)  # the spool motor's pull, on the last free node
    force[:] = 0.0
    qpos[:] = F - ref1
    qpos[:last] = 0.0  # the reference line runs from the anchor towards the feeder
    qvel[:] = 0.0

    def release(j: int, xj, vj) -> None:  # node j joins the free rope at xj with velocity vj
        qpos[j - 1] = xj - ref1[j - 1]
        qvel[j - 1] = vj
        d.eq_active[j - 1] = True
        # collisions on: the geom's filter and its body's (the broadphase tests bodies)
        m.geom_conaffinity[node_geom[j - 1]] = 1
        m.body_conaffinity[node_body[j - 1]] = 1
        force[j - 2] = 0.0

    def store(j: int) -> None:  # node j goes back to the store (parked, at rest, inert)
        d.eq_active[j - 1] = False
        m.geom_conaffinity[node_geom[j - 1]] = 0
        m.body_conaffinity[node_body[j - 1]] = 0
        force[j - 1] = 0.0
        qvel[j - 1] = 0.0

    # the node chains (anchor, nodes, feeder) of the output samples, measured a batch at a
    # time (rope_chain.chain_diagnostics)
    chains = np.empty((_CHAIN_BATCH, N + 1, 3))
    chain_last = np.empty(_CHAIN_BATCH, dtype=np.int64)
    n_chain = 0
    out_t, out_tension, diags = [], [], []

    def measure() -> None:  # the chains recorded so far
        # the points past the batch's last free node all sit at the feeder: the first of
        # them ends every chain of the batch
        n_pts = min(int(chain_last[:n_chain].max()) + 2, N + 1)
        cut = chains[:n_chain, :n_pts]
        diags.append(
            chain_diagnostics(cut, chain_last[:n_chain], rods, r_eff, contact_margin_m, L0)
        )
        out_leave.append(cut[np.arange(n_chain), diags[-1].leave_index])

    out_leave: list[np.ndarray] = []
    frames_t, frames, frames_last = [], [], []
    n_empty = n_paid_out = n_taken_up = 0
    k = 0
    x = np.empty((N, 3))
    x[0] = anchor
    pay_out, take_up = PAY_OUT_EDGES * L0, TAKE_UP_EDGES * L0
    Pi_rows = list(Pi)  # row views made once
    # the per-step bookkeeping in plain floats (small NumPy operations cost microseconds each)
    Pl, ref_l = Pi.tolist(), ref1.tolist()
    q_rows, f_rows = list(qpos), list(force)  # row views into MjData, made once
    step = mujoco.mj_step
    for k, F in enumerate(Pi_rows):
        fx, fy, fz = Pl[k]
        # pay-out / take-up through the feeder
        while True:
            rx, ry, rz = ref_l[last - 1]
            qx, qy, qz = q_rows[last - 1].tolist()
            xl = (rx + qx, ry + qy, rz + qz)  # the last free node
            gx, gy, gz = fx - xl[0], fy - xl[1], fz - xl[2]  # from it to the feeder
            ell = math.sqrt(gx * gx + gy * gy + gz * gz)
            if ell > pay_out:
                if last == N - 1:
                    n_empty += 1
                    break
                last += 1
                release(last, np.array(xl) + np.array((gx, gy, gz)) * (L0 / ell),
                        qvel[last - 2].copy())  # fmt: skip
                n_paid_out += 1
            elif ell < take_up and last > 1:
                store(last)
                last -= 1
                n_taken_up += 1
            else:
                break
        # the spool motor in torque mode (Eq. 4.1): the set tension pulls the last free node
        # towards the feeder (a constant-force motor on the tendon node -> feeder, applied as
        # its generalised force: the slide joints are the world axes)
        c = tension_N / ell if ell > 0.0 else 0.0
        f_rows[last - 1][:] = (gx * c, gy * c, gz * c)
        step(m, d)
        sample = k % every == 0 or k == n_steps - 1
        keep = k % frame_every == 0 or k == n_steps - 1
        if not (sample or keep):
            continue
        # instability ends the run (checked where something is recorded: MuJoCo resets an
        # unstable state, a result is never read from it)
        if any(w.number for w in unstable) or not math.isfinite(d.qpos.sum()):
            break
        x[1:] = ref1 + qpos
        x[last + 1 :] = F  # the stored rope, at the feeder
        if sample:
            rows = np.nonzero(
                (d.efc_type[: d.nefc] == EQ) & (d.efc_id[: d.nefc] == last - 1)
            )[0]  # fmt: skip
            # tension at the spool: the force of the last edge constraint
            out_tension.append(abs(float(d.efc_force[rows[0]])) if rows.size else float("nan"))
            out_t.append(ts[k])
            chains[n_chain, :N] = x
            chains[n_chain, N] = F
            chain_last[n_chain] = last
            n_chain += 1
            if n_chain == _CHAIN_BATCH:
                measure()
                n_chain = 0
        if keep:
            frames_t.append(ts[k])
            frames.append(x.copy())
            frames_last.append(last)
    finished = k == n_steps - 1 and bool(np.all(np.isfinite(d.qpos)))
    warnings = {
        warn_names[i]: int(d.warning[i].number)
        for i in range(len(warn_names))
        if d.warning[i].number > 0
    }
    if n_empty:
        warnings["rope_store_empty"] = n_empty
    if n_chain:
        measure()
    ot = np.array(out_t)
    wrap = np.concatenate([g.wrap_deg for g in diags]) if diags else np.zeros((0, len(rods)))
    leave = np.concatenate(out_leave) if diags else np.zeros((0, 3))
    lastrod = np.concatenate([g.leave_rod for g in diags]) if diags else np.zeros(0, np.int64)
    paid_nodes = np.concatenate([g.length_to_leave_m for g in diags]) if diags else np.zeros(0)
    strain = np.concatenate([g.strain_max for g in diags]) if diags else np.zeros(0)
    Pk = np.column_stack([np.interp(ot, t, P[:, j]) for j in range(3)])
    Bk = np.column_stack([np.interp(ot, t, Bn[:, j]) for j in range(3)])
    # free rope, spool elevation and snags as the geometric check: the free rope runs straight
    # from the leave point to the spool rim, meeting it tangentially
    dl = leave - Pk
    dn = np.linalg.norm(dl, axis=1)
    free = np.sqrt(np.maximum(dn**2 - spool_radius_m**2, 0.0))
    paid = paid_nodes + free
    ab = np.sum(dl * Bk, axis=1)  # along B [m]
    sin_e = np.divide(ab, dn, out=np.zeros_like(dn), where=dn > 1e-12)
    elev = np.degrees(np.arcsin(np.clip(sin_e, -1, 1)))
    radial = np.sqrt(np.maximum(dn**2 - ab**2, 0.0))
    behind = -ab > housing_offset_m  # the rope reaches behind the spool plane
    rad_at = spool_radius_m + (radial - spool_radius_m) * np.divide(
        housing_offset_m, -ab, out=np.zeros_like(ab), where=behind
    )
    arm = behind & (rad_at < housing_radius_m + rope_radius_m)
    snag = (np.abs(elev) > snag_angle_deg) | arm | (dn <= 1e-12)
    taut = ot >= (t_taut_s if t_taut_s is not None else ot[0]) if ot.size else ot.astype(bool)
    tens = np.array(out_tension)
    ok_t = taut & np.isfinite(tens)
    tmed = float(np.median(tens[ok_t])) if ok_t.any() else float("nan")
    smax = float(np.max(strain[taut])) if taut.any() else float("nan")
    gates = {
        "no_warnings": {"value": warnings, "limit": {}, "passed": not warnings},
        "edge_strain_max": {"value": smax, "limit": GATE_STRAIN, "passed": smax < GATE_STRAIN},
        "tension_at_spool_N": {
            "value": tmed,
            "limit": [tension_N * (1 - GATE_TENSION), tension_N * (1 + GATE_TENSION)],
            "passed": bool(abs(tmed - tension_N) <= GATE_TENSION * tension_N),
        },
        "finished": {"value": float(ts[k]), "limit": float(ts[-1]), "passed": finished},
    }
    valid = all(g["passed"] for g in gates.values())
    # events: first contact = first sample with a wrap above the unwrap tolerance
    names = [str(r.name) for r in rods]
    events = []
    for i, nm in enumerate(names):
        hit = np.nonzero(wrap[:, i] > unwrap_tolerance_deg)[0]
        if hit.size:
            events.append(RopeEvent(float(ot[hit[0]]), "push", nm, 0.0))
    events.sort(key=lambda e: e.t)
    options = dict(
        rope_radius_m=rope_radius_m, snag_angle_deg=snag_angle_deg,
        spool_radius_m=spool_radius_m, housing_radius_m=housing_radius_m,
        housing_offset_m=housing_offset_m, friction_coefficient=friction_coefficient,
        unwrap_tolerance_deg=unwrap_tolerance_deg, t_taut_s=t_taut_s, tension_N=tension_N,
        node_spacing_m=node_spacing_m, node_mass_kg=node_mass_kg, timestep_s=timestep_s,
        solref_s=solref_s, solimp_d=solimp_d, damping=damping, rope_length_m=rope_length_m,
        tolerance_deg=tolerance_deg,
    )  # fmt: skip
    res = assemble_result(
        ot, Pk, wrap, free, paid, leave, elev, snag, lastrod,
        events, rods, names, tolerance_deg, unwrap_tolerance_deg, t_taut_s, options,
        method="mujoco", valid=valid, gates=gates,
    )  # fmt: skip
    res.extras.update(
        frames_t=np.array(frames_t), frames=np.array(frames), frames_last=np.array(frames_last),
        xml=xml, tension_N=tens, edge_strain=strain, spool=Pk, spool_axis=Bk,
        warnings=warnings, paid_out_nodes=n_paid_out, taken_up_nodes=n_taken_up,
    )  # fmt: skip
    return res


def render_mujoco(result_or_inputs, times, out_dir, *, width: int = 800, height: int = 600,
                  distance: float = 1.4, azimuth: float = 200.0, elevation: float = -30.0,
                  animation: bool = False, **check_options: Any) -> list[Path]:  # fmt: skip
    """Offscreen MuJoCo images of the rope on the rods at the given times, saved as PNG.

    Args:
        result_or_inputs: a MuJoCo :class:`~ropewind.winding.rope.RopeCheckResult` (its stored
            node frames are drawn), or a dict with ``t, p_spool, spool_axis, anchor, rods``
            (the MuJoCo check is run first with ``check_options``).
        times: times to draw [s] (the nearest stored frame is used).
        out_dir: folder for ``rope_t{time}.png`` (created).
        width, height: image size [px]; distance, azimuth, elevation: free camera.
        animation: also write ``rope.gif`` of all stored frames (needs Pillow).

    Returns:
        The paths written.
    """
    mujoco = _mujoco()
    res = result_or_inputs
    if isinstance(res, dict):
        res = check_rope_mujoco(
            res["t"], res["p_spool"], res["spool_axis"], res["anchor"], res["rods"],
            **check_options,
        )  # fmt: skip
    extras = getattr(res, "extras", None)
    if not extras or "frames" not in extras:
        raise InvalidInputError("render_mujoco needs a result of check_rope(..., method='mujoco')")
    m = mujoco.MjModel.from_xml_string(extras["xml"])
    d = mujoco.MjData(m)
    mocap = int(m.body_mocapid[m.body("spool").id])
    N = m.nbody - 1  # world + spool + N - 1 nodes
    ref1 = np.array([m.body_pos[m.body(f"n{j}").id] for j in range(1, N)])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    renderer = mujoco.Renderer(m, height, width)
    cam = mujoco.MjvCamera()
    x_end = extras["frames"][-1][: int(extras["frames_last"][-1]) + 1]  # the free rope
    cam.lookat[:] = np.mean(x_end, axis=0)
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    quat = np.zeros(4)

    def draw(k):
        x = extras["frames"][k]
        # the stored nodes sit at the feeder: the edge to the first of them is the rope's
        # last stretch to the feeder
        d.qpos[:] = (x[1:] - ref1).ravel()
        tk = extras["frames_t"][k]
        d.mocap_pos[mocap] = [np.interp(tk, res.t, extras["spool"][:, c]) for c in range(3)]
        b = np.array([np.interp(tk, res.t, extras["spool_axis"][:, c]) for c in range(3)])
        mujoco.mju_quatZ2Vec(quat, b / np.linalg.norm(b))
        d.mocap_quat[mocap] = quat
        mujoco.mj_forward(m, d)
        renderer.update_scene(d, camera=cam)
        return renderer.render()

    paths = []
    ft = extras["frames_t"]
    for tq in np.atleast_1d(times):
        k = int(np.argmin(np.abs(ft - tq)))
        img = draw(k)
        p = out / f"rope_t{ft[k]:07.2f}.png"
        _save_png(img, p)
        paths.append(p)
    if animation:
        try:
            from PIL import Image
        except ImportError as e:  # pragma: no cover
            raise RopewindError("animation needs Pillow") from e
        imgs = [Image.fromarray(draw(k)) for k in range(0, ft.size, max(1, ft.size // 200))]
        p = out / "rope.gif"
        imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=50, loop=0)
        paths.append(p)
    renderer.close()
    return paths


def _save_png(img: np.ndarray, path: Path) -> None:
    """Write an RGB uint8 image (H, W, 3) as PNG (matplotlib, a dependency already)."""
    import matplotlib.image

    matplotlib.image.imsave(path, img)
