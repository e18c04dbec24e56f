"""From a scenario to everything a run needs: robot, path, spool orientation, start pose.

The start configuration is the IK solution (thesis §2.2) of the path start moved by the initial
offset d₀ (thesis §4.7: 10 mm) along e⊥(0) of the parallel transport frame, with the desired
spool orientation R_d(0) (Eq. 4.19), at the arm angle and IK branch of the null-space reference
planned over the whole path (``ropewind.control.reference``). The computed-torque controller
(Eq. 4.30) drives the arm there from the initial configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ropewind.control.reference import JointReference, plan_joint_reference
from ropewind.control.setpoint_filter import SetpointFilter
from ropewind.control.setpoint_run import approach
from ropewind.exceptions import InvalidInputError
from ropewind.frames import ParallelTransportFrame
from ropewind.path import QuarticSpline
from ropewind.path import teach as teach_mod
from ropewind.robot import RobotModel, robot_model
from ropewind.robot.flexible import FlexibleJointParams, reduced_inertia
from ropewind.robot.urdf import srs_params_from_urdf
from ropewind.sim.scenario import Scenario
from ropewind.winding.rope_plane import RopePlane
from ropewind.winding.spool import SpoolOrientation, SpoolSamples, spool_rotation

__all__ = [
    "WindingSetup",
    "build_setup",
    "build_path",
    "build_spool",
    "plan_reference",
    "plan_traversal",
    "PlannedTraversal",
    "PlannedApproach",
    "plan_approach",
    "JOINT_RATE_RAD_S",
    "theta_of_arc_length",
    "robot_for",
]

#: The initial configuration is the start configuration moved by this much per joint [rad],
#: towards the middle of each joint's range, so that the computed-torque approach of the first
#: 2 s has visible work to do without starting near a limit.
INITIAL_JOINT_OFFSET_RAD = np.array([0.15, 0.10, 0.10, 0.15, 0.10, 0.10, 0.10])
JOINT_RATE_RAD_S = 0.5  # rate limit of the joint setpoint filters of the approach [rad/s]
APPROACH_SAMPLE_S = 0.01  # sampling of the planned approach [s]
REFERENCE_SAMPLES = 301  # samples of the planned null-space reference along ϑ


@dataclass(frozen=True)
class WindingSetup:
    """Everything one run needs, derived from a scenario.

    Attributes:
        scenario: the scenario.
        robot: the robot model (controller and plant; the plant may be perturbed by faults).
        curve: the path (``QuarticSpline``).
        spool: the spool-orientation generator of the scenario's frame.
        q_start: start configuration [rad], shape (7,).
        psi_start: arm angle of the start configuration [rad].
        q_init: initial configuration of the run [rad], shape (7,).
        p_start: TCP position of the start configuration [m], shape (3,).
        added_inertia: B̃ of Eq. (2.61) used by the controllers [kg m²], shape (7,).
        reference: the planned null-space reference q_ref(ϑ).
        pt_frame: the precomputed parallel transport frame of the path (controller frame).
        traversal: the planned traversal (timing and spool orientation along the path).
    """

    scenario: Scenario
    robot: RobotModel
    curve: QuarticSpline
    spool: SpoolOrientation
    q_start: np.ndarray
    psi_start: float
    q_init: np.ndarray
    p_start: np.ndarray
    added_inertia: np.ndarray
    reference: JointReference
    pt_frame: ParallelTransportFrame
    traversal: PlannedTraversal


def build_path(scenario: Scenario) -> QuarticSpline:
    """The C³ path of a scenario: inline points, a points CSV, or a teach-in recording.

    Raises:
        InvalidInputError: a path still to be planned (``plan = "rods"``): plan it first,
            :func:`ropewind.sim.planner.resolve_plan` (the commands and ``simulate`` do).
    """
    pc = scenario.path
    if pc.plan is not None:
        raise InvalidInputError(
            f'path.plan = "{pc.plan}": the path is not planned yet; plan it first with '
            "ropewind.sim.planner.resolve_plan(scenario) (ropewind simulate, run, execute and "
            "ropewind.sim.closed_loop.simulate do it)"
        )
    if pc.points is not None:
        pts = np.asarray(pc.points, dtype=float)
    elif pc.points_file is not None:
        pts = teach_mod.load_points_csv(pc.points_file)
    else:
        rec = teach_mod.load_teach_csv(pc.teach_file)
        pts = teach_mod.select_points(rec, tolerance=pc.select_tolerance_m).points
    for start, stop in pc.flatten:
        pts = teach_mod.flatten(pts, start, stop)
    return QuarticSpline(pts)


@dataclass(frozen=True)
class PlannedTraversal:
    """The traversal as planned before the run: the path parameter at each control period
    from the start of the traversal, with the spool orientation the controller will ask for.

    Attributes:
        t: time from the start of the traversal [s], shape (K,).
        eta1_d: desired arc length η₁ᵈ(t) [m] (the setpoint filter, Eq. 4.21), shape (K,).
        theta: ϑ(η₁ᵈ) on the path, shape (K,), non-decreasing.
        spool: the spool orientation along ``theta`` (:class:`SpoolSamples`; the spool on the
            path, the rope model stepped with it when the rope plane is on).
    """

    t: np.ndarray
    eta1_d: np.ndarray
    theta: np.ndarray
    spool: SpoolSamples


def theta_of_arc_length(curve, s: np.ndarray) -> np.ndarray:
    """ϑ at arc lengths s [m] from a dense table of the arc length (trapezoidal ‖σ′‖ on 50 001
    samples: exact far below what planning needs), shape like s."""
    th_fine = np.linspace(0.0, 1.0, 50001)
    speed = np.linalg.norm(curve(th_fine, order=1), axis=1)
    s_fine = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(th_fine))])
    return np.interp(s, s_fine, th_fine)


def plan_traversal(scenario: Scenario, curve: QuarticSpline) -> PlannedTraversal:
    """The nominal traversal: η₁ᵈ(t) from the run's own setpoint filter (rate limit v_max, the
    scenario's pole) from the path start to its length, until it is within 1 µm of the end,
    and the spool orientation generator of the run (:func:`build_spool`) stepped along it.

    The Frenet-Serret repairs (Eq. 4.9-4.11) and the rope model depend on the timing, not only
    on ϑ: planning at the run's timing makes B_d of the plan the one the controller will
    produce on a path it follows closely."""
    sc = scenario
    dt = sc.sim.dt_s
    f = SetpointFilter(
        1, dt, rate_limit=sc.motion.v_max_m_s, pole=sc.controller.setpoint_filter_pole
    )
    L = curve.length
    n_max = math.ceil((sc.motion.traversal_time_s(L) + 60.0) / dt)
    # f.reset(0), then f.step_scalar(L) until within 1 µm, in one compiled call
    eta1 = approach(f, L, n_max, 1e-6)
    theta = np.maximum.accumulate(theta_of_arc_length(curve, eta1))
    theta[-1] = 1.0
    spool = build_spool(sc, curve).run(theta)
    t = np.arange(eta1.size) * dt
    for a in (t, eta1, theta):
        a.flags.writeable = False
    return PlannedTraversal(t, eta1, theta, spool)


def plan_reference(
    scenario: Scenario,
    robot: RobotModel,
    curve: QuarticSpline,
    traversal: PlannedTraversal | None = None,
    n_samples: int = REFERENCE_SAMPLES,
) -> JointReference:
    """Plan the null-space reference q_ref(ϑ) (``ropewind.control.reference``).

    B_d(ϑ) is taken from the planned traversal (:func:`plan_traversal`, computed here if not
    given): the spool-orientation generator stepped at the control period at the run's
    timing, then sampled at ``n_samples`` ϑ (the last sample of the plan at or before each).
    The times at which the traversal first reaches each ϑ let the planner keep the joint
    speeds within the robot's limits times ``[safety] joint_velocity_ratio``.
    """
    tr = traversal if traversal is not None else plan_traversal(scenario, curve)
    thetas = np.linspace(0.0, 1.0, n_samples)
    last = tr.theta.size - 1
    idx = np.searchsorted(tr.theta, thetas, side="right") - 1
    B_d = tr.spool.spool_axis_desired[np.clip(idx, 0, last)]
    reached = tr.t[np.clip(np.searchsorted(tr.theta, thetas, side="left"), 0, last)]
    return plan_joint_reference(
        robot,
        curve,
        B_d,
        sample_times=reached,
        max_velocity_ratio=scenario.safety.joint_velocity_ratio,
    )


def build_spool(scenario: Scenario, curve: QuarticSpline) -> SpoolOrientation:
    """The spool-orientation generator of a scenario: its frame and inclination, and with
    ``[orientation] rope_plane`` the rope-plane law with a rope model of the scenario's rope
    and rods (``ropewind.winding.rope_plane``)."""
    sc = scenario
    rope_plane = None
    if sc.orientation.rope_plane:
        rope_plane = RopePlane(
            sc.rope.anchor,
            sc.rods,
            inclination_deg=sc.orientation.inclination_deg,
            dt=sc.sim.dt_s,
            spool_radius_m=sc.rope.spool_radius_m,
        )
    return SpoolOrientation(
        curve,
        frame=sc.orientation.frame,
        inclination_deg=sc.orientation.inclination_deg,
        dt=sc.sim.dt_s,
        rope_plane=rope_plane,
    )


def robot_for(scenario: Scenario) -> RobotModel:
    """The robot model of a scenario (``[robot] model``): with the rigid plant and
    ``reduced_inertia``, the arm with its joint-torque loop, M + B̃ (Eq. 2.61), in plant and
    controllers alike.

    B̃ = I with B̃₂₂ = 0 (``robot.reduced_inertia``) is what the thesis identified on the real
    LWR IV+. The LBR iiwa has the same kind of joint-torque loop (torque sensor in every joint)
    and no identified B̃; the thesis' value is kept for it as the model's default (it is a
    controller design choice: docs/robot.md), not as a property of the iiwa's motors.
    ``reduced_inertia = false`` gives the bare link dynamics of any model. The flexible plant
    exists only for the LWR (``FLEXIBLE_PLANT_MODELS``, checked by the scenario).

    With ``[robot] urdf``, the link inertials are the file's (``ropewind.robot.urdf``: its
    kinematics checked against the model's); everything else is the model's.

    Raises:
        InvalidInputError: the URDF is not an arm of the model's kinematics (the message
            names the file and what differs).
    """
    rc = scenario.robot
    robot = robot_model(rc.model, tool_offset=rc.tool_offset_m)
    armature = robot.reduced_inertia if rc.plant == "rigid" and rc.reduced_inertia else None
    if rc.urdf is not None:
        params = srs_params_from_urdf(rc.urdf, robot.params)
        return RobotModel(params, tool_offset=rc.tool_offset_m, armature=armature)
    if armature is not None:
        robot = robot_model(rc.model, tool_offset=rc.tool_offset_m, armature=armature)
    return robot


@dataclass(frozen=True)
class PlannedApproach:
    """The motion before the traversal as planned: the TCP from the initial configuration to
    the path start, with the spool axis, every ``APPROACH_SAMPLE_S``.

    Attributes:
        t: time from the start of the run [s], shape (K,), before ``motion.t_traversal_s``.
        position: TCP position [m], shape (K, 3).
        spool_axis: spool axis [-], shape (K, 3).
    """

    t: np.ndarray
    position: np.ndarray
    spool_axis: np.ndarray


def plan_approach(setup: WindingSetup) -> PlannedApproach:
    """The approach of a run before its traversal, as the task drives it: the joint setpoint
    filter (rate limit ``JOINT_RATE_RAD_S``) from q_init towards q_start until the path
    following takes over at ``t_controller_on_s`` (the computed-torque controller, Eq. 4.30,
    tracks it), then the path following pulls the TCP from there onto σ(0) and the spool axis
    to B_d(0) until ``t_traversal_s`` (modelled as a straight line: the initial offset is 10 mm).

    The rope is already there: the pre-flight's rope prediction starts from the anchor here,
    not at the path start, so that a rope swept across a rod on the way to the start (a wrap
    pushed the wrong way, measured: one turn short on a horizontal rod) is seen before the run.
    """
    sc, robot = setup.scenario, setup.robot
    dt, mo = sc.sim.dt_s, sc.motion
    f = SetpointFilter(robot.dof, dt, rate_limit=JOINT_RATE_RAD_S)
    f.reset(np.asarray(setup.q_init, dtype=float))
    every = max(1, round(APPROACH_SAMPLE_S / dt))
    n_ct = round(mo.t_controller_on_s / dt)
    q_samples, t = [], []
    for k in range(n_ct):
        q = f.step(setup.q_start)[0]
        if k % every == 0:
            q_samples.append(np.array(q))
            t.append(k * dt)
    poses = [robot.fk(q) for q in q_samples] or [robot.fk(setup.q_init)]
    if not t:
        t = [0.0]
    P = np.array([T[:3, 3] for T in poses])
    B = np.array([T[:3, 2] for T in poses])
    t_hold = np.arange(mo.t_controller_on_s, mo.t_traversal_s, APPROACH_SAMPLE_S)
    if t_hold.size:
        s = ((t_hold - mo.t_controller_on_s) / max(mo.t_traversal_s - mo.t_controller_on_s,
                                                   1e-9))[:, None]  # fmt: skip
        P = np.vstack([P, (1.0 - s) * P[-1] + s * setup.curve(0.0)])
        B0 = setup.traversal.spool.spool_axis_desired[0]
        Bh = (1.0 - s) * B[-1] + s * B0
        B = np.vstack([B, Bh / np.linalg.norm(Bh, axis=1, keepdims=True)])
        t = np.concatenate([t, t_hold])
    out = PlannedApproach(np.asarray(t, dtype=float), P, B)
    for a in (out.t, out.position, out.spool_axis):
        a.flags.writeable = False
    return out


def build_setup(
    scenario: Scenario,
    *,
    curve: QuarticSpline | None = None,
    traversal: PlannedTraversal | None = None,
    reference: JointReference | None = None,
) -> WindingSetup:
    """Prepare a run: robot, path, spool orientation, start and initial configurations.

    Args:
        scenario: the scenario.
        curve: the path, if already built (then the scenario's own path is not read).
        traversal: the planned traversal of ``curve``, if already planned.
        reference: the joint reference along ``curve``, if already planned.

    Raises:
        UnreachableError: the path (or its start pose) is out of the arm's reach.
    """
    sc = scenario
    robot = robot_for(sc)
    curve = build_path(sc) if curve is None else curve
    spool = build_spool(sc, curve)
    pt = ParallelTransportFrame(curve)
    spool.reset(0.0)
    B_d0 = np.array(spool.step(0.0))
    sigma0 = curve(0.0)
    e_perp0 = pt.frame(0.0)[:, 1]
    p_start = sigma0 + sc.motion.initial_offset_m * e_perp0
    T = np.eye(4)
    T[:3, :3] = spool_rotation(B_d0, sigma0)
    T[:3, 3] = p_start
    traversal = plan_traversal(sc, curve) if traversal is None else traversal
    if reference is None:
        reference = plan_reference(sc, robot, curve, traversal)
    psi = reference.psi
    q_start = np.array(robot.ik(T, psi, q_ref=reference(0.0)))
    q_start[6] = reference.q[0, 6]  # joint 7 turns about the spool axis: free (reference.py)
    towards_middle = np.sign(0.5 * (robot.q_min + robot.q_max) - q_start)
    q_init = q_start + towards_middle * INITIAL_JOINT_OFFSET_RAD
    if sc.robot.plant == "flexible":
        # The controller uses the reduced model (2.60) of the simulated flexible plant; the
        # thesis' B̃ = I (B̃₂₂ = 0) was identified on the real KUKA and is robot.reduced_inertia.
        added = np.array(reduced_inertia(FlexibleJointParams()))
    else:
        added = np.zeros(robot.dof)
    return WindingSetup(
        sc, robot, curve, spool, q_start, psi, q_init, p_start, added, reference, pt, traversal
    )
