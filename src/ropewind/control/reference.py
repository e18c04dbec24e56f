"""Null-space reference configurations along the path, planned by analytic IK.

The path-following law (3.54) stabilises the self-motion with a PD term towards a reference
configuration; the thesis uses q = 0 (3.53). A fixed reference cannot suit a path that sweeps
60 cm across the workspace, so ropewind plans a reference *along the path*: for each arm angle ψ
of a grid and each IK branch (signs of q2, q4, q6; thesis §2.2) it solves the IK of the desired
pose [R_d(ϑ), σ(ϑ)] (Eq. 4.19) at samples of ϑ, keeping each branch continuous, and keeps the
(ψ, branch) whose configurations stay farthest from the joint limits and from the wrist
singularity over the whole path, and, given the times at which the traversal reaches the
samples, whose joint speeds stay within the robot's velocity limits (near the wrist singularity
q5 and q7 turn fast: on an arm with slower joints, e.g. the LBR iiwa 14, a plan that clears the
singularity by a hair can ask for more than q̇_max). The controller pulls the null space
towards q_ref(ϑ*).

Joint 7 rotates about z7, which is the spool axis, and the TCP lies on it: q7 changes neither
the TCP position nor the spool axis. It is the free rotation about the spool axis of the thesis'
argument after (4.19), so the reference holds it constant (at ``q7``, by default the middle of
its range) instead of following the arbitrary first column κ of R_d.

Speed: each (ψ, branch) is followed with the compiled kernels of ``ropewind.robot.ik_path``
(the scalar ``robot.ik`` of every sample, its operations in its order; the base solution of
each sample solved once per ψ, since the steered rotation about the spool axis moves only q7)
and the poses are made by one compiled call (:func:`desired_poses`): on the default path
(301 samples, 36 arm angles) ~15 ms instead of ~1.9 s, the same plan bit for bit
(benchmarks/bench_reference.py; tests/control/test_reference.py keeps the scalar algorithm and
compares them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.robot.ik_path import follow_branch, ik_params, path_bases, start_branches
from ropewind.winding.spool import P_AXIS_TOL, spool_rotation
from ropewind.winding.spool_kernels import radial_kernel

__all__ = ["JointReference", "plan_joint_reference", "follow_poses", "desired_poses"]

WRIST_SINGULAR_RAD = math.radians(10.0)  # |q6| below this counts as near the wrist singularity
ELBOW_SINGULAR_RAD = math.radians(10.0)  # |q4| below this: arm nearly stretched
BRANCH_JUMP_RAD = 1.0  # a larger joint step between neighbouring samples is a branch change


@dataclass(frozen=True)
class JointReference:
    """Joint configurations along the path, linearly interpolated in ϑ.

    Attributes:
        theta: sample parameters, increasing from 0 to 1, shape (M,).
        q: configurations [rad], shape (M, 7), within the joint limits.
        psi: arm angle ψ of the plan [rad].
        min_margin_rad: smallest distance of any joint (1..6) to its limits along the plan [rad].
        score: the selection score (normalised margin, penalised near singularities and for
            joint speeds above the allowed fraction of the velocity limits).
        slopes: dq/dϑ on each interval, shape (M − 1, 7) (derived).
    """

    theta: np.ndarray
    q: np.ndarray
    psi: float
    min_margin_rad: float
    score: float

    def __post_init__(self) -> None:
        for a in (self.theta, self.q):
            a.setflags(write=False)
        # Slopes dq/dϑ per interval, for the feed-forward q̇_ref = (dq/dϑ) ϑ̇*.
        slopes = np.diff(self.q, axis=0) / np.diff(self.theta)[:, None]
        slopes.setflags(write=False)
        object.__setattr__(self, "slopes", slopes)
        object.__setattr__(self, "_n", self.theta.size - 1)

    def evaluate(self, theta: float, q_out: np.ndarray, dq_dtheta_out: np.ndarray) -> None:
        """Hot path: q_ref(ϑ) and dq_ref/dϑ into the given (7,) buffers (no validation)."""
        n = self._n
        x = theta * n  # uniform samples (see plan_joint_reference)
        i = int(x)
        if i >= n:
            i = n - 1
        elif i < 0:
            i = 0
        s = self.slopes[i]
        np.multiply(s, theta - self.theta[i], out=q_out)
        q_out += self.q[i]
        dq_dtheta_out[:] = s

    def __call__(self, theta: float) -> np.ndarray:
        """q_ref(ϑ) [rad], shape (7,)."""
        q = np.empty(7)
        d = np.empty(7)
        self.evaluate(float(np.clip(theta, 0.0, 1.0)), q, d)
        return q


@njit(cache=True, nogil=True)
def _spool_rotations_kernel(B_d, P, T):  # pragma: no cover - compiled
    """T[k] = [spool_rotation(B_d[k], P[k]), P[k]; 0 0 0 1] (winding.spool, Eq. 4.19
    generalised), its operations in its order; returns the first sample it refuses (B_d zero
    or not finite, P not finite or on the z axis), or -1."""
    for k in range(B_d.shape[0]):
        bx, by, bz = B_d[k, 0], B_d[k, 1], B_d[k, 2]
        px, py, pz = P[k, 0], P[k, 1], P[k, 2]
        if not (np.isfinite(bx) and np.isfinite(by) and np.isfinite(bz)):
            return k
        if not (np.isfinite(px) and np.isfinite(py) and np.isfinite(pz)):
            return k
        n = math.sqrt(bx * bx + by * by + bz * bz)
        if n < 1e-12:
            return k
        d0, d1, d2 = bx / n, by / n, bz / n
        rho, rx, ry = radial_kernel(px, py)
        if not rho >= P_AXIS_TOL:
            return k
        x0, x1, x2 = -ry, rx, 0.0  # Eq. (4.15)
        c = x0 * d0 + x1 * d1 + x2 * d2
        x0, x1, x2 = x0 - c * d0, x1 - c * d1, x2 - c * d2
        n = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        if n < 1e-6:
            x0, x1, x2 = rx, ry, 0.0
            c = x0 * d0 + x1 * d1 + x2 * d2
            x0, x1, x2 = x0 - c * d0, x1 - c * d1, x2 - c * d2
            n = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        x0, x1, x2 = x0 / n, x1 / n, x2 / n
        T[k, 0, 0], T[k, 1, 0], T[k, 2, 0] = x0, x1, x2
        T[k, 0, 1] = d1 * x2 - d2 * x1  # B_d x x
        T[k, 1, 1] = d2 * x0 - d0 * x2
        T[k, 2, 1] = d0 * x1 - d1 * x0
        T[k, 0, 2], T[k, 1, 2], T[k, 2, 2] = d0, d1, d2
        T[k, 0, 3], T[k, 1, 3], T[k, 2, 3] = px, py, pz
        T[k, 3, 0], T[k, 3, 1], T[k, 3, 2], T[k, 3, 3] = 0.0, 0.0, 0.0, 1.0
    return -1


def desired_poses(positions: np.ndarray, spool_axes: np.ndarray) -> np.ndarray:
    """The poses [R, p] with R = ``winding.spool.spool_rotation(B_d, p)`` (Eq. 4.19
    generalised) for every sample, compiled: bit for bit the same as calling it per sample.

    Args:
        positions: TCP positions p [m], shape (M, 3), not on the base z axis.
        spool_axes: spool axes B_d, shape (M, 3), nonzero (normalised here).

    Returns:
        T_base_tcp, shape (M, 4, 4).

    Raises:
        InvalidInputError: the shapes differ from (M, 3); for a sample ``spool_rotation``
            refuses, its own error.
    """
    P = np.ascontiguousarray(positions, dtype=float)
    B = np.ascontiguousarray(spool_axes, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or B.shape != P.shape:
        raise InvalidInputError(
            f"positions and spool_axes must both have shape (M, 3), got {P.shape}, {B.shape}"
        )
    T = np.zeros((P.shape[0], 4, 4))
    k = _spool_rotations_kernel(B, P, T)
    if k >= 0:  # spool_rotation's own error for that sample
        spool_rotation(B[k], P[k])
        raise InvalidInputError(f"no spool rotation for sample {k}")  # pragma: no cover
    return T


def _poses(curve, thetas, B_d):
    """The desired poses [R_d(ϑ_k), σ(ϑ_k)] of the samples (Eq. 4.19)."""
    return desired_poses(curve(thetas), B_d)


def _kernel_inputs(robot, Ts: np.ndarray, psis: np.ndarray):
    """The IK constants and the base solutions of every pose at every arm angle."""
    prm = ik_params(robot.analytic_ik)
    return (prm, *path_bases(Ts, psis, prm))


def follow_poses(robot, Ts: np.ndarray, psi: float, q0: np.ndarray) -> np.ndarray:
    """Configurations along the poses Ts (M, 4, 4) at the arm angle psi, starting from q0 and
    continuous in the IK branch (the planner's tracking, with joint 7 steered to stay at
    q0[6]: the rotation about the spool axis is free).

    At each sample the scalar IK's choice (``robot.ik(T_k Rz(γ_k), psi, q_ref=q[k-1],
    search_psi=False)``), compiled (``ropewind.robot.ik_path``).

    Raises:
        InvalidInputError: Ts not poses of shape (M, 4, 4), psi not finite, q0 not (7,).
        UnreachableError: a pose is unreachable at psi, or the branch would change (a joint
            jumps by more than ``BRANCH_JUMP_RAD``), with the sample index.
    """
    Ts = _checked_poses(Ts)
    psi = float(psi)
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (7,) or not np.isfinite(q0).all() or not math.isfinite(psi):
        raise InvalidInputError(f"q0 must be finite of shape (7,) and psi finite, got {q0.shape}")
    prm, base, aux, code = _kernel_inputs(robot, Ts, np.array([psi]))
    qs = np.empty((Ts.shape[0], 7))
    k = follow_branch(Ts, base[0], aux[0], code[0], prm, q0, 0.0, q0[6], BRANCH_JUMP_RAD, qs)
    if k < Ts.shape[0]:
        raise UnreachableError(
            f"no continuous IK branch at the arm angle {psi:.3f} rad",
            position=Ts[k, :3, 3],
            point_index=k,
        )
    return qs


def _checked_poses(Ts: object) -> np.ndarray:
    """Ts as a C-contiguous float64 (M, 4, 4) array of homogeneous transforms (the scalar IK's
    checks: |R^T R - I| <= 1e-6, det R > 0, last row [0, 0, 0, 1])."""
    T = np.ascontiguousarray(Ts, dtype=float)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] < 1:
        raise InvalidInputError(f"Ts must have shape (M, 4, 4), got {T.shape}")
    R = T[:, :3, :3]
    err = np.abs(np.matmul(np.swapaxes(R, 1, 2), R) - np.eye(3)).max(axis=(1, 2))
    bad = ~np.isfinite(T).all(axis=(1, 2)) | (err > 1e-6) | (np.linalg.det(R) < 0.0)
    bad |= np.abs(T[:, 3] - (0.0, 0.0, 0.0, 1.0)).max(axis=1) > 1e-9
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InvalidInputError(f"pose {k} of Ts is not a homogeneous transform (4, 4)")
    return T


def plan_joint_reference(
    robot,
    curve,
    spool_axis_desired: np.ndarray,
    psi_grid: np.ndarray | None = None,
    q7: float | None = None,
    sample_times: np.ndarray | None = None,
    max_velocity_ratio: float = 1.0,
) -> JointReference:
    """Plan q_ref(ϑ) along the path (module docstring).

    A plan's score is its smallest joint-limit margin (joints 1-6) relative to each joint's
    range; 1 is subtracted for coming within 10° of the wrist (|q6|) or elbow (|q4|)
    singularity and, with ``sample_times``, for a joint speed above ``max_velocity_ratio``
    times the robot's ``dq_max`` (mean speed |Δq|/Δt on each interval between samples).

    Args:
        robot: ``ropewind.robot.RobotModel``.
        curve: the path on [0, 1].
        spool_axis_desired: B_d at M uniformly spaced ϑ = linspace(0, 1, M), shape (M, 3).
        psi_grid: arm angles to try [rad]; default every 10°.
        q7: the constant joint-7 value [rad]; default the middle of its range.
        sample_times: when the traversal reaches each sample ϑ_k [s], shape (M,),
            non-decreasing; None: the speeds are not checked.
        max_velocity_ratio: allowed |q̇|/q̇_max of a plan [-], > 0 (the supervisor's
            ``joint_velocity_ratio``).

    Returns:
        The best :class:`JointReference`.

    Raises:
        UnreachableError: no (ψ, branch) keeps the whole path reachable within the limits;
            ``point_index`` is the first sample that failed for the plan that got farthest.
    """
    B_d = np.asarray(spool_axis_desired, dtype=float)
    if B_d.ndim != 2 or B_d.shape[1] != 3 or B_d.shape[0] < 2:
        raise InvalidInputError(f"spool_axis_desired must have shape (M >= 2, 3), got {B_d.shape}")
    M = B_d.shape[0]
    thetas = np.linspace(0.0, 1.0, M)
    speed_limit = None
    if sample_times is not None:
        t_s = np.asarray(sample_times, dtype=float)
        if t_s.shape != (M,) or not np.isfinite(t_s).all() or np.any(np.diff(t_s) < 0.0):
            raise InvalidInputError(
                f"sample_times must be non-decreasing finite times [s] of shape ({M},), "
                f"got shape {t_s.shape}"
            )
        if not max_velocity_ratio > 0.0:
            raise InvalidInputError(f"max_velocity_ratio must be > 0, got {max_velocity_ratio}")
        # |Δq_k| <= ratio * dq_max * Δt_k on every interval (an interval of zero duration
        # allows no motion).
        speed_limit = max_velocity_ratio * np.diff(t_s)[:, None] * robot.dq_max[None, :6]
    Ts = _poses(curve, thetas, B_d)
    psis = np.radians(np.arange(-180.0, 180.0, 10.0)) if psi_grid is None else np.asarray(psi_grid)
    q7c = 0.5 * (robot.q_min[6] + robot.q_max[6]) if q7 is None else float(q7)
    span = robot.q_max - robot.q_min
    best: JointReference | None = None
    farthest = (-1, None)
    prm, base, aux, code = _kernel_inputs(robot, Ts, np.asarray(psis, dtype=float))
    qs = np.empty((M, 7))
    for i, psi in enumerate(psis):
        if code[i, 0] != 0:  # the start is out of reach or singular at every rotation
            continue
        for gamma0 in (0.0, 0.5 * math.pi, math.pi, -0.5 * math.pi):
            starts = start_branches(Ts[0], gamma0, base[i, 0], aux[i, 0], prm)
            if len(starts) == 0:
                continue
            for q0 in starts:
                k = follow_branch(
                    Ts, base[i], aux[i], code[i], prm, q0, gamma0, q7c, BRANCH_JUMP_RAD, qs
                )
                if k < M:  # failed at that sample
                    if k > farthest[0]:
                        farthest = (k, Ts[k])
                    continue
                q = qs.copy()
                q[:, 6] = q7c
                margin = np.minimum(q - robot.q_min, robot.q_max - q)[:, :6]
                score = float(np.min(margin / span[:6]))
                if np.min(np.abs(q[:, 5])) < WRIST_SINGULAR_RAD:
                    score -= 1.0
                if np.min(np.abs(q[:, 3])) < ELBOW_SINGULAR_RAD:
                    score -= 1.0
                if speed_limit is not None and np.any(
                    np.abs(np.diff(q[:, :6], axis=0)) > speed_limit
                ):
                    score -= 1.0
                if best is None or score > best.score:
                    best = JointReference(thetas, q, float(psi), float(np.min(margin)), score)
            break  # the first rotation about the axis with solutions: the others only move q7
    if best is None:
        k, T = farthest
        raise UnreachableError(
            "no arm angle and IK branch keeps the whole path within the joint limits "
            f"(the best plan failed at sample {k} of {M}, theta = {thetas[max(k, 0)]:.4f})",
            position=None if T is None else T[:3, 3],
            point_index=k if k >= 0 else None,
        )
    return best
