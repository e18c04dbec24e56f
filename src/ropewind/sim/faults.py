"""Fault injection for the simulated robot (``[faults]`` of a scenario).

What a real cell adds to the ideal simulation, each switchable on its own: joint friction
(Coulomb + viscous; the thesis blames it for the differences between its experiment and its
simulation, §4.8), measurement noise on q and q̇, bias and noise on the external-torque
estimate, model mismatch (the plant's link masses and inertias scaled, an unknown payload),
a control delay of whole cycles, a rope break, and a weaker spool motor. The controller never
sees the faults; only the plant and the measurements do.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ropewind.robot import Payload
from ropewind.robot.model import RobotModel

__all__ = ["plant_robot", "FaultInjector", "COULOMB_SMOOTHING_RAD_S"]

COULOMB_SMOOTHING_RAD_S = 0.01  # Coulomb friction F_c·tanh(q̇/ε): ε [rad/s], avoids a stiff switch


def plant_robot(robot: RobotModel, faults) -> RobotModel:
    """The plant's robot: the controller's model with the faults' mass mismatch and payload.

    Link masses and inertia tensors are multiplied by ``faults.mass_scale`` (centres of mass
    unchanged); ``faults.payload_kg`` adds a point mass at the TCP. Returns ``robot`` itself
    when there is no mismatch.
    """
    if faults.mass_scale == 1.0 and faults.payload_kg == 0.0:
        return robot
    s = faults.mass_scale
    params = robot.params
    links = tuple(
        dataclasses.replace(lk, mass=lk.mass * s, inertia=np.asarray(lk.inertia) * s)
        for lk in params.links
    )
    payload = robot.payload
    if faults.payload_kg > 0.0:
        extra = Payload(mass_kg=faults.payload_kg, com_m=np.zeros(3), inertia_kgm2=np.zeros((3, 3)))
        if payload is not None:
            raise NotImplementedError("a payload fault on a robot with a payload is not supported")
        payload = extra
    return RobotModel(
        dataclasses.replace(params, links=links), robot.tool_offset, robot.base, payload,
        robot.reduced_inertia, robot.armature,
    )  # fmt: skip


class FaultInjector:
    """Applies the measurement, estimation, friction and delay faults each control step.

    Args:
        faults: the scenario's ``FaultsConfig``.
        dof: number of joints.
    """

    def __init__(self, faults, dof: int = 7) -> None:
        self.f = faults
        self.rng = np.random.default_rng(faults.seed)
        self.q_meas = np.zeros(dof)
        self.dq_meas = np.zeros(dof)
        self.friction = np.zeros(dof)
        self._fc = np.asarray(faults.friction_coulomb_Nm, dtype=float)
        self._fv = np.asarray(faults.friction_viscous_Nms_rad, dtype=float)
        self._has_friction = bool(np.any(self._fc) or np.any(self._fv))
        self._bias = np.asarray(faults.tau_ext_bias_Nm, dtype=float)
        self._has_bias = bool(np.any(self._bias))
        self.noisy = faults.noise_q_rad > 0.0 or faults.noise_dq_rad_s > 0.0
        self._delay = np.zeros((faults.delay_steps + 1, dof))
        self._k = 0
        # Nothing to do in a period (the cell then skips the calls below): no friction, delay,
        # noise, estimate bias or rope break (mass mismatch and the motor limit are set up).
        self.ideal = not (
            self._has_friction or self._has_bias or self.noisy or faults.delay_steps
            or faults.tau_ext_noise_Nm > 0.0 or faults.rope_break_s is not None
        )  # fmt: skip

    def measure(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured state: the true one plus white noise (buffers owned by the injector;
        without noise, the true state itself)."""
        if not self.noisy:
            return q, dq
        self.q_meas[:] = q
        self.dq_meas[:] = dq
        if self.f.noise_q_rad > 0.0:
            self.q_meas += self.rng.normal(0.0, self.f.noise_q_rad, q.shape[0])
        if self.f.noise_dq_rad_s > 0.0:
            self.dq_meas += self.rng.normal(0.0, self.f.noise_dq_rad_s, dq.shape[0])
        return self.q_meas, self.dq_meas

    def corrupt_estimate(self, tau_ext_hat: np.ndarray) -> None:
        """Add bias and noise to the external-torque estimate in place."""
        if self._has_bias:
            tau_ext_hat += self._bias
        if self.f.tau_ext_noise_Nm > 0.0:
            tau_ext_hat += self.rng.normal(0.0, self.f.tau_ext_noise_Nm, tau_ext_hat.shape[0])

    def joint_friction(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque on the plant's joints [N m]: −F_c tanh(q̇/ε) − F_v q̇."""
        if self._has_friction:
            np.tanh(dq / COULOMB_SMOOTHING_RAD_S, out=self.friction)
            self.friction *= -self._fc
            self.friction -= self._fv * dq
        return self.friction

    def delayed(self, tau: np.ndarray) -> np.ndarray:
        """The torque that reaches the plant: the command of ``delay_steps`` cycles ago
        (zero before the first command)."""
        n = self._delay.shape[0]
        if n == 1:
            return tau
        self._delay[self._k % n] = tau
        self._k += 1
        return self._delay[self._k % n]

    def rope_intact(self, t: float) -> bool:
        """False once the rope has broken."""
        return self.f.rope_break_s is None or t < self.f.rope_break_s
