"""Kinematics and rigid-body dynamics of an SRS 7-DoF arm (thesis §2.1, §2.3, §2.4).

``lwr4()`` builds the KUKA LWR IV+ of the thesis; ``iiwa7()`` and ``iiwa14()`` the KUKA LBR
iiwa 7 R800 and 14 R820 (same DH alpha pattern, other lengths, limits and dynamics; see
:mod:`ropewind.robot.iiwa`).

The Pinocchio model is built programmatically from the DH table (thesis Table 2.1,
Eq. (2.2)) and the link parameters (LWR: Gaz et al. 2016): Pinocchio joint i rotates about z_{i-1}
(it sits at DH frame i-1), and DH frame i = joint frame i * Tz(d_i) Tx(a_i) Rx(alpha_i). Link i
is rigidly attached to DH frame i.

Thread safety: a :class:`RobotModel` owns one Pinocchio ``Data``; its methods are not
re-entrant. Use one :class:`RobotWorkspace` (``robot.workspace()``) per thread / control loop.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from ropewind.exceptions import InvalidInputError
from ropewind.robot.iiwa import IiwaVariant, load_iiwa
from ropewind.robot.ik import AnalyticIK
from ropewind.robot.params import THESIS_REDUCED_INERTIA_KGM2, RobotParams, load_lwr4p
from ropewind.robot.validation import Q_NAME, check_q_dq, check_vec
from ropewind.robot.workspace import RobotWorkspace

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

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Payload:
    """Rigid payload at the TCP, e.g. the spool end-effector of thesis §4.3.

    Attributes:
        mass_kg: payload mass [kg], >= 0.
        com_m: centre of mass in the TCP frame [m], shape (3,).
        inertia_kgm2: inertia about the CoM, axes of the TCP frame [kg m^2], shape (3, 3),
            symmetric.
    """

    mass_kg: float
    com_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia_kgm2: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self) -> None:
        m = float(self.mass_kg)
        if not math.isfinite(m) or m < 0.0:
            raise InvalidInputError(f"Payload.mass_kg must be finite and >= 0, got {m}")
        com = np.array(self.com_m, dtype=float)
        if com.shape != (3,) or not np.isfinite(com).all():
            raise InvalidInputError(f"Payload.com_m must be finite, shape (3,); got {com.shape}")
        inertia = np.array(self.inertia_kgm2, dtype=float)
        if inertia.shape != (3, 3) or not np.isfinite(inertia).all():
            raise InvalidInputError(
                f"Payload.inertia_kgm2 must be finite, shape (3, 3); got {inertia.shape}"
            )
        if np.abs(inertia - inertia.T).max() > 1e-12:
            raise InvalidInputError("Payload.inertia_kgm2 must be symmetric")
        object.__setattr__(self, "mass_kg", m)
        object.__setattr__(self, "com_m", _ro(com))
        object.__setattr__(self, "inertia_kgm2", _ro(inertia))


def _dh_placement(d: float, a: float, alpha: float) -> pin.SE3:
    """Tz(d) Tx(a) Rx(alpha): the constant part of Eq. (2.2)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    R = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    return pin.SE3(R, np.array([a, 0.0, d]))


class RobotModel:
    """Rigid-body model of an SRS arm: kinematics, Jacobians, dynamics, analytic IK.

    Build it with :func:`lwr4`, :func:`iiwa7` or :func:`iiwa14`. All arrays are SI: m, rad,
    rad/s, N m. Joint vectors have shape (7,). Poses are homogeneous transforms
    ``T_base_<frame>`` of shape (4, 4).
    """

    def __init__(
        self,
        params: RobotParams,
        tool_offset: float = 0.0,
        base: Literal["shoulder", "flange"] = "shoulder",
        payload: Payload | None = None,
        reduced_inertia: np.ndarray | None = None,
        armature: np.ndarray | None = None,
    ) -> None:
        """Build the model.

        Args:
            params: robot parameters (:func:`ropewind.robot.params.load_lwr4p`,
                :func:`ropewind.robot.iiwa.load_iiwa`).
            tool_offset: distance of the TCP (spool centre) from the wrist centre along z7 [m].
            base: ``"shoulder"`` (DH frame 0, thesis Fig. 2.1) or ``"flange"`` (mounting flange,
                ``params.base_to_shoulder`` below the shoulder).
            payload: rigid payload at the TCP, included in all dynamics terms; None for none.
            reduced_inertia: diagonal of B~ of Eq. (2.61) [kg m^2], shape (7,); None for the
                thesis' choice I with B~_22 = 0.
            armature: rotor inertia reflected to each joint [kg m^2], shape (7,), added to the
                diagonal of M(q) in every dynamics term (Pinocchio's ``armature``); None: zero.
                A robot whose joint-torque loop makes it behave like M + B~ (Eq. 2.61) is
                modelled with ``armature = reduced_inertia``.
        """
        tool_offset = float(tool_offset)
        if not math.isfinite(tool_offset):
            raise InvalidInputError(f"tool_offset must be finite [m], got {tool_offset}")
        if base not in ("shoulder", "flange"):
            raise InvalidInputError(f"base must be 'shoulder' or 'flange', got {base!r}")
        if payload is not None and not isinstance(payload, Payload):
            raise InvalidInputError(f"payload must be a Payload or None, got {type(payload)}")
        b = THESIS_REDUCED_INERTIA_KGM2 if reduced_inertia is None else reduced_inertia
        b = check_vec(b, 7, "reduced_inertia", "kg m^2").copy()
        if (b < 0).any():
            raise InvalidInputError("reduced_inertia must be >= 0 [kg m^2]")
        self.params = params
        self.tool_offset = tool_offset
        self.base = base
        self.payload = payload
        self.reduced_inertia = _ro(b)
        arm = np.zeros(7) if armature is None else check_vec(armature, 7, "armature", "kg m^2")
        if (arm < 0).any():
            raise InvalidInputError("armature must be >= 0 [kg m^2]")
        self.armature = _ro(np.array(arm))
        self.dof = 7
        self.q_min = params.q_min
        self.q_max = params.q_max
        self.dq_max = params.dq_max
        self.tau_max = params.tau_max
        z0 = params.base_to_shoulder if base == "flange" else 0.0
        self.T_base_shoulder = _ro(np.array(pin.SE3(np.eye(3), np.array([0, 0, z0])).homogeneous))
        self._build(z0)
        self.pin_model.armature = np.array(self.armature)
        self._ik = AnalyticIK(
            d3=float(params.dh.d[2]),
            d5=float(params.dh.d[4]),
            q_min=params.q_min,
            q_max=params.q_max,
            tool_offset=tool_offset,
            shoulder_height=z0,
        )

    # ------------------------------------------------------------------ model building
    def _build(self, z0: float) -> None:
        p = self.params
        model = pin.Model()
        model.name = p.name  # the arm's own name ("KUKA LWR IV+", "KUKA LBR iiwa 14 R820")
        model.gravity = pin.Motion(np.array([0.0, 0.0, -p.gravity]), np.zeros(3))
        base_place = pin.SE3(np.eye(3), np.array([0.0, 0.0, z0]))
        self._dh_frame_ids = [
            model.addFrame(pin.Frame("dh0", 0, 0, base_place, pin.FrameType.OP_FRAME))
        ]
        self._com_frame_ids = []
        parent, place = 0, base_place
        for i in range(7):
            jid = model.addJoint(parent, pin.JointModelRZ(), place, f"joint{i + 1}")
            model.lowerPositionLimit[i] = p.q_min[i]
            model.upperPositionLimit[i] = p.q_max[i]
            model.velocityLimit[i] = p.dq_max[i]
            model.effortLimit[i] = p.tau_max[i]
            X = _dh_placement(p.dh.d[i], p.dh.a[i], p.dh.alpha[i])  # Eq. (2.2)
            lk = p.links[i]
            # pin.Inertia accepts the non-PSD Gaz tensors without any check (docs/robot.md).
            inertia = X.act(pin.Inertia(lk.mass, lk.com, lk.inertia))
            if i == 6 and self.payload is not None:
                pl = self.payload
                X_tcp = X * pin.SE3(np.eye(3), np.array([0.0, 0.0, self.tool_offset]))
                inertia = inertia + X_tcp.act(
                    pin.Inertia(pl.mass_kg, pl.com_m.copy(), pl.inertia_kgm2.copy())
                )
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            self._dh_frame_ids.append(
                model.addFrame(pin.Frame(f"dh{i + 1}", jid, 0, X, pin.FrameType.OP_FRAME))
            )
            X_com = X * pin.SE3(np.eye(3), lk.com.copy())
            self._com_frame_ids.append(
                model.addFrame(pin.Frame(f"com{i + 1}", jid, 0, X_com, pin.FrameType.OP_FRAME))
            )
            parent, place = jid, X
        X7 = _dh_placement(p.dh.d[6], p.dh.a[6], p.dh.alpha[6])
        X_tcp = X7 * pin.SE3(np.eye(3), np.array([0.0, 0.0, self.tool_offset]))
        self._tcp_id = model.addFrame(pin.Frame("tcp", 7, 0, X_tcp, pin.FrameType.OP_FRAME))
        self.pin_model = model
        self._data = model.createData()

    @property
    def tcp_frame_id(self) -> int:
        """Pinocchio frame id of the TCP."""
        return self._tcp_id

    def _q(self, q: object) -> np.ndarray:
        return check_vec(q, 7, Q_NAME, "rad")

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: np.ndarray) -> np.ndarray:
        """Pose of the TCP in the base frame, Eq. (2.3)-(2.4) plus the tool offset.

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            T_base_tcp, shape (4, 4).
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        pin.forwardKinematics(self.pin_model, self._data, q)
        return pin.updateFramePlacement(self.pin_model, self._data, self._tcp_id).homogeneous

    def link_poses(self, q: np.ndarray) -> np.ndarray:
        """Poses of the DH frames 0..7 in the base frame, Eq. (2.2)-(2.3).

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            T_base_i for i = 0..7, shape (8, 4, 4). Frame 7 is the wrist centre (not the TCP).
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        pin.forwardKinematics(self.pin_model, self._data, q)
        out = np.empty((8, 4, 4))
        for k, fid in enumerate(self._dh_frame_ids):
            out[k] = pin.updateFramePlacement(self.pin_model, self._data, fid).homogeneous
        return out

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian of the TCP, Eq. (2.31)-(2.41) for the TCP point.

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            J, shape (6, 7): rows [v; omega] of the TCP in base-frame axes (LOCAL_WORLD_ALIGNED).
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        return pin.computeFrameJacobian(self.pin_model, self._data, q, self._tcp_id, _LWA)

    def com_positions(self, q: np.ndarray) -> np.ndarray:
        """Centres of mass of links 1..7 in the base frame, Eq. (2.35).

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            p_0^i, shape (7, 3) [m].
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        pin.forwardKinematics(self.pin_model, self._data, q)
        return np.array(
            [
                pin.updateFramePlacement(self.pin_model, self._data, f).translation
                for f in self._com_frame_ids
            ]
        )

    def com_jacobians(self, q: np.ndarray) -> np.ndarray:
        """Jacobians of the link centres of mass, Eq. (2.31)-(2.41).

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            J_0^i for links i = 1..7, shape (7, 6, 7): rows [v; omega] of the CoM of link i in
            base-frame axes. Columns j > i are zero.
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        pin.computeJointJacobians(self.pin_model, self._data, q)
        out = np.empty((7, 6, 7))
        for k, fid in enumerate(self._com_frame_ids):
            out[k] = pin.getFrameJacobian(self.pin_model, self._data, fid, _LWA)
        return out

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space mass matrix M(q), Eq. (2.46)-(2.49) (rigid body, payload included).

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            M, shape (7, 7), symmetric positive definite [kg m^2]. Does not include the
            reduced motor inertia B~ of Eq. (2.61); add ``np.diag(robot.reduced_inertia)``.
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        return pin.crba(self.pin_model, self._data, q)  # Pinocchio 4 fills both triangles

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, dq) from the Christoffel symbols, Eq. (2.50).

        dM/dt - 2 C is skew-symmetric and C dq + g = :meth:`nonlinear_effects`.

        Args:
            q: joint angles [rad], shape (7,).
            dq: joint velocities [rad/s], shape (7,).

        Returns:
            C, shape (7, 7) [kg m^2 / s].
        """
        q, dq = check_q_dq(q, dq)
        return pin.computeCoriolisMatrix(self.pin_model, self._data, q, dq)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Vector of potential forces g(q) = dV/dq, Eq. (2.51)-(2.53).

        Args:
            q: joint angles [rad], shape (7,).

        Returns:
            g, shape (7,) [N m].
        """
        q = check_vec(q, 7, Q_NAME, "rad")
        return pin.computeGeneralizedGravity(self.pin_model, self._data, q)

    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """n(q, dq) = C(q, dq) dq + g(q) of Eq. (3.1).

        Args:
            q: joint angles [rad], shape (7,).
            dq: joint velocities [rad/s], shape (7,).

        Returns:
            n, shape (7,) [N m].
        """
        q, dq = check_q_dq(q, dq)
        return pin.nonLinearEffects(self.pin_model, self._data, q, dq)

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """Joint torques M ddq + C dq + g of Eq. (2.44) with tau_ext = 0 (RNEA).

        Args:
            q: joint angles [rad], shape (7,).
            dq: joint velocities [rad/s], shape (7,).
            ddq: joint accelerations [rad/s^2], shape (7,).

        Returns:
            tau, shape (7,) [N m].
        """
        q, dq = check_q_dq(q, dq)
        ddq = check_vec(ddq, 7, "ddq (joint accelerations)", "rad/s^2")
        return pin.rnea(self.pin_model, self._data, q, dq, ddq)

    def forward_dynamics(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau: np.ndarray,
        tau_ext: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint accelerations of Eq. (2.44): M ddq + C dq + g = tau + tau_ext.

        Uses Pinocchio's ABA; it is exact here although some link inertias are not PSD,
        because M(q) stays positive definite (docs/robot.md; checked against CRBA + solve).

        Args:
            q: joint angles [rad], shape (7,).
            dq: joint velocities [rad/s], shape (7,).
            tau: joint (motor) torques [N m], shape (7,).
            tau_ext: external joint torques [N m], shape (7,), or None.

        Returns:
            ddq, shape (7,) [rad/s^2].
        """
        q, dq = check_q_dq(q, dq)
        tau = check_vec(tau, 7, "tau (joint torques)", "N m")
        if tau_ext is not None:
            tau = tau + check_vec(tau_ext, 7, "tau_ext (external joint torques)", "N m")
        return pin.aba(self.pin_model, self._data, q, dq, tau)

    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> float:
        """Kinetic energy T = dq^T M dq / 2, Eq. (2.45) [J]."""
        q, dq = check_q_dq(q, dq)
        return float(pin.computeKineticEnergy(self.pin_model, self._data, q, dq))

    def potential_energy(self, q: np.ndarray) -> float:
        """Potential energy V of Eq. (2.52) [J] (zero at base height)."""
        q = check_vec(q, 7, Q_NAME, "rad")
        return float(pin.computePotentialEnergy(self.pin_model, self._data, q))

    # ------------------------------------------------------------------ inverse kinematics
    def ik(
        self,
        T_base_tcp: np.ndarray,
        psi: float,
        *,
        q_ref: np.ndarray | None = None,
        search_psi: bool = True,
        return_psi: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, float]:
        """Analytic inverse kinematics for a pose and an arm angle (thesis §2.2).

        See :meth:`ropewind.robot.ik.AnalyticIK.ik` for the branch selection and the
        arm-angle search.

        Args:
            T_base_tcp: desired TCP pose in the base frame, shape (4, 4).
            psi: arm angle [rad].
            q_ref: if given, shape (7,) [rad]: return the feasible branch closest to it.
            search_psi: if no branch at ``psi`` is within the joint limits, search the nearest
                arm angle that has one (thesis §2.2, end); otherwise raise.
            return_psi: also return the arm angle actually used.

        Returns:
            q, shape (7,) [rad], within the joint limits; or (q, psi_used) if ``return_psi``.

        Raises:
            UnreachableError: out of reach, no solution within the limits, or singular.
            InvalidInputError: malformed pose or arm angle.
        """
        if q_ref is not None:
            q_ref = self._q(q_ref)
        return self._ik.ik(
            T_base_tcp, psi, q_ref=q_ref, search_psi=search_psi, return_psi=return_psi
        )

    def ik_all(self, T_base_tcp: np.ndarray, psi: float) -> np.ndarray:
        """All IK branches within the joint limits for a pose and arm angle.

        Args:
            T_base_tcp: desired TCP pose, shape (4, 4).
            psi: arm angle [rad].

        Returns:
            q, shape (K, 7) [rad], 0 <= K <= 8 (sign branches of q2, q4, q6).

        Raises:
            UnreachableError: out of reach or singular (an empty result is not an error).
        """
        return self._ik.ik_all(T_base_tcp, psi)

    @property
    def analytic_ik(self) -> AnalyticIK:
        """The analytic IK of this arm (its lengths, limits, tool offset and base height), for
        the compiled path kernels of ``ropewind.robot.ik_path``."""
        return self._ik

    @functools.wraps(AnalyticIK.ik_batch)  # the same signature and docstring, stated once
    def ik_batch(self, *args, **kwargs) -> tuple[np.ndarray, np.ndarray]:
        return self._ik.ik_batch(*args, **kwargs)

    def arm_angle(self, q: np.ndarray) -> float:
        """Arm angle psi of a configuration (thesis Fig. 2.2) [rad], in (-pi, pi].

        Raises:
            UnreachableError: if psi is undefined (wrist on the shoulder axis z0, or the arm
                stretched, q4 = 0).
        """
        return self._ik.arm_angle(self._q(q))

    # ------------------------------------------------------------------ hot path
    def workspace(self, dynamics: Literal["compiled", "pinocchio"] | None = None) -> RobotWorkspace:
        """A preallocated hot-path workspace (own buffers; see :class:`RobotWorkspace`)."""
        return RobotWorkspace(self, dynamics)

    def __repr__(self) -> str:
        return (
            f"RobotModel({self.params.name}, base={self.base!r}, tool_offset={self.tool_offset}, "
            f"payload={self.payload})"
        )


def lwr4(
    tool_offset: float = 0.0,
    base: Literal["shoulder", "flange"] = "shoulder",
    payload: Payload | None = None,
    reduced_inertia: np.ndarray | None = None,
    armature: np.ndarray | None = None,
) -> RobotModel:
    """The KUKA LWR IV+ model of the thesis.

    Args:
        tool_offset: TCP (spool centre) distance from the wrist centre along z7 [m].
        base: ``"shoulder"`` (DH frame 0) or ``"flange"`` (0.3105 m below the shoulder).
        payload: rigid payload at the TCP, or None.
        reduced_inertia: diagonal of B~ of Eq. (2.61) [kg m^2], shape (7,); None for the
            thesis' I with B~_22 = 0.
        armature: reflected rotor inertia added to M(q) [kg m^2], shape (7,); None: zero.

    Returns:
        The robot model.
    """
    return RobotModel(load_lwr4p(), tool_offset, base, payload, reduced_inertia, armature)


_IIWA_DOC = """The KUKA LBR {title} (issue 16): the thesis' SRS model with the {title}'s lengths,
    limits and dynamics.

    Kinematics (the lengths d_bs, d_se, d_ew, d_wf) and the joint, velocity and torque limits
    are those of ``data/iiwa.json`` (``robot.params``); the joint angles follow the
    thesis' DH convention (Table 2.1), which for joints 2, 4 and 6 turns the other way than
    the URDF's: q_URDF = ``robot.params.urdf_joint_sign`` * q. Link dynamics: {dynamics},
    converted from the URDF link frames to the DH frames (:mod:`ropewind.robot.iiwa`).

    The thesis-specific options keep the LWR's defaults: B~ of Eq. (2.61) is a controller
    design choice, not a robot property, and the thesis' tuning (I with B~_22 = 0) is the only
    evidence there is, so it stays the default; the URDF sets carry no rotor inertia, so the
    armature defaults to zero as for the LWR.

    Args: those of :func:`lwr4`; ``base="flange"`` puts the base d_bs
    (``robot.params.base_to_shoulder``) below the shoulder.

    Returns:
        The robot model.
    """


def _iiwa_constructor(variant: IiwaVariant, **doc: object) -> Callable[..., RobotModel]:
    """The constructor of one LBR iiwa variant: :func:`lwr4`'s signature (stated once, there),
    that variant's parameters (:func:`ropewind.robot.iiwa.load_iiwa`)."""

    @functools.wraps(lwr4)
    def make(*args: object, **kwargs: object) -> RobotModel:
        return RobotModel(load_iiwa(variant), *args, **kwargs)  # type: ignore[arg-type]

    make.__name__ = make.__qualname__ = variant
    make.__doc__ = _IIWA_DOC.format(**doc)
    return make


iiwa7 = _iiwa_constructor(
    "iiwa7",
    title="iiwa 7 R800",
    dynamics="the URDF set of facebookresearch/differentiable-robot-model's iiwa7.urdf "
    "(the only public set; provenance undocumented)",
)
iiwa14 = _iiwa_constructor(
    "iiwa14",
    title="iiwa 14 R820",
    dynamics="Drake's iiwa14_no_collision.urdf set (maintained; the Stürz et al. 2017 "
    "identified set has two public transcriptions that disagree)",
)


#: The robot models by their scenario name (``[robot] model``), each a constructor with
#: :func:`lwr4`'s signature.
ROBOT_MODELS: dict[str, Callable[..., RobotModel]] = {
    "lwr4": lwr4,
    "iiwa7": iiwa7,
    "iiwa14": iiwa14,
}


def robot_model(name: str, **kwargs: object) -> RobotModel:
    """The robot model called ``name`` in scenarios (:data:`ROBOT_MODELS`).

    Args:
        name: ``"lwr4"``, ``"iiwa7"`` or ``"iiwa14"``.
        **kwargs: the constructor's arguments (:func:`lwr4`: ``tool_offset``, ``base``, ...).

    Returns:
        The robot model.

    Raises:
        InvalidInputError: unknown name.
    """
    try:
        make = ROBOT_MODELS[name]
    except (KeyError, TypeError):
        raise InvalidInputError(
            f"unknown robot model {name!r}; allowed: {', '.join(ROBOT_MODELS)}"
        ) from None
    return make(**kwargs)
