"""ropewind.robot: model of the KUKA LWR IV+ (kinematics, dynamics, analytic IK).

``lwr4()`` builds the :class:`RobotModel`; ``robot.workspace()`` gives the hot-path
:class:`RobotWorkspace`; :class:`Payload` describes a rigid tool load at the TCP.
"""

from ropewind.robot.model import Payload, RobotModel, RobotWorkspace, lwr4

__all__ = ["Payload", "RobotModel", "RobotWorkspace", "lwr4"]
