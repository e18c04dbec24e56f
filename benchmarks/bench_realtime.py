"""Benchmark: the whole winding at 1 kHz against ``ropewind sim-server`` over loopback.

Run: python benchmarks/bench_realtime.py [--frame fs|pt] [--t-end S] [--out DIR]
         [--busy-poll] [--server-spin-us US] [--lenient] [--spin-us US]
     python benchmarks/bench_realtime.py --probe S    (is this machine fit for 1 kHz?)

Starts the simulated robot in its own process, runs the winding against it with the real-time
loop runner (this process), then the same scenario in process (lockstep), and prints:
cycles, deadline misses and their ratio, cycle computation time (median, p99, max), round
trip, packets lost, and the path accuracy of both runs side by side. Writes the log, the
summary and the cycle-time histogram (timing.png) to DIR (default: ./bench-realtime-out).

``--probe S`` only spins for S seconds and counts the stalls of a spinning process (gaps
between consecutive clock reads): on a machine where a spinning loop loses more than 100 µs in
more than 0.1 % of the milliseconds, no loop on it meets the targets below.

Targets (issue 8): deadline misses ≤ 0.1 % of cycles, p99 cycle computation ≤ 100 µs, path
accuracy within 10 % of the in-process simulation.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

from ropewind.plotting import fig_timing, save_figure  # noqa: E402
from ropewind.rt.protocol import scenario_fingerprint  # noqa: E402
from ropewind.rt.runner import SPIN_S, run_realtime  # noqa: E402
from ropewind.rt.udp import UdpRobot  # noqa: E402
from ropewind.sim.closed_loop import simulate  # noqa: E402
from ropewind.sim.scenario import Scenario, default_scenario  # noqa: E402
from ropewind.sim.setup import build_setup  # noqa: E402


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def probe(seconds: float) -> None:
    """Spin for ``seconds`` and print how often and how long the process was stalled."""
    clk = time.monotonic_ns
    gaps = []
    last = t0 = clk()
    end = t0 + int(seconds * 1e9)
    while last < end:
        now = clk()
        if now - last > 20_000:  # a Python loop pass takes < 1 µs: anything longer is a stall
            gaps.append(now - last)
        last = now
    periods = seconds * 1e3
    print(f"spinning {seconds:.0f} s ({periods:.0f} periods of 1 ms), stalls of the process:")
    for lo in (20, 100, 500, 1000):
        n = sum(1 for g in gaps if g > lo * 1e3)
        print(f"  > {lo:4d} µs: {n:6d}  ({100 * n / periods:.3f} % of the periods)")
    print(f"  longest: {max(gaps, default=0) * 1e-3:.0f} µs")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--probe", type=float, default=None, metavar="S",
        help="only count the stalls of a process spinning for S seconds",
    )  # fmt: skip
    ap.add_argument("--frame", choices=["fs", "pt"], default="fs")
    ap.add_argument("--t-end", type=float, default=None, help="stop at this time [s]")
    ap.add_argument("--out", default="bench-realtime-out")
    ap.add_argument("--busy-poll", action="store_true", help="the server polls all the time")
    ap.add_argument(
        "--server-spin-us",
        type=float,
        default=200.0,
        help="the server polls from this long before a command is expected [µs]",
    )
    ap.add_argument("--server-log", action="store_true", help="the server writes a log too")
    ap.add_argument(
        "--lenient",
        action="store_true",
        help="wide stop bounds (server watchdog 500 ms, 500 missed cycles, link "
        "timeout 2 s), so that the statistics cover the whole winding on a machine "
        "that stalls",
    )
    ap.add_argument("--spin-us", type=float, default=SPIN_S * 1e6, help="client spin [µs]")
    args = ap.parse_args()
    if args.probe is not None:
        probe(args.probe)
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    sc = default_scenario().with_frame(args.frame)
    if args.lenient:
        d = sc.to_dict()
        d["safety"].update(max_missed_cycles=500, link_timeout_s=2.0)
        sc = Scenario.from_dict(d, source_file=sc.source_file)
    port = _free_port()
    cmd = [sys.executable, "-m", "ropewind.cli", "sim-server", "--port", str(port), "--frame",
           args.frame]  # fmt: skip
    if args.server_log:
        cmd += ["--log", str(out / "server.rwlog")]
    if args.busy_poll:
        cmd.append("--busy-poll")
    cmd += ["--spin-us", str(args.server_spin_us)]
    if args.lenient:
        cmd += ["--watchdog-ms", "500"]
    srv = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(srv.stdout.readline().strip(), flush=True)
    try:
        setup = build_setup(sc)
        robot = UdpRobot("127.0.0.1", port, sc.sim.dt_s, scenario_fingerprint(sc),
                         q_init=setup.q_init)  # fmt: skip
        t0 = time.perf_counter()
        res = run_realtime(setup, robot, log_path=out / "log.rwlog", t_end_s=args.t_end,
                           spin_s=args.spin_us * 1e-6)  # fmt: skip
        wall = time.perf_counter() - t0
    finally:
        srv.send_signal(signal.SIGTERM)
        srv_out, _ = srv.communicate(timeout=30)
    print(srv_out.strip().splitlines()[-1])
    s = res.summary
    (out / "summary.json").write_text(json.dumps(s, indent=2, default=str))
    save_figure(fig_timing(res), out / "timing.png", 110)

    ref = simulate(sc, t_end_s=args.t_end).summary

    def f(x, d=1):
        return "n/a" if x is None else f"{x:.{d}f}"

    print(f"\nloopback winding, frame {args.frame}: {s['status']} {s['abort_reason']}".rstrip())
    print(f"  robot time {s['duration_s']:.2f} s, wall {wall:.1f} s (incl. set-up)")
    print(f"  cycles {s['cycles']}, deadline misses {s['deadline_misses']} "
          f"({100 * s['deadline_miss_ratio']:.3f} %; target <= 0.1 %), state timeouts "
          f"{s['state_timeouts']}, skipped {s['skipped_cycles']}, longest run of misses "
          f"{s['max_consecutive_misses']} (the default bounds stop at 20)")  # fmt: skip
    print(f"  cycle computation: median {f(s['cycle_us_median'])} µs, p99 "
          f"{f(s['cycle_us_p99'])} µs (target <= 100), max {f(s['cycle_us_max'])} µs")  # fmt: skip
    print(f"  controller step: median {f(s['controller_step_us_median'])} µs, p99 "
          f"{f(s['controller_step_us_p99'])} µs")  # fmt: skip
    print(f"  round trip: median {f(s['rtt_us_median'])} µs, p99 {f(s['rtt_us_p99'])} µs; "
          f"wake-up late p99 {f(s['wake_late_us_p99'])} µs")  # fmt: skip
    print(f"  packets lost {s['packets_lost']} (states lost {s['state_packets_lost']}, robot "
          f"stepped without a fresh command {s['robot_missed_commands']}), rejected by the "
          f"robot {s['robot_rejected_commands']}")  # fmt: skip
    print("\npath accuracy          loopback   in-process   ratio (target within 10 %)")
    for k in ("max_path_distance_mm", "rms_path_distance_mm", "max_orientation_error_deg",
              "max_torque_ratio", "traversal_time_s"):  # fmt: skip
        a, b = s.get(k), ref.get(k)
        ratio = f"{a / b:.3f}" if a is not None and b else "n/a"
        print(f"  {k:26s} {f(a, 4):>9s}  {f(b, 4):>11s}   {ratio}")
    print(f"\nwritten: {out / 'log.rwlog'}, {out / 'summary.json'}, {out / 'timing.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
