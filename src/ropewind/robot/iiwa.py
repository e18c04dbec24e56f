"""Robot parameters of the KUKA LBR iiwa 7 R800 and iiwa 14 R820 (issue 16).

Kinematics and limits come from ``data/iiwa.json`` (its sources and contradictions are listed
there): the same spherical-roll-shoulder structure as the LWR IV+, i.e. the thesis' standard DH
alpha pattern (Table 2.1, Eq. (2.2)) with a = 0 and other d; base frame 0 at the shoulder,
``d_bs`` above the mounting flange; frame 7 at the wrist centre, ``d_wf`` below the tool flange.

Dynamics come from one public URDF per model, transcribed verbatim in its own link frames in
``data/iiwa_inertials.json`` (iiwa 14: Drake's ``iiwa14_no_collision.urdf``; iiwa 7: the
``iiwa7.urdf`` of facebookresearch/differentiable-robot-model; why these, see that file and
docs/robot.md). URDF link frames are not DH frames, so :func:`urdf_link_to_dh` converts them:

1. Both chains are evaluated at their zero configuration (the arm stretched upwards; both
   conventions have no joint offsets), the URDF chain from the mounting flange (URDF
   ``iiwa_link_0``), the DH chain from the flange too (frame 0 = Tz(d_bs)).
2. Joint i of the URDF must lie on the same line as the DH axis z_{i-1} (checked to 1e-9 m):
   otherwise the two descriptions are not the same arm and loading fails. Its direction is
   +z_{i-1} or -z_{i-1}: ``urdf_joint_sign[i]`` = +1 or -1, and q_URDF = sign * q_DH.
3. URDF link frame i and DH frame i are both rigidly attached to link i, so the transform
   X_i = (T_0^DH_i)^-1 T_0^URDF_i at zero holds at every q. The CoM moves as a point,
   c_DH = R_X c_URDF + p_X, and the inertia about the CoM rotates, I_DH = R_X R_o I R_o^T R_X^T
   (R_o: the URDF inertial's own rpy).

tests/robot/test_robot_iiwa.py proves the conversion: M(q) and g(q) of the resulting model
equal Pinocchio's URDF parser on a URDF written from the same numbers in the URDF frames.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Literal

import numpy as np

from ropewind.exceptions import InvalidInputError
from ropewind.robot.params import DHTable, LinkParams, RobotParams, load_lwr4p

__all__ = ["IIWA_VARIANTS", "IiwaVariant", "load_iiwa", "urdf_joint_signs", "urdf_link_to_dh"]

IiwaVariant = Literal["iiwa7", "iiwa14"]
#: Model key -> (section of data/iiwa.json and data/iiwa_inertials.json, display name).
IIWA_VARIANTS: dict[str, tuple[str, str]] = {
    "iiwa7": ("iiwa7_R800", "KUKA LBR iiwa 7 R800"),
    "iiwa14": ("iiwa14_R820", "KUKA LBR iiwa 14 R820"),
}
_AXIS_TOL = 1e-9  # [m] / [-]: joint axes of the URDF on the DH axes at the zero configuration


def _read(name: str) -> dict:
    text = resources.files("ropewind.robot").joinpath(f"data/{name}").read_text("utf-8")
    return json.loads(text)


def _rpy(rpy: list[float]) -> np.ndarray:
    """URDF rotation: fixed-axis roll, pitch, yaw, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _hom(R: np.ndarray, p: object) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(p, dtype=float)
    return T


def _dh_frames_at_zero(dh: DHTable, base_to_shoulder: float) -> list[np.ndarray]:
    """DH frames 0..7 at q = 0 seen from the mounting flange, Eq. (2.2) with q_i = 0."""
    frames = [_hom(np.eye(3), (0.0, 0.0, base_to_shoulder))]
    for d, a, alpha in zip(dh.d, dh.a, dh.alpha, strict=True):
        ca, sa = np.cos(alpha), np.sin(alpha)
        rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
        frames.append(frames[-1] @ _hom(rx, (a, 0.0, d)))
    return frames


def _urdf_frames_at_zero(joints: list[dict]) -> list[np.ndarray]:
    """URDF link frames 0..7 at q = 0 seen from link 0 (the mounting flange)."""
    frames = [np.eye(4)]
    for j in joints:
        frames.append(frames[-1] @ _hom(_rpy(j["rpy"]), j["xyz"]))
    return frames


def urdf_joint_signs(
    joints: list[dict], dh: DHTable, base_to_shoulder: float, where: str = "URDF"
) -> np.ndarray:
    """Direction of each URDF joint axis relative to the DH axis z_{i-1}: q_URDF = sign * q_DH.

    Args:
        joints: seven URDF joints, each ``{"xyz", "rpy", "axis"}`` in the parent link frame.
        dh: the DH table the URDF must match.
        base_to_shoulder: height of DH frame 0 above URDF link 0 [m].
        where: name of the URDF, for the error message.

    Returns:
        +1.0 or -1.0 per joint, shape (7,).

    Raises:
        InvalidInputError: a URDF joint axis is not on the DH axis line at the zero
            configuration (not the same SRS arm, or a joint offset).
    """
    if len(joints) != 7:
        raise InvalidInputError(f"{where}: expected 7 revolute joints, got {len(joints)}")
    T_dh = _dh_frames_at_zero(dh, base_to_shoulder)
    T_u = _urdf_frames_at_zero(joints)
    signs = np.empty(7)
    for i, j in enumerate(joints):
        axis = T_u[i + 1][:3, :3] @ np.asarray(j["axis"], dtype=float)
        axis /= np.linalg.norm(axis)
        z = T_dh[i][:3, 2]
        off = T_u[i + 1][:3, 3] - T_dh[i][:3, 3]
        if np.linalg.norm(np.cross(axis, z)) > _AXIS_TOL or np.linalg.norm(np.cross(off, z)) > (
            _AXIS_TOL
        ):
            raise InvalidInputError(
                f"{where}: joint {i + 1} is not on the DH axis z{i} at q = 0 (axis {axis}, "
                f"offset {off} m from DH frame {i}); the URDF must describe the same SRS arm "
                "with the same zero configuration"
            )
        signs[i] = np.sign(axis @ z)
    return signs


def urdf_link_to_dh(
    joints: list[dict], links: list[dict], dh: DHTable, base_to_shoulder: float
) -> tuple[LinkParams, ...]:
    """Convert URDF link inertials (URDF link frames) to :class:`LinkParams` in DH frames.

    See the module docstring for the method (steps 1-3). Call :func:`urdf_joint_signs` first:
    it checks that both chains are the same arm.

    Args:
        joints: seven URDF joints ``{"xyz", "rpy", "axis"}``.
        links: seven URDF inertials ``{"xyz", "rpy", "mass", "ixx", ..., "izz"}`` of links 1-7.
        dh: the DH table.
        base_to_shoulder: height of DH frame 0 above URDF link 0 [m].

    Returns:
        The seven links, CoM in DH frame i, inertia about the CoM along DH frame i's axes.
    """
    T_dh = _dh_frames_at_zero(dh, base_to_shoulder)
    T_u = _urdf_frames_at_zero(joints)
    out = []
    for i, lk in enumerate(links):
        X = np.linalg.inv(T_dh[i + 1]) @ T_u[i + 1]  # URDF link frame i in DH frame i
        R = X[:3, :3] @ _rpy(lk["rpy"])  # CoM frame axes in DH frame i
        inertia_com = np.array(
            [
                [lk["ixx"], lk["ixy"], lk["ixz"]],
                [lk["ixy"], lk["iyy"], lk["iyz"]],
                [lk["ixz"], lk["iyz"], lk["izz"]],
            ],
            dtype=float,
        )
        com = X[:3, :3] @ np.asarray(lk["xyz"], dtype=float) + X[:3, 3]
        out.append(LinkParams(mass=lk["mass"], com=com, inertia=R @ inertia_com @ R.T))
    return tuple(out)


@lru_cache(maxsize=2)
def load_iiwa(variant: IiwaVariant) -> RobotParams:
    """Load the parameters of an LBR iiwa, SI units.

    Args:
        variant: ``"iiwa7"`` (LBR iiwa 7 R800) or ``"iiwa14"`` (LBR iiwa 14 R820).

    Returns:
        The parameters: DH alpha of thesis Table 2.1, d and limits from data/iiwa.json, links
        converted from the URDF set to DH frames, ``urdf_joint_sign`` with q_URDF = sign * q_DH.

    Raises:
        InvalidInputError: unknown variant, or the URDF set does not match the DH chain.
    """
    if variant not in IIWA_VARIANTS:
        raise InvalidInputError(
            f"unknown iiwa variant {variant!r}; allowed: {', '.join(sorted(IIWA_VARIANTS))}"
        )
    key, name = IIWA_VARIANTS[variant]
    kin = _read("iiwa.json")[key]
    dyn = _read("iiwa_inertials.json")[key]
    # The alpha pattern is the LWR's (thesis Table 2.1); a = 0; d only at the elbow and wrist.
    dh = DHTable(
        d=np.array([0.0, 0.0, kin["d3_se"], 0.0, kin["d5_ew"], 0.0, 0.0]),
        a=np.zeros(7),
        alpha=load_lwr4p().dh.alpha,
    )
    d_bs = float(kin["d_bs"])
    signs = urdf_joint_signs(dyn["joints"], dh, d_bs, where=dyn["source"])
    qlim = np.deg2rad(np.asarray(kin["joint_limits_deg"], dtype=float))
    return RobotParams(
        name=name,
        dh=dh,
        q_min=-qlim,
        q_max=qlim,
        dq_max=np.deg2rad(kin["velocity_limits_deg_s"]),
        tau_max=kin["torque_limits_Nm"],
        links=urdf_link_to_dh(dyn["joints"], dyn["links"], dh, d_bs),
        gravity=float(dyn["gravity_m_s2"]),
        base_to_shoulder=d_bs,
        wrist_centre_to_flange=float(kin["d_wf"]),
        urdf_joint_sign=signs,
    )
