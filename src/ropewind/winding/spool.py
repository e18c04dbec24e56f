"""Spool orientation from the path, thesis §4.5.2-4.5.3, Eq. (4.12)-(4.20).

The spool vector B (the spool axis, z of the TCP, third column of R_base_tcp) is taken from a
moving frame: the binormal of the Frenet-Serret frame (Eq. 4.2c) or e⋔ of the parallel transport
frame (Eq. 4.12c) - in both cases the third column. It is then adapted to winding (§4.5.3), in
the thesis' order:

1. projection onto the r-z plane (Eq. 4.13-4.16), ``kappa = z x r`` (4.15) removed;
2. restriction to the range between -z and r: a positive z-component is reversed. We flip only
   ``B_z`` (a mirror through the horizontal plane), as printed. Flipping the whole vector would
   also reverse the radial component, but step 4 reflects a negative radial component back, so
   both readings give the same B_d; flipping B_z keeps the radial part meaningful in between;
3. inclination angle alpha against the wrist singularity (Eq. 4.17), **corrected**: the printed
   ``B_z := min(B_z, -arctan(alpha))`` takes the arctangent of an angle and, followed by the
   normalisation (4.17b), does not give the required minimum angle. With B in the r-z plane and
   radial component ``b_r``, the angle between B and the horizontal (the radial line) is
   ``atan2(-B_z, |b_r|)``; requiring it >= alpha gives ``B_z <= -tan(alpha) |b_r|`` *before*
   normalisation (equivalently ``B_z <= -sin(alpha)`` after it). The bound uses ``|b_r|`` since
   the reflection of step 4 has not happened yet (it does not change the angle);
4. reflection through the kappa-z plane if ``B . r < 0`` (Eq. 4.18).

Each step keeps B a unit vector (4.16b, 4.17b, 4.18b). The result is
``B_d = normalise(|b_r| r - max(|b_z|, tan(alpha) |b_r|) z)``: continuous in B, in the r-z plane,
between -z and r, at least alpha below the radial direction.

Degenerate inputs: ``p`` on the z axis (``|(p_x, p_y)| < P_AXIS_TOL``): r of Eq. (4.13) is
undefined -> :class:`~ropewind.exceptions.InvalidInputError` (the TCP cannot be there: it is
inside the robot base). B parallel to kappa (projection shorter than ``PROJECTION_TOL``): the
projection direction is undefined -> B_d = -z, the spool pointing down, which is the winding
orientation for upright rods and is always in the allowed range.

Orientation error (Eq. 4.20) and its sign: see :func:`spool_axis_error`.

The formulas exist once, as the compiled kernels of :mod:`ropewind.winding.spool_kernels`
(re-exported here for compiled callers); this module holds the validated functions and the
stateful :class:`SpoolOrientation` that call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.frames import FrenetSerretGenerator, FrenetSerretParams, ParallelTransportFrame
from ropewind.frames.common import as_derivs, check_theta, check_thetas
from ropewind.frames.parallel_transport import DEFAULT_N_SAMPLES
from ropewind.path.spline_table import TabulatedCurve
from ropewind.winding.rope_plane import RopePlane, disabled_rope_plane_state
from ropewind.winding.spool_kernels import (
    ANTIPARALLEL_TOL,
    P_AXIS_TOL,
    PROJECTION_TOL,
    SP_B,
    SP_BD,
    SP_BD_OUT,
    SP_ER_OUT,
    SP_LIM,
    SP_MAXA,
    SP_NLIM,
    SP_P,
    SP_RPHI,
    SP_TAN_A,
    SPOOL_STATE,
    axis_error_kernel,
    modify_kernel,
    point_on_axis_error,
    radial_kernel,
    spool_axis_error_kernel,
    spool_finish_kernel,
    spool_frame_kernel,
    spool_outputs,
    spool_rope_finish_kernel,
    spool_run_kernel,
    spool_step_kernel,
)

__all__ = [
    "P_AXIS_TOL",
    "PROJECTION_TOL",
    "ANTIPARALLEL_TOL",
    "spool_vector",
    "radial_vector",
    "modify_spool_vector",
    "desired_rotation",
    "spool_rotation",
    "spool_axis_error",
    "SpoolOrientation",
    "SpoolSamples",
    "spool_orientation_samples",
    # the compiled kernels (ropewind.winding.spool_kernels), for compiled callers
    "axis_error_kernel",
    "modify_kernel",
    "radial_kernel",
    "spool_axis_error_kernel",
    "spool_finish_kernel",
    "spool_frame_kernel",
    "spool_outputs",
    "spool_rope_finish_kernel",
    "spool_step_kernel",
]


# ---------------------------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------------------------
def _vec3(v: Any, name: str) -> tuple[float, float, float]:
    # plain float checks: np.asarray + np.isfinite would cost more than the arithmetic
    try:
        x, y, z = v.tolist() if isinstance(v, np.ndarray) else v
        x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"{name} must be a finite vector of shape (3,), got {np.asarray(v).shape!r}"
        ) from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InvalidInputError(f"{name} must be finite, got ({x}, {y}, {z})")
    return x, y, z


def _unit3(v: Any, name: str) -> tuple[float, float, float]:
    x, y, z = _vec3(v, name)
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        raise InvalidInputError(f"{name} must be a nonzero direction, got {v!r}")
    return x / n, y / n, z / n


def _radial(px: float, py: float) -> tuple[float, float]:
    """(r_x, r_y) of Eq. (4.13); raises for p on the z axis."""
    rho, rx, ry = radial_kernel(px, py)
    if not rho >= P_AXIS_TOL:
        raise point_on_axis_error(px, py)
    return rx, ry


# ---------------------------------------------------------------------------------------------
# public functions
# ---------------------------------------------------------------------------------------------
def spool_vector(frame: Any) -> np.ndarray:
    """Spool vector B from a moving frame: its third column, Eq. (4.2c) / (4.12c).

    Args:
        frame: frame matrix, shape (3, 3): columns (T, N, B) of the Frenet-Serret frame or
            (e∥, e⊥, e⋔) of the parallel transport frame.

    Returns:
        The unit spool vector B (binormal, or e⋔), shape (3,).
    """
    R = np.asarray(frame, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise InvalidInputError(f"frame must be a finite (3, 3) matrix, got shape {R.shape}")
    return R[:, 2].copy()


def radial_vector(p: Any) -> np.ndarray:
    """Unit radial vector r(p) of Eq. (4.13).

    Args:
        p: point [m], shape (3,), not on the base z axis.

    Returns:
        ``[p_x, p_y, 0] / |[p_x, p_y, 0]|``, shape (3,).

    Raises:
        InvalidInputError: if p is within ``P_AXIS_TOL`` of the z axis.
    """
    px, py, _ = _vec3(p, "p")
    rx, ry = _radial(px, py)
    return np.array([rx, ry, 0.0])


def modify_spool_vector(B: Any, p: Any, inclination_rad: float) -> np.ndarray:
    """Adapt the spool vector to winding, §4.5.3 (Eq. 4.13-4.18, 4.17 corrected).

    Steps in the thesis' order: projection onto the r-z plane (4.16), reversal of a positive
    z-component, inclination limit (4.17, corrected to ``B_z <= -tan(alpha) |b_r|`` before
    normalisation), reflection through the kappa-z plane if ``B . r < 0`` (4.18). See the module
    docstring for the reasoning and the degenerate cases.

    Args:
        B: spool vector from the frame, shape (3,), nonzero (normalised here).
        p: point on the path sigma(theta*) [m], shape (3,), not on the base z axis.
        inclination_rad: minimum angle alpha between r and B_d [rad], in [0, pi/2).

    Returns:
        The desired unit spool vector B_d, shape (3,): ``B_d . kappa = 0``, ``B_d . r >= 0``,
        ``B_d . z <= 0`` and ``angle(B_d, r) >= alpha``.

    Raises:
        InvalidInputError: for bad shapes, non-finite values, B = 0, p on the z axis, or alpha
            outside [0, pi/2).
    """
    bx, by, bz = _unit3(B, "B")
    px, py, _ = _vec3(p, "p")
    a = float(inclination_rad)
    if not (0.0 <= a < 0.5 * math.pi):
        raise InvalidInputError(f"inclination_rad must lie in [0, pi/2), got {inclination_rad!r}")
    ok, dx, dy, dz = modify_kernel(bx, by, bz, px, py, math.tan(a))
    if not ok:
        raise point_on_axis_error(px, py)
    return np.array([dx, dy, dz])


def desired_rotation(B_d: Any, p: Any) -> np.ndarray:
    """Desired TCP orientation ``R_d = [kappa, B_d x kappa, B_d]``, Eq. (4.19).

    Args:
        B_d: desired unit spool vector, shape (3,), orthogonal to kappa(p) (as returned by
            :func:`modify_spool_vector`).
        p: point on the path [m], shape (3,), not on the base z axis.

    Returns:
        Rotation matrix R_base_tcp, shape (3, 3), det +1, third column B_d.

    Raises:
        InvalidInputError: if B_d is not unit (1e-6) or not orthogonal to kappa (1e-6).
    """
    dx, dy, dz = _vec3(B_d, "B_d")
    px, py, _ = _vec3(p, "p")
    rx, ry = _radial(px, py)
    kx, ky = -ry, rx  # Eq. (4.15)
    if abs(math.sqrt(dx * dx + dy * dy + dz * dz) - 1.0) > 1e-6:
        raise InvalidInputError(f"B_d must be a unit vector, got |B_d| = {np.linalg.norm(B_d)}")
    if abs(dx * kx + dy * ky) > 1e-6:
        raise InvalidInputError(
            "B_d must be orthogonal to kappa(p) = z x r(p) (use modify_spool_vector first); "
            f"B_d . kappa = {dx * kx + dy * ky:.3g}"
        )
    # B_d x kappa, kappa = (kx, ky, 0)
    yx, yy, yz = -dz * ky, dz * kx, dx * ky - dy * kx
    return np.array([[kx, yx, dx], [ky, yy, dy], [0.0, yz, dz]])  # Eq. (4.19)


def spool_rotation(B_d: Any, p: Any) -> np.ndarray:
    """A rotation R_base_tcp with the spool axis B_d for any unit B_d: Eq. (4.19) generalised.

    ``R = [x, B_d × x, B_d]`` with x the tangent κ(p) = z × r(p) (4.15) made orthogonal to B_d
    (``x = normalise(κ − (κ·B_d) B_d)``); for a B_d orthogonal to κ (the thesis' law) this is
    :func:`desired_rotation`. The rope-plane law's B_d need not be orthogonal to κ. B_d
    (anti)parallel to κ: x from the radial vector r instead. The first column is arbitrary
    anyway: joint 7 turns about the spool axis freely (thesis, after Eq. 4.19).

    Args:
        B_d: desired spool axis, shape (3,), nonzero (normalised here).
        p: point on the path [m], shape (3,), not on the base z axis.

    Returns:
        Rotation matrix R_base_tcp, shape (3, 3), det +1, third column B_d.
    """
    d = np.array(_unit3(B_d, "B_d"))
    px, py, _ = _vec3(p, "p")
    rx, ry = _radial(px, py)
    x = np.array([-ry, rx, 0.0])  # Eq. (4.15)
    x -= (x @ d) * d
    n = float(np.linalg.norm(x))
    if n < 1e-6:
        x = np.array([rx, ry, 0.0])
        x -= (x @ d) * d
        n = float(np.linalg.norm(x))
    x /= n
    return np.column_stack([x, np.cross(d, x), d])


def spool_axis_error(B: Any, B_d: Any) -> np.ndarray:
    """Orientation error e_r of the spool axis for the control law (3.59), from Eq. (4.20).

    Eq. (4.20) gives the unit quaternion ``{sqrt((1+c)/2), (B x B_d)/sqrt(2(1+c))}``,
    ``c = B . B_d``, that rotates the current axis B onto B_d, and the thesis uses its vector
    part as e_r. **Sign:** the law (3.59) ``v_r = -a_{r,0} e_r - a_{r,1} ydot_r`` was derived for
    the error (3.61) ``Delta Q = Q(q) (x) Q_d^{-1}`` (current relative to desired), whose vector
    part points along the axis from the desired to the current orientation - the *opposite* of
    (4.20). Used as printed, ``omega = -k e_r`` turns B away from B_d (``dB/dt = -k (B_d - c B) /
    sqrt(2(1+c))``). We therefore return the vector part of the *inverse* of (4.20),
    ``e_r = (B_d x B) / sqrt(2(1+c))``, consistent with (3.61)/(3.63), so that the controller
    uses (3.59) exactly as printed (tested by integrating ``dB/dt = omega x B``).

    The rotation about the spool axis stays free (thesis, after Eq. 4.19): ``e_r . B = 0``.
    ``|e_r| = sin(phi/2)`` with phi the angle between B and B_d. Antiparallel case (c -> -1,
    ``|B x B_d| < ANTIPARALLEL_TOL``): a 180 deg rotation about a fixed axis orthogonal to B
    (the world axis least aligned with B, crossed with B), ``|e_r| = 1``.

    Args:
        B: current spool axis B(q) (z of the TCP) in the base frame, shape (3,), nonzero
            (normalised here).
        B_d: desired spool axis, shape (3,), nonzero (normalised here).

    Returns:
        e_r, shape (3,), base frame, dimensionless (vector part of a unit quaternion).
    """
    bx, by, bz = _unit3(B, "B")
    dx, dy, dz = _unit3(B_d, "B_d")
    return np.array(axis_error_kernel(bx, by, bz, dx, dy, dz))


# ---------------------------------------------------------------------------------------------
# stateful form for the controller
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SpoolSamples:
    """Spool orientation along a path (batch result, for plots and pre-flight checks).

    Attributes:
        theta: path parameters, shape (M,).
        position: points sigma(theta) [m], shape (M, 3).
        spool_axis: raw spool vector B from the frame, shape (M, 3).
        spool_axis_desired: modified spool vector B_d, shape (M, 3).
    """

    theta: np.ndarray
    position: np.ndarray
    spool_axis: np.ndarray
    spool_axis_desired: np.ndarray


class SpoolOrientation:
    """Desired spool axis B_d(theta*) along the path, stepped by the controller at 1 kHz.

    Each step takes the moving frame at theta* (the stateful Frenet-Serret generator, or the
    precomputed parallel transport frame), its third column as spool vector B (Eq. 4.2c / 4.12c),
    and the modifications of §4.5.3 with ``p = sigma(theta*)``, the point on the path - not the
    measured TCP position. B_d is thereby a function of the path alone (for the FS frame: of the
    path and the sequence of theta*), so the whole orientation profile can be computed and checked
    (reach, joint limits, wrist singularity) before the robot moves, and a tracking error of the
    TCP cannot feed back into the desired orientation.

    Args:
        curve: a Curve on [0, 1].
        frame: ``"fs"`` (Frenet-Serret with repairs) or ``"pt"`` (parallel transport).
        inclination_deg: inclination angle alpha [deg] (Eq. 4.17), in [0, 90).
        k_q: FS smoothing gain [1/s] (Eq. 4.9); ignored for ``"pt"``.
        dt: sampling time [s]; ignored for ``"pt"``.
        n_samples: PT samples; ignored for ``"fs"``.
        e_perp0: PT initial normal, shape (3,), or None; ignored for ``"fs"``.
        max_rate_rad_s: rate bound of the FS spool vector [rad/s] (``FrenetSerretParams.
            max_rate_rad_s``: fast turns of the osculating plane are smoothed like jumps and B
            never turns faster than this), or None for the thesis' unbounded frame; ignored for
            ``"pt"``. Default 1 rad/s: below the wrist joint speed limits (2-3.6 rad/s), above
            the B rates of smooth winding at the nominal speed.
        fs_params: complete FS parameters instead of ``k_q``, ``dt`` and ``max_rate_rad_s``.
        rope_plane: the rope model of the rope-plane law
            (:class:`~ropewind.winding.rope_plane.RopePlane`): B_d normal to the rope leaving
            the spool, from a prior that restates §4.5.3 about the rods' axes; None (default):
            the thesis' law (§4.5.3 about the base z axis). With a rope plane the B_d rate limit
            of the thesis' law is not used (the FS generator's own bound still applies), and
            :meth:`step_at` needs the spool's state.

    Attributes:
        inclination_rad: alpha [rad].
        frame_kind: ``"fs"`` or ``"pt"``.
    """

    def __init__(
        self,
        curve: Any,
        frame: str = "fs",
        inclination_deg: float = 10.0,
        k_q: float = 5.0,
        dt: float = 0.001,
        *,
        n_samples: int = DEFAULT_N_SAMPLES,
        e_perp0: Any = None,
        max_rate_rad_s: float | None = 1.0,
        fs_params: FrenetSerretParams | None = None,
        rope_plane: RopePlane | None = None,
    ) -> None:
        if frame not in ("fs", "pt"):
            raise InvalidInputError(f"frame must be 'fs' or 'pt', got {frame!r}")
        a = float(inclination_deg)
        if not (0.0 <= a < 90.0):
            raise InvalidInputError(f"inclination_deg must lie in [0, 90), got {inclination_deg!r}")
        self.frame_kind = frame
        self.inclination_rad = math.radians(a)
        self._tan_a = math.tan(self.inclination_rad)
        self.curve = curve
        self._fs: FrenetSerretGenerator | None = None
        self._pt: ParallelTransportFrame | None = None
        if frame == "fs":
            if fs_params is None:
                fs_params = FrenetSerretParams(k_q=k_q, dt=dt, max_rate_rad_s=max_rate_rad_s)
            self._fs = FrenetSerretGenerator(curve, params=fs_params)
        else:
            self._pt = ParallelTransportFrame(curve, n_samples=n_samples, e_perp0=e_perp0)
        self._ready = False
        sp = SPOOL_STATE.zeros()
        sp[SP_TAN_A] = self._tan_a
        # B_d rate limit (FS only, see _limit_rate): per-step angle, last (r_x, r_y, phi)
        self.rope_plane = rope_plane
        limit = frame == "fs" and self._fs.params.max_rate_rad_s is not None and rope_plane is None
        sp[SP_LIM] = 1.0 if limit else 0.0
        sp[SP_MAXA] = self._fs.params.max_rate_rad_s * self._fs.params.dt if limit else math.pi
        self._sp = sp
        self._init_state()
        self._Bd_out = sp[SP_BD_OUT : SP_BD_OUT + 3]
        self._er_out = sp[SP_ER_OUT : SP_ER_OUT + 3]
        # The arrays of spool_step_kernel: the frame not used is an empty array of its kind.
        self._fs_state = self._fs.state if self._fs is not None else np.zeros(0)
        self._pt_tab = self._pt.kernel_table if self._pt is not None else np.zeros((0, 10))
        self._rope = (
            rope_plane.kernel_state if rope_plane is not None else disabled_rope_plane_state()
        )
        self._zero3 = np.zeros(3)

    def _init_state(self) -> None:
        sp = self._sp
        sp[SP_RPHI : SP_RPHI + 3] = (1.0, 0.0, 0.0)
        sp[SP_NLIM] = 0.0
        sp[SP_B : SP_B + 3] = (0.0, 0.0, -1.0)
        sp[SP_BD : SP_BD + 3] = (0.0, 0.0, -1.0)
        sp[SP_P : SP_P + 3] = 0.0

    @property
    def n_limited(self) -> int:
        """Steps since reset in which B_d was rate limited (FS with ``max_rate_rad_s``)."""
        return int(self._sp[SP_NLIM])

    def reset(self, theta0: float) -> np.ndarray:
        """Start at theta0 (resets the FS generator and the rope model: the rope straight from
        the anchor, the spool at sigma(theta0), at rest).

        Args:
            theta0: initial path parameter in [0, 1].

        Returns:
            B_d at theta0, shape (3,).
        """
        th = check_theta(theta0)
        if self._fs is not None:
            R = self._fs.reset(th)
            p = self._fs.last_position
        else:
            R = self._pt.frame(th)
            p = self._pt.last_position
        self._ready = True
        self._sp[SP_NLIM] = 0.0
        if self.rope_plane is not None:
            self.rope_plane.reset()
            d = as_derivs(self.curve.derivatives(th))
            b = np.array([0.0, 0.0, -1.0])
            spool_rope_finish_kernel(self._sp, *self._rope, R[0, 2], R[1, 2], R[2, 2], d, 0.0,
                                     d[0], self._zero3, b)  # fmt: skip
            # B_d at the path point: the controller's first step, at the spool, starts afresh
            self.rope_plane.free_next_step()
        else:
            self._finish(R[0, 2], R[1, 2], R[2, 2], p, limit=False)
        return self._Bd_out.copy()

    def _finish(self, bx: float, by: float, bz: float, p: Any, limit: bool) -> None:
        if not spool_finish_kernel(self._sp, bx, by, bz, p[0], p[1], p[2], limit):
            raise point_on_axis_error(float(p[0]), float(p[1]))

    def step_tuple(self, theta_star: float) -> tuple[float, float, float]:
        """Step: B_d at theta* as 3 floats."""
        if not self._ready:
            raise InvalidInputError("SpoolOrientation.step called before reset(theta0)")
        th = float(theta_star)
        if not (0.0 <= th <= 1.0):
            check_theta(th)
        self.step_at(th, as_derivs(self.curve.derivatives(th)))
        return tuple(self._Bd_out.tolist())

    def step(self, theta_star: float) -> np.ndarray:
        """Advance one controller sample.

        Args:
            theta_star: path parameter theta* in [0, 1] of the projected TCP.

        Returns:
            The desired spool axis B_d, shape (3,), base frame.

        Raises:
            InvalidInputError: if theta* is outside [0, 1], reset was not called, or sigma(theta*)
                lies on the base z axis.
        """
        return np.array(self.step_tuple(theta_star))

    def step_at(
        self,
        theta_star: float,
        derivs: Any,
        p: np.ndarray | None = None,
        pdot: np.ndarray | None = None,
        spool_axis: np.ndarray | None = None,
        t: float = 0.0,
    ) -> np.ndarray:
        """Hot path: :meth:`step` from given curve derivatives at theta* (no curve evaluation).

        Same result and state update as ``step(theta_star)``: ``p = sigma(theta*)`` is taken
        from ``derivs[0]``; the FS frame from sigma', sigma'' (the PT frame from sigma'). No
        validation (except that p on the base z axis still raises), no allocation; one compiled
        call (:func:`spool_step_kernel`).

        Args:
            theta_star: path parameter theta* in [0, 1] at which ``derivs`` were evaluated.
            derivs: curve derivatives at theta* [m]: float64 array of shape (4, 3) (rows σ, σ′,
                σ″, σ‴; e.g. ``ProjectionState.derivs``), or the same 12 floats as a row-major
                tuple.
            p: rope plane only: the spool centre (TCP) [m], float64 (3,); None: sigma(theta*).
            pdot: rope plane only: its velocity [m/s], float64 (3,); None: at rest.
            spool_axis: rope plane only: the current spool axis (for the rope model's snag
                test), float64 (3,); None: the last B_d.
            t: rope plane only: time [s] (recorded with the rope model's events).

        Returns:
            B_d, shape (3,): a buffer owned by this object, overwritten by the next call.
        """
        if type(derivs) is not np.ndarray:
            derivs = as_derivs(derivs)
        if p is None:
            p = derivs[0]
        if pdot is None:
            pdot = self._zero3
        if spool_axis is None:
            spool_axis = self._sp[SP_BD : SP_BD + 3].copy()
        if not spool_step_kernel(self._fs_state, self._pt_tab, self._sp, *self._rope,
                                 theta_star, derivs, t, p, pdot, spool_axis):  # fmt: skip
            raise self.on_axis_error(derivs)
        return self._Bd_out

    @property
    def kernel_state(self) -> tuple:
        """``(fs_state, pt_tab, sp, rp, arena)``: the arrays of :func:`spool_step_kernel`, for
        a compiled caller that steps the spool itself (the path follower's fused step).
        ``fs_state`` is the FS generator state (empty for a PT spool), ``pt_tab`` the PT frame
        table (empty for an FS spool), ``sp`` this object's state (read B_d and e_r with
        :func:`spool_outputs`), ``rp`` and ``arena`` the rope plane's state and its tracker's
        (switched off without a rope plane; B_d's rate with
        :func:`~ropewind.winding.rope_plane.rope_plane_outputs`). The same array objects for
        the object's lifetime."""
        return self._fs_state, self._pt_tab, self._sp, *self._rope

    @staticmethod
    def on_axis_error(derivs: np.ndarray) -> InvalidInputError:
        """The error :meth:`step_at` raises when sigma(theta*) = ``derivs[0]`` lies on the base
        z axis (for a caller of :func:`spool_step_kernel` whose step returned False)."""
        return point_on_axis_error(float(derivs[0, 0]), float(derivs[0, 1]))

    def axis_error_at(self, B: Any) -> np.ndarray:
        """Hot path: spool axis error e_r between the current axis B and the last B_d.

        Same numbers as ``spool_axis_error(B, self.spool_axis_desired)`` (Eq. 4.20 with the
        sign of :func:`spool_axis_error`), without validation and allocation (one compiled
        call, :func:`spool_axis_error_kernel`).

        Args:
            B: current spool axis (z of the TCP, e.g. ``R_base_tcp[:, 2]``), float64 array of
                shape (3,), nonzero (normalised here); need not be contiguous.

        Returns:
            e_r, shape (3,): a buffer owned by this object, overwritten by the next call.
        """
        spool_axis_error_kernel(B, self._sp)
        return self._er_out

    @property
    def spool_axis_raw(self) -> np.ndarray:
        """Raw spool vector B of the last step (third frame column), shape (3,)."""
        return self._sp[SP_B : SP_B + 3].copy()

    @property
    def spool_axis_desired(self) -> np.ndarray:
        """B_d of the last step, shape (3,)."""
        return self._sp[SP_BD : SP_BD + 3].copy()

    @property
    def position(self) -> np.ndarray:
        """sigma(theta*) of the last step [m], shape (3,)."""
        return self._sp[SP_P : SP_P + 3].copy()

    def desired_rotation(self) -> np.ndarray:
        """R_d of Eq. (4.19) for the last step, shape (3, 3)."""
        return desired_rotation(self._sp[SP_BD : SP_BD + 3], self._sp[SP_P : SP_P + 3])

    def run(self, thetas: Any) -> SpoolSamples:
        """Batch form: reset at ``thetas[0]`` and step through the rest.

        Args:
            thetas: path parameters in [0, 1], shape (M,), non-decreasing (``dt`` apart in time
                for the FS frame and the rope plane). With a rope plane, the spool is taken on
                the path (sigma(theta)), moving with it, with the axis of the previous B_d.

        Returns:
            :class:`SpoolSamples` with raw and desired spool vectors.
        """
        th = check_thetas(thetas).copy()
        m = th.size
        P = np.empty((m, 3))
        B = np.empty((m, 3))
        Bd = np.empty((m, 3))
        Bd[0] = self.reset(float(th[0]))
        sp = self._sp
        B[0], P[0] = sp[SP_B : SP_B + 3], sp[SP_P : SP_P + 3]
        if isinstance(self.curve, TabulatedCurve):
            # the loop below in one compiled call, bit for bit (spool_run_kernel)
            inv_dt = 1.0 / self.rope_plane.dt if self.rope_plane is not None else 1.0
            k = spool_run_kernel(*self.kernel_state, self.curve.kernel_table, th, inv_dt, P, B,
                                 Bd)  # fmt: skip
            if k >= 0:
                raise point_on_axis_error(*(float(x) for x in self.curve(float(th[k]))[:2]))
        elif self.rope_plane is None:
            for k in range(1, m):
                Bd[k] = self.step_tuple(float(th[k]))
                B[k], P[k] = sp[SP_B : SP_B + 3], sp[SP_P : SP_P + 3]
        else:
            # The spool on the path (p = sigma), its velocity sigma' * dtheta/dt, its axis at
            # B_d of the step before (the orientation tracked exactly).
            inv_dt = 1.0 / self.rope_plane.dt
            pdot = np.zeros(3)
            for k in range(1, m):
                d = as_derivs(self.curve.derivatives(float(th[k])))
                np.multiply(d[1], (th[k] - th[k - 1]) * inv_dt, out=pdot)
                Bd[k] = self.step_at(float(th[k]), d, d[0], pdot, Bd[k - 1],
                                     float(k) / inv_dt)  # fmt: skip
                B[k], P[k] = sp[SP_B : SP_B + 3], sp[SP_P : SP_P + 3]
        for a in (th, P, B, Bd):
            a.flags.writeable = False
        return SpoolSamples(theta=th, position=P, spool_axis=B, spool_axis_desired=Bd)


def spool_orientation_samples(
    curve: Any, thetas: Any, frame: str = "fs", inclination_deg: float = 10.0, **kwargs: Any
) -> SpoolSamples:
    """Raw and desired spool vectors over a sample array (for plotting and pre-flight checks).

    Args:
        curve: a Curve on [0, 1].
        thetas: path parameters in [0, 1], shape (M,), non-decreasing.
        frame: ``"fs"`` or ``"pt"``.
        inclination_deg: alpha [deg].
        **kwargs: further arguments of :class:`SpoolOrientation` (k_q, dt, n_samples, ...).

    Returns:
        :class:`SpoolSamples`.
    """
    return SpoolOrientation(curve, frame, inclination_deg, **kwargs).run(thetas)
