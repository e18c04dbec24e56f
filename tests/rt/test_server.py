"""``ropewind sim-server`` packet by packet (no timing demands): handshake, stepping in lockstep
with the in-process simulation, rejection of malformed, stale, out-of-order, non-finite and
foreign packets, one client at a time, the watchdog hold."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from helpers import eventually
from ropewind.rt import protocol as P
from ropewind.rt.server import ACTIVE
from ropewind.sim.cell import SimulatedRobot

TIMEOUT_S = 2.0


class RawClient:
    """A protocol client by hand (not UdpRobot): every packet explicit."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(("127.0.0.1", port))
        self.sock.settimeout(TIMEOUT_S)
        self.rx = bytearray(P.MAX_SIZE + 64)
        self.seq = 0
        self.cmd = P.Packet(P.COMMAND)

    def close(self) -> None:
        self.sock.close()

    def recv(self, want: int):
        end = time.monotonic() + TIMEOUT_S
        while time.monotonic() < end:
            n = self.sock.recv_into(self.rx)
            if P.check(self.rx, n) == want:
                return np.ndarray((), P.DTYPES[want], buffer=bytes(self.rx[:n]))
        raise AssertionError(f"no packet of kind {want}")

    def hello(self, fingerprint: bytes = b"\0" * 16, q_init=None, dt_us: int = 1000):
        h = P.Packet(P.HELLO)
        h.rec["dt_us"] = dt_us
        h.rec["fingerprint"] = fingerprint
        if q_init is not None:
            h.rec["flags"] = P.HELLO_RESET
            h.rec["q_init"] = q_init
        self.sock.send(h.seal(1, time.monotonic_ns()))
        return self.recv(P.WELCOME)

    def command(self, state_seq: int, tau, tau_m: float = 0.0, seq: int | None = None):
        if seq is None:  # the next in order; an explicit seq does not advance the count
            self.seq += 1
            seq = self.seq
        self.cmd.rec["state_seq"] = state_seq
        self.cmd.rec["tau"] = tau
        self.cmd.rec["tau_m"] = tau_m
        self.sock.send(self.cmd.seal(seq, time.monotonic_ns()))


@pytest.fixture
def client(server):
    c = RawClient(server.port)
    yield c
    c.close()


def test_binds_to_loopback_by_default(server):
    assert server.host == "127.0.0.1"


@pytest.mark.server(grace=50.0, watchdog_s=1.0)  # lenient: this test is not about timing
def test_lockstep_states_equal_the_in_process_simulation(server, client, rt_setup):
    """A client on time sees exactly (bit for bit) the in-process cell stepped with the same
    commands."""
    w = client.hello(P.scenario_fingerprint(rt_setup.scenario), q_init=rt_setup.q_init)
    assert int(w["accepted"]) == 1 and int(w["dt_us"]) == 1000
    st = client.recv(P.STATE)
    ref = SimulatedRobot(rt_setup)
    ref.reset(rt_setup.q_init)
    np.testing.assert_array_equal(st["q"], ref.state.q)
    assert int(st["seq"]) == 0 and int(st["flags"]) & P.STATE_TRUTH
    g = rt_setup.robot.gravity
    for k in range(30):
        tau = g(np.array(st["q"])) + 0.5 * np.sin(k + np.arange(7))
        tau_m = 0.18 if k > 10 else 0.0
        client.command(int(st["seq"]), tau, tau_m)
        st = client.recv(P.STATE)
        ref.send(tau, tau_m)
        assert int(st["seq"]) == k + 1 and int(st["cmd_seq"]) == client.seq
        assert float(st["t"]) == pytest.approx((k + 1) * 1e-3, abs=1e-15)
        np.testing.assert_array_equal(st["q"], ref.state.q)
        np.testing.assert_array_equal(st["dq"], ref.state.dq)
        np.testing.assert_array_equal(st["tau_ext"], ref.state.tau_ext)
        np.testing.assert_array_equal(st["q_true"], ref.q)
        np.testing.assert_array_equal(st["rope_force"], ref.rope_force)
        assert float(st["tau_m"]) == ref.state.tau_m
    assert int(st["commands_rejected"]) == 0 and int(st["commands_missed"]) == 0


@pytest.mark.server(grace=50.0, watchdog_s=1.0)  # lenient: this test is not about timing
def test_rejects_stale_out_of_order_non_finite_and_malformed(server, client, rt_setup):
    assert int(client.hello()["accepted"]) == 1
    st = client.recv(P.STATE)
    g = rt_setup.robot.gravity(np.array(st["q"]))
    client.command(int(st["seq"]), g)
    st1 = client.recv(P.STATE)
    s1 = int(st1["seq"])
    c = server.counters
    # Stale: answers the state before.
    client.command(s1 - 1, g)
    # Out of order: a seq not above the last accepted.
    client.command(s1, g, seq=client.seq - 1)
    # Non-finite torque.
    bad = g.copy()
    bad[3] = np.nan
    client.command(s1, bad)
    # Malformed: garbage, and a good packet with a flipped bit.
    client.sock.send(b"hello robot")
    client.cmd.rec["state_seq"] = s1
    wire = bytearray(client.cmd.seal(client.seq + 1, 0))
    wire[30] ^= 1
    client.sock.send(bytes(wire))
    counts = lambda: (c.stale, c.out_of_order, c.non_finite, c.malformed)  # noqa: E731
    eventually(lambda: sum(counts()) >= 5, f"5 packets rejected, counted {counts()}")
    assert counts() == (1, 1, 1, 2)
    # None of them moved the arm by their content; the next good command is applied.
    client.seq += 1  # past the flipped-bit packet's seq
    client.command(int(server._state_seq), g)
    st = client.recv(P.STATE)
    end = time.monotonic() + TIMEOUT_S
    while int(st["cmd_seq"]) != client.seq:
        assert time.monotonic() < end, "the good command was not applied"
        st = client.recv(P.STATE)
    assert int(st["commands_rejected"]) == c.rejected >= 5
    assert np.all(np.isfinite(st["q"]))


def test_one_client_at_a_time_and_checks(server, client, rt_setup):
    assert int(client.hello()["accepted"]) == 1
    other = RawClient(server.port)
    try:
        w = other.hello()
        assert int(w["accepted"]) == 0 and int(w["reason"]) == 1
        # Its commands are dropped as foreign.
        before = server.counters.foreign
        other.command(int(server._state_seq), np.zeros(7))
        eventually(lambda: server.counters.foreign > before, "the foreign command counted")
        assert server.counters.foreign == before + 1
    finally:
        other.close()
    # After BYE the robot is free again; a mismatched scenario or cycle time is refused.
    client.sock.send(P.Packet(P.BYE).seal(1, 0))
    eventually(lambda: server.mode != ACTIVE, "BYE frees the robot")
    third = RawClient(server.port)
    try:
        w = third.hello(fingerprint=b"x" * 16)
        assert int(w["accepted"]) == 0 and int(w["reason"]) == 2
        w = third.hello(dt_us=2000)
        assert int(w["accepted"]) == 0 and int(w["reason"]) == 3
        w = third.hello(P.scenario_fingerprint(rt_setup.scenario))
        assert int(w["accepted"]) == 1
    finally:
        third.close()


def test_watchdog_holds_the_arm_when_commands_stop(server, client, rt_setup):
    """The client goes silent mid-motion: the robot steps on by itself, then (after the 50 ms
    watchdog) ramps to damped gravity compensation; the arm comes to rest, nothing diverges."""
    assert int(client.hello(q_init=rt_setup.q_init)["accepted"]) == 1
    st = client.recv(P.STATE)
    g = rt_setup.robot.gravity
    for _ in range(100):  # accelerate joint 1 for 0.1 s, the spool motor on
        tau = g(np.array(st["q"]))
        tau[0] += 8.0
        client.command(int(st["seq"]), tau, 0.18)
        st = client.recv(P.STATE)
    dq0 = float(np.abs(st["dq"]).max())
    assert dq0 > 0.1  # it is moving when the client falls silent
    t_silent = float(st["t"])
    states = []
    end = time.monotonic() + 2.5
    while time.monotonic() < end:
        s = client.recv(P.STATE)
        states.append((float(s["t"]), int(s["flags"]), np.array(s["q"]), np.array(s["dq"])))
    t = np.array([s[0] for s in states])
    flags = np.array([s[1] for s in states])
    q = np.array([s[2] for s in states])
    dq = np.array([s[3] for s in states])
    hold = flags & P.STATE_WATCHDOG > 0
    assert server.counters.watchdog_events == 1 and hold.any()
    t_hold = t[np.argmax(hold)]
    assert 0.03 <= t_hold - t_silent <= 0.2  # 50 ms watchdog, in robot time
    assert server.counters.missed > 0  # it stepped on by itself before
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
    # At rest at the end: ramp 0.2 s, then damped at k = 10/s (e-folding 0.2 s per joint);
    # from 0.4-0.7 rad/s that takes about 1.5 s.
    assert t[-1] - t_hold > 2.0
    assert np.abs(dq[-1]).max() < 0.01 * dq0
    # Held near where the watchdog caught it (the soft hold pulls back the overshoot).
    q_hold = q[np.argmax(hold)]
    assert np.abs(q[-1] - q_hold).max() < 0.05
    late = t > t[-1] - 0.2
    assert np.ptp(q[late], axis=0).max() < 1e-3
    # Commands are ignored until a new HELLO.
    before = server.counters.foreign
    client.command(int(states[-1][0] * 0 + server._state_seq), g(q[-1]))
    eventually(lambda: server.counters.foreign > before, "the ignored command counted")
    assert server.counters.foreign == before + 1
