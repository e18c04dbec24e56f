"""Progress of a run: a terminal bar, a callback, or nothing.

A run (:func:`ropewind.sim.closed_loop.run`, :func:`ropewind.rt.runner.run_realtime`) takes
``progress``: False (nothing), True (a ``tqdm`` bar on a terminal) or a callable
``progress(t_s, total_s)`` that is told the simulated time reached [s] and the nominal duration
of the winding [s] (how the report's workers pass progress to their parent, and how a caller
draws its own bar). :func:`progress_bar` turns any of them into one object with tqdm's
``n``, ``total``, ``refresh()`` and ``close()``, so that the loop updates one thing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["CallbackBar", "ProgressCallback", "progress_bar"]

ProgressCallback = Callable[[float, float], None]
"""``progress(t_s, total_s)``: simulated time reached [s] of the nominal duration [s]."""


class CallbackBar:
    """The part of ``tqdm.tqdm`` a run uses (``n``, ``total``, ``refresh``, ``close``),
    reporting ``(n, total)`` to a :data:`ProgressCallback` at each ``refresh`` and ``close``.

    Args:
        callback: called with (t_s, total_s) [s].
        total: the nominal duration [s].
    """

    def __init__(self, callback: ProgressCallback, total: float) -> None:
        self.callback = callback
        self.total = total
        self.n = 0.0

    def refresh(self) -> None:
        self.callback(float(self.n), float(self.total))

    def close(self) -> None:
        self.refresh()


def progress_bar(progress: bool | ProgressCallback, total_s: float, desc: str, unit: str) -> Any:
    """The bar of a run: None for ``progress`` False, a :class:`CallbackBar` for a callable,
    else a ``tqdm`` bar (none when stderr is not a terminal: CI logs, pipes).

    Args:
        progress: False, True or a :data:`ProgressCallback`.
        total_s: the nominal duration of the run [s] (rounded to 0.1 s, the bar's resolution).
        desc: the bar's label.
        unit: the bar's unit ("s sim", "s").
    """
    total = round(total_s, 1)
    if callable(progress):
        return CallbackBar(progress, total)
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, disable=None, desc=desc)
