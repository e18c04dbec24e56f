"""Rate limiter followed by a third-order setpoint filter (thesis §4.6.1, Eq. 4.21).

Thesis Eq. (4.21) prints the filter as

    G(s) = ŷ(s)/û(s) = 1 / (s³ + a₂s² + a₁s + a₀),

whose DC gain is 1/a₀, not 1. A setpoint filter must settle at its target, so this module
implements the unit-DC-gain filter

    G(s) = a₀ / (s³ + a₂s² + a₁s + a₀)                          (Eq. 4.21, numerator a₀ added)

in controllable canonical form with the state x = [y, ẏ, ÿ]:

    ẋ = A x + b r,   A = [[0, 1, 0], [0, 0, 1], [−a₀, −a₁, −a₂]],   b = [0, 0, a₀]ᵀ.

Because the numerator is a constant, the state components are exactly the filtered value and
its first two derivatives; this is why the filter is of third order: y is C², and ẏ, ÿ are
available as feedforward (e.g. η₂ᵈ, η̇₂ᵈ of the tangential controller, or q̇ᵈ, q̈ᵈ of the
computed-torque controller, Eq. 4.30).

The input r is the output of a discrete rate limiter |ṙ| ≤ u̇_max acting on the target u
(thesis: u̇_max = 0.07 m/s for the path arc length η₁ᵈ). Between samples r is held constant
(zero-order hold), and the filter is discretised exactly for this input:

    x[k+1] = A_d x[k] + b_d r[k],   [[A_d, b_d], [0, 1]] = expm([[A, b], [0, 0]] · dt).

By default all three poles are at the same real value ``pole`` = −λ_f (a₀ = λ_f³,
a₁ = 3λ_f², a₂ = 3λ_f). With real poles the impulse response is non-negative, so the step
response is monotone (no overshoot) and the velocity ẏ of a rate-limited step never exceeds
u̇_max in continuous time; with the staircase input of the discrete rate limiter it may exceed
it by at most the factor (1 + dt·max g) = (1 + 2λ_f e⁻² dt), see :func:`velocity_bound_factor`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numba import njit

from ropewind.exceptions import InvalidInputError
from ropewind.validation import finite_float

__all__ = [
    "DEFAULT_FILTER_POLE",
    "SetpointFilter",
    "step_kernel",
    "triple_pole_coefficients",
    "velocity_bound_factor",
]

DEFAULT_FILTER_POLE = -5.0
"""Default triple pole −λ_f of the setpoint filter [rad/s]. With λ_f = 5 rad/s the filter lags a
ramp by 3/λ_f = 0.6 s and a step settles to 1 % in about 8.4/λ_f ≈ 1.7 s: smooth enough for the
tangential feedforward and for joint moves of the computed-torque controller, and fast against
the ≈ 50 s path traversal. Not given in the thesis (an assumption)."""


def triple_pole_coefficients(pole: float) -> tuple[float, float, float]:
    """Coefficients of (s − pole)³ = s³ + a₂s² + a₁s + a₀.

    Args:
        pole: the triple pole −λ_f [rad/s], finite and < 0.

    Returns:
        ``(a0, a1, a2)`` = (λ_f³, 3λ_f², 3λ_f) with λ_f = −pole.

    Raises:
        InvalidInputError: if ``pole`` is not finite and negative.
    """
    lam = finite_float(pole, "pole")
    if lam >= 0.0:
        raise InvalidInputError(f"pole must be negative [rad/s] (a stable filter), got {pole!r}")
    lf = -lam
    return lf**3, 3.0 * lf**2, 3.0 * lf


def velocity_bound_factor(pole: float, dt: float) -> float:
    """Worst-case ratio max|ẏ| / u̇_max of the discrete triple-pole filter for a rate-limited step.

    ẏ is the filter's response to ṙ; for the staircase input of the discrete rate limiter ṙ is a
    train of non-negative impulses of area ≤ u̇_max·dt, so ẏ(t) = u̇_max·dt·Σ g(t − k dt) with
    the impulse response g(t) = λ_f³t²e^{−λ_f t}/2 ≥ 0, whose maximum is 2λ_f e⁻². A Riemann
    sum of a unimodal function exceeds its integral (= 1, unit DC gain) by at most dt·max g.

    Args:
        pole: the triple pole −λ_f [rad/s], < 0.
        dt: sampling time [s], > 0.

    Returns:
        1 + 2 λ_f e⁻² dt (dimensionless).
    """
    return 1.0 + 2.0 * abs(float(pole)) * math.exp(-2.0) * float(dt)


class SetpointFilter:
    """Vectorised rate limiter + third-order unit-DC-gain setpoint filter (Eq. 4.21).

    Setup (constructor) validates and computes the exact ZOH discretisation once; :meth:`step`
    only does in-place array arithmetic on preallocated buffers.

    Args:
        n_channels: number of independent channels (e.g. 7 joints, or 1 for η₁ᵈ), ≥ 1.
        dt: sampling time [s], > 0 (thesis: 1 ms).
        rate_limit: maximum rate |ṙ| of the rate-limited input [unit/s], > 0; ``math.inf`` or
            ``None`` disables the rate limiter. A scalar or an array of shape (n_channels,).
        pole: triple pole −λ_f of the filter [rad/s], < 0. Ignored if ``coefficients`` is given.
        coefficients: optional ``(a0, a1, a2)`` of the denominator of Eq. (4.21), a Hurwitz
            polynomial (a₀ > 0, a₂ > 0, a₁a₂ > a₀).

    Attributes:
        n_channels: number of channels.
        dt: sampling time [s].
        coefficients: ``(a0, a1, a2)``.
        A_d: discrete state matrix, shape (3, 3), read-only.
        b_d: discrete input vector, shape (3,), read-only.
    """

    def __init__(
        self,
        n_channels: int,
        dt: float = 1e-3,
        rate_limit: float | np.ndarray | None = math.inf,
        pole: float = DEFAULT_FILTER_POLE,
        coefficients: tuple[float, float, float] | None = None,
    ) -> None:
        if isinstance(n_channels, bool) or not isinstance(n_channels, int | np.integer):
            raise InvalidInputError(f"n_channels must be a positive int, got {n_channels!r}")
        if n_channels < 1:
            raise InvalidInputError(f"n_channels must be >= 1, got {n_channels}")
        dt_f = finite_float(dt, "dt")
        if dt_f <= 0.0:
            raise InvalidInputError(f"dt must be > 0 [s], got {dt!r}")
        if coefficients is None:
            a0, a1, a2 = triple_pole_coefficients(pole)
        else:
            try:
                a0, a1, a2 = (finite_float(c, "coefficient") for c in coefficients)
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(
                    f"coefficients must be three finite numbers (a0, a1, a2), got {coefficients!r}"
                ) from exc
            if not (a0 > 0.0 and a2 > 0.0 and a1 * a2 > a0):
                raise InvalidInputError(
                    "s^3 + a2 s^2 + a1 s + a0 must be Hurwitz (a0 > 0, a2 > 0, a1*a2 > a0), "
                    f"got (a0, a1, a2) = {coefficients!r}"
                )
        rl = np.broadcast_to(
            np.asarray(math.inf if rate_limit is None else rate_limit, dtype=float),
            (int(n_channels),),
        ).copy()
        if np.any(np.isnan(rl)) or np.any(rl <= 0.0):
            raise InvalidInputError(f"rate_limit must be > 0 (or inf), got {rate_limit!r}")

        self.n_channels = int(n_channels)
        self.dt = dt_f
        self.coefficients = (a0, a1, a2)
        self.rate_limit = rl
        self.rate_limit.flags.writeable = False

        # Controllable canonical form of Eq. (4.21) with numerator a0 (unit DC gain).
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a0, -a1, -a2]])
        b = np.array([0.0, 0.0, a0])
        # Exact zero-order-hold discretisation via the augmented matrix exponential.
        M = np.zeros((4, 4))
        M[:3, :3] = A
        M[:3, 3] = b
        E = scipy.linalg.expm(M * dt_f)
        self.A = A
        self.b = b
        self.A_d = np.ascontiguousarray(E[:3, :3])
        self.b_d = np.ascontiguousarray(E[:3, 3])
        for arr in (self.A, self.b, self.A_d, self.b_d):
            arr.flags.writeable = False

        # Preallocated buffers, layout (3, n_channels): rows y, ẏ, ÿ.
        self._x = np.zeros((3, self.n_channels))
        self._r = np.zeros(self.n_channels)  # rate-limiter output (filter input)
        self._u = np.zeros(self.n_channels)
        self._du_max = self.rate_limit * dt_f  # max input change per step
        self._x_flat = self._x.reshape(-1)  # view: y, ẏ, ÿ of a one-channel filter
        self._kernel_args = (self.A_d, self.b_d, self._du_max, self._r, self._x, self._u)

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The arrays of :func:`step_kernel` (A_d, b_d, u̇_max·dt, r, x, u), for a compiled caller
        that steps the filter inside its own call: it sets u (the last array) to the target
        first, and reads y, ẏ, ÿ from x (the fifth, shape (3, n_channels)) after."""
        return self._kernel_args

    # ------------------------------------------------------------------ state
    @property
    def y(self) -> np.ndarray:
        """Filtered value, shape (n_channels,) (a copy)."""
        return self._x[0].copy()

    @property
    def dy(self) -> np.ndarray:
        """First derivative ẏ [unit/s], shape (n_channels,) (a copy)."""
        return self._x[1].copy()

    @property
    def ddy(self) -> np.ndarray:
        """Second derivative ÿ [unit/s²], shape (n_channels,) (a copy)."""
        return self._x[2].copy()

    @property
    def limited_input(self) -> np.ndarray:
        """The rate-limiter output r (filter input), shape (n_channels,) (a copy)."""
        return self._r.copy()

    def reset(self, y0: float | np.ndarray = 0.0) -> None:
        """Put the filter at rest at ``y0``: y = r = y0, ẏ = ÿ = 0.

        Args:
            y0: initial value, scalar or shape (n_channels,).
        """
        y0a = np.broadcast_to(np.asarray(y0, dtype=float), (self.n_channels,))
        if not np.all(np.isfinite(y0a)):
            raise InvalidInputError(f"y0 must be finite, got {y0!r}")
        self._x[0] = y0a
        self._x[1:] = 0.0
        self._r[:] = y0a

    def step(self, u_target: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one sampling period towards ``u_target``.

        The rate limiter moves its output r by at most ``rate_limit·dt`` towards the target; r is
        then held over [t_k, t_k + dt] and the filter state is propagated exactly.

        Args:
            u_target: target value, scalar or shape (n_channels,); not validated (hot path).

        Returns:
            ``(y, dy, ddy)`` at t_k + dt, each of shape (n_channels,). They are **views** into the
            filter's internal state buffer (no allocation) and are overwritten by the next call to
            :meth:`step` or :meth:`reset`; copy them to keep them.
        """
        self._u[:] = u_target
        step_kernel(*self._kernel_args)
        x = self._x
        return x[0], x[1], x[2]

    def step_scalar(self, u_target: float) -> list[float]:
        """Hot path of a one-channel filter: :meth:`step` towards the target [unit], returning
        ``[y, ẏ, ÿ]`` as floats (one list instead of three array views to read).

        Args:
            u_target: target value, a float; not validated (hot path).

        Returns:
            ``[y, dy, ddy]`` at t_k + dt, floats.

        Raises:
            InvalidInputError: if the filter has more than one channel.
        """
        if self.n_channels != 1:
            raise InvalidInputError("step_scalar is for a one-channel filter; use step()")
        self._u[0] = u_target
        step_kernel(*self._kernel_args)
        return self._x_flat.tolist()

    def trajectory(
        self, u0: float | np.ndarray, u1: float | np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offline response from rest at ``u0`` to a target step to ``u1`` at t = 0.

        Equivalent to ``reset(u0)`` followed by ``step(u1)`` until the largest time of ``t``, but
        it does not disturb the state of this filter object.

        Args:
            u0: start value, scalar or shape (n_channels,).
            u1: target value, scalar or shape (n_channels,).
            t: sample times [s], shape (M,), non-negative integer multiples of ``dt``
                (to 1e-6·dt), in any order; t = 0 gives the rest state (u0, 0, 0).

        Returns:
            ``(y, dy, ddy)``, new arrays of shape (M, n_channels).

        Raises:
            InvalidInputError: for non-finite values, negative times, or off-grid times.
        """
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        if ta.ndim != 1 or not np.all(np.isfinite(ta)) or np.any(ta < 0.0):
            raise InvalidInputError("t must be a 1-D array of finite, non-negative times [s]")
        kf = ta / self.dt
        k = np.rint(kf).astype(np.int64)
        if np.any(np.abs(kf - k) > 1e-6):
            raise InvalidInputError(f"all times in t must be integer multiples of dt = {self.dt} s")
        u0a = np.broadcast_to(np.asarray(u0, dtype=float), (self.n_channels,))
        u1a = np.broadcast_to(np.asarray(u1, dtype=float), (self.n_channels,))
        if not (np.all(np.isfinite(u0a)) and np.all(np.isfinite(u1a))):
            raise InvalidInputError("u0 and u1 must be finite")
        n_steps = int(k.max()) if k.size else 0
        out = np.empty((n_steps + 1, 3, self.n_channels))
        x = np.zeros((3, self.n_channels))
        x[0] = u0a
        r = u0a.copy()
        u1c = np.ascontiguousarray(u1a, dtype=float)
        out[0] = x
        for i in range(n_steps):
            step_kernel(self.A_d, self.b_d, self._du_max, r, x, u1c)
            out[i + 1] = x
        sel = out[k]
        return sel[:, 0, :].copy(), sel[:, 1, :].copy(), sel[:, 2, :].copy()


@njit(cache=True, nogil=True)
def step_kernel(A_d, b_d, du_max, r, x, u):  # pragma: no cover - compiled
    """One step of every channel: rate limiter |ṙ| ≤ u̇_max, then x ← A_d x + b_d r (ZOH)."""
    for c in range(r.shape[0]):
        du = u[c] - r[c]
        if du > du_max[c]:
            du = du_max[c]
        elif du < -du_max[c]:
            du = -du_max[c]
        r[c] += du
        x0, x1, x2 = x[0, c], x[1, c], x[2, c]
        for i in range(3):
            x[i, c] = A_d[i, 0] * x0 + A_d[i, 1] * x1 + A_d[i, 2] * x2 + b_d[i] * r[c]
