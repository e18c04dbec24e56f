"""One control cycle of the path-following phase in one compiled call.

Each 1 ms cycle of the winding (``sim.task.WindingTask``) steps three things after the
measurement: the setpoint filter of η₁ᵈ (Eq. 4.21), the path follower (Eq. 3.25–3.63, with
the robot's dynamics: ``robot.dynamics_terms.dynamics_terms`` inside the call, or Pinocchio's
``computeAllTerms`` before it) and the supervisor's torque clip and joint checks. Called from
Python one after the other they cost three dispatches and their glue; measured in the closed
loop, the filter and the supervisor took 2 µs each for a few dozen flops. :func:`pf_cycle_kernel`
makes the same calls of the same kernels in the same order, so the numbers are bit for bit
those of the separate calls (``tests/control/test_pf_cycle.py``); the decisions that need
Python (the stop reason and its text) stay in ``SafetySupervisor.judge``.
"""

from __future__ import annotations

from numba import njit

from ropewind.array_table import ArrayTable, table_c1, table_c1r, table_c2, table_c2r
from ropewind.control._pf_step import pf_step
from ropewind.control.path_following import PathFollowingController
from ropewind.control.setpoint_filter import SetpointFilter, step_kernel
from ropewind.control.supervisor import SafetySupervisor, StopReason, clip_and_joint_state

__all__ = ["CYCLE_ARRAYS", "ON_AXIS", "PathFollowingCycle", "pf_cycle_kernel"]

#: The arrays of the cycle besides the path follower's (``PF_ARRAYS``): the η₁ᵈ filter's
#: (``SetpointFilter.kernel_args``), the supervisor's joint limits and the path follower's τ.
CYCLE_ARRAYS = ArrayTable(
    "path-following cycle arrays", A_d="C2r", b_d="C1r", du_max="C1", r="C1", x="C2", u="C1",
    joint_limits="C2", tau="C1",
)  # fmt: skip
_A = CYCLE_ARRAYS.index

#: pf_cycle_kernel's return value when σ(ϑ*) lies on the base z axis (no spool axis, Eq. 4.13)
ON_AXIS = -1


class PathFollowingCycle:
    """The path-following cycle: η₁ᵈ filter, path follower, torque clip and joint checks.

    Args:
        eta_filter: the one-channel setpoint filter of η₁ᵈ.
        pf: the path follower.
        supervisor: the safety supervisor (its joint limits; its decision in ``judge``).

    After :meth:`step`, ``eta1_d``, ``eta2_d``, ``eta1_dd`` hold the filter's output and the
    path follower's attributes its step's signals; ``pf.tau`` is the clipped command.
    """

    def __init__(
        self, eta_filter: SetpointFilter, pf: PathFollowingController, supervisor: SafetySupervisor
    ) -> None:
        self.eta_filter = eta_filter
        self.pf = pf
        self.supervisor = supervisor
        self.eta1_d = self.eta2_d = self.eta1_dd = 0.0
        A_d, b_d, du_max, r, x, u = eta_filter.kernel_args
        self._y = x.reshape(-1)  # y, ẏ, ÿ of the one channel (a view)
        pa = pf.step_kernel_args
        self._pin_dynamics = pf.ws.dynamics != "compiled"
        # pf_cycle_kernel's arguments before the measured state, also for a compiled caller
        # (sim.lockstep); None: no compiled cycle, the path follower's projection runs in Python
        self.kernel_args: tuple | None = None
        if pa is not None:
            self._arrays = CYCLE_ARRAYS.bind(
                A_d=A_d, b_d=b_d, du_max=du_max, r=r, x=x, u=u,
                joint_limits=supervisor.joint_limits, tau=pf.tau,
            )  # fmt: skip
            self.kernel_args = (self._arrays.addresses, *pa)

    def step(
        self,
        q,
        dq,
        tau_ext,
        target: float,
        steps: int,
        tension_ratio: float | None,
        motor_saturated: bool,
    ) -> StopReason:
        """Filter ``steps`` periods towards η₁ = ``target`` [m], then the path follower's
        step and the supervisor's check of its (clipped) command (``SafetySupervisor.check``
        with ``path_active`` and ``clip``): the stop reason, 0 to go on.

        Args:
            q, dq, tau_ext: the measured state [rad, rad/s, N m], float64 (7,), not validated.
            target: the filter's target η₁ [m].
            steps: periods to filter (1, more when the robot stepped on without a command).
            tension_ratio, motor_saturated: as in ``SafetySupervisor.check``.
        """
        pf = self.pf
        args = self.kernel_args
        if args is None:  # the same steps from Python, and the supervisor's own check
            f = self.eta_filter
            for _ in range(steps):
                self.eta1_d, self.eta2_d, self.eta1_dd = f.step_scalar(target)
            pf.step(q, dq, tau_ext, self.eta1_d, self.eta2_d, self.eta1_dd)
            return self.supervisor.check(
                q, dq, pf.tau, True, pf.distance, pf.feasible, tension_ratio, motor_saturated,
                clip=True,
            )  # fmt: skip
        if self._pin_dynamics:  # else pf_step computes them (robot.dynamics_terms.dynamics_terms)
            pf.ws.update_dynamics(q, dq)
        r = pf_cycle_kernel(*args, q, dq, tau_ext, pf.theta_star, target, steps)
        return self.complete(r, q, dq, tension_ratio, motor_saturated)

    def complete(
        self, r: int, q, dq, tension_ratio: float | None, motor_saturated: bool
    ) -> StopReason:
        """The cycle after :func:`pf_cycle_kernel` returned ``r`` (here, or in a compiled
        caller's loop: ``sim.lockstep``): the path follower's attributes, the filter's output
        and the supervisor's decision, as :meth:`step` returns it."""
        pf = self.pf
        pf.finish_step(r != ON_AXIS)
        self.eta1_d, self.eta2_d, self.eta1_dd = self._y.tolist()
        clipped, state = bool(r & 1), r >> 1
        return self.supervisor.judge(
            clipped, state, q, dq, True, pf.distance, pf.feasible, tension_ratio,
            motor_saturated,
        )  # fmt: skip


@njit(cache=True, nogil=True)
def pf_cycle_kernel(
    ctab, ptab, m, q, dq, tau_ext, theta_star_prev, target, steps
):  # pragma: no cover - compiled
    """``steps`` filter steps towards ``target``, ``pf_step`` with the filter's y, ẏ, ÿ, then
    the clip and the joint checks of τ: ``clipped + 2·state`` (state: the joint code of
    ``clip_and_joint_state``), or :data:`ON_AXIS` (nothing after the path follower's failed
    step). ``ctab``: :data:`CYCLE_ARRAYS` bound; ``ptab``, ``m``: ``pf_step``'s."""
    A_d = table_c2r(ctab, _A.A_d)  # read-only, as the filter's own
    b_d = table_c1r(ctab, _A.b_d)
    du_max = table_c1(ctab, _A.du_max)
    r = table_c1(ctab, _A.r)
    x = table_c2(ctab, _A.x)
    u = table_c1(ctab, _A.u)
    u[0] = target
    for _ in range(steps):
        step_kernel(A_d, b_d, du_max, r, x, u)
    if not pf_step(ptab, m, q, dq, tau_ext, theta_star_prev, x[0, 0], x[1, 0], x[2, 0]):
        return ON_AXIS
    clipped, state = clip_and_joint_state(
        q, dq, table_c1(ctab, _A.tau), table_c2(ctab, _A.joint_limits)
    )
    return (1 if clipped else 0) + 2 * state
