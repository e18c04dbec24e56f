"""The rope check of a simulated (or recorded) winding: did the rope wrap each rod?

Runs :func:`ropewind.winding.rope.check_rope` on a run's spool trajectory with the scenario's
rods, anchor and spool radius. Snags count from the moment the spool motor is on (before, the
rope is slack). Used by the closed loop for ``summary.json`` and by ``ropewind check-rope``.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ropewind.sim.closed_loop import SimulationResult, load_result
from ropewind.sim.scenario import Scenario
from ropewind.winding.rope import RopeCheckResult, check_rope

__all__ = ["check_rope_log", "check_rope_signals"]


def check_rope_signals(
    scenario: Scenario, signals: dict[str, np.ndarray], method: str = "geometric", **options: Any
) -> RopeCheckResult:
    """Check the rope of logged signals (``t``, ``y_t`` = spool centre, ``B`` = spool axis).

    Samples with a non-finite spool axis are dropped; ``options`` go to ``check_rope`` and
    override the scenario's values.
    """
    t = np.asarray(signals["t"], dtype=float).reshape(-1)
    P = np.asarray(signals["y_t"], dtype=float)
    B = np.asarray(signals["B"], dtype=float)
    ok = np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(B), axis=1)
    options.setdefault("spool_radius_m", scenario.rope.spool_radius_m)
    options.setdefault("t_taut_s", scenario.motion.t_spool_on_s)
    return check_rope(
        t[ok], P[ok], B[ok], scenario.rope.anchor, scenario.rods, method=method, **options
    )


def check_rope_log(
    result_or_path: SimulationResult | str | os.PathLike, method: str = "geometric", **options: Any
) -> RopeCheckResult:
    """Check the rope of a simulation log file or a loaded :class:`SimulationResult`; the
    rods, anchor and spool radius come from the scenario stored in the log's header."""
    res = (
        result_or_path
        if isinstance(result_or_path, SimulationResult)
        else load_result(result_or_path)
    )
    sc = Scenario.from_dict(res.meta["scenario"], check_files=False)
    return check_rope_signals(sc, res.signals, method=method, **options)
