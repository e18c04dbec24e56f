"""The arguments of the ``ropewind`` command line: the parser, its help texts and argument types.

:func:`build_parser` describes every command and option (units and defaults in each help text,
the exit codes in the epilog); the commands themselves are :mod:`ropewind.cli`'s, which looks
them up by ``args.command``.
"""

from __future__ import annotations

import argparse
import math
import textwrap

from ropewind import __version__

__all__ = ["build_parser", "ROBOT_MODEL_NAMES"]

#: ``demo --robot`` choices: the names of ``ropewind.robot.ROBOT_MODELS``, written out so that
#: the parser (and ``--help``) does not import Pinocchio; tests/test_cli.py checks they agree.
ROBOT_MODEL_NAMES = ("lwr4", "iiwa7", "iiwa14")

_EPILOG = """\
commands:
  run       simulate FS and PT side by side and write a report folder (report.html, ...)
  simulate  simulate one winding (or both frames) and write log, figures, summary.json
  plan      check a teach-in or points CSV before any simulation: points, spline, spool
            vectors and reachability
  execute   run a winding against a robot at 1 kHz (udp://HOST:PORT or sim): log, figures,
            summary.json with timing statistics, report.html
  sim-server  the simulated robot as a separate process, over UDP (docs/protocol.md)
  sweep     run many seeded variations of a scenario on the local cores or on Ray:
            results.csv, report.html
  check-rope  did the rope wind? rod by rod, from a log
  view      interactive 3D view of a log in the browser
  demo      FK, IK and dynamics of a sample configuration

exit codes: 0 success (every check passed, every rod wound), 1 a run that aborted or a check
that failed (a rod not wound included), 2 bad input, 3 incomplete (cut short with --t-end or a
log that ends early: the checks so far passed, the rope was not checked). Errors are one
paragraph; --debug shows the traceback. Run 'ropewind COMMAND --help' for the options of a
command. Units: SI (m, s, N, N m, rad) unless an option says otherwise.
"""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the layout of descriptions and epilogs (tables), wraps option help at 100 columns."""

    def __init__(self, prog: str) -> None:
        super().__init__(prog, max_help_position=30, width=100)

    def _fill_text(self, text, width, indent):
        # wrap lines that are plain prose; keep indented lines (tables) as they are
        out = []
        for line in text.splitlines():
            if line.startswith(" ") or len(line) <= width:
                out.append(indent + line)
            else:
                out.append(textwrap.fill(line, width, initial_indent=indent,
                                         subsequent_indent=indent))  # fmt: skip
        return "\n".join(out)


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return x


def _integer(text: str, low: int, high: int | None = None) -> int:
    """``text`` as an integer in low..high (no upper bound if None), else a usage error."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if high is not None and not low <= n <= high:
        raise argparse.ArgumentTypeError(f"must lie in {low}..{high}, got {n}")
    if n < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {n}")
    return n


def _port(text: str) -> int:
    """A UDP or TCP port, 1..65535."""
    return _integer(text, 1, 65535)


def _jobs(text: str) -> int:
    """A number of worker processes, >= 1."""
    return _integer(text, 1)


def _command(sub, name: str, help: str, description: str) -> argparse.ArgumentParser:
    """A sub-command with its one-line help and its description (kept as laid out)."""
    return sub.add_parser(name, help=help, description=description, formatter_class=_Formatter)


def _add_out(s: argparse.ArgumentParser, default: str, what: str) -> None:
    """--out DIR: the folder a command writes, created."""
    s.add_argument(
        "--out", default=default, metavar="DIR", help=f"{what}, created (default: ./{default})"
    )


def _add_frame(s: argparse.ArgumentParser, help: str, both: bool = False) -> None:
    """--frame fs|pt (|both): the moving frame of the spool orientation."""
    choices = ["fs", "pt", "both"] if both else ["fs", "pt"]
    s.add_argument("--frame", choices=choices, default=None, help=help)


def _add_duration(s: argparse.ArgumentParser, help: str) -> None:
    """--duration S: stop a server after this long."""
    s.add_argument("--duration", type=_positive_float, default=None, metavar="S", help=help)


def _add_scenario_file_args(s: argparse.ArgumentParser) -> None:
    """SCENARIO.toml and --plant."""
    s.add_argument(
        "scenario",
        nargs="?",
        default=None,
        metavar="SCENARIO.toml",
        help="scenario file (format: docs/scenario.md); default: the shipped three-rod "
        "scenario of thesis Fig. 4.1",
    )
    s.add_argument(
        "--plant",
        choices=["rigid", "flexible"],
        default=None,
        help="simulated plant: rigid joints, or flexible joints (thesis Eq. 2.56-2.61); "
        "default: the scenario's (rigid)",
    )


def _add_animation_frames(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--animation-frames",
        type=int,
        default=30,
        metavar="N",
        help="frames of each 3D arm animation, 0 = none (default: 30)",
    )


def _add_scenario_args(s: argparse.ArgumentParser) -> None:
    """SCENARIO.toml, --plant, --t-end and --no-progress."""
    _add_scenario_file_args(s)
    s.add_argument(
        "--t-end",
        type=_positive_float,
        default=None,
        metavar="S",
        help="stop every simulation at this time [s] - for quick checks (the path is then not "
        "traversed to its end); default: run until the path end is reached and the arm settled",
    )
    s.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (default: a progress bar when stderr is a terminal)",
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ropewind",
        description="Robotic rope winding with a 7-DoF torque-controlled arm (KUKA LWR IV+, "
        "LBR iiwa): C3 paths from teach-in, spool orientation from the path, path-following "
        "control and closed-loop simulation.",
        epilog=_EPILOG,
        formatter_class=_Formatter,
    )
    p.add_argument("--version", action="version", version=f"ropewind {__version__}")
    p.add_argument(
        "--debug", action="store_true", help="show the full traceback of an error (default: off)"
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = _command(
        sub,
        "run",
        "simulate FS and PT side by side and write a report folder",
        "Simulate the scenario with both moving frames, Frenet-Serret (FS) and "
        "parallel transport (PT), in parallel processes where cores allow, and write:\n"
        "  DIR/report.html   self-contained report (opens offline): FS vs PT table with "
        "pass/fail,\n                    scenario, 3D animation, figures of thesis Fig. "
        "4.9-4.17, 4.25, 4.26\n"
        '  DIR/summary.json  {"fs": {...}, "pt": {...}}\n'
        "  DIR/fs/, DIR/pt/  log.rwlog, summary.json, figures/*.png, figures/arm_3d.gif\n"
        "  DIR/figures/      the FS-vs-PT figures of the report\n"
        "The rope is a check: a rod that is not wound fails the run (the report names it and "
        "why). Exit code 0 if both runs completed, every check passed and every rod is wound; "
        "1 if a run aborted or a check failed; 2 for bad input; 3 if cut short with --t-end "
        "(incomplete: the checks that ran passed, the rope was not checked).",
    )
    _add_scenario_args(r)
    _add_out(r, "ropewind-out", "report folder")
    r.add_argument(
        "--jobs",
        type=_jobs,
        default=None,
        metavar="N",
        help="worker processes, 1 = sequential in this process (default: min(2, number of CPU "
        "cores))",
    )
    _add_animation_frames(r)

    s = _command(
        sub,
        "simulate",
        "simulate a winding in closed loop",
        "Simulate one winding in closed loop and write the log (log.rwlog, format: "
        "docs/log_format.md), the figures of thesis Fig. 4.9-4.17, 4.25, 4.26 (figures/*.png) "
        "and summary.json (with the verdict: 'verdict', 'wound_all', 'checks'). Exit code 0 "
        "if every run completed, every check passed and every rod is wound; 1 if a run aborted "
        "or a check failed (a rod not wound included); 2 for bad input; 3 if cut short with "
        "--t-end (incomplete: the checks that ran passed, the rope was not checked).",
    )
    _add_scenario_args(s)
    _add_frame(
        s,
        "moving frame for the spool orientation: fs (Frenet-Serret), pt "
        "(parallel transport) or both (one sub-folder each); default: the scenario's",
        both=True,
    )
    _add_out(s, "ropewind-out", "output folder")

    ex = _command(
        sub,
        "execute",
        "run a winding against a robot at 1 kHz",
        "Run the winding against a robot at the wall clock, 1 kHz: the same "
        "controller, supervisor and pre-flight as 'simulate', in a real-time loop (absolute-"
        "time scheduling, deadline statistics). --robot udp://HOST:PORT connects to "
        "'ropewind sim-server' or to a bridge to a real arm that speaks docs/protocol.md; "
        "--robot sim runs the in-process simulator at the wall clock. Writes:\n"
        "  DIR/log.rwlog     the log of 'simulate' plus cycle_us, rtt_us, wake_late_us, missed\n"
        "  DIR/summary.json  the summary of 'simulate' plus cycles, deadline_misses,\n"
        "                    deadline_miss_ratio, cycle_us_p99, rtt_us_p99, packets_lost, ...\n"
        "  DIR/figures/      the figures of 'simulate' and timing.png (cycle-time histogram)\n"
        "  DIR/report.html   the report of this run\n"
        "Exit code 0 if the winding completed, every check passed and every rod is wound; 1 "
        "if it aborted (a limit, missed deadlines, a lost link) or a check failed (a rod not "
        "wound included); 2 for bad input; 3 if cut short with --t-end (incomplete: the rope "
        "was not checked).",
    )
    _add_scenario_args(ex)
    ex.add_argument(
        "--robot",
        default="udp://127.0.0.1:30200",
        metavar="URL",
        help="udp://HOST:PORT or sim (default: udp://127.0.0.1:30200)",
    )
    _add_frame(
        ex,
        "moving frame for the spool orientation (default: the scenario's)",
    )
    _add_out(ex, "ropewind-execute", "output folder")
    _add_animation_frames(ex)

    sv = _command(
        sub,
        "sim-server",
        "serve the simulated robot over UDP",
        "Serve the scenario's simulated cell (arm, spool motor, rope, faults) as "
        "a robot over UDP at 1 kHz (protocol: docs/protocol.md), one client at a time. It "
        "steps when the command for its newest state arrives, by itself with the last "
        "command when a command is late, and falls back to damped gravity compensation "
        "(holding the arm) when commands stop for --watchdog-ms. Malformed, stale and "
        "out-of-order packets are dropped and counted. Binds to loopback unless --host names "
        "another address. Stops on Ctrl-C or SIGTERM.",
    )
    _add_scenario_file_args(sv)
    _add_frame(
        sv,
        "frame of the scenario's initial configuration (clients normally reset it) "
        "(default: the scenario's)",
    )
    sv.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default: 127.0.0.1, loopback only)",
    )
    sv.add_argument("--port", type=_port, default=30200, help="UDP port (default: 30200)")
    sv.add_argument(
        "--watchdog-ms",
        type=_positive_float,
        default=20.0,
        metavar="MS",
        help="hold by itself after this long without a valid command [ms] (default: 20)",
    )
    sv.add_argument(
        "--spin-us",
        type=_positive_float,
        default=200.0,
        metavar="US",
        help="poll the socket from this long before the next command is expected [µs] "
        "(default: 200)",
    )
    sv.add_argument(
        "--busy-poll",
        action="store_true",
        help="poll the socket all the time while a client is active (a whole core busy) "
        "(default: block until 0.2 ms before the next command is due, then poll)",
    )
    sv.add_argument(
        "--log",
        default=None,
        metavar="PATH",
        help="write a server log (t, mode, q, dq, applied torque per period) (default: none)",
    )
    _add_duration(sv, "stop after this long [s] (default: until Ctrl-C or SIGTERM)")

    pl = _command(
        sub,
        "plan",
        "check a teach-in or points CSV before any simulation",
        "Check a path before any simulation. The CSV kind is detected by its "
        "header: 't,x,y,z' is a teach-in recording [s, m] (points are selected from it, thesis "
        "§4.4), 'x,y,z' are path points [m]. Builds the C3 quartic spline, computes the spool "
        "vectors B (frame) and B_d (desired, §4.5.3) along it, and plans the joint reference "
        "by analytic IK along the whole path (reachability within the joint limits). Prints a "
        "table and writes DIR/plan.png (path, selected points, spool vectors), "
        "DIR/plan_points.csv and DIR/plan.json. Exit code 0 if reachable, 1 if not, 2 for bad "
        "input.",
    )
    pl.add_argument(
        "csv",
        metavar="TEACH.csv|POINTS.csv|SCENARIO.toml",
        help='teach-in or points CSV file, or a scenario with [path] plan = "rods": its path '
        "is planned from the rods and proved by the pre-flight (DIR/points.csv is then usable "
        "as path.points_file); a layout that cannot be wound exits 2 with the reason",
    )
    _add_frame(
        pl,
        "moving frame of the spool vectors: fs (Frenet-Serret) or pt (parallel "
        "transport); default: the scenario's (fs)",
    )
    pl.add_argument(
        "--scenario",
        default=None,
        metavar="SCENARIO.toml",
        help="take robot, rods, orientation, speed and sampling time from this scenario "
        "(its own path is ignored); default: the shipped three-rod scenario",
    )
    pl.add_argument(
        "--tolerance",
        type=_positive_float,
        default=None,
        metavar="M",
        help="teach-in point-selection tolerance [m]; default: the scenario's "
        "path.select_tolerance_m (0.004 m)",
    )
    pl.add_argument(
        "--arrows",
        type=int,
        default=24,
        metavar="N",
        help="number of spool vectors drawn along the path (default: 24)",
    )
    _add_out(pl, "ropewind-plan", "output folder")

    sw = _command(
        sub,
        "sweep",
        "run many seeded variations of a scenario on the local cores or on Ray",
        "Run every sample x frame of a sweep file (format: docs/sweep.md: a scenario, the "
        "frames, a seed and the scenario keys to vary with uniform, normal, choice, grid or "
        "jitter_m) as 'simulate' would, pre-flight included, in worker processes, and write:\n"
        "  DIR/results.csv   one row per run: sample, frame, the varied keys, status, "
        "abort_reason,\n                    verdict, wound_all, max_path_distance_mm, ..., "
        "error (written as runs finish)\n"
        "  DIR/runs/S_F/     each run's summary.json (error.txt for a run that raised)\n"
        "  DIR/report.html   the success rate per frame, the outcome against each varied key, "
        "the\n                    worst runs with links, the abort reasons (figures in "
        "DIR/figures/)\n"
        "  DIR/sweep.json    the sweep file's hash: rerun with the same --out to resume\n"
        "                    (finished runs are skipped; a changed sweep file is refused)\n"
        "A run that raises is recorded with its error and the sweep goes on; at the end the "
        "success rate (completed, every rod wound) of each frame with its 95 % Wilson interval. "
        "Exit code 0 when every run was attempted, 2 for bad input.",
    )
    sw.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file (docs/sweep.md)")
    sw.add_argument(
        "--out", required=True, metavar="DIR", help="the sweep folder, created; resumed if it "
        "holds a sweep of the same file (required: no default)",
    )  # fmt: skip
    sw.add_argument(
        "--workers",
        type=_jobs,
        default=None,
        metavar="N",
        help="worker processes, 1 = sequential in this process (default: all CPU cores); "
        "with --backend ray: the CPUs of the Ray instance started, or with --ray-address at "
        "most N runs at once",
    )
    sw.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="where the runs execute: local (a process pool on this machine, the default) or "
        "ray (Ray tasks: a local Ray instance, or the cluster of --ray-address; needs "
        "pip install 'ropewind[ray]')",
    )
    sw.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDR",
        help="with --backend ray: a running Ray cluster, 'auto' (the one started on this "
        "machine), HOST:PORT of its head or ray://HOST:PORT (Ray Client); default: start a "
        "local Ray instance with --workers CPUs and shut it down at the end",
    )
    sw.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (default: a progress bar with an ETA when stderr is a terminal)",
    )

    v = _command(
        sub,
        "view",
        "interactive 3D view of a log in the browser",
        "Open an interactive 3D view of a run in the browser (viser): the arm "
        "(capsule links), the rods, the path, the TCP trace and the rope, with a time slider, "
        "play/pause and speed. The server binds to 127.0.0.1 only and runs until Ctrl-C.",
    )
    v.add_argument("log", metavar="LOG", help="a log file written by run or simulate (log.rwlog)")
    v.add_argument("--port", type=_port, default=8080, help="TCP port on 127.0.0.1 (default: 8080)")
    v.add_argument(
        "--no-browser", action="store_true", help="do not open a browser (default: open one)"
    )
    v.add_argument(
        "--rate",
        type=_positive_float,
        default=20.0,
        metavar="HZ",
        help="frames per simulated second [Hz] (default: 20)",
    )
    _add_duration(v, "stop the server after this many seconds [s] (default: run until Ctrl-C)")

    cr = _command(
        sub,
        "check-rope",
        "did the rope wind? the rope check of a saved log, rod by rod",
        "Run the rope check on a saved log: per rod the final wrap angle [deg], "
        "the turns required, whether it is wound (wrap >= 360 deg x turns - 15 deg, no "
        "unwinding afterwards, no snag) and why not, and the snag intervals [s]. The rope and "
        "spool values come from the scenario stored in the log (rope.tension_N, "
        "rope.spool_radius_m, ...). A log that was not closed (the run was killed) is read up "
        "to its last complete row and says so. Exit code 0 if every rod is wound, 1 if a rod is "
        "not wound or the physics result is invalid, 3 if the log does not hold the whole "
        "winding (killed, or cut short with --t-end: not checked), 2 for bad input.",
    )
    cr.add_argument("log", metavar="LOG", help="a log file written by run or simulate")
    cr.add_argument(
        "--method",
        choices=["geometric", "mujoco"],
        default="geometric",
        help="geometric taut-rope model (fast) or MuJoCo rope physics (slow; its result is "
        "marked invalid when its gates fail) (default: geometric)",
    )
    cr.add_argument(
        "--json", action="store_true", help="print the result as JSON (default: a table)"
    )
    cr.add_argument(
        "--render",
        default=None,
        metavar="DIR",
        help="with --method mujoco: write offscreen MuJoCo images of the rope on the rods to "
        "DIR/rope_t*.png (default: none)",
    )
    cr.add_argument(
        "--render-times",
        default=None,
        metavar="T1,T2,...",
        help="times of the images [s] (default: a quarter, half, three quarters and the end "
        "of the log)",
    )
    cr.add_argument(
        "--animation",
        action="store_true",
        help="with --render: also write DIR/rope.gif of the whole run (default: off)",
    )

    d = _command(
        sub,
        "demo",
        "print FK, IK and dynamics of a sample configuration",
        "Print forward and inverse kinematics and the dynamics (gravity, mass "
        "matrix) of a robot model (KUKA LWR IV+, LBR iiwa 7 R800, LBR iiwa 14 R820) at a "
        "sample configuration.",
    )
    d.add_argument(
        "--robot",
        choices=ROBOT_MODEL_NAMES,
        default="lwr4",
        help="robot model: lwr4 (KUKA LWR IV+), iiwa7 (LBR iiwa 7 R800), iiwa14 (LBR iiwa 14 "
        "R820) (default: lwr4)",
    )
    d.add_argument(
        "--tool-offset",
        type=float,
        default=0.0,
        metavar="M",
        help="TCP offset along z7 from the wrist centre [m] (default: 0.0)",
    )
    for sp in sub.choices.values():  # --debug also after the command
        sp.add_argument(
            "--debug",
            action="store_true",
            default=argparse.SUPPRESS,
            help="show the full traceback of an error (default: off)",
        )
    return p
