"""Path-following controller: exact linearisation, the drift term against finite differences,
closed-loop convergence to the path."""

import numpy as np
import pytest

from helpers import spline_path_controller, state_near_path
from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.robot import lwr4
from ropewind.winding.spool import SpoolOrientation

TOL_LINEARISATION = 1e-8  # ŷ̈ = v through the forward dynamics, relative to |v|
TOL_DRIFT_FD = 1e-5  # relative agreement of Ĵ̇q̇ with a central difference (h = 1e-5 s)


@pytest.mark.parametrize("frame", ["pt", "fs"])
@pytest.mark.parametrize("spool_rotation", ["free", "damped"])
def test_linearisation_is_exact_with_nullspace(frame, spool_rotation, rng):
    robot, curve, ctrl, q_ref = spline_path_controller(frame, spool_rotation)
    assert ctrl.task_jacobian.shape == ((5, 7) if spool_rotation == "free" else (6, 7))
    q, dq = state_near_path(robot, curve, q_ref, rng)
    ctrl.reset(q, dq)
    tau_ext = 0.3 * rng.normal(size=7)
    tau = ctrl.step(q, dq, tau_ext, 0.2, 0.05, 0.01).copy()
    v = ctrl.v.copy()
    assert np.linalg.norm(q - q_ref) > 0.05  # the null-space term is active
    ddq = robot.forward_dynamics(q, dq, tau, tau_ext)
    yhat_dd = ctrl.task_jacobian @ ddq + ctrl.drift
    np.testing.assert_allclose(yhat_dd, v, atol=TOL_LINEARISATION * (1 + np.abs(v).max()))


@pytest.mark.parametrize("spool_rotation", ["free", "damped"])
def test_drift_term_matches_finite_difference(spool_rotation, rng):
    """Ĵ̇q̇ against d/dt (Ĵ q̇) − Ĵ q̈ along a smooth joint trajectory q(t)."""
    robot, curve, ctrl, q_ref = spline_path_controller("pt", spool_rotation)
    q0, _ = state_near_path(robot, curve, q_ref, rng)
    a = 0.05 * rng.normal(size=7)
    w = 2.0 + rng.random(7)

    def traj(t):
        return q0 + a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)

    def yhat_dot(t):
        q, dq, _ = traj(t)
        ctrl.step(q, dq, np.zeros(7), 0.0, 0.0, 0.0)
        return ctrl.task_jacobian @ dq

    q, dq, ddq = traj(0.0)
    ctrl.reset(q, dq)
    h = 1e-5
    for t in (0.0, 0.13, 0.37):
        fd = (yhat_dot(t + h) - yhat_dot(t - h)) / (2 * h)
        q, dq, ddq = traj(t)
        ctrl.step(q, dq, np.zeros(7), 0.0, 0.0, 0.0)
        analytic = ctrl.task_jacobian @ ddq + ctrl.drift
        np.testing.assert_allclose(analytic, fd, rtol=TOL_DRIFT_FD, atol=TOL_DRIFT_FD)


def test_free_spool_rotation_leaves_joint7_in_the_null_space(rng):
    """Joint 7 turns about the spool axis, on which the TCP lies: its column of Ĵ is zero."""
    robot, curve, ctrl, q_ref = spline_path_controller("pt", "free")
    q, dq = state_near_path(robot, curve, q_ref, rng)
    ctrl.reset(q, dq)
    ctrl.step(q, dq, np.zeros(7), 0.0, 0.0, 0.0)
    np.testing.assert_allclose(ctrl.task_jacobian[:, 6], 0.0, atol=1e-12)


def test_invalid_arguments():
    robot, curve, ctrl, q_ref = spline_path_controller()
    with pytest.raises(ValueError, match="spool_rotation"):
        PathFollowingController(
            robot, curve, ctrl.spool, PathFollowingGains(), q_ref, spool_rotation="stiff"
        )
    with pytest.raises(ValueError, match="q_ref"):
        PathFollowingController(robot, curve, ctrl.spool, PathFollowingGains(), np.zeros(6))
    with pytest.raises(ValueError):
        PathFollowingGains(pole_tangential=1.0)


def test_orientation_feedforward_removes_the_lag(rng):
    """Against a spool axis that turns at a constant rate, the thesis' regulator (3.59) lags
    by about 2(a₁/a₀)|ω_d|; with the ω_d feed-forward the lag vanishes. Checked on the task
    space double integrator ω̇ = v_r that the linearisation (3.50) produces."""
    from ropewind.control.poles import pd_gains
    from ropewind.winding.spool import spool_axis_error

    a0, a1 = pd_gains(-4.0)
    w = 0.5  # rad/s about x
    dt = 1e-3

    def run(feedforward: bool) -> float:
        B = np.array([0.0, 0.0, -1.0])
        om = np.zeros(3)
        for k in range(8000):
            ang = w * k * dt
            Bd = np.array([0.0, np.sin(ang), -np.cos(ang)])
            om_d = np.array([w, 0.0, 0.0]) if feedforward else np.zeros(3)
            e = spool_axis_error(B, Bd)
            om = om + dt * (-a0 * e - a1 * (om - om_d))
            th = np.linalg.norm(om) * dt
            if th > 0:
                ax = om / np.linalg.norm(om)
                B = B * np.cos(th) + np.cross(ax, B) * np.sin(th) + ax * (ax @ B) * (1 - np.cos(th))
        return float(np.degrees(np.arccos(np.clip(B @ Bd, -1.0, 1.0))))

    lag_thesis = run(False)
    lag_ff = run(True)
    assert lag_thesis > 20.0  # ≈ 2 a1/a0 w = 2·(8/16)·0.5 rad = 29°
    assert lag_ff < 0.5


def test_feedforward_angular_velocity_is_finite_difference_of_B_d(rng):
    robot, curve, ctrl, q_ref = spline_path_controller("pt", "free")
    q, dq = state_near_path(robot, curve, q_ref, rng)
    ctrl.reset(q, dq)
    ctrl.step(q, dq, np.zeros(7), 0.0, 0.0, 0.0)
    B0 = ctrl.spool_axis_desired.copy()
    q2 = q + 1e-3 * dq
    ctrl.step(q2, dq, np.zeros(7), 0.0, 0.0, 0.0)
    B1 = ctrl.spool_axis_desired.copy()
    np.testing.assert_allclose(ctrl.omega_d, np.cross(B1, (B1 - B0) / 1e-3), atol=1e-12)


TOL_FUSED = 1e-12  # fused step against the separate pieces, relative to each signal's size


def _rope_plane():
    """A rope model for the set-up's path: an upright rod inside its loop, the anchor behind
    the rod as seen from σ(0.3), so that the rope touches the rod at once."""
    from ropewind.winding.rope import SimpleRod
    from ropewind.winding.rope_plane import RopePlane

    rod = SimpleRod("R", base=(0.5, 0.0, -0.31), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
    return RopePlane([0.476, -0.148, -0.1], [rod], inclination_deg=10.0, dt=1e-3)


def _reference_controller(curve, frame, spool_rotation, q_ref, dt=1e-3, rope_plane=None):
    """The step rebuilt from the public pieces, with objects of its own: Projector.project,
    ParallelTransportFrame.frame_and_derivative, SpoolOrientation.step, spool_axis_error,
    np.cross for ω_d, and the law tfl_law. With ``rope_plane``: SpoolOrientation.step_at with
    the spool on the path (σ(ϑ*), velocity σ′ϑ̇* of the last step) and the TCP's axis, and
    ω_d = B_d × Ḃ_d from the rope plane."""
    from ropewind.control._tfl_kernel import TFL_OUT, tfl_law_kernel
    from ropewind.control.poles import pd_gains
    from ropewind.frames import ParallelTransportFrame
    from ropewind.path import Projector
    from ropewind.winding.spool import spool_axis_error

    robot = lwr4()
    ws = robot.workspace()
    projector = Projector(curve)
    pt = ParallelTransportFrame(curve)
    spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0, rope_plane=rope_plane)
    g = PathFollowingGains()
    params = np.array([*pd_gains(g.pole_tangential), *pd_gains(g.pole_transversal),
                       *pd_gains(g.pole_rotational), g.nullspace_k0, g.nullspace_k1,
                       *np.zeros(7)])  # fmt: skip
    ref = np.zeros((2, 2, 7))
    ref[0] = q_ref  # fixed q_ref: two rows, zero slope
    m = 5 if spool_rotation == "free" else 6
    st = {}

    def reset(q, dq):
        ws.update(q, dq)
        th = projector.project(ws.p, None).theta_star
        st.update(th=th, B_d=spool.reset(th), eta1=curve.arc_length(th),
                  n1=np.linalg.norm(curve.derivatives(th)[1]), thdot=0.0)  # fmt: skip

    def step(q, dq, tau_ext, eta1_d, eta2_d, eta1_dd):
        ws.update(q, dq)
        res = projector.project(ws.p, st["th"])
        th = res.theta_star
        F, dF = pt.frame_and_derivative(th)
        B = ws.R[:, 2].copy()
        if rope_plane is None:
            B_d = spool.step(th)
            omega_d = np.cross(B_d, (B_d - st["B_d"]) / dt)
        else:
            D = curve.derivatives(th)
            pdot = D[1] * st["thdot"]  # the spool on the path, at the last step's ϑ̇*
            B_d = spool.step_at(th, D, D[0].copy(), pdot, B).copy()
            omega_d = np.cross(B_d, rope_plane.spool_axis_desired_rate)
        e_r = spool_axis_error(B, B_d)
        buf = TFL_OUT.zeros(m=m, n=7)
        out = TFL_OUT.views(buf, m=m, n=7)
        tfl_law_kernel(ws.M, ws.nle, ws.J, ws.dJdq, ws.T, q, dq, tau_ext, curve.derivatives(th),
                       np.concatenate([F.ravel(), dF.ravel(), e_r, omega_d]), ref, params, th,
                       st["th"], res.alpha, st["eta1"], st["n1"], eta1_d, eta2_d, eta1_dd, m,
                       buf)  # fmt: skip
        st.update(th=th, B_d=B_d, eta1=out.eta[0], n1=out.sigma_speed[0],
                  thdot=out.theta_dot[0])  # fmt: skip
        return {
            "theta_star": th, "alpha": res.alpha, "feasible": res.feasible,
            "distance": out.distance[0], "eta": out.eta, "xi": out.xi, "spool_axis": B,
            "spool_axis_desired": B_d, "e_r": e_r, "omega_d": omega_d, "v": out.v,
            "drift": out.drift, "task_jacobian": out.task_jacobian, "tau": out.tau,
        }  # fmt: skip

    return reset, step


@pytest.mark.parametrize("frame", ["pt", "fs"])
@pytest.mark.parametrize("spool_rotation", ["free", "damped"])
@pytest.mark.parametrize("curve_kind", ["spline", "helix"])
def test_fused_step_matches_the_separate_pieces(frame, spool_rotation, curve_kind, rng):
    """The one compiled call of step() (control/_pf_step.py) gives the numbers of the pieces
    it fuses, called one by one, along a moving trajectory near the path. The helix is not a
    QuarticSpline: its projection is driven from Python before the fused call."""
    from ropewind.path import Helix

    robot, curve, ctrl, q_ref = spline_path_controller(frame, spool_rotation)
    q0, _ = state_near_path(robot, curve, q_ref, rng)
    if curve_kind == "helix":
        # a helix through the set-up's TCP region (TCP of q0 about 4 mm off the path)
        p = robot.fk(q0)[:3, 3]
        rho = np.hypot(p[0], p[1])
        curve = Helix(0.3 * rho, 0.05, 0.5, center=(0.7 * p[0], 0.7 * p[1], p[2] - 0.02))
        spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0)
        ctrl = PathFollowingController(robot, curve, spool, PathFollowingGains(), q_ref=q_ref,
                                       spool_rotation=spool_rotation)  # fmt: skip
    ref_reset, ref_step = _reference_controller(curve, frame, spool_rotation, q_ref)
    _assert_matches_pieces(ctrl, ref_reset, ref_step, q0, rng, 200)
    assert ctrl.feasible is True


def _assert_matches_pieces(ctrl, ref_reset, ref_step, q0, rng, steps):
    """Step the controller and the reference built from the pieces along the same moving
    trajectory near the path; every signal agrees to TOL_FUSED of its size."""
    a = 0.05 * rng.normal(size=7)
    w = 2.0 + rng.random(7)
    ctrl.reset(q0, np.zeros(7))
    ref_reset(q0, np.zeros(7))
    for k in range(1, steps):
        t = 1e-3 * k
        q, dq = q0 + a * np.sin(w * t), a * w * np.cos(w * t)
        tau_ext = 0.3 * rng.normal(size=7)
        tau = ctrl.step(q, dq, tau_ext, 0.1 + 0.01 * t, 0.01, 0.001)
        want = ref_step(q, dq, tau_ext, 0.1 + 0.01 * t, 0.01, 0.001)
        assert tau is ctrl.tau
        for name, value in want.items():
            got = getattr(ctrl, name)
            scale = max(float(np.max(np.abs(value))), 1e-300)
            assert np.max(np.abs(np.asarray(got, float) - value)) <= TOL_FUSED * scale, (
                f"{name} at step {k}: {got} != {value}"
            )


@pytest.mark.parametrize("frame", ["pt", "fs"])
def test_fused_step_with_the_rope_plane_matches_the_pieces(frame, rng):
    """The rope-plane law in the fused step (rope model, prior, projection, Ḃ_d for ω_d) gives
    the numbers of SpoolOrientation.step_at with the spool on the path, one by one."""
    robot, curve, _, q_ref = spline_path_controller(frame)
    rp_ctrl = _rope_plane()
    spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0, rope_plane=rp_ctrl)
    ctrl = PathFollowingController(robot, curve, spool, PathFollowingGains(), q_ref=q_ref)
    rp_ref = _rope_plane()
    ref_reset, ref_step = _reference_controller(curve, frame, "free", q_ref, rope_plane=rp_ref)
    q0, _ = state_near_path(robot, curve, q_ref, rng)
    _assert_matches_pieces(ctrl, ref_reset, ref_step, q0, rng, 300)
    assert rp_ctrl.tracker.n_wraps == 1  # the rope model really wraps the rod
    assert np.linalg.norm(ctrl.omega_d) > 0.0
    np.testing.assert_allclose(ctrl.spool_axis_desired @ rp_ctrl.leaving_direction, 0.0,
                               atol=1e-12)  # fmt: skip


def test_step_raises_where_the_path_point_is_on_the_base_axis():
    """σ(ϑ*) on the base z axis: the spool axis (Eq. 4.13) is undefined; the fused kernel
    returns a status and step() raises the spool's error, as SpoolOrientation.step_at does."""
    from ropewind.exceptions import InvalidInputError
    from ropewind.path import Line

    robot = lwr4()
    z = robot.fk(np.zeros(7))[2, 3]  # q = 0: the TCP is on the base z axis
    curve = Line(np.array([-0.2, 0.0, z]), np.array([0.2, 0.0, z]))
    spool = SpoolOrientation(curve, frame="pt", inclination_deg=10.0)
    ctrl = PathFollowingController(robot, curve, spool, PathFollowingGains(), q_ref=np.zeros(7))
    q_off = np.radians([0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    ctrl.reset(q_off, np.zeros(7))
    ctrl.step(q_off, np.zeros(7), np.zeros(7), 0.0, 0.0, 0.0)
    with pytest.raises(InvalidInputError, match="base z axis"):
        ctrl.step(np.zeros(7), np.zeros(7), np.zeros(7), 0.0, 0.0, 0.0)


ALLOC_SNIPPET = r"""
import numpy as np
from numba.core.runtime import rtsys
from ropewind.control._pf_step import pf_step
from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.path import QuarticSpline
from ropewind.robot import lwr4
from ropewind.winding.rope import SimpleRod
from ropewind.winding.rope_plane import RopePlane
from ropewind.winding.spool import SpoolOrientation

robot = lwr4()
th = np.linspace(0.0, 1.5 * np.pi, 12)
curve = QuarticSpline(np.c_[0.5 + 0.1 * np.cos(th), 0.1 * np.sin(th), -0.15 + 0.03 * th])
rod = SimpleRod("R", base=(0.5, 0.0, -0.31), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
for frame in ("fs", "pt"):
    for rope in (True, False):
        rp = RopePlane([0.476, -0.148, -0.1], [rod], inclination_deg=10.0, dt=1e-3)
        rp = rp if rope else None
        spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0, rope_plane=rp)
        q0 = np.radians([0.0, 40.0, 0.0, -70.0, 0.0, 60.0, 0.0])
        ctrl = PathFollowingController(robot, curve, spool, PathFollowingGains(), q_ref=q0)
        ctrl.reset(q0, np.zeros(7))
        z = np.zeros(7)
        dq = 0.1 * np.ones(7)
        args = (*ctrl._kernel_args, q0, dq, z, ctrl.theta_star, 0.0, 0.0, 0.0)
        n_arrays = sum(isinstance(a, np.ndarray) for a in args)
        pf_step(*args)
        a = rtsys.get_allocation_stats().alloc
        for _ in range(200):
            pf_step(*args)
        per_call = (rtsys.get_allocation_stats().alloc - a) / 200
        print(frame, rope, per_call, n_arrays)
"""


def test_the_compiled_step_allocates_nothing():
    """Hot path: the fused step allocates no memory of its own, with either spool law. NRT
    counts one allocation per array argument at the call boundary (numba wraps each NumPy
    array it receives), so a call must count exactly that many and not one more."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_NRT_STATS="1")
    res = subprocess.run([sys.executable, "-c", ALLOC_SNIPPET], env=env, capture_output=True,
                         text=True, timeout=600, check=True)  # fmt: skip
    lines = [ln.split() for ln in res.stdout.strip().splitlines()]
    assert len(lines) == 4, res.stdout + res.stderr
    for frame, rope, per_call, n_arrays in lines:
        assert float(per_call) == float(n_arrays), f"{frame} rope={rope}: {per_call} > {n_arrays}"
