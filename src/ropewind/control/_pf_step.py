"""The path follower's step after the Pinocchio update, in one compiled call.

After ``RobotWorkspace.update`` the step used to be six Python-level calls of compiled kernels
(projection, parallel transport frame, spool axis, axis error, the law) with ~25 array
arguments, plus the ω_d feed-forward and the copies in Python. Each call is cheap alone, but in
the 1 kHz simulation loop the dispatch (~55 ns per array argument) and the glue cost more than
the arithmetic. :func:`pf_step` makes the same calls of the same kernels in the same order
(numba-to-numba calls cost nothing and share the arrays without copies), so the numbers are
those of the separate calls, bit for bit; each formula still exists once, in its own module.

The controller keeps its state and outputs in one float64 buffer (layout below,
:func:`buffer_layout`); its public attributes are views into it.
"""

from __future__ import annotations

from numba import njit

from ropewind.control._tfl_kernel import out_layout, tfl_law
from ropewind.frames.parallel_transport import pt_frame_and_derivative_kernel
from ropewind.path.projection import projection_derivs, projection_step_kernel
from ropewind.winding.rope_plane import rope_plane_on, rope_plane_outputs
from ropewind.winding.spool import spool_axis_error_kernel, spool_outputs, spool_step_kernel

__all__ = ["pf_step", "buffer_layout"]

# Layout of the controller buffer (float64): a fixed-size head, then the law's parameters and
# its flat output (out_layout), which runs to the end of the buffer.
_G = 0  # 24: G of tfl_law, (8, 3): PT frame (rows 0-2), its ϑ-derivative (3-5), e_r (6), ω_d (7)
_B = 24  # 3: spool axis B of the step (third column of R_base_tcp)
_BD = 27  # 3: desired spool axis B_d of the step
_BD_PREV = 30  # 3: B_d of the previous step (for Ḃ_d)
_RES = 33  # 4: ϑ*, α, feasible (1.0 or 0.0), distance [m] of the step
_INV_DT, _FF = 37, 38  # 1/dt [1/s]; orientation feed-forward on (1.0 or 0.0)
_PARAMS = 39  # 8 + n: params of tfl_law ([a0η, a1η, a0ξ, a1ξ, a0r, a1r, K0, K1, B̃₁..B̃ₙ])
_N_SCAL = 5  # tfl_law's scalars [η₁, η₂, d, ϑ̇*, ‖σ′(ϑ*)‖], the last entries of its output


def buffer_layout(m: int, n: int = 7) -> dict[str, slice]:
    """Slices of the controller buffer of :func:`pf_step` (m task rows, n joints); its size is
    ``buffer_layout(m, n)["out"].stop``. ``"out"`` is tfl_law's output (:func:`out_layout`)."""
    out_start = _PARAMS + 8 + n
    out_size = sum(sl.stop - sl.start for sl in out_layout(m, n).values())
    return {
        "G": slice(_G, _G + 24),
        "B": slice(_B, _B + 3),
        "B_d": slice(_BD, _BD + 3),
        "B_d_prev": slice(_BD_PREV, _BD_PREV + 3),
        "result": slice(_RES, _RES + 4),
        "config": slice(_INV_DT, _FF + 1),
        "params": slice(_PARAMS, out_start),
        "out": slice(out_start, out_start + out_size),
    }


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
    M,
    nle,
    J,
    dJdq,
    T,  # RobotWorkspace terms after update(q, dq)
    spline,
    w,  # Projector.kernel_arrays
    pt_tab,  # the controller's ParallelTransportFrame.kernel_table
    fs_state,
    spool_pt_tab,
    sp,
    rp,
    arena,  # SpoolOrientation.kernel_state
    ref,  # null-space reference table of tfl_law
    buf,  # controller buffer (buffer_layout)
    m,  # task rows (5 or 6)
    q,
    dq,
    tau_ext,  # measured state, estimated external torque
    th_prev,
    eta1_d,
    eta2_d,
    eta1_dd,
):  # pragma: no cover - compiled
    """One path-following step after the Pinocchio update: τ and the step's signals in ``buf``.

    The arrays that stay the same for the controller's lifetime come first, so that the
    caller passes them as one prebuilt tuple. Returns False, with the law not evaluated, if
    σ(ϑ*) lies on the base z axis (the spool axis is undefined there, Eq. 4.13; the caller
    raises the spool's error).
    """
    n = q.shape[0]
    G = buf[_G : _G + 24].reshape((8, 3))
    params = buf[_PARAMS : _PARAMS + 8 + n]
    out = buf[_PARAMS + 8 + n :]
    scal = out[out.shape[0] - _N_SCAL :]  # still the previous step's η₁, ..., ‖σ′‖ here

    # Orthogonal projection, Newton warm-started from the previous ϑ* (4.23); one derivative
    # evaluation at ϑ* is shared by the projection, the frame and the spool.
    th, alpha, _, _, _, _, _, feasible = projection_step_kernel(spline, T[:3, 3], th_prev, w)
    D = projection_derivs(w)
    pt_frame_and_derivative_kernel(pt_tab, th, D, G[0:3], G[3:6])

    # Desired spool axis and the error (4.20); B is the third column of R_base_tcp. The
    # rope-plane law steps its rope model with the spool on the path, σ(ϑ*), moving at
    # σ′ϑ̇* (ϑ̇* of the previous step): the TCP is within d of it, and a measured velocity
    # (J q̇) would feed the sensor noise into B_d and its feed-forward.
    B = T[:3, 2]
    p = D[0]
    on = rope_plane_on(rp)
    _, B_d_rate, pdot = rope_plane_outputs(rp)
    if on:
        thd = scal[3]
        for i in range(3):
            pdot[i] = D[1, i] * thd
    if not spool_step_kernel(fs_state, spool_pt_tab, sp, rp, arena, th, D, 0.0, p, pdot, B):
        return False
    B_d, e_r = spool_outputs(sp)
    if buf[_FF] != 0.0 and on:
        # ω_d = B_d × Ḃ_d with the rope-plane law's own Ḃ_d (winding/rope_plane.py)
        G[7, 0] = B_d[1] * B_d_rate[2] - B_d[2] * B_d_rate[1]
        G[7, 1] = B_d[2] * B_d_rate[0] - B_d[0] * B_d_rate[2]
        G[7, 2] = B_d[0] * B_d_rate[1] - B_d[1] * B_d_rate[0]
    elif buf[_FF] != 0.0:
        # ω_d = B_d × Ḃ_d, the smallest angular velocity that turns the axis with B_d.
        _cross_rate(buf[_BD_PREV : _BD_PREV + 3], B_d, buf[_INV_DT], G[7])
        buf[_BD_PREV : _BD_PREV + 3] = B_d
    spool_axis_error_kernel(B, sp)  # sign convention of (3.59)
    for i in range(3):
        buf[_B + i] = B[i]
        buf[_BD + i] = B_d[i]
        G[6, i] = e_r[i]

    # The law (3.25)-(3.63); η₁ and ‖σ′‖ of the previous step for the trapezoidal η₁ update.
    tfl_law(
        M, nle, J, dJdq, T, q, dq, tau_ext, D, G, ref, params, th, th_prev, alpha, scal[0],
        scal[4], eta1_d, eta2_d, eta1_dd, m, out,
    )  # fmt: skip
    buf[_RES] = th
    buf[_RES + 1] = alpha
    buf[_RES + 2] = 1.0 if feasible else 0.0
    buf[_RES + 3] = scal[2]
    return True
