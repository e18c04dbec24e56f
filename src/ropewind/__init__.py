"""ropewind: robotic rope winding with a 7-DoF torque-controlled arm.

Layers, lowest first (imports point one way, down this list):
``robot`` (model, parameters, inverse kinematics) -> ``path`` (splines, projection, teach-in)
-> ``frames`` (parallel transport, Frenet-Serret) -> ``winding`` (spool orientation, tension,
rope check) -> ``control`` (setpoint filter, computed torque, path following) -> ``sim``
(plant, closed loop, scenario) -> plotting / report -> ``cli``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ropewind")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
