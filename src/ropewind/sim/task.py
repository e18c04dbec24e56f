"""The winding task: what the controller does each cycle, whatever robot it runs against.

Phases, as in the thesis (§4.6–4.7): a computed-torque controller (Eq. 4.30) drives the arm from
its initial configuration to the IK solution of the path start plus the initial offset d₀; the
path-following controller is switched on at ``t_controller_on_s``; the spool motor at
``t_spool_on_s``; the traversal (η₁ᵈ from the setpoint filter, rate-limited to v_max) starts at
``t_traversal_s``; the task is finished when η₁ᵈ has reached the path length and the arm has
settled. Every cycle the safety supervisor clips the torque and checks the limits; a stop (its
own, or one requested from outside: missed deadlines, a lost link) switches to
:class:`~ropewind.control.supervisor.SafeStop`, which holds for ``stop_hold_s``.

:class:`WindingTask` is used by the lockstep simulation (:mod:`ropewind.sim.closed_loop`) and by
the real-time loop runner (:mod:`ropewind.rt.runner`) alike.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ropewind.clock import monotonic
from ropewind.control.computed_torque import ComputedTorqueController
from ropewind.control.path_following import PathFollowingController
from ropewind.control.pf_cycle import PathFollowingCycle
from ropewind.control.setpoint_filter import SetpointFilter
from ropewind.control.supervisor import SafeStop, SafetySupervisor, StopReason
from ropewind.robot.interface import RobotState
from ropewind.sim.setup import JOINT_RATE_RAD_S
from ropewind.sim.states import Phase, RunStatus

__all__ = [
    "WindingTask",
    "SIGNALS",
    "SETTLE_S",
    "JOINT_RATE_RAD_S",
    "TENSION_SETTLE_S",
    "run_signals",
    "warm_up_task",
    "fill_pf_row",
    "fill_approach_row",
]

#: Logged signals and their widths (one row per control step). Units: SI (s, rad, N m, m).
SIGNALS: dict[str, int] = {
    # Scalars first, contiguous, so that a step writes them in one assignment.
    "t": 1,
    "phase": 1,  # Phase: 0 computed torque, 1 path following (hold), 2 traversal, 3 safe stop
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
    "tau": 7,
    "tau_ext_hat": 7,  # the controller's estimate
    "xi": 4,
    "B": 3,
    "B_d": 3,
    "e_r": 3,
    # What the robot side knows, last and in this order (then "wrap_deg", one per rod), so
    # that a simulated cell's truth block is one copy (SimulatedRobot.truth).
    "q": 7,
    "dq": 7,
    "tau_ext": 7,  # true external torque on the arm (plant); NaN where unknown (a real arm)
    "y_t": 3,
    "rope_force": 3,
}
_N_SCALARS = 13  # the leading width-1 signals above

SETTLE_S = 1.5  # run this long after η₁ᵈ reached the path length [s]
TENSION_SETTLE_S = 0.05  # the tension check starts this long after the spool motor is on [s]
TIME_MARGIN_S = 30.0  # a run that has not finished this long after its nominal end is stuck
MAX_CATCH_UP_STEPS = 100  # at most this many missed robot periods are caught up at once
PREWARM_CYCLES = 4  # the last approach cycles warm the path follower up (WindingTask._prewarm)


def run_signals(scenario) -> dict[str, int]:
    """The logged signals of a run of ``scenario``: :data:`SIGNALS`, then ``wrap_deg`` (one
    column per rod) right after the robot side, the order of a simulated cell's truth block."""
    return dict(SIGNALS, wrap_deg=len(scenario.rods))


def signal_offsets(signals: dict[str, int]) -> dict[str, slice]:
    """Column slices of each signal in a log row."""
    offs, c = {}, 0
    for k, w in signals.items():
        offs[k] = slice(c, c + w)
        c += w
    return offs


class WindingTask:
    """The controller side of a winding: phases, controllers, supervisor, safe stop.

    Args:
        setup: the :class:`ropewind.sim.setup.WindingSetup`.
        t_end_s: finish at this robot time [s] instead of after the traversal has settled.

    Attributes:
        tau: the torque command of the last step [N m], shape (7,) (after clipping).
        motor_cmd: the spool motor torque command of the last step [N m].
        phase: the :class:`~ropewind.sim.states.Phase`.
        finished: the task is over (settled after the traversal, a stop has held, ``t_end_s``
            reached, or the command is not finite).
        t_nominal_s: when the winding should be over [s]: traversal start, path length at the
            speed limit, 2 s of margin, and the settling time.
        t_limit_s: ``t_end_s``, or ``TIME_MARGIN_S`` after the nominal end: the loops end the
            run there (``timed_out``).
        status, abort_reason, abort_time: the :class:`~ropewind.sim.states.RunStatus`, why the
            run was aborted (``""`` if not), and when [s] (read-only: :meth:`abort` and
            :meth:`request_stop` end a run).
    """

    def __init__(self, setup, t_end_s: float | None = None) -> None:
        sc = setup.scenario
        self.setup = setup
        robot = setup.robot
        self.robot = robot
        n = robot.dof
        self.dt = dt = sc.sim.dt_s
        mo = sc.motion
        self._mo = mo
        added = setup.added_inertia
        self.ct = ComputedTorqueController(robot, pole=-10.0, added_inertia=added)
        self.joint_filter = SetpointFilter(n, dt, rate_limit=JOINT_RATE_RAD_S)
        self.pf = PathFollowingController(
            robot, setup.curve, setup.spool, sc.controller, q_ref=setup.reference,
            added_inertia=added, pt_frame=setup.pt_frame, dt=dt,
        )  # fmt: skip
        self.eta_filter = SetpointFilter(
            1, dt, rate_limit=mo.v_max_m_s, pole=sc.controller.setpoint_filter_pole
        )
        sa = sc.safety
        self._sa = sa
        self.supervisor = SafetySupervisor(robot, sa)
        self.safe_stop = SafeStop(robot, sa.stop_ramp_s, sa.stop_damping_1_s, dt)
        self._cycle = PathFollowingCycle(self.eta_filter, self.pf, self.supervisor)
        self._tau_m_d = sc.rope.motor_torque_Nm  # Eq. (4.1)
        self._tension_set = sc.rope.tension_N
        self._t_tension_check = mo.t_spool_on_s + TENSION_SETTLE_S
        self.length = setup.curve.length
        self.t_end_s = t_end_s
        # How long the winding should take, and the time after which it counts as stuck.
        self.t_nominal_s = mo.t_traversal_s + mo.traversal_time_s(self.length) + 2.0 + SETTLE_S
        self.t_limit_s = t_end_s if t_end_s is not None else self.t_nominal_s + TIME_MARGIN_S
        self.tau = np.zeros(n)
        self.motor_cmd = 0.0
        self.phase = Phase.APPROACH
        self.step_us = 0.0
        self.eta1_d = self.eta2_d = self.eta1_dd = 0.0
        self.pf_started = False
        self.finished = False
        self._status = RunStatus.COMPLETED
        self._abort_reason = ""
        self._abort_time: float | None = None
        self._hold = 0.0
        self._t_reached: float | None = None
        self._stop_steps_left = -1  # > 0 while the safe stop ramps and holds
        self._q_last = setup.q_init
        self._t_prev = -self.dt
        self._row_offs: dict[str, slice] | None = None  # the layout bind_row was made for
        pf = self.pf
        self._result_idx = np.array(
            [_index_in(pf.buffer, pf.signal_view(k))[0] for k in ("theta_star", "feasible",
                                                                   "distance")]
        )  # fmt: skip
        self._warm_theta = 0.0

    def start(self, state: RobotState) -> None:
        """Begin at the measured state: the approach starts where the arm is."""
        self.joint_filter.reset(state.q)
        self._q_last = state.q
        self._t_prev = state.t - self.dt

    @property
    def status(self) -> RunStatus:
        """:attr:`RunStatus.COMPLETED` until the run is aborted."""
        return self._status

    @property
    def abort_reason(self) -> str:
        """Why the run was aborted (``key: detail``, see :class:`StopReason`), or ``""``."""
        return self._abort_reason

    @property
    def abort_time(self) -> float | None:
        """When the run was aborted [s] (robot time), or None."""
        return self._abort_time

    def abort(self, reason: str, t: float, *, supersede: bool = False) -> None:
        """Mark the run aborted for ``reason`` at robot time ``t`` [s], commanding nothing: for a
        loop that ends the run itself (the plant diverged, Ctrl-C, out of time, the link lost).

        The first reason is kept; with ``supersede`` (an end that overrides what came before:
        a lost link) ``reason`` comes first and an earlier one follows in parentheses, at the
        earlier time.
        """
        if self._status is RunStatus.COMPLETED:
            self._status, self._abort_reason, self._abort_time = RunStatus.ABORTED, reason, t
        elif supersede:
            self._abort_reason = f"{reason} (after {self._abort_reason})"

    def request_stop(self, reason: StopReason, detail: str, t: float) -> None:
        """Stop safely from outside the control step (missed deadlines:
        :attr:`StopReason.DEADLINE_MISSED`): the run is aborted and the safe stop ramps and
        holds."""
        if self._stop_steps_left >= 0:
            return
        self._stop(reason.describe(detail), t)
        self.safe_stop.start(self.tau, self._q_last)

    def _stop(self, reason: str, t: float) -> None:
        self.abort(reason, t)
        sa = self._sa
        self._stop_steps_left = int(round((sa.stop_ramp_s + sa.stop_hold_s) / self.dt))

    def step(self, state: RobotState) -> np.ndarray:
        """One control cycle: the torque command [N m], shape (7,) (:attr:`tau`), and the spool
        motor command (:attr:`motor_cmd`) for the measured ``state``."""
        t = state.t
        q_m, dq_m, tau_ext = state.q, state.dq, state.tau_ext
        self._q_last = q_m
        mo = self._mo
        pf = self.pf
        t0 = monotonic()  # the clock a compiled stretch times its cycles with
        # Robot periods since the last call beyond the one of this call: a real-time robot
        # steps on by itself when a command is late; the setpoint filters catch up, so that the
        # desired motion stays a function of robot time.
        behind = min(int(round((t - self._t_prev) / self.dt)) - 1, MAX_CATCH_UP_STEPS)
        self._t_prev = t
        self.motor_cmd = self._motor_cmd_at(t)
        if self._stop_steps_left >= 0:
            self.phase = Phase.SAFE_STOP
            tau = self.safe_stop.step(q_m, dq_m, tau_ext)
            code = StopReason.OK  # the stop is not checked: it is what a check leads to
        elif t < mo.t_controller_on_s:
            self.phase = Phase.APPROACH
            for _ in range(behind):
                self.joint_filter.step(self.setup.q_start)
            qd, dqd, ddqd = self.joint_filter.step(self.setup.q_start)
            tau = self.ct.step(q_m, dq_m, qd, dqd, ddqd, tau_ext)
            code = self.supervisor.check(
                q_m, dq_m, tau, False, 0.0, True, self._tension_ratio(state),
                self._motor_saturated(state), clip=True,
            )  # fmt: skip
            cycles_left = int(round((mo.t_controller_on_s - t) / self.dt))
            if 1 <= cycles_left <= PREWARM_CYCLES:
                self._prewarm(PREWARM_CYCLES - cycles_left, q_m, dq_m, tau_ext)
        else:
            if not self.pf_started:
                pf.reset(q_m, dq_m)
                self._hold = float(pf.eta[0])  # η₁ at the switch-on: the arc length at ϑ*
                self.eta_filter.reset(np.array([self._hold]))
                self.pf_started = True
            self.phase = self._pf_phase_at(t)
            target = self.length if self.phase is Phase.TRAVERSAL else self._hold
            # η₁ᵈ filter, path follower, clip and joint checks: one compiled call (pf_cycle)
            cyc = self._cycle
            code = cyc.step(
                q_m, dq_m, tau_ext, target, behind + 1, self._tension_ratio(state),
                self._motor_saturated(state),
            )  # fmt: skip
            self.eta1_d, self.eta2_d, self.eta1_dd = cyc.eta1_d, cyc.eta2_d, cyc.eta1_dd
            tau = pf.tau
        return self._end_step(code, tau, t, q_m, t0)

    def _motor_cmd_at(self, t: float) -> float:
        """The spool motor's command at robot time ``t`` [N m]: the set torque once it is on."""
        return self._tau_m_d if t >= self._mo.t_spool_on_s else 0.0

    def _pf_phase_at(self, t: float) -> Phase:
        """The path follower's phase at robot time ``t``: the traversal, or the hold before."""
        return Phase.TRAVERSAL if t >= self._mo.t_traversal_s else Phase.HOLD

    def _motor_saturated(self, state: RobotState) -> bool:
        """The spool motor saturated, which counts once it is on."""
        return state.t >= self._mo.t_spool_on_s and state.motor_saturated

    def _tension_ratio(self, state: RobotState) -> float | None:
        """The measured tension over the set one, once it is checked (None before)."""
        return (state.tension / self._tension_set) if state.t >= self._t_tension_check else None

    def resume_cycle(self, state: RobotState, r: int, t0: float) -> np.ndarray:
        """Finish a path-following cycle whose compiled part ran in a compiled loop
        (``sim.lockstep``: its pre-cycle work done there as :meth:`step` does it, then
        ``pf_cycle_kernel``, which returned ``r``), begun at ``t0`` (``ropewind.clock``): the
        supervisor's decision and the rest of :meth:`step`. Returns τ as :meth:`step` does."""
        cyc = self._cycle
        code = cyc.complete(
            r, state.q, state.dq, self._tension_ratio(state), self._motor_saturated(state)
        )
        self.eta1_d, self.eta2_d, self.eta1_dd = cyc.eta1_d, cyc.eta2_d, cyc.eta1_dd
        return self._end_step(code, self.pf.tau, state.t, state.q, t0)

    def _end_step(self, code, tau, t: float, q_m, t0: float) -> np.ndarray:
        """The end of :meth:`step` after the controller's command ``tau`` and the supervisor's
        ``code``: a stop, the logged command and cycle time, and whether the task is over."""
        tau_finite = False  # known to be finite (no test needed below)
        if self._stop_steps_left < 0:
            if code:
                self._stop(self.supervisor.reason, t)
                self.safe_stop.start(tau, q_m)
            tau_finite = code == 0  # code 1 is the first check: any non-finite q, dq or τ
        self.tau[:] = tau
        self.step_us = (monotonic() - t0) * 1e6

        # When is the task over?
        if self._stop_steps_left == 0 or not (
            tau_finite or math.isfinite(float(self.tau @ self.tau))
        ):
            self.finished = True  # the stop has held long enough (or nothing can be commanded)
        elif self._stop_steps_left > 0:
            self._stop_steps_left -= 1
        if self.pf_started and self.phase is Phase.TRAVERSAL and self._t_reached is None:
            if self.eta1_d >= self.length - 1e-6:
                self._t_reached = t
        if self.t_end_s is not None:
            if t + 1.5 * self.dt > self.t_end_s:  # the last row is the one before t_end_s
                self.finished = True
        elif self._t_reached is not None and t - self._t_reached >= SETTLE_S:
            self.finished = True
        return self.tau

    # ------------------------------------------------------------ the compiled stretches
    def lockstep_constants(self) -> dict[str, float] | None:
        """What ``sim.lockstep`` needs of the task for a whole run (``STRETCH_STATE``'s names),
        or None when the path-following cycle is not one compiled call with the dynamics
        inside (a curve projected in Python, a model on Pinocchio's dynamics)."""
        if self._cycle.kernel_args is None or self.ct.kernel_args is None:
            return None  # (the computed torque's kernel: the compiled dynamics)
        mo, lim = self._mo, self._sa
        return {
            "dt": self.dt, "length": self.length, "t_controller_on": mo.t_controller_on_s,
            "t_spool_on": mo.t_spool_on_s,
            "t_traversal": mo.t_traversal_s, "t_tension_check": self._t_tension_check,
            "tension_set": self._tension_set, "max_distance": lim.max_path_distance_m,
            "min_tension_ratio": lim.min_tension_ratio,
            "t_end": math.inf if self.t_end_s is None else self.t_end_s,
            # with t_end_s the settling does not end the task (step)
            "settle_s": SETTLE_S if self.t_end_s is None else math.inf,
        }  # fmt: skip

    def in_quiet_phase(self) -> bool:
        """No stop is under way and the task is not over: periods may run compiled (the
        approach's or the path follower's)."""
        return self._stop_steps_left < 0 and not self.finished

    def lockstep_state(self, t: float, offsets: dict[str, slice], approach: bool) -> dict:
        """The task's part of a compiled stretch from robot time ``t`` (``sim.lockstep``) of
        the ``approach`` or the path following: the phase, target and motor command
        :meth:`step` would take at ``t``, the arrays."""
        mo = self._mo
        traverse = t >= mo.t_traversal_s
        spool_on = t >= mo.t_spool_on_s
        if offsets is not self._row_offs:
            self.bind_row(offsets)
        if approach:
            filt = self.joint_filter.kernel_args
            filt[5][:] = self.setup.q_start  # the target, as joint_filter.step sets it
            return {
                "phase": float(Phase.APPROACH), "spool_on": float(spool_on),
                "checked": float(t >= self._t_tension_check),
                "motor_cmd": self._motor_cmd_at(t), "filter": filt,
                "ct": self.ct.kernel_args, "joint_limits": self.supervisor.joint_limits,
                "row": (self._row_fixed, self._row_nan, self._row_b),
            }  # fmt: skip
        pf = self.pf
        return {
            "theta_star": pf.theta_star, "target": self.length if traverse else self._hold,
            "phase": float(self._pf_phase_at(t)),
            "spool_on": float(spool_on), "traverse": float(traverse),
            "checked": float(t >= self._t_tension_check),
            "t_reached": math.nan if self._t_reached is None else self._t_reached,
            "motor_cmd": self._motor_cmd_at(t), "cycle": self._cycle.kernel_args,
            "tau": pf.tau,
            "buf": pf.buffer, "idx": self._result_idx,
            "row": (self._row_cols, self._row_src, self._row_fixed),
        }  # fmt: skip

    def after_lockstep(
        self, done: int, approach: bool, t_step: float, step_us: float, e1d: float, e2d: float,
        e1dd: float,
    ) -> None:  # fmt: skip
        """Take over after a compiled stretch of the ``approach`` or the path following that
        began one period at least, the last at ``t_step`` [s], and completed ``done`` (the
        last's cycle time and filter output given); a pending period is finished by
        :meth:`resume_approach` or :meth:`resume_cycle`. A stretch crosses no boundary of the
        phase or the spool motor: both are those :meth:`step` sets at ``t_step``."""
        self._t_prev = t_step
        self.phase = Phase.APPROACH if approach else self._pf_phase_at(t_step)
        self.motor_cmd = self._motor_cmd_at(t_step)
        if done:
            self.step_us = step_us
            self.supervisor.saturated_steps = 0  # its quiet cycles clipped nothing
            if not approach:
                self.pf.finish_step(True)
                cyc = self._cycle
                cyc.eta1_d, cyc.eta2_d, cyc.eta1_dd = e1d, e2d, e1dd
                self.eta1_d, self.eta2_d, self.eta1_dd = e1d, e2d, e1dd

    def resume_approach(self, state: RobotState, r: int, t0: float) -> np.ndarray:
        """Finish an approach cycle whose compiled part (the joint filter, the computed
        torque, the clip and joint checks: ``clipped + 2·state`` = ``r``) ran in a compiled
        stretch (``sim.lockstep``), begun at ``t0`` (``ropewind.clock``): the supervisor's
        decision and the rest of :meth:`step`."""
        code = self.supervisor.judge(
            bool(r & 1), r >> 1, state.q, state.dq, False, 0.0, True, self._tension_ratio(state),
            self._motor_saturated(state),
        )  # fmt: skip
        return self._end_step(code, self.ct.tau, state.t, state.q, t0)

    def _prewarm(self, i: int, q: np.ndarray, dq: np.ndarray, tau_ext: np.ndarray) -> None:
        """Piece ``i`` of a dry run of the path follower's switch-on, one per cycle in the
        last approach cycles (its reset re-initialises all of its state at the switch).

        Why: after seconds of the approach the path follower's code and data (Pinocchio
        data, spline and projection tables) are out of the caches; measured, its switch-on
        then took ~0.9 ms instead of ~0.1 ms, and a real-time cycle that late makes the robot
        hold the approach's command for a period. In pieces, each cycle stays short.
        """
        pf = self.pf
        if i == 0:
            pf.ws.update(q, dq)
            self._warm_theta = pf.projector.project(pf.ws.p, None).theta_star
        elif i == 1:
            pf.spool.reset(self._warm_theta)
            self.setup.curve.arc_length(self._warm_theta)
        elif i == 2:
            pf.reset(q, dq)
        else:
            pf.step(q, dq, tau_ext, float(pf.eta[0]), 0.0, 0.0)

    def fill_row(
        self,
        row: np.ndarray,
        offs: dict[str, slice],
        state: RobotState,
        truth: np.ndarray | None = None,
        tcp_pose: np.ndarray | None = None,
    ) -> bool:
        """Write the controller's signals of the last step into a log row. The robot side
        (``q, dq, tau_ext, y_t, rope_force, wrap_deg``, and ``B`` before the path follower is
        on) is written by the caller, unless the robot side's values come as one ``truth``
        block in the log's order (``SimulatedRobot.truth``, with its TCP pose ``tcp_pose``
        (4, 4) for ``B``): then it is copied in the same compiled call, and the return value
        is True."""
        pf = self.pf
        if offs is not self._row_offs:
            self.bind_row(offs)
        if self.pf_started:
            # One compiled call instead of ~12 slice assignments (the 1 kHz loop logs every
            # step): the controller's signals are gathered from its buffer by index.
            fill_pf_row(
                row, pf.buffer, self._row_cols, self._row_src, self.tau, state.tau_ext,
                self._row_fixed, _NO_TRUTH if truth is None else truth, state.t,
                float(self.phase), self.eta1_d, self.eta2_d, self.eta1_dd, state.tau_m,
                self.motor_cmd, self.step_us,
            )  # fmt: skip
            return truth is not None
        # Before the path follower is on (the first seconds): its signals are NaN.
        robot_side = truth is not None and tcp_pose is not None
        fill_approach_row(
            row, self._row_fixed, self._row_nan, self._row_b, self.tau, state.tau_ext,
            truth if robot_side else _NO_TRUTH, tcp_pose if robot_side else _NO_POSE, state.t,
            float(self.phase), state.tau_m, self.motor_cmd, self.step_us,
        )  # fmt: skip
        return robot_side

    def bind_row(self, offs: dict[str, slice]) -> None:
        """The gather indices of :meth:`fill_row` for the row layout ``offs``: log columns and
        the positions in the path follower's buffer of the signals it keeps there. Made at the
        first row of the path follower if not before; a real-time loop binds before its first
        cycle, so that the switch to the path follower costs no more than another cycle."""
        pf = self.pf
        cols, src = [], []
        for name, view in (
            ("theta_star", pf.signal_view("theta_star")), ("alpha", pf.signal_view("alpha")),
            ("eta1", pf.eta[0:1]), ("eta2", pf.eta[1:2]), ("d", pf.signal_view("distance")),
            ("xi", pf.xi), ("B", pf.spool_axis), ("B_d", pf.spool_axis_desired), ("e_r", pf.e_r),
        ):  # fmt: skip
            sl = offs[name]
            cols.extend(range(sl.start, sl.stop))
            src.extend(_index_in(pf.buffer, view))
        self._row_cols = np.array(cols, dtype=np.int64)
        self._row_src = np.array(src, dtype=np.int64)
        self._row_fixed = np.array(
            [offs[k].start for k in ("t", "phase", "eta1_d", "eta2_d", "eta1_dd", "tau_m",
                                     "tau_m_d", "step_us", "tau", "tau_ext_hat", "q")],
            dtype=np.int64,
        )  # fmt: skip
        # before the path follower is on: its signals NaN (the scalars, ξ, B_d, e_r); B
        nan = [*range(_N_SCALARS)]
        for name in ("xi", "B_d", "e_r"):
            nan.extend(range(offs[name].start, offs[name].stop))
        self._row_nan = np.array(nan, dtype=np.int64)
        self._row_b = offs["B"].start
        self._row_offs = offs

    def timed_out(self, t: float) -> None:
        """The task ran out of time without finishing (``t`` [s]): mark the run aborted."""
        if self.t_end_s is None:
            self.abort("did not reach the path end in time", t)


def warm_up_task(setup, steps: int = 5) -> None:
    """Run every branch of a throwaway task a few times at the initial configuration, so that
    the first real cycles do not pay for loading compiled code and first-call set-up (tens of
    ms; on a fresh install the compilation itself, tens of seconds)."""
    mo = setup.scenario.motion
    n = setup.robot.dof
    st = RobotState(q=np.array(setup.q_init, dtype=float), dq=np.zeros(n), tau_ext=np.zeros(n))
    task = WindingTask(setup)
    task.start(st)
    offs = signal_offsets(run_signals(setup.scenario))
    for t in (0.0, mo.t_controller_on_s, mo.t_traversal_s):
        st.t = t
        for _ in range(steps):
            task.step(st)
        row = np.zeros(offs["wrap_deg"].stop)
        task.fill_row(row, offs, st)  # loads the compiled row filler (ms) now, not at 2 s
    task.request_stop(StopReason.DEADLINE_MISSED, "warm-up", st.t)
    for _ in range(steps):
        task.step(st)


def _index_in(buf: np.ndarray, view: np.ndarray) -> np.ndarray:
    """Positions in the 1-D float64 array ``buf`` of the elements of its contiguous view."""
    off, rem = divmod(view.ctypes.data - buf.ctypes.data, buf.itemsize)
    if rem or view.ndim != 1 or view.strides != buf.strides or not (
        0 <= off and off + view.size <= buf.size
    ):  # fmt: skip
        raise ValueError("not a contiguous view of the buffer")
    return np.arange(off, off + view.size)


_NO_TRUTH = np.zeros(0)  # fill_row's truth block when the robot side writes its own columns
_NO_POSE = np.zeros((0, 0))


@njit(cache=True, nogil=True, inline="always")
def _fill_common(
    row, fixed, tau, tau_hat, truth, t, phase, tau_m, tau_m_d, step_us
):  # pragma: no cover
    """What every row holds at the columns ``fixed`` (order of WindingTask.bind_row): t, the
    phase, τ_m, τ_m,d, the cycle time, τ and τ̂_ext, and the robot side's ``truth`` block
    (may be empty) from column ``fixed[10]`` (``q``, the first of the robot side's signals)."""
    row[fixed[0]] = t
    row[fixed[1]] = phase
    row[fixed[5]] = tau_m
    row[fixed[6]] = tau_m_d
    row[fixed[7]] = step_us
    for j in range(tau.shape[0]):
        row[fixed[8] + j] = tau[j]
        row[fixed[9] + j] = tau_hat[j]
    for i in range(truth.shape[0]):
        row[fixed[10] + i] = truth[i]


@njit(cache=True, nogil=True)
def fill_approach_row(
    row, fixed, nan_cols, b_col, tau, tau_hat, truth, T, t, phase, tau_m, tau_m_d, step_us
):  # pragma: no cover - compiled  # fmt: skip
    """A row before the path follower is on: its signals NaN (``nan_cols``), then
    :func:`_fill_common`'s columns, and, if ``truth`` is not empty, the spool axis B = the
    TCP's z axis (third column of the pose ``T``) at ``b_col``."""
    for c in nan_cols:
        row[c] = np.nan
    _fill_common(row, fixed, tau, tau_hat, truth, t, phase, tau_m, tau_m_d, step_us)
    if truth.shape[0]:
        for r in range(3):
            row[b_col + r] = T[r, 2]


@njit(cache=True, nogil=True)
def fill_pf_row(
    row, buf, cols, src, tau, tau_hat, fixed, truth, t, phase, e1d, e2d, e1dd, tau_m, tau_m_d,
    step_us,
):  # pragma: no cover - compiled  # fmt: skip
    """row[cols] = buf[src] (the path follower's signals), η₁ᵈ, η₂ᵈ, η̈₁ᵈ at ``fixed[2:5]``,
    and :func:`_fill_common`'s columns."""
    for i in range(cols.shape[0]):
        row[cols[i]] = buf[src[i]]
    row[fixed[2]] = e1d
    row[fixed[3]] = e2d
    row[fixed[4]] = e1dd
    _fill_common(row, fixed, tau, tau_hat, truth, t, phase, tau_m, tau_m_d, step_us)
