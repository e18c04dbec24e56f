"""ropewind.control: pole placement (Eq. A.1), setpoint filter (Eq. 4.21), computed torque
(Eq. 4.30) and path-following control (Eq. 3.25-3.63).

Import the controllers from their modules (``ropewind.control.computed_torque``,
``ropewind.control.path_following``); the small building blocks are re-exported here.
"""

from ropewind.control.poles import THESIS_EXPERIMENT, THESIS_SIMULATION, PoleSet, pd_gains
from ropewind.control.setpoint_filter import DEFAULT_FILTER_POLE, SetpointFilter

__all__ = [
    "PoleSet",
    "pd_gains",
    "THESIS_SIMULATION",
    "THESIS_EXPERIMENT",
    "SetpointFilter",
    "DEFAULT_FILTER_POLE",
]
