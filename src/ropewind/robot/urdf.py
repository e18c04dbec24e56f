"""A user's own dynamics of an SRS arm from a URDF file, checked against a model's kinematics.

``[robot] urdf = "FILE.urdf"`` (issue 16): a calibrated URDF of an arm of the family of
``[robot] model`` (the KUKA LWR IV+ or an LBR iiwa) supplies the link inertials; the
kinematics, the joint, velocity and torque limits and gravity stay those of the model (its
data file), so the analytic IK (thesis §2.2) and every limit check keep working.

Loading (:func:`srs_params_from_urdf`):

1. Pinocchio's URDF parser (``pin.buildModelFromUrdf``) builds the tree; it must be one chain of
   exactly 7 revolute joints (links fixed to a link, such as a flange or a tool, are merged into
   it by the parser and count with its inertia; the root link's own inertia is fixed to the
   world and dropped).
2. The URDF's root link is the mounting flange. At q = 0 both chains stand stretched upwards:
   the axes of joints 2, 4, 6 are horizontal at the heights of the shoulder, elbow and wrist,
   which give the URDF's lengths d_bs, d_se, d_ew; each must equal the model's within
   :data:`LENGTH_TOL_M`, else the error names the length. Each joint axis must be parallel to
   the DH axis z_{i-1} (Eq. 2.2); its direction gives q_URDF = sign * q_DH
   (``urdf_joint_sign``).
3. At :data:`CHECK_CONFIGURATIONS_DEG` (q = 0 and four configurations spread over the joint
   ranges), joint i of the URDF, at q_URDF = sign * q, must lie on the line of the model's DH
   axis z_{i-1}: direction within :data:`AXIS_TOL_RAD`, distance of its origin from that line
   within :data:`LENGTH_TOL_M`.
4. URDF joint frame i and DH frame i are both fixed to link i, so X_i = (T^DH_i)^-1 T^URDF_i at
   q = 0 holds at every q; each link inertia is moved by it into DH frame i (centre of mass
   c_DH = R_X c + p_X, inertia about it R_X I R_X^T), as :mod:`ropewind.robot.iiwa` does for the
   shipped URDF sets.

The tolerances allow the rounding of a hand-written or exported file (0.1 mm, 0.1 mrad), not a
different arm: a calibration that moves an axis farther is not the model's kinematics, which
ropewind would keep using.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ropewind.exceptions import InvalidInputError
from ropewind.robot.params import DHTable, LinkParams, RobotParams

__all__ = [
    "AXIS_TOL_RAD",
    "CHECK_CONFIGURATIONS_DEG",
    "LENGTH_TOL_M",
    "srs_params_from_urdf",
]

LENGTH_TOL_M = 1e-4
"""Largest difference of a URDF length or joint-axis position from the model's [m]."""
AXIS_TOL_RAD = 1e-4
"""Largest angle between a URDF joint axis and the model's DH axis [rad]."""
CHECK_CONFIGURATIONS_DEG = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [30.0, 45.0, -60.0, -90.0, 20.0, 60.0, 90.0],
        [-100.0, -70.0, 120.0, 45.0, -150.0, -30.0, -160.0],
        [150.0, 100.0, 30.0, -110.0, 80.0, 110.0, 10.0],
        [-10.0, -20.0, -160.0, 100.0, 160.0, -100.0, 170.0],
    ]
)
"""Joint angles (DH convention) at which the URDF's axes are compared [deg], shape (5, 7);
within the joint limits of every model (+-170, +-120, +-170, +-120, +-170, +-120, +-170)."""

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_LENGTHS = (  # (joint whose axis height at q = 0 ends the length, name, DH index or None)
    (2, "shoulder height above the mounting flange d_bs", None),
    (4, "shoulder-elbow length d_se (DH d3)", 2),
    (6, "elbow-wrist length d_ew (DH d5)", 4),
)


def _dh_frames(dh: DHTable, base_to_shoulder: float, q: np.ndarray) -> list[np.ndarray]:
    """DH frames 0..7 seen from the mounting flange: T_0 = Tz(d_bs), T_i = T_{i-1} A_i(q_i),
    A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) (Eq. 2.2)."""
    T = np.eye(4)
    T[2, 3] = base_to_shoulder
    frames = [T]
    for qi, d, a, alpha in zip(q, dh.d, dh.a, dh.alpha, strict=True):
        cq, sq, ca, sa = math.cos(qi), math.sin(qi), math.cos(alpha), math.sin(alpha)
        A = np.array(
            [
                [cq, -sq * ca, sq * sa, a * cq],
                [sq, cq * ca, -cq * sa, a * sq],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        frames.append(frames[-1] @ A)
    return frames


def _load(path: Path) -> pin.Model:
    if not path.is_file():
        raise InvalidInputError(f"{path}: URDF file not found; allowed: an existing .urdf file")
    try:
        return pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # noqa: BLE001 - Pinocchio raises ValueError/RuntimeError
        raise InvalidInputError(f"{path}: not a readable URDF ({exc})") from None


def _check_chain(model: pin.Model, where: str) -> None:
    joints = [f"{model.names[i]} ({model.joints[i].shortname()})" for i in range(1, model.njoints)]
    ok = (
        model.njoints == 8
        and model.nq == model.nv == 7
        and all(model.joints[i].shortname() in _REVOLUTE for i in range(1, 8))
        and all(model.parents[i] == i - 1 for i in range(1, 8))
    )
    if not ok:
        raise InvalidInputError(
            f"{where}: {len(joints)} movable joint(s) ({', '.join(joints) or 'none'}); an SRS "
            "arm of this family has exactly 7 revolute joints in one chain from the root link "
            "(other joints must be fixed)"
        )


def _axes(model: pin.Model, data: pin.Data, q_urdf: np.ndarray):
    """Joint axes (unit, world) and joint origins of the URDF at q_urdf, each (7, 3)."""
    pin.computeJointJacobians(model, data, q_urdf)
    axes = np.array(data.J[3:, :].T)  # angular part of each world-frame column: the axis
    origins = np.array([data.oMi[i].translation for i in range(1, 8)])
    return axes / np.linalg.norm(axes, axis=1)[:, None], origins


def srs_params_from_urdf(path: str | Path, reference: RobotParams) -> RobotParams:
    """The parameters of ``reference`` with the link inertials of the URDF at ``path``.

    See the module docstring for the checks (steps 1-3) and the conversion (step 4).

    Args:
        path: the URDF file; its root link is the mounting flange.
        reference: the model it must match (``robot_model(name).params``).

    Returns:
        ``reference`` with ``links`` from the URDF (in DH frames), ``urdf_joint_sign`` of its
        joints and a name that names the file; kinematics, limits and gravity unchanged.

    Raises:
        InvalidInputError: the file is missing or unreadable, is not a chain of 7 revolute
            joints, a length or a joint axis differs from ``reference`` beyond the tolerances,
            or a link has no mass. The message names the file and what differs.
    """
    path = Path(path)
    where = str(path)
    model = _load(path)
    _check_chain(model, where)
    data = model.createData()
    dh, d_bs = reference.dh, float(reference.base_to_shoulder)

    # Step 2: lengths and axis directions at q = 0.
    axes0, origins0 = _axes(model, data, np.zeros(7))
    T0 = _dh_frames(dh, d_bs, np.zeros(7))
    heights = {0: 0.0, 2: origins0[1, 2], 4: origins0[3, 2], 6: origins0[5, 2]}
    prev = 0
    for joint, what, k in _LENGTHS:
        if abs(axes0[joint - 1, 2]) > AXIS_TOL_RAD:  # checked below; a length needs it level
            break
        got = heights[joint] - heights[prev]
        want = d_bs if k is None else float(dh.d[k])
        if abs(got - want) > LENGTH_TOL_M:
            raise InvalidInputError(
                f"{where}: {what} is {got:.4f} m, {reference.name} has {want:.4f} m "
                f"(allowed difference {LENGTH_TOL_M * 1e3:g} mm); the URDF is not this arm"
            )
        prev = joint
    signs = np.sign([axes0[i] @ T0[i][:3, 2] for i in range(7)])
    signs[signs == 0.0] = 1.0  # a perpendicular axis: the direction check below reports it

    # Step 3: every joint on its DH axis line, at several configurations.
    for q_deg in CHECK_CONFIGURATIONS_DEG:
        q = np.radians(q_deg)
        axes, origins = _axes(model, data, signs * q)
        T = _dh_frames(dh, d_bs, q)
        for i in range(7):
            z, o = signs[i] * T[i][:3, 2], T[i][:3, 3]
            angle = math.atan2(np.linalg.norm(np.cross(axes[i], z)), float(axes[i] @ z))
            off = float(np.linalg.norm(np.cross(origins[i] - o, T[i][:3, 2])))
            if angle > AXIS_TOL_RAD or off > LENGTH_TOL_M:
                raise InvalidInputError(
                    f"{where}: joint {i + 1} ({model.names[i + 1]}) is not on the DH axis z{i} "
                    f"of {reference.name} at q = {np.array2string(q_deg, precision=0)} deg "
                    f"(axis {math.degrees(angle):.3g} deg off, {off * 1e3:.3g} mm from the "
                    f"line; allowed {AXIS_TOL_RAD:g} rad, {LENGTH_TOL_M * 1e3:g} mm); the "
                    "URDF is not this arm"
                )

    # Step 4: inertials into the DH frames (X_i at q = 0).
    pin.forwardKinematics(model, data, np.zeros(7))
    links = []
    for i in range(7):
        Y = model.inertias[i + 1]
        if not float(Y.mass) > 0.0:
            raise InvalidInputError(
                f"{where}: link of joint {i + 1} ({model.names[i + 1]}) has mass {Y.mass} kg; "
                "allowed: > 0 (every link needs an <inertial>)"
            )
        X = pin.SE3(np.linalg.inv(T0[i + 1])) * data.oMi[i + 1]  # URDF joint i in DH frame i
        Y_dh = X.act(Y)
        links.append(
            LinkParams(mass=float(Y_dh.mass), com=np.array(Y_dh.lever), inertia=Y_dh.inertia)
        )
    return dataclasses.replace(
        reference,
        name=f"{reference.name} (dynamics: {path.name})",
        links=tuple(links),
        urdf_joint_sign=signs,
    )
