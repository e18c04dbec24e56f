"""The path follower's step, the robot's dynamics included, in one compiled call.

After ``RobotWorkspace.update`` the step used to be six Python-level calls of compiled kernels
(projection, parallel transport frame, spool axis, axis error, the law) with ~25 array
arguments, plus the ω_d feed-forward and the copies in Python. Each call is cheap alone, but in
the 1 kHz simulation loop the dispatch (~130 ns per array argument) and the glue cost more
than the arithmetic. :func:`pf_step` makes the same calls of the same kernels in the same order
(numba-to-numba calls cost nothing and share the arrays without copies), so the numbers are
those of the separate calls, bit for bit; each formula still exists once, in its own module.
Its ~21 arrays come as one argument, the addresses of :data:`PF_ARRAYS`
(:mod:`ropewind.array_table`), which alone saved ~2.5 µs per step.

The controller keeps its state and outputs in one float64 buffer, declared by
:data:`PF_BUFFER`; its public attributes are views into it.
"""

from __future__ import annotations

from numba import njit

from ropewind.array_table import (
    ArrayTable,
    table_c1,
    table_c1r,
    table_c2,
    table_c2r,
    table_c3,
    table_f2,
    table_f2r,
)
from ropewind.control._tfl_kernel import PATH_FRAME, TFL_GAINS, TFL_OUT, tfl_law_kernel
from ropewind.frames.parallel_transport import pt_frame_and_derivative_kernel
from ropewind.layout import Dim, Layout, field_offset, field_view
from ropewind.path.projection import projection_derivs, projection_step_kernel
from ropewind.robot.dynamics_terms import forward_terms_packed, joint_torques_packed
from ropewind.robot.frame_terms import frame_terms_kernel
from ropewind.winding.rope_plane import rope_plane_on, rope_plane_outputs
from ropewind.winding.spool import spool_axis_error_kernel, spool_outputs, spool_step_kernel

__all__ = ["pf_step", "PF_ARRAYS", "PF_BUFFER", "STEP_RESULT"]

#: The step's scalar results, in this order: ϑ*, α (3.23), feasible (1.0 or 0.0: α < 1,
#: (3.24)) and the distance ‖y − σ(ϑ*)‖ [m].
STEP_RESULT = Layout("step result", theta_star=(1,), alpha=(1,), feasible=(1,), distance=(1,))

#: The controller buffer (m task rows, n joints): the path frame terms of the law
#: (:data:`PATH_FRAME`), the spool axis B of the step (third column of R_base_tcp), the
#: desired axis B_d, B_d of the previous step (for Ḃ_d), the step's results
#: (:data:`STEP_RESULT`), 1/dt [1/s], the orientation feed-forward switch (1.0 or 0.0), the
#: law's gains (:data:`TFL_GAINS`) and its outputs (:data:`TFL_OUT`).
PF_BUFFER = Layout(
    "path follower buffer", dims=(Dim("m"), Dim("n")),
    path_frame=(PATH_FRAME.size(),), B=(3,), B_d=(3,), B_d_prev=(3,),
    result=(STEP_RESULT.size(),), inv_dt=(1,), feedforward=(1,),
    gains=(TFL_GAINS.size_expr,), out=(TFL_OUT.size_expr,),
)  # fmt: skip
#: The arrays of :func:`pf_step`, from their owners: the workspace (``RobotWorkspace``: M,
#: nle; the joint terms and the frame constants of ``frame_views``; J, J̇q̇, T; its compiled
#: dynamics' ``dynamics_buffer``, empty when Pinocchio computes them),
#: the projector (``Projector.kernel_arrays``), the controller's parallel transport frame
#: (``kernel_table``), the spool law (``SpoolOrientation.kernel_state``), the null-space
#: reference table of ``tfl_law_kernel`` and the controller buffer (:data:`PF_BUFFER`).
PF_ARRAYS = ArrayTable(
    "path follower arrays", M="F2r", nle="C1r", Jw="F2", R_j="F2", p_j="C1", v_j="C1", a_j="C1",
    frame_const="C1", J="C2", dJdq="C1", T="C2", spline_table="C2r", projection_work="C1",
    pt_table="C2", fs_state="C1", spool_pt_table="C2", spool_state="C1",
    rope_plane_state="C1", rope_plane_arena="C1", q_ref_table="C3", buf="C1", dynamics="C1",
)  # fmt: skip
_A = PF_ARRAYS.index
_P = PF_BUFFER.spec
_F = PATH_FRAME.spec
_O = TFL_OUT.spec
_G = TFL_GAINS.spec
_THETA_STAR = STEP_RESULT.offset("theta_star")  # compile-time constants for pf_step
_ALPHA = STEP_RESULT.offset("alpha")
_FEASIBLE = STEP_RESULT.offset("feasible")
_DISTANCE = STEP_RESULT.offset("distance")


@njit(cache=True, nogil=True)
def _cross_rate(b_prev, b, inv_dt, out):  # pragma: no cover - compiled
    """out = b × (b − b_prev)/dt (3-vectors)."""
    dx = (b[0] - b_prev[0]) * inv_dt
    dy = (b[1] - b_prev[1]) * inv_dt
    dz = (b[2] - b_prev[2]) * inv_dt
    out[0] = b[1] * dz - b[2] * dy
    out[1] = b[2] * dx - b[0] * dz
    out[2] = b[0] * dy - b[1] * dx


@njit(cache=True, nogil=True)
def pf_step(
    tab,  # PF_ARRAYS bound (its addresses)
    m,  # task rows (5 or 6)
    q,
    dq,
    tau_ext,  # measured state, estimated external torque
    theta_star_prev,
    eta1_d,
    eta2_d,
    eta1_dd,
):  # pragma: no cover - compiled
    """One path-following step: the workspace's dynamics (``robot.dynamics_terms.dynamics_terms``
    when its ``dynamics_buffer`` is not empty; else the caller ran
    ``RobotWorkspace.update_dynamics`` before), the TCP terms
    (:func:`ropewind.robot.frame_terms.frame_terms_kernel`), then τ and the step's signals in
    the controller buffer.

    ``tab``: the addresses of the arrays of :data:`PF_ARRAYS` (one argument instead of 21).
    Returns False, with the law not evaluated, if σ(ϑ*) lies on the base z axis (the spool
    axis is undefined there, Eq. 4.13; the caller raises the spool's error).
    """
    M = table_f2r(tab, _A.M)  # read-only, as ws.M is
    nle = table_c1r(tab, _A.nle)
    J = table_c2(tab, _A.J)
    dJdq = table_c1(tab, _A.dJdq)
    T = table_c2(tab, _A.T)
    spline_table = table_c2r(tab, _A.spline_table)
    projection_work = table_c1(tab, _A.projection_work)
    pt_table = table_c2(tab, _A.pt_table)
    fs_state = table_c1(tab, _A.fs_state)
    spool_pt_table = table_c2(tab, _A.spool_pt_table)
    spool_state = table_c1(tab, _A.spool_state)
    rope_plane_state = table_c1(tab, _A.rope_plane_state)
    rope_plane_arena = table_c1(tab, _A.rope_plane_arena)
    q_ref_table = table_c3(tab, _A.q_ref_table)
    buf = table_c1(tab, _A.buf)
    dyn = table_c1(tab, _A.dynamics)
    if dyn.shape[0] > 0:
        # The compiled dynamics (RobotWorkspace.dynamics "compiled"): the joint terms now, and
        # τ = M q̈_c + n by RNEA after the law (M is empty here: no CRBA, which costs as much
        # as the rest of the dynamics, and no M q̈_c).
        forward_terms_packed(
            dyn, q, dq, table_f2(tab, _A.Jw), table_f2(tab, _A.R_j), table_c1(tab, _A.p_j),
            table_c1(tab, _A.v_j), table_c1(tab, _A.a_j),
        )  # fmt: skip
    # The TCP pose, Jacobian and drift from the joint terms (RobotWorkspace.update's second
    # half, here to save a call from Python).
    frame_terms_kernel(
        table_f2(tab, _A.Jw), table_f2(tab, _A.R_j), table_c1(tab, _A.p_j),
        table_c1(tab, _A.v_j), table_c1(tab, _A.a_j), table_c1(tab, _A.frame_const), J, dJdq, T,
    )  # fmt: skip
    n = q.shape[0]
    dims = (m, n)
    path_frame = field_view(buf, _P.path_frame, dims)
    frame = field_view(path_frame, _F.frame, ())
    frame_dtheta = field_view(path_frame, _F.frame_dtheta, ())
    e_r_out = field_view(path_frame, _F.e_r, ())
    omega_d = field_view(path_frame, _F.omega_d, ())
    o_B_d = field_offset(_P.B_d, dims)
    o_result = field_offset(_P.result, dims)
    B_d_prev = field_view(buf, _P.B_d_prev, dims)
    gains = field_view(buf, _P.gains, dims)
    out = field_view(buf, _P.out, dims)
    # Still the previous step's values here: η₁, ϑ̇*, ‖σ′(ϑ*)‖.
    eta1_prev = out[field_offset(_O.eta, dims)]
    theta_dot_prev = out[field_offset(_O.theta_dot, dims)]
    sigma_speed_prev = out[field_offset(_O.sigma_speed, dims)]

    # Orthogonal projection, Newton warm-started from the previous ϑ* (4.23); one derivative
    # evaluation at ϑ* is shared by the projection, the frame and the spool.
    th, alpha, _, _, _, _, _, feasible = projection_step_kernel(
        spline_table, T[:3, 3], theta_star_prev, projection_work
    )
    D = projection_derivs(projection_work)
    pt_frame_and_derivative_kernel(pt_table, th, D, frame, frame_dtheta)

    # Desired spool axis and the error (4.20); B is the third column of R_base_tcp. The
    # rope-plane law steps its rope model with the spool on the path, σ(ϑ*), moving at
    # σ′ϑ̇* (ϑ̇* of the previous step): the TCP is within d of it, and a measured velocity
    # (J q̇) would feed the sensor noise into B_d and its feed-forward.
    # B into its buffer field first: a C-contiguous 3-vector, like every other caller's B (the
    # column view T[:3, 2] is strided, and would compile the spool and rope kernels twice).
    B = field_view(buf, _P.B, dims)
    for i in range(3):
        B[i] = T[i, 2]
    p = D[0]
    on = rope_plane_on(rope_plane_state)
    _, B_d_rate, pdot = rope_plane_outputs(rope_plane_state)
    if on:
        for i in range(3):
            pdot[i] = D[1, i] * theta_dot_prev
    if not spool_step_kernel(
        fs_state, spool_pt_table, spool_state, rope_plane_state, rope_plane_arena, th, D, 0.0,
        p, pdot, B,
    ):  # fmt: skip
        return False
    B_d, e_r = spool_outputs(spool_state)
    feedforward = buf[field_offset(_P.feedforward, dims)] != 0.0
    if feedforward and on:
        # ω_d = B_d × Ḃ_d with the rope-plane law's own Ḃ_d (winding/rope_plane.py)
        omega_d[0] = B_d[1] * B_d_rate[2] - B_d[2] * B_d_rate[1]
        omega_d[1] = B_d[2] * B_d_rate[0] - B_d[0] * B_d_rate[2]
        omega_d[2] = B_d[0] * B_d_rate[1] - B_d[1] * B_d_rate[0]
    elif feedforward:
        # ω_d = B_d × Ḃ_d, the smallest angular velocity that turns the axis with B_d.
        _cross_rate(B_d_prev, B_d, buf[field_offset(_P.inv_dt, dims)], omega_d)
        for i in range(3):  # a loop, not B_d_prev[:] = B_d: no shape check to compile
            B_d_prev[i] = B_d[i]
    spool_axis_error_kernel(B, spool_state)  # sign convention of (3.59)
    for i in range(3):
        buf[o_B_d + i] = B_d[i]
        e_r_out[i] = e_r[i]

    # The law (3.25)-(3.63); η₁ and ‖σ′‖ of the previous step for the trapezoidal η₁ update.
    tfl_law_kernel(
        M, nle, J, dJdq, T, q, dq, tau_ext, D, path_frame, q_ref_table, gains, th,
        theta_star_prev, alpha, eta1_prev, sigma_speed_prev, eta1_d, eta2_d, eta1_dd, m, out,
    )  # fmt: skip
    if dyn.shape[0] > 0:  # τ = (M + B̃) q̈_c + n − τ̂_ext (3.49, 2.61), M q̈_c + n by RNEA
        ddq = field_view(out, _O.ddq, dims)
        tau = field_view(out, _O.tau, dims)
        joint_torques_packed(dyn, ddq, tau)
        added = field_view(gains, _G.added_inertia, (n,))
        for i in range(n):
            tau[i] = tau[i] + added[i] * ddq[i] - tau_ext[i]
    buf[o_result + _THETA_STAR] = th
    buf[o_result + _ALPHA] = alpha
    buf[o_result + _FEASIBLE] = 1.0 if feasible else 0.0
    buf[o_result + _DISTANCE] = out[field_offset(_O.distance, dims)]
    return True
