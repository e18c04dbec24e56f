"""Shared test helpers: tolerances as named constants, pose comparison, finite differences."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

# Tolerances (named so that nobody loosens one silently).
TOL_POSE_POS_M = 1e-9  # position agreement of two exact computations [m]
TOL_POSE_ROT = 1e-9  # rotation agreement (Frobenius norm of R1 - R2)
FD_STEP = 1e-6  # central-difference step
FD_RTOL = 1e-6  # relative tolerance of a central difference against an analytic derivative
FD_ATOL = 1e-7


def assert_pose_close(
    T1: np.ndarray, T2: np.ndarray, pos_tol: float = TOL_POSE_POS_M, rot_tol: float = TOL_POSE_ROT
) -> None:
    """Assert two homogeneous transforms (4, 4) agree in position and rotation."""
    T1 = np.asarray(T1, dtype=float)
    T2 = np.asarray(T2, dtype=float)
    dp = np.linalg.norm(T1[:3, 3] - T2[:3, 3])
    dR = np.linalg.norm(T1[:3, :3] - T2[:3, :3])
    assert dp <= pos_tol, f"positions differ by {dp:.3e} m (tol {pos_tol:.1e})"
    assert dR <= rot_tol, f"rotations differ by {dR:.3e} (tol {rot_tol:.1e})"
    np.testing.assert_allclose(T1[3], [0.0, 0.0, 0.0, 1.0], atol=1e-15)


def finite_difference(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float = FD_STEP
) -> np.ndarray:
    """Central-difference Jacobian of f at x: shape f(x).shape + x.shape."""
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x), dtype=float)
    out = np.empty(f0.shape + x.shape)
    for idx in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[idx] = h
        out[(...,) + idx] = (np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2.0 * h)
    return out


def assert_derivative(
    f: Callable[[np.ndarray], np.ndarray],
    df: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    h: float = FD_STEP,
    rtol: float = FD_RTOL,
    atol: float = FD_ATOL,
) -> None:
    """Assert an analytic derivative df(x) matches the central difference of f at x."""
    np.testing.assert_allclose(np.asarray(df(x)), finite_difference(f, x, h), rtol=rtol, atol=atol)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (3, 3)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def eventually(condition: Callable[[], bool], what: str, timeout_s: float = 2.0) -> None:
    """Wait until ``condition()`` holds (another thread or process has handled what was sent),
    polling every ms; fail with ``what`` after ``timeout_s``. A fixed sleep instead fails when a
    loaded machine stalls the other side for longer."""
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, what
        time.sleep(1e-3)


def spline_path_controller(frame: str = "pt", spool_rotation: str = "free"):
    """A small winding set-up for controller tests: the LWR, a 1.25-turn quartic-spline helix
    near x = 0.5 m, its spool law (``frame``, 10° inclination) and a path follower with a fixed
    null-space reference: ``(robot, curve, controller, q_ref)``."""
    from ropewind.control.path_following import PathFollowingController, PathFollowingGains
    from ropewind.path import QuarticSpline
    from ropewind.robot import lwr4
    from ropewind.winding.spool import SpoolOrientation

    robot = lwr4()
    th = np.linspace(0.0, 1.5 * np.pi, 12)
    pts = np.c_[0.5 + 0.1 * np.cos(th), 0.1 * np.sin(th), -0.15 + 0.03 * th]
    curve = QuarticSpline(pts)
    spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0)
    q_ref = np.radians([0.0, 40.0, 0.0, -70.0, 0.0, 60.0, 0.0])
    ctrl = PathFollowingController(
        robot, curve, spool, PathFollowingGains(), q_ref=q_ref, spool_rotation=spool_rotation
    )
    return robot, curve, ctrl, q_ref


def state_near_path(robot, curve, q_ref: np.ndarray, rng: np.random.Generator):
    """A configuration whose TCP lies a few mm from σ(0.3) (q_ref's TCP pulled onto it by damped
    least squares) and a random joint velocity (0.2 rad/s scale): ``(q, dq)``."""
    q = q_ref.copy()
    target = curve(0.3) + np.array([0.004, -0.003, 0.002])
    for _ in range(50):
        e = target - robot.fk(q)[:3, 3]
        Jv = robot.jacobian(q)[:3]
        q += Jv.T @ np.linalg.solve(Jv @ Jv.T + 1e-6 * np.eye(3), e)
    dq = 0.2 * rng.normal(size=7)
    return q, dq

