"""The real-time loop runner and ``ropewind execute`` end to end: against ``ropewind
sim-server`` in another process over loopback (a few seconds), the server's watchdog when the
client is SIGKILLed, the client's stop when the server dies, the safe stop on missed deadlines."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import eventually
from ropewind.robot.interface import RobotInterface
from ropewind.rt.runner import run_realtime
from ropewind.rt.udp import UdpRobot
from ropewind.sim.cell import SimulatedRobot
from ropewind.sim.closed_loop import load_result, simulate
from ropewind.sim.log import read_log

START_TIMEOUT_S = 90.0  # a cold process builds the setup and loads compiled code
SHIPPED = Path(__file__).resolve().parents[2] / "src" / "ropewind" / "scenarios"
# A loaded CI machine may stall a process for tens or hundreds of ms: these tests are about
# function, not timing (benchmarks/bench_realtime.py measures that). The client never stops for
# missed deadlines (it may miss every one on a busy machine) and waits the longest allowed for a
# state; the server's watchdog is lenient where it is not what a test proves.
WATCHDOG_MS = "100"
LENIENT_WATCHDOG_MS = "10000"
LENIENT_SAFETY = "\n[safety]\nmax_missed_cycles = 1000000000\nlink_timeout_s = 10.0\n"


@pytest.fixture
def lenient_scenario(tmp_path) -> Path:
    """The shipped scenario with wide missed-cycle and link-timeout bounds (client side only:
    the robot's fingerprint does not cover [safety])."""
    import shutil

    shutil.copy(SHIPPED / "three_rods_teach.csv", tmp_path / "three_rods_teach.csv")
    p = tmp_path / "lenient.toml"
    p.write_text((SHIPPED / "three_rods.toml").read_text() + LENIENT_SAFETY)
    return p


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ropewind(*args: str, **kw) -> subprocess.Popen:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "ropewind.cli", *args], env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, **kw,
    )  # fmt: skip


def _start_server(port: int, *extra: str, watchdog_ms: str = WATCHDOG_MS) -> subprocess.Popen:
    p = _ropewind("sim-server", "--port", str(port), "--watchdog-ms", watchdog_ms, *extra)
    line = p.stdout.readline()  # "ropewind sim-server: ... on udp://127.0.0.1:PORT ..."
    assert f"udp://127.0.0.1:{port}" in line, line
    return p


def _execute(scenario: Path, port: int, out: Path, t_end_s: float) -> subprocess.Popen:
    """``ropewind execute`` of ``scenario`` against the server on ``port``, in the background."""
    return _ropewind("execute", str(scenario), "--robot", f"udp://127.0.0.1:{port}", "--t-end",
                     f"{t_end_s:g}", "--animation-frames", "0", "--no-progress", "--out",
                     str(out))  # fmt: skip


def _wait_for_rows(log: Path, rows: int, proc: subprocess.Popen, or_exit: bool = False) -> None:
    """Wait until the client's log holds at least ``rows`` rows (it is running), or, with
    ``or_exit``, until the client has ended after it began to log."""
    end = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < end:
        if or_exit and proc.poll() is not None and log.exists():
            return
        assert proc.poll() is None, proc.stdout.read()
        if log.exists() and log.stat().st_size > 2000 + rows * 80 * 8:
            return
        time.sleep(0.05)
    raise AssertionError("the client did not start running")


def _stop(p: subprocess.Popen) -> str:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
    out, _ = p.communicate(timeout=30)
    return out


def test_interfaces_conform(rt_setup):
    assert isinstance(SimulatedRobot(rt_setup), RobotInterface)
    assert isinstance(UdpRobot("127.0.0.1", 1, 1e-3), RobotInterface)


@pytest.mark.server(grace=1000.0, watchdog_s=10.0)
def test_execute_over_loopback_end_to_end(tmp_path, rt_setup, lenient_scenario, server):
    """3 s of the winding against a served simulated robot over loopback: completes, writes log,
    summary with the timing keys, figures with the timing histogram and a report; follows the
    in-process simulation.

    The robot is lenient (it steps by itself only when a command is a second late): a busy
    machine then delays the run but does not change it, so the comparison with the in-process
    simulation holds whatever the machine's speed.
    """
    out = tmp_path / "ex"
    cli = _execute(lenient_scenario, server.port, out, t_end_s=3.0)
    text, _ = cli.communicate(timeout=600)
    assert cli.returncode == 3, text  # cut short (--t-end): incomplete, the rope unchecked
    assert "INCOMPLETE" in text and "not checked" in text
    s = json.loads((out / "summary.json").read_text())
    for key in ("cycles", "deadline_misses", "deadline_miss_ratio", "cycle_us_p99",
                "packets_lost", "rtt_us_p99"):  # fmt: skip
        assert key in s, key
    assert s["status"] == "completed"
    # One row per command sent; the other ticks had no state (the server was late) or the
    # client slept through them. The robot stepped once per command it accepted (not the
    # stale ones, answering a state it had already stepped past) and once per period it went
    # without one: 3 s of robot time.
    rows = len(load_result(out / "log.rwlog")["t"])
    steps = rows - s["robot_rejected_commands"] + s["robot_missed_commands"]
    assert 2998 <= steps <= 3002, (rows, s["robot_rejected_commands"], s["robot_missed_commands"])
    assert s["cycles"] == rows + s["state_timeouts"] + s["skipped_cycles"]
    assert 0 <= s["deadline_misses"] <= s["cycles"]
    assert 0 < s["cycle_us_p99"] and 0 < s["rtt_us_p99"]
    assert (out / "figures" / "timing.png").stat().st_size > 10_000
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Real-time execution" in html and 'data-figure="timing"' in html
    res = load_result(out / "log.rwlog")
    assert {"cycle_us", "rtt_us", "wake_late_us", "missed"} <= set(res.signals)
    # The same controller against the same plant: the in-process lockstep simulation. A late
    # command makes the server step once with the previous one; that moves the arm by far
    # less than a milliradian.
    ref = simulate(rt_setup.scenario, t_end_s=3.0)
    k = np.rint(res["t"] / 1e-3).astype(int)  # robot time -> the in-process step
    assert np.all(np.diff(k) >= 1) and k[-1] < len(ref["t"])
    err = np.abs(res["q"] - ref["q"][k]).max(axis=1)
    timing = {key: s[key] for key in ("deadline_misses", "state_timeouts", "skipped_cycles",
              "robot_missed_commands", "robot_rejected_commands", "rtt_us_p99")}  # fmt: skip
    gaps = res["t"][1:][np.diff(k) > 3]  # robot steps with a command held for > 2 ms
    assert err.max() < 1e-3, (
        f"the loopback run left the in-process one by {err.max():.2e} rad at "
        f"t = {res['t'][err.argmax()]:.3f} s; timing {timing}; held commands ended at {gaps[:20]}"
    )


def test_server_watchdog_holds_when_the_client_is_killed(tmp_path, lenient_scenario):
    """The server holds the arm by itself once commands stop for the watchdog time, and lives on.

    Proved from the server's own log, whatever the machine's speed: the hold starts after the
    last command, never before the watchdog time has passed on the wall clock, and the server
    never ran on by itself past the watchdog time without holding. On a busy machine a stall of
    the client may trigger the watchdog before the kill: that is the same event (commands
    stopped), and the client stops by itself; the test waits on the log, not on time.
    """
    port = _free_port()
    slog = tmp_path / "server.rwlog"
    srv = _start_server(port, "--log", str(slog))
    out = tmp_path / "ex"
    cli = _execute(lenient_scenario, port, out, t_end_s=60.0)
    watchdog_s = int(WATCHDOG_MS) * 1e-3
    try:
        _wait_for_rows(out / "log.rwlog", 1500, cli, or_exit=True)
        if cli.poll() is None:
            cli.send_signal(signal.SIGKILL)
        cli.wait(30)

        def held_long_enough() -> bool:  # 1.5 s of robot time on hold in the server's log
            if not slog.exists():
                return False
            try:
                s = read_log(slog).signals
            except Exception:  # noqa: BLE001 - not a complete chunk yet
                return False
            held = np.nonzero(s["mode"] == 2.0)[0]
            return held.size > 0 and s["t"][-1] - s["t"][held[0]] > 1.6

        end = time.monotonic() + 120.0  # reading the log costs: poll every 0.2 s
        while not held_long_enough():
            assert time.monotonic() < end, "the server log shows no 1.6 s of hold"
            time.sleep(0.2)
        assert srv.poll() is None, "the server died with its client"
    finally:
        if cli.poll() is None:
            cli.kill()
        text = _stop(srv)
    assert srv.returncode == 0, text
    assert "1 watchdog events" in text
    log = read_log(slog)
    assert log.complete
    s = log.signals
    fresh = np.nonzero(s["fresh"] > 0.5)[0]
    last_cmd = fresh[-1]
    held = np.nonzero(s["mode"] == 2.0)[0]  # WATCHDOG
    assert held.size and held[0] > last_cmd
    wall, t = s["wall_s"], s["t"]
    # Never early: the hold came at least the watchdog time after the last command.
    assert wall[held[0]] - wall[last_cmd] >= watchdog_s
    # Never late by the server's own doing: it did not step on by itself past the watchdog time
    # (the steps it took alone came before it; a stalled machine only delays them all).
    alone = slice(last_cmd + 1, held[0])
    assert np.all(wall[alone] - wall[last_cmd] <= watchdog_s + 1e-3)
    assert np.all(s["mode"][alone] == 1.0)  # ACTIVE until the hold
    after = slice(held[0], None)
    q, dq = s["q"][after], s["dq"][after]
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(dq))
    assert np.all(s["mode"][after] == 2.0)  # it held to the end
    assert t[-1] - t[held[0]] > 1.5
    assert np.abs(dq[-1]).max() < 1e-2  # at rest
    assert np.abs(q[-1] - q[0]).max() < 0.05  # held where the watchdog caught it


def test_client_stops_when_the_server_dies(tmp_path, lenient_scenario):
    port = _free_port()
    srv = _start_server(port, watchdog_ms=LENIENT_WATCHDOG_MS)
    out = tmp_path / "ex"
    cli = _execute(lenient_scenario, port, out, t_end_s=60.0)
    try:
        _wait_for_rows(out / "log.rwlog", 1000, cli)
        srv.send_signal(signal.SIGKILL)
        srv.wait(10)
        t_kill = time.monotonic()
        text, _ = cli.communicate(timeout=120)
    finally:
        if cli.poll() is None:
            cli.kill()
        if srv.poll() is None:
            srv.kill()
    assert cli.returncode == 1, text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "aborted" and s["abort_reason"].startswith("robot link lost"), s
    res = load_result(out / "log.rwlog")
    assert res["t"][-1] < 60.0 - 1.0  # it stopped long before the end
    assert time.monotonic() - t_kill < 120.0


class _SlowRobot(SimulatedRobot):
    """In-process cell whose link turns slow after 0.3 s: every cycle misses its deadline."""

    def send(self, tau, tau_m_cmd):
        super().send(tau, tau_m_cmd)
        if self.state.t > 0.3:
            time.sleep(2.5e-3)


class _WatchdogRobot(SimulatedRobot):
    """In-process cell that reports its watchdog after 0.2 s."""

    @property
    def watchdog(self) -> bool:
        return self.state.t > 0.2


def test_missed_deadlines_stop_the_winding_safely(rt_setup, tmp_path):
    res = run_realtime(rt_setup, _SlowRobot(rt_setup), log_path=tmp_path / "l.rwlog",
                       t_end_s=0.8)  # fmt: skip
    s = res.summary
    assert s["status"] == "aborted"
    assert s["abort_reason"].startswith("deadline_missed"), s["abort_reason"]
    max_missed = rt_setup.scenario.safety.max_missed_cycles
    assert 0.3 < s["abort_time_s"] < 0.3 + 2 * max_missed * 1e-3 + 0.05
    phase = res["phase"]
    assert np.any(phase == 3.0)  # the safe stop ran
    assert s["deadline_misses"] >= max_missed
    assert np.all(res["missed"][res["t"] > 0.31] == 1.0)


def test_robot_watchdog_ends_the_run(rt_setup, tmp_path):
    res = run_realtime(rt_setup, _WatchdogRobot(rt_setup), log_path=tmp_path / "w.rwlog",
                       t_end_s=2.0)  # fmt: skip
    s = res.summary
    assert s["status"] == "aborted" and "watchdog" in s["abort_reason"]
    assert res["t"][-1] < 0.25
    assert s["cycles"] >= 200


def test_no_robot_or_a_busy_robot_is_a_clear_error(rt_setup, server, tmp_path):
    from ropewind.rt import protocol as P
    from ropewind.rt.udp import RobotLinkError

    port = _free_port()  # nobody listens there
    with pytest.raises(RobotLinkError, match="no robot at udp://127.0.0.1"):
        run_realtime(rt_setup, UdpRobot("127.0.0.1", port, 1e-3), log_path=tmp_path / "n.rwlog")
    log = read_log(tmp_path / "n.rwlog")
    assert log.signals["t"].size == 0 and "no robot" in log.trailer["summary"]["abort_reason"]
    first = UdpRobot("127.0.0.1", server.port, 1e-3, P.scenario_fingerprint(rt_setup.scenario))
    first.start()
    try:
        second = UdpRobot("127.0.0.1", server.port, 1e-3)
        with pytest.raises(RobotLinkError, match="refused: another client is active"):
            second.start()
    finally:
        first.close()  # BYE: the robot is free again
    eventually(lambda: server.client is None, "BYE frees the robot")
    wrong_dt = UdpRobot("127.0.0.1", server.port, 2e-3)
    with pytest.raises(RobotLinkError, match="refused: the cycle time"):
        wrong_dt.start()
