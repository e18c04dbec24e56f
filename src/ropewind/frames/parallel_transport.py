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

The arithmetic is compiled with numba (``cache=True``): :func:`_double_reflection` (used by the
precomputation and the evaluation), :func:`pt_frame_kernel` (the frame at theta from the curve
derivatives there) and :func:`pt_frame_and_derivative_kernel`. Every public method calls them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.frames.common import (
    as_derivs,
    check_curve,
    check_theta,
    check_thetas,
    default_normal,
)
from ropewind.layout import Layout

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


# ---------------------------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------------------------
# Table of a ParallelTransportFrame (float64, shape (n_samples + 1, PT_ROW.size())): row
# i < n_samples = sample i; the last row is scratch: its first three entries hold the last
# evaluated point sigma(theta) (``last_position``).
PT_ROW = Layout("parallel transport table row", point=(3,), e_par=(3,), e_perp=(3,), theta=(1,))
_X, _T, _RN, _TH = (PT_ROW.offset(f) for f in PT_ROW.fields)


@njit(cache=True, nogil=True)
def _double_reflection(  # pragma: no cover - compiled
    x0x, x0y, x0z, t0x, t0y, t0z, rx, ry, rz, x1x, x1y, x1z, t1x, t1y, t1z
):
    """One double-reflection step (Wang et al. 2008, Algorithm "double reflection").

    Transports the unit normal ``r`` at point ``x0`` with unit tangent ``t0`` to the point ``x1``
    with unit tangent ``t1``. The result is re-orthogonalised against ``t1`` and normalised
    (exact in exact arithmetic; removes rounding drift).
    """
    v1x, v1y, v1z = x1x - x0x, x1y - x0y, x1z - x0z
    c1 = v1x * v1x + v1y * v1y + v1z * v1z
    if c1 > _MIN_CHORD_SQ:
        # first reflection, in the bisecting plane of x0 and x1
        k = 2.0 / c1
        a = k * (v1x * rx + v1y * ry + v1z * rz)
        rx, ry, rz = rx - a * v1x, ry - a * v1y, rz - a * v1z
        b = k * (v1x * t0x + v1y * t0y + v1z * t0z)
        tlx, tly, tlz = t0x - b * v1x, t0y - b * v1y, t0z - b * v1z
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


@njit(cache=True, nogil=True)
def _pt_transport(tab):  # pragma: no cover - compiled
    """Transport the normal of sample 0 along all samples of the table (setup)."""
    for i in range(tab.shape[0] - 2):
        r = tab[i]
        q = tab[i + 1]
        q[_RN], q[_RN + 1], q[_RN + 2] = _double_reflection(
            r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], q[0], q[1], q[2], q[3], q[4], q[5]
        )


@njit(cache=True, nogil=True)
def pt_frame_kernel(tab, theta, d, R):  # pragma: no cover - compiled
    """The frame at theta into ``R`` (3, 3) (columns e_par, e_perp, e_pitch) from the curve
    derivatives ``d`` (4, 3) at theta: one double-reflection step from the sample at or left of
    theta (uniform grid, no search). Also stores sigma(theta) in the scratch row."""
    n = tab.shape[0] - 1  # number of samples
    px, py, pz = d[0, 0], d[0, 1], d[0, 2]
    s1x, s1y, s1z = d[1, 0], d[1, 1], d[1, 2]
    n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
    tx, ty, tz = s1x / n1, s1y / n1, s1z / n1  # Eq. (3.11)
    i = int(theta * (n - 1))
    if i >= n - 1:
        i = n - 2
    if theta == tab[i + 1, _TH]:
        i += 1
    r = tab[i]
    if theta == r[_TH]:
        x0x, x0y, x0z = px, py, pz
    else:
        x0x, x0y, x0z = r[0], r[1], r[2]
    rx, ry, rz = _double_reflection(
        x0x, x0y, x0z, r[3], r[4], r[5], r[6], r[7], r[8], px, py, pz, tx, ty, tz
    )
    # Eq. (3.19): e_pitch = e_par x e_perp
    R[0, 0], R[0, 1], R[0, 2] = tx, rx, ty * rz - tz * ry
    R[1, 0], R[1, 1], R[1, 2] = ty, ry, tz * rx - tx * rz
    R[2, 0], R[2, 1], R[2, 2] = tz, rz, tx * ry - ty * rx
    tab[n, 0], tab[n, 1], tab[n, 2] = px, py, pz


@njit(cache=True, nogil=True)
def pt_frame_and_derivative_kernel(tab, theta, d, R, dR):  # pragma: no cover - compiled
    """:func:`pt_frame_kernel` and the theta-derivative of the frame into ``dR`` (3, 3).

    ``e_par' = (sigma'' - (e_par^T sigma'') e_par)/|sigma'|`` and ``e_i' = kappa_i e_par`` with
    ``kappa_i = -(e_par')^T e_i`` (Eq. 3.12, 3.16).
    """
    pt_frame_kernel(tab, theta, d, R)
    s1x, s1y, s1z = d[1, 0], d[1, 1], d[1, 2]
    n1 = math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
    tx, ty, tz = R[0, 0], R[1, 0], R[2, 0]
    ts2 = tx * d[2, 0] + ty * d[2, 1] + tz * d[2, 2]
    dtx = (d[2, 0] - ts2 * tx) / n1
    dty = (d[2, 1] - ts2 * ty) / n1
    dtz = (d[2, 2] - ts2 * tz) / n1
    kr = -(dtx * R[0, 1] + dty * R[1, 1] + dtz * R[2, 1])  # Eq. (3.16), i = perp
    kb = -(dtx * R[0, 2] + dty * R[1, 2] + dtz * R[2, 2])  # Eq. (3.16), i = pitch
    # Eq. (3.12): e_i' = kappa_i e_par
    dR[0, 0], dR[0, 1], dR[0, 2] = dtx, kr * tx, kb * tx
    dR[1, 0], dR[1, 1], dR[1, 2] = dty, kr * ty, kb * ty
    dR[2, 0], dR[2, 1], dR[2, 2] = dtz, kr * tz, kb * tz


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
        tab = np.zeros((n + 1, PT_ROW.size()))
        tab[:n, _X : _X + 3] = X
        tab[:n, _T : _T + 3] = T
        tab[0, _RN : _RN + 3] = r
        tab[:n, _TH] = th
        tab[n, :3] = X[0]
        _pt_transport(tab)
        self._tab = tab
        self._thetas = th.tolist()

    @property
    def last_position(self) -> tuple[float, float, float]:
        """Last evaluated point sigma(theta) [m], 3 floats."""
        return tuple(self._tab[-1, :3].tolist())

    @property
    def kernel_table(self) -> np.ndarray:
        """Table of the compiled kernels, shape (n_samples + 1, 10): per sample the point, the
        tangent e∥, the normal e⊥ and theta; the last row is scratch (``last_position``)."""
        return self._tab

    # -- sample data ---------------------------------------------------------------------------
    @property
    def sample_thetas(self) -> np.ndarray:
        """Parameters of the precomputed samples, shape (n_samples,)."""
        return np.array(self._thetas)

    @property
    def sample_frames(self) -> np.ndarray:
        """Precomputed frames at :attr:`sample_thetas`, shape (n_samples, 3, 3), columns
        (e∥, e⊥, e⋔)."""
        t = self._tab[:-1, _T : _T + 3]
        r = self._tab[:-1, _RN : _RN + 3]
        b = np.cross(t, r)  # Eq. (3.19)
        return np.stack((t, r, b), axis=2)

    # -- evaluation ------------------------------------------------------------------------------
    def _frame(self, theta: float) -> np.ndarray:
        """The frame at theta (evaluates the curve), shape (3, 3)."""
        R = np.empty((3, 3))
        pt_frame_kernel(self._tab, theta, as_derivs(self.curve.derivatives(theta)), R)
        return R

    def frame_tuple(self, theta: float) -> tuple[float, ...]:
        """The frame at theta as 9 floats, row-major ``R[0,0], R[0,1], ..., R[2,2]``.

        Args:
            theta: path parameter in [0, 1].

        Returns:
            The frame (columns e∥, e⊥, e⋔), row-major.
        """
        theta = float(theta)
        if not (0.0 <= theta <= 1.0):
            check_theta(theta)
        return tuple(self._frame(theta).ravel().tolist())

    def frame(self, theta: float) -> np.ndarray:
        """Parallel transport frame at theta.

        Args:
            theta: path parameter in [0, 1].

        Returns:
            Rotation matrix, shape (3, 3), columns (e∥, e⊥, e⋔) in the base frame.

        Raises:
            InvalidInputError: if theta is outside [0, 1] or not finite.
        """
        return self._frame(check_theta(theta))

    def frame_and_derivative(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """Frame and its derivative with respect to theta.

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
        theta = float(theta)
        if not (0.0 <= theta <= 1.0):
            check_theta(theta)
        R, dR = np.empty((3, 3)), np.empty((3, 3))
        d = as_derivs(self.curve.derivatives(theta))
        pt_frame_and_derivative_kernel(self._tab, theta, d, R, dR)
        return R, dR

    def frame_and_derivative_tuple(
        self, theta: float
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Like :meth:`frame_and_derivative` but as two 9-float row-major tuples."""
        R, dR = self.frame_and_derivative(theta)
        return tuple(R.ravel().tolist()), tuple(dR.ravel().tolist())

    def frame_and_derivative_at(
        self, theta: float, derivs: Any, R_out: np.ndarray, dR_out: np.ndarray
    ) -> None:
        """Hot path: frame and derivative at theta from given curve derivatives, into buffers.

        Same numbers as :meth:`frame_and_derivative` (theta), but the curve is not evaluated:
        ``derivs`` are sigma, sigma', sigma'', sigma''' at theta, e.g. the ``derivs`` of the
        :class:`~ropewind.path.projection.ProjectionState` of the same step. No validation; one
        compiled call (:func:`pt_frame_and_derivative_kernel`).

        Args:
            theta: path parameter in [0, 1] at which ``derivs`` were evaluated.
            derivs: curve derivatives [m], float64 array of shape (4, 3) (rows sigma, sigma',
                sigma'', sigma''') or the same 12 floats as a row-major tuple.
            R_out: output, float64 array (3, 3): columns (e∥, e⊥, e⋔).
            dR_out: output, float64 array (3, 3): their theta-derivatives [1 per unit theta].
        """
        if type(derivs) is not np.ndarray:
            derivs = as_derivs(derivs)
        pt_frame_and_derivative_kernel(self._tab, theta, derivs, R_out, dR_out)

    def frames(self, thetas: Any) -> np.ndarray:
        """Frames at several parameters.

        Args:
            thetas: path parameters in [0, 1], shape (M,), non-decreasing.

        Returns:
            Rotation matrices, shape (M, 3, 3), columns (e∥, e⊥, e⋔).
        """
        th = check_thetas(thetas)
        out = np.empty((th.size, 3, 3))
        derivatives, tab = self.curve.derivatives, self._tab
        for k, t in enumerate(th.tolist()):
            pt_frame_kernel(tab, t, as_derivs(derivatives(t)), out[k])
        return out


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
