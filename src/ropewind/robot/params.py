"""Robot parameters (:class:`RobotParams`) and those of the KUKA LWR IV+ from ``data/lwr4p.json``.

(The LBR iiwa's are loaded by :mod:`ropewind.robot.iiwa` into the same dataclasses.)

The file holds the DH table of the thesis (Table 2.1, Table A.1), the joint limits (Table A.2),
velocity and torque limits from public robot descriptions, and the link dynamic parameters of
Gaz, Flacco, De Luca (ICRA 2016). All values are converted to SI units here; the returned
dataclasses are frozen and their arrays read-only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from ropewind.exceptions import InvalidInputError

__all__ = ["DHTable", "LinkParams", "RobotParams", "THESIS_REDUCED_INERTIA_KGM2", "load_lwr4p"]


def _ro(a: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Copy to a float array, check the shape, make it read-only."""
    arr = np.array(a, dtype=float)
    if shape is not None and arr.shape != shape:
        raise InvalidInputError(f"expected an array of shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class DHTable:
    """Standard DH table, Eq. (2.2): T_{i-1}^i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).

    Attributes:
        d: offsets along z_{i-1} [m], shape (7,).
        a: lengths along x_i [m], shape (7,).
        alpha: twists about x_i [rad], shape (7,).
    """

    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        for name in ("d", "a", "alpha"):
            object.__setattr__(self, name, _ro(getattr(self, name), (7,)))


@dataclass(frozen=True)
class LinkParams:
    """Dynamic parameters of one link, attached to DH frame i.

    Attributes:
        mass: link mass [kg].
        com: centre of mass in DH frame i [m], shape (3,).
        inertia: inertia tensor about the CoM, axes parallel to frame i [kg m^2], shape (3, 3).
            May be indefinite for the Gaz et al. (2016) set (see docs/robot.md).
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _ro(self.com, (3,)))
        object.__setattr__(self, "inertia", _ro(self.inertia, (3, 3)))

    @property
    def inertia_is_psd(self) -> bool:
        """Whether the rotational inertia about the CoM is positive semidefinite."""
        return bool(np.linalg.eigvalsh(self.inertia).min() >= -1e-12)


@dataclass(frozen=True)
class RobotParams:
    """All parameters of the arm, SI units.

    Attributes:
        name: robot name.
        dh: DH table (thesis Table 2.1).
        q_min, q_max: joint position limits [rad], shape (7,) (thesis Table A.2).
        dq_max: joint velocity limits [rad/s], shape (7,).
        tau_max: joint torque limits [N m], shape (7,).
        links: the seven link parameter sets, link i attached to DH frame i.
        gravity: magnitude of the gravitational acceleration [m/s^2], along -z of the base.
        base_to_shoulder: height of the shoulder (DH frame 0) above the mounting flange [m].
        wrist_centre_to_flange: distance of the tool flange from the wrist centre along z7 [m].
        urdf_joint_sign: for parameters converted from a URDF (the LBR iiwa,
            :mod:`ropewind.robot.iiwa`), the direction of each URDF joint relative to the DH
            axis, q_URDF = urdf_joint_sign * q [-], shape (7,); None for the LWR.
    """

    name: str
    dh: DHTable
    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    tau_max: np.ndarray
    links: tuple[LinkParams, ...]
    gravity: float
    base_to_shoulder: float
    wrist_centre_to_flange: float
    urdf_joint_sign: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("q_min", "q_max", "dq_max", "tau_max"):
            object.__setattr__(self, name, _ro(getattr(self, name), (7,)))
        if self.urdf_joint_sign is not None:
            sign = _ro(self.urdf_joint_sign, (7,))
            if not np.isin(sign, (-1.0, 1.0)).all():
                raise InvalidInputError(f"urdf_joint_sign must be +-1 per joint, got {sign}")
            object.__setattr__(self, "urdf_joint_sign", sign)
        if len(self.links) != 7:
            raise InvalidInputError(f"expected 7 links, got {len(self.links)}")


def _inertia_matrix(d: dict[str, float]) -> np.ndarray:
    return np.array(
        [
            [d["xx"], d["xy"], d["xz"]],
            [d["xy"], d["yy"], d["yz"]],
            [d["xz"], d["yz"], d["zz"]],
        ]
    )


@lru_cache(maxsize=1)
def load_lwr4p() -> RobotParams:
    """Load the KUKA LWR IV+ parameters shipped in ``ropewind/robot/data/lwr4p.json``.

    Returns:
        The parameters in SI units (degrees converted to radians).
    """
    text = resources.files("ropewind.robot").joinpath("data/lwr4p.json").read_text("utf-8")
    raw = json.loads(text)
    dh = raw["dh_standard"]
    qlim = np.deg2rad(np.asarray(raw["joint_position_limits_deg"]["value"], dtype=float))
    dyn = raw["dynamic_parameters"]
    links = tuple(
        LinkParams(
            mass=lk["mass_kg"],
            com=lk["com_m"],
            inertia=_inertia_matrix(lk["inertia_about_com_kgm2"]),
        )
        for lk in dyn["links"]
    )
    return RobotParams(
        name=raw["robot"],
        dh=DHTable(d=dh["d_m"], a=dh["a_m"], alpha=np.deg2rad(dh["alpha_deg"])),
        q_min=-qlim,
        q_max=qlim,
        dq_max=np.deg2rad(raw["joint_velocity_limits_deg_s"]["value"]),
        tau_max=raw["joint_torque_limits_Nm"]["value"],
        links=links,
        gravity=float(dyn["gravity_m_s2"]),
        base_to_shoulder=float(raw["base_to_shoulder_m"]["value"]),
        wrist_centre_to_flange=float(raw["wrist_centre_to_flange_m"]["value"]),
    )


#: Diagonal of the constant matrix B~ of Eq. (2.61) [kg m^2]: the thesis found B~ = I with
#: B~_22 = 0 to give the smallest tracking errors on the real robot (end of §2.5).
THESIS_REDUCED_INERTIA_KGM2 = (1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0)
