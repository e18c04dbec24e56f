"""Pre-flight: check the whole run before anything moves.

Over the whole path, sampled densely, with the planned joint reference (IK of the desired pose
[R_d(ϑ), σ(ϑ)] along the path, ``ropewind.control.reference``):

- reachability with the desired spool orientation (the first unreachable sample is reported
  by the planner with index, ϑ and position),
- joint-limit margins against what the supervisor allows,
- the wrist singularity (joint axes 5 and 7 aligned: q6 = 0, thesis §4.5.3) and its margin,
- the elbow singularity (q4 = 0, stretched arm),
- the spool's clearance to every rod (path distance to the rod surface > spool radius + margin),
- the feasible neighbourhood of the projection (Eq. 3.24): 1 − α ≥ 1 − κ·d at the largest
  deviation d the supervisor allows (α is largest for a deviation towards the centre of
  curvature, α = d·κ),
- estimated peak joint torques and velocities at the planned timing (inverse dynamics of the
  reference traversed as the setpoint filter will drive it, with the rope's pull towards where
  it leaves its last contact), against the limits,
- the geometry of the cell: rods that intersect each other or the robot's base,
- and the winding: the taut-rope tracker (``ropewind.winding.rope``) run from the start of
  the run -- the planned approach from the initial configuration to the path start
  (:func:`ropewind.sim.setup.plan_approach`), then the planned traversal with the spool
  orientation the controller will ask for (the rope-plane law steps its own rope model along
  the same path): per rod the predicted wrap, its margin over what the rod needs, and the
  snags. (Predicted from the path start only, a horizontal rod's run came out one turn short
  of its prediction: the approach had swept the rope round the rod the other way.) A rod
  predicted not to be wound fails the pre-flight (with the thesis' law, ``rope_plane =
  false``, it is reported only: that law is kept to reproduce the thesis' comparison, and the
  run's own rope check gives the verdict).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ropewind.control.reference import desired_poses, follow_poses
from ropewind.exceptions import RopewindError, UnreachableError
from ropewind.sim.rope_check import rod_failure_reasons, scenario_rope_options
from ropewind.sim.setup import PlannedApproach, PlannedTraversal, plan_approach, plan_traversal
from ropewind.winding.rope import DEFAULT_TOLERANCE_DEG, RopeCheckResult, check_rope

__all__ = [
    "Check",
    "PreflightReport",
    "PreflightError",
    "preflight",
    "check_plan",
    "segment_distance",
    "point_segment_distance",
    "predict_winding",
]

SPOOL_CLEARANCE_MARGIN_M = 0.005  # required gap between spool and rod surface [m]
JOINT_TRACKING_ALLOWANCE_DEG = 5.0
"""How far the closed loop's smallest joint margin may fall below the plan's [deg]. Measured
(rigid plant, both frames, the default, tilted-and-vertical and horizontal-two-turns
scenarios): the run's smallest margin per joint stayed within 3.4 deg of the plan's once the
plan is made at the run's timing (sim.setup.plan_traversal). Planned at a uniform rate of
theta instead, the FS run of the default path (rope-plane law) left the plan by 25 deg in
joints 3 and 5 at the path's end and hit joint 5's limit after a pre-flight that had passed."""
WRIST_MARGIN_DEG = 10.0  # |q6| must stay above this (axes 5 and 7 not aligned) [deg]
ELBOW_MARGIN_DEG = 10.0  # |q4| must stay above this (arm not stretched) [deg]
BASE_RADIUS_M = 0.1  # the robot's base and shoulder as a cylinder about z0 [m]
MIN_FEASIBILITY = 0.2  # 1 − α must stay above this at the largest allowed deviation [-]
SAMPLES = 2001  # path samples of the geometric checks


class PreflightError(RopewindError, RuntimeError):
    """The pre-flight check failed: the run must not start. ``report`` says why."""

    def __init__(self, report: PreflightReport) -> None:
        self.report = report
        failed = "; ".join(
            f"{c.name}: {c.detail}" for c in report.checks if not c.passed and c.blocking
        )
        super().__init__(f"pre-flight check failed: {failed}")


@dataclass(frozen=True)
class Check:
    """One pre-flight check: ``value`` against ``limit`` (both in ``unit``). A failed check
    that is not ``blocking`` is reported but does not stop the run."""

    name: str
    passed: bool
    value: float
    limit: float
    unit: str
    detail: str = ""
    blocking: bool = True


@dataclass(frozen=True)
class PreflightReport:
    """All checks; ``ok`` if every blocking one passed."""

    checks: tuple[Check, ...]
    extras: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(c.passed or not c.blocking for c in self.checks)

    def to_dict(self) -> dict:
        return {
            "ok": self.ok,
            "checks": [
                {"name": c.name, "passed": c.passed, "value": c.value, "limit": c.limit,
                 "unit": c.unit, "detail": c.detail, "blocking": c.blocking}
                for c in self.checks
            ],
        }  # fmt: skip


def segment_distance(p0, p1, q0, q1) -> float:
    """Shortest distance between the segments [p0, p1] and [q0, q1] [m] (clamped closest
    points of the two lines; robust to parallel segments)."""
    p0, p1, q0, q1 = (np.asarray(v, dtype=float) for v in (p0, p1, q0, q1))
    u, w = p1 - p0, q1 - q0
    r = p0 - q0
    a, b, c = u @ u, u @ w, w @ w
    d, e = u @ r, w @ r
    den = a * c - b * b
    s = np.clip((b * e - c * d) / den, 0.0, 1.0) if den > 1e-15 * a * c else 0.0
    t = np.clip((b * s + e) / c, 0.0, 1.0) if c > 0 else 0.0
    s = np.clip((b * t - d) / a, 0.0, 1.0) if a > 0 else 0.0
    return float(np.linalg.norm(p0 + s * u - (q0 + t * w)))


def point_segment_distance(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points P (M, 3) to the segment [a, b] [m], shape (M,)."""
    ab = b - a
    s = np.clip(((P - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(P - (a + s[:, None] * ab), axis=1)


def preflight(setup) -> PreflightReport:
    """Run every check on a prepared ``WindingSetup`` (its joint reference is already planned:
    an unreachable path fails earlier, in the planner, with the first bad sample); the rope
    is predicted from the start of the run (:func:`ropewind.sim.setup.plan_approach`)."""
    return check_plan(setup.scenario, setup.robot, setup.curve, setup.reference,
                      setup.traversal, plan_approach(setup))  # fmt: skip


def predict_winding(
    sc, traversal: PlannedTraversal, approach: PlannedApproach | None = None
) -> RopeCheckResult:
    """The rope check of the planned traversal: the spool on the path with the planned spool
    axis B_d (the orientation tracked exactly), the scenario's rope and rods; snags count from
    the start of the traversal (the rope is taut then). With ``approach`` the rope starts at
    the start of the run and follows the approach first (times then count from the run's
    start); without, it starts straight from the anchor to the path start."""
    opts = scenario_rope_options(sc)
    opts["t_taut_s"] = None
    sp = traversal.spool
    t, P, B = traversal.t, sp.position, sp.spool_axis_desired
    if approach is not None:
        t0 = sc.motion.t_traversal_s
        t = np.concatenate([approach.t, t0 + traversal.t])
        P = np.vstack([approach.position, P])
        B = np.vstack([approach.spool_axis, B])
        opts["t_taut_s"] = t0
    return check_rope(t, P, B, sc.rope.anchor, sc.rods, **opts)


def _winding_checks(sc, pred: RopeCheckResult) -> list[Check]:
    tol = float(pred.options.get("tolerance_deg", DEFAULT_TOLERANCE_DEG))
    out = []
    for i, rod in enumerate(pred.rods):
        need = 360.0 * float(rod.turns_required)
        final = float(rod.final_wrap_deg)
        if rod.wound:
            detail = (
                f"rod {rod.name}: predicted wrap {final:.0f} deg of {need:.0f} deg required "
                f"(margin {final - need:+.0f} deg), no snag"
            )
        else:
            detail = f"rod {rod.name}: not wound as planned: " + "; ".join(
                rod_failure_reasons(pred, i, sc.rods)
            )
        # With the thesis' law (rope_plane = false, kept to reproduce the thesis' comparison)
        # the prediction is reported, and the run's own rope check gives the verdict.
        out.append(Check(f"winding_{rod.name}", bool(rod.wound), final, need - tol, "deg", detail,
                         blocking=bool(sc.orientation.rope_plane)))  # fmt: skip
    return out


def check_plan(
    sc,
    robot,
    curve,
    ref,
    traversal: PlannedTraversal | None = None,
    approach: PlannedApproach | None = None,
) -> PreflightReport:
    """Every check for a scenario, its robot, its path, the planned joint reference, the
    planned traversal (:func:`ropewind.sim.setup.plan_traversal`, computed if None) and the
    planned approach (:func:`ropewind.sim.setup.plan_approach`; None: the rope is predicted
    from the path start)."""
    if traversal is None:
        traversal = plan_traversal(sc, curve)
    checks: list[Check] = []

    # Joint limits, wrist and elbow singularities along the planned reference.
    margin = np.minimum(ref.q - robot.q_min, robot.q_max - ref.q)[:, :6]
    m_deg = float(np.degrees(margin.min()))
    # The closed loop leaves the plan a little (null-space drift, the orientation error near
    # the wrist singularity): the plan keeps the supervisor's margin plus that allowance.
    need = sc.safety.joint_position_margin_deg + JOINT_TRACKING_ALLOWANCE_DEG
    j = int(np.unravel_index(np.argmin(margin), margin.shape)[1])
    checks.append(Check("joint_limit_margin", m_deg > need, m_deg, need, "deg",
                        f"smallest margin {m_deg:.1f} deg at joint {j + 1} (needs > "
                        f"{sc.safety.joint_position_margin_deg:g} deg, the supervisor's, + "
                        f"{JOINT_TRACKING_ALLOWANCE_DEG:g} deg for the closed loop)"))  # fmt: skip
    q6 = float(np.degrees(np.min(np.abs(ref.q[:, 5]))))
    checks.append(
        Check(
            "wrist_singularity_margin",
            q6 > WRIST_MARGIN_DEG,
            q6,
            WRIST_MARGIN_DEG,
            "deg",
            f"min |q6| = {q6:.1f} deg (axes 5 and 7 aligned at 0)",
        )
    )
    q4 = float(np.degrees(np.min(np.abs(ref.q[:, 3]))))
    checks.append(Check("elbow_singularity_margin", q4 > ELBOW_MARGIN_DEG, q4, ELBOW_MARGIN_DEG,
                        "deg", f"min |q4| = {q4:.1f} deg (stretched arm at 0)"))  # fmt: skip

    # Spool clearance to every rod (rod surface, finite cylinder).
    th = np.linspace(0.0, 1.0, SAMPLES)
    P = curve(th)
    r_spool = sc.rope.spool_radius_m
    for rod in sc.rods:
        a = np.asarray(rod.base)
        b = a + rod.length_m * np.asarray(rod.axis)
        gap = float(np.min(point_segment_distance(P, a, b))) - rod.radius_m - r_spool
        checks.append(
            Check(
                f"spool_clearance_{rod.name}",
                gap > SPOOL_CLEARANCE_MARGIN_M,
                gap * 1e3,
                SPOOL_CLEARANCE_MARGIN_M * 1e3,
                "mm",
                f"closest approach of the spool to rod {rod.name}: {gap * 1e3:.1f} mm",
            )
        )

    # Feasible neighbourhood (3.24) at the largest deviation the supervisor tolerates.
    D = curve(th, order=1)
    DD = curve(th, order=2)
    n1 = np.linalg.norm(D, axis=1)
    kappa = np.linalg.norm(np.cross(D, DD), axis=1) / n1**3
    dev = sc.safety.max_path_distance_m
    feas = float(1.0 - dev * kappa.max())
    checks.append(Check("feasible_neighbourhood", feas > MIN_FEASIBILITY, feas, MIN_FEASIBILITY,
                        "-", f"1 - alpha >= {feas:.2f} at {dev * 1e3:.0f} mm deviation "
                        f"(max curvature {kappa.max():.1f} 1/m)"))  # fmt: skip

    # Rods against each other and against the robot's base (cylinder about z0).
    rods = list(sc.rods)
    for i in range(len(rods)):
        ai = np.asarray(rods[i].base)
        bi = ai + rods[i].length_m * np.asarray(rods[i].axis)
        zb = -robot.params.base_to_shoulder if robot.base == "shoulder" else 0.0
        d_base = segment_distance(
            ai, bi, [0.0, 0.0, zb], [0.0, 0.0, zb + robot.params.base_to_shoulder]
        )
        clear = d_base - rods[i].radius_m - BASE_RADIUS_M
        checks.append(
            Check(
                f"rod_{rods[i].name}_vs_base",
                clear > 0.0,
                clear * 1e3,
                0.0,
                "mm",
                f"rod {rods[i].name} to the robot base: {clear * 1e3:.0f} mm",
            )
        )
        for k in range(i + 1, len(rods)):
            ak = np.asarray(rods[k].base)
            bk = ak + rods[k].length_m * np.asarray(rods[k].axis)
            gap = segment_distance(ai, bi, ak, bk) - rods[i].radius_m - rods[k].radius_m
            checks.append(
                Check(
                    f"rods_{rods[i].name}_{rods[k].name}",
                    gap > 0.0,
                    gap * 1e3,
                    0.0,
                    "mm",
                    f"rods {rods[i].name} and {rods[k].name}: {gap * 1e3:.0f} mm",
                )
            )

    # The winding along the planned traversal.
    pred = predict_winding(sc, traversal, approach)
    checks.extend(_winding_checks(sc, pred))

    # Peak joint torques and velocities at the planned timing (inverse dynamics of the reference).
    tau_r, dq_r = _planned_dynamics(sc, robot, ref, traversal, pred)
    checks.append(
        Check(
            "planned_torque_ratio",
            tau_r < 1.0,
            tau_r,
            1.0,
            "-",
            f"max |tau|/tau_max = {tau_r:.2f} along the reference at the planned timing",
        )
    )
    checks.append(
        Check(
            "planned_velocity_ratio",
            dq_r < sc.safety.joint_velocity_ratio,
            dq_r,
            sc.safety.joint_velocity_ratio,
            "-",
            f"max |dq|/dq_max = {dq_r:.2f} along the reference at the planned timing",
        )
    )
    extras = {
        "max_curvature_1_m": float(kappa.max()),
        "winding": pred.to_summary(),
        "predicted_snag_intervals": [list(iv) for iv in pred.snag_intervals],
    }
    return PreflightReport(tuple(checks), extras)


def _planned_dynamics(sc, robot, ref, traversal: PlannedTraversal, pred) -> tuple[float, float]:
    """Max |τ|/τ_max and |q̇|/q̇_max of the planned traversal (every 20 ms); the rope pulls with
    the set tension towards the point where it leaves its last contact (the predicted winding
    ``pred``).

    The configurations are the IK of the planned poses [R_d(t), σ(ϑ(t))] at the reference's
    arm angle, followed continuously from the reference's start (``follow_poses``): a spool
    axis that turns while the path parameter hardly moves (the FS frame in the last creep of
    the traversal) is seen when it turns. Interpolating q_ref(ϑ) instead squeezes such a turn
    into the time the traversal needs for the last reference interval in ϑ (on the default
    path with the thesis' FS law: an estimated |τ|/τ_max of 1.29 where the closed loop
    reaches 0.90). Where the poses cannot be followed, q_ref(ϑ) is used."""
    k = max(1, round(0.02 / sc.sim.dt_s))
    dt = k * sc.sim.dt_s
    th = traversal.theta[::k]
    P = traversal.spool.position[::k]
    Bd = traversal.spool.spool_axis_desired[::k]
    leave = pred.leave_point[pred.leave_point.shape[0] - traversal.t.size :][::k]  # traversal
    Ts = desired_poses(P, Bd)  # [R_d(t), σ(ϑ(t))], Eq. (4.19)
    try:
        q = follow_poses(robot, Ts, ref.psi, ref(th[0]))
    except UnreachableError:
        q = np.array([ref(t) for t in th])
    q[:, 6] = ref.q[0, 6]  # joint 7 turns about the spool axis: held, as the reference does
    dq = np.gradient(q, dt, axis=0)
    ddq = np.gradient(dq, dt, axis=0)
    tau_ratio = 0.0
    for i in range(q.shape[0]):
        Ti = robot.fk(q[i])
        f = leave[i] - Ti[:3, 3]
        f *= sc.rope.tension_N / max(float(np.linalg.norm(f)), 1e-9)
        tau_ext = robot.jacobian(q[i])[:3].T @ f
        tau = robot.inverse_dynamics(q[i], dq[i], ddq[i]) - tau_ext
        tau_ratio = max(tau_ratio, float(np.max(np.abs(tau) / robot.tau_max)))
    dq_ratio = float(np.max(np.abs(dq) / robot.dq_max))
    return tau_ratio, dq_ratio if math.isfinite(dq_ratio) else math.inf
