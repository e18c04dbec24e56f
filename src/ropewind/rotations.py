"""Unit quaternions and rotation matrices: a small low-level utility usable by every layer.

Convention: a quaternion is ``Q = {mu, eps}`` stored as ``(w, x, y, z)`` (scalar first), the
product is the Hamilton product of Eq. (3.62b), the inverse of a unit quaternion is its
conjugate, Eq. (3.62a). ``quat_to_matrix(q)`` is the *active* rotation ``v -> q v q*``; with
``R = quat_to_matrix(q)`` the columns of ``R`` are the rotated world axes. The time derivative
``Qdot = 1/2 {0, omega} (x) Q`` belongs to the angular velocity ``omega`` expressed in the world
(base) frame, i.e. ``dR/dt = [omega]x R`` (Eq. 4.10).

Two forms of each operation:

* array functions (``quat_multiply``, ``quat_from_matrix``, ...) for ordinary use: they take
  array-likes, check shapes and return NumPy arrays;
* ``*_f`` kernels on floats (tuples), compiled with numba (``cache=True``): the only
  implementation of each operation. The array functions call them, and so do the compiled hot
  paths of the frame and spool layers (inlined there). They do not validate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError

__all__ = [
    "quat_multiply",
    "quat_conjugate",
    "quat_from_matrix",
    "quat_to_matrix",
    "quat_from_axis_angle",
    "quat_angle",
    "quat_multiply_f",
    "quat_from_matrix_f",
    "quat_to_matrix_f",
]

Quat = tuple[float, float, float, float]


# ---------------------------------------------------------------------------------------------
# float kernels (compiled; hot path)
# ---------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def quat_multiply_f(
    w1: float, x1: float, y1: float, z1: float, w2: float, x2: float, y2: float, z2: float
) -> Quat:
    """Hamilton product ``Q1 (x) Q2`` on floats, Eq. (3.62b).

    ``{mu1 mu2 - eps1.eps2, mu1 eps2 + mu2 eps1 + eps1 x eps2}``.
    """
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,  # Eq. (3.62b) scalar part
        w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2,  # Eq. (3.62b) vector part
        w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2,
        w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2,
    )


@njit(cache=True, nogil=True)
def quat_from_matrix_f(
    r00: float,
    r01: float,
    r02: float,
    r10: float,
    r11: float,
    r12: float,
    r20: float,
    r21: float,
    r22: float,
) -> Quat:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix given row-major (Shepperd's method).

    The sign is chosen so that the largest of ``|w|, |x|, |y|, |z|`` is positive; callers that
    need sign continuity along a sequence flip the result themselves.
    """
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        w = 0.25 * s
        x = (r21 - r12) / s
        y = (r02 - r20) / s
        z = (r10 - r01) / s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        w = (r21 - r12) / s
        x = 0.25 * s
        y = (r01 + r10) / s
        z = (r02 + r20) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        w = (r02 - r20) / s
        x = (r01 + r10) / s
        y = 0.25 * s
        z = (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        w = (r10 - r01) / s
        x = (r02 + r20) / s
        y = (r12 + r21) / s
        z = 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (w / n, x / n, y / n, z / n)


@njit(cache=True, nogil=True)
def quat_to_matrix_f(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """Rotation matrix (row-major, 9 floats) of a unit quaternion ``(w, x, y, z)``."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        1.0 - 2.0 * (yy + zz),
        2.0 * (xy - wz),
        2.0 * (xz + wy),
        2.0 * (xy + wz),
        1.0 - 2.0 * (xx + zz),
        2.0 * (yz - wx),
        2.0 * (xz - wy),
        2.0 * (yz + wx),
        1.0 - 2.0 * (xx + yy),
    )


# ---------------------------------------------------------------------------------------------
# array API
# ---------------------------------------------------------------------------------------------
def _as_quat(q: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(
            f"{name} must be a finite quaternion (w, x, y, z) of shape (4,), got shape {a.shape}"
        )
    return a


def quat_multiply(q1: Sequence[float] | np.ndarray, q2: Sequence[float] | np.ndarray) -> np.ndarray:
    """Hamilton product ``q1 (x) q2``, Eq. (3.62b).

    Args:
        q1: quaternion (w, x, y, z), shape (4,).
        q2: quaternion (w, x, y, z), shape (4,).

    Returns:
        The product, shape (4,).
    """
    a = _as_quat(q1, "q1")
    b = _as_quat(q2, "q2")
    return np.array(quat_multiply_f(*a.tolist(), *b.tolist()))


def quat_conjugate(q: Sequence[float] | np.ndarray) -> np.ndarray:
    """Conjugate ``{mu, -eps}``; the inverse of a unit quaternion, Eq. (3.62a).

    Args:
        q: quaternion (w, x, y, z), shape (4,).

    Returns:
        The conjugate, shape (4,).
    """
    a = _as_quat(q, "q")
    return np.array([a[0], -a[1], -a[2], -a[3]])


def quat_from_matrix(R: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation matrix.

    Args:
        R: rotation matrix, shape (3, 3) (orthonormal, det +1 within 1e-6).

    Returns:
        Unit quaternion (w, x, y, z), shape (4,), with its largest component positive.

    Raises:
        InvalidInputError: if ``R`` is not a rotation matrix.
    """
    M = np.asarray(R, dtype=float)
    if M.shape != (3, 3) or not np.all(np.isfinite(M)):
        raise InvalidInputError(f"R must be a finite (3, 3) matrix, got shape {M.shape}")
    if np.linalg.norm(M.T @ M - np.eye(3)) > 1e-6 or np.linalg.det(M) < 0.0:
        raise InvalidInputError("R must be a rotation matrix (orthonormal with det = +1)")
    return np.array(quat_from_matrix_f(*M.ravel().tolist()))


def quat_to_matrix(q: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (normalised first).

    Args:
        q: quaternion (w, x, y, z), shape (4,), nonzero.

    Returns:
        Rotation matrix, shape (3, 3).
    """
    a = _as_quat(q, "q")
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise InvalidInputError("q must be nonzero to define a rotation")
    return np.array(quat_to_matrix_f(*(a / n).tolist())).reshape(3, 3)


def quat_from_axis_angle(axis: Sequence[float] | np.ndarray, angle: float) -> np.ndarray:
    """Unit quaternion of a rotation by ``angle`` about ``axis``.

    Args:
        axis: rotation axis, shape (3,), nonzero (normalised here).
        angle: rotation angle [rad], right-handed about ``axis``.

    Returns:
        ``{cos(angle/2), sin(angle/2) axis}``, shape (4,).
    """
    u = np.asarray(axis, dtype=float)
    if u.shape != (3,) or not np.all(np.isfinite(u)) or np.linalg.norm(u) < 1e-12:
        raise InvalidInputError(f"axis must be a finite nonzero vector of shape (3,), got {u!r}")
    u = u / np.linalg.norm(u)
    h = 0.5 * float(angle)
    return np.concatenate(([math.cos(h)], math.sin(h) * u))


def quat_angle(q: Sequence[float] | np.ndarray) -> float:
    """Rotation angle of a unit quaternion in [0, pi] [rad] (q and -q give the same angle)."""
    a = _as_quat(q, "q")
    return 2.0 * math.atan2(float(np.linalg.norm(a[1:])), abs(float(a[0])))
