"""Validation of the robot layer's vector inputs at the public boundary (fast path first).

Shared by :mod:`ropewind.robot.model` and :mod:`ropewind.robot.flexible`: a float64 ndarray of
the right shape with a finite element sum passes in ~0.3 us without a copy; anything else goes
through the full check, which converts lists and other dtypes and produces the error messages
(what was wrong, which argument, its unit and the allowed shape).
"""

from __future__ import annotations

import math

import numpy as np

from ropewind.exceptions import InvalidInputError

__all__ = ["DQ_NAME", "Q_NAME", "check_q_dq", "check_vec"]

_F64 = np.dtype(np.float64)
_isfinite = math.isfinite
_ndarray = np.ndarray
_SHAPE7 = (7,)
#: Names of the joint vectors in error messages.
Q_NAME = "q (joint angles)"
DQ_NAME = "dq (joint velocities)"


def check_vec(x: object, n: int, name: str, unit: str) -> np.ndarray:
    """Validate a finite float vector of shape (n,) at the public boundary.

    Fast path (~0.3 us): a float64 ndarray of shape (n,) whose element sum is finite is returned
    as is (no copy; Pinocchio also accepts strided views). NaN and +-inf always make the sum
    non-finite; a non-finite sum of finite values (overflow, e.g. 7 x 1e308) only sends the
    input to the full check below, which accepts it. Everything else (lists, other dtypes,
    wrong shapes, non-finite values) goes through :func:`_check_vec_full`, which produces the
    error messages.
    """
    if type(x) is _ndarray and x.dtype is _F64 and x.shape == (n,) and _isfinite(sum(x.tolist())):
        return x
    return _check_vec_full(x, n, name, unit)


def check_q_dq(q: object, dq: object) -> tuple[np.ndarray, np.ndarray]:
    """``check_vec`` of joint angles q and velocities dq in one call (saves ~0.1 us).

    Same fast path as :func:`check_vec` for both; otherwise each is checked in turn (q first),
    with the same messages.
    """
    if (
        type(q) is _ndarray
        and type(dq) is _ndarray
        and q.dtype is _F64
        and dq.dtype is _F64
        and q.shape == _SHAPE7
        and dq.shape == _SHAPE7
        and _isfinite(sum(q.tolist()))
        and _isfinite(sum(dq.tolist()))
    ):
        return q, dq
    return check_vec(q, 7, Q_NAME, "rad"), check_vec(dq, 7, DQ_NAME, "rad/s")


def _check_vec_full(x: object, n: int, name: str, unit: str) -> np.ndarray:
    """Full (message-producing) check of :func:`check_vec`; converts lists, ints, float32."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be an array of {n} floats [{unit}], got {type(x).__name__}"
        ) from exc
    if arr.shape != (n,):
        raise InvalidInputError(f"{name} must have shape ({n},) [{unit}], got shape {arr.shape}")
    if not arr.flags.c_contiguous:
        arr = np.ascontiguousarray(arr)
    if not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InvalidInputError(
            f"{name} must be finite [{unit}]; element {bad} is {arr[bad]} (shape ({n},))"
        )
    return arr
