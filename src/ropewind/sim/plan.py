"""The plan of a path before any simulation (``ropewind plan``): points, spline, spool vectors,
reachability and the pre-flight check.

:func:`plan_path` reads a teach-in recording (CSV header ``t,x,y,z``: time [s], TCP position [m];
points are selected from it, thesis §4.4) or path points (``x,y,z`` [m]), builds the C³ quartic
spline through the points, steps the spool vectors B (the frame's) and B_d (desired, §4.5.3)
along the planned traversal at the run's timing, plans the joint reference by analytic IK along
the whole path and, if it is reachable, runs the pre-flight check
(:func:`ropewind.sim.preflight.check_plan`). It returns a :class:`PathPlan`: data, which the
command line prints and draws, and whose :meth:`PathPlan.to_dict` is ``plan.json``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.path import QuarticSpline
from ropewind.path import teach as teach_mod
from ropewind.sim.planner import RodsPlan, plan_rods
from ropewind.sim.preflight import PreflightReport, preflight
from ropewind.sim.scenario import Scenario
from ropewind.sim.setup import (
    REFERENCE_SAMPLES,
    PlannedTraversal,
    build_setup,
    plan_reference,
    plan_traversal,
    robot_for,
)

__all__ = ["PathPlan", "Reachable", "Unreachable", "csv_kind", "plan_path", "plan_rods_path"]


def csv_kind(path: str | os.PathLike) -> str:
    """'teach' (header t,x,y,z) or 'points' (header x,y,z), from the first data line.

    Raises:
        InvalidInputError: no such file, an unreadable file, an empty file or another header.
    """
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as fh:
            for raw in fh:
                line = raw.strip()
                if not line or line.startswith("#"):
                    continue
                header = line.replace(" ", "").lower()
                if header == "t,x,y,z":
                    return "teach"
                if header == "x,y,z":
                    return "points"
                raise InvalidInputError(
                    f"{path}: unknown CSV header {line!r}; expected 't,x,y,z' (a teach-in "
                    "recording: time [s] and TCP position [m]) or 'x,y,z' (path points [m])"
                )
    except FileNotFoundError:
        raise InvalidInputError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read the file: {exc}") from None
    raise InvalidInputError(f"{path}: the file is empty; expected a header t,x,y,z or x,y,z")


@dataclass(frozen=True)
class Unreachable:
    """Where the planned joint reference left the robot's reach.

    Attributes:
        sample_index: the reference sample (of ``samples``) that failed, or None.
        samples: samples of the reference along ϑ [-].
        theta: the path parameter ϑ of that sample [-], or None.
        position: the unreachable position [m], shape (3,), or None.
        reason: why (the IK's words).
    """

    sample_index: int | None
    samples: int
    theta: float | None
    position: np.ndarray | None
    reason: str


@dataclass(frozen=True)
class Reachable:
    """The planned joint reference along the whole path, within the joint limits.

    Attributes:
        arm_angle_deg: the arm angle ψ of the reference [deg].
        min_joint_limit_margin_deg: its smallest joint-limit margin, joints 1-6 [deg].
        per_joint_min_margin_deg: the smallest margin per joint [deg], shape (7,).
        preflight: the pre-flight report of the plan.
    """

    arm_angle_deg: float
    min_joint_limit_margin_deg: float
    per_joint_min_margin_deg: np.ndarray
    preflight: PreflightReport

    @classmethod
    def of(cls, robot, ref, preflight: PreflightReport) -> Reachable:
        """The figures of a planned joint reference ``ref`` of ``robot`` and its pre-flight."""
        margin = np.minimum(ref.q - robot.q_min, robot.q_max - ref.q)
        return cls(
            arm_angle_deg=float(np.degrees(ref.psi)),
            min_joint_limit_margin_deg=float(np.degrees(ref.min_margin_rad)),
            per_joint_min_margin_deg=np.degrees(margin.min(axis=0)),
            preflight=preflight,
        )


@dataclass(frozen=True)
class PathPlan:
    """The plan of a path (:func:`plan_path`).

    Attributes:
        source: the CSV file.
        kind: "teach" (a teach-in recording) or "points".
        how: one line on where the points came from (samples, rate, tolerance, deviation).
        scenario: the scenario the plan used (its frame, orientation, speed, rods).
        points: the path points [m], shape (N, 3).
        curve: the C³ quartic spline through them.
        traversal: the planned traversal; ``traversal.spool`` holds ϑ, the spool position [m],
            B and B_d per step.
        arrows: the indices of the spool samples to draw, shape (n_arrows,).
        reference_samples: samples of the planned joint reference along ϑ.
        reach: the reference and its pre-flight (:class:`Reachable`), or where it left the
            reach (:class:`Unreachable`: the pre-flight did not run).
        rods_plan: for a path planned from the rods (``kind == "rods"``), the planner's plan.
    """

    source: Path
    kind: str
    how: str
    scenario: Scenario
    points: np.ndarray
    curve: QuarticSpline
    traversal: PlannedTraversal
    arrows: np.ndarray
    reference_samples: int
    reach: Reachable | Unreachable
    rods_plan: RodsPlan | None = None

    @property
    def frame(self) -> str:
        """The moving frame of the spool vectors, "fs" or "pt"."""
        return self.scenario.orientation.frame

    @property
    def traversal_time_s(self) -> float:
        """The path's length at the scenario's top path speed [s]."""
        return self.scenario.motion.traversal_time_s(self.curve.length)

    @property
    def reachable(self) -> bool:
        return isinstance(self.reach, Reachable)

    @property
    def ok(self) -> bool:
        """Reachable and every blocking pre-flight check passed (``ropewind plan`` exits 0)."""
        return isinstance(self.reach, Reachable) and self.reach.preflight.ok

    def to_dict(self) -> dict[str, Any]:
        """``plan.json``: file, kind, frame, points, length and the reachability (with the
        pre-flight report when reachable)."""
        out: dict[str, Any] = {
            "file": str(self.source),
            "kind": self.kind,
            "frame": self.frame,
            "n_points": len(self.points),
            "path_length_m": float(self.curve.length),
        }
        r = self.reach
        if isinstance(r, Unreachable):
            out.update(
                reachable=False,
                sample_index=r.sample_index,
                samples=r.samples,
                theta=r.theta,
                position_m=None if r.position is None else r.position.tolist(),
                reason=r.reason,
            )
            return out
        out.update(
            reachable=True,
            arm_angle_deg=r.arm_angle_deg,
            min_joint_limit_margin_deg=r.min_joint_limit_margin_deg,
            per_joint_min_margin_deg=r.per_joint_min_margin_deg.tolist(),
            preflight=r.preflight.to_dict(),
        )
        if self.rods_plan is not None:
            out["rods_plan"] = self.rods_plan.to_dict()
        return out


def _points(src: Path, kind: str, tolerance: float) -> tuple[np.ndarray, str]:
    """The path points [m] of a CSV of ``kind`` and one line on where they came from."""
    if kind == "points":
        pts = teach_mod.load_points_csv(src)
        return pts, f"points file: {len(pts)} points"
    rec = teach_mod.load_teach_csv(src)
    sel = teach_mod.select_points(rec, tolerance=tolerance)
    pts = np.asarray(sel.points)
    how = (
        f"teach-in recording: {rec.n_samples} samples over {rec.duration:.1f} s at "
        f"{rec.sample_rate:.0f} Hz -> {len(pts)} points selected (tolerance {tolerance * 1e3:.1f} "
        f"mm, spline within {sel.max_deviation * 1e3:.2f} mm of the smoothed recording)"
    )
    return pts, how


def plan_path(
    csv_path: str | os.PathLike,
    scenario: Scenario,
    tolerance_m: float | None = None,
    n_arrows: int = 24,
) -> PathPlan:
    """Plan the path of a teach-in or points CSV with the robot, rods, orientation, speed and
    sampling time of ``scenario`` (its own path is ignored).

    Args:
        csv_path: the CSV: header ``t,x,y,z`` (teach-in recording [s, m]) or ``x,y,z`` [m].
        scenario: the scenario (its frame is the frame of the spool vectors).
        tolerance_m: the teach-in point-selection tolerance [m]; None: the scenario's
            ``path.select_tolerance_m``.
        n_arrows: spool samples to draw along the path (:attr:`PathPlan.arrows`).

    Returns:
        The :class:`PathPlan`; an unreachable path is a plan with ``unreachable`` set.

    Raises:
        InvalidInputError: an unreadable CSV, a bad header or row, too few points.
    """
    src = Path(csv_path)
    kind = csv_kind(src)
    sc = scenario
    tol = tolerance_m if tolerance_m is not None else sc.path.select_tolerance_m
    pts, how = _points(src, kind, tol)
    curve = QuarticSpline(pts)
    # Spool vectors as the controller will see them: stepped at dt along the planned traversal
    # (the timing matters for FS and for the rope model of the rope-plane law).
    traversal = plan_traversal(sc, curve)
    arrows = np.linspace(0, traversal.spool.theta.size - 1, n_arrows).astype(int)
    common: dict[str, Any] = dict(
        source=src, kind=kind, how=how, scenario=sc, points=pts, curve=curve,
        traversal=traversal, arrows=arrows, reference_samples=REFERENCE_SAMPLES,
    )  # fmt: skip
    robot = robot_for(sc)
    try:
        ref = plan_reference(sc, robot, curve, traversal)
    except UnreachableError as e:
        k = e.point_index
        theta = None if k is None else k / (REFERENCE_SAMPLES - 1)
        pos = None if e.position is None else np.asarray(e.position)
        if pos is None and theta is not None:
            pos = curve(theta)
        return PathPlan(**common, reach=Unreachable(k, REFERENCE_SAMPLES, theta, pos, e.reason))
    # the run's own pre-flight: the rope predicted from the run's start (the approach)
    pre = preflight(build_setup(sc, curve=curve, traversal=traversal, reference=ref))
    reach = Reachable.of(robot, ref, pre)
    return PathPlan(**common, reach=reach)


def plan_rods_path(
    scenario: Scenario, frames: tuple[str, ...] | None = None, n_arrows: int = 24
) -> PathPlan:
    """The plan of a ``plan = "rods"`` scenario (:func:`ropewind.sim.planner.plan_rods`),
    proved for ``frames`` (default: the scenario's), as a :class:`PathPlan` of the first frame.

    Raises:
        PlanRefused: the rods cannot be wound (the rod and why).
    """
    rp = plan_rods(scenario, frames)
    fr = frames[0] if frames else scenario.orientation.frame
    sc = rp.scenario.with_frame(fr)
    robot = robot_for(sc)
    ref, traversal = rp.reference, rp.traversal
    reach = Reachable.of(robot, ref, rp.preflight[fr])
    src = scenario.source_file if scenario.source_file is not None else Path(scenario.name)
    turns = ", ".join(f"{r.name} {r.direction} {r.loop_turns:.2f} turns" for r in rp.rods)
    how = (f"planned from {len(rp.rods)} rods ({turns}); {len(rp.points)} points, proved with "
           f"{'/'.join(rp.preflight).upper()} after {rp.candidates} candidate(s)")  # fmt: skip
    arrows = np.linspace(0, traversal.spool.theta.size - 1, n_arrows).astype(int)
    return PathPlan(
        source=src, kind="rods", how=how, scenario=sc, points=np.asarray(rp.points),
        curve=rp.curve, traversal=traversal, arrows=arrows,
        reference_samples=ref.theta.size, reach=reach, rods_plan=rp,
    )  # fmt: skip
