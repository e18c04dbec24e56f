"""The quiet periods of the lockstep loop in one compiled call.

Most periods of a simulated run need no Python at all: the controller's cycle returns 0
(in the path-following phase ``control.pf_cycle``: the η₁ᵈ filter, the path follower with the
robot's dynamics, the torque clip and joint checks; in the approach the joint setpoint filter,
the computed torque of Eq. 4.30 and the same checks), the supervisor's other checks pass, the
log row is filled, and the rigid cell's period (``sim.cell.rigid_period``: RK4 of the ABA, TCP
kinematics, rope) runs. Stepped from Python, each period spent as much time in Python around
its compiled calls as in them (measured: the loop at 1.6-1.7x the plain Pinocchio loop, its
arithmetic alone at 3.3-3.5x). :func:`lockstep_stretch` and :func:`approach_stretch` run such
periods back to back, the same kernels in the same order as the Python loop
(``sim.closed_loop.run``) calls them, so the log is bit for bit the Python loop's but for the
cycle times (``tests/sim/test_lockstep.py``), and hand back to Python at the first period that
is not quiet:

- before a period (:data:`EXIT_BEFORE`) whose time crosses a boundary the task decides in
  Python (the path follower's prewarm cycles and switch-on, the spool motor on, the traversal's
  start, the tension check, the end of the run, the settling after the path end) or whose
  plant state is not finite;
- after the cycle of a period (:data:`EXIT_PENDING`) that clipped τ, met a joint limit or another
  check, found σ(ϑ*) on the base axis, or reached the path end: Python finishes that cycle
  (``WindingTask.resume_cycle`` or ``resume_approach``: the supervisor's decision and its
  text) and the period;
- after a period (:data:`EXIT_ROPE`) in which the rope tracker recorded a contact event (its
  record is Python's);
- after ``n`` periods (:data:`EXIT_LIMIT`): the progress, the log's chunk.

Each cycle's time (the logged ``step_us``) is read inside the loop with ``ropewind.clock``.
A stretch runs only where every part of a period is one of these kernels: the rigid plant of a
serial chain, no faults that need Python (``FaultInjector.ideal``), the compiled dynamics and
cycle; elsewhere the Python loop runs alone.
"""

from __future__ import annotations

import math

from numba import njit

from ropewind import clock
from ropewind.array_table import table_c2
from ropewind.clock import clock_ns
from ropewind.control.computed_torque import computed_torque_kernel
from ropewind.control.pf_cycle import CYCLE_ARRAYS, pf_cycle_kernel
from ropewind.control.setpoint_filter import step_kernel
from ropewind.control.supervisor import clip_and_joint_state, path_and_rope_code_kernel
from ropewind.layout import Layout
from ropewind.sim.cell import rigid_period
from ropewind.sim.task import PREWARM_CYCLES, fill_approach_row, fill_pf_row
from ropewind.winding.tension import motor_step_kernel, tension_from_motor_torque_kernel

__all__ = [
    "STRETCH_STATE",
    "EXIT_BEFORE",
    "EXIT_PENDING",
    "EXIT_ROPE",
    "EXIT_LIMIT",
    "LockstepStretch",
    "lockstep_stretch",
    "approach_stretch",
]

EXIT_BEFORE = 0  # stopped before a period that needs Python
EXIT_PENDING = 1  # the cycle of a period ran and returned something Python must decide
EXIT_ROPE = 2  # a period completed with rope contact events to record
EXIT_LIMIT = 3  # n periods completed

#: The stretch's scalars, in and out, in one float64 array: the robot's clock and the spool
#: motor as the cell keeps them (time [s], period count, motor torque [N m], tension [N],
#: motor saturated 0/1), the task's (ϑ* of the last cycle, η₁ᵈ, η₂ᵈ, η̈₁ᵈ, the last cycle's
#: time [µs], when the last period began [s]), what a pending exit hands over (the cycle's
#: start [ns, ``ropewind.clock``], its result, the rope events), and the constants of this
#: stretch (task: the filter's target [m], phase, path length [m], the boundaries [s] and
#: which side of them the stretch is on, the limits; cell: the motor's command [N m], limit
#: and lag, spool radius [m], the plant's sub-step [s] and count, the estimate's lag and gain).
STRETCH_STATE = Layout(
    "lockstep stretch state", t=(1,), seq=(1,), tau_m=(1,), tension=(1,), motor_saturated=(1,),
    theta_star=(1,), eta1_d=(1,), eta2_d=(1,), eta1_dd=(1,), step_us=(1,), t_step=(1,),
    t0_ns=(1,), r=(1,), ne=(1,),
    dt=(1,), target=(1,), phase=(1,), length=(1,), t_controller_on=(1,), t_spool_on=(1,),
    spool_on=(1,),
    t_traversal=(1,), traverse=(1,), t_tension_check=(1,), tension_checked=(1,),
    tension_set=(1,), max_distance=(1,), min_tension_ratio=(1,), t_end=(1,), t_reached=(1,),
    settle_s=(1,), motor_cmd=(1,), motor_limit=(1,), motor_phi=(1,), spool_radius=(1,), h=(1,),
    substeps=(1,), lag=(1,), gain=(1,),
)  # fmt: skip
# Each field's offset, a compile-time constant of the kernel.
_T = STRETCH_STATE.offset("t")
_SEQ = STRETCH_STATE.offset("seq")
_TAU_M = STRETCH_STATE.offset("tau_m")
_TENSION = STRETCH_STATE.offset("tension")
_SAT = STRETCH_STATE.offset("motor_saturated")
_THETA = STRETCH_STATE.offset("theta_star")
_E1D = STRETCH_STATE.offset("eta1_d")
_E2D = STRETCH_STATE.offset("eta2_d")
_E1DD = STRETCH_STATE.offset("eta1_dd")
_STEP_US = STRETCH_STATE.offset("step_us")
_T_STEP = STRETCH_STATE.offset("t_step")
_T0 = STRETCH_STATE.offset("t0_ns")
_R = STRETCH_STATE.offset("r")
_NE = STRETCH_STATE.offset("ne")
_DT = STRETCH_STATE.offset("dt")
_TARGET = STRETCH_STATE.offset("target")
_PHASE = STRETCH_STATE.offset("phase")
_LENGTH = STRETCH_STATE.offset("length")
_T_ON = STRETCH_STATE.offset("t_controller_on")
_T_SPOOL = STRETCH_STATE.offset("t_spool_on")
_SPOOL_ON = STRETCH_STATE.offset("spool_on")
_T_TRAV = STRETCH_STATE.offset("t_traversal")
_TRAVERSE = STRETCH_STATE.offset("traverse")
_T_TCHECK = STRETCH_STATE.offset("t_tension_check")
_TCHECKED = STRETCH_STATE.offset("tension_checked")
_TSET = STRETCH_STATE.offset("tension_set")
_MAX_D = STRETCH_STATE.offset("max_distance")
_MIN_RATIO = STRETCH_STATE.offset("min_tension_ratio")
_T_END = STRETCH_STATE.offset("t_end")
_T_REACHED = STRETCH_STATE.offset("t_reached")
_SETTLE = STRETCH_STATE.offset("settle_s")
_CMD = STRETCH_STATE.offset("motor_cmd")
_LIM = STRETCH_STATE.offset("motor_limit")
_PHI = STRETCH_STATE.offset("motor_phi")
_R_A = STRETCH_STATE.offset("spool_radius")
_H = STRETCH_STATE.offset("h")
_SUB = STRETCH_STATE.offset("substeps")
_LAG = STRETCH_STATE.offset("lag")
_GAIN = STRETCH_STATE.offset("gain")
_X = CYCLE_ARRAYS.index.x  # the η₁ᵈ filter's state (y, ẏ, ÿ) in the cycle's table


@njit(cache=True, nogil=True, inline="always")
def _leaves_stretch(s, t, sq_norm, spool_on, checked):  # pragma: no cover - compiled
    """Before a period at ``t``: the plant diverged, or the period crosses a boundary both
    kinds of stretch leave to Python (the spool motor on, the tension check, the run's end)."""
    if not math.isfinite(sq_norm[0]):
        return True  # the loop aborts
    if (t >= s[_T_SPOOL]) != spool_on or (t >= s[_T_TCHECK]) != checked:
        return True
    return t + 1.5 * s[_DT] > s[_T_END]  # this period ends the task


@njit(cache=True, nogil=True, inline="always")
def _other_checks(s, path_active, feasible, distance, spool_on, checked):  # pragma: no cover
    """The supervisor's checks after the joints' (SafetySupervisor.judge's rules): not 0 if
    one fails (Python then decides)."""
    return path_and_rope_code_kernel(
        path_active, feasible, distance, s[_MAX_D], spool_on and s[_SAT] != 0.0, checked,
        s[_TENSION] / s[_TSET], s[_MIN_RATIO],
    )  # fmt: skip


@njit(cache=True, nogil=True, inline="always")
def _hand_back(s, t0, r):  # pragma: no cover - compiled
    """A cycle Python finishes (:data:`EXIT_PENDING`): when it began, and the kernel's result
    (0 where ``r`` is -2: the kernel's checks passed, another decision is Python's)."""
    s[_T0] = float(t0)
    s[_R] = 0.0 if r == -2 else float(r)


@njit(cache=True, nogil=True, inline="always")
def _command(s, tau, task_tau, t0):  # pragma: no cover - compiled
    """A quiet cycle's end: the command copied to the task's (logged and sent), and the
    cycle's time [µs], kept in ``s`` and returned."""
    for i in range(tau.shape[0]):
        task_tau[i] = tau[i]
    step_us = (clock_ns() - t0) * 1e-3
    s[_STEP_US] = step_us
    return step_us


@njit(cache=True, nogil=True, inline="always")
def _cell_period(s, task_tau, extra, cell_tab):  # pragma: no cover - compiled
    """SimulatedRobot.send with ideal faults: the spool motor, the clock, the rope load and
    the rigid period; the rope tracker's events (0: none; else also kept in ``s``)."""
    tau_m, sat = motor_step_kernel(s[_TAU_M], s[_CMD], s[_LIM], s[_PHI])
    s[_SEQ] += 1.0
    t = s[_SEQ] * s[_DT]
    s[_T] = t
    tension = tension_from_motor_torque_kernel(tau_m, s[_R_A])
    ne = rigid_period(
        task_tau, extra, s[_H], int(s[_SUB]), t, tension, -tau_m, s[_LAG], s[_GAIN], cell_tab
    )
    s[_TAU_M], s[_TENSION], s[_SAT] = tau_m, tension, 1.0 if sat else 0.0
    s[_NE] = float(ne)
    return ne


@njit(cache=True, nogil=True)
def lockstep_stretch(
    n, s, ctab, ptab, m, cell_tab, q, dq, tau_ext, sq_norm, tau, task_tau, extra, buf, idx, rows,
    cols, src, fixed, truth,
):  # pragma: no cover - compiled  # fmt: skip
    """Up to ``n`` quiet periods of the path-following phase (the module's docstring):
    ``(exit, periods completed)``.

    ``s``: :data:`STRETCH_STATE`; ``ctab``, ``ptab``, ``m``: the cycle's arguments
    (``PathFollowingCycle``); ``cell_tab``: the cell's (``CELL_ARRAYS``); ``q``, ``dq``,
    ``tau_ext``: the measured state (the cell's buffers); ``sq_norm``: the plant's Σ q² + q̇²;
    ``tau``: the path follower's command (clipped), ``task_tau``: the task's copy (logged and
    sent); ``extra``: zeros (no friction); ``buf``, ``idx``: the path follower's buffer and the
    positions of ϑ*, feasible, distance in it; ``rows``: the log's free rows; ``cols``, ``src``,
    ``fixed``, ``truth``: :func:`fill_pf_row`'s.
    """
    x = table_c2(ctab, _X)
    spool_on = s[_SPOOL_ON] != 0.0
    traverse = s[_TRAVERSE] != 0.0
    checked = s[_TCHECKED] != 0.0
    for j in range(n):
        t = s[_T]
        # Before the period (WindingTask.step's decisions that are Python's)
        if _leaves_stretch(s, t, sq_norm, spool_on, checked) or (t >= s[_T_TRAV]) != traverse:
            return EXIT_BEFORE, j
        if t - s[_T_REACHED] >= s[_SETTLE]:
            return EXIT_BEFORE, j  # this period ends the task: settled after the path end
        t0 = clock_ns()
        s[_T_STEP] = t
        r = pf_cycle_kernel(ctab, ptab, m, q, dq, tau_ext, s[_THETA], s[_TARGET], 1)
        e1d = x[0, 0]
        if r == 0 and _other_checks(s, True, buf[idx[1]] != 0.0, buf[idx[2]], spool_on, checked):
            r = -2
        if r == 0 and traverse and math.isnan(s[_T_REACHED]) and e1d >= s[_LENGTH] - 1e-6:
            r = -2  # the path end is reached: the task records when
        if r != 0:
            _hand_back(s, t0, r)
            return EXIT_PENDING, j
        s[_THETA] = buf[idx[0]]
        s[_E1D], s[_E2D], s[_E1DD] = e1d, x[1, 0], x[2, 0]
        step_us = _command(s, tau, task_tau, t0)
        # The log row (WindingRun.log_row: the task's signals and the cell's truth)
        fill_pf_row(
            rows[j], buf, cols, src, task_tau, tau_ext, fixed, truth, t, s[_PHASE], e1d,
            s[_E2D], s[_E1DD], s[_TAU_M], s[_CMD], step_us,
        )  # fmt: skip
        if _cell_period(s, task_tau, extra, cell_tab):
            return EXIT_ROPE, j + 1
    return EXIT_LIMIT, n


@njit(cache=True, nogil=True)
def approach_stretch(
    n, s, filt_A, filt_b, filt_du, filt_r, filt_x, filt_u, ct_dyn, k0, k1, added, Jw, R_j, p_j,
    v_j, a_j, ct_v, ct_tau, joint_limits, cell_tab, q, dq, tau_ext, sq_norm, task_tau, extra,
    rows, fixed, nan_cols, b_col, truth, T,
):  # pragma: no cover - compiled  # fmt: skip
    """Up to ``n`` quiet periods of the approach (computed torque to the path start, Eq. 4.30):
    ``(exit, periods completed)``, the exits of :func:`lockstep_stretch`.

    Per period, as ``WindingTask.step`` does before the path follower: the joint setpoint
    filter towards the start (``filt_*``: ``SetpointFilter.kernel_args``, its target in
    ``filt_u``), ``computed_torque_kernel`` (``ct_*``: ``ComputedTorqueController.kernel_args``),
    the torque clip and joint checks (``joint_limits``), the supervisor's other checks; the
    row (:func:`fill_approach_row`: ``fixed``, ``nan_cols``, ``b_col``, the cell's ``truth``
    and pose ``T``); the cell's period. Stops before the path follower's switch-on and its
    prewarm cycles.
    """
    spool_on = s[_SPOOL_ON] != 0.0
    checked = s[_TCHECKED] != 0.0
    dt = s[_DT]
    for j in range(n):
        t = s[_T]
        if _leaves_stretch(s, t, sq_norm, spool_on, checked):
            return EXIT_BEFORE, j
        if int(round((s[_T_ON] - t) / dt)) <= PREWARM_CYCLES:
            return EXIT_BEFORE, j  # the prewarm cycles and the switch-on are Python's
        t0 = clock_ns()
        s[_T_STEP] = t
        step_kernel(filt_A, filt_b, filt_du, filt_r, filt_x, filt_u)
        computed_torque_kernel(
            q, dq, filt_x[0], filt_x[1], filt_x[2], tau_ext, ct_dyn, k0, k1, added, Jw, R_j,
            p_j, v_j, a_j, ct_v, ct_tau,
        )  # fmt: skip
        clipped, state = clip_and_joint_state(q, dq, ct_tau, joint_limits)
        r = (1 if clipped else 0) + 2 * state
        if r == 0 and _other_checks(s, False, True, 0.0, spool_on, checked):
            r = -2
        if r != 0:
            _hand_back(s, t0, r)
            return EXIT_PENDING, j
        step_us = _command(s, ct_tau, task_tau, t0)
        fill_approach_row(
            rows[j], fixed, nan_cols, b_col, task_tau, tau_ext, truth, T, t, s[_PHASE],
            s[_TAU_M], s[_CMD], step_us,
        )  # fmt: skip
        if _cell_period(s, task_tau, extra, cell_tab):
            return EXIT_ROPE, j + 1
    return EXIT_LIMIT, n


class LockstepStretch:
    """The compiled stretches of one lockstep run (:func:`approach_stretch` before the path
    follower, :func:`lockstep_stretch` after), or None from :meth:`for_run` where a period
    needs Python.

    Args:
        task: the run's :class:`~ropewind.sim.task.WindingTask`.
        cell: its :class:`~ropewind.sim.cell.SimulatedRobot`.
        run: its :class:`~ropewind.sim.lifecycle.WindingRun` (the log's writer and layout).
    """

    def __init__(self, task, cell, run) -> None:
        self.task, self.cell, self.run = task, cell, run
        self._s = STRETCH_STATE.zeros()
        sv = STRETCH_STATE.views(self._s)
        ce = cell.lockstep_args()
        for name, value in {**task.lockstep_constants(), **ce["constants"]}.items():
            getattr(sv, name)[0] = value
        self._cell = ce
        self._pending_approach = False
        self.r = 0
        self.t0 = 0.0

    @classmethod
    def for_run(cls, task, cell, run) -> LockstepStretch | None:
        """The stretches of this run, or None if its periods cannot run compiled."""
        if not clock.AVAILABLE or task.lockstep_constants() is None:
            return None
        if cell.lockstep_args() is None:
            return None
        return cls(task, cell, run)

    def ready(self) -> bool:
        """The task is in a phase a stretch runs (the approach or the path following) and
        not stopping."""
        return self.task.in_quiet_phase()

    def warm_up(self) -> None:
        """Load (on a fresh install: compile) the stretches' kernels before the clock starts:
        calls that run no period."""
        self._call(self.cell.state, 0, approach=True)
        self._call(self.cell.state, 0, approach=False)

    def _call(self, state, n: int, approach: bool) -> tuple[int, int]:
        s, ce, task, cell = self._s, self._cell, self.task, self.cell
        ta = task.lockstep_state(state.t, self.run.offsets, approach)
        s[_T], s[_SEQ], s[_TAU_M], s[_TENSION] = state.t, state.seq, state.tau_m, state.tension
        s[_SAT] = 1.0 if state.motor_saturated else 0.0
        s[_PHASE], s[_SPOOL_ON], s[_TCHECKED] = ta["phase"], ta["spool_on"], ta["checked"]
        s[_CMD] = ta["motor_cmd"]
        rows = self.run.writer.free_rows
        state_args = (ce["table"], state.q, state.dq, state.tau_ext, ce["sq_norm"])
        if approach:
            return approach_stretch(
                n, s, *ta["filter"], *ta["ct"], ta["joint_limits"], *state_args, task.tau,
                ce["extra"], rows, *ta["row"], cell.truth, cell.T,
            )  # fmt: skip
        s[_THETA], s[_TARGET], s[_TRAVERSE] = ta["theta_star"], ta["target"], ta["traverse"]
        s[_T_REACHED] = ta["t_reached"]
        return lockstep_stretch(
            n, s, *ta["cycle"], *state_args, ta["tau"], task.tau, ce["extra"], ta["buf"],
            ta["idx"], rows, *ta["row"], cell.truth,
        )  # fmt: skip

    def run_periods(self, state, n: int) -> tuple[int, int]:
        """Up to ``n`` periods from ``state`` (the cell's measured state): (exit, periods
        completed). With :data:`EXIT_PENDING` the next period's cycle ran: finish it with
        :meth:`resume`."""
        task, cell, s = self.task, self.cell, self._s
        writer = self.run.writer
        approach = not task.pf_started
        how, done = self._call(state, min(n, writer.free_rows.shape[0]), approach)
        writer.commit_rows(done)
        state.t, state.seq = float(s[_T]), int(s[_SEQ])
        state.tau_m, state.tension = float(s[_TAU_M]), float(s[_TENSION])
        state.motor_saturated = s[_SAT] != 0.0
        cell.after_lockstep(state)
        if done or how == EXIT_PENDING:
            task.after_lockstep(
                done, approach, float(s[_T_STEP]), float(s[_STEP_US]), float(s[_E1D]),
                float(s[_E2D]), float(s[_E1DD]),
            )  # fmt: skip
        if how == EXIT_PENDING:
            self.r, self.t0 = int(s[_R]), float(s[_T0]) * 1e-9
            self._pending_approach = approach
        elif how == EXIT_ROPE:
            cell.rope.record(int(s[_NE]))
        return how, done

    def resume(self, state):
        """Finish the period whose cycle a stretch ran and handed back
        (:data:`EXIT_PENDING`): the task's τ, as ``task.step`` returns it."""
        if self._pending_approach:
            return self.task.resume_approach(state, self.r, self.t0)
        return self.task.resume_cycle(state, self.r, self.t0)
