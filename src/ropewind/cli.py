"""The ``ropewind`` command line.

Exit codes: 0 success, 1 a run that aborted or a check that failed (a rod not wound included),
2 bad input, 3 incomplete (a run cut short with ``--t-end``, or a log that ends early, whose
checks so far passed: the rope was not checked). Errors are one readable paragraph; ``--debug``
shows the traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from pathlib import Path

import numpy as np

from ropewind import __version__
from ropewind.exceptions import RopewindError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INCOMPLETE = 0, 1, 2, 3

_EPILOG = """\
commands:
  run       simulate FS and PT side by side and write a report folder (report.html, ...)
  simulate  simulate one winding (or both frames) and write log, figures, summary.json
  plan      check a teach-in or points CSV before any simulation: points, spline, spool
            vectors and reachability
  execute   run a winding against a robot at 1 kHz (udp://HOST:PORT or sim): log, figures,
            summary.json with timing statistics, report.html
  sim-server  the simulated robot as a separate process, over UDP (docs/protocol.md)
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


def _port(text: str) -> int:
    try:
        p = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 0 < p < 65536:
        raise argparse.ArgumentTypeError(f"must lie in 1..65535, got {p}")
    return p


def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


# --------------------------------------------------------------------------- demo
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


# --------------------------------------------------------------------------- scenario helpers
def _load_scenario(path: str | None, plant: str | None = None):
    from ropewind.sim.scenario import default_scenario, load_scenario

    sc = load_scenario(path) if path else default_scenario()
    if plant:
        sc = sc.with_plant(plant)
    return sc


def _robot_for(sc):
    from ropewind.sim.setup import robot_for

    return robot_for(sc)


def _fmt(x, digits: int) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _summary_line(fr: str, s: dict) -> str:
    return (
        f"[{fr}] {s['status']}"
        + (f" ({s['abort_reason']})" if s["status"] != "completed" else "")
        + f": max d {_fmt(s.get('max_path_distance_mm'), 3)} mm, max orientation error "
        f"{_fmt(s.get('max_orientation_error_deg'), 1)} deg, max |tau|/tau_max "
        f"{_fmt(s.get('max_torque_ratio'), 2)}, max |dq|/dq_max "
        f"{_fmt(s.get('max_joint_velocity_ratio'), 2)}, final theta "
        f"{_fmt(s.get('final_theta'), 4)}, realtime x{_fmt(s.get('realtime_factor'), 1)}"
    )


# --------------------------------------------------------------------------- verdicts
_EXIT_FOR_VERDICT = {"PASS": EXIT_OK, "FAIL": EXIT_FAILED, "INCOMPLETE": EXIT_INCOMPLETE}


def _exit_for(verdicts) -> int:
    """The exit code of a command's verdicts: 1 if one failed, else 3 if one is incomplete,
    else 0."""
    codes = {_EXIT_FOR_VERDICT[v] for v in verdicts}
    for code in (EXIT_FAILED, EXIT_INCOMPLETE):
        if code in codes:
            return code
    return EXIT_OK


def _print_verdict(fr: str, s: dict) -> str:
    """Print a run's failed checks (rods with their reasons) and its verdict line; returns
    the verdict (:func:`ropewind.report.check_summary`, as the summary's ``verdict``)."""
    from ropewind.report import check_summary, verdict_headline, verdict_of

    checks = check_summary(s)
    verdict = verdict_of(checks)
    for c in checks:
        if c.passed is False:
            print(f"[{fr}] check failed: {c.describe()}")
    t_end = s.get("duration_s") if s.get("truncated") and s.get("status") == "completed" else None
    print(f"[{fr}] {verdict_headline(verdict, checks, t_end)}")
    return verdict


# --------------------------------------------------------------------------- simulate
def _cmd_simulate(args: argparse.Namespace) -> int:
    from ropewind.plotting import save_all
    from ropewind.sim.closed_loop import simulate

    sc = _load_scenario(args.scenario, args.plant)
    out = Path(args.out)
    if args.frame == "both":
        frames = ["fs", "pt"]
    else:
        frames = [args.frame] if args.frame else [sc.orientation.frame]
    verdicts = []
    for fr in frames:
        d = out if len(frames) == 1 else out / fr
        d.mkdir(parents=True, exist_ok=True)
        res = simulate(
            sc,
            frame=fr,
            log_path=d / "log.rwlog",
            progress=not args.no_progress and sys.stderr.isatty(),
            t_end_s=args.t_end,
        )
        save_all(res, d / "figures", robot=_robot_for(sc), rods=sc.rods)
        (d / "summary.json").write_text(json.dumps(res.summary, indent=2))
        print(_summary_line(fr, res.summary) + f"; written to {d}")
        verdicts.append(_print_verdict(fr, res.summary))
    return _exit_for(verdicts)


# --------------------------------------------------------------------------- run (report)
def _cmd_run(args: argparse.Namespace) -> int:
    from ropewind.report import run_report

    sc = _load_scenario(args.scenario, args.plant)
    out = Path(args.out)
    progress = None if not args.no_progress else False
    rep = run_report(
        sc,
        out,
        t_end_s=args.t_end,
        jobs=args.jobs,
        progress=progress,
        animation_frames=args.animation_frames,
    )
    for fr, r in rep.runs.items():
        print(_summary_line(fr, r.summary))
    for line in rep.problems():
        print(f"check failed: {line}")
    print(f"{rep.headline}; {rep.elapsed_s:.1f} s; report: {rep.html_path}")
    return _exit_for([rep.verdict])


def _fmt_gate(v) -> str:
    """A gate's value or limit: numbers to 4 digits, ranges as [a, b], warnings by name."""
    if isinstance(v, dict):
        return ", ".join(f"{k} {_fmt_gate(x)}" for k, x in v.items()) or "none"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt_gate(x) for x in v) + "]"
    return _fmt_value(v)


def _fmt_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


# --------------------------------------------------------------------------- plan
def _csv_kind(path: Path) -> str:
    """'teach' (header t,x,y,z) or 'points' (header x,y,z), from the first data line."""
    from ropewind.exceptions import InvalidInputError

    try:
        with path.open(encoding="utf-8") as fh:
            for raw in fh:
                line = raw.strip()
                if not line or line.startswith("#"):
                    continue
                header = line.replace(" ", "").lower()
                if header == "t,x,y,z":
                    return "teach"
                if header == "x,y,z":
                    return "points"
                raise InvalidInputError(
                    f"{path}: unknown CSV header {line!r}; expected 't,x,y,z' (a teach-in "
                    "recording: time [s] and TCP position [m]) or 'x,y,z' (path points [m])"
                )
    except FileNotFoundError:
        raise InvalidInputError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read the file: {exc}") from None
    raise InvalidInputError(f"{path}: the file is empty; expected a header t,x,y,z or x,y,z")


def _cmd_plan(args: argparse.Namespace) -> int:
    from ropewind.exceptions import UnreachableError
    from ropewind.path import QuarticSpline
    from ropewind.path import teach as teach_mod
    from ropewind.plotting import _save, fig_plan
    from ropewind.sim.setup import REFERENCE_SAMPLES, plan_reference, plan_traversal

    src = Path(args.csv)
    kind = _csv_kind(src)
    sc = _load_scenario(args.scenario)
    if args.frame:
        sc = sc.with_frame(args.frame)
    tol = args.tolerance if args.tolerance is not None else sc.path.select_tolerance_m
    if kind == "teach":
        rec = teach_mod.load_teach_csv(src)
        sel = teach_mod.select_points(rec, tolerance=tol)
        pts = np.asarray(sel.points)
        how = (
            f"teach-in recording: {rec.n_samples} samples over {rec.duration:.1f} s at "
            f"{rec.sample_rate:.0f} Hz -> {len(pts)} points selected (tolerance {tol * 1e3:.1f} "
            f"mm, spline within {sel.max_deviation * 1e3:.2f} mm of the smoothed recording)"
        )
    else:
        pts = teach_mod.load_points_csv(src)
        how = f"points file: {len(pts)} points"
    curve = QuarticSpline(pts)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fr = sc.orientation.frame
    print(f"ropewind plan {src}")  # a path is never wrapped
    print(f"  {how}")
    print(
        f"spline: C3 quartic through {len(pts)} points, length {curve.length:.4f} m, "
        f"{curve.length / sc.motion.v_max_m_s:.1f} s at v_max = {sc.motion.v_max_m_s} m/s"
    )
    _print_points(pts)
    np.savetxt(out / "plan_points.csv", pts, delimiter=",", header="x,y,z", comments="", fmt="%.6f")

    # Spool vectors as the controller will see them: stepped at dt along the planned traversal
    # (the timing matters for FS and for the rope model of the rope-plane law).
    traversal = plan_traversal(sc, curve)
    ss = traversal.spool
    n_steps = ss.theta.size
    n_show = args.arrows
    idx = np.linspace(0, n_steps - 1, n_show).astype(int)
    print(
        f"spool vectors ({fr.upper()} frame, inclination {sc.orientation.inclination_deg:g} deg, "
        f"{'rope-plane law' if sc.orientation.rope_plane else 'thesis law'})"
        f" at {n_show} of {n_steps} samples:"
    )
    print("   theta |   x [m]    y [m]    z [m] |   B_x    B_y    B_z |  Bd_x   Bd_y   Bd_z")
    rows = idx if n_show <= 12 else idx[np.linspace(0, n_show - 1, 12).astype(int)]
    for k in rows:
        p, b, bd = ss.position[k], ss.spool_axis[k], ss.spool_axis_desired[k]
        print(
            f"  {ss.theta[k]:6.4f} | {p[0]:7.4f}  {p[1]:7.4f}  {p[2]:7.4f} | "
            f"{b[0]:5.2f}  {b[1]:5.2f}  {b[2]:5.2f} | {bd[0]:5.2f}  {bd[1]:5.2f}  {bd[2]:5.2f}"
        )

    robot = _robot_for(sc)
    reach: dict = {"reachable": True}
    unreachable_at = None
    try:
        ref = plan_reference(sc, robot, curve, traversal)
    except UnreachableError as e:
        k = e.point_index
        theta = None if k is None else k / (REFERENCE_SAMPLES - 1)
        pos = None if e.position is None else np.asarray(e.position)
        if pos is None and theta is not None:
            pos = curve(theta)
        unreachable_at = pos
        reach = {
            "reachable": False,
            "sample_index": k,
            "samples": REFERENCE_SAMPLES,
            "theta": theta,
            "position_m": None if pos is None else pos.tolist(),
            "reason": e.reason,
        }
        where = "" if k is None else f" at sample {k} of {REFERENCE_SAMPLES} (theta = {theta:.4f}"
        where += "" if pos is None else f", position [{pos[0]:.4f}, {pos[1]:.4f}, {pos[2]:.4f}] m"
        where += ")" if k is not None else ""
        print(textwrap.fill(f"reachability: UNREACHABLE{where}: {e.reason}", width=100))
    else:
        margin = np.minimum(ref.q - robot.q_min, robot.q_max - ref.q)
        per_joint = np.degrees(margin.min(axis=0))
        reach.update(
            arm_angle_deg=float(np.degrees(ref.psi)),
            min_joint_limit_margin_deg=float(np.degrees(ref.min_margin_rad)),
            per_joint_min_margin_deg=per_joint.tolist(),
        )
        print(
            f"reachability: reachable along the whole path ({REFERENCE_SAMPLES} samples): arm "
            f"angle psi = {np.degrees(ref.psi):.0f} deg, min joint-limit margin "
            f"{np.degrees(ref.min_margin_rad):.1f} deg (joints 1-6)"
        )
        print(
            "  min margin per joint [deg]: "
            + "  ".join(f"q{i + 1} {m:.1f}" for i, m in enumerate(per_joint))
        )
        from ropewind.sim.preflight import check_plan

        pre = check_plan(sc, robot, curve, ref, traversal)
        reach["preflight"] = pre.to_dict()
        print(f"pre-flight: {'all checks pass' if pre.ok else 'FAILED'}")
        for c in pre.checks:
            mark = "pass" if c.passed else ("FAIL" if c.blocking else "warn")
            print(f"  {mark}  {c.name}: {c.detail}")
    fig = fig_plan(
        pts,
        curve(np.linspace(0.0, 1.0, 2000)),
        ss.position[idx],
        ss.spool_axis[idx],
        ss.spool_axis_desired[idx],
        rods=sc.rods,
        unreachable_at=unreachable_at,
        title=f"{src.name}: {len(pts)} points, spline {curve.length:.3f} m, "
        f"{fr.upper()} spool vectors" + ("" if reach["reachable"] else " - UNREACHABLE (x)"),
    )
    png = _save(fig, out / "plan.png", 110)
    summary = {
        "file": str(src),
        "kind": kind,
        "frame": fr,
        "n_points": len(pts),
        "path_length_m": float(curve.length),
        **reach,
    }
    (out / "plan.json").write_text(json.dumps(summary, indent=2))
    print(f"written: {png}, {out / 'plan_points.csv'}, {out / 'plan.json'}")
    ok = reach["reachable"] and reach.get("preflight", {"ok": True})["ok"]
    return EXIT_OK if ok else EXIT_FAILED


def _print_points(pts: np.ndarray, head: int = 8) -> None:
    n = len(pts)
    print(f"selected points [m] ({n}; all in plan_points.csv):")
    print("      #      x        y        z")
    show = range(n) if n <= 2 * head + 2 else [*range(head), None, *range(n - head, n)]
    for i in show:
        if i is None:
            print(f"    ... {n - 2 * head} more ...")
            continue
        x, y, z = pts[i]
        print(f"  {i:5d} {x:8.4f} {y:8.4f} {z:8.4f}")


# --------------------------------------------------------------------------- view
def _cmd_check_rope(args: argparse.Namespace) -> int:
    """The rope check of a saved log."""
    from ropewind.exceptions import InvalidInputError
    from ropewind.report import rope_checks, verdict_headline, verdict_of
    from ropewind.sim.rope_check import check_rope_log_file

    if args.render and args.method != "mujoco":
        raise InvalidInputError("--render draws the MuJoCo rope: use it with --method mujoco")
    times = None
    if args.render_times:
        try:
            times = [float(x) for x in args.render_times.split(",")]
        except ValueError:
            raise InvalidInputError(
                f"--render-times must be comma-separated times in s, got {args.render_times!r}"
            ) from None
    chk = check_rope_log_file(args.log, method=args.method)
    res = chk.result
    summary = chk.summary()
    summary["method"] = res.method if res is not None else args.method
    summary["valid"] = bool(res.valid) if res is not None else False
    # A log that does not hold the whole winding (killed, or cut short with --t-end) is not
    # judged: the rope checks are n/a and the verdict INCOMPLETE.
    checks = rope_checks(summary, truncated=not chk.whole_run)
    verdict = verdict_of(checks)
    summary["verdict"] = verdict
    summary["wound_all"] = bool(res is not None and res.all_wound and chk.whole_run)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"rope check ({summary['method']}) of {args.log}")
        where = (
            "no rows"
            if chk.rows == 0
            else f"{chk.rows} rows, t = {chk.t_first_s:.3f} to {chk.t_last_s:.3f} s"
        )
        if not chk.complete:
            print(
                textwrap.fill(
                    f"log incomplete (no trailer: the run was killed or crashed); read only its "
                    f"valid prefix: {where}. Not a verdict on the winding: the rope is checked "
                    "up to there only.",
                    width=100,
                    initial_indent="  ",
                    subsequent_indent="  ",
                )
            )
        elif chk.truncated:
            print(
                f"  the run was cut short with --t-end ({where}): the rope is checked up to there"
            )
        for rod in summary["rods"]:
            head = (
                f"  rod {rod['name']}: {rod['wrap_deg']:7.1f} deg of "
                f"{360.0 * rod['turns_required']:.0f} required"
            )
            if not chk.whole_run:
                print(f"{head} so far: not checked (the log ends at t = {chk.t_last_s:.1f} s)")
            elif rod["wound"]:
                print(f"{head}: wound")
            else:
                print(f"{head}: NOT wound: " + "; ".join(rod.get("reasons") or ["not wound"]))
        snags = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in summary["snag_intervals"]) or "none"
        print(f"  snags: {snags}")
        gates = res.gates if res is not None else {}
        for name, g in gates.items():  # the physics check's acceptance gates
            mark = "pass" if g.get("passed") else "FAIL"
            print(f"  gate {name}: {_fmt_gate(g.get('value'))} (limit {_fmt_gate(g.get('limit'))})"
                  f": {mark}")  # fmt: skip
        if gates:
            print("  physics result " + ("valid" if res.valid else "INVALID: do not use it"))
        if chk.whole_run:
            line = verdict_headline(verdict, checks)
        elif not chk.complete:
            line = (
                f"INCOMPLETE: the log ends at t = {chk.t_last_s:.1f} s (valid prefix only): "
                "the rope was not checked"
                if chk.rows
                else "INCOMPLETE: the log holds no rows: the rope was not checked"
            )
        else:
            line = (
                f"INCOMPLETE: the run was cut short at t = {chk.t_last_s:.1f} s (--t-end): "
                "the rope was not checked"
            )
        print(f"  verdict: {line}")
    if args.render:
        from ropewind.winding.rope_mujoco import render_mujoco

        if res is None:
            raise InvalidInputError(f"{args.log}: too few rows to render ({chk.rows})")
        if times is None:
            t_end = float(np.asarray(res.t)[-1])
            times = [t_end * f for f in (0.25, 0.5, 0.75, 1.0)]
        paths = render_mujoco(res, times, args.render, animation=args.animation)
        print(f"  rendered: {', '.join(str(p) for p in paths)}")
    return _exit_for([verdict])


# --------------------------------------------------------------------------- real time
def _cmd_execute(args: argparse.Namespace) -> int:
    from ropewind.report import execute_report
    from ropewind.rt.protocol import parse_robot_url

    parse_robot_url(args.robot)  # a bad address is bad input before anything is built
    sc = _load_scenario(args.scenario, args.plant)
    out = Path(args.out)
    rep = execute_report(
        sc,
        args.robot,
        out,
        frame=args.frame,
        t_end_s=args.t_end,
        progress=None if not args.no_progress else False,
        animation_frames=args.animation_frames,
    )
    ((fr, run),) = rep.runs.items()
    s = run.summary
    print(_summary_line(fr, s))
    if "cycles" in s:  # at least one cycle ran
        print(
            f"[{fr}] {s.get('cycles')} cycles, {s.get('deadline_misses')} deadline misses "
            f"({100 * (s.get('deadline_miss_ratio') or 0.0):.3f} %), cycle p99 "
            f"{_fmt(s.get('cycle_us_p99'), 1)} us, round trip p99 "
            f"{_fmt(s.get('rtt_us_p99'), 1)} us, {s.get('packets_lost')} packets lost"
        )
    verdict = _print_verdict(fr, s)
    print(f"report: {rep.html_path}")
    if "cycles" not in s:  # not one cycle ran
        return EXIT_FAILED
    return _exit_for([verdict])


def _cmd_sim_server(args: argparse.Namespace) -> int:
    import signal
    import threading

    from ropewind.rt.server import SimServer
    from ropewind.sim.setup import build_setup

    sc = _load_scenario(args.scenario, args.plant)
    if args.frame:
        sc = sc.with_frame(args.frame)
    srv = SimServer(
        build_setup(sc), host=args.host, port=args.port, watchdog_s=args.watchdog_ms * 1e-3,
        log_path=args.log, busy_poll=args.busy_poll, spin_s=args.spin_us * 1e-6,
    )  # fmt: skip
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())

    def ready(host: str, port: int) -> None:
        print(f"ropewind sim-server: {sc.name} on udp://{host}:{port} (Ctrl-C to stop)",
              flush=True)  # fmt: skip

    c = srv.serve(stop=stop, duration_s=args.duration, on_ready=ready)
    print(
        f"ropewind sim-server: {c.cycles} periods, {c.commands} commands, {c.missed} missed, "
        f"{c.rejected} rejected (malformed {c.malformed}, stale {c.stale}, out of order "
        f"{c.out_of_order}, foreign {c.foreign}, non-finite {c.non_finite}), "
        f"{c.watchdog_events} watchdog events",
        flush=True,
    )
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    from ropewind.viewer import scene_from_log, serve

    scene = scene_from_log(args.log, rate_hz=args.rate)

    def ready(url: str) -> None:
        print(f"ropewind view: {scene.title} at {url} (Ctrl-C to stop)", flush=True)

    import signal

    def _stop(signum, frame):  # SIGTERM ends the view like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _stop)
    serve(
        scene,
        port=args.port,
        open_browser=not args.no_browser,
        duration_s=args.duration,
        ready=ready,
    )
    return EXIT_OK


# --------------------------------------------------------------------------- parser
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
        description="Robotic rope winding with a 7-DoF torque-controlled arm (KUKA LWR IV+): "
        "C3 paths from teach-in, spool orientation from the path, path-following control and "
        "closed-loop simulation.",
        epilog=_EPILOG,
        formatter_class=_Formatter,
    )
    p.add_argument("--version", action="version", version=f"ropewind {__version__}")
    p.add_argument(
        "--debug", action="store_true", help="show the full traceback of an error (default: off)"
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser(
        "run",
        help="simulate FS and PT side by side and write a report folder",
        formatter_class=_Formatter,
        description="Simulate the scenario with both moving frames, Frenet-Serret (FS) and "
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
    r.add_argument(
        "--out",
        default="ropewind-out",
        metavar="DIR",
        help="report folder, created (default: ./ropewind-out)",
    )
    r.add_argument(
        "--jobs",
        type=_jobs,
        default=None,
        metavar="N",
        help="worker processes, 1 = sequential in this process (default: min(2, number of CPU "
        "cores))",
    )
    _add_animation_frames(r)
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser(
        "simulate",
        help="simulate a winding in closed loop",
        formatter_class=_Formatter,
        description="Simulate one winding in closed loop and write the log (log.rwlog, format: "
        "docs/log_format.md), the figures of thesis Fig. 4.9-4.17, 4.25, 4.26 (figures/*.png) "
        "and summary.json (with the verdict: 'verdict', 'wound_all', 'checks'). Exit code 0 "
        "if every run completed, every check passed and every rod is wound; 1 if a run aborted "
        "or a check failed (a rod not wound included); 2 for bad input; 3 if cut short with "
        "--t-end (incomplete: the checks that ran passed, the rope was not checked).",
    )
    _add_scenario_args(s)
    s.add_argument(
        "--frame",
        choices=["fs", "pt", "both"],
        default=None,
        help="moving frame for the spool orientation: fs (Frenet-Serret), pt "
        "(parallel transport) or both (one sub-folder each); default: the scenario's",
    )
    s.add_argument(
        "--out",
        default="ropewind-out",
        metavar="DIR",
        help="output folder, created (default: ./ropewind-out)",
    )
    s.set_defaults(func=_cmd_simulate)

    ex = sub.add_parser(
        "execute",
        help="run a winding against a robot at 1 kHz",
        formatter_class=_Formatter,
        description="Run the winding against a robot at the wall clock, 1 kHz: the same "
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
    ex.add_argument(
        "--frame",
        choices=["fs", "pt"],
        default=None,
        help="moving frame for the spool orientation (default: the scenario's)",
    )
    ex.add_argument(
        "--out",
        default="ropewind-execute",
        metavar="DIR",
        help="output folder, created (default: ./ropewind-execute)",
    )
    _add_animation_frames(ex)
    ex.set_defaults(func=_cmd_execute)

    sv = sub.add_parser(
        "sim-server",
        help="serve the simulated robot over UDP",
        formatter_class=_Formatter,
        description="Serve the scenario's simulated cell (arm, spool motor, rope, faults) as "
        "a robot over UDP at 1 kHz (protocol: docs/protocol.md), one client at a time. It "
        "steps when the command for its newest state arrives, by itself with the last "
        "command when a command is late, and falls back to damped gravity compensation "
        "(holding the arm) when commands stop for --watchdog-ms. Malformed, stale and "
        "out-of-order packets are dropped and counted. Binds to loopback unless --host names "
        "another address. Stops on Ctrl-C or SIGTERM.",
    )
    _add_scenario_file_args(sv)
    sv.add_argument(
        "--frame",
        choices=["fs", "pt"],
        default=None,
        help="frame of the scenario's initial configuration (clients normally reset it) "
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
    sv.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        metavar="S",
        help="stop after this long [s] (default: until Ctrl-C or SIGTERM)",
    )
    sv.set_defaults(func=_cmd_sim_server)

    pl = sub.add_parser(
        "plan",
        help="check a teach-in or points CSV before any simulation",
        formatter_class=_Formatter,
        description="Check a path before any simulation. The CSV kind is detected by its "
        "header: 't,x,y,z' is a teach-in recording [s, m] (points are selected from it, thesis "
        "§4.4), 'x,y,z' are path points [m]. Builds the C3 quartic spline, computes the spool "
        "vectors B (frame) and B_d (desired, §4.5.3) along it, and plans the joint reference "
        "by analytic IK along the whole path (reachability within the joint limits). Prints a "
        "table and writes DIR/plan.png (path, selected points, spool vectors), "
        "DIR/plan_points.csv and DIR/plan.json. Exit code 0 if reachable, 1 if not, 2 for bad "
        "input.",
    )
    pl.add_argument("csv", metavar="TEACH.csv|POINTS.csv", help="teach-in or points CSV file")
    pl.add_argument(
        "--frame",
        choices=["fs", "pt"],
        default=None,
        help="moving frame of the spool vectors: fs (Frenet-Serret) or pt (parallel "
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
    pl.add_argument(
        "--out",
        default="ropewind-plan",
        metavar="DIR",
        help="output folder, created (default: ./ropewind-plan)",
    )
    pl.set_defaults(func=_cmd_plan)

    v = sub.add_parser(
        "view",
        help="interactive 3D view of a log in the browser",
        formatter_class=_Formatter,
        description="Open an interactive 3D view of a run in the browser (viser): the arm "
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
    v.add_argument(
        "--duration",
        type=_positive_float,
        default=None,
        metavar="S",
        help="stop the server after this many seconds [s] (default: run until Ctrl-C)",
    )
    v.set_defaults(func=_cmd_view)

    cr = sub.add_parser(
        "check-rope",
        help="did the rope wind? the rope check of a saved log, rod by rod",
        formatter_class=_Formatter,
        description="Run the rope check on a saved log: per rod the final wrap angle [deg], "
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
    cr.set_defaults(func=_cmd_check_rope)

    d = sub.add_parser(
        "demo",
        help="print FK, IK and dynamics of a sample configuration",
        formatter_class=_Formatter,
        description="Print forward and inverse kinematics and the dynamics (gravity, mass "
        "matrix) of the KUKA LWR IV+ at a sample configuration.",
    )
    d.add_argument(
        "--tool-offset",
        type=float,
        default=0.0,
        metavar="M",
        help="TCP offset along z7 from the wrist centre [m] (default: 0.0)",
    )
    d.set_defaults(func=_cmd_demo)
    for sp in sub.choices.values():  # --debug also after the command
        sp.add_argument(
            "--debug",
            action="store_true",
            default=argparse.SUPPRESS,
            help="show the full traceback of an error (default: off)",
        )
    return p


def _paragraph(text: str) -> str:
    return textwrap.fill(" ".join(str(text).split()), width=100)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: 0 for --help/--version, 2 for a usage error
        return int(e.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except RopewindError as e:
        if args.debug:
            raise
        kind = "error" if isinstance(e, ValueError) else "run failed"
        print(_paragraph(f"ropewind: {kind}: {e}"), file=sys.stderr)
        return EXIT_BAD_INPUT if isinstance(e, ValueError) else EXIT_FAILED
    except KeyboardInterrupt:
        print("ropewind: interrupted", file=sys.stderr)
        return EXIT_FAILED
    except OSError as e:  # a file that cannot be written, a port in use, ...
        if args.debug:
            raise
        print(_paragraph(f"ropewind: error: {e}"), file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - a bug: one paragraph, traceback with --debug
        if args.debug:
            raise
        print(
            _paragraph(
                f"ropewind: internal error: {type(e).__name__}: {e}. This is a bug in ropewind; "
                "run again with --debug for the traceback and report it."
            ),
            file=sys.stderr,
        )
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
