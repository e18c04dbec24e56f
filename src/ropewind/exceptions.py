"""The error hierarchy of ropewind.

Every error the library raises on purpose derives from :class:`RopewindError`; each subclass
also derives from the builtin a caller would naturally catch (``ValueError`` for bad input,
``RuntimeError`` for a run that went wrong), and carries structured fields so that programs can
react without parsing the message. Messages say what was wrong, where, and what is allowed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "RopewindError",
    "InvalidInputError",
    "JointLimitError",
    "UnreachableError",
    "ProjectionError",
    "ScenarioError",
    "SimulationAbort",
    "LogFormatError",
]


class RopewindError(Exception):
    """Base class of all errors raised by ropewind."""


class InvalidInputError(RopewindError, ValueError):
    """An argument, file or value is malformed, has the wrong shape, or is out of range."""


class JointLimitError(RopewindError, ValueError):
    """A joint value lies outside its allowed range.

    Attributes:
        joint: joint number, 1-based as in the thesis.
        value: the offending value [rad] (or [rad/s], [N m] as stated by ``quantity``).
        lower: lower limit, same unit.
        upper: upper limit, same unit.
        quantity: what was limited ("position", "velocity", "torque").
    """

    def __init__(
        self, joint: int, value: float, lower: float, upper: float, quantity: str = "position"
    ) -> None:
        self.joint = int(joint)
        self.value = float(value)
        self.lower = float(lower)
        self.upper = float(upper)
        self.quantity = quantity
        super().__init__(
            f"joint {self.joint} {quantity} {self.value:.6g} is outside its limits "
            f"[{self.lower:.6g}, {self.upper:.6g}]"
        )


class UnreachableError(RopewindError, ValueError):
    """A pose cannot be reached by the arm (out of reach, only limit-violating solutions,
    or a singular configuration).

    Attributes:
        reason: why the pose is unreachable, in words.
        position: TCP position of the pose [m], shape (3,), or None.
        point_index: index of the pose in a batch or path, or None for a single pose.
        pose: the full pose T_base_tcp, shape (4, 4), or None.
    """

    def __init__(
        self,
        reason: str,
        position: Any = None,
        point_index: int | None = None,
        pose: Any = None,
    ) -> None:
        self.reason = reason
        self.position = None if position is None else np.array(position, dtype=float)
        self.point_index = point_index
        self.pose = None if pose is None else np.array(pose, dtype=float)
        where = "" if point_index is None else f"pose {point_index}: "
        at = (
            ""
            if self.position is None
            else " (TCP position [m] = " + np.array2string(self.position, precision=4) + ")"
        )
        super().__init__(f"{where}unreachable: {reason}{at}")


class ProjectionError(RopewindError, ValueError):
    """The orthogonal projection onto the path is not unique: the point left the feasible
    neighbourhood of Eq. (3.24) (alpha >= 1), or the iteration did not converge.

    Attributes:
        position: the projected point [m], shape (3,).
        theta: the last path parameter of the iteration.
        alpha: alpha(y) of Eq. (3.23) at that parameter.
    """

    def __init__(self, message: str, position: Any, theta: float, alpha: float) -> None:
        self.position = np.array(position, dtype=float)
        self.theta = float(theta)
        self.alpha = float(alpha)
        super().__init__(message)


class ScenarioError(InvalidInputError):
    """A scenario file is malformed: unknown key, wrong type, value out of range.

    Attributes:
        file: the scenario file, or None for an in-memory scenario.
        key: the dotted key that is wrong (e.g. ``"rope.tension_N"``), or None.
    """

    def __init__(self, message: str, file: Any = None, key: str | None = None) -> None:
        self.file = None if file is None else str(file)
        self.key = key
        where = []
        if self.file:
            where.append(self.file)
        if key:
            where.append(f"key '{key}'")
        prefix = (": ".join(where) + ": ") if where else ""
        super().__init__(prefix + message)


class SimulationAbort(RopewindError, RuntimeError):
    """A run was stopped by the safety supervisor or by a numerical failure.

    Attributes:
        reason: short machine-readable reason (e.g. ``"path_distance"``).
        time_s: simulation time of the stop [s].
    """

    def __init__(self, reason: str, time_s: float, detail: str = "") -> None:
        self.reason = reason
        self.time_s = float(time_s)
        self.detail = detail
        super().__init__(f"run aborted at t = {self.time_s:.3f} s: {reason}. {detail}".strip())


class LogFormatError(InvalidInputError):
    """A log file is truncated, corrupted or of an unknown format version."""
