"""The report's pipeline: every frame simulated (in worker processes where cores allow), the
FS-vs-PT figures, the checks, the page.

:func:`run_report` (``ropewind run``) and :func:`execute_report` (``ropewind execute``) report
their progress through a plain callback ``progress(text, fraction)``: what each frame is doing
("fs: simulating, pt: figures") and the fraction of the whole run done [0, 1]. The workers send
their frame's progress to the parent through a queue, and the parent calls the callback; the
command line turns it into a bar.
"""

from __future__ import annotations

import functools
import json
import multiprocessing
import os
import queue as _queue
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ropewind.exceptions import InvalidInputError, RopewindError
from ropewind.kernel_cache import build, missing
from ropewind.report.comparison import (
    COMPARISON_NAMES,
    comparison_figures,
    rope_inputs,
    split_figures,
)
from ropewind.report.frame import STAGE_FLOORS, simulate_frame
from ropewind.report.html import write_html
from ropewind.report.results import FrameRun, Report
from ropewind.sim.planner import resolve_plan
from ropewind.sim.verdict import check_summary, jsonable
from ropewind.workers import one_thread_per_worker

__all__ = ["FrameRunError", "Progress", "execute_report", "run_report"]

Progress = Callable[[str, float], None]
"""``progress(text, fraction)``: what every frame is doing and the fraction of the run done."""


class FrameRunError(RopewindError, RuntimeError):
    """A frame's worker failed (the message names the frame and the original error)."""


class _Tracker:
    """The progress of every frame (fraction done, stage), summed into the run's: calls
    ``progress`` with "fs: simulating, pt: figures" and the fraction of the run done."""

    def __init__(self, frames: Sequence[str], progress: Progress | None) -> None:
        if progress is not None and not callable(progress):
            raise InvalidInputError(
                f"progress must be a callable progress(text, fraction) or None, got {progress!r} "
                "(the command line draws a bar from the callback)"
            )
        self.progress = progress
        self.done = dict.fromkeys(frames, 0.0)
        self.stage = dict.fromkeys(frames, "starting")

    def update(self, frame: str, stage: str, fraction: float) -> None:
        self.stage[frame] = stage
        self.done[frame] = max(self.done[frame], fraction)

    def emit(self, text: str | None = None) -> None:
        if self.progress is not None:
            text = ", ".join(f"{fr}: {s}" for fr, s in self.stage.items()) if text is None else text
            self.progress(text, sum(self.done.values()) / len(self.done))

    def frame_progress(self, frame: str):
        """A frame's callback (stage, fraction) that updates this tracker and emits."""

        def report(stage: str, fraction: float) -> None:
            self.update(frame, stage, fraction)
            self.emit()

        return report


def run_report(
    scenario,
    out_dir,
    *,
    frames: Sequence[str] = ("fs", "pt"),
    t_end_s: float | None = None,
    jobs: int | None = None,
    progress: Progress | None = None,
    animation_frames: int = 30,
    on_message: Callable[[str], None] | None = None,
) -> Report:
    """Simulate the scenario with each frame and write the report folder (``ropewind.report``).

    Args:
        scenario: the scenario.
        out_dir: the report folder (created).
        frames: the moving frames to compare.
        t_end_s: stop every simulation at this time [s] (quick checks); None: full runs.
        jobs: worker processes; default min(len(frames), os.cpu_count()). 1 runs in-process.
        progress: called with (what each frame is doing, fraction of the run done), or None.
        animation_frames: frames of each arm animation (0: none).
        on_message: called with short status lines, or None.

    Returns:
        The :class:`Report`.
    """
    t0 = time.perf_counter()
    frames = list(frames)
    scenario = resolve_plan(scenario, frames)  # plan = "rods": planned and proved for all frames
    tracker = _Tracker(frames, progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n_jobs = jobs if jobs is not None else min(len(frames), os.cpu_count() or 1)
    n_jobs = max(1, min(int(n_jobs), len(frames)))
    runs: dict[str, FrameRun] = {}
    if n_jobs == 1:
        for fr in frames:
            runs[fr] = simulate_frame(
                scenario,
                fr,
                out / fr,
                t_end_s,
                progress=tracker.frame_progress(fr) if progress is not None else None,
                animation_frames=animation_frames,
            )
        if on_message:
            on_message("writing the report")
        tracker.emit("comparison figures")
        comparison = comparison_figures(scenario.robot, rope_inputs(runs), out / "figures", None)
    else:
        runs, comparison = _run_parallel(
            scenario, frames, out, t_end_s, n_jobs, tracker, animation_frames
        )
    summary_path = out / "summary.json"
    summary_path.write_text(
        json.dumps({fr: jsonable(r.summary) for fr, r in runs.items()}, indent=2)
    )
    return _finish_report(scenario, out, runs, comparison, t_end_s, t0, n_jobs)


def _finish_report(scenario, out: Path, runs: dict[str, FrameRun], comparison, t_end_s, t0: float,
                   n_jobs: int = 1) -> Report:  # fmt: skip
    """Check every run's summary against the limits and write DIR/report.html."""
    truncated = any(
        r.summary.get("truncated", t_end_s is not None) for r in runs.values()
    )  # fmt: skip
    rep = Report(
        out_dir=out,
        html_path=out / "report.html",
        summary_path=out / "summary.json",
        runs=runs,
        checks={fr: check_summary(r.summary) for fr, r in runs.items()},
        elapsed_s=time.perf_counter() - t0,
        truncated=truncated,
        comparison=comparison,
    )
    write_html(rep, scenario, n_jobs=n_jobs)
    return rep


def execute_report(
    scenario,
    robot: str,
    out_dir,
    *,
    frame: str | None = None,
    t_end_s: float | None = None,
    progress: Progress | None = None,
    animation_frames: int = 30,
) -> Report:
    """Run the winding against ``robot`` at the wall clock (``ropewind execute``) and write
    the folder: DIR/log.rwlog, DIR/summary.json (the run's summary with the timing keys of
    :func:`ropewind.rt.runner.timing_summary`), DIR/figures/ (with ``timing.png``, the
    cycle-time histogram), DIR/report.html.

    Args:
        scenario: the scenario.
        robot: ``udp://HOST:PORT`` or ``sim`` (:func:`ropewind.rt.execute.connect`).
        out_dir: the folder (created).
        frame: "fs" or "pt" (default: the scenario's).
        t_end_s: stop at this robot time [s], or None for the whole winding.
        progress: called with (what the frame is doing, fraction done), or None.
        animation_frames: frames of the arm animation (0: none).
    """
    from ropewind.rt.execute import execute

    t0 = time.perf_counter()
    out = Path(out_dir)
    fr = frame or scenario.orientation.frame
    scenario = resolve_plan(scenario, (fr,))
    tracker = _Tracker([fr], progress)
    run = simulate_frame(
        scenario, fr, out, t_end_s,
        progress=tracker.frame_progress(fr) if progress is not None else None,
        animation_frames=animation_frames, simulate_fn=functools.partial(execute, robot=robot),
    )  # fmt: skip
    runs = {fr: run}
    comparison = comparison_figures(scenario.robot, rope_inputs(runs),
                                    out / "figures", None)  # fmt: skip
    return _finish_report(scenario, out, runs, comparison, t_end_s, t0)


# --------------------------------------------------------------------------- worker processes
_PROGRESS_QUEUE = None
"""In a worker process: the queue to the parent (set by :func:`_init_worker`)."""


def _init_worker(q) -> None:
    """Pool initializer: the queue the worker's progress goes to."""
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = q
    os.environ.setdefault("MPLBACKEND", "Agg")


def _send(frame: str, stage: str, fraction: float) -> None:
    """A worker's progress callback: (frame, stage, fraction) to the parent's queue."""
    if _PROGRESS_QUEUE is not None:
        try:
            _PROGRESS_QUEUE.put_nowait((frame, stage, float(fraction)))
        except Exception:  # noqa: BLE001 - progress is cosmetic
            pass


def _simulate_frame_in_worker(scenario, frame: str, out_dir, t_end_s, report_progress: bool,
                              animation_frames: int) -> FrameRun:  # fmt: skip
    """:func:`simulate_frame` in a worker process: its progress to the parent's queue;
    ropewind errors cross the process boundary as single-message errors (some carry
    structured fields that pickle cannot rebuild)."""
    try:
        return simulate_frame(
            scenario, frame, out_dir, t_end_s,
            progress=functools.partial(_send, frame) if report_progress else None,
            animation_frames=animation_frames,
        )  # fmt: skip
    except RopewindError as e:
        msg = f"[{frame}] {e}"
        if isinstance(e, ValueError):
            raise InvalidInputError(msg) from None
        raise FrameRunError(msg) from None


def _drain(q, tracker: _Tracker, timeout: float) -> None:
    """Pass the workers' progress messages on to ``tracker`` (waiting up to ``timeout`` [s]
    for the first)."""
    try:
        msg = q.get(timeout=timeout) if timeout > 0 else q.get_nowait()
    except _queue.Empty:
        return
    while True:
        tracker.update(*msg)
        try:
            msg = q.get_nowait()
        except _queue.Empty:
            break
    tracker.emit()


def _run_parallel(scenario, frames, out, t_end_s, n_jobs, tracker: _Tracker, animation_frames):
    """Every frame in a worker process, then the FS-vs-PT figures split over the workers."""
    ctx = multiprocessing.get_context("spawn")
    q = ctx.Queue()
    runs: dict[str, FrameRun] = {}
    todo = missing()  # kernels not yet in the cache (a first run): compiled once, split
    with ProcessPoolExecutor(
        max_workers=n_jobs, mp_context=ctx, initializer=_init_worker, initargs=(q,)
    ) as pool:
        with one_thread_per_worker():  # spawned children inherit this environment
            if todo:
                tracker.emit(f"compiling {len(todo)} kernels (first run; cached after)")
                with tempfile.TemporaryDirectory() as claims:
                    for f in [pool.submit(build, claims) for _ in range(n_jobs)]:
                        f.result()  # all of them before any frame: none compiles another's
            futures = {
                fr: pool.submit(
                    _simulate_frame_in_worker,
                    scenario,
                    fr,
                    out / fr,
                    t_end_s,
                    tracker.progress is not None,
                    animation_frames,
                )
                for fr in frames
            }
        while not all(f.done() for f in futures.values()):
            _drain(q, tracker, 0.25)
        _drain(q, tracker, 0.0)
        for fr, f in futures.items():
            runs[fr] = f.result()  # re-raises a worker's exception
            tracker.update(fr, "done", STAGE_FLOORS["done"])
        tracker.emit()
        tracker.emit("comparison figures")
        inputs = rope_inputs(runs)
        robot_cfg = scenario.robot
        parts = [
            pool.submit(comparison_figures, robot_cfg, inputs, out / "figures", g)
            for g in split_figures(n_jobs)
        ]
        comparison: dict[str, Path] = {}
        for part in parts:
            comparison.update(part.result())
        order = [*COMPARISON_NAMES, "rope_wrap"]
        comparison = {k: comparison[k] for k in order if k in comparison}
    return runs, comparison
