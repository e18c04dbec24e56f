"""What a sweep's rows say: the outcome against each varied key, the key that separates success
from failure most, the worst runs and the abort reasons (the data of ``DIR/report.html``).

Each varied key gets one number per run, its *value*:

* ``uniform`` and ``normal`` keys: the number drawn; binned into up to :data:`MAX_BINS` bins of
  (nearly) equal counts, sample order kept for ties;
* ``jitter_m`` keys (vectors): the offset norm ‖value − the scenario's own point‖ [m], binned
  the same way;
* ``choice`` and ``grid`` keys: one bin per value (its text in ``results.csv``), with the value's
  position in the list as the number of a scatter.

Per key and frame, the success rate of each bin with its 95 % Wilson interval
(:func:`ropewind.sweep.stats.wilson_interval`, success as :func:`~ropewind.sweep.stats.is_success`
says), and these statistics [-]:

* ``spread``: the largest difference of two bins' success rates (max − min over the bins that
  hold runs): 0 when the key does not matter (or every run failed), 1 when one bin always
  wins and another always fails. With few runs per bin it is noisy;
* ``separation``, the number the keys are ranked by, in [0, 1]: for a number (or offset norm)
  ``|2 AUC − 1|`` (Somers' D), where AUC is the probability that a success's value exceeds a
  failure's (ties count one half; the Mann–Whitney U over successes × failures): 1 when one
  threshold on the key splits the successes from the failures, about 0 when the key does not
  matter; it uses every run rather than the bins. For a choice key: its ``spread``. 0 when
  every run of the frame succeeded or every one failed;
* ``rho``: Spearman's rank correlation between the value and the run's max path distance
  (``max_path_distance_mm``; runs without one are left out; None for choice keys and for
  fewer than 3 runs): it still ranks keys when every run fails (e.g. truncated sweeps).

The key that separates most is the one of the largest ``separation`` over the frames, ties
broken by ``|rho|``.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ropewind.sweep.spec import SweepSpec, format_value
from ropewind.sweep.stats import is_success, wilson_interval

__all__ = [
    "CHOICE",
    "MAX_BINS",
    "NUMERIC",
    "NOT_WOUND",
    "OFFSET",
    "Bin",
    "KeyOutcome",
    "WorstRun",
    "abort_counts",
    "key_outcomes",
    "path_distance",
    "run_link",
    "separating_key",
    "somers_d",
    "worst_runs",
]

#: Bins of a numeric key (fewer when the frame has fewer than 2 runs per bin) [-].
MAX_BINS = 5
#: Kinds of a key's value.
NUMERIC, OFFSET, CHOICE = "numeric", "offset norm", "choice"


@dataclass(frozen=True)
class Bin:
    """The runs of one frame whose key value falls in one bin.

    Attributes:
        label: the bin as text (``[4.0, 5.2]`` or a choice's value).
        lo, hi: the smallest and largest value in the bin (the position for a choice).
        runs, successes: runs and successes in the bin [-].
        rate, low, high: successes / runs and its 95 % Wilson interval [-].
    """

    label: str
    lo: float
    hi: float
    runs: int
    successes: int
    rate: float
    low: float
    high: float


@dataclass(frozen=True)
class KeyOutcome:
    """The outcome of one frame's runs against one varied key.

    Attributes:
        key: the varied key.
        frame: "fs" or "pt".
        kind: :data:`NUMERIC`, :data:`OFFSET` or :data:`CHOICE`.
        x: each run's value (in the frame's row order) [key's unit; m for an offset norm].
        distance_mm: each run's max path distance (NaN if it has none) [mm].
        success: each run's success.
        bins: the binned success rates.
        spread: max − min of the bins' success rates [-].
        separation: Somers' D of the value against success (a number), the spread (a
            choice) [-].
        rho: Spearman's rank correlation of x and the distance, or None [-].
    """

    key: str
    frame: str
    kind: str
    x: tuple[float, ...]
    distance_mm: tuple[float, ...]
    success: tuple[bool, ...]
    bins: tuple[Bin, ...]
    spread: float
    separation: float
    rho: float | None


@dataclass(frozen=True)
class WorstRun:
    """A run among the worst: its row and the file its link points to (relative to DIR)."""

    row: Mapping[str, str]
    link: str | None


def path_distance(row: Mapping[str, str]) -> float:
    """A row's ``max_path_distance_mm`` [mm], NaN when it has none."""
    try:
        return float(row.get("max_path_distance_mm") or "nan")
    except ValueError:
        return math.nan


def _values(spec: SweepSpec, key: str, rows: Sequence[Mapping[str, str]]):
    """(kind, the runs' numbers, the choice labels in order or None)."""
    var = next(v for v in spec.vary if v.key == key)
    texts = [r[key] for r in rows]
    if var.distribution in ("choice", "grid"):
        labels = [format_value(p) for p in var.params]
        return CHOICE, [float(labels.index(t)) if t in labels else math.nan for t in texts], labels
    if var.distribution == "jitter_m":
        p0 = np.asarray(spec.base_value(key), dtype=float)
        x = [float(np.linalg.norm(np.asarray(json.loads(t), dtype=float) - p0)) for t in texts]
        return OFFSET, x, None
    return NUMERIC, [float(t) for t in texts], None


def _bin(label: str, lo: float, hi: float, ok: Sequence[bool]) -> Bin:
    k, n = sum(ok), len(ok)
    low, high = wilson_interval(k, n)
    return Bin(label, lo, hi, n, k, k / n if n else 0.0, low, high)


def _numeric_bins(x: Sequence[float], ok: Sequence[bool]) -> list[Bin]:
    order = sorted(range(len(x)), key=lambda i: x[i])
    nb = max(1, min(MAX_BINS, len(x) // 2))
    bins = []
    for part in np.array_split(np.asarray(order, dtype=int), nb):
        if len(part):
            lo, hi = x[part[0]], x[part[-1]]
            bins.append(_bin(f"[{lo:.4g}, {hi:.4g}]", lo, hi, [ok[i] for i in part]))
    return bins


def _spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rho of the pairs with a finite y (average ranks for ties); None below 3."""
    pairs = [(a, b) for a, b in zip(x, y, strict=True) if math.isfinite(a) and math.isfinite(b)]
    if len(pairs) < 3:
        return None

    def ranks(v):
        v = np.asarray(v, dtype=float)
        order = np.argsort(v, kind="stable")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for val in np.unique(v):  # ties: the mean rank
            r[v == val] = r[v == val].mean()
        return r

    rx, ry = ranks([p[0] for p in pairs]), ranks([p[1] for p in pairs])
    if rx.std() == 0 or ry.std() == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def somers_d(x: Sequence[float], success: Sequence[bool]) -> float:
    """``|2 AUC − 1|`` of the values of the successes against those of the failures: AUC the
    probability that a success's value is larger than a failure's, ties one half [-]; 0 when
    either group is empty."""
    xs = np.asarray([a for a, ok in zip(x, success, strict=True) if ok], dtype=float)
    xf = np.asarray([a for a, ok in zip(x, success, strict=True) if not ok], dtype=float)
    if not len(xs) or not len(xf):
        return 0.0
    diff = xs[:, None] - xf[None, :]
    auc = (np.count_nonzero(diff > 0) + 0.5 * np.count_nonzero(diff == 0)) / diff.size
    return float(abs(2.0 * auc - 1.0))


def key_outcomes(spec: SweepSpec, rows: Sequence[Mapping[str, str]]) -> list[KeyOutcome]:
    """The outcome against each varied key, per frame (keys in the file's order, then frames).

    Args:
        spec: the sweep.
        rows: ``results.csv`` rows (:func:`ropewind.sweep.runner.read_results`).
    """
    out = []
    for key in spec.keys:
        for fr in spec.frames:
            mine = [r for r in rows if r.get("frame") == fr]
            kind, x, labels = _values(spec, key, mine)
            ok = [is_success(r) for r in mine]
            dist = [path_distance(r) for r in mine]
            if kind == CHOICE:
                bins = [_bin(lab, j, j, [o for o, v in zip(ok, x, strict=True) if v == j])
                        for j, lab in enumerate(labels)]  # fmt: skip
                rho = None
            else:
                bins, rho = _numeric_bins(x, ok), _spearman(x, dist)
            rates = [b.rate for b in bins if b.runs]
            spread = max(rates) - min(rates) if rates else 0.0
            sep = spread if kind == CHOICE else somers_d(x, ok)
            out.append(KeyOutcome(key, fr, kind, tuple(x), tuple(dist), tuple(ok), tuple(bins),
                                  spread, sep, rho))  # fmt: skip
    return out


def separating_key(outcomes: Sequence[KeyOutcome]) -> KeyOutcome | None:
    """The key (and frame) of the largest ``separation``, ties broken by the largest
    ``|rho|``."""
    if not outcomes:
        return None
    return max(outcomes, key=lambda o: (o.separation, abs(o.rho) if o.rho is not None else -1))


def run_link(out_dir: Path, row: Mapping[str, str]) -> str | None:
    """The run's file to link (relative to the sweep folder): its ``summary.json``, or its
    ``error.txt`` or ``sample.json`` when it has none; None when the folder holds none."""
    d = f"runs/{row['sample']}_{row['frame']}"
    for name in ("summary.json", "error.txt", "sample.json"):
        if (out_dir / d / name).is_file():
            return f"{d}/{name}"
    return None


def worst_runs(out_dir: Path, rows: Sequence[Mapping[str, str]], n: int = 10) -> list[WorstRun]:
    """The ``n`` worst runs: failures first (those without a path distance, i.e. errors, before
    the others), then by the largest max path distance."""

    def badness(r):
        d = path_distance(r)
        return (is_success(r), 0 if math.isnan(d) else 1, -d if not math.isnan(d) else 0.0)

    ranked = sorted(rows, key=lambda r: (badness(r), int(r["sample"]), r["frame"]))
    return [WorstRun(r, run_link(out_dir, r)) for r in ranked[:n]]


NOT_WOUND = "completed, a rod not wound"
"""The failure of a run that completed but did not wind every rod (a short wrap, a snag)."""


def abort_counts(rows: Sequence[Mapping[str, str]], frames: Sequence[str]) -> dict[str, Counter]:
    """Per frame, how often each way a run failed happened: the kind of its ``abort_reason``
    (the check's name before the first ``:``, e.g. ``path_distance``: the figures after it
    differ from run to run), its status for a run that raised (``error``,
    ``preflight_failed``), or ``completed, a rod not wound``."""
    out: dict[str, Counter] = {}
    for fr in frames:
        c: Counter = Counter()
        for r in rows:
            if r.get("frame") != fr:
                continue
            if r.get("abort_reason"):
                c[r["abort_reason"].split(":", 1)[0].strip()] += 1
            elif r.get("status") in ("error", "preflight_failed"):
                c[r["status"]] += 1
            elif r.get("status") == "completed" and r.get("wound_all") == "false":
                c[NOT_WOUND] += 1
        out[fr] = c
    return out
