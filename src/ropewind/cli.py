"""The ``ropewind`` command line.

Exit codes: 0 success, 1 a run that aborted or a check that failed, 2 bad input. Errors are one
readable paragraph; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from pathlib import Path

import numpy as np

from ropewind import __version__
from ropewind.exceptions import RopewindError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _cmd_demo(args: argparse.Namespace) -> int:
    """FK, IK and dynamics of a sample configuration."""
    from ropewind.robot import lwr4

    robot = lwr4(tool_offset=args.tool_offset)
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    q_back = robot.ik(T, psi, q_ref=q)  # the branch nearest q
    print(f"ropewind {__version__} - KUKA LWR IV+ (tool offset {args.tool_offset:.3f} m)")
    print(f"q [deg]            = {np.degrees(q)}")
    print(f"TCP position [m]   = {T[:3, 3]}")
    print(f"spool axis z7      = {T[:3, 2]}")
    print(f"arm angle psi [deg]= {np.degrees(psi):.4f}")
    print(f"IK(FK(q), psi) [deg] = {np.degrees(q_back)}")
    print(f"IK branches        = {len(robot.ik_all(T, psi))} within the joint limits")
    print(f"|IK(FK(q)) - q|    = {np.max(np.abs(q_back - q)):.2e} rad")
    print(f"gravity g(q) [N m] = {robot.gravity(q)}")
    M = robot.mass_matrix(q)
    print(f"diag M(q) [kg m^2] = {np.diag(M)}")
    print(f"eig M(q) min       = {np.linalg.eigvalsh(M).min():.4e}")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    from ropewind.plotting import save_all
    from ropewind.sim.closed_loop import simulate
    from ropewind.sim.scenario import default_scenario, load_scenario

    sc = load_scenario(args.scenario) if args.scenario else default_scenario()
    if args.plant:
        sc = sc.with_plant(args.plant)
    out = Path(args.out)
    if args.frame == "both":
        frames = ["fs", "pt"]
    else:
        frames = [args.frame] if args.frame else [sc.orientation.frame]
    worst = EXIT_OK
    summaries = {}
    for fr in frames:
        d = out if len(frames) == 1 else out / fr
        d.mkdir(parents=True, exist_ok=True)
        res = simulate(sc, frame=fr, log_path=d / "log.rwlog", progress=not args.no_progress)
        save_all(res, d / "figures", robot=_robot_for(sc), rods=sc.rods)
        (d / "summary.json").write_text(json.dumps(res.summary, indent=2))
        summaries[fr] = res.summary
        s = res.summary
        print(
            f"[{fr}] {s['status']}"
            + (f" ({s['abort_reason']})" if s["status"] != "completed" else "")
            + f": max d {_fmt(s['max_path_distance_mm'], 3)} mm, max orientation error "
            f"{_fmt(s['max_orientation_error_deg'], 1)} deg, max |tau|/tau_max "
            f"{_fmt(s['max_torque_ratio'], 2)}, max |dq|/dq_max "
            f"{_fmt(s['max_joint_velocity_ratio'], 2)}, realtime x{_fmt(s['realtime_factor'], 1)}"
            f"; written to {d}"
        )
        if s["status"] != "completed":
            worst = EXIT_FAILED
    return worst


def _fmt(x, digits: int) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _robot_for(sc):
    from ropewind.robot import lwr4

    return lwr4(tool_offset=sc.robot.tool_offset_m)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ropewind",
        description="Robotic rope winding with a 7-DoF torque-controlled arm (KUKA LWR IV+): "
        "C3 paths from teach-in, spool orientation from the path, path-following control and "
        "closed-loop simulation.",
    )
    p.add_argument("--version", action="version", version=f"ropewind {__version__}")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser("demo", help="print FK, IK and dynamics of a sample configuration")
    d.add_argument(
        "--tool-offset",
        type=float,
        default=0.0,
        metavar="M",
        help="TCP offset along z7 from the wrist centre [m] (default: 0.0)",
    )
    d.set_defaults(func=_cmd_demo)

    s = sub.add_parser(
        "simulate",
        help="simulate a winding in closed loop",
        description="Simulate one winding in closed loop and write the log, the "
        "figures of thesis Fig. 4.9-4.17 and summary.json.",
    )
    s.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="scenario TOML file (default: the shipped three-rod scenario)",
    )
    s.add_argument(
        "--frame",
        choices=["fs", "pt", "both"],
        default=None,
        help="moving frame for the spool orientation: fs (Frenet-Serret), pt "
        "(parallel transport) or both (one sub-folder each); default: the "
        "scenario's",
    )
    s.add_argument(
        "--plant",
        choices=["rigid", "flexible"],
        default=None,
        help="plant model; default: the scenario's (rigid)",
    )
    s.add_argument(
        "--out",
        default="ropewind-out",
        metavar="DIR",
        help="output folder (default: ./ropewind-out)",
    )
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_simulate)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except RopewindError as e:
        if args.debug:
            raise
        kind = "error" if isinstance(e, ValueError) else "run failed"
        print(textwrap.fill(f"ropewind: {kind}: {e}", width=100), file=sys.stderr)
        return EXIT_BAD_INPUT if isinstance(e, ValueError) else EXIT_FAILED
    except KeyboardInterrupt:
        print("ropewind: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
