"""The closed-loop winding simulation (thesis §4.6–4.7).

Phases, as in the thesis: a computed-torque controller (Eq. 4.30) drives the arm from its
initial configuration to the IK solution of the path start plus the initial offset d₀; the
path-following controller is switched on at ``t_controller_on_s``; the spool motor at
``t_spool_on_s``; the traversal (η₁ᵈ from the setpoint filter, rate-limited to v_max) starts at
``t_traversal_s``; the run ends when η₁ᵈ has reached the path length and the arm has settled.

Every signal of thesis Figures 4.9–4.17 is logged each step to an incremental log file
(:mod:`ropewind.sim.log`); :func:`simulate` returns a :class:`SimulationResult` with the signals
and a summary.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from ropewind import __version__
from ropewind.control.computed_torque import ComputedTorqueController
from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.control.setpoint_filter import SetpointFilter
from ropewind.control.supervisor import SafeStop, SafetyLimits, SafetySupervisor
from ropewind.exceptions import InvalidInputError
from ropewind.sim.faults import FaultInjector, plant_robot
from ropewind.sim.log import LogWriter, RunLog, read_log
from ropewind.sim.plant import FlexiblePlant, RigidPlant
from ropewind.sim.preflight import PreflightError, preflight
from ropewind.sim.setup import WindingSetup, build_setup
from ropewind.winding.rope import RopeTracker
from ropewind.winding.tension import SpoolMotor, desired_motor_torque

__all__ = ["SimulationResult", "simulate", "SIGNALS", "load_result"]

#: Logged signals and their widths (one row per control step). Units: SI (s, rad, N m, m).
SIGNALS: dict[str, int] = {
    # Scalars first, contiguous, so that a step writes them in one assignment.
    "t": 1,
    "phase": 1,  # 0 computed torque, 1 path following (hold), 2 traversal, 3 safe stop
    "theta_star": 1,
    "alpha": 1,
    "eta1": 1,
    "eta2": 1,
    "eta1_d": 1,
    "eta2_d": 1,
    "eta1_dd": 1,
    "d": 1,
    "tau_m": 1,
    "tau_m_d": 1,
    "step_us": 1,
    "q": 7,
    "dq": 7,
    "tau": 7,
    "tau_ext": 7,  # true external torque on the arm (plant)
    "tau_ext_hat": 7,  # the controller's estimate
    "y_t": 3,
    "xi": 4,
    "B": 3,
    "B_d": 3,
    "e_r": 3,
    "rope_force": 3,
}
_N_SCALARS = 13  # the leading width-1 signals above

SETTLE_S = 1.5  # run this long after η₁ᵈ reached the path length [s]
JOINT_RATE_RAD_S = 0.5  # rate limit of the joint setpoint filters of the approach [rad/s]
TENSION_SETTLE_S = 0.05  # the tension check starts this long after the spool motor is on [s]


@dataclass
class SimulationResult:
    """The outcome of one simulated winding.

    Attributes:
        signals: logged signals, name -> array (rows,) or (rows, width); see :data:`SIGNALS`.
        summary: the summary figures (see :func:`summarise`).
        meta: scenario, frame, version and other header data of the log.
        log_path: the log file, if kept.
    """

    signals: dict[str, np.ndarray]
    summary: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    log_path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def load_result(path: str | os.PathLike) -> SimulationResult:
    """Load a :class:`SimulationResult` from a log file written by :func:`simulate`."""
    log: RunLog = read_log(path)
    summary = dict(log.trailer.get("summary", {}))
    if not log.complete:
        summary.setdefault("status", "aborted")
        summary.setdefault("abort_reason", "log truncated (the run did not finish)")
    return SimulationResult(log.signals, summary, log.meta, Path(path))


def simulate(
    scenario,
    frame: str | None = None,
    log_path: str | os.PathLike | None = None,
    progress: bool = False,
    t_end_s: float | None = None,
) -> SimulationResult:
    """Simulate one winding in closed loop.

    Args:
        scenario: a :class:`ropewind.sim.scenario.Scenario`.
        frame: "fs" or "pt" to override the scenario's orientation frame.
        log_path: where to write the log (a temporary file if None).
        progress: show a progress bar.
        t_end_s: stop at this time [s] instead of at the end of the traversal.

    Returns:
        The :class:`SimulationResult`.
    """
    if frame is not None:
        scenario = scenario.with_frame(frame)
    setup = build_setup(scenario)
    return run(setup, log_path=log_path, progress=progress, t_end_s=t_end_s)


def run(
    setup: WindingSetup,
    log_path: str | os.PathLike | None = None,
    progress: bool = False,
    t_end_s: float | None = None,
) -> SimulationResult:
    """Run the closed loop of a prepared :class:`WindingSetup`.

    Each 1 ms step: the rope (taut-rope tracker: where the rope leaves its last contact) and
    the spool motor give the force on the TCP; the plant feels it through Jᵀ, the controller
    through its estimate; the controller (computed torque, then path following) computes τ;
    the supervisor clips it and checks the limits; a stop switches to :class:`SafeStop`.
    """
    sc = setup.scenario
    # Before anything moves: the whole run is checked (reach, limits, singularities,
    # clearances, feasibility, planned torques and velocities, cell geometry).
    pre = preflight(setup)
    if not pre.ok:
        raise PreflightError(pre)
    robot = setup.robot
    dt = sc.sim.dt_s
    mo = sc.motion
    n = robot.dof
    fl = sc.faults
    added = setup.added_inertia

    # The plant: the controller's model, or a mismatched one ([faults] mass_scale, payload).
    plant_model = plant_robot(robot, fl)
    if sc.robot.plant == "flexible":
        plant = FlexiblePlant(plant_model, dt)
    else:
        plant = RigidPlant(plant_model, dt)
    plant.reset(setup.q_init)
    faults = FaultInjector(fl, n)

    ct = ComputedTorqueController(robot, pole=-10.0, added_inertia=added)
    joint_filter = SetpointFilter(n, dt, rate_limit=JOINT_RATE_RAD_S)
    joint_filter.reset(setup.q_init)
    gains = PathFollowingGains(
        pole_tangential=sc.controller.pole_tangential,
        pole_transversal=sc.controller.pole_transversal,
        pole_rotational=sc.controller.pole_rotational,
        nullspace_k0=sc.controller.nullspace_k0,
        nullspace_k1=sc.controller.nullspace_k1,
    )
    pf = PathFollowingController(
        robot, setup.curve, setup.spool, gains, q_ref=setup.reference, added_inertia=added,
        pt_frame=setup.pt_frame,
        orientation_feedforward=sc.controller.orientation_feedforward, dt=dt,
    )  # fmt: skip
    eta_target = np.zeros(1)
    eta_filter = SetpointFilter(
        1, dt, rate_limit=mo.v_max_m_s, pole=sc.controller.setpoint_filter_pole
    )
    sa = sc.safety
    supervisor = SafetySupervisor(
        robot,
        SafetyLimits(
            max_path_distance_m=sa.max_path_distance_m,
            torque_saturation_steps=sa.torque_saturation_steps,
            joint_velocity_ratio=sa.joint_velocity_ratio,
            joint_position_margin_rad=math.radians(sa.joint_position_margin_deg),
            min_tension_ratio=sa.min_tension_ratio,
        ),
    )
    stop = SafeStop(robot, sa.stop_ramp_s, sa.stop_damping_1_s, dt)

    motor = SpoolMotor(torque_limit_Nm=fl.spool_torque_limit_Nm, dt=dt)
    motor.reset()
    tau_m_d = desired_motor_torque(sc.rope.tension_N, sc.rope.spool_radius_m)
    r_a = sc.rope.spool_radius_m
    rope = RopeTracker(sc.rope.anchor, sc.rods, spool_radius_m=r_a)
    rope.reset()
    n_rods = len(sc.rods)

    length = setup.curve.length
    t_traverse_est = length / mo.v_max_m_s + 2.0
    t_stop_nominal = mo.t_traversal_s + t_traverse_est + SETTLE_S
    t_end = t_end_s if t_end_s is not None else t_stop_nominal + 30.0
    nsteps_max = int(math.ceil(t_end / dt))
    t_tension_check = mo.t_spool_on_s + TENSION_SETTLE_S

    if log_path is None:
        fd, tmp = tempfile.mkstemp(suffix=".rwlog", prefix="ropewind-")
        os.close(fd)
        log_path = tmp
    meta = {
        "scenario": sc.to_dict(),
        "frame": sc.orientation.frame,
        "version": __version__,
        "seed": fl.seed,
        "dt_s": dt,
        "q_start": setup.q_start,
        "q_init": setup.q_init,
        "psi_start": setup.psi_start,
        "path_length_m": length,
        "rods": [r.name for r in sc.rods],
    }
    signals = dict(SIGNALS, wrap_deg=n_rods)
    writer = LogWriter(log_path, signals, meta)
    nan_scalars = np.full(_N_SCALARS, np.nan)
    offs = {}
    c = 0
    for k, w in signals.items():
        offs[k] = slice(c, c + w)
        c += w

    tau_ext = np.zeros(n)  # true external torque on the plant (rope)
    tau_ext_hat = np.zeros(n)  # the controller's estimate
    tau_ext_est = np.zeros(n)  # estimate incl. injected bias and noise
    tau_plant = np.zeros(n)  # external + friction torque on the plant
    rope_force = np.zeros(3)
    lag_s = sc.robot.tau_ext_estimate_lag_s
    lag = math.exp(-dt / lag_s) if lag_s > 0.0 else 0.0
    est_gain = sc.robot.tau_ext_estimate_gain
    ws_plant = robot.workspace()

    status = "completed"
    abort_reason = ""
    abort_time = None
    stop_steps_left = -1  # > 0 while the safe stop ramps and holds
    eta1_d = eta2_d = eta1_dd = 0.0
    pf_started = False
    hold = 0.0
    t_reached = None
    wall0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        # disable=None: no bar when the output is not a terminal (CI logs, pipes).
        bar = tqdm(total=round(t_stop_nominal, 1), unit="s sim", disable=None,
                   desc=f"simulate {sc.orientation.frame}")  # fmt: skip
    k = 0
    try:
        for k in range(nsteps_max):
            t = k * dt
            q, dq = plant.q, plant.dq
            if not (math.isfinite(float(q @ q)) and math.isfinite(float(dq @ dq))):
                if status == "completed":  # the simulated arm itself diverged: nothing to stop
                    status, abort_reason, abort_time = "aborted", "non_finite: plant state", t
                break

            # Rope and spool motor (Eq. 4.1): the rope pulls the TCP towards where it leaves
            # its last contact (anchor or last wrap), with the tension the motor holds.
            spool_on = t >= mo.t_spool_on_s
            motor_cmd = tau_m_d if spool_on else 0.0
            tau_m = motor.step(motor_cmd)
            ws_plant.update_kinematics(q)
            leave = rope.step(t, ws_plant.p, ws_plant.R[:, 2])
            intact = faults.rope_intact(t)
            tension = tau_m / r_a if intact else 0.0
            # τ_ext = Jᵀ [F; m]: the rope's pull and the motor's reaction torque about the
            # spool axis on the housing; then the robot's lagged estimate of it.
            _rope_torque(
                ws_plant.T, ws_plant.J, leave, tension, -tau_m if intact else 0.0, lag,
                est_gain, rope_force, tau_ext, tau_ext_hat,
            )  # fmt: skip
            tau_ext_est[:] = tau_ext_hat
            faults.corrupt_estimate(tau_ext_est)
            q_m, dq_m = faults.measure(q, dq)

            t0 = time.perf_counter()
            if stop_steps_left >= 0:
                phase = 3.0
                tau = stop.step(q_m, dq_m, tau_ext_est)
            elif t < mo.t_controller_on_s:
                phase = 0.0
                qd, dqd, ddqd = joint_filter.step(setup.q_start)
                tau = ct.step(q_m, dq_m, qd, dqd, ddqd, tau_ext_est)
            else:
                if not pf_started:
                    pf.reset(q_m, dq_m)
                    hold = setup.curve.arc_length(pf.theta_star)
                    eta_filter.reset(np.array([hold]))
                    pf_started = True
                target = length if t >= mo.t_traversal_s else hold
                phase = 2.0 if t >= mo.t_traversal_s else 1.0
                eta_target[0] = target
                y, dy, ddy = eta_filter.step(eta_target)
                eta1_d, eta2_d, eta1_dd = float(y[0]), float(dy[0]), float(ddy[0])
                tau = pf.step(q_m, dq_m, tau_ext_est, eta1_d, eta2_d, eta1_dd)
            if stop_steps_left < 0:
                supervisor.clip_torque(tau)
                code = supervisor.check(
                    q_m, dq_m, tau, pf_started, pf.distance, pf.feasible,
                    (tension / sc.rope.tension_N) if t >= t_tension_check else None,
                    spool_on and motor.saturated,
                )  # fmt: skip
                if code:
                    status, abort_reason, abort_time = "aborted", supervisor.reason, t
                    stop.start(tau, q_m)
                    stop_steps_left = int(round((sa.stop_ramp_s + sa.stop_hold_s) / dt))
            step_us = (time.perf_counter() - t0) * 1e6

            row = writer.row
            if pf_started:
                row[:_N_SCALARS] = (
                    t, phase, pf.theta_star, pf.alpha, pf.eta[0], pf.eta[1], eta1_d, eta2_d,
                    eta1_dd, pf.distance, tau_m, motor_cmd, step_us,
                )  # fmt: skip
                row[offs["xi"]] = pf.xi
                row[offs["B"]] = pf.spool_axis
                row[offs["B_d"]] = pf.spool_axis_desired
                row[offs["e_r"]] = pf.e_r
            else:
                row[:_N_SCALARS] = nan_scalars
                row[0] = t
                row[1] = phase
                row[offs["tau_m"]] = tau_m
                row[offs["tau_m_d"]] = motor_cmd
                row[offs["step_us"]] = step_us
                row[offs["xi"]] = np.nan
                row[offs["B"]] = ws_plant.R[:, 2]
                row[offs["B_d"]] = np.nan
                row[offs["e_r"]] = np.nan
            row[offs["q"]] = q
            row[offs["dq"]] = dq
            row[offs["tau"]] = tau
            row[offs["tau_ext"]] = tau_ext
            row[offs["tau_ext_hat"]] = tau_ext_est
            row[offs["y_t"]] = ws_plant.p
            row[offs["rope_force"]] = rope_force
            row[offs["wrap_deg"]] = rope.wrap_deg
            writer.commit()

            if stop_steps_left == 0 or not (np.all(np.isfinite(q)) and np.all(np.isfinite(tau))):
                break  # the stop has held long enough (or nothing can be simulated any more)
            if stop_steps_left > 0:
                stop_steps_left -= 1

            np.add(tau_ext, faults.joint_friction(dq), out=tau_plant)
            plant.step(faults.delayed(tau), tau_plant)

            if pf_started and t >= mo.t_traversal_s and t_reached is None:
                if eta1_d >= length - 1e-6:
                    t_reached = t
            if t_reached is not None and t - t_reached >= SETTLE_S and t_end_s is None:
                break
            if bar is not None and k % 500 == 0:
                bar.n = min(round(t, 1), bar.total)
                bar.refresh()
        else:
            if t_end_s is None and status == "completed":
                status, abort_reason, abort_time = (
                    "aborted", "did not reach the path end in time", t_end
                )  # fmt: skip
    except KeyboardInterrupt:
        status, abort_reason, abort_time = "aborted", "interrupted", k * dt
        raise
    finally:
        wall = time.perf_counter() - wall0
        if bar is not None:
            bar.n = bar.total if status == "completed" else bar.n
            bar.close()
        writer.flush()
        partial = read_log(log_path)
        summary = summarise(setup, partial.signals, status, abort_reason, abort_time, wall)
        summary["torque_saturation_cycles"] = supervisor.saturation_count
        summary.update(_rope_summary(sc, partial.signals))
        summary["preflight"] = pre.to_dict()
        writer.close({"summary": summary})
    return SimulationResult(partial.signals, summary, meta, Path(log_path))


def _rope_summary(scenario, signals: dict[str, np.ndarray]) -> dict[str, Any]:
    """``rods`` (wrap angle, turns required, wound) and ``snag_intervals`` of the rope check."""
    from ropewind.sim.rope_check import check_rope_signals  # the check imports this module

    if signals["t"].size < 2:
        return {"rods": [], "snag_intervals": []}
    return check_rope_signals(scenario, signals).to_summary()


def summarise(
    setup: WindingSetup,
    s: dict[str, np.ndarray],
    status: str,
    abort_reason: str,
    abort_time: float | None,
    wall_s: float,
) -> dict[str, Any]:
    """The summary figures of a run (keys documented in ``docs/simulation.md``)."""
    robot = setup.robot
    sc = setup.scenario
    t = s["t"]
    if t.size == 0:
        raise InvalidInputError("the run produced no samples")
    trav = s["phase"] == 2.0
    d = s["d"][trav]
    Bdot = np.clip(np.sum(s["B"] * s["B_d"], axis=1), -1.0, 1.0)
    ang = np.degrees(np.arccos(Bdot))[trav]
    start_idx = np.argmax(trav) if np.any(trav) else None
    traversal_time = None
    if start_idx is not None:
        reached = np.nonzero(trav & (s["theta_star"] >= 1.0 - 1e-6))[0]
        if reached.size:
            traversal_time = float(t[reached[0]] - t[start_idx])
    q = s["q"]
    margin = np.minimum(q - robot.q_min, robot.q_max - q)
    step_us = s["step_us"][(s["phase"] == 1.0) | (s["phase"] == 2.0)]

    def stat(a: np.ndarray, f) -> float | None:
        a = a[np.isfinite(a)]
        return float(f(a)) if a.size else None

    def rms(a: np.ndarray) -> float:
        return np.sqrt(np.mean(a**2))

    theta_end = s["theta_star"][-1]
    return {
        "scenario": sc.name,
        "frame": sc.orientation.frame,
        "plant": sc.robot.plant,
        "status": status,
        "abort_reason": abort_reason,
        "abort_time_s": abort_time,
        "duration_s": float(t[-1]),
        "traversal_time_s": traversal_time,
        "final_theta": float(theta_end) if np.isfinite(theta_end) else None,
        "path_length_m": float(setup.curve.length),
        "max_path_distance_mm": stat(d * 1e3, np.max),
        "rms_path_distance_mm": stat(d * 1e3, rms),
        "max_orientation_error_deg": stat(ang, np.max),
        "rms_orientation_error_deg": stat(ang, rms),
        "max_torque_ratio": float(np.max(np.abs(s["tau"]) / robot.tau_max)),
        "max_joint_velocity_ratio": float(np.max(np.abs(s["dq"]) / robot.dq_max)),
        "min_joint_limit_margin_deg": float(np.degrees(np.min(margin))),
        "controller_step_us_median": stat(step_us, np.median),
        "controller_step_us_p99": stat(step_us, lambda a: np.percentile(a, 99)),
        "realtime_factor": float(t[-1] / wall_s) if wall_s > 0 else None,
        "wall_time_s": float(wall_s),
        "version": __version__,
    }


@njit(cache=True, nogil=True)
def _rope_torque(
    T, J, leave, tension, moment, lag, gain, force, tau_ext, tau_hat
):  # pragma: no cover
    """force = tension towards the leave point; τ_ext = Jᵀ [force; moment·z_tcp];
    τ̂ ← lag·τ̂ + (1 − lag)·gain·τ_ext (first-order lag of the estimate)."""
    d0 = leave[0] - T[0, 3]
    d1 = leave[1] - T[1, 3]
    d2 = leave[2] - T[2, 3]
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    k = tension / dist if dist > 1e-9 else 0.0
    force[0], force[1], force[2] = k * d0, k * d1, k * d2
    m0, m1, m2 = moment * T[0, 2], moment * T[1, 2], moment * T[2, 2]
    for j in range(tau_ext.shape[0]):
        tau_ext[j] = (J[0, j] * force[0] + J[1, j] * force[1] + J[2, j] * force[2]
                      + J[3, j] * m0 + J[4, j] * m1 + J[5, j] * m2)  # fmt: skip
        tau_hat[j] = lag * tau_hat[j] + (1.0 - lag) * gain * tau_ext[j]
