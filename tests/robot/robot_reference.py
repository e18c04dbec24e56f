"""Independent numpy implementation of the thesis' kinematics and Lagrangian dynamics.

Used to cross-check the Pinocchio-based model. Built only from the DH table (Eq. (2.2)-(2.3))
and the link parameters; nothing here calls Pinocchio or ropewind.robot.model.
"""

from __future__ import annotations

import numpy as np

from ropewind.robot.params import RobotParams


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """T_{i-1}^i = Rz(theta) Tz(d) Tx(a) Rx(alpha), Eq. (2.2), written out."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_frames(p: RobotParams, q: np.ndarray, z0: float = 0.0) -> np.ndarray:
    """T_base_i for DH frames i = 0..7, shape (8, 4, 4); base is z0 below the shoulder."""
    T = np.eye(4)
    T[2, 3] = z0
    out = [T.copy()]
    for i in range(7):
        T = T @ dh_transform(q[i], p.dh.d[i], p.dh.a[i], p.dh.alpha[i])
        out.append(T.copy())
    return np.array(out)


def tcp_pose(p: RobotParams, q: np.ndarray, tool: float = 0.0, z0: float = 0.0) -> np.ndarray:
    """T_base_tcp: frame 7 moved by ``tool`` along z7."""
    Tt = np.eye(4)
    Tt[2, 3] = tool
    return dh_frames(p, q, z0)[7] @ Tt


def point_jacobian(frames: np.ndarray, point: np.ndarray, link: int) -> np.ndarray:
    """Geometric Jacobian [v; w] (6, 7) of a point fixed to link ``link`` (1-based)."""
    J = np.zeros((6, 7))
    for j in range(link):
        z = frames[j][:3, 2]
        o = frames[j][:3, 3]
        J[:3, j] = np.cross(z, point - o)
        J[3:, j] = z
    return J


def lagrangian_M_g(
    p: RobotParams,
    q: np.ndarray,
    payload: tuple[float, np.ndarray, np.ndarray] | None = None,
    tool: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """M(q) of Eq. (2.46)-(2.49) and g(q) of Eq. (2.51)-(2.53) from CoM Jacobians."""
    frames = dh_frames(p, q)
    gamma0 = np.array([0.0, 0.0, -p.gravity])  # Eq. (2.51)
    bodies = [(lk.mass, lk.com, lk.inertia, i + 1, frames[i + 1]) for i, lk in enumerate(p.links)]
    if payload is not None:
        Tt = frames[7].copy()
        Tt[:3, 3] += tool * Tt[:3, 2]
        bodies.append((payload[0], payload[1], payload[2], 7, Tt))
    M = np.zeros((7, 7))
    g = np.zeros(7)
    for m, com, inertia, link, Ti in bodies:
        R = Ti[:3, :3]
        pc = Ti[:3, 3] + R @ com  # Eq. (2.35)
        J = point_jacobian(frames, pc, link)
        Jv, Jw = J[:3], J[3:]
        I0 = R @ inertia @ R.T  # Eq. (2.48)
        M += m * Jv.T @ Jv + Jw.T @ I0 @ Jw  # Eq. (2.47), (2.49)
        g += -m * Jv.T @ gamma0  # Eq. (2.52)-(2.53): dV/dq with V = -m gamma0^T p
    return M, g
