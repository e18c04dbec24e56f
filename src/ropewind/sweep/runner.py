"""Running a sweep: every sample x frame on an executor (this process, a local process pool or
Ray: :mod:`ropewind.sweep.executors`), crash-safe and resumable.

:func:`run_sweep` runs each (sample, frame) as :func:`ropewind.sim.closed_loop.simulate` would,
pre-flight included, and writes into the sweep folder::

    DIR/sweep.json                     what was swept: the sweep file's and the scenario's
                                       SHA-256, samples, seed, frames, the columns
    DIR/sweep.toml                     a copy of the sweep file
    DIR/results.csv                    one row per run (RESULT_FIELDS after the varied keys),
                                       appended and flushed as runs finish; sorted by sample
                                       and frame when the sweep is complete
    DIR/runs/<sample>_<frame>/         summary.json (the run's summary), sample.json (its
                                       values), error.txt (the traceback of a run that raised)
    DIR/report.html, DIR/figures/      the sweep's report (:mod:`ropewind.sweep.report`),
                                       written at the end of every call, a resumed one too

A run that raises (a :class:`~ropewind.sim.preflight.PreflightError` included) is recorded with
its error and the sweep goes on. Run again with the same folder, a sweep skips the runs
``results.csv`` holds (a half-written last row of a killed sweep is dropped and rerun); a folder
of a sweep file or scenario with other content is refused. No wall-clock figure goes into
``results.csv``, so a sweep gives the same rows on any number of workers and on any backend.
The rows are written here as the executor hands the outcomes back, whatever the backend; a Ray
worker's files come back with its outcome (:func:`run_sent_back`), since a cluster's node may
not see the sweep folder.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import json
import os
import tempfile
import traceback
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ropewind import __version__
from ropewind.exceptions import InvalidInputError
from ropewind.sim.closed_loop import simulate
from ropewind.sim.preflight import PreflightError
from ropewind.sim.scenario import Scenario
from ropewind.sweep.executors import Executor, SerialExecutor, SweepRunError, make_executor
from ropewind.sweep.report import write_report
from ropewind.sweep.spec import SweepSpec, format_value
from ropewind.sweep.stats import FrameRate, success_rates

__all__ = [
    "RESULT_COLUMNS",
    "RESULT_FIELDS",
    "RunTask",
    "SweepOutcome",
    "SweepRunError",
    "crash_fields",
    "read_results",
    "result_columns",
    "run_one",
    "run_sent_back",
    "run_sweep",
]

#: The figures of a run in ``results.csv``, after ``sample``, ``frame`` and the varied keys.
RESULT_FIELDS = (
    "status",
    "abort_reason",
    "verdict",
    "wound_all",
    "max_path_distance_mm",
    "max_torque_ratio",
    "max_joint_velocity_ratio",
    "min_joint_limit_margin_deg",
    "error",
)
#: The columns of ``results.csv`` around the varied keys (which sit between the two parts).
RESULT_COLUMNS = ("sample", "frame", *RESULT_FIELDS)
#: ``status`` of a run whose pre-flight failed (nothing moved) and of a run that raised.
STATUS_PREFLIGHT, STATUS_ERROR = "preflight_failed", "error"
#: The format of ``sweep.json``.
FORMAT = 1

Progress = Callable[[int, int, str], None]
"""``progress(done, total, text)``: runs done of those this call runs, the last one's line."""


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep, as sent to a worker.

    Attributes:
        sample: the sample's index.
        frame: "fs" or "pt".
        scenario: the sample's scenario.
        values: varied key -> the sample's value.
        t_end_s: stop at this time [s], or None.
        run_dir: the run's folder (created).
    """

    sample: int
    frame: str
    scenario: Scenario
    values: dict[str, Any]
    t_end_s: float | None
    run_dir: Path


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes:
        out_dir: the sweep folder.
        results_path: ``DIR/results.csv``.
        ran: runs this call ran [-].
        skipped: runs already in ``results.csv`` (resumed) [-].
        rows: every row of ``results.csv`` (column -> text), by sample and frame.
        rates: the success rate of each frame over all rows.
    """

    out_dir: Path
    results_path: Path
    ran: int
    skipped: int
    rows: tuple[dict[str, str], ...]
    rates: tuple[FrameRate, ...]


def result_columns(spec: SweepSpec) -> list[str]:
    """The columns of the sweep's ``results.csv``: sample, frame, the varied keys, the figures."""
    return ["sample", "frame", *spec.keys, *RESULT_FIELDS]


# --------------------------------------------------------------------------- one run
def _text(x: Any) -> str:
    """A figure of a summary as a ``results.csv`` cell: empty for None, text on one line."""
    if x is None:
        return ""
    return " ".join(format_value(x).split())


def run_one(task: RunTask) -> dict[str, str]:
    """Run one sample with one frame and write its folder; never raises for a failed run.

    Returns:
        The run's :data:`RESULT_FIELDS` as text (a run that raised: ``status`` ``error`` or
        ``preflight_failed`` and ``error`` its message).
    """
    d = task.run_dir
    d.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "error.txt"):  # of an attempt a killed sweep did not record
        (d / stale).unlink(missing_ok=True)
    (d / "sample.json").write_text(json.dumps(
        {"sample": task.sample, "frame": task.frame, "values": task.values}, indent=2))  # fmt: skip
    log = d / "log.rwlog"
    row = dict.fromkeys(RESULT_FIELDS, "")
    try:
        s = simulate(task.scenario, frame=task.frame, log_path=log, t_end_s=task.t_end_s).summary
        (d / "summary.json").write_text(json.dumps(s.to_dict(), indent=2))
        for k in RESULT_FIELDS[:-1]:
            row[k] = _text(s.get(k))
    except Exception as exc:  # noqa: BLE001 - one run's failure is recorded, the sweep goes on
        row["status"] = STATUS_PREFLIGHT if isinstance(exc, PreflightError) else STATUS_ERROR
        row["error"] = " ".join(f"{type(exc).__name__}: {exc}".split())
        (d / "error.txt").write_text(traceback.format_exc())
    finally:
        log.unlink(missing_ok=True)  # a sweep keeps the summaries, not the logs
    return row


# --------------------------------------------------------------------------- the folder
def read_results(out_dir: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of ``DIR/results.csv`` (column -> text); a half-written last row is left out."""
    path = Path(out_dir) / "results.csv"
    if not path.is_file():
        return []
    text = path.read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return list(csv.DictReader(io.StringIO(text)))


def _prepare(spec: SweepSpec, out: Path, columns: list[str]) -> set[tuple[int, str]]:
    """Create or check the folder; the (sample, frame) pairs already done."""
    meta: dict[str, Any] = {
        "format": FORMAT,
        "sweep_file": None if spec.source_file is None else str(spec.source_file),
        "sweep_sha256": spec.sha256,
        "scenario": spec.scenario_ref,
        "scenario_sha256": spec.scenario_sha256,
        "samples": spec.samples,
        "seed": spec.seed,
        "frames": list(spec.frames),
        "t_end_s": spec.t_end_s,
        "columns": columns,
        "version": __version__,
    }
    meta_path, results = out / "sweep.json", out / "results.csv"
    if not meta_path.is_file():
        if results.exists():
            raise InvalidInputError(
                f"{out} holds a results.csv but no sweep.json: not a sweep folder this version "
                "wrote; give another --out"
            )
        out.mkdir(parents=True, exist_ok=True)
        meta_path.write_text(json.dumps(meta, indent=2))
        if spec.source_file is not None:
            (out / "sweep.toml").write_bytes(spec.source_file.read_bytes())
        return set()
    try:
        old = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInputError(f"{meta_path}: unreadable ({exc}); give another --out") from None
    for key, what in (("sweep_sha256", "sweep file"), ("scenario_sha256", "scenario")):
        if old.get(key) != meta[key]:
            raise InvalidInputError(
                f"{out} holds a sweep whose {what} had other content (SHA-256 "
                f"{str(old.get(key))[:12]}..., now {str(meta[key])[:12]}...): the {what} changed "
                f"since. To resume, restore the {what} as it was ({out / 'sweep.toml'} is the "
                "sweep file's copy); for a new sweep give another --out"
            )
    rows = read_results(out)
    if results.is_file():  # drop a half-written last row, so that new rows start on a line
        text = results.read_text()
        if text and not text.endswith("\n"):
            results.write_text(text[: text.rfind("\n") + 1])
    return {(int(r["sample"]), r["frame"]) for r in rows}


def _sorted_rows(spec: SweepSpec, rows: list[dict[str, str]]) -> list[dict[str, str]]:
    order = {fr: i for i, fr in enumerate(spec.frames)}
    return sorted(rows, key=lambda r: (int(r["sample"]), order.get(r["frame"], 99)))


def _write_sorted(path: Path, columns: list[str], rows: list[dict[str, str]]) -> None:
    """Rewrite ``results.csv`` in sample and frame order (atomically)."""
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


# --------------------------------------------------------------------------- the sweep
def run_sweep(
    spec: SweepSpec,
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    progress: Progress | None = None,
    run_fn: Callable[[RunTask], dict[str, str]] = run_one,
    backend: str = "local",
    ray_address: str | None = None,
) -> SweepOutcome:
    """Run every sample x frame of ``spec`` not yet in ``DIR/results.csv``; write
    ``DIR/report.html``.

    Args:
        spec: the sweep (:func:`ropewind.sweep.spec.load_sweep`).
        out_dir: the sweep folder (created; an existing one is resumed).
        workers: ``local``: worker processes (default: all cores; 1 runs in this process).
            ``ray``: the CPUs of the local Ray instance started (default: all cores), or with
            ``ray_address`` at most this many runs at once.
        progress: called with (runs done, runs to do, the last run's line) after each run.
        run_fn: the function of one run (picklable for workers > 1 and for Ray).
        backend: ``"local"`` (a process pool) or ``"ray"`` (:mod:`ropewind.sweep.ray_backend`).
        ray_address: ``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"`` of a running Ray
            cluster; None: a local Ray instance, started and shut down by this call.

    Returns:
        The :class:`SweepOutcome`.

    Raises:
        InvalidInputError: ``workers`` < 1, the folder holds a sweep of another sweep file
            or scenario content, Ray not installed or not reachable, an address without Ray.
        SweepRunError: a local worker process died (the runs so far are kept: rerun to
            resume). On Ray a dead worker is recorded as the run's error instead.
    """
    out = Path(out_dir)
    columns = result_columns(spec)
    done = _prepare_checked(spec, out, columns, backend, workers, ray_address)
    tasks = [
        RunTask(i, fr, spec.scenarios[i], dict(zip(spec.keys, spec.values[i], strict=True)),
                spec.t_end_s, out / "runs" / f"{i}_{fr}")
        for i in range(spec.samples) for fr in spec.frames if (i, fr) not in done
    ]  # fmt: skip
    if progress is not None:
        progress(0, len(tasks), f"{len(done)} of {spec.runs} runs done before" if done else "")
    results = out / "results.csv"
    if tasks:
        executor = make_executor(backend, workers, ray_address)
        if len(tasks) == 1 and executor.shares_files:
            executor = SerialExecutor()  # no pool to start for one run
        try:
            _run_tasks(executor, tasks, run_fn, columns, results, progress)
        finally:
            executor.close()
    rows = _sorted_rows(spec, read_results(out))
    if len({(r["sample"], r["frame"]) for r in rows}) == spec.runs:
        _write_sorted(results, columns, rows)
    rates = tuple(success_rates(rows, spec.frames))
    write_report(spec, out, rows)
    return SweepOutcome(out, results, len(tasks), len(done), tuple(rows), rates)


def _prepare_checked(spec, out, columns, backend, workers, ray_address):
    """:func:`_prepare` after the arguments that need no folder are checked."""
    if workers is not None and int(workers) < 1:
        raise InvalidInputError(f"workers must be >= 1, got {workers}")
    if backend == "local" and ray_address is not None:
        make_executor(backend, workers, ray_address)  # raises: an address without Ray
    return _prepare(spec, out, columns)


def _run_tasks(executor: Executor, tasks, run_fn, columns, results: Path, progress) -> None:
    """Run ``tasks`` on ``executor``, appending each row to ``results.csv`` as it finishes."""
    fn = run_fn if executor.shares_files else functools.partial(run_sent_back, run_fn)
    new_file = not results.is_file() or results.stat().st_size == 0
    with results.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, columns, lineterminator="\n")
        if new_file:
            writer.writeheader()
            fh.flush()
        outcomes = contextlib.closing(executor.map_unordered(fn, tasks))  # stopped on error
        with outcomes as finished:
            _record_all(finished, writer, fh, len(tasks), executor.shares_files, progress)


def _record_all(finished, writer, fh, total: int, shared: bool, progress) -> None:
    """Append a row to ``results.csv`` for each ``(task, outcome)`` as it arrives."""
    for n, (task, out) in enumerate(finished, 1):
        if isinstance(out, BaseException):
            fields = crash_fields(out)
        else:
            fields = out if shared else _write_sent_files(task.run_dir, *out)
        row = {"sample": str(task.sample), "frame": task.frame, **fields}
        row.update({k: format_value(v) for k, v in task.values.items()})
        writer.writerow(row)
        fh.flush()  # crash-safe: a killed sweep keeps every finished run
        if progress is not None:
            why = fields["abort_reason"] or fields["error"]
            why = f" ({why})" if why else ""
            progress(n, total, f"sample {task.sample} {task.frame}: {fields['status']}{why}"[:80])


def crash_fields(exc: BaseException) -> dict[str, str]:
    """The row of a run whose call raised outside :func:`run_one`'s own handling (a result
    that did not pickle, a Ray worker that died): ``status`` ``error``, ``error`` the
    exception on one line."""
    fields = dict.fromkeys(RESULT_FIELDS, "")
    fields["status"] = STATUS_ERROR
    fields["error"] = " ".join(f"{type(exc).__name__}: {exc}".split())
    return fields


def run_sent_back(
    run_fn: Callable[[RunTask], dict[str, str]], task: RunTask
) -> tuple[dict[str, str], dict[str, bytes]]:
    """``run_fn`` in a scratch folder of the worker's machine, its files sent back: a
    cluster's worker may not see the sweep folder.

    Returns:
        (the run's fields, file name -> content of the files it wrote).
    """
    with tempfile.TemporaryDirectory(prefix="ropewind-run-") as tmp:
        d = Path(tmp) / task.run_dir.name
        d.mkdir()
        fields = run_fn(replace(task, run_dir=d))
        files = {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}
    return fields, files


def _write_sent_files(run_dir: Path, fields: dict[str, str], files: dict[str, bytes]):
    """Write a run's files sent back by :func:`run_sent_back`; its fields."""
    run_dir.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "error.txt"):
        (run_dir / stale).unlink(missing_ok=True)
    for name, data in files.items():
        (run_dir / Path(name).name).write_bytes(data)
    return fields
