"""The ``ropewind`` command line.

Exit codes: 0 success, 1 a run that aborted or a check that failed (a rod not wound included),
2 bad input, 3 incomplete (a run cut short with ``--t-end``, or a log that ends early, whose
checks so far passed: the rope was not checked). Errors are one readable paragraph; ``--debug``
shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ropewind import __version__
from ropewind.cli_parser import build_parser
from ropewind.exceptions import InvalidInputError, RopewindError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INCOMPLETE = 0, 1, 2, 3


# --------------------------------------------------------------------------- demo
def _cmd_demo(args: argparse.Namespace) -> int:
    """FK, IK and dynamics of a sample configuration of the chosen robot model."""
    from ropewind.robot import robot_model

    robot = robot_model(args.robot, tool_offset=args.tool_offset)
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0])
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    T = robot.fk(q)
    psi = robot.arm_angle(q)
    q_back = robot.ik(T, psi, q_ref=q)  # the branch nearest q
    print(f"ropewind {__version__} - {robot.params.name} (tool offset {args.tool_offset:.3f} m)")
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
def _load_scenario(path: str | None, plant: str | None = None, frames=None):
    """The scenario of a command; a ``plan = "rods"`` path is planned and proved for the
    ``frames`` that will run (``ropewind.sim.planner``; a refusal is bad input, exit 2)."""
    from ropewind.sim.planner import resolve_plan
    from ropewind.sim.scenario import default_scenario, load_scenario

    sc = load_scenario(path) if path else default_scenario()
    if plant:
        sc = sc.with_plant(plant)
    if sc.path.plan is not None:
        runs = frames or (sc.orientation.frame,)
        n = len(sc.rods)
        print(f"planning the path from {n} rod{'s' if n != 1 else ''} "
              f"({', '.join(runs).upper()}) ...", flush=True)  # fmt: skip
        sc = resolve_plan(sc, runs)
    return sc


def _robot_for(sc):
    from ropewind.sim.setup import robot_for

    return robot_for(sc)


def _fmt(x, digits: int) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _summary_line(fr: str, s: Mapping[str, Any]) -> str:
    return (
        f"[{fr}] {s['status']}"
        + (f" ({s['abort_reason']})" if s["status"] != "completed" else "")
        + f": max d {_fmt(s.get('max_path_distance_mm'), 3)} mm, max orientation error "
        f"{_fmt(s.get('max_orientation_error_deg'), 1)} deg, max |tau|/tau_max "
        f"{_fmt(s.get('max_torque_ratio'), 2)}, max |dq|/dq_max "
        f"{_fmt(s.get('max_joint_velocity_ratio'), 2)}, final theta "
        f"{_fmt(s.get('final_theta'), 4)}, realtime x{_fmt(s.get('realtime_factor'), 1)}"
    )


@contextlib.contextmanager
def _progress_bar(desc: str, off: bool):
    """A progress bar on stderr (only on a terminal, and not with ``--no-progress``) for the
    report's ``progress(text, fraction)`` callback; yields the callback, or None without a
    bar."""
    from tqdm import tqdm

    bar = tqdm(total=100.0, desc=desc, unit="%", disable=True if off else None,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}{postfix}")  # fmt: skip

    def show(text: str, fraction: float) -> None:
        bar.n = 100.0 * fraction
        bar.set_postfix_str(text, refresh=False)
        bar.refresh()

    try:
        yield None if bar.disable else show
    finally:
        bar.close()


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


def _print_verdict(fr: str, s: Mapping[str, Any]) -> str:
    """Print a run's failed checks (rods with their reasons) and its verdict line; returns
    the verdict (:func:`ropewind.sim.verdict.check_summary`, as the summary's ``verdict``)."""
    from ropewind.sim.verdict import check_summary, verdict_headline, verdict_of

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

    if args.frame == "both":
        frames = ["fs", "pt"]
    else:
        frames = [args.frame] if args.frame else None
    sc = _load_scenario(args.scenario, args.plant, frames)
    frames = frames or [sc.orientation.frame]
    out = Path(args.out)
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
        (d / "summary.json").write_text(json.dumps(res.summary.to_dict(), indent=2))
        print(_summary_line(fr, res.summary) + f"; written to {d}")
        verdicts.append(_print_verdict(fr, res.summary))
    return _exit_for(verdicts)


# --------------------------------------------------------------------------- run (report)
def _cmd_run(args: argparse.Namespace) -> int:
    from ropewind.report import run_report

    sc = _load_scenario(args.scenario, args.plant, ("fs", "pt"))
    out = Path(args.out)
    with _progress_bar("ropewind run", args.no_progress) as progress:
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
def _cmd_plan(args: argparse.Namespace) -> int:
    """Print and draw the plan of a path (:func:`ropewind.sim.plan.plan_path`)."""
    from ropewind.plotting import fig_plan, save_figure
    from ropewind.sim.plan import Unreachable, plan_path, plan_rods_path
    from ropewind.sim.scenario import load_scenario

    if args.csv.lower().endswith(".toml"):  # a scenario: its path is planned from its rods
        if args.scenario:
            raise InvalidInputError("give either SCENARIO.toml or --scenario, not both")
        sc = load_scenario(args.csv)
        if sc.path.plan is None:
            raise InvalidInputError(
                f'{args.csv}: [path] has {sc.path.source}, not plan = "rods"; plan a '
                "teach-in or points CSV with: ropewind plan FILE.csv --scenario SCENARIO.toml"
            )
        frames = (args.frame,) if args.frame else (sc.orientation.frame,)
        plan = plan_rods_path(sc, frames, n_arrows=args.arrows)
        sc = plan.scenario
        points_name = "points.csv"
    else:
        sc = _load_scenario(args.scenario)
        if args.frame:
            sc = sc.with_frame(args.frame)
        plan = plan_path(args.csv, sc, tolerance_m=args.tolerance, n_arrows=args.arrows)
        points_name = "plan_points.csv"
    pts, curve, ss, idx, fr = plan.points, plan.curve, plan.traversal.spool, plan.arrows, plan.frame
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"ropewind plan {plan.source}")  # a path is never wrapped
    print(f"  {plan.how}")
    print(
        f"spline: C3 quartic through {len(pts)} points, length {curve.length:.4f} m, "
        f"{plan.traversal_time_s:.1f} s at v_max = {sc.motion.v_max_m_s} m/s"
    )
    if plan.rods_plan is not None:
        _print_rods_plan(plan.rods_plan)
    _print_points(pts, points_name)
    np.savetxt(out / points_name, pts, delimiter=",", header="x,y,z", comments="", fmt="%.6f")
    _print_spool_vectors(plan)
    r = plan.reach
    if isinstance(r, Unreachable):
        k, theta, pos = r.sample_index, r.theta, r.position
        where = "" if k is None else f" at sample {k} of {r.samples} (theta = {theta:.4f}"
        where += "" if pos is None else f", position [{pos[0]:.4f}, {pos[1]:.4f}, {pos[2]:.4f}] m"
        where += ")" if k is not None else ""
        print(textwrap.fill(f"reachability: UNREACHABLE{where}: {r.reason}", width=100))
    else:
        print(
            f"reachability: reachable along the whole path ({plan.reference_samples} samples): "
            f"arm angle psi = {r.arm_angle_deg:.0f} deg, min joint-limit margin "
            f"{r.min_joint_limit_margin_deg:.1f} deg (joints 1-6)"
        )
        print(
            "  min margin per joint [deg]: "
            + "  ".join(f"q{i + 1} {m:.1f}" for i, m in enumerate(r.per_joint_min_margin_deg))
        )
        print(f"pre-flight: {'all checks pass' if r.preflight.ok else 'FAILED'}")
        for c in r.preflight.checks:
            mark = "pass" if c.passed else ("FAIL" if c.blocking else "warn")
            print(f"  {mark}  {c.name}: {c.detail}")
    fig = fig_plan(
        pts,
        curve(np.linspace(0.0, 1.0, 2000)),
        ss.position[idx],
        ss.spool_axis[idx],
        ss.spool_axis_desired[idx],
        rods=sc.rods,
        unreachable_at=r.position if isinstance(r, Unreachable) else None,
        title=f"{plan.source.name}: {len(pts)} points, spline {curve.length:.3f} m, "
        f"{fr.upper()} spool vectors" + ("" if plan.reachable else " - UNREACHABLE (x)"),
    )
    png = save_figure(fig, out / "plan.png", 110)
    (out / "plan.json").write_text(json.dumps(plan.to_dict(), indent=2))
    print(f"written: {png}, {out / points_name}, {out / 'plan.json'}")
    return EXIT_OK if plan.ok else EXIT_FAILED


def _print_spool_vectors(plan) -> None:
    """The table of spool vectors B and B_d at (at most 12 of) the plan's arrow samples."""
    sc, ss, idx = plan.scenario, plan.traversal.spool, plan.arrows
    n_steps, n_show = ss.theta.size, idx.size
    print(
        f"spool vectors ({plan.frame.upper()} frame, inclination "
        f"{sc.orientation.inclination_deg:g} deg, "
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


def _print_rods_plan(rp) -> None:
    """The planner's table: per rod direction, height, loop radius, wrap and clearance."""
    print("plan per rod (wrap: the taut-rope tracker along the planned traversal):")
    print("  rod        dir  height [m]  loop R [m]  loop turns  wrap [deg]  margin [deg]"
          "  clearance [mm]")  # fmt: skip
    for r in rp.rods:
        print(f"  {r.name:<10} {r.direction:<4} {r.height_m:10.3f}  {r.loop_radius_m:10.3f}  "
              f"{r.loop_turns:10.2f}  {r.predicted_wrap_deg:10.0f}  {r.margin_deg:+12.0f}  "
              f"{r.clearance_mm:14.1f}")  # fmt: skip
    print(f"  spool to the table {rp.table_clearance_mm:.0f} mm, to the robot's base "
          f"{rp.base_clearance_mm:.0f} mm")  # fmt: skip


def _print_points(pts: np.ndarray, name: str = "plan_points.csv", head: int = 8) -> None:
    n = len(pts)
    print(f"path points [m] ({n}; all in {name}):")
    print("      #      x        y        z")
    show = range(n) if n <= 2 * head + 2 else [*range(head), None, *range(n - head, n)]
    for i in show:
        if i is None:
            print(f"    ... {n - 2 * head} more ...")
            continue
        x, y, z = pts[i]
        print(f"  {i:5d} {x:8.4f} {y:8.4f} {z:8.4f}")


# --------------------------------------------------------------------------- check-rope
def _cmd_check_rope(args: argparse.Namespace) -> int:
    """The rope check of a saved log."""
    from ropewind.exceptions import InvalidInputError
    from ropewind.sim.rope_check import check_rope_log_file
    from ropewind.sim.summary import RodSummary
    from ropewind.sim.verdict import every_rod_wound, rope_checks, verdict_headline, verdict_of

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
    rods = [RodSummary.from_dict(r) for r in summary.get("rods", [])]
    err = summary.get("rope_error")
    checks = rope_checks(rods, err, summary["valid"], truncated=not chk.whole_run)
    verdict = verdict_of(checks)
    summary["verdict"] = verdict
    summary["wound_all"] = every_rod_wound(rods, err, summary["valid"]) and chk.whole_run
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
        if gates and res is not None:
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


# --------------------------------------------------------------------------- sweep
def _cmd_sweep(args: argparse.Namespace) -> int:
    """Every sample x frame of a sweep file on the local cores or Ray (:mod:`ropewind.sweep`)."""
    from tqdm import tqdm

    from ropewind.sweep import load_sweep, run_sweep

    if args.ray_address is not None and args.backend != "ray":
        raise InvalidInputError(
            f"--ray-address {args.ray_address} is given without --backend ray: add "
            "--backend ray to run on that Ray cluster, or drop --ray-address"
        )
    spec = load_sweep(args.sweep)
    print(f"sweep {args.sweep}: {spec.samples} samples x {len(spec.frames)} frames "
          f"({', '.join(spec.frames)}) of {spec.scenario.name}, varying {', '.join(spec.keys)}; "
          f"into {args.out}", flush=True)  # fmt: skip
    off = True if args.no_progress else None  # None: a bar only on a terminal
    bars: list[Any] = []  # the bar, made at the first call, which knows the runs to do

    def show(done: int, total: int, text: str) -> None:
        if not bars:
            bars.append(tqdm(total=total, desc="ropewind sweep", unit="run", disable=off))
        bars[0].set_postfix_str(text, refresh=False)
        bars[0].update(done - bars[0].n)

    try:
        res = run_sweep(spec, args.out, workers=args.workers, progress=show,
                        backend=args.backend, ray_address=args.ray_address)  # fmt: skip
    finally:
        for bar in bars:
            bar.close()
    print(f"ran {res.ran} runs, skipped {res.skipped} already in {res.results_path}")
    print("success rate (completed, every rod wound), 95 % Wilson interval:")
    for rate in res.rates:
        print(f"  {rate.describe()}")
    print(f"report: {Path(args.out) / 'report.html'}")
    return EXIT_OK


# --------------------------------------------------------------------------- real time
def _cmd_execute(args: argparse.Namespace) -> int:
    from ropewind.report import execute_report
    from ropewind.rt.protocol import parse_robot_url

    parse_robot_url(args.robot)  # a bad address is bad input before anything is built
    sc = _load_scenario(args.scenario, args.plant, (args.frame,) if args.frame else None)
    out = Path(args.out)
    with _progress_bar(
        f"execute {args.frame or sc.orientation.frame}", args.no_progress
    ) as progress:
        rep = execute_report(
            sc,
            args.robot,
            out,
            frame=args.frame,
            t_end_s=args.t_end,
            progress=progress,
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

    sc = _load_scenario(args.scenario, args.plant, (args.frame,) if args.frame else None)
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


_COMMANDS = {
    "run": _cmd_run,
    "simulate": _cmd_simulate,
    "plan": _cmd_plan,
    "execute": _cmd_execute,
    "sim-server": _cmd_sim_server,
    "sweep": _cmd_sweep,
    "check-rope": _cmd_check_rope,
    "view": _cmd_view,
    "demo": _cmd_demo,
}
"""The function of each command (``args.command``, :func:`ropewind.cli_parser.build_parser`)."""


def _paragraph(text: str) -> str:
    return textwrap.fill(" ".join(str(text).split()), width=100)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: 0 for --help/--version, 2 for a usage error
        return int(e.code or 0)
    func = _COMMANDS.get(getattr(args, "command", None) or "")
    if func is None:
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return int(func(args))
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
