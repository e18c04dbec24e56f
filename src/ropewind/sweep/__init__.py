"""Robustness sweeps: many seeded variations of one scenario, run on the local cores or on Ray.

A sweep file (TOML, ``docs/sweep.md``) names a scenario, the frames, the number of samples, a
seed and the scenario keys to vary with their distributions (:mod:`ropewind.sweep.spec`). Every
sample x frame is simulated as :func:`ropewind.sim.closed_loop.simulate` would, on an executor
(:mod:`ropewind.sweep.executors`: this process, a process pool, or Ray tasks through
:mod:`ropewind.sweep.ray_backend`), crash-safe and resumable (:mod:`ropewind.sweep.runner`); the
success rate per frame comes with its Wilson interval (:mod:`ropewind.sweep.stats`), the outcome
against each varied key (:mod:`ropewind.sweep.outcomes`) goes into ``DIR/report.html``
(:mod:`ropewind.sweep.report`). The sweep layer sits above ``sim`` and the report; Ray is
imported only for the Ray backend.
"""

from ropewind.sweep.runner import RESULT_COLUMNS, SweepOutcome, read_results, run_sweep
from ropewind.sweep.spec import SweepSpec, Variation, load_sweep, sweep_from_dict
from ropewind.sweep.stats import FrameRate, success_rates, wilson_interval

__all__ = [
    "FrameRate",
    "RESULT_COLUMNS",
    "SweepOutcome",
    "SweepSpec",
    "Variation",
    "load_sweep",
    "read_results",
    "run_sweep",
    "success_rates",
    "sweep_from_dict",
    "wilson_interval",
]
