"""ropewind.robot: models of SRS 7-DoF arms (kinematics, dynamics, analytic IK).

``lwr4()`` builds the KUKA LWR IV+ of the thesis, ``iiwa7()`` / ``iiwa14()`` the KUKA LBR iiwa
7 R800 / 14 R820, each a :class:`RobotModel`; ``robot.workspace()`` gives the hot-path
:class:`RobotWorkspace`; :class:`Payload` describes a rigid tool load at the TCP;
``robot_model(name)`` builds one by its scenario name (:data:`ROBOT_MODELS`).
"""

from ropewind.robot.model import (
    ROBOT_MODELS,
    Payload,
    RobotModel,
    RobotWorkspace,
    iiwa7,
    iiwa14,
    lwr4,
    robot_model,
)

__all__ = [
    "Payload",
    "RobotModel",
    "RobotWorkspace",
    "ROBOT_MODELS",
    "iiwa7",
    "iiwa14",
    "lwr4",
    "robot_model",
]
