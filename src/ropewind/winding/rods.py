"""Rods as the rope checks see them: what a rod must provide, a minimal rod, rod coordinates.

Shared by the taut-rope tracker (:mod:`ropewind.winding.tracker`), the MuJoCo rope check
(:mod:`ropewind.winding.rope_mujoco`) and the rope check of a run
(:mod:`ropewind.sim.rope_check`); scenarios use :class:`ropewind.sim.scenario.Rod`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["RodLike", "SimpleRod", "rod_coordinates"]


@runtime_checkable
class RodLike(Protocol):
    """What the rope check needs of a rod (e.g. :class:`ropewind.sim.scenario.Rod`).

    Attributes:
        name: unique name.
        base: centre of the mounted end [m], shape (3,).
        axis: unit vector from the base to the free end, shape (3,).
        length_m: length [m], > 0.
        radius_m: radius [m], > 0.
        turns: required number of turns, ≥ 0.
    """

    name: str
    base: Any
    axis: Any
    length_m: float
    radius_m: float
    turns: float


@dataclass(frozen=True)
class SimpleRod:
    """A minimal :class:`RodLike` (for tests and scripts; scenarios use ``sim.scenario.Rod``)."""

    name: str
    base: tuple[float, float, float] | np.ndarray
    axis: tuple[float, float, float] | np.ndarray
    length_m: float
    radius_m: float
    turns: float = 1.0


def rod_coordinates(x: np.ndarray, rod: RodLike) -> tuple[np.ndarray, np.ndarray]:
    """Points x [m], shape (N, 3), in a rod's cylinder coordinates: the height along its axis
    from its base h [m] and the distance from its axis [m], each shape (N,)."""
    base = np.asarray(rod.base, dtype=float)
    a = np.asarray(rod.axis, dtype=float)
    a = a / np.linalg.norm(a)
    d = np.asarray(x, dtype=float) - base
    h = d @ a
    return h, np.linalg.norm(d - h[:, None] * a, axis=1)
