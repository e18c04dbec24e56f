"""The ``Curve`` protocol and exact analytic curves on the parameter domain [0, 1].

Every path of ropewind is a regular C³ curve sigma(theta), theta in [0, 1] (thesis §3.2.1,
Eq. 3.5-3.6). The protocol below is what the frame, winding and control layers rely on;
:class:`~ropewind.path.spline.QuarticSpline` implements it for taught paths, and the analytic
curves here (:class:`Helix`, :class:`Line`) implement it exactly so that other layers can test
against closed-form values.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from ropewind.exceptions import InvalidInputError

__all__ = ["Curve", "Helix", "Line", "check_order", "as_theta"]

_THETA_SLACK = 1e-9  # public evaluation accepts theta in [-slack, 1 + slack]


@runtime_checkable
class Curve(Protocol):
    """A regular C³ curve sigma(theta) in R³ on the parameter domain theta in [0, 1].

    Attributes:
        length: total arc length of the curve [m].
    """

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        ...

    def __call__(self, theta: float | np.ndarray, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative d^k sigma / d theta^k, k in 0..3.

        Args:
            theta: path parameter [-], scalar or shape (M,), in [0, 1].
            order: derivative order 0..3.

        Returns:
            shape (3,) for a scalar theta, (M, 3) for an array [m].
        """
        ...

    def derivatives(self, theta: float) -> np.ndarray:
        """Hot path: rows sigma, sigma', sigma'', sigma''' at one theta, shape (4, 3) [m]."""
        ...


def check_order(order: int) -> int:
    """Validate a derivative order (0..3) and return it as int."""
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or not 0 <= order <= 3:
        raise InvalidInputError(f"derivative order must be an integer 0..3, got {order!r}")
    return int(order)


def as_theta(theta: float | np.ndarray) -> tuple[np.ndarray, bool]:
    """Validate a public path parameter: finite and within [0, 1] (tiny slack allowed).

    Returns:
        (theta as a 1-D float array, True if the input was a scalar).
    """
    arr = np.asarray(theta, dtype=float)
    scalar = arr.ndim == 0
    if arr.ndim > 1:
        raise InvalidInputError(f"theta must be a scalar or shape (M,), got shape {arr.shape}")
    arr = np.atleast_1d(arr)
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InvalidInputError(f"theta[{bad}] = {arr[bad]} is not finite; allowed: [0, 1]")
    out = (arr < -_THETA_SLACK) | (arr > 1.0 + _THETA_SLACK)
    if np.any(out):
        bad = int(np.flatnonzero(out)[0])
        raise InvalidInputError(
            f"theta[{bad}] = {arr[bad]!r} is outside the parameter domain [0, 1]"
        )
    return arr, scalar


def _as_point(value: object, name: str) -> np.ndarray:
    p = np.array(value, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"{name} must be a finite point of shape (3,) [m], got {value!r}")
    p.setflags(write=False)
    return p


def _constant_speed_arc_length(length: float, theta: float | np.ndarray) -> float | np.ndarray:
    """Arc length length * theta [m] of a curve with constant speed; scalar or shape (M,)."""
    arr, scalar = as_theta(theta)
    s = length * arr
    return float(s[0]) if scalar else s


class Helix:
    """A circular helix about an axis parallel to z, on theta in [0, 1].

    With omega = 2 pi n (n = ``turns``) and c = pitch / (2 pi)::

        sigma(theta) = center + [r cos(omega theta + phase),
                                 r sin(omega theta + phase),
                                 c omega theta]

    so the helix turns counter-clockwise about +z (right-handed for pitch > 0), rises by
    ``pitch`` per turn, and has constant speed ||sigma'|| = omega sqrt(r² + c²) = length,
    curvature r / (r² + c²) and torsion c / (r² + c²). ``pitch = 0`` gives a circle
    (n turns of it).

    Args:
        radius: helix radius r [m], > 0.
        pitch: rise per turn [m] (any sign; 0 gives a planar circle).
        turns: number of turns n [-], > 0.
        center: point on the axis at theta = 0 [m], shape (3,).
        phase: angle of the start point about the axis [rad].
    """

    def __init__(
        self,
        radius: float,
        pitch: float,
        turns: float,
        center: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
        phase: float = 0.0,
    ) -> None:
        for name, v in (("radius", radius), ("turns", turns)):
            if not math.isfinite(v) or v <= 0.0:
                raise InvalidInputError(f"Helix {name} must be finite and > 0, got {v!r}")
        if not math.isfinite(pitch) or not math.isfinite(phase):
            raise InvalidInputError(f"Helix pitch and phase must be finite, got {pitch}, {phase}")
        self.radius = float(radius)
        self.pitch = float(pitch)
        self.turns = float(turns)
        self.center = _as_point(center, "center")
        self.phase = float(phase)
        self._omega = 2.0 * math.pi * self.turns
        self._c = self.pitch / (2.0 * math.pi)
        self._cx, self._cy, self._cz = (float(v) for v in self.center)

    @property
    def length(self) -> float:
        """Arc length n sqrt((2 pi r)² + pitch²) [m]."""
        return self._omega * math.hypot(self.radius, self._c)

    @property
    def curvature(self) -> float:
        """Constant curvature r / (r² + c²) [1/m]."""
        return self.radius / (self.radius**2 + self._c**2)

    @property
    def torsion(self) -> float:
        """Constant torsion c / (r² + c²) [1/m]."""
        return self._c / (self.radius**2 + self._c**2)

    def arc_length(self, theta: float | np.ndarray) -> float | np.ndarray:
        """Exact arc length from theta = 0 [m] (constant speed: length * theta)."""
        return _constant_speed_arc_length(self.length, theta)

    def __call__(self, theta: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Derivative of order 0..3 at theta; scalar -> (3,), (M,) -> (M, 3) [m]."""
        order = check_order(order)
        arr, scalar = as_theta(theta)
        w, r, c = self._omega, self.radius, self._c
        a = w * arr + self.phase
        ca, sa = np.cos(a), np.sin(a)
        out = np.empty((arr.size, 3))
        # d^k/dtheta^k of r cos(a), r sin(a): cycle (cos, -sin, -cos, sin) times omega^k.
        if order == 0:
            out[:, 0] = self._cx + r * ca
            out[:, 1] = self._cy + r * sa
            out[:, 2] = self._cz + c * w * arr
        elif order == 1:
            out[:, 0] = -r * w * sa
            out[:, 1] = r * w * ca
            out[:, 2] = c * w
        elif order == 2:
            out[:, 0] = -r * w * w * ca
            out[:, 1] = -r * w * w * sa
            out[:, 2] = 0.0
        else:
            out[:, 0] = r * w**3 * sa
            out[:, 1] = -r * w**3 * ca
            out[:, 2] = 0.0
        return out[0] if scalar else out

    def derivatives(self, theta: float) -> np.ndarray:
        """Rows sigma, sigma', sigma'', sigma''' at theta, shape (4, 3) [m]."""
        w, r = self._omega, self.radius
        a = w * theta + self.phase
        ca, sa = math.cos(a), math.sin(a)
        rw, rw2, rw3 = r * w, r * w * w, r * w * w * w
        return np.array(
            [
                [self._cx + r * ca, self._cy + r * sa, self._cz + self._c * w * theta],
                [-rw * sa, rw * ca, self._c * w],
                [-rw2 * ca, -rw2 * sa, 0.0],
                [rw3 * sa, -rw3 * ca, 0.0],
            ]
        )

    def __repr__(self) -> str:
        return (
            f"Helix(radius={self.radius}, pitch={self.pitch}, turns={self.turns}, "
            f"center={tuple(self.center.tolist())}, phase={self.phase})"
        )


class Line:
    """A straight segment sigma(theta) = start + theta (end - start), theta in [0, 1].

    Curvature is zero, so the Frenet-Serret frame is undefined on it (a useful test case for the
    parallel transport frame).

    Args:
        start: start point [m], shape (3,).
        end: end point [m], shape (3,), different from ``start``.
    """

    def __init__(self, start: np.ndarray, end: np.ndarray) -> None:
        self.start = _as_point(start, "start")
        self.end = _as_point(end, "end")
        d = self.end - self.start
        if np.linalg.norm(d) < 1e-12:
            raise InvalidInputError("Line start and end coincide; a regular line needs length > 0")
        self._d = d
        self._d.setflags(write=False)

    @property
    def length(self) -> float:
        """Length ||end - start|| [m]."""
        return float(np.linalg.norm(self._d))

    def arc_length(self, theta: float | np.ndarray) -> float | np.ndarray:
        """Exact arc length from theta = 0 [m]."""
        return _constant_speed_arc_length(self.length, theta)

    def __call__(self, theta: float | np.ndarray, order: int = 0) -> np.ndarray:
        """Derivative of order 0..3 at theta; scalar -> (3,), (M,) -> (M, 3) [m]."""
        order = check_order(order)
        arr, scalar = as_theta(theta)
        if order == 0:
            out = self.start + arr[:, None] * self._d
        elif order == 1:
            out = np.tile(self._d, (arr.size, 1))
        else:
            out = np.zeros((arr.size, 3))
        return out[0] if scalar else out

    def derivatives(self, theta: float) -> np.ndarray:
        """Rows sigma, sigma', sigma'', sigma''' at theta, shape (4, 3) [m]."""
        out = np.zeros((4, 3))
        out[0] = self.start + theta * self._d
        out[1] = self._d
        return out

    def __repr__(self) -> str:
        return f"Line(start={self.start.tolist()}, end={self.end.tolist()})"
