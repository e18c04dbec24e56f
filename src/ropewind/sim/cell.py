"""The simulated winding cell: arm (plant), spool motor, rope and faults behind the robot interface.

:class:`SimulatedRobot` implements :class:`ropewind.robot.interface.RobotInterface` in process:
:meth:`~SimulatedRobot.send` advances the cell by one control period (zero-order hold) and
measures the new state. ``ropewind simulate`` steps it in lockstep with the controller,
``ropewind sim-server`` serves it over UDP, ``ropewind execute --robot sim`` runs it at the wall
clock. What only a simulation knows (the true state and external torque, the rope force, the
wrap angles) is kept in its attributes for the log.

Each period: the rope (taut-rope tracker: where the rope leaves its last contact) and the spool
motor give the force on the TCP (Eq. 4.1); the plant feels it through Jᵀ, the robot's estimate
of it lags (``robot.tau_ext_estimate_lag_s``); the faults corrupt what is measured.

A period of the rigid plant of a serial chain (every SRS model) is one compiled call: RK4 of the
forward dynamics, the TCP kinematics, the rope tracker and the rope torque
(:func:`rigid_period`); each call from Python costs about as much as the arithmetic it
starts, and the simulation makes 1000 periods per simulated second. The flexible-joint plant
steps in its own compiled call (``sim.plant.flexible_period``) and senses in another
(:func:`_sense_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ropewind.array_table import ArrayTable, table_c1
from ropewind.layout import Dim, Layout, field_view
from ropewind.robot.chain import rk4_aba, serial_chain, tcp_kinematics, tcp_placement
from ropewind.robot.interface import RobotState
from ropewind.sim.faults import FaultInjector, plant_robot
from ropewind.sim.plant import RK4_ABA, FlexiblePlant, RigidPlant
from ropewind.winding.rope import RopeTracker, rope_step_kernel, tracker_views
from ropewind.winding.tension import SpoolMotor, tension_from_motor_torque

__all__ = ["SimulatedRobot", "warm_up_cell", "rigid_period", "CELL_ARRAYS", "CELL_CONSTANTS",
           "CELL_SCRATCH", "CELL_MEASURED", "CELL_TRUTH"]  # fmt: skip

_n = Dim("n")  # joints
_k = Dim("k")  # rods

# The compiled period's arrays live in four buffers (a compiled call costs ~130 ns per array
# argument; 40 of them would cost 5 µs per period), declared here once.

#: The plant chain's constants (``robot.chain.serial_chain``: joint rotations E, offsets p,
#: spatial inertias, armature, base acceleration a0) and the TCP placement
#: (``robot.chain.tcp_placement``).
CELL_CONSTANTS = Layout(
    "cell constants", dims=(_n,), E=(_n, 3, 3), p=(_n, 3), inertia=(_n, 6, 6),
    armature=(_n,), a0=(6,), tcp=(4, 4),
)  # fmt: skip

#: Scratch and per-period values: the RK4 of the rigid plant (:data:`RK4_ABA`), the
#: kinematics' scratch, the TCP position [m] and spool axis for the rope tracker,
#: Σ q² + q̇² (finite or not: diverged), τ̂_ext before the faults [N m], the TCP pose and
#: Jacobian (6, n).
CELL_SCRATCH = Layout(
    "cell scratch", dims=(_n,), rk4=(RK4_ABA.size_expr,), kinematics=(_n + 1, 4, 3),
    p_tcp=(3,), spool_axis=(3,), state_sq_norm=(1,), tau_hat=(_n,), T=(4, 4), J=(6, _n),
)  # fmt: skip

#: The measured state before the faults: q [rad], q̇ [rad/s], τ̂_ext [N m].
CELL_MEASURED = Layout("cell measured state", dims=(_n,), q=(_n,), dq=(_n,), tau_ext=(_n,))

#: The truth of each period, in the order of the log's last columns: q, q̇, τ_ext [N m],
#: the TCP position [m], the rope force on the TCP [N] (base frame), the wrap angle per rod
#: [deg].
CELL_TRUTH = Layout(
    "cell truth", dims=(_n, _k), q=(_n,), dq=(_n,), tau_ext=(_n,), p=(3,), rope_force=(3,),
    wrap_deg=(_k,),
)  # fmt: skip
#: The arrays of the compiled period, from their owners (one argument: a compiled call costs
#: ~130 ns per array argument): the plant's q, q̇, the four buffers above, the rope tracker's
#: leave point and arena.
CELL_ARRAYS = ArrayTable(
    "cell arrays", q="C1", dq="C1", const="C1", scr="C1", meas="C1", truth="C1", leave="C1",
    rope_arena="C1",
)  # fmt: skip
_A = CELL_ARRAYS.index
_C = CELL_CONSTANTS.spec
_S = CELL_SCRATCH.spec
_M = CELL_MEASURED.spec
_T = CELL_TRUTH.spec
_RK = RK4_ABA.spec


class SimulatedRobot:
    """The simulated cell of a :class:`ropewind.sim.setup.WindingSetup`.

    Args:
        setup: the winding setup (robot, scenario with rope, rods, faults).

    Attributes:
        dt: control period [s].
        state: the measured :class:`RobotState` (noise and estimate faults applied).
        truth: the true values below in one array, in this order (they are views of it).
        q, dq: true joint angles [rad] and velocities [rad/s], shape (7,).
        tau_ext_true: true external joint torque of the rope on the arm [N m], shape (7,).
        rope_force: rope force on the TCP [N], shape (3,), base frame.
        p, R: true TCP position [m] (3,) and orientation (3, 3).
        wrap_deg: wrap angle per rod [deg] of the taut-rope tracker.
    """

    def __init__(self, setup) -> None:
        sc = setup.scenario
        self.setup = setup
        self.dt = dt = sc.sim.dt_s
        robot = setup.robot
        n = robot.dof
        fl = sc.faults
        # The plant: the controller's model, or a mismatched one ([faults] mass_scale, payload).
        plant_model = plant_robot(robot, fl)
        if sc.robot.plant == "flexible":
            self.plant = FlexiblePlant(plant_model, dt)
        else:
            self.plant = RigidPlant(plant_model, dt)
        self.faults = FaultInjector(fl, n)
        self.motor = SpoolMotor(torque_limit_Nm=fl.spool_torque_limit_Nm, dt=dt)
        self._r_a = sc.rope.spool_radius_m
        self.rope = RopeTracker(sc.rope.anchor, sc.rods, spool_radius_m=self._r_a)
        # The compiled kinematics of the plant's chain (same kinematics as the controller's
        # model; only masses may differ), else Pinocchio's (in _sense). A rigid plant of such
        # a chain integrates with the same compiled chain (RigidPlant), here in one call.
        pm = plant_model.pin_model
        chain = serial_chain(pm)
        tcp = tcp_placement(pm, plant_model.tcp_frame_id) if chain is not None else None
        self._kin = tcp is not None
        self._fused = self._kin and isinstance(self.plant, RigidPlant)
        self._ws = None if self._kin else robot.workspace()
        # The arrays of the compiled period in four buffers (declared above).
        self._const = CELL_CONSTANTS.zeros(n=n)
        self._scr = CELL_SCRATCH.zeros(n=n)
        self._meas = CELL_MEASURED.zeros(n=n)
        const = CELL_CONSTANTS.views(self._const, n=n)
        scr = CELL_SCRATCH.views(self._scr, n=n)
        meas = CELL_MEASURED.views(self._meas, n=n)
        if self._kin:
            for name, src in zip(("E", "p", "inertia", "armature", "a0"), chain, strict=True):
                getattr(const, name)[...] = src
            const.tcp[...] = tcp
        self.T, self.J, self._tau_hat = scr.T, scr.J, scr.tau_hat
        self.T[...] = np.eye(4)
        self._state_sq_norm = scr.state_sq_norm  # Σ q² + q̇², finite or not (diverged)
        lag_s = sc.robot.tau_ext_estimate_lag_s
        self._lag = math.exp(-dt / lag_s) if lag_s > 0.0 else 0.0
        self._est_gain = sc.robot.tau_ext_estimate_gain
        # The truth of each period in one block (the order of the log's last columns),
        # filled by the sense kernel.
        k = len(sc.rods)
        self.truth = CELL_TRUTH.zeros(n=n, k=k)
        truth = CELL_TRUTH.views(self.truth, n=n, k=k)
        self._truth_q = truth.q
        self._truth_dq = truth.dq
        self.tau_ext_true = truth.tau_ext
        self._truth_p = truth.p
        self.rope_force = truth.rope_force
        self._truth_wrap = truth.wrap_deg
        self._tau_plant = np.zeros(n)
        self.state = RobotState(q=meas.q, dq=meas.dq, tau_ext=meas.tau_ext)
        self._fresh = False
        # The arguments of the compiled calls after (t, tension, moment), gathered once: the
        # arrays as one table of addresses (CELL_ARRAYS); the rope tracker's state is its one
        # arena (winding.rope.tracker_views unpacks it).
        self._arrays = CELL_ARRAYS.bind(
            q=self.plant.q, dq=self.plant.dq, const=self._const, scr=self._scr, meas=self._meas,
            truth=self.truth, leave=self.rope.leave_point, rope_arena=self.rope.arena,
        )  # fmt: skip
        self._sense_args = (self._lag, self._est_gain, self._arrays.addresses)
        pl = self.plant
        self._h = pl.dt / pl.substeps if self._fused else 0.0
        self._substeps = pl.substeps if self._fused else 0

    # ------------------------------------------------------------------ truth for the log
    @property
    def q(self) -> np.ndarray:
        return self._truth_q

    @property
    def dq(self) -> np.ndarray:
        return self._truth_dq

    @property
    def p(self) -> np.ndarray:
        return self._truth_p

    @property
    def R(self) -> np.ndarray:
        return self.T[:3, :3]

    @property
    def wrap_deg(self) -> np.ndarray:
        return self._truth_wrap

    @property
    def diverged(self) -> bool:
        """The simulated arm's state is no longer finite (nothing can be simulated)."""
        return not math.isfinite(self._state_sq_norm[0])  # set by the sense kernel

    # ------------------------------------------------------------------ RobotInterface
    def reset(self, q: np.ndarray | None = None) -> RobotState:
        """Put the arm at rest at q [rad] (default: the setup's initial configuration), the
        spool motor off, the rope straight from the anchor; measure."""
        self.plant.reset(self.setup.q_init if q is None else q)
        self.motor.reset()
        self.rope.reset()
        self._tau_hat[:] = 0.0
        self.state.seq = 0
        self.state.t = 0.0
        self._sense()
        return self.state

    def start(self) -> RobotState:
        return self.reset()

    def receive(self, timeout_s: float = 0.0) -> bool:
        """True once after each :meth:`send` (the new state is there at once)."""
        fresh, self._fresh = self._fresh, False
        return fresh

    def send(self, tau: np.ndarray, tau_m_cmd: float) -> None:
        """Advance the cell by one period with τ [N m] (7,) and the spool motor command [N m]
        held constant, then measure the new state."""
        f = self.faults
        st = self.state
        ideal = f.ideal
        if ideal:
            extra = f.friction  # zeros
        else:
            tau = f.delayed(tau)
            extra = f.joint_friction(self.plant.dq)  # zeros without friction
        tau_m = self.motor.step(tau_m_cmd)
        st.seq += 1
        st.t = t = st.seq * self.dt
        if not self._fused:
            np.add(self.tau_ext_true, extra, out=self._tau_plant)
            self.plant.step(tau, self._tau_plant)
            self._sense()
            return
        tension, moment = self._rope_load(ideal or f.rope_intact(t), tau_m)
        ne = rigid_period(
            tau, extra, self._h, self._substeps, t, tension, moment, *self._sense_args
        )  # fmt: skip
        if ne:
            self.rope.record(ne)
        self._measure(tension, tau_m)

    def close(self) -> None:
        pass

    # ------------------------------------------------------------ the compiled stretches
    def lockstep_args(self) -> dict | None:
        """What ``sim.lockstep`` needs of the cell, or None when a period needs Python (a
        flexible plant, kinematics from Pinocchio, faults other than the plant's model)."""
        if not (self._fused and self.faults.ideal):
            return None
        lag, gain, table = self._sense_args
        limit, phi = self.motor.kernel_constants
        return {
            "constants": {
                "motor_limit": limit, "motor_phi": phi, "spool_radius": self._r_a,
                "h": self._h, "substeps": float(self._substeps), "lag": lag, "gain": gain,
            },
            "table": table, "sq_norm": self._state_sq_norm, "extra": self.faults.friction,
        }  # fmt: skip

    def after_lockstep(self, state: RobotState) -> None:
        """Take over after a compiled stretch left ``state`` (its time, motor torque, tension
        and saturation) where :meth:`send` would have: the spool motor follows it."""
        self.motor.torque = state.tau_m
        self.motor.saturated = state.motor_saturated
        self._fresh = True

    def _sense(self) -> None:
        """Rope force, external torque and its estimate, the measured state at this instant."""
        st = self.state
        tau_m = self.motor.torque
        tension, moment = self._rope_load(self.faults.rope_intact(st.t), tau_m)
        if not self._kin:
            ws = self._ws
            ws.update_kinematics(self.plant.q)
            self.T[:] = ws.T
            self.J[:] = ws.J
            leave = self.rope.step(st.t, ws.p, ws.R[:, 2])
            _rope_torque(
                ws.T, ws.J, leave, tension, moment, self._lag, self._est_gain,
                self.rope_force, self.tau_ext_true, self._tau_hat,
            )  # fmt: skip
            st.q[:] = self.plant.q
            st.dq[:] = self.plant.dq
            st.tau_ext[:] = self._tau_hat
            self._state_sq_norm[0] = float(st.q @ st.q + st.dq @ st.dq)
            self._truth_q[:] = st.q
            self._truth_dq[:] = st.dq
            self._truth_p[:] = ws.p
            self._truth_wrap[:] = self.rope.wrap_deg
        else:
            ne = _sense_kernel(st.t, tension, moment, *self._sense_args)
            if ne:
                self.rope.record(ne)
        self._measure(tension, tau_m)

    def _rope_load(self, intact: bool, tau_m: float) -> tuple[float, float]:
        """The rope tension [N] (Eq. 4.1) and the motor's reaction moment about the spool axis
        on the housing [N m] for the motor torque τ_m [N m]; both 0 once the rope broke."""
        return (tension_from_motor_torque(tau_m, self._r_a), -tau_m) if intact else (0.0, 0.0)

    def _measure(self, tension: float, tau_m: float) -> None:
        """The faults of the measurement (on the true values already in the state)."""
        st = self.state
        f = self.faults
        if not f.ideal:
            f.corrupt_estimate(st.tau_ext)
        if f.noisy:
            q_m, dq_m = f.measure(self.plant.q, self.plant.dq)
            st.q[:] = q_m
            st.dq[:] = dq_m
        st.tau_m = tau_m
        st.tension = tension
        st.motor_saturated = self.motor.saturated
        self._fresh = True


def warm_up_cell(setup, steps: int = 5) -> None:
    """Step a throwaway cell (and the hold law of a stop), so that the first real periods of a
    real-time run do not pay for loading compiled code (tens of ms)."""
    from ropewind.control.supervisor import SafeStop

    cell = SimulatedRobot(setup)
    cell.reset()
    sa = setup.scenario.safety
    hold = SafeStop(setup.robot, sa.stop_ramp_s, sa.stop_damping_1_s, cell.dt)
    hold.start(setup.robot.gravity(cell.q), cell.state.q)
    for _ in range(steps):
        cell.send(hold.step(cell.state.q, cell.state.dq, cell.state.tau_ext), 0.1)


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


@njit(cache=True, nogil=True)
def _sense_kernel(t, tension, moment, lag, gain, tab):  # pragma: no cover - compiled
    """TCP kinematics, the rope tracker, the rope torque and its estimate, the measured state
    (before the faults) and the truth block (rope force and τ_ext are views of it); returns
    the rope tracker's number of events.

    ``tab``: the addresses of :data:`CELL_ARRAYS`: the plant's q, q̇, the cell's buffers
    (:data:`CELL_CONSTANTS`, :data:`CELL_SCRATCH`, :data:`CELL_MEASURED`,
    :data:`CELL_TRUTH`), the rope's leave point (a view of the tracker's state) and
    ``RopeTracker.arena``.
    """
    q, dq = table_c1(tab, _A.q), table_c1(tab, _A.dq)
    const, scr, meas = table_c1(tab, _A.const), table_c1(tab, _A.scr), table_c1(tab, _A.meas)
    truth = table_c1(tab, _A.truth)
    leave, rope_arena = table_c1(tab, _A.leave), table_c1(tab, _A.rope_arena)
    n = q.shape[0]
    nk = (n,)
    E = field_view(const, _C.E, nk)
    p = field_view(const, _C.p, nk)
    tcp = field_view(const, _C.tcp, nk)
    kscr = field_view(scr, _S.kinematics, nk)
    p_tcp = field_view(scr, _S.p_tcp, nk)
    spool_axis = field_view(scr, _S.spool_axis, nk)
    tau_hat = field_view(scr, _S.tau_hat, nk)
    T = field_view(scr, _S.T, nk)
    J = field_view(scr, _S.J, nk)
    q_meas = field_view(meas, _M.q, nk)
    dq_meas = field_view(meas, _M.dq, nk)
    tau_ext_meas = field_view(meas, _M.tau_ext, nk)
    # the tracker's rods, wraps, wrap indices, scalars, parameters, events, wrap angles
    rods, wraps, wrap_ids, scalars, params, events, wrap_deg = tracker_views(rope_arena)
    nt = (n, wrap_deg.shape[0])
    force = field_view(truth, _T.rope_force, nt)
    tau_ext = field_view(truth, _T.tau_ext, nt)
    tcp_kinematics(q, E, p, tcp, T, J, kscr)
    for r in range(3):
        p_tcp[r] = T[r, 3]
        spool_axis[r] = T[r, 2]
    ne = rope_step_kernel(
        t, p_tcp, spool_axis, rods, wraps, wrap_ids, scalars, params, events, wrap_deg
    )
    _rope_torque(T, J, leave, tension, moment, lag, gain, force, tau_ext, tau_hat)
    truth_q = field_view(truth, _T.q, nt)
    truth_dq = field_view(truth, _T.dq, nt)
    truth_p = field_view(truth, _T.p, nt)
    truth_wrap = field_view(truth, _T.wrap_deg, nt)
    s = 0.0
    for j in range(n):
        q_meas[j] = q[j]
        dq_meas[j] = dq[j]
        tau_ext_meas[j] = tau_hat[j]
        truth_q[j] = q[j]
        truth_dq[j] = dq[j]
        s += q[j] * q[j] + dq[j] * dq[j]
    field_view(scr, _S.state_sq_norm, nk)[0] = s  # not finite once the plant diverged
    for r in range(3):
        truth_p[r] = T[r, 3]
    for i in range(wrap_deg.shape[0]):
        truth_wrap[i] = wrap_deg[i]
    return ne


@njit(cache=True, nogil=True)
def rigid_period(
    tau, extra, h, substeps, t, tension, moment, lag, gain, tab
):  # pragma: no cover - compiled
    """One period of the rigid plant: RK4 with τ + τ_ext + friction held (zero-order hold),
    then :func:`_sense_kernel` at the new state (``tab``: its table)."""
    q, dq = table_c1(tab, _A.q), table_c1(tab, _A.dq)
    const, scr = table_c1(tab, _A.const), table_c1(tab, _A.scr)
    truth, rope_arena = table_c1(tab, _A.truth), table_c1(tab, _A.rope_arena)
    n = q.shape[0]
    nk = (n,)
    rk4 = field_view(scr, _S.rk4, nk)
    u = field_view(rk4, _RK.u, nk)
    wrap_deg = tracker_views(rope_arena)[6]  # one angle per rod: the truth's dimension k
    tau_ext = field_view(truth, _T.tau_ext, (n, wrap_deg.shape[0]))
    for j in range(n):
        u[j] = tau[j] + tau_ext[j] + extra[j]
    rk4_aba(
        q, dq, u, h, substeps, field_view(const, _C.E, nk), field_view(const, _C.p, nk),
        field_view(const, _C.inertia, nk), field_view(const, _C.armature, nk),
        field_view(const, _C.a0, nk), field_view(rk4, _RK.ddq, nk),
        field_view(rk4, _RK.work, nk), field_view(rk4, _RK.aba, nk),
        field_view(rk4, _RK.stages, nk),
    )  # fmt: skip
    return _sense_kernel(t, tension, moment, lag, gain, tab)
