"""Rigid-body dynamics: Pinocchio vs the thesis' Lagrangian formulas, Gaz reference, energy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from robot_reference import lagrangian_M_g
from scipy.integrate import solve_ivp

from helpers import finite_difference
from ropewind.robot import Payload, lwr4
from ropewind.robot.params import load_lwr4p

TOL_LAGRANGE = 1e-10  # Pinocchio vs Eq. (2.46)-(2.53): same model, two algorithms
TOL_GAZ_G = 2e-3  # N m, note of lwr4p_gaz_closedform_reference.json
TOL_GAZ_B_REL = 0.06  # relative Frobenius, same note
TOL_FD_M = 1e-7  # central difference of M(q)
TOL_ENERGY_REL = 1e-7  # energy drift of a DOP853 run relative to the energy scale
N_PD_SAMPLES = 5000

REF = Path(__file__).resolve().parents[1] / "data" / "lwr4p_gaz_closedform_reference.json"
PAYLOAD = Payload(0.8, np.array([0.01, -0.02, 0.03]), np.diag([2e-3, 3e-3, 1.5e-3]))


@pytest.mark.parametrize("with_payload", [False, True])
def test_mass_matrix_and_gravity_match_lagrangian(
    rng: np.random.Generator, with_payload: bool
) -> None:
    tool = 0.09
    payload = PAYLOAD if with_payload else None
    robot = lwr4(tool_offset=tool, payload=payload)
    p = load_lwr4p()
    pl = (PAYLOAD.mass_kg, PAYLOAD.com_m, PAYLOAD.inertia_kgm2) if with_payload else None
    for _ in range(50):
        q = rng.uniform(robot.q_min, robot.q_max)
        M_ref, g_ref = lagrangian_M_g(p, q, pl, tool)
        M = robot.mass_matrix(q)
        np.testing.assert_allclose(M, M_ref, atol=TOL_LAGRANGE, rtol=0)
        np.testing.assert_allclose(M, M.T, atol=0, rtol=0)
        np.testing.assert_allclose(robot.gravity(q), g_ref, atol=TOL_LAGRANGE, rtol=0)


def test_flange_base_does_not_change_dynamics(rng: np.random.Generator) -> None:
    a, b = lwr4(), lwr4(base="flange")
    q, dq = rng.uniform(a.q_min, a.q_max), rng.normal(size=7)
    np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), atol=1e-14)
    np.testing.assert_allclose(a.nonlinear_effects(q, dq), b.nonlinear_effects(q, dq), atol=1e-12)


def test_gaz_closed_form_reference() -> None:
    ref = json.loads(REF.read_text())
    robot = lwr4()
    for s in ref["samples"]:
        q = np.array(s["q"])
        np.testing.assert_allclose(robot.gravity(q), s["g"], atol=TOL_GAZ_G, rtol=0)
        B = np.array(s["B"])
        rel = np.linalg.norm(robot.mass_matrix(q) - B) / np.linalg.norm(B)
        assert rel < TOL_GAZ_B_REL, f"q = {q}: relative Frobenius error {rel:.3f}"


def test_mass_matrix_positive_definite_over_joint_space(rng: np.random.Generator) -> None:
    """Some link inertias are indefinite (docs/robot.md), yet M(q) stays positive definite."""
    robot = lwr4()
    qs = rng.uniform(robot.q_min, robot.q_max, size=(N_PD_SAMPLES, 7))
    min_eig = min(np.linalg.eigvalsh(robot.mass_matrix(q))[0] for q in qs)
    assert min_eig > 1e-4  # ~ the constant B77 = 1.2e-4 kg m^2 of link 7


def test_pinocchio_accepts_indefinite_inertia() -> None:
    """The finding of docs/robot.md: pin.Inertia does not check positive semidefiniteness."""
    lk = load_lwr4p().links[0]
    assert np.linalg.eigvalsh(lk.inertia)[0] < 0
    inertia = pin.Inertia(lk.mass, lk.com.copy(), lk.inertia.copy())
    np.testing.assert_allclose(inertia.inertia, lk.inertia)


def _christoffel_C(robot, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    dM = finite_difference(robot.mass_matrix, q)  # dM[k, j, i] = d m_kj / d q_i
    C = np.zeros((7, 7))
    for k in range(7):
        for j in range(7):
            C[k, j] = 0.5 * sum(
                (dM[k, j, i] + dM[k, i, j] - dM[i, j, k]) * dq[i] for i in range(7)
            )  # Eq. (2.50)
    return C


def test_coriolis_is_christoffel_matrix_and_skew(rng: np.random.Generator) -> None:
    robot = lwr4(tool_offset=0.1, payload=PAYLOAD)
    for _ in range(5):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(size=7)
        C = robot.coriolis(q, dq)
        np.testing.assert_allclose(C, _christoffel_C(robot, q, dq), atol=TOL_FD_M)
        Mdot = finite_difference(robot.mass_matrix, q) @ dq
        N = Mdot - 2.0 * C
        np.testing.assert_allclose(N, -N.T, atol=TOL_FD_M)
        np.testing.assert_allclose(
            C @ dq + robot.gravity(q), robot.nonlinear_effects(q, dq), atol=1e-12
        )


def test_forward_dynamics_matches_crba_solve(rng: np.random.Generator) -> None:
    robot = lwr4(tool_offset=0.1, payload=PAYLOAD)
    for _ in range(20):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(size=7)
        tau, tau_ext = rng.normal(size=7) * 10, rng.normal(size=7)
        ddq = robot.forward_dynamics(q, dq, tau, tau_ext)
        ref = np.linalg.solve(robot.mass_matrix(q), tau + tau_ext - robot.nonlinear_effects(q, dq))
        np.testing.assert_allclose(ddq, ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), tau + tau_ext, atol=1e-9)
        np.testing.assert_allclose(
            robot.forward_dynamics(q, dq, tau),
            np.linalg.solve(robot.mass_matrix(q), tau - robot.nonlinear_effects(q, dq)),
            rtol=1e-9,
            atol=1e-9,
        )


def test_payload_adds_to_dynamics(rng: np.random.Generator) -> None:
    a, b = lwr4(tool_offset=0.1), lwr4(tool_offset=0.1, payload=PAYLOAD)
    q = rng.uniform(a.q_min, a.q_max)
    assert np.linalg.eigvalsh(b.mass_matrix(q) - a.mass_matrix(q))[0] > -1e-12
    assert not np.allclose(a.gravity(q), b.gravity(q))
    with pytest.raises(ValueError, match="mass"):
        Payload(-1.0)
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        Payload(1.0, np.zeros(3), np.zeros(3))


def test_energy_conserved_unforced_arm() -> None:
    """Undamped, unforced (tau = 0) arm under gravity: T + V must be conserved (Eq. (2.44))."""
    robot = lwr4(tool_offset=0.1, payload=PAYLOAD)
    q0 = np.array([0.3, 0.6, -0.4, 1.0, 0.2, -0.7, 0.4])
    dq0 = np.array([0.5, -0.3, 0.8, 0.2, -1.0, 0.6, 1.5])
    zero = np.zeros(7)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[7:], robot.forward_dynamics(x[:7], x[7:], zero)])

    sol = solve_ivp(
        rhs,
        (0.0, 2.0),
        np.concatenate([q0, dq0]),
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
        dense_output=False,
        t_eval=np.linspace(0, 2, 81),
    )
    assert sol.success
    E = np.array(
        [robot.kinetic_energy(x[:7], x[7:]) + robot.potential_energy(x[:7]) for x in sol.y.T]
    )
    T = np.array([robot.kinetic_energy(x[:7], x[7:]) for x in sol.y.T])
    scale = T.max()  # the arm falls: kinetic energy reaches several J
    assert scale > 1.0
    assert np.abs(E - E[0]).max() / scale < TOL_ENERGY_REL
    assert np.abs(sol.y[:7, -1] - q0).max() > 0.1  # it did move


def test_potential_energy_gradient_is_gravity(rng: np.random.Generator) -> None:
    robot = lwr4(payload=PAYLOAD, tool_offset=0.05)
    q = rng.uniform(robot.q_min, robot.q_max)
    dV = finite_difference(lambda x: np.array(robot.potential_energy(x)), q)  # Eq. (2.53)
    np.testing.assert_allclose(dV, robot.gravity(q), atol=1e-7)


TOL_ABA_RESIDUAL_REL = 6e-14  # |M ddq + n - tau| / |tau - n| of Pinocchio's ABA, LOCAL convention


def test_forward_dynamics_backward_error_is_at_rounding_level(rng: np.random.Generator) -> None:
    """ABA in Pinocchio's default LOCAL convention has a residual of ~1e-14 relative.

    The WORLD convention (0.15 us faster) reaches 1.2e-13 on these samples and 3e-12 over
    3000 random states (docs/robot.md), so forward_dynamics keeps LOCAL; this test fails for
    WORLD.
    """
    robot = lwr4(tool_offset=0.1, payload=PAYLOAD)
    worst = 0.0
    for _ in range(300):
        q, dq = rng.uniform(robot.q_min, robot.q_max), rng.normal(scale=2.0, size=7)
        tau = rng.normal(scale=20.0, size=7)
        ddq = robot.forward_dynamics(q, dq, tau)
        n = robot.nonlinear_effects(q, dq)
        res = np.abs(robot.mass_matrix(q) @ ddq + n - tau).max() / np.abs(tau - n).max()
        worst = max(worst, res)
    assert worst < TOL_ABA_RESIDUAL_REL, f"ABA residual {worst:.2e}"
