"""ropewind.robot: models of SRS 7-DoF arms (kinematics, dynamics, analytic IK).

``lwr4()`` builds the KUKA LWR IV+ of the thesis, ``iiwa7()`` / ``iiwa14()`` the KUKA LBR iiwa
7 R800 / 14 R820, each a :class:`RobotModel`; ``robot.workspace()`` gives the hot-path
:class:`RobotWorkspace`; :class:`Payload` describes a rigid tool load at the TCP.
"""

from ropewind.robot.model import Payload, RobotModel, RobotWorkspace, iiwa7, iiwa14, lwr4

__all__ = ["Payload", "RobotModel", "RobotWorkspace", "iiwa7", "iiwa14", "lwr4"]
