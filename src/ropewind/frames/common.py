"""Validation and small helpers shared by the moving frames and their users (e.g. the spool)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError

#: If ``|e_par x z| < VERTICAL_TANGENT_SIN`` (tangent within ~5.7 deg of the world z axis), the
#: default normal is built from the world x axis instead of z.
VERTICAL_TANGENT_SIN = 0.1


def as_derivs(derivs: Any) -> np.ndarray:
    """Curve derivatives (rows sigma to sigma(3)) as a float64 array of shape (4, 3).

    For the inputs of the compiled kernels: a float64 ndarray is passed through (any memory
    layout), anything else (a 12-float tuple, a list, another dtype) is converted.
    """
    if type(derivs) is np.ndarray and derivs.dtype == np.float64 and derivs.shape == (4, 3):
        return derivs
    return np.asarray(derivs, dtype=float).reshape(4, 3)


def check_curve(curve: Any) -> None:
    """Check that ``curve`` follows the Curve protocol (duck typing).

    Args:
        curve: object with ``curve(theta, order)``, ``curve.derivatives(theta) -> (4, 3)`` and
            ``curve.length`` [m] on the parameter domain [0, 1].

    Raises:
        InvalidInputError: if a member is missing or returns the wrong shape.
    """
    for name in ("derivatives", "length"):
        if not hasattr(curve, name):
            raise InvalidInputError(
                f"curve must follow the Curve protocol (missing '{name}'); "
                f"got {type(curve).__name__}"
            )
    if not callable(curve):
        raise InvalidInputError("curve must be callable as curve(theta, order)")
    d = np.asarray(curve.derivatives(0.0))
    if d.shape != (4, 3) or not np.all(np.isfinite(d)):
        raise InvalidInputError(
            f"curve.derivatives(0.0) must return a finite (4, 3) array, got shape {d.shape}"
        )
    length = float(curve.length)
    if not (math.isfinite(length) and length > 0.0):
        raise InvalidInputError(f"curve.length must be a positive length [m], got {length}")


def check_theta(theta: float) -> float:
    """Return ``theta`` as float after checking it lies in [0, 1]."""
    t = float(theta)
    if not (0.0 <= t <= 1.0):  # also rejects NaN
        raise InvalidInputError(f"path parameter theta must lie in [0, 1], got {t!r}")
    return t


def check_thetas(thetas: Any) -> np.ndarray:
    """Return ``thetas`` as a 1-D float array after checking it is finite, in [0, 1] and
    non-decreasing.

    Raises:
        InvalidInputError: otherwise (the message gives the first offending index).
    """
    a = np.asarray(thetas, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise InvalidInputError(f"thetas must be a non-empty 1-D array (M,), got shape {a.shape}")
    bad = np.flatnonzero(~((a >= 0.0) & (a <= 1.0)))
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(f"thetas[{i}] = {a[i]!r} is outside the parameter domain [0, 1]")
    dec = np.flatnonzero(np.diff(a) < 0.0)
    if dec.size:
        i = int(dec[0]) + 1
        raise InvalidInputError(
            f"thetas must be non-decreasing: thetas[{i}] = {a[i]!r} < "
            f"thetas[{i - 1}] = {a[i - 1]!r}"
        )
    return a


@njit(cache=True, nogil=True)
def default_normal(tx: float, ty: float, tz: float) -> tuple[float, float, float]:
    """The deterministic default first normal for a unit tangent ``t``.

    ``n = (t x z) / |t x z|`` with the world z axis, so that the third frame vector
    ``t x n = -(z - (z.t) t)/|...|`` is the *downward* direction orthogonal to the tangent: the
    spool axis (third column) starts as close to -z as the tangent allows, which is the
    orientation that winding around upright rods needs. If the tangent is within ~5.7 deg of
    vertical (``|t x z| < 0.1``) the world x axis replaces z: ``n = (t x x)/|t x x|``.

    Args:
        tx, ty, tz: unit tangent (e_par or T), shape (3,) as floats.

    Returns:
        Unit normal orthogonal to ``t``, as 3 floats.
    """
    # t x z = (ty, -tx, 0)
    nx, ny, nz = ty, -tx, 0.0
    s = math.sqrt(nx * nx + ny * ny)
    if s < VERTICAL_TANGENT_SIN:
        # t x x = (0, tz, -ty)
        nx, ny, nz = 0.0, tz, -ty
        s = math.sqrt(ny * ny + nz * nz)
    return (nx / s, ny / s, nz / s)
