"""The states of a winding run: its :class:`Phase` (logged each step as the ``phase`` signal)
and its :class:`RunStatus` (the summary's ``status``). Why a run stopped is a
:class:`~ropewind.control.supervisor.StopReason`."""

from __future__ import annotations

from enum import IntEnum, StrEnum

__all__ = ["Phase", "RunStatus"]


class Phase(IntEnum):
    """The phase of the winding task (thesis §4.6–4.7); its value is the logged ``phase``."""

    APPROACH = 0  # computed torque (Eq. 4.30) to the path start plus the offset d₀
    HOLD = 1  # path following on, holding η₁ᵈ where it was switched on
    TRAVERSAL = 2  # η₁ᵈ from the setpoint filter, along the path
    SAFE_STOP = 3  # the supervisor's (or the loop's) safe stop: ramp, then hold


class RunStatus(StrEnum):
    """How a run ended (the summary's ``status``; a str, so JSON holds the plain word)."""

    COMPLETED = "completed"
    ABORTED = "aborted"
