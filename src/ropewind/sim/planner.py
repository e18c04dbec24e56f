"""Plan the winding from the rods (``[path] plan = "rods"``): a path without teach-in.

The thesis' pipeline stays (§4.4–4.7): points → C³ quartic spline → FS/PT frames → controller;
only the points are made here instead of taught. The geometry -- a loop (helix) about each rod,
belt-like tangent transitions between rods, the entry from the rope anchor and a lead-out -- is
:mod:`ropewind.winding.loops`. This module chooses what the user left open and proves the plan:

1. **Per rod, before any robot model**: the heights along the rod where a loop fits (the spool
   clear of the rod's base, its free end and the table), the loop radius (``loop_radius_m`` or
   R = rod radius + spool radius + ``clearance_m`` + 20 mm (5 mm for the spline and the path
   following, 15 mm so that the spool turns slower; then the tightest, then a wider one), the
   loop's clearance to every other rod, and the reach of the
   arm (wrist centre within the annulus the upper arm and forearm span, the elbow kept
   ``ELBOW_MARGIN_DEG`` from stretched). A rod that fails all of them refuses the plan, naming
   the rod and the reason. The default height is where the rope arriving from the anchor or
   the previous rod meets the rod's axis at right angles (so it is laid normal to the rod).
2. **The wrap**: the taut-rope tracker (:mod:`ropewind.winding.rope`) runs along the spline
   at v_max; each loop gets whole extra turns until every rod's predicted wrap reaches
   360°·turns + ``wrap_margin_deg`` (and loses turns it does not need).
3. **The proof**: the candidate goes through exactly what a run does before it moves -- the
   planned traversal at the run's timing with the run's spool law
   (:func:`~ropewind.sim.setup.plan_traversal`), the joint reference by analytic IK with the
   arm angle search (:func:`~ropewind.sim.setup.plan_reference`) and the whole pre-flight
   (:func:`~ropewind.sim.preflight.check_plan`: joint, velocity and torque limits at v_max,
   singularities, clearance, the feasible neighbourhood 1 − κ·d, the predicted winding and its
   snags) -- for every frame that will run, plus the planner's own stricter checks (the wrap
   margin, ``clearance_m`` to every rod, the table and the robot's base). Only a candidate that
   passes all of them is returned; otherwise the next candidate (height, loop radius, winding
   senses) is tried, and when none is left the plan is refused with the reason of the best one.

So the pre-flight never rejects a plan the planner made: the planner ran it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ropewind.control.reference import JointReference
from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.path import QuarticSpline
from ropewind.sim.config import PathConfig
from ropewind.sim.preflight import (
    BASE_RADIUS_M,
    ELBOW_MARGIN_DEG,
    PreflightReport,
    point_segment_distance,
    preflight,
    segment_distance,
)
from ropewind.sim.rope_check import scenario_rope_options
from ropewind.sim.scenario import Scenario
from ropewind.sim.setup import PlannedTraversal, build_setup, robot_for, theta_of_arc_length
from ropewind.winding.loops import Route, axis_basis, route_points
from ropewind.winding.rope import check_rope

__all__ = [
    "PlanRefused",
    "RodPlan",
    "RodsPlan",
    "plan_rods",
    "resolve_plan",
    "DEFAULT_PITCH_M",
    "LEAD_OUT_M",
]

DEFAULT_PITCH_M = 0.012  # three diameters of the default 4 mm rope: turns never cross
LEAD_OUT_M = 0.10  # straight lead-out after the last rod [m]
SPACING_M = 0.02  # distance of the planned points [m]
FOLLOW_ALLOWANCE_M = 0.005  # loop radius beyond the clearance: spline and path following [m]
RADIUS_STEPS_M = (0.015, 0.0, 0.03)  # loop radii tried above the smallest one, in order [m]
# (15 mm more first: the tightest loop turns the spool fastest, and its wrist torques were the
# first limit met, |tau|/tau_max 1.09 on the three-rod layout at the smallest radius)
MAX_PROOFS = 8  # candidates taken through the whole pre-flight before the plan is refused
MAX_WRAP_ROUNDS = 6  # rounds of adding or removing turns
MAX_TURN_RETRIES = 2  # proofs of one candidate with the turns its proof found missing


class PlanRefused(InvalidInputError):
    """The rods cannot be wound as asked: nothing was planned and nothing moves.

    Attributes:
        reason: one paragraph: the rod (or rods) and why.
        rod: the rod's name, or None.
    """

    def __init__(self, reason: str, rod: str | None = None) -> None:
        self.reason = reason
        self.rod = rod
        super().__init__(f"cannot plan the winding: {reason}")


@dataclass(frozen=True)
class RodPlan:
    """The plan for one rod.

    Attributes:
        name: the rod.
        direction: "ccw" or "cw" about the rod's axis.
        height_m: where the loop starts along the rod from its base [m].
        loop_radius_m: the TCP's distance from the axis [m].
        pitch_m: advance along the axis per turn [m] (signed: negative towards the base).
        loop_turns: turns the TCP travels about the rod [-].
        turns: turns required (the rod's ``turns``).
        predicted_wrap_deg: the wrap the tracker predicts along the planned traversal [deg]
            (the smallest over the frames proved).
        margin_deg: predicted wrap − 360°·turns [deg].
        clearance_mm: least gap between the spool and this rod's surface along the path [mm].
    """

    name: str
    direction: str
    height_m: float
    loop_radius_m: float
    pitch_m: float
    loop_turns: float
    turns: float
    predicted_wrap_deg: float
    margin_deg: float
    clearance_mm: float


@dataclass(frozen=True)
class RodsPlan:
    """A proved plan (:func:`plan_rods`).

    Attributes:
        scenario: the scenario with the planned path as inline points (``path.points``;
            the planner's keys removed): what runs.
        rods: per rod its :class:`RodPlan`, in winding order.
        route: the geometry (:class:`~ropewind.winding.loops.Route`).
        curve: the C³ spline through the points.
        preflight: per frame proved its pre-flight report.
        traversal: the planned traversal of the first frame proved.
        reference: the joint reference of the first frame proved.
        table_clearance_mm: least gap between the spool and the table [mm].
        base_clearance_mm: least gap between the spool and the robot's base [mm].
        candidates: candidates taken through the pre-flight (the last one passed).
    """

    scenario: Scenario
    rods: tuple[RodPlan, ...]
    route: Route
    curve: QuarticSpline
    preflight: dict[str, PreflightReport]
    traversal: PlannedTraversal
    reference: JointReference
    table_clearance_mm: float
    base_clearance_mm: float
    candidates: int

    @property
    def points(self) -> np.ndarray:
        """The planned path points [m], shape (N, 3)."""
        return self.route.points

    def to_dict(self) -> dict:
        """The plan as JSON-compatible data (``plan.json``)."""
        return {
            "n_points": int(len(self.points)),
            "path_length_m": float(self.curve.length),
            "rods": [dataclasses.asdict(r) for r in self.rods],
            "table_clearance_mm": self.table_clearance_mm,
            "base_clearance_mm": self.base_clearance_mm,
            "candidates": self.candidates,
            "preflight": {f: rep.to_dict() for f, rep in self.preflight.items()},
        }


# --------------------------------------------------------------------------- geometry helpers
def _rod_gap(P: np.ndarray, rod) -> np.ndarray:
    """Distance of points P (M, 3) to a rod's surface (finite cylinder) [m], shape (M,)."""
    a = np.asarray(rod.base, dtype=float)
    return point_segment_distance(P, a, a + rod.length_m * np.asarray(rod.axis)) - rod.radius_m


@dataclass(frozen=True)
class _Cell:
    """What the planner needs of the robot and the scene."""

    shoulder: np.ndarray  # shoulder position, base frame [m]
    reach_max: float  # wrist centre's largest distance from the shoulder [m]
    reach_min: float
    tool_offset: float
    z_table: float  # the mounting plane, base frame [m]
    base_top: float  # top of the base cylinder (the shoulder) [m]
    r_spool: float
    clearance: float


def _cell(sc: Scenario, robot) -> _Cell:
    d3, d5 = float(robot.params.dh.d[2]), float(robot.params.dh.d[4])
    q4_stretch = math.radians(ELBOW_MARGIN_DEG)
    q4_fold = float(min(abs(robot.q_min[3]), abs(robot.q_max[3])))
    # Law of cosines: shoulder-elbow-wrist with the elbow angle q4 (thesis §2.2, Eq. 2.28).
    reach = lambda q4: math.sqrt(d3 * d3 + d5 * d5 + 2.0 * d3 * d5 * math.cos(q4))  # noqa: E731
    shoulder = np.asarray(robot.T_base_shoulder[:3, 3], dtype=float)
    z_table = float(shoulder[2] - robot.params.base_to_shoulder)
    return _Cell(shoulder, reach(q4_stretch), reach(q4_fold), float(robot.tool_offset),
                 z_table, float(shoulder[2]), sc.rope.spool_radius_m,
                 sc.path.clearance_m)  # fmt: skip


def _wrist(P: np.ndarray, axis: np.ndarray, cell: _Cell) -> np.ndarray:
    """Wrist centres of TCP points P with the spool axis ≈ −axis (the rope-plane prior on a
    loop, thesis §4.5.3 about the rod's axis): TCP = wrist + tool_offset·B."""
    return P + cell.tool_offset * axis


def _reach_problem(P: np.ndarray, axis: np.ndarray, cell: _Cell) -> str | None:
    r = np.linalg.norm(_wrist(P, axis, cell) - cell.shoulder, axis=1)
    if r.max() > cell.reach_max:
        return (f"its loop is {r.max():.3f} m from the shoulder; the arm reaches "
                f"{cell.reach_max:.3f} m")  # fmt: skip
    if r.min() < cell.reach_min:
        return (f"its loop comes within {r.min():.3f} m of the shoulder; the arm folds to "
                f"{cell.reach_min:.3f} m at the least")  # fmt: skip
    return None


def _below_table(P: np.ndarray, cell: _Cell) -> float:
    """Least gap of the spool (a sphere of the spool radius about P) above the table [m]."""
    return float(P[:, 2].min() - cell.r_spool - cell.z_table)


def _base_gap(P: np.ndarray, cell: _Cell) -> float:
    """Least gap of the spool to the robot's base cylinder (radius BASE_RADIUS_M about z0, from
    the table to the shoulder) [m]."""
    a = np.array([0.0, 0.0, cell.z_table])
    b = np.array([0.0, 0.0, cell.base_top])
    return float(point_segment_distance(P, a, b).min() - BASE_RADIUS_M - cell.r_spool)


# --------------------------------------------------------------------------- per-rod options
@dataclass(frozen=True)
class _RodOption:
    height: float  # loop start along the axis [m]
    radius: float
    pitch: float  # signed


def _loop_probe(rod, radius: float, h0: float, pitch: float, turns: float) -> np.ndarray:
    """Points of a loop of ``turns`` turns from height h0 (every 10°), for the screens."""
    e1, e2, a = axis_basis(rod.axis)
    tau = np.linspace(0.0, 2.0 * math.pi * turns, max(8, int(36 * turns)))
    h = h0 + pitch * tau / (2.0 * math.pi)
    base = np.asarray(rod.base, dtype=float)
    return base + np.outer(np.cos(tau), radius * e1) + np.outer(np.sin(tau), radius * e2) \
        + np.outer(h, a)  # fmt: skip


def _rod_options(sc: Scenario, i: int, toward: np.ndarray, cell: _Cell) -> list[_RodOption]:
    """The loops that fit rod i, best first, or PlanRefused naming the rod and why."""
    rod = sc.rods[i]
    a = np.asarray(rod.axis, dtype=float)
    pc = sc.path
    clear = pc.clearance_m
    pitch_abs = DEFAULT_PITCH_M if pc.pitch_m is None else pc.pitch_m
    # A loop's turns: what the rod needs and a little; whole extra turns are added later and
    # are checked again on the spline.
    n_turns = rod.turns + pc.wrap_margin_deg / 360.0 + 0.5
    advance = pitch_abs * n_turns
    r_min = rod.radius_m + cell.r_spool + clear + FOLLOW_ALLOWANCE_M
    if pc.loop_radius_m is not None:
        radii = [pc.loop_radius_m]
        if pc.loop_radius_m < rod.radius_m + cell.r_spool + clear:
            raise PlanRefused(
                f"rod {rod.name}: loop_radius_m {pc.loop_radius_m:g} m leaves the spool "
                f"{(pc.loop_radius_m - rod.radius_m - cell.r_spool) * 1e3:.0f} mm from the rod; "
                f"clearance_m asks for {clear * 1e3:.0f} mm (loop radius >= "
                f"{rod.radius_m + cell.r_spool + clear:.3f} m)", rod.name)  # fmt: skip
    else:
        radii = [r_min + s for s in RADIUS_STEPS_M]
    # Heights where the spool clears the base end and the free end of the rod.
    h_lo = cell.r_spool + clear
    h_hi = rod.length_m - cell.r_spool - clear
    if h_hi - h_lo < advance:
        raise PlanRefused(
            f"rod {rod.name}: {rod.length_m * 1e3:.0f} mm long; the spool needs "
            f"{(2 * (cell.r_spool + clear) + advance) * 1e3:.0f} mm of it (spool diameter, "
            f"clearance_m at both ends and {n_turns:.1f} turns at {pitch_abs * 1e3:.0f} mm pitch)",
            rod.name,
        )
    if rod.wind_height_m is not None:
        heights = [rod.wind_height_m]
    else:
        # Where the arriving rope meets the axis at right angles, then either side of it.
        h_perp = float((toward - np.asarray(rod.base)) @ a)
        mid = 0.5 * (h_lo + h_hi)
        heights = [h_perp, h_perp - 0.03, h_perp + 0.03, mid]
    options: list[_RodOption] = []
    problems: list[str] = []
    for h in heights:
        # Advance towards the base if there is room (the rope rests on the turns below).
        if h - advance >= h_lo and h <= h_hi:
            h0, pitch = h, -pitch_abs
        elif h >= h_lo and h + advance <= h_hi:
            h0, pitch = h, pitch_abs
        elif rod.wind_height_m is not None:
            problems.append(
                f"wind_height_m {h:g} m: the loop needs {h_lo:.3f}-{h_hi:.3f} m along the rod "
                f"and {advance * 1e3:.0f} mm to advance ({n_turns:.1f} turns)"
            )
            continue
        else:
            h0 = float(np.clip(h, h_lo + advance, h_hi))
            pitch = -pitch_abs
        for R in radii:
            P = _loop_probe(rod, R, h0, pitch, n_turns)
            problem = _reach_problem(P, a, cell)
            if problem is None and _below_table(P, cell) < clear:
                problem = (f"at {h0:.3f} m along it the spool comes "
                           f"{_below_table(P, cell) * 1e3:.0f} mm from the table "
                           f"(clearance_m {clear * 1e3:.0f} mm)")  # fmt: skip
            if problem is None and _base_gap(P, cell) < clear:
                problem = (f"its loop passes {_base_gap(P, cell) * 1e3:.0f} mm from the robot's "
                           f"base (clearance_m {clear * 1e3:.0f} mm)")  # fmt: skip
            if problem is None:
                problem = _other_rods_problem(sc, i, P, cell)
            if problem is None:
                opt = _RodOption(h0, R, pitch)
                if opt not in options:
                    options.append(opt)
            else:
                problems.append(problem)
    if not options:
        first = problems[0]
        raise PlanRefused(first if first.startswith("rods ") else f"rod {rod.name}: {first}",
                          rod.name)  # fmt: skip
    return options


def _other_rods_problem(sc: Scenario, i: int, P: np.ndarray, cell: _Cell) -> str | None:
    rod = sc.rods[i]
    for k, other in enumerate(sc.rods):
        if k == i:
            continue
        gap = float(_rod_gap(P, other).min()) - cell.r_spool
        if gap < cell.clearance:
            a_i = np.asarray(rod.base, float)
            a_k = np.asarray(other.base, float)
            apart = segment_distance(a_i, a_i + rod.length_m * np.asarray(rod.axis), a_k,
                                     a_k + other.length_m * np.asarray(other.axis)) \
                - rod.radius_m - other.radius_m  # fmt: skip
            need = 2.0 * (cell.r_spool + cell.clearance)
            return (f"rods {rod.name} and {other.name}: {apart * 1e3:.0f} mm apart, the spool "
                    f"needs {need * 1e3:.0f} mm to pass (its diameter and clearance_m on both "
                    f"sides)")  # fmt: skip
    return None


# --------------------------------------------------------------------------- candidates
def _senses(sc: Scenario) -> list[tuple[int, ...]]:
    """Winding senses to try: the given ones; open ones: all ccw, all cw, alternating."""
    fixed = [None if r.direction is None else (1 if r.direction == "ccw" else -1)
             for r in sc.rods]  # fmt: skip
    n = len(fixed)
    patterns = [(1,) * n, (-1,) * n, tuple((-1) ** k for k in range(n)),
                tuple(-((-1) ** k) for k in range(n))]  # fmt: skip
    out: list[tuple[int, ...]] = []
    for pat in patterns:
        s = tuple(f if f is not None else p for f, p in zip(fixed, pat, strict=True))
        if s not in out:
            out.append(s)
    return out


def _sample_traversal(curve: QuarticSpline, v: float, dt: float = 0.01):
    """Spool positions along the curve at the constant speed v [m/s] every dt [s]."""
    s = np.arange(0.0, curve.length, v * dt)
    s = np.append(s, curve.length)
    th = theta_of_arc_length(curve, s)
    return np.arange(s.size) * dt, curve(th)


def _predicted_wraps(sc: Scenario, curve: QuarticSpline) -> np.ndarray:
    """Final wrap per rod [deg] of the spline at v_max (positions only: the spool axis is held
    at the first rod's −axis and snags are not counted; the proof checks both)."""
    t, P = _sample_traversal(curve, sc.motion.v_max_m_s)
    opts = scenario_rope_options(sc)
    opts.update(t_taut_s=None, snag_angle_deg=90.0)
    axis = -np.asarray(sc.rods[0].axis, dtype=float)
    res = check_rope(t, P, axis, sc.rope.anchor, sc.rods, **opts)
    return np.array([r.final_wrap_deg for r in res.rods])


def _build(
    sc: Scenario, senses, options: Sequence[_RodOption], spans
) -> tuple[Route, QuarticSpline]:
    route = route_points(
        sc.rope.anchor, sc.rods, senses, [o.radius for o in options],
        [o.height for o in options], [o.pitch for o in options], spans,
        lead_out_m=LEAD_OUT_M, spacing_m=SPACING_M,
    )  # fmt: skip
    return route, QuarticSpline(route.points)


def _fit_turns(
    sc: Scenario, senses, options, progress, bonus: np.ndarray
) -> tuple[Route, QuarticSpline, str | None, np.ndarray]:
    """Whole extra turns per loop until each rod's predicted wrap (positions only, from the
    path start) reaches its target plus ``bonus`` [deg] (what the proof found the approach to
    the path start to cost); returns the route, its spline, a problem or None, and the wraps
    [deg] this prediction gives."""
    target = np.array([360.0 * r.turns + sc.path.wrap_margin_deg for r in sc.rods]) + bonus
    spans = [2.0 * math.pi * r.turns + math.radians(sc.path.wrap_margin_deg) for r in sc.rods]
    route, curve = _build(sc, senses, options, spans)
    for _ in range(MAX_WRAP_ROUNDS):
        progress("wrap", 0.0)
        wraps = _predicted_wraps(sc, curve)
        short = wraps < target
        spare = wraps > target + 360.0
        if not short.any() and not spare.any():
            return route, curve, None, wraps
        for i in range(len(spans)):
            loop_span = route.loops[i].span_rad
            if short[i]:
                spans[i] = loop_span + 2.0 * math.pi * math.ceil((target[i] - wraps[i]) / 360.0)
            elif spare[i] and loop_span - 2.0 * math.pi > 0.5 * math.pi:
                spans[i] = loop_span - 2.0 * math.pi
            else:
                spans[i] = loop_span
        route, curve = _build(sc, senses, options, spans)
    wraps = _predicted_wraps(sc, curve)
    if (wraps < target).any():
        i = int(np.argmin(wraps - target))
        return route, curve, (f"rod {sc.rods[i].name}: the rope reaches {wraps[i]:.0f} deg of "
                              f"the {target[i]:.0f} deg asked for"), wraps  # fmt: skip
    return route, curve, None, wraps


def _path_problem(sc: Scenario, curve: QuarticSpline, cell: _Cell) -> str | None:
    P = curve(np.linspace(0.0, 1.0, 4001))
    for rod in sc.rods:
        gap = float(_rod_gap(P, rod).min()) - cell.r_spool
        if gap < cell.clearance:
            return (f"rod {rod.name}: the path passes {gap * 1e3:.1f} mm from it "
                    f"(clearance_m {cell.clearance * 1e3:.0f} mm)")  # fmt: skip
    if _below_table(P, cell) < cell.clearance:
        return f"the path comes {_below_table(P, cell) * 1e3:.0f} mm from the table"
    if _base_gap(P, cell) < cell.clearance:
        return f"the path passes {_base_gap(P, cell) * 1e3:.0f} mm from the robot's base"
    return None


def _planned(sc: Scenario, points: np.ndarray) -> Scenario:
    """``sc`` with the planned points as its path and the planner's keys removed."""
    path = PathConfig(points=points, select_tolerance_m=sc.path.select_tolerance_m)
    rods = tuple(dataclasses.replace(r, direction=None, wind_height_m=None) for r in sc.rods)
    return dataclasses.replace(sc, path=path, rods=rods)


def _nearest_rod_phrase(sc: Scenario, position) -> str:
    """ " at rod X" for the rod nearest to ``position`` [m] (where the arm failed), or ""."""
    if position is None:
        return ""
    P = np.asarray(position, dtype=float).reshape(1, 3)
    gaps = [float(_rod_gap(P, rod)[0]) for rod in sc.rods]
    k = int(np.argmin(gaps))
    return f" at rod {sc.rods[k].name} ({gaps[k] * 1e3:.0f} mm from it)"


def _prove(sc: Scenario, planned: Scenario, curve: QuarticSpline, frames, target):
    """The run's own set-up and pre-flight (``build_setup``, ``preflight``: the approach, the
    planned traversal, the joint reference, every check) of the planned path for each frame,
    and the wrap margin: (reports per frame, the first frame's set-up, the least predicted wrap
    per rod [deg], the problem or None, the shortfall per rod [deg] when a short wrap is the
    only problem, else None)."""
    reports: dict[str, PreflightReport] = {}
    first = None
    wraps = np.full(len(sc.rods), np.inf)
    for fr in frames:
        run_sc = planned.with_frame(fr)
        try:
            setup = build_setup(run_sc, curve=curve)  # the spline of the planned points
        except InvalidInputError as e:  # e.g. a path point on the base z axis
            return reports, first, wraps, f"{fr.upper()}: {e}", None
        except UnreachableError as e:
            where = _nearest_rod_phrase(sc, e.position)
            return reports, first, wraps, f"{fr.upper()}: unreachable{where}: {e.reason}", None
        first = first or setup
        rep = preflight(setup)
        reports[fr] = rep
        pred = np.array([r["wrap_deg"] for r in rep.extras["winding"]["rods"]], dtype=float)
        wraps = np.minimum(wraps, pred)
        failed = [c for c in rep.checks if c.blocking and not c.passed]
        if failed:
            only_wraps = (
                all(c.name.startswith("winding_") for c in failed)
                and not (rep.extras["winding"]["snag_intervals"])
            )
            short = np.maximum(target - pred, 0.0) if only_wraps else None
            return reports, first, wraps, f"{fr.upper()}: pre-flight: " + "; ".join(
                f"{c.name}: {c.detail}" for c in failed), short  # fmt: skip
    short = wraps < target
    if short.any():
        i = int(np.argmax(short))
        return reports, first, wraps, (f"rod {sc.rods[i].name}: predicted wrap {wraps[i]:.0f} "
                                       f"deg of the {target[i]:.0f} deg asked for"),  \
            np.maximum(target - wraps, 0.0)  # fmt: skip
    return reports, first, wraps, None, None


def plan_rods(
    scenario: Scenario,
    frames: Sequence[str] | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> RodsPlan:
    """Plan and prove the winding of a ``plan = "rods"`` scenario (module docstring).

    Args:
        scenario: the scenario; its ``[path]`` has ``plan = "rods"``.
        frames: the frames the plan must pass with ("fs", "pt"); default: the scenario's.
        progress: called with (stage, fraction) while planning, or None.

    Returns:
        The proved :class:`RodsPlan`.

    Raises:
        PlanRefused: the rods cannot be wound (the rod and why, in one paragraph).
        InvalidInputError: the scenario's path is not ``plan = "rods"``.
    """
    sc = scenario
    if sc.path.plan != "rods":
        raise InvalidInputError(f'plan_rods needs [path] plan = "rods", got {sc.path.source}')
    frames = tuple(frames) if frames else (sc.orientation.frame,)
    report = progress or (lambda stage, fraction: None)
    robot = robot_for(sc)
    cell = _cell(sc, robot)
    # Per rod the loops that fit, each aimed at the rope arriving from before it.
    options: list[list[_RodOption]] = []
    toward = np.asarray(sc.rope.anchor, dtype=float)
    for i, rod in enumerate(sc.rods):
        opts = _rod_options(sc, i, toward, cell)
        options.append(opts)
        toward = np.asarray(rod.base, float) + opts[0].height * axis_basis(rod.axis)[2]
    target = np.array([360.0 * r.turns + sc.path.wrap_margin_deg for r in sc.rods])
    # Candidates: winding senses × (the first option of every rod, then one rod at a time on
    # its next option), at most MAX_PROOFS through the whole pre-flight.
    choices: list[tuple[int, ...]] = [tuple(0 for _ in options)]
    for i, opts in enumerate(options):
        for k in range(1, len(opts)):
            choices.append(tuple(k if j == i else 0 for j in range(len(options))))
    reasons: list[str] = []
    proofs = 0
    for senses, choice in itertools.product(_senses(sc), choices):
        if proofs >= MAX_PROOFS:
            break
        chosen = [options[i][k] for i, k in enumerate(choice)]
        bonus = np.zeros(len(sc.rods))
        proved = False
        for _ in range(MAX_TURN_RETRIES + 1):
            route, curve, problem, fit_wraps = _fit_turns(sc, senses, chosen, report, bonus)
            problem = problem or _path_problem(sc, curve, cell)
            if problem is not None or proofs >= MAX_PROOFS:
                break
            proofs += 1
            report("pre-flight", proofs / MAX_PROOFS)
            planned = _planned(sc, route.points)
            reports, first, wraps, problem, short = _prove(sc, planned, curve, frames, target)
            if problem is None:
                proved = True
                break
            if short is None:
                break
            # the same candidate with the turns it lacked: the proof (from the run's start,
            # the approach included) fell short of the fit's prediction (from the path start)
            bonus = np.where(short > 0.0, fit_wraps + short + 1.0 - target, bonus)
        if not proved:
            if problem is not None:
                reasons.append(problem)
            continue
        P = curve(np.linspace(0.0, 1.0, 4001))
        rods = tuple(
            RodPlan(
                name=rod.name, direction="ccw" if s > 0 else "cw", height_m=o.height,
                loop_radius_m=o.radius, pitch_m=o.pitch,
                loop_turns=loop.span_rad / (2.0 * math.pi), turns=float(rod.turns),
                predicted_wrap_deg=float(w), margin_deg=float(w - 360.0 * rod.turns),
                clearance_mm=float((_rod_gap(P, rod).min() - cell.r_spool) * 1e3),
            )
            for rod, s, o, loop, w in zip(sc.rods, senses, chosen, route.loops, wraps, strict=True)
        )  # fmt: skip
        return RodsPlan(planned, rods, route, curve, reports, first.traversal, first.reference,
                        _below_table(P, cell) * 1e3, _base_gap(P, cell) * 1e3, proofs)  # fmt: skip
    raise PlanRefused(_refusal(reasons))


def _refusal(reasons: list[str]) -> str:
    if not reasons:
        return "no candidate plan was left to try"
    first = reasons[0]
    more = len(reasons) - 1
    tail = f" ({more} other candidate{'s' if more != 1 else ''} failed too)" if more else ""
    return f"{first}{tail}"


def resolve_plan(scenario: Scenario, frames: Sequence[str] | None = None) -> Scenario:
    """The scenario that runs: a ``plan = "rods"`` scenario planned and proved
    (:func:`plan_rods`) for ``frames``; any other scenario as it is.

    Raises:
        PlanRefused: the rods cannot be wound.
    """
    if scenario.path.plan is None:
        return scenario
    return plan_rods(scenario, frames).scenario
