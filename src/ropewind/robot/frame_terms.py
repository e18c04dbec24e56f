"""The TCP's pose, Jacobian and drift acceleration from what ``pin.computeAllTerms`` leaves in
Pinocchio's ``Data``, in one compiled call.

After ``computeAllTerms(model, data, q, q̇)`` Pinocchio's ``Data`` holds every joint's
placement ``oMi``, spatial velocity ``v`` and acceleration ``a`` at q̈ = 0 (both in the joint's
own frame) and the joint Jacobians ``J`` (WORLD: each column the joint's twist at the world
origin, in base axes). The TCP terms the controller needs follow from them by rigid-body
transport; ``pin.getFrameJacobian`` and ``pin.getFrameClassicalAcceleration`` do exactly this,
but each call from Python costs 1–2 µs (a new array, a Motion object) and the controller calls
them 1000 times per second. :func:`frame_terms_kernel` reads NumPy views of those buffers
(taken once: Pinocchio never reallocates them) and writes the same terms, to rounding
(``tests/robot/test_frame_terms.py`` against the Pinocchio calls).

With r the TCP's offset from its parent joint j (joint axes) and ω, v_j the joint's angular and
linear velocity, a_j, ω̇ its spatial acceleration at q̈ = 0 (Featherstone, *Rigid Body Dynamics
Algorithms*, 2008, §2.9–2.11):

- pose: T_base_tcp = oMi[j] · jMf;
- Jacobian, LOCAL_WORLD_ALIGNED (the linear rows are the velocity of the TCP point):
  J_v = J_v^world + J_ω^world × p_tcp (twist moved from the origin to p_tcp), J_ω = J_ω^world;
  columns of joints that do not move the TCP are zero;
- drift J̇q̇ as the classical acceleration at q̈ = 0: a_tcp = a_j + ω̇ × r (spatial transport)
  plus ω × (v_j + ω × r) (the classical term ω × v of the point), rotated to base axes;
  angular part R_0j ω̇.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

from ropewind.layout import Dim, Layout, field_view

__all__ = ["FRAME_CONSTANTS", "FrameTermsViews", "frame_terms_kernel"]

_n = Dim("n")

#: The constants of one frame: its placement in its parent joint's frame (jMf, 4×4) and, per
#: velocity index, 1.0 if that joint moves the frame (Pinocchio's ``model.supports``), else 0.0.
FRAME_CONSTANTS = Layout("frame constants", dims=(_n,), placement=(4, 4), moves=(_n,))
_K = FRAME_CONSTANTS.spec


class FrameTermsViews:
    """The NumPy views of Pinocchio's ``Data`` that :func:`frame_terms_kernel` reads for the
    frame ``frame_id`` (``Jw``, ``R_j``, ``p_j``, ``v_j``, ``a_j``: the kernel's arguments of
    these names) and the frame's constants ``const``; :attr:`args` in the kernel's order.

    Args:
        model: the Pinocchio model.
        data: its ``Data`` (the views stay valid while ``data`` lives: its buffers are never
            reallocated; the caller keeps ``data``), or None: arrays of the same shapes and
            memory orders owned by this object, for a workspace whose compiled dynamics write
            them (``robot.dynamics_terms.dynamics_terms``).
        frame_id: the frame (the TCP).
    """

    def __init__(self, model: pin.Model, data: pin.Data | None, frame_id: int) -> None:
        frame = model.frames[frame_id]
        j = frame.parentJoint
        nv = model.nv
        self.const = FRAME_CONSTANTS.zeros(n=nv)
        k = FRAME_CONSTANTS.views(self.const, n=nv)
        k.placement[...] = frame.placement.homogeneous
        for i in model.supports[j]:
            if i > 0:  # the universe (0) has no velocity index
                jm = model.joints[i]
                k.moves[jm.idx_v : jm.idx_v + jm.nv] = 1.0
        if data is None:
            self.Jw, self.R_j = np.zeros((6, nv), order="F"), np.zeros((3, 3), order="F")
            self.p_j, self.v_j, self.a_j = np.zeros(3), np.zeros(6), np.zeros(6)
        else:
            oMi, v, a = data.oMi[j], data.v[j], data.a[j]
            # Views into Data, not copies (tests/robot/test_frame_terms.py checks they follow
            # it).
            self.Jw, self.R_j, self.p_j = data.J, oMi.rotation, oMi.translation
            self.v_j, self.a_j = v.vector, a.vector
        self.args = (self.Jw, self.R_j, self.p_j, self.v_j, self.a_j, self.const)


@njit(cache=True, nogil=True)
def frame_terms_kernel(Jw, R_j, p_j, v_j, a_j, const, J, dJdq, T):  # pragma: no cover
    """T = oMi[j]·jMf; J (6, nv) LOCAL_WORLD_ALIGNED; dJdq (6,) the classical acceleration at
    q̈ = 0, linear then angular, base axes (see the module's formulas).

    ``Jw``: ``data.J`` (WORLD joint Jacobians); ``R_j``, ``p_j``: the parent joint's placement;
    ``v_j``, ``a_j``: its spatial velocity and acceleration [linear; angular], joint axes;
    ``const``: :data:`FRAME_CONSTANTS`.
    """
    nv = Jw.shape[1]
    P = field_view(const, _K.placement, (nv,))
    moves = field_view(const, _K.moves, (nv,))
    r0, r1, r2 = P[0, 3], P[1, 3], P[2, 3]  # the TCP offset in the joint frame
    # pose
    for i in range(3):
        for c in range(3):
            T[i, c] = R_j[i, 0] * P[0, c] + R_j[i, 1] * P[1, c] + R_j[i, 2] * P[2, c]
        T[i, 3] = p_j[i] + R_j[i, 0] * r0 + R_j[i, 1] * r1 + R_j[i, 2] * r2
        T[3, i] = 0.0
    T[3, 3] = 1.0
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    # Jacobian: the twist of each column moved from the world origin to p_tcp
    for c in range(nv):
        s = moves[c]
        wx, wy, wz = Jw[3, c] * s, Jw[4, c] * s, Jw[5, c] * s
        J[0, c] = Jw[0, c] * s + wy * pz - wz * py
        J[1, c] = Jw[1, c] * s + wz * px - wx * pz
        J[2, c] = Jw[2, c] * s + wx * py - wy * px
        J[3, c] = wx
        J[4, c] = wy
        J[5, c] = wz
    # drift (joint axes): a_tcp = a_j + ω̇ × r + ω × (v_j + ω × r)
    w0, w1, w2 = v_j[3], v_j[4], v_j[5]
    e0, e1, e2 = a_j[3], a_j[4], a_j[5]
    vr0 = v_j[0] + w1 * r2 - w2 * r1  # velocity of the TCP point
    vr1 = v_j[1] + w2 * r0 - w0 * r2
    vr2 = v_j[2] + w0 * r1 - w1 * r0
    l0 = a_j[0] + e1 * r2 - e2 * r1 + w1 * vr2 - w2 * vr1
    l1 = a_j[1] + e2 * r0 - e0 * r2 + w2 * vr0 - w0 * vr2
    l2 = a_j[2] + e0 * r1 - e1 * r0 + w0 * vr1 - w1 * vr0
    for i in range(3):
        dJdq[i] = R_j[i, 0] * l0 + R_j[i, 1] * l1 + R_j[i, 2] * l2
        dJdq[3 + i] = R_j[i, 0] * e0 + R_j[i, 1] * e1 + R_j[i, 2] * e2
