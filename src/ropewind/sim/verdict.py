"""The verdict of a run: the pass/fail limits and the checks that apply them to a summary.

The one definition of whether a winding passed, used by the closed loop (the summary's
``verdict``, ``wound_all``, ``checks``), the report (its banner and table) and the command line
(its last line and exit code). The limits are the named constants below (:data:`LIMITS`) and the
rope check of every rod (:func:`rope_checks`). :func:`check_summary` applies them to one
summary, :func:`summary_verdict` gives the summary's verdict keys, :func:`verdict_headline` the
verdict in one line.

The functions are pure and read a :class:`~ropewind.sim.summary.RunSummary`'s attributes
(``status``, ``max_path_distance_mm``, ``rods``, ``truncated``, ...; ``docs/simulation.md``); a
summary's JSON form (loaded from ``summary.json``) is read into one first. This module sits in
``sim``: the run's lifecycle writes the verdict into every summary.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ropewind.sim.summary import RodSummary, RunSummary, jsonable

__all__ = [
    "MAX_PATH_DISTANCE_MM",
    "MAX_TORQUE_RATIO",
    "MAX_JOINT_VELOCITY_RATIO",
    "MIN_JOINT_LIMIT_MARGIN_DEG",
    "MIN_FINAL_THETA",
    "REQUIRED_STATUS",
    "LIMITS",
    "ROPE_RULE",
    "VERDICT_PASS",
    "VERDICT_FAIL",
    "VERDICT_INCOMPLETE",
    "Limit",
    "Check",
    "as_run_summary",
    "check_summary",
    "rope_checks",
    "verdict_of",
    "summary_verdict",
    "every_rod_wound",
    "verdict_headline",
    "jsonable",
]

# --------------------------------------------------------------------------- limits
MAX_PATH_DISTANCE_MM = 1.0
"""Largest distance of the TCP to the path during the traversal [mm] (pass if ≤)."""
MAX_TORQUE_RATIO = 1.0
"""Largest max_i |τ_i| / τ_max,i over the run [-] (pass if ≤)."""
MAX_JOINT_VELOCITY_RATIO = 1.0
"""Largest max_i |q̇_i| / q̇_max,i over the run [-] (pass if ≤)."""
MIN_JOINT_LIMIT_MARGIN_DEG = 0.0
"""The smallest distance of any joint to its limits must exceed this [deg] (pass if >)."""
MIN_FINAL_THETA = 0.999
"""The path parameter ϑ* at the end of the run [-] (pass if ≥): the path was traversed."""
REQUIRED_STATUS = "completed"
"""The run must end with this status (not aborted)."""


@dataclass(frozen=True)
class Limit:
    """A pass/fail limit on one summary key.

    Attributes:
        key: the summary key (``rope.<rod>`` for the rope check of a rod).
        label: what is checked, in words.
        op: "<=", ">=", ">", "==" or "wound" (the rope check's rule, :data:`ROPE_RULE`).
        value: the limit.
        unit: unit of the value ("" for none).
        needs_full_run: not applicable to a run truncated with ``t_end_s``.
        rule: the limit in words when more than the value decides (the rope); "" otherwise.
    """

    key: str
    label: str
    op: str
    value: Any
    unit: str = ""
    needs_full_run: bool = False
    rule: str = ""

    @property
    def text(self) -> str:
        if self.rule:
            return self.rule
        v = self.value if isinstance(self.value, str) else f"{self.value:g}"
        return f"{self.op} {v}" + (f" {self.unit}" if self.unit else "")


LIMITS: tuple[Limit, ...] = (
    Limit("status", "run status", "==", REQUIRED_STATUS),
    Limit(
        "max_path_distance_mm",
        "path distance during traversal",
        "<=",
        MAX_PATH_DISTANCE_MM,
        "mm",
    ),
    Limit("max_torque_ratio", "max |τᵢ|/τ_max,i", "<=", MAX_TORQUE_RATIO),
    Limit("max_joint_velocity_ratio", "max |q̇ᵢ|/q̇_max,i", "<=", MAX_JOINT_VELOCITY_RATIO),
    Limit(
        "min_joint_limit_margin_deg",
        "min joint-limit margin",
        ">",
        MIN_JOINT_LIMIT_MARGIN_DEG,
        "deg",
    ),
    Limit("final_theta", "final ϑ*", ">=", MIN_FINAL_THETA, needs_full_run=True),
)
"""The limits on summary values; the rope adds one check per rod (:func:`rope_checks`)."""

ROPE_RULE = "wound: final wrap ≥ 360° × turns − tolerance, kept once reached, no snag"
"""The rope check of a rod (``ropewind.winding.rope.check_rope``, geometric model)."""

VERDICT_PASS, VERDICT_FAIL, VERDICT_INCOMPLETE = "PASS", "FAIL", "INCOMPLETE"
"""The verdict of a run: every check passed; a check failed; none failed but some were not
applicable (a run cut short with ``t_end_s``: the rope and the final ϑ* are not checked)."""


@dataclass(frozen=True)
class Check:
    """One limit applied to one summary.

    Attributes:
        limit: the limit.
        value: the summary value (None if missing).
        passed: True / False, or None when not applicable (truncated run, no traversal).
        note: why it failed (the rope: the rod's reasons) or why it is not applicable, or "".
    """

    limit: Limit
    value: Any
    passed: bool | None
    note: str = ""

    @property
    def verdict(self) -> str:
        return {True: "pass", False: "FAIL", None: "n/a"}[self.passed]

    @property
    def is_rope(self) -> bool:
        return self.limit.op == "wound"

    def to_dict(self) -> dict[str, Any]:
        """``{name, key, value, limit, passed, note}`` (JSON-ready) for ``summary["checks"]``."""
        return {
            "name": self.limit.label,
            "key": self.limit.key,
            "value": jsonable(self.value),
            "limit": self.limit.text,
            "passed": self.passed,
            "note": self.note,
        }

    def describe(self) -> str:
        """One line: what was checked, the value, the limit, the verdict and the note."""
        if self.is_rope:
            name = self.limit.key.split(".", 1)[-1]
            head = f"rope on rod {name}" if self.limit.key.startswith("rope.") else "rope"
            if self.passed is None:
                return f"{head}: not checked ({self.note})"
            state = "wound" if self.passed else "NOT wound"
            w = "" if self.value is None else f" ({_fmt_num(self.value)} deg)"
            return f"{head}{w}: {state}" + (f": {self.note}" if self.note else "")
        line = f"{self.limit.label} = {_fmt_num(self.value)} (limit {self.limit.text})"
        if self.passed is None:
            return f"{line}: n/a" + (f" ({self.note})" if self.note else "")
        return f"{line}: {self.verdict}" + (f" ({self.note})" if self.note else "")


def _fmt_num(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "–" if v is None else str(v)


def as_run_summary(summary: RunSummary | Mapping[str, Any]) -> RunSummary:
    """``summary`` as a :class:`RunSummary` (its JSON form is read with ``from_dict``)."""
    return summary if isinstance(summary, RunSummary) else RunSummary.from_dict(summary)


def check_summary(
    summary: RunSummary | Mapping[str, Any], truncated: bool | None = None
) -> list[Check]:
    """Apply :data:`LIMITS` and the rope check to one run's summary: the one definition of
    a run's verdict (:func:`summary_verdict`, the report, the command line).

    Args:
        summary: a :class:`RunSummary` (or its JSON form).
        truncated: the run was cut short (``t_end_s``): checks that need the whole run (the
            final ϑ*, the rope) are not applicable. None: the summary's ``truncated``.

    Returns:
        One :class:`Check` per limit, in the order of :data:`LIMITS`, then the rope checks
        (:func:`rope_checks`).
    """
    s = as_run_summary(summary)
    if truncated is None:
        truncated = bool(s.truncated)
    out = []
    for lim in LIMITS:
        v = getattr(s, lim.key)
        if lim.needs_full_run and truncated:
            out.append(Check(lim, v, None, "truncated run"))
            continue
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            note = "no traversal samples" if lim.key == "max_path_distance_mm" else "no value"
            # a missing value of a required quantity fails, except the traversal distance of a
            # truncated run that ended before the traversal started
            passed = None if (truncated and lim.key == "max_path_distance_mm") else False
            out.append(Check(lim, v, passed, note))
            continue
        if lim.op == "==":
            ok = v == lim.value
        elif lim.op == "<=":
            ok = v <= lim.value
        elif lim.op == ">=":
            ok = v >= lim.value
        elif lim.op == ">":
            ok = v > lim.value
        else:  # pragma: no cover - LIMITS are fixed above
            raise ValueError(lim.op)
        out.append(Check(lim, v, bool(ok)))
    return out + rope_checks(s.rods, s.rope_error, s.rope_valid is not False, truncated)


def rope_checks(
    rods: Sequence[RodSummary] | None, rope_error: str | None, valid: bool, truncated: bool
) -> list[Check]:
    """The rope check: one :class:`Check` per rod (a summary's ``rods``, written by
    :func:`ropewind.sim.rope_check.rope_summary`), value = the final wrap [deg].

    A rod passes if it is wound (and a physics check's result is ``valid``); the note of a rod
    that fails gives its reasons. Not applicable (None) for a truncated run. No rope result
    (``rope_error``: the check could not run) gives one failing check ``rope``.
    """
    err = rope_error
    if err or not rods:
        lim = Limit("rope", "rope wound on every rod", "wound", None, "deg", True, ROPE_RULE)
        why = err or "no rope check in the summary"
        if truncated:
            return [Check(lim, None, None, f"truncated run; {why}")]
        return [Check(lim, None, False, why)]
    out = []
    for r in rods:
        name = str(r.name)
        need = r.min_wrap_deg
        if need is None:  # an older summary: the rule's default tolerance
            need = 360.0 * float(r.turns_required or 0.0) - 15.0
        lim = Limit(f"rope.{name}", f"rope wound on rod {name}", "wound", float(need), "deg",
                    True, f"≥ {float(need):.0f} deg, kept once reached, no snag")  # fmt: skip
        w = r.wrap_deg
        if truncated:
            out.append(Check(lim, w, None, "truncated run: the rope was not checked"))
            continue
        ok = bool(r.wound) and valid
        reasons = list(r.reasons)
        if not valid and not any("invalid" in x for x in reasons):
            reasons.append("the physics check is invalid (its gates failed)")
        if not ok and not reasons:
            reasons = ["not wound"]
        out.append(Check(lim, w, ok, "" if ok else "; ".join(reasons)))
    return out


def verdict_of(checks: Sequence[Check]) -> str:
    """:data:`VERDICT_FAIL` if a check failed, else :data:`VERDICT_INCOMPLETE` if one is not
    applicable, else :data:`VERDICT_PASS`."""
    if any(c.passed is False for c in checks):
        return VERDICT_FAIL
    if any(c.passed is None for c in checks):
        return VERDICT_INCOMPLETE
    return VERDICT_PASS


def summary_verdict(
    summary: RunSummary | Mapping[str, Any], truncated: bool | None = None
) -> dict[str, Any]:
    """The verdict keys of a run summary, from :func:`check_summary`:

    * ``verdict``: "PASS", "FAIL" or "INCOMPLETE" (:func:`verdict_of`),
    * ``wound_all``: the rope check ran, its result is valid and every rod is wound (at the
      end of the log; a truncated run's rope check is n/a nonetheless),
    * ``checks``: ``[{name, key, value, limit, passed, note}]`` for every limit judged, the
      rope included (``passed`` None: not applicable).
    """
    s = as_run_summary(summary)
    checks = check_summary(s, truncated)
    return {
        "verdict": verdict_of(checks),
        "wound_all": every_rod_wound(s.rods, s.rope_error, s.rope_valid is not False),
        "checks": [c.to_dict() for c in checks],
    }


def every_rod_wound(rods: Sequence[RodSummary] | None, rope_error: str | None, valid: bool) -> bool:
    """The rope check ran (``rods``, no ``rope_error``), its result is ``valid`` and every rod
    is wound at the end of the log: a summary's ``wound_all``."""
    return bool(rods and not rope_error and valid and all(r.wound for r in rods))


def _and(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def verdict_headline(verdict: str, checks: Sequence[Check], t_end_s: float | None = None) -> str:
    """One line for a verdict: PASS / FAIL / INCOMPLETE and what it rests on.

    ``checks``: the checks of every run (for the counts and what was not checked);
    ``t_end_s``: where a run cut short with ``t_end_s`` stopped [s], or None.
    """
    failed = [c for c in checks if c.passed is False]
    na = [c for c in checks if c.passed is None]
    rods = sorted({c.limit.key.split(".", 1)[-1] for c in na if c.is_rope and "." in c.limit.key})
    not_checked = []
    if any(c.is_rope for c in na):
        not_checked.append("the rope" + (f" (rods {', '.join(rods)})" if rods else ""))
    not_checked += sorted({c.limit.label for c in na if not c.is_rope})
    cut = f"run cut short at t = {t_end_s:.1f} s" if t_end_s is not None else ""
    if verdict == VERDICT_PASS:
        return "PASS: every check within its limit, every rod wound"
    if verdict == VERDICT_FAIL:
        n_rope = sum(1 for c in failed if c.is_rope)
        what = f"{len(failed)} check{'s' if len(failed) != 1 else ''} failed"
        if n_rope:
            what += f" ({n_rope} rod{'s' if n_rope != 1 else ''} not wound)"
        if na:
            what += f"; not checked{f' ({cut})' if cut else ''}: {_and(not_checked)}"
        return f"FAIL: {what}"
    were = "were" if len(not_checked) > 1 else "was"
    return (
        f"INCOMPLETE: {cut + ': ' if cut else ''}{_and(not_checked)} {were} not checked; "
        "every check that ran passed"
    )
