"""Physics check of the rope with MuJoCo (optional, slower, more faithful than the taut model).

``check_rope(..., method="mujoco")`` lands here. The scene (``docs/rope.md``):

* **rope**: a 1D ``flexcomp`` (MuJoCo ≥ 3.3; MuJoCo 4 removed the old cable composite) of
  ``node_spacing_m`` edges, inextensible through flex edge equality constraints, vertex 0
  pinned at the anchor. Gravity is off and the nodes are heavy (``node_mass_kg``): soft
  equality constraints stretch a light rope under the tension (a known pitfall).
* **rods**: cylinder geoms that collide with the flex (the flex does not self-collide;
  per-node collision filters do not exist for flexes, so every node collides with every rod).
* **spool / feeder**: a mocap body following the trajectory. Rope that is not paid out is
  *stored* in a frictionless straight tube behind the feeder (along −B): stored nodes are held
  on the tube's line by a stiff spring-damper that moves with the feeder, free along it, and
  the last node is pulled into the tube by a constant force equal to the set tension -- the
  constant-force actuator of the spool motor (thesis Eq. 4.1). Rope pays out and is taken up
  through the feeder as the free rope's tension demands.

The per-rod wrap angle is measured from the node chain: the angle the chain turns about each
rod axis while it is within ``contact_margin_m`` of the rod surface.

Acceptance gates (``RopeCheckResult.gates``), else ``valid=False``: no MuJoCo warning
(instability, bad qacc, contact buffer, ...), largest edge strain < 5 %, and the median
tension at the feeder within 10 % of the set value.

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

__all__ = ["check_rope_mujoco", "render_mujoco", "build_scene", "GATE_STRAIN", "GATE_TENSION"]

GATE_STRAIN = 0.05  # largest allowed edge strain [-]
GATE_TENSION = 0.10  # allowed relative deviation of the tension at the feeder [-]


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


def build_scene(anchor, rods, p0, b0, *, rope_length_m, node_spacing_m, rope_radius_m,
                node_mass_kg, timestep_s, solref_s):  # fmt: skip
    """The MJCF text of the scene and the initial node positions (N, 3).

    Free rope: straight from the anchor to the feeder at p0; stored rope: along −b0 behind it.
    """
    anchor = np.asarray(anchor, dtype=float)
    p0 = np.asarray(p0, dtype=float)
    b0 = np.asarray(b0, dtype=float) / np.linalg.norm(b0)
    n_edges = int(math.ceil(rope_length_m / node_spacing_m))
    free = float(np.linalg.norm(p0 - anchor))
    u = (p0 - anchor) / max(free, 1e-9)
    s = np.arange(n_edges + 1) * node_spacing_m
    pts = np.where((s <= free)[:, None], anchor + s[:, None] * u, p0 - (s - free)[:, None] * b0)
    elements = " ".join(f"{i} {i + 1}" for i in range(n_edges))
    geoms = []
    for rod in rods:
        base = np.asarray(rod.base, dtype=float)
        ax = np.asarray(rod.axis, dtype=float)
        ax = ax / np.linalg.norm(ax)
        tip = base + rod.length_m * ax
        geoms.append(
            f'<geom name="rod_{rod.name}" type="cylinder" fromto="{_fmt(base)} {_fmt(tip)}" '
            f'size="{rod.radius_m:.9g}" rgba="0.6 0.6 0.65 1" friction="0.3 0.005 0.0001"/>'
        )
    xml = f"""<mujoco model="ropewind-rope">
  <option gravity="0 0 0" timestep="{timestep_s:.9g}" integrator="implicitfast"/>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <worldbody>
    <light pos="0.5 0 1.5" dir="0 0 -1" directional="true"/>
    <geom type="plane" size="1.5 1.5 0.01" pos="0 0 {min(p[2] for p in pts) - 0.05:.6g}"
          rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
    <site name="anchor" pos="{_fmt(anchor)}" size="0.008" rgba="1 0 0 1"/>
    {chr(10).join(geoms)}
    <body name="spool" mocap="true" pos="{_fmt(p0)}">
      <geom type="cylinder" size="0.03 0.01" rgba="0.2 0.4 0.8 0.5" contype="0" conaffinity="0"/>
    </body>
    <flexcomp name="rope" type="direct" dim="1" radius="{rope_radius_m:.9g}"
              mass="{node_mass_kg * (n_edges + 1):.9g}" rgba="0.8 0.3 0.1 1"
              point="{_fmt(pts)}" element="{elements}">
      <pin id="0"/>
      <edge equality="true" solref="{solref_s:.9g} 1"/>
      <contact selfcollide="none" condim="3" friction="0.3 0.005 0.0001"
               solref="{solref_s:.9g} 1"/>
    </flexcomp>
  </worldbody>
</mujoco>"""
    return xml, pts


def _wrap_from_nodes(x, rods, r_eff, margin):
    """Wrap angle [deg] about each rod of the node chain x (N, 3)."""
    out = np.zeros(len(rods))
    for i, rod in enumerate(rods):
        base = np.asarray(rod.base, dtype=float)
        a = np.asarray(rod.axis, dtype=float)
        a = a / np.linalg.norm(a)
        d = x - base
        h = d @ a
        q = d - h[:, None] * a
        near = (
            (np.linalg.norm(q, axis=1) < r_eff[i] + margin)
            & (h > -margin)
            & (h < rod.length_m + margin)
        )
        if near.sum() < 2:
            continue
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(a, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        ang = np.arctan2(q @ e2, q @ e1)
        dang = (np.diff(ang) + np.pi) % (2 * np.pi) - np.pi
        both = near[1:] & near[:-1]
        out[i] = abs(math.degrees(float(np.sum(dang[both]))))
    return out


def check_rope_mujoco(
    t,
    p_spool,
    spool_axis,
    anchor,
    rods: Sequence[Any],
    *,
    rope_radius_m: float = 0.002,
    snag_angle_deg: float = 20.0,
    spool_radius_m: float = 0.03,
    tolerance_deg: float = 15.0,
    unwrap_tolerance_deg: float = 10.0,
    t_taut_s: float | None = None,
    tension_N: float = 6.0,
    node_spacing_m: float = 0.01,
    node_mass_kg: float = 0.01,
    timestep_s: float = 0.0005,
    solref_s: float = 0.002,
    sample_dt_s: float = 0.01,
    rope_length_m: float | None = None,
    contact_margin_m: float = 0.004,
    store_stiffness: float = 2000.0,
    damping: float = 0.05,
    frame_dt_s: float = 0.1,
    **_ignored: Any,
):
    """Physics check of a spool trajectory (see the module docstring).

    Args:
        t, p_spool, spool_axis, anchor, rods: as :func:`ropewind.winding.rope.check_rope`.
        rope_radius_m, snag_angle_deg, spool_radius_m, tolerance_deg, unwrap_tolerance_deg,
            t_taut_s: as there.
        tension_N: the set tension of the spool motor [N].
        node_spacing_m: edge length of the rope [m].
        node_mass_kg: mass per node [kg] (heavy: see the module docstring).
        timestep_s: MuJoCo time step [s].
        solref_s: time constant of the edge and contact constraints [s] (≥ 2 time steps).
        sample_dt_s: output sampling [s].
        rope_length_m: total rope (free + stored) [m]; default: 1.3 × the geometric check's
            largest paid-out length + 0.3 m.
        contact_margin_m: distance from a rod surface within which nodes count as wrapped [m].
        store_stiffness: stiffness holding stored nodes on the tube line [N/m].
        damping: velocity damping of every node, relative to the world [N s/m].
        frame_dt_s: node positions are kept every this often (for :func:`render_mujoco`) [s].

    Returns:
        A :class:`~ropewind.winding.rope.RopeCheckResult` with method "mujoco", ``gates`` and
        ``valid``; ``extras`` holds the node frames for rendering.
    """
    from ropewind.winding.rope import (
        _as_traj,
        _assemble,
        check_rope,
    )

    mujoco = _mujoco()
    t, P, B = _as_traj(t, p_spool, spool_axis)
    if t.size < 2:
        raise InvalidInputError("the MuJoCo check needs at least 2 samples")
    Bn = B / np.linalg.norm(B, axis=1, keepdims=True)
    if rope_length_m is None:
        geo = check_rope(t, P, B, anchor, rods, rope_radius_m=rope_radius_m)
        rope_length_m = 1.3 * float(np.max(geo.paid_out_m)) + 0.3
    xml, pts0 = build_scene(
        anchor, rods, P[0], Bn[0], rope_length_m=rope_length_m, node_spacing_m=node_spacing_m,
        rope_radius_m=rope_radius_m, node_mass_kg=node_mass_kg, timestep_s=timestep_s,
        solref_s=solref_s,
    )  # fmt: skip
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    m.dof_damping[:] = damping
    vb = np.array(m.flex_vertbodyid)  # body of each vertex (0 = world: pinned)
    N = vb.size
    mocap = int(m.body_mocapid[m.body("spool").id])
    # vertex bodies have 3 world-aligned slide joints: their qvel is the node velocity
    dof_idx = np.zeros((N, 3), dtype=np.int64)
    for j, bi in enumerate(vb):
        if bi > 0:
            dof_idx[j] = m.body_dofadr[bi] + np.arange(3)
    r_eff = np.array([rod.radius_m + rope_radius_m for rod in rods])

    n_steps = int(math.floor((t[-1] - t[0]) / timestep_s)) + 1
    ts = t[0] + np.arange(n_steps) * timestep_s
    Pi = np.column_stack([np.interp(ts, t, P[:, k]) for k in range(3)])
    Bi = np.column_stack([np.interp(ts, t, Bn[:, k]) for k in range(3)])
    Bi /= np.linalg.norm(Bi, axis=1, keepdims=True)
    every = max(1, int(round(sample_dt_s / timestep_s)))
    frame_every = max(1, int(round(frame_dt_s / timestep_s)))
    out_t, out_wrap, out_leave, out_free, out_paid, out_tension, out_strain = ([] for _ in range(7))
    frames_t, frames = [], []
    warn_names = sorted(
        (k for k in mujoco.mjtWarning.__members__ if k != "mjNWARNING"),
        key=lambda k: int(mujoco.mjtWarning.__members__[k]),
    )[: len(d.warning)]
    k_s, c_s = store_stiffness, 2.0 * math.sqrt(store_stiffness * node_mass_kg)
    L0 = node_spacing_m
    prev_feed = Pi[0].copy()
    for k in range(n_steps):
        F = Pi[k]
        dvec = -Bi[k]  # storage tube direction (behind the spool, along −B)
        vF = (F - prev_feed) / timestep_s if k else np.zeros(3)
        prev_feed = F.copy()
        d.mocap_pos[mocap] = F
        x = d.flexvert_xpos
        # stored nodes: projection on the tube ≥ 0; held on its line, free along it
        rel = x - F
        along = rel @ dvec
        stored = along >= 0.0
        stored[vb == 0] = False
        xf = np.zeros((N, 3))
        if stored.any():
            perp = rel[stored] - along[stored, None] * dvec
            vrel = d.qvel[dof_idx[stored]] - vF
            vperp = vrel - (vrel @ dvec)[:, None] * dvec
            xf[stored] = -k_s * perp - c_s * vperp - c_s * 0.2 * (vrel @ dvec)[:, None] * dvec
        xf[N - 1] += tension_N * dvec  # constant-force feeder (spool motor)
        d.xfrc_applied[vb[vb > 0], :3] = xf[vb > 0]
        mujoco.mj_step(m, d)
        if k % every == 0 or k == n_steps - 1:
            x = d.flexvert_xpos.copy()
            rel = x - F
            along = rel @ dvec
            free_idx = np.nonzero(along < 0.0)[0]
            last_free = int(free_idx.max()) if free_idx.size else 0
            seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
            strain = seg / L0 - 1.0
            ef = d.efc_force[: d.nefc]
            rows = np.nonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
            e_feed = min(last_free, N - 2)
            tension = abs(float(ef[rows[e_feed]])) if rows.size == N - 1 else float("nan")
            out_t.append(ts[k])
            out_wrap.append(_wrap_from_nodes(x[: last_free + 1], rods, r_eff, contact_margin_m))
            # leave point: the last node in contact with a rod, else the anchor
            lp = np.asarray(anchor, dtype=float)
            for j in range(last_free, 0, -1):
                if _near_any(x[j], rods, r_eff, contact_margin_m):
                    lp = x[j]
                    break
            out_leave.append(lp)
            out_free.append(float(np.linalg.norm(F - lp)))
            out_paid.append(float(seg[:last_free].sum()) + float(np.linalg.norm(F - x[last_free])))
            out_tension.append(tension)
            out_strain.append(float(np.max(np.abs(strain[: max(last_free, 1)]))))
        if k % frame_every == 0 or k == n_steps - 1:
            frames_t.append(ts[k])
            frames.append(d.flexvert_xpos.copy())
        if not np.all(np.isfinite(d.qpos)):
            break
    warnings = {
        warn_names[i]: int(d.warning[i].number)
        for i in range(len(warn_names))
        if d.warning[i].number > 0
    }
    ot = np.array(out_t)
    wrap = np.array(out_wrap)
    leave = np.array(out_leave)
    Pk = np.column_stack([np.interp(ot, t, P[:, j]) for j in range(3)])
    Bk = np.column_stack([np.interp(ot, t, Bn[:, j]) for j in range(3)])
    dl = leave - Pk
    dn = np.linalg.norm(dl, axis=1)
    sin_e = np.divide(np.sum(dl * Bk, axis=1), dn, out=np.zeros_like(dn), where=dn > 1e-12)
    elev = np.degrees(np.arcsin(np.clip(sin_e, -1, 1)))
    snag = np.abs(elev) > snag_angle_deg
    taut = ot >= (t_taut_s if t_taut_s is not None else ot[0])
    tens = np.array(out_tension)
    tmed = float(np.nanmedian(tens[taut])) if np.any(taut & np.isfinite(tens)) else float("nan")
    smax = float(np.max(np.array(out_strain)[taut])) if taut.any() else float("nan")
    gates = {
        "no_warnings": {"value": warnings, "limit": {}, "passed": not warnings},
        "edge_strain_max": {"value": smax, "limit": GATE_STRAIN, "passed": smax < GATE_STRAIN},
        "tension_at_spool_N": {
            "value": tmed,
            "limit": [tension_N * (1 - GATE_TENSION), tension_N * (1 + GATE_TENSION)],
            "passed": bool(abs(tmed - tension_N) <= GATE_TENSION * tension_N),
        },
        "finished": {"value": float(ts[k]), "limit": float(ts[-1]), "passed": k == n_steps - 1},
    }
    valid = all(g["passed"] for g in gates.values())
    # events: first contact = first sample with a wrap above the unwrap tolerance
    from ropewind.winding.rope import RopeEvent

    names = [str(r.name) for r in rods]
    events = []
    for i, nm in enumerate(names):
        hit = np.nonzero(wrap[:, i] > unwrap_tolerance_deg)[0]
        if hit.size:
            events.append(RopeEvent(float(ot[hit[0]]), "push", nm, 0.0))
    events.sort(key=lambda e: e.t)
    last = np.full(ot.size, -1, dtype=np.int64)
    options = dict(
        rope_radius_m=rope_radius_m, snag_angle_deg=snag_angle_deg, tension_N=tension_N,
        node_spacing_m=node_spacing_m, node_mass_kg=node_mass_kg, timestep_s=timestep_s,
        solref_s=solref_s, rope_length_m=rope_length_m, tolerance_deg=tolerance_deg,
    )  # fmt: skip
    res = _assemble(
        ot, Pk, wrap, np.array(out_free), np.array(out_paid), leave, elev, snag, last,
        events, rods, names, tolerance_deg, unwrap_tolerance_deg, t_taut_s, options,
        method="mujoco", valid=valid, gates=gates,
    )  # fmt: skip
    res.extras.update(
        frames_t=np.array(frames_t), frames=np.array(frames), xml=xml, tension_N=tens,
        spool=Pk, spool_axis=Bk, warnings=warnings,
    )  # fmt: skip
    return res


def _near_any(x, rods, r_eff, margin) -> bool:
    for i, rod in enumerate(rods):
        base = np.asarray(rod.base, dtype=float)
        a = np.asarray(rod.axis, dtype=float)
        a = a / np.linalg.norm(a)
        dd = x - base
        h = float(dd @ a)
        if -margin < h < rod.length_m + margin and np.linalg.norm(dd - h * a) < r_eff[i] + margin:
            return True
    return False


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
    vb = np.array(m.flex_vertbodyid)
    mocap = int(m.body_mocapid[m.body("spool").id])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    renderer = mujoco.Renderer(m, height, width)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = np.mean(extras["frames"][0], axis=0)
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    x0 = np.array(m.body_pos[vb])

    def draw(k):
        x = extras["frames"][k]
        # vertex bodies have 3 slide joints: qpos = displacement from the initial position
        for j, bi in enumerate(vb):
            if bi > 0:
                adr = m.jnt_qposadr[m.body_jntadr[bi]]
                d.qpos[adr : adr + 3] = x[j] - x0[j]
        tk = extras["frames_t"][k]
        d.mocap_pos[mocap] = [np.interp(tk, res.t, extras["spool"][:, c]) for c in range(3)]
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
