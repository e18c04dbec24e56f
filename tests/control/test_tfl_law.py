"""The compiled law (control/_tfl_kernel.tfl_law_kernel) equals its plain NumPy statement
(control/tfl_law.tfl_law) to 1e-12: on random inputs, and inside the controller's step along
random states near the path (both frames, with and without the rope-plane law, 5 and 6 rows)."""

import numpy as np
import pytest

from ropewind.control._pf_step import PF_BUFFER
from ropewind.control._tfl_kernel import PATH_FRAME, TFL_GAINS, TFL_OUT, tfl_law_kernel
from ropewind.control.path_following import PathFollowingController, PathFollowingGains
from ropewind.control.tfl_law import tfl_law
from ropewind.path import QuarticSpline
from ropewind.robot import lwr4
from ropewind.winding.spool import SpoolOrientation

TOL_LAW = 1e-12  # kernel against the plain statement, relative to each signal's size
N = 7
SIGNALS = ("task_jacobian", "v", "drift", "xi", "tau", "eta", "distance", "theta_dot",
           "sigma_speed")  # fmt: skip


def _assert_equal_to_the_statement(got, want, where):
    """Every signal of the kernel's output views ``got`` equals the plain law's ``want``."""
    for name in SIGNALS:
        w = np.atleast_1d(np.asarray(getattr(want, name), float))
        g = np.asarray(getattr(got, name), float).reshape(w.shape)
        scale = max(float(np.max(np.abs(w))), 1e-300)
        err = float(np.max(np.abs(g - w)))
        assert err <= TOL_LAW * scale, (
            f"{where}: {name} differs by {err:.2e} (|{name}| {scale:.2e})"
        )


def _random_inputs(rng, m):
    """A random but well-posed set of the law's inputs: M SPD, J of full rank, an orthonormal
    right-handed frame, σ′ and d orthogonal (3.21), α < 1, a reference table of 6 points."""
    A = rng.normal(size=(N, N))
    M = A @ A.T + N * np.eye(N)
    J = rng.normal(size=(6, N))
    T = np.eye(4)
    T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    T[:3, 2] = np.cross(T[:3, 0], T[:3, 1])  # R_base_tcp, det +1
    frame = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    frame[:, 2] = np.cross(frame[:, 0], frame[:, 1])  # (e∥, e⊥, e⋔), det +1
    sigma = rng.normal(size=(4, 3))
    sigma[1] = frame[:, 0] * (0.5 + rng.random())  # σ′ along e∥
    T[:3, 3] = sigma[0] + 0.01 * (frame[:, 1] * rng.normal() + frame[:, 2] * rng.normal())
    table = np.zeros((2, 6, N))
    table[0] = rng.normal(size=(6, N))
    table[1, :-1] = np.diff(table[0], axis=0) * 5  # slopes of the 5 intervals (Δϑ = 0.2)
    gains = np.concatenate([1.0 + 100.0 * rng.random(6), [5.0, 4.5], 0.3 * rng.random(N)])
    return {
        "M": M, "nle": rng.normal(size=N), "J": J, "dJdq": rng.normal(size=6), "T": T,
        "q": rng.normal(size=N), "dq": rng.normal(size=N), "tau_ext": rng.normal(size=N),
        "sigma": sigma, "frame": frame, "frame_dtheta": rng.normal(size=(3, 3)),
        "e_r": 0.1 * rng.normal(size=3), "omega_d": rng.normal(size=3), "q_ref_table": table,
        "gains": gains, "theta_star": float(rng.random()), "theta_star_prev": float(rng.random()),
        "alpha": float(rng.uniform(-0.5, 0.9)), "eta1_prev": float(rng.random()),
        "sigma_speed_prev": float(0.5 + rng.random()), "eta1_d": float(rng.random()),
        "eta2_d": float(rng.normal()), "eta1_dd": float(rng.normal()), "m": m,
    }  # fmt: skip


def _kernel(a):
    """The compiled law on the inputs ``a``, its output views (TFL_OUT)."""
    m = a["m"]
    path_frame = np.concatenate([a["frame"].ravel(), a["frame_dtheta"].ravel(), a["e_r"],
                                 a["omega_d"]])  # fmt: skip
    gains = TFL_GAINS.zeros(n=N)
    gains[:] = a["gains"]
    out = TFL_OUT.zeros(m=m, n=N)
    tfl_law_kernel(a["M"], a["nle"], a["J"], a["dJdq"], a["T"], a["q"], a["dq"], a["tau_ext"],
                   a["sigma"], path_frame, a["q_ref_table"], gains, a["theta_star"],
                   a["theta_star_prev"], a["alpha"], a["eta1_prev"], a["sigma_speed_prev"],
                   a["eta1_d"], a["eta2_d"], a["eta1_dd"], m, out)  # fmt: skip
    return TFL_OUT.views(out, m=m, n=N)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("m", [5, 6])
def test_kernel_equals_the_plain_law_on_random_inputs(seed, m):
    rng = np.random.default_rng(seed)
    for k in range(20):
        a = _random_inputs(rng, m)
        if k == 0:
            a["theta_star"] = 1.0  # the reference table's last interval (index clamped)
        if k == 1:
            a["alpha"] = 1.5  # outside the feasible neighbourhood (3.24): β guarded
        _assert_equal_to_the_statement(_kernel(a), tfl_law(**a), f"seed {seed}, draw {k}")


def test_the_statement_is_the_law_it_states():
    """The plain law is not just equal to the kernel: it linearises, Ĵ q̈_c = v − Ĵ̇q̇ (3.50)
    for the q̈ its τ produces through M, and u_N stays in the null space of Ĵ."""
    rng = np.random.default_rng(7)
    for m in (5, 6):
        a = _random_inputs(rng, m)
        a["gains"][8:] = 0.0  # no added inertia: τ = M q̈_c + n − τ̂_ext
        r = tfl_law(**a)
        ddq = np.linalg.solve(a["M"], r.tau - a["nle"] + a["tau_ext"])  # (3.47)
        np.testing.assert_allclose(r.task_jacobian @ ddq, r.v - r.drift, atol=1e-9)
        assert r.task_jacobian.shape == (m, N)
        np.testing.assert_allclose(
            r.xi[[0, 2]], a["frame"][:, 1:].T @ (a["T"][:3, 3] - a["sigma"][0])
        )


def _controller(frame, rope_plane, spool_rotation):
    robot = lwr4()
    th = np.linspace(0.0, 1.5 * np.pi, 12)
    curve = QuarticSpline(np.c_[0.5 + 0.1 * np.cos(th), 0.1 * np.sin(th), -0.15 + 0.03 * th])
    rp = None
    if rope_plane:
        from ropewind.winding.rope import SimpleRod
        from ropewind.winding.rope_plane import RopePlane

        rod = SimpleRod("R", base=(0.5, 0.0, -0.31), axis=(0, 0, 1), length_m=0.3,
                        radius_m=0.015)  # fmt: skip
        rp = RopePlane([0.476, -0.148, -0.1], [rod], inclination_deg=10.0, dt=1e-3)
    spool = SpoolOrientation(curve, frame=frame, inclination_deg=10.0, rope_plane=rp)
    q0 = np.radians([0.0, 40.0, 0.0, -70.0, 0.0, 60.0, 0.0])
    ctrl = PathFollowingController(robot, curve, spool, PathFollowingGains(), q_ref=q0,
                                   spool_rotation=spool_rotation)  # fmt: skip
    return ctrl, curve, q0


@pytest.mark.parametrize("frame", ["fs", "pt"])
@pytest.mark.parametrize("rope_plane", [False, True])
@pytest.mark.parametrize(("spool_rotation", "seed"), [("free", 11), ("damped", 12)])
def test_the_controllers_step_is_the_plain_law(frame, rope_plane, spool_rotation, seed):
    """Inside the step, with its own inputs (the workspace's terms, the path frame, e_r and ω_d
    of the step in the buffer), the compiled law gives what the plain statement gives."""
    rng = np.random.default_rng(seed)
    ctrl, curve, q0 = _controller(frame, rope_plane, spool_rotation)
    ctrl.reset(q0, np.zeros(7))
    buf = PF_BUFFER.views(ctrl.buffer, m=ctrl.m, n=N)
    law = TFL_OUT.views(buf.out, m=ctrl.m, n=N)
    frame_terms = PATH_FRAME.views(buf.path_frame)
    table = np.zeros((2, 2, N))
    table[0] = q0  # the controller's fixed q_ref: two points, zero slope
    for k in range(30):
        q = q0 + 0.02 * rng.normal(size=7)
        dq = 0.3 * rng.normal(size=7)
        tau_ext = 0.5 * rng.normal(size=7)
        prev = {"theta_star_prev": ctrl.theta_star, "eta1_prev": float(law.eta[0]),
                "sigma_speed_prev": float(law.sigma_speed[0])}  # fmt: skip
        ctrl.step(q, dq, tau_ext, 0.1, 0.02, 0.001)
        ws = ctrl.ws
        # the step completes τ by RNEA, without M: the workspace's M and n at the same state
        ws.update(q, dq)
        want = tfl_law(
            ws.M, ws.nle, ws.J, ws.dJdq, ws.T, q, dq, tau_ext, curve.derivatives(ctrl.theta_star),
            frame_terms.frame, frame_terms.frame_dtheta, frame_terms.e_r, frame_terms.omega_d,
            table, buf.gains, ctrl.theta_star, alpha=ctrl.alpha, eta1_d=0.1, eta2_d=0.02,
            eta1_dd=0.001, m=ctrl.m, **prev,
        )  # fmt: skip
        _assert_equal_to_the_statement(law, want, f"{frame}, rope plane {rope_plane}, step {k}")
        assert np.shares_memory(law.tau, ctrl.tau)
    if rope_plane:
        assert np.linalg.norm(ctrl.omega_d) > 0.0  # the rope-plane law's ω_d entered the law


ALLOC_SNIPPET = r"""
import sys
import numpy as np
from numba.core.runtime import rtsys
sys.path.insert(0, sys.argv[1])
import test_tfl_law as t

rng = np.random.default_rng(3)
for m in (5, 6):
    a = t._random_inputs(rng, m)
    t._kernel(a)  # compiled, and the buffers exist: count the calls only
    path_frame = np.concatenate([a["frame"].ravel(), a["frame_dtheta"].ravel(), a["e_r"],
                                 a["omega_d"]])
    gains = a["gains"].copy()
    out = t.TFL_OUT.zeros(m=m, n=t.N)
    args = (a["M"], a["nle"], a["J"], a["dJdq"], a["T"], a["q"], a["dq"], a["tau_ext"],
            a["sigma"], path_frame, a["q_ref_table"], gains, a["theta_star"],
            a["theta_star_prev"], a["alpha"], a["eta1_prev"], a["sigma_speed_prev"],
            a["eta1_d"], a["eta2_d"], a["eta1_dd"], m, out)
    n_arrays = sum(isinstance(x, np.ndarray) for x in args)
    t.tfl_law_kernel(*args)
    before = rtsys.get_allocation_stats().alloc
    for _ in range(200):
        t.tfl_law_kernel(*args)
    print(m, (rtsys.get_allocation_stats().alloc - before) / 200, n_arrays)
"""


def test_the_compiled_law_allocates_nothing():
    """Hot path: tfl_law_kernel allocates no memory of its own (its scratch is in ``out``).
    NRT counts one allocation per array argument at the call boundary (numba wraps each NumPy
    array it receives), so a call must count exactly that many and not one more."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, NUMBA_NRT_STATS="1")
    here = str(Path(__file__).parent)
    res = subprocess.run([sys.executable, "-c", ALLOC_SNIPPET, here], env=env,
                         capture_output=True, text=True, timeout=600, check=True)  # fmt: skip
    lines = [ln.split() for ln in res.stdout.strip().splitlines()]
    assert len(lines) == 2, res.stdout + res.stderr
    for m, per_call, n_arrays in lines:
        assert float(n_arrays) == 13
        assert float(per_call) == float(n_arrays), f"m = {m}: {per_call} > {n_arrays} per call"
