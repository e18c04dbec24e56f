"""ropewind.frames: moving frames along a path.

Column order of every frame matrix: ``(e_par, e_perp, e_pitch)`` (e∥, e⊥, e⋔) for the parallel
transport frame, ``(T, N, B)`` for the Frenet-Serret frame. See ``docs/frames.md``.
"""

from ropewind.frames.frenet_serret import FrenetSerretGenerator, FrenetSerretParams, frenet_serret
from ropewind.frames.parallel_transport import (
    ParallelTransportFrame,
    parallel_transport,
    pt_discrete_update,
)

__all__ = [
    "ParallelTransportFrame",
    "parallel_transport",
    "pt_discrete_update",
    "FrenetSerretGenerator",
    "FrenetSerretParams",
    "frenet_serret",
]
