"""Generate the acceptance-test scenarios of "make the rope really wind" (tests/sim/scenarios/).

Writes, next to this script, one scenario TOML and one points CSV (header ``x,y,z``) each:

* ``tilted_and_vertical``: a vertical rod V and a rod T tilted 30 deg from vertical, leaning
  radially away from the robot, 1 turn each; the path loops 1.45 turns around V in its normal
  (horizontal) plane, moves over to T, loops 1.45 turns around T in the plane normal to T's axis.
* ``horizontal_two_turns``: one horizontal rod H (free end towards the robot, like rod B of the
  default scenario), ``turns = 2``; the path circles it 2.6 times in the plane normal to its axis,
  as a helix advancing 12 mm per turn along the rod (towards its mounted base) so loops never
  cross.
* ``short_of_turns``: a vertical rod S with ``turns = 3`` and a path that circles it only 1.7
  times: the run must fail with rod S named and the shortfall (about 1.3 turns).

Run::

    python tests/sim/scenarios/make_scenarios.py          # (re)writes the 6 files
    python tests/sim/scenarios/make_scenarios.py --check  # also prints path length, spline
                                                          # deviation and clearances

Conventions (docs/scenario.md): base frame at the robot shoulder (DH frame 0), z up, SI units;
the table top is at z = -0.3105 m. Every loop is a helix of radius ``LOOP_R`` about its rod's axis
in the plane normal to that axis, counter-clockwise about the axis (right-hand rule; for the
vertical rods: counter-clockwise seen from above, like rods A and C of the default scenario).
Pieces are joined by quintic (minimum-jerk) Hermite blends that match position, tangent and
curvature, so the intended path is C2 without corners; the points are taken from it at equal
arc-length spacing ``SPACING_M`` (about 16 per turn), and the C3 quartic spline of ropewind
interpolates them.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ropewind.scenarios.generate_three_rods_teach import end_geometry, hermite_blend

HERE = Path(__file__).resolve().parent

TABLE_Z = -0.3105  # table top [m]
ROD_RADIUS = 0.015  # [m], as the default scenario's rods
SPOOL_RADIUS = 0.03  # [m], the default rope.spool_radius_m
LOOP_R = 0.075  # TCP distance from the rod axis [m]: rod 0.015 + spool 0.03 + 0.03 clearance
SPACING_M = 0.03  # arc-length spacing of the path points [m]: 2 pi 0.075 / 0.03 = 15.7 per turn
DENSE = 4000  # samples per piece of the intended path
TILT_DEG = 30.0  # tilt of rod T from vertical
LEAD_IN_M = 0.12  # straight lead-in along the first loop's start tangent [m]
ANCHOR_GAP_M = 0.07  # anchor distance from the path start [m]


# --------------------------------------------------------------------------- geometry helpers
def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Rod:
    name: str
    base: np.ndarray
    axis: np.ndarray  # unit, base -> free end
    length: float
    turns: int
    comment: str

    def plane(self) -> tuple[np.ndarray, np.ndarray]:
        """Orthonormal (u, w) spanning the plane normal to the axis, u x w = axis. u is the
        radial direction from the robot's z axis projected on that plane, so for an upright or
        tilted rod phi = 0 is the side facing away from the robot and phi = 180 deg the side
        facing it; for a horizontal rod pointing at the robot u is horizontal (a x z)."""
        a = self.axis
        r = unit([self.base[0], self.base[1], 0.0])  # radial direction from the robot's z axis
        u = r - (r @ a) * a
        if np.linalg.norm(u) < 1e-9:  # axis radial (horizontal rod pointing at the robot)
            u = np.array([0.0, 0.0, 1.0]) - a[2] * a
            u = np.cross(a, u)  # horizontal, normal to the axis
        u = unit(u)
        return u, np.cross(a, u)

    def point(self, s: float) -> np.ndarray:
        """The point of the axis at distance s from the base [m]."""
        return self.base + s * self.axis


def helix(rod: Rod, s0: float, phi0_deg: float, turns: float, pitch: float, r: float = LOOP_R):
    """Counter-clockwise (about the rod axis) helix of radius r around the rod, starting at
    angle phi0 (0: side away from the robot) at distance s0 along the axis, advancing
    ``pitch`` [m] along the axis per turn (negative: towards the base)."""
    u, w = rod.plane()
    phi = math.radians(phi0_deg) + 2.0 * math.pi * turns * np.linspace(0.0, 1.0, DENSE)
    s = s0 + pitch * (phi - phi[0]) / (2.0 * math.pi)
    c = rod.base + s[:, None] * rod.axis
    return c + r * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w)


def hermite(p0, t0, k0, p1, t1, k1, scale: float, n: int = DENSE) -> np.ndarray:
    """The default scenario's quintic (minimum-jerk) Hermite transition, densely sampled."""
    return hermite_blend(p0, t0, k0, p1, t1, k1, scale, n)


def blend(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Transition from the end of piece a to the start of piece b (C2 at both ends)."""
    pa, ta, ka = end_geometry(a, True)
    pb, tb, kb = end_geometry(b, False)
    return hermite(pa, ta, ka, pb, tb, kb, float(np.linalg.norm(pb - pa)))


def lead_in(b: np.ndarray, length: float) -> np.ndarray:
    """A straight lead-in of ``length`` [m] along the start tangent of piece b, blending into
    its curvature (so the spline's natural end condition, zero curvature, fits)."""
    pb, tb, kb = end_geometry(b, False)
    start = pb - length * tb
    return hermite(start, tb, np.zeros(3), pb, tb, kb, length)


def anchor_near(start: np.ndarray, rod: Rod, dist: float) -> np.ndarray:
    """A point ``dist`` [m] beyond ``start``, away from the rod's axis, in the plane normal to
    the axis through ``start``."""
    c = rod.base + ((start - rod.base) @ rod.axis) * rod.axis
    return start + dist * unit(start - c)


def lead_out(a: np.ndarray, length: float) -> np.ndarray:
    """A straight-ish lead-out continuing piece a with fading curvature."""
    pa, ta, ka = end_geometry(a, True)
    p1 = pa + length * ta + 0.3 * length**2 * ka
    return hermite(pa, ta, ka, p1, unit(p1 - pa), np.zeros(3), length)


def chain(*pieces: np.ndarray) -> np.ndarray:
    """Concatenate pieces that share their end points."""
    return np.concatenate([pieces[0]] + [p[1:] for p in pieces[1:]])


def resample(path: np.ndarray, spacing: float = SPACING_M) -> np.ndarray:
    """Points at equal arc length along the dense path (first and last point kept)."""
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))))
    n = max(3, int(round(s[-1] / spacing)) + 1)
    si = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(si, s, path[:, j]) for j in range(3)])


def rod_axis_distance(P: np.ndarray, rod: Rod) -> np.ndarray:
    """Distance of points from the rod's axis segment [m]."""
    a, b = rod.base, rod.base + rod.length * rod.axis
    t = np.clip(((P - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * (b - a)), axis=1)


# --------------------------------------------------------------------------- the scenarios
@dataclass(frozen=True)
class Design:
    name: str
    title: str  # first comment lines of the TOML
    rods: tuple[Rod, ...]
    anchor: np.ndarray
    anchor_comment: str
    path: np.ndarray  # dense intended path
    path_comment: str


def tilted_and_vertical() -> Design:
    rv = Rod(
        "V",
        np.array([0.47, 0.24, TABLE_Z]),
        np.array([0.0, 0.0, 1.0]),
        0.30,
        1,
        "vertical, left (like rod A of the default scenario)",
    )
    base_t = np.array([0.40, -0.24, TABLE_Z])
    r_t = unit([base_t[0], base_t[1], 0.0])
    tilt = math.radians(TILT_DEG)
    axis_t = math.sin(tilt) * r_t + math.cos(tilt) * np.array([0.0, 0.0, 1.0])
    rt = Rod(
        "T",
        base_t,
        axis_t,
        0.30,
        1,
        "tilted 30 deg from vertical, leaning radially away from the robot (tip at z = -0.051)",
    )
    # Around V: z -0.150 -> -0.1355 (the helix rises 10 mm per turn), starting at phi = 18 deg
    # so that after 1.45 turns it ends on the robot side (phi = 180 deg), heading towards T.
    loop_v = helix(rv, 0.1605, 18.0, 1.45, 0.010)
    # Around T: centred 0.16 m up its axis, starting on the robot side (phi = 180 deg) where the
    # rope arrives from V, 1.45 turns, advancing 10 mm per turn up the rod.
    loop_t = helix(rt, 0.16, 180.0, 1.45, 0.010)
    lead = lead_in(loop_v, LEAD_IN_M)
    path = chain(lead, loop_v, blend(loop_v, loop_t), loop_t, lead_out(loop_t, 0.10))
    return Design(
        "tilted_and_vertical",
        "A vertical rod V and a rod T tilted 30 deg from vertical (leaning away from the robot),\n"
        "one turn of rope each. The path loops 1.45 turns around V in its normal (horizontal)\n"
        "plane, moves over to T, and loops 1.45 turns around T in the plane normal to T's axis.",
        (rv, rt),
        anchor_near(lead[0], rv, ANCHOR_GAP_M),
        f"fixed rope end, {ANCHOR_GAP_M * 100:.0f} cm beyond the path start (away from V), "
        "at V's winding height",
        path,
        f"{LEAD_IN_M:.2f} m lead-in towards V, 1.45 turns around V counter-clockwise seen from\n"
        "above (z -0.150 -> -0.136), transition to T's robot side, 1.45 turns around T in the\n"
        "plane normal to its axis (counter-clockwise about the axis, 10 mm per turn up the rod),\n"
        "0.10 m lead-out",
    )


def horizontal_two_turns() -> Design:
    rh = Rod(
        "H",
        np.array([0.80, 0.0, -0.10]),
        np.array([-1.0, 0.0, 0.0]),
        0.22,
        2,
        "horizontal, free end towards the robot (like rod B of the default scenario)",
    )
    # Axis point at x = 0.64: s = 0.16 from the base; the helix advances towards the base
    # (x increasing, s decreasing) by 12 mm per turn: x 0.640 -> 0.671. phi = 0 is the +y side;
    # counter-clockwise about the axis (-x) runs +y -> -z -> -y -> +z.
    loop = helix(rh, 0.16, 0.0, 2.6, -0.012)
    lead = lead_in(loop, LEAD_IN_M)
    path = chain(lead, loop, lead_out(loop, 0.15))
    return Design(
        "horizontal_two_turns",
        "One horizontal rod H (free end towards the robot), two turns of rope. The path circles\n"
        "H 2.6 times in the plane normal to its axis as a helix advancing 12 mm per turn towards\n"
        "the rod's mounted base, so the loops do not cross.",
        (rh,),
        anchor_near(lead[0], rh, ANCHOR_GAP_M),
        f"fixed rope end, {ANCHOR_GAP_M * 100:.0f} cm beyond the path start (away from H), "
        "in H's winding plane",
        path,
        f"{LEAD_IN_M:.2f} m lead-in (downwards, on the +y side of H), 2.6 turns around H "
        "(+y -> -z -> -y -> +z,\nx 0.640 -> 0.671), 0.15 m lead-out",
    )


def short_of_turns() -> Design:
    rs = Rod(
        "S",
        np.array([0.52, 0.10, TABLE_Z]),
        np.array([0.0, 0.0, 1.0]),
        0.30,
        3,
        "vertical; three turns required, the path gives only 1.7",
    )
    # Starts on the far side of S (phi = 0) after a lead-in along that side, so that neither the
    # lead-in nor the lead-out comes closer to the shoulder than 0.47 m (elbow q4 within 15 deg
    # of its 120 deg limit below that) or farther than 0.72 m.
    loop = helix(rs, 0.1605, 0.0, 1.7, 0.010)
    lead = lead_in(loop, 0.30)
    path = chain(lead, loop, lead_out(loop, 0.15))
    return Design(
        "short_of_turns",
        "A vertical rod S that needs three turns of rope, but the path circles it only 1.7 times:\n"
        "the run must fail, naming rod S and the shortfall (about 1.3 turns).",
        (rs,),
        anchor_near(lead[0], rs, ANCHOR_GAP_M),
        f"fixed rope end, {ANCHOR_GAP_M * 100:.0f} cm beyond the path start (away from S), "
        "at S's winding height",
        path,
        "0.30 m lead-in along the far side of S, 1.7 turns around S counter-clockwise seen from\n"
        "above (z -0.150 -> -0.133), 0.15 m lead-out",
    )


DESIGNS = (tilted_and_vertical, horizontal_two_turns, short_of_turns)


# --------------------------------------------------------------------------- writing
def fmt_vec(v) -> str:
    """[x, y, z] with up to 4 decimals, at least one."""
    out = []
    for x in v:
        s = f"{x:.4f}".rstrip("0")
        out.append(s + "0" if s.endswith(".") else s)
    return "[" + ", ".join(o.replace("-0.0", "0.0") if float(o) == 0 else o for o in out) + "]"


def toml_text(d: Design, csv_name: str, n_points: int, length: float) -> str:
    lines = [f"# {line}" for line in d.title.splitlines()]
    lines += [
        "# Acceptance test scenario; generated by make_scenarios.py (do not edit by hand:",
        "# change the script and rerun it). Format: docs/scenario.md.",
        "# Base frame: DH frame 0 at the robot shoulder, z up; table top at z = -0.3105 m.",
        "# SI units.",
        f"# Check before simulating: ropewind plan {csv_name} --scenario {d.name}.toml",
        "# (ropewind plan reads the points CSV, not the TOML).",
        f'name = "{d.name.replace("_", "-")}"',
        "",
        "[path]",
        f"# {n_points} points (~16 per turn), {length:.2f} m, "
        f"~{length / 0.07:.0f} s at v_max = 0.07 m/s:",
    ]
    lines += [f"# {line}" for line in d.path_comment.splitlines()]
    lines += [
        f'points_file = "{csv_name}"   # columns x,y,z [m]; relative to this file',
        "",
    ]
    for rod in d.rods:
        lines += [
            f"# {rod.comment}",
            "[[rods]]",
            f'name = "{rod.name}"',
            f"base = {fmt_vec(rod.base)}",
            f"axis = {fmt_vec(rod.axis)}",
            f"length_m = {rod.length}",
            f"radius_m = {ROD_RADIUS}",
            f"turns = {rod.turns}",
            "",
        ]
    lines += [
        "[orientation]",
        'frame = "fs"                          # "fs" Frenet-Serret or "pt" parallel transport',
        "",
        "[rope]",
        f"# {d.anchor_comment}",
        f"anchor = {fmt_vec(d.anchor)}",
        "tension_N = 6.0",
        f"spool_radius_m = {SPOOL_RADIUS}                 # average spool radius r_a",
        "",
        "[motion]                              # thesis §4.7 (the defaults)",
        "v_max_m_s = 0.07",
        "",
    ]
    return "\n".join(lines)


def write(d: Design, check: bool) -> None:
    pts = resample(d.path)
    csv_name = f"{d.name}_points.csv"
    seg = np.linalg.norm(np.diff(d.path, axis=0), axis=1)
    length = float(seg.sum())
    header = [
        f"# Path points of {d.name}.toml, generated by make_scenarios.py; base frame at the",
        "# shoulder, x y z [m].",
        "x,y,z",
    ]
    rows = [f"{x:.6f},{y:.6f},{z:.6f}" for x, y, z in pts]
    (HERE / csv_name).write_text("\n".join(header + rows) + "\n", encoding="utf-8")
    (HERE / f"{d.name}.toml").write_text(toml_text(d, csv_name, len(pts), length), encoding="utf-8")
    print(f"{d.name}: {len(pts)} points, intended path {length:.3f} m")
    if check:
        from ropewind.path import QuarticSpline

        curve = QuarticSpline(pts)
        P = curve(np.linspace(0.0, 1.0, 20001))
        # deviation of the spline from the intended path (nearest dense sample)
        dev = max(float(np.min(np.linalg.norm(d.path - p, axis=1))) for p in P[::20])
        print(
            f"  spline length {curve.length:.3f} m, max deviation from the intended path "
            f"{dev * 1e3:.2f} mm, max |p| from the shoulder "
            f"{np.linalg.norm(P, axis=1).max():.3f} m"
        )
        for rod in d.rods:
            dist = rod_axis_distance(P, rod)
            print(
                f"  rod {rod.name}: min TCP distance from the axis {dist.min() * 1e3:.1f} mm "
                f"(need >= {(ROD_RADIUS + SPOOL_RADIUS + 0.015) * 1e3:.0f} mm)"
            )
        print(f"  anchor to path start {np.linalg.norm(d.anchor - pts[0]) * 1e3:.0f} mm")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="print spline and clearance checks")
    args = ap.parse_args(argv)
    for make in DESIGNS:
        write(make(), args.check)


if __name__ == "__main__":
    main()
