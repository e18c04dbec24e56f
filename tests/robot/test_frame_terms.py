"""The TCP terms from computeAllTerms' Data (robot/frame_terms.py) against Pinocchio's own
frame calls and against finite differences; the views follow Data from call to call."""

import numpy as np
import pinocchio as pin
import pytest

from ropewind.robot import iiwa7, iiwa14, lwr4
from ropewind.robot.frame_terms import FrameTermsViews, frame_terms_kernel
from ropewind.robot.model import Payload

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
TOL = 1e-12  # rounding of a few products of O(1) terms


def _terms(model, data, views, q, dq):
    J, a, T = np.zeros((6, model.nv)), np.zeros(6), np.zeros((4, 4))
    pin.computeAllTerms(model, data, q, dq)
    frame_terms_kernel(*views.args, J, a, T)
    return J, a, T


def _with_rotated_frame(robot):
    """The robot's model with one more frame on joint 7: rotated and offset, so that the
    placement's rotation and translation both matter."""
    model = robot.pin_model.copy()
    fr = model.frames[robot.tcp_frame_id]
    R = pin.rpy.rpyToMatrix(0.3, -0.7, 1.1)
    placement = fr.placement * pin.SE3(R, np.array([0.02, -0.05, 0.11]))
    fid = model.addFrame(pin.Frame("tilted", fr.parentJoint, fr.parentFrame, placement,
                                   pin.FrameType.OP_FRAME))  # fmt: skip
    return model, fid


ROBOTS = {
    "lwr4 tool": lambda: lwr4(tool_offset=0.12),
    "lwr4 payload": lambda: lwr4(payload=Payload(1.5, np.array([0.0, 0.01, 0.05]))),
    "iiwa7": lambda: iiwa7(tool_offset=0.05),
    "iiwa14": iiwa14,
}


@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize("frame", ["tcp", "tilted"])
def test_matches_pinocchio_frame_calls(name, frame, rng):
    robot = ROBOTS[name]()
    if frame == "tcp":
        model, fid = robot.pin_model, robot.tcp_frame_id
    else:
        model, fid = _with_rotated_frame(robot)
    data = model.createData()
    views = FrameTermsViews(model, data, fid)
    for _ in range(20):
        q, dq = rng.uniform(-2.5, 2.5, 7), rng.uniform(-2.0, 2.0, 7)
        J, a, T = _terms(model, data, views, q, dq)
        np.testing.assert_allclose(J, pin.getFrameJacobian(model, data, fid, _LWA), atol=TOL)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
        np.testing.assert_allclose(a, acc, atol=TOL * (1 + np.abs(acc).max()))
        np.testing.assert_allclose(T, data.oMf[fid].homogeneous, atol=TOL)


def test_against_finite_differences(rng):
    """Independent of Pinocchio's frame calls: J against the pose's central difference, J̇q̇
    against d/dt (J(q + t q̇) q̇) at t = 0 (q̈ = 0)."""
    robot = lwr4(tool_offset=0.12)
    model, fid = _with_rotated_frame(robot)
    data = model.createData()
    views = FrameTermsViews(model, data, fid)
    h = 1e-6
    for _ in range(5):
        q, dq = rng.uniform(-2.0, 2.0, 7), rng.uniform(-1.0, 1.0, 7)
        J, a, T = _terms(model, data, views, q, dq)
        for c in range(7):
            e = np.zeros(7)
            e[c] = h
            Tp = _terms(model, data, views, q + e, dq)[2]
            Tm = _terms(model, data, views, q - e, dq)[2]
            np.testing.assert_allclose(J[:3, c], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T  # [ω]× of the column
            np.testing.assert_allclose(J[3:, c], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)
        Jp = _terms(model, data, views, q + h * dq, dq)[0]
        Jm = _terms(model, data, views, q - h * dq, dq)[0]
        np.testing.assert_allclose(a, (Jp - Jm) @ dq / (2 * h), atol=1e-7)


def test_the_views_follow_data(rng):
    """The views are Pinocchio's buffers, not copies: after computeAllTerms at another state
    they hold the new values (what every later kernel call relies on)."""
    robot = lwr4(tool_offset=0.1)
    model, data = robot.pin_model, robot.pin_model.createData()
    views = FrameTermsViews(model, data, robot.tcp_frame_id)
    j = model.frames[robot.tcp_frame_id].parentJoint
    for _ in range(3):
        q, dq = rng.uniform(-2, 2, 7), rng.uniform(-2, 2, 7)
        pin.computeAllTerms(model, data, q, dq)
        np.testing.assert_array_equal(views.R_j, data.oMi[j].rotation)
        np.testing.assert_array_equal(views.p_j, data.oMi[j].translation)
        np.testing.assert_array_equal(views.v_j, data.v[j].vector)
        np.testing.assert_array_equal(views.a_j, data.a[j].vector)
        np.testing.assert_array_equal(views.Jw, data.J)
    assert not views.R_j.flags.owndata and not views.Jw.flags.owndata
