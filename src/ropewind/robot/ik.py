"""Analytic IK of an S-R-S arm, LWR IV+ or LBR iiwa (thesis §2.2, Eq. (2.7)-(2.30)).

Conventions
-----------
* The arm angle psi is the rotation about the shoulder-wrist axis e_sw that takes the reference
  arm plane (q3 = 0, elbow angle q4 >= 0) to the actual arm plane, Eq. (2.11)-(2.15).
  It is computed as the angle of R_0^w = R_0^3 (R_0^{3,o})^T, so it is also defined for the
  stretched arm (q4 = 0); it is undefined only when the wrist centre is on the shoulder axis z0.
* For a given pose and psi there are up to 8 solutions: the thesis formulas give q2, q4, q6
  from arccos in [0, pi] (the "base" branch); each of the sign flips
  (q1+pi, -q2, q3+pi), (q3+pi, -q4, q5+pi), (q5+pi, -q6, q7+pi) gives the same pose and the
  same elbow position, hence the same psi. These are the branches of ``ik_all``; the joint-limit
  repair of Eq. (2.29)-(2.30) picks one of them.
* Branch choice of ``ik``: (1) the thesis repair sequence (Eq. (2.29)-(2.30) for q1, q3, q5,
  q7, applied once each in that order) if the result is within limits; (2) else the first
  feasible branch in the order base, flip2, flip4, flip6, flip2+4, flip2+6, flip4+6, all three;
  with ``q_ref`` the feasible branch closest to ``q_ref``. (3) If no branch is within limits
  (q2 or q6 beyond its limit, +-120 deg on the LWR and the iiwa), the nearest arm angle with a
  feasible branch is searched on a 0.5 deg grid (thesis §2.2, last paragraph).
* Departures from the thesis: atan2 instead of tan (2.22), (2.23b), (2.28a), (2.28c), with the
  signs chosen for sin(q2) > 0, sin(q6) > 0; the reference-plane angles q1^o, q2^o of
  Eq. (2.18), which the thesis leaves implicit, are solved in closed form; at sin(q2) = 0 or
  sin(q6) = 0 (coupled axes) the sum q1 + q3 (q5 + q7) is split equally. Eq. (2.17) was checked
  numerically against the FK of Table 2.1: with l_se,3 = (0, -d3, 0) and l_ew,4 = (0, 0, d5)
  one gets |x_sw|^2 = d3^2 + d5^2 + 2 d3 d5 cos(q4), so (2.17) is correct as printed (q4 = 0 is
  the stretched arm); no sign fix is needed. Note Eq. (2.3) is printed in the reverse order;
  the product is T_0^7 = T_0^1 T_1^2 ... T_6^7.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ropewind.exceptions import InvalidInputError, UnreachableError
from ropewind.robot.ik_path import (
    BRANCH_ORDER,
    CHECK_POSE,
    NEAR_TIE,
    NO_BRANCH,
    ik_params,
    plain_pose,
    pose_branches,
    pose_ik,
)

__all__ = ["AnalyticIK", "BRANCH_ORDER"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_EPS_SIN = 1e-10  # |sin q2|, |sin q6| below: coupled axes, q1+q3 (q5+q7) split equally
# (below ~1e-10 the individual angles come from rounding noise of O(1e-16/|sin|) rad and may be
# split out of range; a hypothesis run once found a failure at |sin q6| = 1e-12 with 1e-13);
# above it the atan2 polar form reproduces R exactly even when the angles are noise-dominated
_EPS_AXIS = 1e-6  # wrist centre within this distance of z0 [m]: reference plane undefined
_TOL_REACH = 1e-9  # tolerance on cos(q4) outside [-1, 1]
_TOL_LIMIT = 1e-12  # joint limit tolerance [rad]; values within it are clipped
_PSI_GRID_STEP = math.radians(0.5)
_TOL_ROT = 1e-6  # max |R^T R - I| of a pose's rotation
_F64 = np.dtype(np.float64)


def _wrap_np(a: np.ndarray) -> np.ndarray:
    return _PI - np.mod(_PI - a, _TWO_PI)


def _spherical_angles_np(
    ux: np.ndarray,
    uy: np.ndarray,
    uz: np.ndarray,
    v: np.ndarray,
    alt_y: np.ndarray,
    alt_x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Angles (q_a, q_b, q_c) of a spherical joint triple (shoulder q1-q3, wrist q5-q7), batch.

    ``q_b = atan2(|(ux, uy)|, uz)`` and ``q_a = atan2(uy, ux)`` from the axis u of the middle
    joint (Eq. 2.22, 2.23a for the shoulder; 2.28a, 2.28b for the wrist); where
    ``sin q_b <= _EPS_SIN`` the outer axes coincide, q_b = 0 and q_a is half of the coupled
    angle ``atan2(alt_y, alt_x)``. ``q_c`` from the column v (Eq. 2.23b / 2.28c).

    Args:
        ux, uy, uz: components of u, shape (N,).
        v: the column giving q_c, shape (N, 3).
        alt_y, alt_x: arguments of the coupled angle, shape (N,).

    Returns:
        q_a, q_b, q_c [rad] and the coupled mask, each shape (N,).
    """
    sb = np.hypot(ux, uy)
    qb = np.arctan2(sb, uz)
    qa = np.where(sb > _EPS_SIN, np.arctan2(uy, ux), 0.5 * np.arctan2(alt_y, alt_x))
    coupled = sb <= _EPS_SIN
    qb = np.where(coupled, 0.0, qb)
    ca, sa, cb, sb = np.cos(qa), np.sin(qa), np.cos(qb), np.sin(qb)
    vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
    qc = np.arctan2(-sa * vx + ca * vy, ca * cb * vx + sa * cb * vy + sb * vz)
    return qa, qb, qc, coupled


class AnalyticIK:
    """Closed-form IK of thesis §2.2 with tool offset, limits, branches and batch form.

    Args:
        d3: shoulder-elbow distance [m] (Table A.1).
        d5: elbow-wrist distance [m] (Table A.1).
        q_min: lower joint limits [rad], shape (7,).
        q_max: upper joint limits [rad], shape (7,).
        tool_offset: TCP distance from the wrist centre along z7 [m].
        shoulder_height: z of the shoulder (DH frame 0) in the base frame [m].
    """

    def __init__(
        self,
        d3: float,
        d5: float,
        q_min: np.ndarray,
        q_max: np.ndarray,
        tool_offset: float = 0.0,
        shoulder_height: float = 0.0,
    ) -> None:
        self.d3 = float(d3)
        self.d5 = float(d5)
        self.q_min = np.array(q_min, dtype=float)
        self.q_max = np.array(q_max, dtype=float)
        self.q_min.setflags(write=False)
        self.q_max.setflags(write=False)
        self._qmin = [float(v) for v in self.q_min]
        self._qmax = [float(v) for v in self.q_max]
        self.tool_offset = float(tool_offset)
        self.shoulder_height = float(shoulder_height)
        self._prm = ik_params(self)

    # ------------------------------------------------------------------ validation
    @staticmethod
    def _check_pose(T: object) -> np.ndarray:
        # Fast path for a C-contiguous float64 (4, 4) ndarray: the compiled check of the IK
        # itself (ik_path.plain_pose), which accepts only clear cases (orthonormality error
        # <= half the tolerance, exact last row); anything else gets the full numpy check and
        # its message.
        if (
            type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4)
            and T.flags.c_contiguous and plain_pose(T)
        ):  # fmt: skip
            return T
        return AnalyticIK._check_pose_full(T)

    @staticmethod
    def _check_pose_full(T: object) -> np.ndarray:
        try:
            T = np.asarray(T, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError("T_base_tcp must be a (4, 4) array of floats") from exc
        if T.shape != (4, 4):
            raise InvalidInputError(f"T_base_tcp must have shape (4, 4), got shape {T.shape}")
        if not np.isfinite(T).all():
            raise InvalidInputError("T_base_tcp must be finite (shape (4, 4)), got NaN/inf")
        R = T[:3, :3]
        err = np.abs(R.T @ R - np.eye(3)).max()
        if err > _TOL_ROT or np.linalg.det(R) < 0:
            raise InvalidInputError(
                f"T_base_tcp[:3, :3] must be a rotation matrix (|R^T R - I| = {err:.2e})"
            )
        if np.abs(T[3] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-9:
            raise InvalidInputError("T_base_tcp last row must be [0, 0, 0, 1]")
        return T

    @staticmethod
    def _check_psi(psi: object) -> float:
        try:
            p = float(psi)  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"psi must be a float [rad], got {psi!r}") from exc
        if not math.isfinite(p):
            raise InvalidInputError(f"psi must be finite [rad], got {p}")
        return p

    # ------------------------------------------------------------------ failures
    def _reason(self, code: int, T: np.ndarray) -> str:
        """Why the base solution of T failed (code 1-3 of ``ik_path.pose_ik``), in words."""
        r = T[:3, :3].ravel().tolist()
        t, d3, d5 = self.tool_offset, self.d3, self.d5
        x = float(T[0, 3]) - t * r[2]  # wrist centre = TCP - tool_offset * z7
        y = float(T[1, 3]) - t * r[5]
        z = float(T[2, 3]) - t * r[8] - self.shoulder_height
        L2 = x * x + y * y + z * z
        if code == 1:
            return (
                f"wrist centre at distance {math.sqrt(L2):.4f} m from the shoulder is beyond the "
                f"reach d3 + d5 = {d3 + d5:.4f} m"
            )
        if code == 2:
            return (
                f"wrist centre at distance {math.sqrt(L2):.4f} m from the shoulder is closer than "
                f"|d3 - d5| = {abs(d3 - d5):.4f} m"
            )
        return (
            f"singular: wrist centre on the shoulder axis z0 (distance {math.hypot(x, y):.2e} "
            "m), the reference plane of the arm angle is undefined"
        )

    def _clip(self, q: list[float]) -> np.ndarray:
        return np.minimum(np.maximum(np.array(q), self.q_min), self.q_max)

    def _nearest(self, Tc: np.ndarray, psi: float, q_ref: object) -> np.ndarray:
        """The feasible branch closest to q_ref by the scalar sum of squares (the kernel found
        two branches as close as rounding can tell: ``ik_path.NEAR_TIE``), clipped."""
        best, best_d = None, math.inf
        for qb in pose_branches(Tc, psi, self._prm, False, False)[1].tolist():
            dist = sum((qb[i] - q_ref[i]) ** 2 for i in range(7))  # type: ignore[index]
            if dist < best_d:
                best, best_d = qb, dist
        return self._clip(best)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ public API
    def _psi_or_raise(self, T: object, psi: object) -> float:
        """psi as a float; a non-finite or non-numeric one raises, after a malformed pose
        (which is reported first)."""
        try:
            p = float(psi)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            p = math.nan
        if not math.isfinite(p):
            self._check_pose(T)  # a malformed pose is reported first
            p = self._check_psi(psi)  # raises
        return p

    def ik(
        self,
        T_base_tcp: np.ndarray,
        psi: float,
        *,
        q_ref: np.ndarray | None = None,
        search_psi: bool = True,
        return_psi: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, float]:
        """Joint angles for a TCP pose and an arm angle; see the module docstring.

        The work is ``ik_path.pose_ik`` (compiled, the same operations in the same order as
        the scalar formulas of this module's history, bit for bit); a pose that is not a
        clear rotation gets the full check and its message.

        Args:
            T_base_tcp: TCP pose in the base frame, shape (4, 4).
            psi: arm angle [rad].
            q_ref: optional reference configuration [rad], shape (7,).
            search_psi: search the nearest feasible arm angle if psi has no feasible branch.
            return_psi: also return the arm angle used [rad].

        Returns:
            q [rad], shape (7,) within the joint limits (or (q, psi_used)).

        Raises:
            UnreachableError: out of reach, only limit-violating solutions, singular.
        """
        T = T_base_tcp
        p = self._psi_or_raise(T, psi)
        qr = q_ref
        if qr is not None and not (
            type(qr) is np.ndarray
            and qr.dtype is _F64
            and qr.shape == (7,)
            and qr.flags.c_contiguous
        ):
            qr = np.ascontiguousarray(q_ref, dtype=float)
            if qr.shape != (7,):
                raise InvalidInputError(f"q_ref must have shape (7,), got shape {qr.shape}")
        if type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4) and T.flags.c_contiguous:
            Tc = T
            code, q = pose_ik(T, p, self._prm, qr, True)
            if code == CHECK_POSE:
                T = Tc = self._check_pose_full(T)  # raises, or the same array
                code, q = pose_ik(Tc, p, self._prm, qr, False)
        else:
            T = self._check_pose_full(T)
            Tc = np.ascontiguousarray(T)
            code, q = pose_ik(Tc, p, self._prm, qr, False)
        if code == 0:
            return (q, p) if return_psi else q
        if code == NEAR_TIE:
            q = self._nearest(Tc, p, q_ref)
            return (q, p) if return_psi else q
        if code != NO_BRANCH:
            raise UnreachableError(self._reason(code, T), position=T[:3, 3], pose=T)
        if q[3] > self._qmax[3] + _TOL_LIMIT:
            raise UnreachableError(
                f"elbow angle |q4| = {q[3]:.4f} rad exceeds its limit {self._qmax[3]:.4f} rad "
                "for every arm angle (wrist centre too close to the shoulder)",
                position=T[:3, 3],
                pose=T,
            )
        if not search_psi:
            raise UnreachableError(
                f"no IK branch within the joint limits at arm angle psi = {p:.4f} rad "
                f"(base branch q = {np.array2string(q, precision=3)})",
                position=T[:3, 3],
                pose=T,
            )
        psi2 = self._search_psi(T, p)
        if psi2 is None:
            raise UnreachableError(
                "no arm angle gives a solution within the joint limits "
                f"(searched a {math.degrees(_PSI_GRID_STEP):.1f} deg grid)",
                position=T[:3, 3],
                pose=T,
            )
        code, q = pose_ik(Tc, psi2, self._prm, qr, False)
        if code == NEAR_TIE:
            q = self._nearest(Tc, psi2, q_ref)
        elif code != 0:  # pragma: no cover - the grid said it is feasible
            raise UnreachableError("arm-angle search inconsistent", position=T[:3, 3], pose=T)
        return (q, psi2) if return_psi else q

    def _search_psi(self, T: np.ndarray, psi: float) -> float | None:
        """Nearest arm angle to psi (on a grid) that has a feasible branch."""
        k = np.arange(1, int(round(_PI / _PSI_GRID_STEP)) + 1)
        deltas = np.empty(2 * k.size)
        deltas[0::2] = k * _PSI_GRID_STEP
        deltas[1::2] = -k * _PSI_GRID_STEP
        psis = psi + deltas
        Ts = np.broadcast_to(T, (psis.size, 4, 4))
        q, ok, _ = self._batch_core(Ts, psis)
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return None
        return float(psis[idx[0]])

    def ik_all(self, T_base_tcp: np.ndarray, psi: float) -> np.ndarray:
        """All branches within the joint limits, shape (K, 7), K in 0..8, in BRANCH_ORDER.

        Raises:
            UnreachableError: out of reach or singular.
        """
        T = T_base_tcp
        p = self._psi_or_raise(T, psi)
        if type(T) is np.ndarray and T.dtype is _F64 and T.shape == (4, 4) and T.flags.c_contiguous:
            code, branches = pose_branches(T, p, self._prm, True, True)
        else:
            code = CHECK_POSE
        if code == CHECK_POSE:
            T = self._check_pose_full(T)
            code, branches = pose_branches(np.ascontiguousarray(T), p, self._prm, False, True)
        if code != 0:
            raise UnreachableError(self._reason(code, T), position=T[:3, 3], pose=T)
        return branches

    def arm_angle(self, q: np.ndarray) -> float:
        """Arm angle psi of a configuration [rad] in (-pi, pi] (module docstring).

        Args:
            q: joint angles [rad], shape (7,) (validated by the caller).

        Raises:
            UnreachableError: wrist centre on the shoulder axis (psi undefined).
        """
        q1, q2, q3, q4 = (float(v) for v in q[:4])
        # R_0^3(q) from the DH product of Table 2.1 (columns x3, y3, z3)
        c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
        c3, s3 = math.cos(q3), math.sin(q3)
        ex2, ey2 = (c1 * c2, s1 * c2, s2), (-s1, c1, 0.0)  # R_0^2 e_x, R_0^2 e_y
        x3 = tuple(c3 * ex2[i] + s3 * ey2[i] for i in range(3))
        y3 = (c1 * s2, s1 * s2, -c2)
        z3 = tuple(-s3 * ex2[i] + c3 * ey2[i] for i in range(3))
        # canonical branch q4 >= 0 (frame 3 turned by pi about y3 = flip of q4); copysign so
        # that the flipped branch of a stretched arm (q4 = -0.0) keeps its arm angle
        if math.copysign(1.0, q4) < 0.0:
            x3 = tuple(-v for v in x3)
            z3 = tuple(-v for v in z3)
            q4 = -q4
        c4, s4 = math.cos(q4), math.sin(q4)
        d3, d5 = self.d3, self.d5
        u, vv = d5 * s4, -d3 - d5 * c4  # Eq. (2.10): x_sw = R_0^3 (l_se,3 + R_3^4 l_ew,4)
        x = x3[0] * u + y3[0] * vv
        y = x3[1] * u + y3[1] * vv
        z = x3[2] * u + y3[2] * vv
        rxy = math.hypot(x, y)
        if rxy < _EPS_AXIS:
            raise UnreachableError(
                "singular: wrist centre on the shoulder axis z0, arm angle undefined",
                position=(x, y, z + self.shoulder_height),
            )
        q1o = math.atan2(y, x)
        q2o = math.atan2(-rxy, z) + math.atan2(d5 * s4, d3 + d5 * c4)
        co1, so1, co2, so2 = math.cos(q1o), math.sin(q1o), math.cos(q2o), math.sin(q2o)
        ox, oy, oz = (co1 * co2, so1 * co2, so2), (co1 * so2, so1 * so2, -co2), (-so1, co1, 0.0)
        # R_0^w = R_0^3 (R_0^{3,o})^T, Eq. (2.15)
        W = [[x3[i] * ox[j] + y3[i] * oy[j] + z3[i] * oz[j] for j in range(3)] for i in range(3)]
        L = math.sqrt(x * x + y * y + z * z)
        e = (x / L, y / L, z / L)
        sin_psi = 0.5 * (
            e[0] * (W[2][1] - W[1][2]) + e[1] * (W[0][2] - W[2][0]) + e[2] * (W[1][0] - W[0][1])
        )
        cos_psi = 0.5 * (W[0][0] + W[1][1] + W[2][2] - 1.0)
        return math.atan2(sin_psi, cos_psi)

    # ------------------------------------------------------------------ batch
    def _batch_core(
        self, T: np.ndarray, psi: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised IK without arm-angle search.

        Returns:
            q (N, 7) (NaN where not ok), ok (N,) bool, code (N,) int: 0 ok, 1 beyond reach,
            2 too close (|d3 - d5|), 3 wrist on the shoulder axis, 4 no branch within limits.
        """
        d3, d5 = self.d3, self.d5
        R = T[:, :3, :3]
        t = self.tool_offset
        x = T[:, 0, 3] - t * R[:, 0, 2]
        y = T[:, 1, 3] - t * R[:, 1, 2]
        z = T[:, 2, 3] - t * R[:, 2, 2] - self.shoulder_height
        L2 = x * x + y * y + z * z
        c4 = (L2 - d3 * d3 - d5 * d5) / (2.0 * d3 * d5)  # Eq. (2.17)
        code = np.zeros(T.shape[0], dtype=np.int8)
        code[c4 > 1.0 + _TOL_REACH] = 1
        code[c4 < -1.0 - _TOL_REACH] = 2
        rxy = np.hypot(x, y)
        code[(code == 0) & (rxy < _EPS_AXIS)] = 3
        c4 = np.clip(c4, -1.0, 1.0)
        q4 = np.arccos(c4)
        s4 = np.sin(q4)
        q1o = np.arctan2(y, x)
        q2o = np.arctan2(-rxy, z) + np.arctan2(d5 * s4, d3 + d5 * c4)  # Eq. (2.18)
        c1, s1, c2, s2 = np.cos(q1o), np.sin(q1o), np.cos(q2o), np.sin(q2o)
        zero = np.zeros_like(c1)
        o = np.stack(
            [
                np.stack([c1 * c2, c1 * s2, -s1], -1),
                np.stack([s1 * c2, s1 * s2, c1], -1),
                np.stack([s2, -c2, zero], -1),
            ],
            -2,
        )  # R_0^{3,o}
        L = np.sqrt(L2)
        L[L == 0.0] = 1.0
        e = np.stack([x / L, y / L, z / L], -1)
        sp, cp = np.sin(psi), np.cos(psi)
        S = np.zeros(e.shape[:1] + (3, 3))
        S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -e[:, 2], e[:, 1], -e[:, 0]
        S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = e[:, 2], -e[:, 1], e[:, 0]
        S2 = e[:, :, None] * e[:, None, :]
        S2[:, [0, 1, 2], [0, 1, 2]] -= 1.0  # S(e)^2 = e e^T - I
        W = sp[:, None, None] * S + (1.0 - cp)[:, None, None] * S2  # Eq. (2.11)
        W[:, [0, 1, 2], [0, 1, 2]] += 1.0
        a = np.matmul(W, o)  # Eq. (2.15)
        # shoulder, Eq. (2.22), (2.23a), (2.23b)
        q1, q2, q3, coupled_sh = _spherical_angles_np(
            a[:, 0, 1], a[:, 1, 1], -a[:, 2, 1], a[:, :, 0], a[:, 1, 0], a[:, 0, 0]
        )
        R34 = np.zeros_like(a)
        R34[:, 0, 0], R34[:, 0, 2] = c4, s4
        R34[:, 1, 0], R34[:, 1, 2] = s4, -c4
        R34[:, 2, 1] = 1.0
        b = np.matmul(a, R34)
        m = np.matmul(np.swapaxes(b, 1, 2), R)  # Eq. (2.24)
        # wrist, Eq. (2.28a), (2.28b), (2.28c)
        q5, q6, q7, coupled_wr = _spherical_angles_np(
            -m[:, 0, 2], -m[:, 1, 2], m[:, 2, 2], m[:, :, 0], m[:, 1, 0], m[:, 0, 0]
        )
        base = np.stack([q1, q2, q3, q4, q5, q6, q7], -1)

        lo, hi = self.q_min, self.q_max
        # Thesis repair sequence, Eq. (2.29)-(2.30), vectorised
        out = (base[:, 0] < lo[0]) | (base[:, 0] > hi[0])
        bits = out.astype(np.int8)
        q3r = _wrap_np(base[:, 2] + _PI * out)
        out = (q3r < lo[2]) | (q3r > hi[2])
        bits |= 2 * out.astype(np.int8)
        q5r = _wrap_np(base[:, 4] + _PI * out)
        out = (q5r < lo[4]) | (q5r > hi[4])
        f6 = out.copy()
        q7r = _wrap_np(base[:, 6] + _PI * out)
        out = (q7r < lo[6]) | (q7r > hi[6])
        f6 ^= out
        bits |= 4 * f6.astype(np.int8)

        branches = np.empty((T.shape[0], 8, 7))
        for k in range(8):
            qb = base.copy()
            if k & 1:
                qb[:, 0] += _PI
                qb[:, 1] *= -1.0
                qb[:, 2] += _PI
            if k & 2:
                qb[:, 2] += _PI
                qb[:, 3] *= -1.0
                qb[:, 4] += _PI
            if k & 4:
                qb[:, 4] += _PI
                qb[:, 5] *= -1.0
                qb[:, 6] += _PI
            qb[:, 0::2] = _wrap_np(qb[:, 0::2])
            half = 0.5 * _wrap_np(qb[:, 0] + qb[:, 2])
            qb[coupled_sh, 0] = qb[coupled_sh, 2] = half[coupled_sh]
            half = 0.5 * _wrap_np(qb[:, 4] + qb[:, 6])
            qb[coupled_wr, 4] = qb[coupled_wr, 6] = half[coupled_wr]
            branches[:, k] = qb
        feas = ((branches >= lo - _TOL_LIMIT) & (branches <= hi + _TOL_LIMIT)).all(-1)
        rows = np.arange(T.shape[0])
        choice = bits.astype(np.intp)
        thesis_ok = feas[rows, choice]
        order = np.array(BRANCH_ORDER)
        feas_ordered = feas[:, order]
        first = order[np.argmax(feas_ordered, axis=1)]
        choice = np.where(thesis_ok, choice, first)
        ok = feas[rows, choice] & (code == 0)
        code[(code == 0) & ~ok] = 4
        q = np.clip(branches[rows, choice], lo, hi)
        q[~ok] = np.nan
        return q, ok, code

    def ik_batch(
        self,
        T_base_tcp: np.ndarray,
        psi: np.ndarray | float,
        *,
        on_failure: Literal["raise", "mask"] = "raise",
        search_psi: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised IK for N poses; row k equals ``ik(T[k], psi[k])``.

        Args:
            T_base_tcp: poses, shape (N, 4, 4).
            psi: arm angles [rad], shape (N,) or scalar.
            on_failure: ``"raise"`` raises UnreachableError with ``point_index`` of the first
                failing pose; ``"mask"`` returns NaN rows with ``valid[k] = False``.
            search_psi: rows without a feasible branch at psi[k] fall back to the scalar
                :meth:`ik` with the arm-angle search.

        Returns:
            q (N, 7) [rad], valid (N,) bool.
        """
        if on_failure not in ("raise", "mask"):
            raise InvalidInputError(f"on_failure must be 'raise' or 'mask', got {on_failure!r}")
        try:
            T = np.asarray(T_base_tcp, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError("T_base_tcp must be an (N, 4, 4) float array") from exc
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise InvalidInputError(f"T_base_tcp must have shape (N, 4, 4), got {T.shape}")
        n = T.shape[0]
        psi_arr = np.asarray(psi, dtype=float)
        if psi_arr.ndim == 0:
            psi_arr = np.full(n, float(psi_arr))
        if psi_arr.shape != (n,):
            raise InvalidInputError(f"psi must be a scalar or shape ({n},), got {psi_arr.shape}")
        finite = np.isfinite(T).all(axis=(1, 2)) & np.isfinite(psi_arr)
        if not finite.all():
            k = int(np.flatnonzero(~finite)[0])
            raise InvalidInputError(f"pose {k}: T_base_tcp (4, 4) and psi must be finite")
        R = T[:, :3, :3]
        orth = np.abs(np.matmul(np.swapaxes(R, 1, 2), R) - np.eye(3)).max(axis=(1, 2))
        bad = (orth > 1e-6) | (np.abs(T[:, 3] - (0.0, 0.0, 0.0, 1.0)).max(axis=1) > 1e-9)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(f"pose {k}: not a homogeneous transform with a rotation")
        q, ok, code = self._batch_core(T, psi_arr)
        if search_psi:
            for k in np.flatnonzero(code == 4):
                try:
                    q[k] = self.ik(T[k], psi_arr[k])
                    ok[k] = True
                except UnreachableError:
                    pass
        if on_failure == "raise" and not ok.all():
            k = int(np.flatnonzero(~ok)[0])
            try:
                self.ik(T[k], psi_arr[k], search_psi=search_psi)
                reason = "no solution"  # pragma: no cover
            except UnreachableError as exc:
                reason = exc.reason
            raise UnreachableError(reason, position=T[k, :3, 3], point_index=k, pose=T[k])
        return q, ok
