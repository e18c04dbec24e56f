"""The outcome of a winding run (:class:`SimulationResult`): its logged signals, its
:class:`~ropewind.sim.summary.RunSummary` and the log's metadata; :func:`load_result` reads one
back from a log."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ropewind.sim.log import RunLog, read_log
from ropewind.sim.states import RunStatus
from ropewind.sim.summary import RunSummary

__all__ = ["SimulationResult", "load_result"]


@dataclass
class SimulationResult:
    """The outcome of one winding (simulated in lockstep, or against a robot at the wall clock).

    Attributes:
        signals: logged signals, name -> array (rows,) or (rows, width); see
            :data:`ropewind.sim.task.SIGNALS`.
        summary: the :class:`~ropewind.sim.summary.RunSummary`.
        meta: scenario, frame, version and other header data of the log.
        log_path: the log file, if kept.
    """

    signals: dict[str, np.ndarray]
    summary: RunSummary
    meta: dict[str, Any] = field(default_factory=dict)
    log_path: Path | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.summary, RunSummary):  # a summary's JSON form (a dict)
            self.summary = RunSummary.from_dict(self.summary)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def load_result(path: str | os.PathLike) -> SimulationResult:
    """Load a :class:`SimulationResult` from a log file written by a run. A log that was not
    closed (a killed run) is read up to its last complete row, and its summary says so."""
    log: RunLog = read_log(path)
    summary = dict(log.trailer.get("summary", {}))
    if not log.complete:
        summary.setdefault("status", RunStatus.ABORTED)
        summary.setdefault("abort_reason", "log truncated (the run did not finish)")
    return SimulationResult(log.signals, RunSummary.from_dict(summary), log.meta, Path(path))
