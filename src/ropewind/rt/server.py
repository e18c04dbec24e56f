"""``ropewind sim-server``: the simulated cell as a robot in its own process, over UDP.

The server behaves like a torque-controlled arm on a real-time link (``docs/protocol.md``):

* It serves **one client** at a time. A HELLO from elsewhere while a client is active is
  refused; packets from any other address are dropped (counted).
* **Stepping.** When the COMMAND answering the newest STATE arrives, the server advances the
  simulated cell by one period with it and sends the next STATE at once, so a client on time
  sees exactly the in-process lockstep simulation. When no fresh command has arrived
  ``grace`` × dt after a period was due, the server steps by itself with the last command
  (zero-order hold, counted as missed): the robot's time does not wait for a late client.
* **Watchdog.** When no valid command has arrived for ``watchdog_s``, the server ramps to
  damped gravity compensation with a soft position hold and compensation of the estimated
  external torque (:class:`~ropewind.control.supervisor.SafeStop`, the same law as the client's
  safe stop), keeps the spool motor's last torque so the rope stays taut, and keeps simulating
  at 1 kHz; only a new HELLO makes it follow commands again.
* It drops malformed (size, magic, version, CRC), stale (answering an old state), duplicate or
  out-of-order, and non-finite commands, and counts each kind (reported in every STATE).
* It binds to loopback unless the user names another address.

Without a client the arm holds where it is in the same damped gravity compensation.
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ropewind.control.supervisor import SafeStop
from ropewind.exceptions import InvalidInputError
from ropewind.rt import protocol as P
from ropewind.sim.cell import SimulatedRobot, warm_up_cell
from ropewind.sim.log import LogWriter

__all__ = ["SimServer", "ServerCounters", "IDLE", "ACTIVE", "WATCHDOG", "SERVER_SIGNALS"]

IDLE, ACTIVE, WATCHDOG = 0, 1, 2

#: Signals of the server log (one row per simulated period).
#: ``wall_s`` is the server's monotonic clock at the step [s] (from the start of ``serve``): the
#: watchdog counts wall time, and the log shows what it saw.
SERVER_SIGNALS = {"t": 1, "mode": 1, "fresh": 1, "cmd_seq": 1, "tau_m": 1, "q": 7, "dq": 7,
                  "tau": 7, "wall_s": 1}  # fmt: skip


@dataclass
class ServerCounters:
    """What the server counted (also reported in each STATE: rejected = the sum of the
    rejection counters, missed)."""

    cycles: int = 0  # simulated periods
    commands: int = 0  # commands applied
    missed: int = 0  # periods stepped with the last command because no fresh one came
    malformed: int = 0  # wrong size, magic, version, kind or CRC
    stale: int = 0  # answering an older state
    out_of_order: int = 0  # seq not above the last accepted
    foreign: int = 0  # from an address that is not the active client
    non_finite: int = 0  # a command with a NaN or infinite value
    clients_accepted: int = 0
    clients_refused: int = 0
    watchdog_events: int = 0

    @property
    def rejected(self) -> int:
        return self.malformed + self.stale + self.out_of_order + self.foreign + self.non_finite


def _receive(sock, rx):
    """One datagram into rx without waiting: (size, sender), or (-1, None) if none is there."""
    try:
        return sock.recvfrom_into(rx)
    except BlockingIOError:
        return -1, None
    except OSError:  # e.g. ICMP feedback on some platforms: ignore
        return -1, None


class SimServer:
    """The simulated robot of a winding setup, served over UDP.

    Args:
        setup: the :class:`ropewind.sim.setup.WindingSetup` (plant, rope, rods, faults).
        host: address to bind (default loopback; binding elsewhere is the user's choice).
        port: UDP port (0: any free port, see :attr:`port`).
        watchdog_s: hold by itself after this long without a valid command [s].
        grace: step without a fresh command when it is this many periods late [-], in
            (0, 1000] (a real robot: below 1; more is a lenient robot, for tests and debugging).
        log_path: write a server log (``SERVER_SIGNALS``) here, or None.
        fingerprint: the scenario fingerprint clients must present (default: of the setup's
            scenario; a client sending zeros is not checked).
        busy_poll: while a client is active, poll the socket all the time (one core busy).
        spin_s: else block until this long [s] before the client's next command is expected
            (a period after its last), then poll until it comes.
    """

    def __init__(self, setup, host: str = "127.0.0.1", port: int = P.DEFAULT_PORT,
                 watchdog_s: float = 0.02, grace: float = 0.5, log_path=None,
                 fingerprint: bytes | None = None, busy_poll: bool = False,
                 spin_s: float = 200e-6) -> None:  # fmt: skip
        if not (0.0 < grace <= 1000.0):
            raise InvalidInputError(f"grace must lie in (0, 1000] periods, got {grace!r}")
        sc = setup.scenario
        self.dt = sc.sim.dt_s
        if not (watchdog_s >= 2 * self.dt):
            raise InvalidInputError(
                f"watchdog_s must be at least two periods ({2 * self.dt} s), got {watchdog_s!r}"
            )
        self.setup = setup
        self.busy_poll = bool(busy_poll)
        warm_up_cell(setup)
        self.cell = SimulatedRobot(setup)
        self.cell.reset()
        sa = sc.safety
        self.hold = SafeStop(setup.robot, sa.stop_ramp_s, sa.stop_damping_1_s, self.dt)
        self.hold.start(setup.robot.gravity(self.cell.q), self.cell.state.q)
        self.fingerprint = P.scenario_fingerprint(sc) if fingerprint is None else fingerprint
        self.dt_us = int(round(self.dt * 1e6))
        self._dt_ns = int(round(self.dt * 1e9))
        self._grace_ns = int(round(grace * self._dt_ns))
        self._poll_from_ns = self._dt_ns - int(round(spin_s * 1e9))
        self._watchdog_ns = int(round(watchdog_s * 1e9))
        self.counters = ServerCounters()
        self.mode = IDLE
        self.client: tuple | None = None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as e:
            self._sock.close()
            raise InvalidInputError(f"cannot bind UDP {host}:{port}: {e.strerror or e}") from e
        self.host, self.port = self._sock.getsockname()[:2]
        self._rx = bytearray(P.MAX_SIZE + 64)  # room to see (and drop) oversized datagrams
        self._rx_hello = np.ndarray((), P.DTYPES[P.HELLO], buffer=self._rx)
        self._rx_cmd = np.ndarray((), P.DTYPES[P.COMMAND], buffer=self._rx)
        self._state = P.Packet(P.STATE)
        self._welcome = P.Packet(P.WELCOME)
        self._state_seq = 0
        self._welcome_seq = 0
        self._tau = np.zeros(setup.robot.dof)  # the command the cell is stepped with
        self._tau_m = 0.0
        self._last_cmd_seq = 0  # the last command accepted as in order
        self._applied_seq = 0  # the last command applied (echoed in STATE.cmd_seq)
        self._last_cmd_stamp = 0
        self._last_cmd_ns = 0
        self._due_ns = 0  # when the server steps by itself if no fresh command has come
        self._writer = None
        self._t_start_ns = time.monotonic_ns()  # wall_s = 0 (serve() sets it again)
        if log_path is not None:
            meta = {"kind": "sim-server", "scenario": sc.to_dict(), "dt_s": self.dt}
            self._writer = LogWriter(log_path, SERVER_SIGNALS, meta)

    # ------------------------------------------------------------------ the loop
    def serve(self, stop=None, duration_s: float | None = None, on_ready=None) -> ServerCounters:
        """Serve until ``stop`` (anything with ``is_set()``) is set or ``duration_s`` [s] has
        passed; returns the counters. ``on_ready(host, port)`` is called once bound."""
        if on_ready is not None:
            on_ready(self.host, self.port)
        now = self._t_start_ns = time.monotonic_ns()
        end = None if duration_s is None else now + int(duration_s * 1e9)
        next_tick = now + self._dt_ns  # the server's own clock while idle or holding
        sock = self._sock
        sock.setblocking(False)
        watch = (sock,)
        rx = self._rx
        blas = threadpool_limits(1)  # idle BLAS threads would spin on the client's core
        try:
            while (stop is None or not stop.is_set()) and (end is None or now < end):
                if self.mode == ACTIVE:
                    due = self._due_ns
                else:
                    due = next_tick
                timeout = (due - now) * 1e-9
                n = -1
                if timeout > 0.0:
                    # A process that blocks lets its (virtual) CPU sleep, and waking it takes
                    # hundreds of µs on some machines: while a client is active, block only
                    # until shortly (spin_s) before its next command is expected, then poll.
                    if self.mode == ACTIVE:
                        poll_from = self._last_cmd_ns + self._poll_from_ns
                        if self.busy_poll or now >= poll_from:
                            timeout = 0.0
                        else:
                            timeout = min(timeout, (poll_from - now) * 1e-9)
                    # select() waits to the µs; a socket timeout (poll()) rounds up to whole
                    # milliseconds, a whole period.
                    if timeout == 0.0 or select.select(watch, (), (), timeout)[0]:
                        n, addr = _receive(sock, rx)
                else:
                    # Due already (this process woke up late): commands that arrived meanwhile
                    # are read first, so that the watchdog judges the client, not a stall here.
                    n, addr = _receive(sock, rx)
                now = time.monotonic_ns()
                if n >= 0:
                    self._handle(n, addr, now)
                    continue
                if now < due:
                    continue
                if self.mode == ACTIVE:
                    if now - self._last_cmd_ns > self._watchdog_ns:
                        self._enter_hold(WATCHDOG)
                        next_tick = due
                    else:
                        self.counters.missed += 1
                        self._step(False, now)
                        self._send_state(now)
                        self._due_ns = due + self._dt_ns  # keep the period while missing
                else:
                    self._tau[:] = self.hold.step(self.cell.state.q, self.cell.state.dq,
                                                  self.cell.state.tau_ext)  # fmt: skip
                    self._step(False, now)
                    if self.mode == WATCHDOG and self.client is not None:
                        self._send_state(now)  # the client (if alive) sees the robot hold
                    next_tick = due + self._dt_ns
                    if now - next_tick > 100 * self._dt_ns:  # far behind (suspended): resync
                        next_tick = now + self._dt_ns
        finally:
            blas.unregister()
            self.close()
        return self.counters

    def close(self) -> None:
        """Close the socket and the log."""
        if self._writer is not None:
            self._writer.close({"counters": dict(self.counters.__dict__)})
            self._writer = None
        self._sock.close()

    # ------------------------------------------------------------------ packets
    def _handle(self, n: int, addr, now: int) -> None:
        c = self.counters
        kind = P.check(self._rx, n)
        if kind == 0:
            c.malformed += 1
        elif kind == P.COMMAND:
            if self.mode != ACTIVE or addr != self.client:
                c.foreign += 1
                return
            r = self._rx_cmd
            seq = int(r["seq"])
            if seq <= self._last_cmd_seq:
                c.out_of_order += 1
                return
            self._last_cmd_seq = seq
            tau = r["tau"]
            tau_m = float(r["tau_m"])
            if not (math.isfinite(float(tau @ tau)) and math.isfinite(tau_m)):
                c.non_finite += 1
                return
            if int(r["state_seq"]) != self._state_seq:
                c.stale += 1  # it answers a state the robot has already moved on from
                return
            self._tau[:] = tau
            self._tau_m = tau_m
            self._applied_seq = seq
            self._last_cmd_stamp = int(r["stamp_ns"])
            self._last_cmd_ns = now
            c.commands += 1
            self._step(True, now)
            self._send_state(now)
            self._due_ns = now + self._dt_ns + self._grace_ns
            if int(r["flags"]) & P.COMMAND_LAST:
                self._enter_hold(IDLE)
        elif kind == P.HELLO:
            self._hello(addr, now)
        elif kind == P.BYE:
            if addr == self.client and self.mode == ACTIVE:
                self._enter_hold(IDLE)
            else:
                c.foreign += 1
        else:  # a STATE or WELCOME sent to the robot
            c.malformed += 1

    def _hello(self, addr, now: int) -> None:
        c = self.counters
        r = self._rx_hello
        fp = bytes(r["fingerprint"]).ljust(16, b"\0")
        reason = 0
        if self.mode == ACTIVE and addr != self.client:
            reason = 1
        elif fp != b"\0" * 16 and fp != self.fingerprint:
            reason = 2
        elif int(r["dt_us"]) != self.dt_us:
            reason = 3
        w = self._welcome.rec
        w["accepted"] = 1 if reason == 0 else 0
        w["reason"] = reason
        w["dt_us"] = self.dt_us
        self._welcome_seq += 1
        self._sock.sendto(self._welcome.seal(self._welcome_seq, now), addr)
        if reason:
            c.clients_refused += 1
            return
        repeat = self.mode == ACTIVE and addr == self.client  # a retried HELLO
        if not repeat:
            c.clients_accepted += 1
            self.client = addr
            self._last_cmd_seq = self._applied_seq = 0
            if int(r["flags"]) & P.HELLO_RESET:
                q0 = np.array(r["q_init"], dtype=float)
                if np.all(np.isfinite(q0)):
                    self.cell.reset(q0)
                    self._state_seq = 0
                    self._tau[:] = self.setup.robot.gravity(self.cell.q)
                    self._tau_m = 0.0
        self.mode = ACTIVE
        self._last_cmd_ns = now
        self._due_ns = now + self._dt_ns + self._grace_ns
        self._send_state(now)

    def _enter_hold(self, mode: int) -> None:
        if mode == WATCHDOG:
            self.counters.watchdog_events += 1
        else:
            self.client = None
        self.mode = mode
        self.hold.start(self._tau, self.cell.state.q)

    # ------------------------------------------------------------------ the cell
    def _step(self, fresh: bool, now: int) -> None:
        cell = self.cell
        cell.send(self._tau, self._tau_m)
        self._state_seq += 1
        self.counters.cycles += 1
        w = self._writer
        if w is not None:
            row = w.row
            row[:5] = (cell.state.t, self.mode, 1.0 if fresh else 0.0, self._last_cmd_seq,
                       cell.motor.torque)  # fmt: skip
            row[5:12] = cell.q
            row[12:19] = cell.dq
            row[19:26] = self._tau
            row[26] = (now - self._t_start_ns) * 1e-9
            w.commit()

    def _send_state(self, now: int) -> None:
        if self.client is None:
            return
        st = self.cell.state
        cell = self.cell
        c = self.counters
        r = self._state.rec
        r["t"] = st.t
        r["q"] = st.q
        r["dq"] = st.dq
        r["tau_ext"] = st.tau_ext
        r["tau_m"] = st.tau_m
        r["tension"] = st.tension
        r["flags"] = (
            (P.STATE_MOTOR_SATURATED if st.motor_saturated else 0)
            | (P.STATE_WATCHDOG if self.mode == WATCHDOG else 0)
            | P.STATE_TRUTH
        )
        r["cmd_seq"] = self._applied_seq
        r["cmd_stamp_ns"] = self._last_cmd_stamp
        r["commands_rejected"] = c.rejected
        r["commands_missed"] = c.missed
        r["q_true"] = cell.q
        r["dq_true"] = cell.dq
        r["tau_ext_true"] = cell.tau_ext_true
        r["rope_force"] = cell.rope_force
        try:
            self._sock.sendto(self._state.seal(self._state_seq, now), self.client)
        except OSError:
            pass  # the client's host is unreachable: the watchdog will take over
