"""Pole placement of second-order error dynamics (thesis Appendix A.3, Eq. A.1).

The path-following controller decouples into second-order error systems (tangential,
transversal, rotational). Each is given the characteristic polynomial

    p(s) = s² + a₁ s + a₀                                            (A.1)

and both roots are placed at the same real pole λ < 0, i.e. p(s) = (s − λ)², so that
a₀ = λ² and a₁ = −2λ: a critically damped, overshoot-free error decay e(t) ∝ (c₀ + c₁t)e^{λt}.

The pole sets of thesis Table A.5 are provided as :data:`THESIS_SIMULATION` and
:data:`THESIS_EXPERIMENT`, keyed by the orientation frame ("fs" Frenet–Serret, "pt" parallel
transport).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from ropewind.exceptions import InvalidInputError

__all__ = ["PoleSet", "pd_gains", "THESIS_SIMULATION", "THESIS_EXPERIMENT"]


def _check_pole(pole: float, name: str = "pole") -> float:
    """Return ``pole`` as float; raise InvalidInputError unless it is finite and < 0."""
    try:
        value = float(pole)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(f"{name} must be a real number [rad/s], got {pole!r}") from exc
    if isinstance(pole, bool) or not math.isfinite(value) or value >= 0.0:
        raise InvalidInputError(
            f"{name} must be a finite negative real number [rad/s] (a stable pole), got {pole!r}"
        )
    return value


def pd_gains(pole: float) -> tuple[float, float]:
    """Gains of the error dynamics ë + a₁ė + a₀e = 0 with a double pole at ``pole``.

    Implements thesis Eq. (A.1) with both roots at λ: p(s) = (s − λ)².

    Args:
        pole: the double pole λ [rad/s], finite and < 0.

    Returns:
        ``(a0, a1)``: a₀ = λ² [1/s²] (stiffness-like gain) and a₁ = −2λ [1/s] (damping-like
        gain), both > 0.

    Raises:
        InvalidInputError: if ``pole`` is not a finite number < 0.
    """
    lam = _check_pole(pole)
    a0 = lam * lam  # Eq. (A.1): a0 = λ²
    a1 = -2.0 * lam  # Eq. (A.1): a1 = −2λ
    return a0, a1


@dataclass(frozen=True)
class PoleSet:
    """The three double poles of the path-following controller (thesis Table A.5).

    Attributes:
        tangential: λ_η of the tangential subsystem (η₁, η₂) [rad/s], < 0.
        transversal: λ_ξ of the transversal subsystem (ξ₁…ξ₄) [rad/s], < 0.
        rotational: λ_r of the orientation subsystem [rad/s], < 0.
    """

    tangential: float
    transversal: float
    rotational: float

    def __post_init__(self) -> None:
        for name in ("tangential", "transversal", "rotational"):
            object.__setattr__(self, name, _check_pole(getattr(self, name), f"{name} pole"))

    def gains(self) -> dict[str, tuple[float, float]]:
        """``(a0, a1)`` of Eq. (A.1) for each subsystem, keyed by subsystem name."""
        return {
            "tangential": pd_gains(self.tangential),
            "transversal": pd_gains(self.transversal),
            "rotational": pd_gains(self.rotational),
        }


# Thesis Table A.5, "Simulation" columns.
THESIS_SIMULATION: MappingProxyType[str, PoleSet] = MappingProxyType(
    {"fs": PoleSet(-10.0, -20.0, -10.0), "pt": PoleSet(-5.0, -12.0, -4.0)}
)
# Thesis Table A.5, "Experiment" columns (identical for FS and PT).
THESIS_EXPERIMENT: MappingProxyType[str, PoleSet] = MappingProxyType(
    {"fs": PoleSet(-5.0, -12.0, -4.0), "pt": PoleSet(-5.0, -12.0, -4.0)}
)
