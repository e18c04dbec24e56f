"""Parallel transport (rotation-minimising) frame along a curve, thesis §3.3.1, Eq. (3.11)-(3.19).

Column order of every frame matrix: ``(e_par, e_perp, e_pitch)`` = (e∥, e⊥, e⋔), where
``e_par`` is the unit tangent (3.11), ``e_perp`` the first normal and ``e_pitch = e_par x e_perp``
(3.19). The normals obey ``e_i' = kappa_i e_par`` (3.12) with ``kappa_i = -(e_par')^T e_i``
(3.16): they turn only as much as needed to stay normal to the curve (no twist about the
tangent).

Two ways to compute it:

* :func:`pt_discrete_update` - the thesis' discrete least-squares update (3.18), first order in the
  step (it projects the previous normal onto the new normal plane);
* :class:`ParallelTransportFrame` - the rotation-minimising frame precomputed along the whole
  path with the double reflection method (Wang, Jüttler, Zheng, Liu 2008, "Computation of
  rotation minimizing frames", ACM TOG 27(1)), 4th-order accurate in the sample spacing, so that
  the frame is a function of theta (not of the history of theta*). Between samples
  :meth:`ParallelTransportFrame.frame` applies *one* double-reflection step from the left sample
  to the exact point and tangent at theta: continuous in theta (the step lands exactly on the next
  sample's precomputed normal), error O(h^4) like the samples (local error of one step is
  O(h^5)), cost: one curve evaluation + ~60 float operations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.frames._common import PACK9 as _PACK9
from ropewind.frames._common import (
    check_curve,
    check_theta,
    check_thetas,
    curve_flat_derivatives,
    default_normal,
)
from ropewind.frames._common import read12 as _read12

__all__ = ["pt_discrete_update", "ParallelTransportFrame", "parallel_transport"]

#: Default number of precomputed samples on [0, 1] (uniform in theta).
DEFAULT_N_SAMPLES = 2001
#: Below this chord length [m] a double-reflection step degenerates; the projection (3.18) is
#: used instead (its error for such a step is far below rounding of the frame).
_MIN_CHORD_SQ = 1e-18
#: A tangent with |sigma'| below this [m per unit theta] makes the frame undefined.
_MIN_SPEED = 1e-12


def pt_discrete_update(e_perp_prev: Any, e_par: Any) -> np.ndarray:
    """One step of the thesis' discrete parallel transport, Eq. (3.18).

    ``e_perp_k = (e_perp_{k-1} - (e_par_k^T e_perp_{k-1}) e_par_k) / sqrt(1 - (e_par_k^T
    e_perp_{k-1})^2)``: the least-squares solution of the discretised DAE (3.13), i.e. the
    projection of the previous normal onto the normal plane of the new tangent. It converges to
    the rotation-minimising frame with first order in the step. ``e_pitch_k = e_par_k x
    e_perp_k`` (Eq. 3.19) completes the frame.

    Args:
        e_perp_prev: previous unit normal e⊥_{k-1}, shape (3,).
        e_par: new unit tangent e∥_k, shape (3,) (normalised here).

    Returns:
        The new unit normal e⊥_k, shape (3,).

    Raises:
        InvalidInputError: on wrong shapes, non-finite values, or ``e_perp_prev`` parallel to
            ``e_par`` (the projection vanishes).
    """
    u = np.asarray(e_perp_prev, dtype=float)
    t = np.asarray(e_par, dtype=float)
    if (
        u.shape != (3,)
        or t.shape != (3,)
        or not (np.all(np.isfinite(u)) and np.all(np.isfinite(t)))
    ):
        raise InvalidInputError(
            f"e_perp_prev and e_par must be finite vectors of shape (3,), got {u.shape}, {t.shape}"
        )
    nt = float(np.linalg.norm(t))
    if nt < 1e-12:
        raise InvalidInputError("e_par must be a nonzero tangent vector")
    t = t / nt
    v = u - float(t @ u) * t  # Eq. (3.18) numerator
    # Eq. (3.18) denominator sqrt(1 - (e_par^T e_perp)^2) equals |numerator| for unit inputs; the
    # norm is used so that the result stays unit under rounding (no drift over many steps).
    nv = float(np.linalg.norm(v))
    if nv < 1e-12:
        raise InvalidInputError(
            "e_perp_prev is parallel to e_par: the normal plane projection vanishes"
        )
    return v / nv


def _double_reflection(
    x0: tuple[float, float, float],
    t0: tuple[float, float, float],
    r0: tuple[float, float, float],
    x1: tuple[float, float, float],
    t1: tuple[float, float, float],
) -> tuple[float, float, float]:
    """One double-reflection step (Wang et al. 2008, Algorithm "double reflection").

    Transports the unit normal ``r0`` at point ``x0`` with unit tangent ``t0`` to the point ``x1``
    with unit tangent ``t1``. Plain float math (hot path). The result is re-orthogonalised against
    ``t1`` and normalised (exact in exact arithmetic; removes rounding drift).
    """
    v1x, v1y, v1z = x1[0] - x0[0], x1[1] - x0[1], x1[2] - x0[2]
    c1 = v1x * v1x + v1y * v1y + v1z * v1z
    rx, ry, rz = r0
    t1x, t1y, t1z = t1
    if c1 > _MIN_CHORD_SQ:
        # first reflection, in the bisecting plane of x0 and x1
        k = 2.0 / c1
        a = k * (v1x * rx + v1y * ry + v1z * rz)
        rx, ry, rz = rx - a * v1x, ry - a * v1y, rz - a * v1z
        b = k * (v1x * t0[0] + v1y * t0[1] + v1z * t0[2])
        tlx, tly, tlz = t0[0] - b * v1x, t0[1] - b * v1y, t0[2] - b * v1z
        # second reflection, mapping the reflected tangent onto t1
        v2x, v2y, v2z = t1x - tlx, t1y - tly, t1z - tlz
        c2 = v2x * v2x + v2y * v2y + v2z * v2z
        if c2 > 1e-300:
            a = 2.0 / c2 * (v2x * rx + v2y * ry + v2z * rz)
            rx, ry, rz = rx - a * v2x, ry - a * v2y, rz - a * v2z
    # (for a vanishing chord the step reduces to the projection of Eq. (3.18))
    d = rx * t1x + ry * t1y + rz * t1z
    rx, ry, rz = rx - d * t1x, ry - d * t1y, rz - d * t1z
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    return (rx / n, ry / n, rz / n)


class ParallelTransportFrame:
    """Rotation-minimising frame (e∥, e⊥, e⋔) precomputed along a whole curve.

    Setup samples the curve at ``n_samples`` parameters uniform on [0, 1] and transports the
    initial normal with the double reflection method (4th order in the spacing
    ``h = 1/(n_samples - 1)``). Evaluation at any theta applies one double-reflection step from
    the sample at or left of theta to the exact point and tangent at theta (one curve evaluation,
    no search: the grid is uniform). The frame is continuous in theta and a function of theta
    only; its error against the exact rotation-minimising frame is O(h^4) everywhere (measured
    on a helix in ``tests/frames/test_parallel_transport.py``).

    Args:
        curve: a Curve (``curve(theta, order)``, ``curve.derivatives(theta) -> (4, 3)``,
            ``curve.length``), regular (``sigma' != 0``) on [0, 1]. Only the protocol is used.
        n_samples: number of precomputed samples, >= 2.
        e_perp0: initial first normal e⊥(0), shape (3,), or None. A given vector is projected onto
            the normal plane of e∥(0) and normalised. None: the deterministic default
            ``e⊥(0) = (e∥(0) x z)/|e∥(0) x z|`` (world z; world x if the tangent is within ~5.7 deg
            of vertical), which makes ``e⋔(0)`` the downward normal (spool axis towards -z).

    Raises:
        InvalidInputError: for a curve not following the protocol, a singular curve
            (``|sigma'| ~ 0`` at a sample), ``n_samples < 2``, or a bad ``e_perp0``.
    """

    def __init__(self, curve: Any, n_samples: int = DEFAULT_N_SAMPLES, e_perp0: Any = None) -> None:
        check_curve(curve)
        if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 2:
            raise InvalidInputError(f"n_samples must be an integer >= 2, got {n_samples!r}")
        n = int(n_samples)
        self.curve = curve
        self.n_samples = n
        th = np.linspace(0.0, 1.0, n)
        X = np.asarray(curve(th, 0), dtype=float).reshape(n, 3)
        D = np.asarray(curve(th, 1), dtype=float).reshape(n, 3)
        speed = np.linalg.norm(D, axis=1)
        bad = np.flatnonzero(~(speed > _MIN_SPEED))
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(
                f"curve is singular at theta = {th[i]:.6g} (|sigma'| = {speed[i]:.3g}): "
                "the tangent e_par of Eq. (3.11) is undefined"
            )
        T = D / speed[:, None]  # Eq. (3.11)
        t0 = tuple(T[0].tolist())
        if e_perp0 is None:
            r = default_normal(*t0)
        else:
            u = np.asarray(e_perp0, dtype=float)
            if u.shape != (3,) or not np.all(np.isfinite(u)):
                raise InvalidInputError(f"e_perp0 must be a finite vector of shape (3,), got {u!r}")
            v = u - float(u @ T[0]) * T[0]
            nv = float(np.linalg.norm(v))
            if nv < 1e-9 * max(float(np.linalg.norm(u)), 1e-300):
                raise InvalidInputError(
                    "e_perp0 is (nearly) parallel to the initial tangent e_par(0); it must have a "
                    "component in the normal plane"
                )
            r = tuple((v / nv).tolist())
        xs = [tuple(row) for row in X.tolist()]
        ts = [tuple(row) for row in T.tolist()]
        rs = [r]
        for i in range(n - 1):
            r = _double_reflection(xs[i], ts[i], r, xs[i + 1], ts[i + 1])
            rs.append(r)
        self._x = xs
        self._t = ts
        self._r = rs
        self._thetas = th.tolist()
        self._flat = curve_flat_derivatives(curve)
        self._scale = float(n - 1)
        self._last = n - 1
        #: last evaluated point sigma(theta) [m], 3 floats (hot path read-back, e.g. for the spool)
        self.last_position: tuple[float, float, float] = xs[0]

    # -- sample data ---------------------------------------------------------------------------
    @property
    def sample_thetas(self) -> np.ndarray:
        """Parameters of the precomputed samples, shape (n_samples,)."""
        return np.array(self._thetas)

    @property
    def sample_frames(self) -> np.ndarray:
        """Precomputed frames at :attr:`sample_thetas`, shape (n_samples, 3, 3), columns
        (e∥, e⊥, e⋔)."""
        t = np.array(self._t)
        r = np.array(self._r)
        b = np.cross(t, r)  # Eq. (3.19)
        return np.stack((t, r, b), axis=2)

    # -- evaluation ------------------------------------------------------------------------------
    def _frame_at(self, theta: float, d: tuple[float, ...]) -> tuple[float, ...]:
        """The frame as 9 floats (row-major) from the 12 curve derivatives ``d`` at theta."""
        p = (d[0], d[1], d[2])
        s1x, s1y, s1z = d[3], d[4], d[5]
        n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
        tx, ty, tz = s1x / n1, s1y / n1, s1z / n1  # Eq. (3.11)
        i = int(theta * self._scale)
        if i >= self._last:
            i = self._last - 1
        if theta == self._thetas[i + 1]:
            i += 1
        if theta == self._thetas[i]:
            rx, ry, rz = _double_reflection(p, self._t[i], self._r[i], p, (tx, ty, tz))
        else:
            rx, ry, rz = _double_reflection(self._x[i], self._t[i], self._r[i], p, (tx, ty, tz))
        # Eq. (3.19): e_pitch = e_par x e_perp
        bx, by, bz = ty * rz - tz * ry, tz * rx - tx * rz, tx * ry - ty * rx
        self.last_position = p
        return (tx, rx, bx, ty, ry, by, tz, rz, bz)

    def _eval(self, theta: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Curve derivatives at theta (12 floats) and the frame as 9 floats (row-major)."""
        d = self._flat(theta)
        return d, self._frame_at(theta, d)

    def frame_tuple(self, theta: float) -> tuple[float, ...]:
        """Hot-path frame at theta as 9 floats, row-major ``R[0,0], R[0,1], ..., R[2,2]``.

        Args:
            theta: path parameter in [0, 1].

        Returns:
            The frame (columns e∥, e⊥, e⋔), row-major, no array allocated.
        """
        if not (0.0 <= theta <= 1.0):
            check_theta(theta)
        return self._eval(theta)[1]

    def frame(self, theta: float) -> np.ndarray:
        """Parallel transport frame at theta.

        Args:
            theta: path parameter in [0, 1].

        Returns:
            Rotation matrix, shape (3, 3), columns (e∥, e⊥, e⋔) in the base frame.

        Raises:
            InvalidInputError: if theta is outside [0, 1] or not finite.
        """
        return np.array(self.frame_tuple(check_theta(theta))).reshape(3, 3)

    def frame_and_derivative(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """Frame and its derivative with respect to theta (hot path for the controller).

        The derivative uses the exact curve derivatives: ``e_par' = (sigma'' - (e_par^T sigma'')
        e_par)/|sigma'|`` and ``e_i' = kappa_i e_par`` with ``kappa_i = -(e_par')^T e_i``
        (Eq. 3.12, 3.16), i.e. the derivative of the exact rotation-minimising frame through the
        evaluated frame. It agrees with the derivative of :meth:`frame` up to O(h^4).

        Args:
            theta: path parameter in [0, 1].

        Returns:
            ``(R, dR_dtheta)``, both shape (3, 3): columns (e∥, e⊥, e⋔) and their derivatives
            [1 per unit theta].
        """
        if not (0.0 <= theta <= 1.0):
            check_theta(theta)
        R, dR = self.frame_and_derivative_tuple(theta)
        return np.array(R).reshape(3, 3), np.array(dR).reshape(3, 3)

    def frame_and_derivative_tuple(
        self, theta: float
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Like :meth:`frame_and_derivative` but as two 9-float row-major tuples (no arrays)."""
        d = self._flat(theta)
        return self._fd_at(theta, d)

    def _fd_at(
        self, theta: float, d: tuple[float, ...]
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        R = self._frame_at(theta, d)
        tx, rx, bx, ty, ry, by, tz, rz, bz = R
        s1x, s1y, s1z, s2x, s2y, s2z = d[3:9]
        n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
        ts2 = tx * s2x + ty * s2y + tz * s2z
        # e_par' = (sigma'' - (e_par^T sigma'') e_par) / |sigma'|
        dtx = (s2x - ts2 * tx) / n1
        dty = (s2y - ts2 * ty) / n1
        dtz = (s2z - ts2 * tz) / n1
        kr = -(dtx * rx + dty * ry + dtz * rz)  # Eq. (3.16), i = perp
        kb = -(dtx * bx + dty * by + dtz * bz)  # Eq. (3.16), i = pitch
        # Eq. (3.12): e_i' = kappa_i e_par
        dR = (dtx, kr * tx, kb * tx, dty, kr * ty, kb * ty, dtz, kr * tz, kb * tz)
        return R, dR

    def frame_and_derivative_at(
        self, theta: float, derivs: Any, R_out: np.ndarray, dR_out: np.ndarray
    ) -> None:
        """Hot path: frame and derivative at theta from given curve derivatives, into buffers.

        Same numbers as :meth:`frame_and_derivative` (theta), but the curve is not evaluated:
        ``derivs`` are sigma, sigma', sigma'', sigma''' at theta, e.g. the ``derivs`` of the
        :class:`~ropewind.path.projection.ProjectionState` of the same step. No validation.

        Args:
            theta: path parameter in [0, 1] at which ``derivs`` were evaluated.
            derivs: curve derivatives [m], C-contiguous float64 array of shape (4, 3) (rows
                sigma, sigma', sigma'', sigma''') or the same 12 floats as a row-major tuple
                (``ProjectionState.derivs_flat``, skips reading the array).
            R_out: output, C-contiguous float64 array (3, 3): columns (e∥, e⊥, e⋔).
            dR_out: output, C-contiguous float64 array (3, 3): their theta-derivatives
                [1 per unit theta].
        """
        d = derivs if type(derivs) is tuple else _read12(derivs)
        R, dR = self._fd_at(theta, d)
        _PACK9(R_out, 0, *R)
        _PACK9(dR_out, 0, *dR)

    def frames(self, thetas: Any) -> np.ndarray:
        """Frames at several parameters.

        Args:
            thetas: path parameters in [0, 1], shape (M,), non-decreasing.

        Returns:
            Rotation matrices, shape (M, 3, 3), columns (e∥, e⊥, e⋔).
        """
        th = check_thetas(thetas)
        out = np.empty((th.size, 9))
        for k, t in enumerate(th.tolist()):
            out[k] = self._eval(t)[1]
        return out.reshape(-1, 3, 3)


def parallel_transport(
    curve: Any, thetas: Any, n_samples: int = DEFAULT_N_SAMPLES, e_perp0: Any = None
) -> np.ndarray:
    """Parallel transport frames along a curve (batch form of :class:`ParallelTransportFrame`).

    Args:
        curve: a Curve on [0, 1] (see :class:`ParallelTransportFrame`).
        thetas: path parameters in [0, 1], shape (M,), non-decreasing.
        n_samples: samples of the precomputed rotation-minimising frame.
        e_perp0: initial normal e⊥(0), shape (3,), or None for the documented default.

    Returns:
        Frames, shape (M, 3, 3), columns (e∥, e⊥, e⋔). The frame at a parameter does not
        depend on the other entries of ``thetas`` (it is transported from theta = 0).
    """
    th = check_thetas(thetas)
    return ParallelTransportFrame(curve, n_samples=n_samples, e_perp0=e_perp0).frames(th)
