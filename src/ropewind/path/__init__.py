"""ropewind.path: regular C³ paths on theta in [0, 1] (thesis §3.2, §3.5, §4.4, §4.6.2).

* :mod:`~ropewind.path.curve`: the :class:`Curve` protocol; exact :class:`Helix`, :class:`Line`.
* :mod:`~ropewind.path.spline`: :class:`QuarticSpline` through taught points (Eq. 3.64-3.67).
* :mod:`~ropewind.path.projection`: orthogonal projection (Eq. 3.20-3.31, 4.22-4.27).
* :mod:`~ropewind.path.teach`: teach-in CSV import, point selection, flattening (§4.4).
"""

from ropewind.path.curve import Curve, Helix, Line
from ropewind.path.projection import (
    ArcLengthAccumulator,
    ProjectionResult,
    ProjectionState,
    Projector,
    arc_length_increment,
    dtheta_star_dt,
    project,
)
from ropewind.path.spline import QuarticSpline

__all__ = [
    "Curve",
    "Helix",
    "Line",
    "QuarticSpline",
    "Projector",
    "ProjectionResult",
    "ProjectionState",
    "project",
    "arc_length_increment",
    "ArcLengthAccumulator",
    "dtheta_star_dt",
]
