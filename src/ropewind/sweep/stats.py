"""The success rate of a sweep per frame, with its 95 % Wilson score interval.

A run succeeds when it completed and every rod is wound (``status = completed`` and
``wound_all = true`` in ``results.csv``); a run that raised, failed its pre-flight, aborted or
was cut short with ``t_end_s`` (the rope is then not checked) does not.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

__all__ = ["FrameRate", "Z_95", "is_success", "success_rates", "wilson_interval"]

Z_95 = 1.959963984540054
"""The standard normal quantile of a two-sided 95 % interval [-]."""


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927).

    Args:
        successes: runs that succeeded, 0 <= successes <= n.
        n: runs [-].
        z: the normal quantile of the confidence level (default 95 %).

    Returns:
        (low, high) in [0, 1]; (0, 1) for n = 0.
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class FrameRate:
    """The outcome of one frame's runs.

    Attributes:
        frame: "fs" or "pt".
        runs: runs recorded [-].
        successes: runs completed with every rod wound [-].
        errors: runs that raised or failed their pre-flight [-].
        rate: successes / runs [-] (0 for no runs).
        low, high: its 95 % Wilson interval [-].
    """

    frame: str
    runs: int
    successes: int
    errors: int
    rate: float
    low: float
    high: float

    def describe(self) -> str:
        """``fs: 18/20 = 90.0 % (95 % CI 69.9-97.2 %), 1 error``."""
        err = f", {self.errors} error{'s' if self.errors != 1 else ''}" if self.errors else ""
        return (
            f"{self.frame}: {self.successes}/{self.runs} = {100 * self.rate:.1f} % "
            f"(95 % CI {100 * self.low:.1f}-{100 * self.high:.1f} %){err}"
        )


def is_success(row: Mapping[str, str]) -> bool:
    """A ``results.csv`` row of a run that completed with every rod wound."""
    return row.get("status") == "completed" and row.get("wound_all") == "true"


def success_rates(rows: Iterable[Mapping[str, str]], frames: Sequence[str]) -> list[FrameRate]:
    """The success rate of each frame over ``results.csv`` rows.

    Args:
        rows: rows with at least ``frame``, ``status`` and ``wound_all``.
        frames: the frames to report, in this order.
    """
    rows = list(rows)
    out = []
    for fr in frames:
        mine = [r for r in rows if r.get("frame") == fr]
        k = sum(is_success(r) for r in mine)
        errors = sum(r.get("status") in ("error", "preflight_failed") for r in mine)
        lo, hi = wilson_interval(k, len(mine))
        out.append(FrameRate(fr, len(mine), k, errors, k / len(mine) if mine else 0.0, lo, hi))
    return out
