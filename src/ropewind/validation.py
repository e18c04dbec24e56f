"""Small input checks shared by several layers (the bottom layer: imports only exceptions;
the robot's joint-vector checks are `ropewind.robot.validation`)."""

from __future__ import annotations

import math
from typing import Any

from ropewind.exceptions import InvalidInputError


def finite_float(value: Any, name: str, unit: str | None = None) -> float:
    """``value`` as a finite float, or InvalidInputError naming ``name`` (and its unit)."""
    u = f" [{unit}]" if unit else ""
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(f"{name} must be a real number{u}, got {value!r}") from exc
    if isinstance(value, bool) or not math.isfinite(out):
        raise InvalidInputError(f"{name} must be a finite real number{u}, got {value!r}")
    return out
