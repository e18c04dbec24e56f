"""ropewind.winding: spool orientation from the path (and, later, tension and rope checks)."""

from ropewind.winding.spool import (
    SpoolOrientation,
    SpoolSamples,
    desired_rotation,
    modify_spool_vector,
    radial_vector,
    spool_axis_error,
    spool_orientation_samples,
    spool_vector,
)

__all__ = [
    "SpoolOrientation",
    "SpoolSamples",
    "desired_rotation",
    "modify_spool_vector",
    "radial_vector",
    "spool_axis_error",
    "spool_orientation_samples",
    "spool_vector",
]
