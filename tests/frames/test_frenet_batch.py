"""The batch ``frenet_serret(curve, thetas)`` on any sampling (issue 14, part 5).

The repairs of the Frenet-Serret frame are stateful with per-step thresholds, so the batch
function runs the generator densely (``dt`` apart at a path speed) and reports the frames at
the requested parameters. Checked here: on a helix with 161, 1 001 and 20 001 samples and on
random and non-uniform samplings it is the closed-form Frenet frame; at any parameter its frame
does not depend on the other samples; and it equals a dense run written out in this file, on
a curve with an inflection point, one with straight pieces, one with a jump of the osculating
plane and the shipped three-rod spline.

Tolerances:

* ``TOL_CLOSED_FORM = 1e-12``: on a helix and through the S-curve's inflection no smoothing is
  active, so the output is the raw frame at theta, computed from the curve derivatives there
  with ~50 floating-point operations: rounding (~1e-15) with no accumulation along the run.
* Frames at the same parameter from different samplings: *bitwise* equal, because the dense
  run depends only on ``thetas[0]`` and each frame is computed from the same state by the
  same operations.
* ``TOL_DENSE = 1e-12``: at the dense run's own samples the batch function performs the same
  operations as the reference run below (the two differ only in how the derivatives are passed).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from frames.frame_test_curves import Helix, PlanarS, line_arc_line, two_plane_arcs
from helpers import random_rotation
from ropewind.exceptions import InvalidInputError
from ropewind.frames import FrenetSerretGenerator, frenet_serret, parallel_transport
from ropewind.frames.frenet_serret import (
    DEFAULT_PATH_SPEED_M_S,
    FS_FRAME,
    FS_STATE_SIZE,
    fs_fraction_step,
    fs_step,
)

TOL_CLOSED_FORM = 1e-12
TOL_DENSE = 1e-12

HELIX = Helix(radius=0.08, pitch=0.02, turns=1.25)
HELIX_2 = Helix(radius=0.08, pitch=0.02, turns=2.0)
S_CURVE = PlanarS(R0=random_rotation(np.random.default_rng(11)))
LAL = line_arc_line()
JUMP = two_plane_arcs()


def _samplings(rng: np.random.Generator, start: float = 0.0) -> dict[str, np.ndarray]:
    """Uniform (161, 1 001, 20 001), random, clustered and geometric samplings of [start, 1]."""
    u = np.linspace(0.0, 1.0, 400)
    out = {f"uniform_{n}": np.linspace(0.0, 1.0, n) for n in (161, 1001, 20001)}
    out["random"] = np.concatenate(([0.0], np.sort(rng.uniform(0.0, 1.0, 300)), [1.0]))
    out["clustered"] = 0.5 + 0.5 * np.sign(u - 0.5) * np.abs(2.0 * u - 1.0) ** 3
    out["geometric"] = np.concatenate(([0.0], np.geomspace(1e-6, 1.0, 80)))
    out["two"] = np.array([0.0, 1.0])
    return {k: start + (1.0 - start) * v for k, v in out.items()}


def _dense_reference(curve, theta0: float, theta_end: float, **kw) -> tuple[list, list, list]:
    """The dense run, written out: reset at theta0, then steps dt apart at the default path
    speed, theta_{j+1} = theta_j + v dt / |sigma'(theta_j)|. Returns its thetas, output frames
    and raw frames."""
    gen = FrenetSerretGenerator(curve, **kw)
    step_s = DEFAULT_PATH_SPEED_M_S * gen.params.dt
    thetas, frames, raw = [theta0], [gen.reset(theta0)], [gen.raw_frame]
    while True:
        s1x, s1y, s1z = curve.derivatives(thetas[-1])[1].tolist()
        nxt = thetas[-1] + step_s / math.sqrt(s1x * s1x + s1y * s1y + s1z * s1z)
        if nxt > theta_end:
            return thetas, frames, raw
        thetas.append(nxt)
        frames.append(gen.step(nxt))
        raw.append(gen.raw_frame)


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.arccos(np.clip(0.5 * (np.trace(Ra.T @ Rb) - 1.0), -1.0, 1.0)))


@pytest.mark.parametrize(
    ("helix", "kw"), [(HELIX, {}), (HELIX, {"max_rate_rad_s": 1.0}), (HELIX_2, {})]
)
def test_helix_on_any_sampling_is_the_closed_form_frenet_frame(helix, kw, rng) -> None:
    for start in (0.0, 0.3):
        for name, th in _samplings(rng, start).items():
            closed_form = np.array([helix.frenet(t) for t in th.tolist()])
            np.testing.assert_allclose(
                frenet_serret(helix, th, **kw),
                closed_form,
                atol=TOL_CLOSED_FORM,
                err_msg=f"{name} from theta = {start}",
            )


def test_generator_over_a_coarse_sampling_is_not_the_frame() -> None:
    """Why the batch function does not step the generator over ``thetas``: on the 2-turn helix
    161 samples are ~0.08 rad of frame rotation apart, each counts as a jump (threshold 0.05
    rad per step), and the frames are off the closed form by up to 2 (N and B reversed); with
    the 1 rad/s rate bound the same happens on the 1.25-turn helix (B turns faster than 1 rad/s
    if samples are 1 ms apart)."""
    th = np.linspace(0.0, 1.0, 161)
    for helix, kw in ((HELIX_2, {}), (HELIX, {"max_rate_rad_s": 1.0})):
        gen = FrenetSerretGenerator(helix, **kw)
        gen.reset(0.0)
        err = max(np.abs(gen.step(t) - helix.frenet(t)).max() for t in th[1:])
        assert gen.n_jumps + gen.n_fast > 100 and err > 1.9


def test_inflection_on_any_sampling_keeps_the_binormal(rng) -> None:
    """Through the S-curve's inflection the repaired B stays the plane normal of the start,
    and T is the tangent, on every sampling (closed form of the repaired frame)."""
    B0 = frenet_serret(S_CURVE, [0.0])[0][:, 2]
    np.testing.assert_allclose(np.abs(B0 @ S_CURVE.plane_normal), 1.0, atol=TOL_CLOSED_FORM)
    for name, th in _samplings(rng).items():
        F = frenet_serret(S_CURVE, th)
        np.testing.assert_allclose(
            F[:, :, 2], np.broadcast_to(B0, (th.size, 3)), atol=TOL_CLOSED_FORM, err_msg=name
        )
        T = np.array([S_CURVE.derivatives(t)[1] for t in th])
        T /= np.linalg.norm(T, axis=1)[:, None]
        np.testing.assert_allclose(F[:, :, 0], T, atol=TOL_CLOSED_FORM, err_msg=name)


@pytest.mark.parametrize("name", ["helix", "s_curve", "line_arc_line", "jump", "shipped"])
def test_frame_at_a_parameter_does_not_depend_on_the_other_samples(
    name: str, rng, shipped_path
) -> None:
    curve = {"helix": HELIX, "s_curve": S_CURVE, "line_arc_line": LAL, "jump": JUMP}.get(
        name, shipped_path
    )
    probe = np.sort(rng.uniform(0.0, 1.0, 25))
    ref = frenet_serret(curve, np.concatenate(([0.0], probe)))[1:]
    for sname, th in _samplings(rng).items():
        merged = np.union1d(th, probe)
        F = frenet_serret(curve, merged)
        np.testing.assert_array_equal(F[np.searchsorted(merged, probe)], ref, err_msg=sname)


@pytest.mark.parametrize("name", ["s_curve", "line_arc_line", "jump", "shipped"])
def test_batch_equals_the_dense_run(name: str, rng, shipped_path) -> None:
    """At the dense run's own samples the batch function is that run (TOL_DENSE). Between two
    of them its frame is within their distance plus the raw frame's turn in that step of each
    (a fraction of the step: the smoothing advanced by part of a step, the raw frame followed
    part of the way; in the step of a jump the fraction before the jump follows the raw frame
    while the full step holds the output, hence the raw turn in the bound)."""
    curve = {"s_curve": S_CURVE, "line_arc_line": LAL, "jump": JUMP}.get(name, shipped_path)
    kw = {"jump": {"k_q": 20.0}, "shipped": {"max_rate_rad_s": 1.0}}.get(name, {})
    ths, frames, raw = _dense_reference(curve, 0.0, 1.0, **kw)
    pick = np.arange(0, len(ths), 37)
    F = frenet_serret(curve, np.array(ths)[pick], **kw)
    np.testing.assert_allclose(F, np.array(frames)[pick], atol=TOL_DENSE, rtol=0.0)
    if name == "jump":  # the generator stepped over `pick` itself smooths 37 times slower
        gen = FrenetSerretGenerator(curve, **kw)
        coarse = [gen.reset(0.0)] + [gen.step(t) for t in np.asarray(ths)[pick[1:]].tolist()]
        assert np.abs(np.array(coarse) - F).max() > 0.1
    # between the samples of the dense run
    mid = np.sort(rng.uniform(0.0, ths[-1], 200))
    F = frenet_serret(curve, np.concatenate(([0.0], mid)), **kw)[1:]  # the run starts at 0
    j = np.searchsorted(ths, mid, side="right") - 1
    for R, k in zip(F, j.tolist(), strict=True):
        bound = _angle(frames[k], frames[k + 1]) + _angle(raw[k], raw[k + 1]) + 1e-12
        assert _angle(R, frames[k]) <= bound and _angle(R, frames[k + 1]) <= bound


def test_jump_is_smoothed_in_time_not_per_sample() -> None:
    """On a coarse sampling the jump of the osculating plane decays with k_q per second of the
    dense run: 100 samples over the second arc give the same frames as 20 001 samples do."""
    fine = np.linspace(0.0, 1.0, 20001)
    coarse = fine[::200]
    np.testing.assert_array_equal(frenet_serret(JUMP, coarse), frenet_serret(JUMP, fine)[::200])
    F = frenet_serret(JUMP, coarse)
    after = [_angle(R, JUMP.frenet(t)) for R, t in zip(F, coarse, strict=True) if t > 0.5]
    assert after[0] > 0.5 and after[-1] < after[0]  # the jump is smoothed, not passed on


def test_fraction_step_of_one_is_the_step_and_leaves_the_state(shipped_path) -> None:
    gen = FrenetSerretGenerator(shipped_path, max_rate_rad_s=1.0)
    gen.reset(0.0)
    side = np.empty(FS_STATE_SIZE)
    for t in np.linspace(1e-4, 0.2, 300).tolist():
        d = np.asarray(shipped_path.derivatives(t), dtype=float)
        before = gen.state.copy()
        fs_fraction_step(gen.state, d, 1.0, side)
        np.testing.assert_array_equal(gen.state, before)
        fs_step(gen.state, d)
        np.testing.assert_allclose(
            side[FS_FRAME : FS_FRAME + 9], gen.state[FS_FRAME : FS_FRAME + 9], atol=1e-15, rtol=0
        )


def test_default_speed_is_the_default_scenarios_path_speed() -> None:
    from ropewind.sim.scenario import MotionConfig  # the scenario layer, only for this check

    assert MotionConfig().v_max_m_s == DEFAULT_PATH_SPEED_M_S


def test_slower_run_gives_the_same_frame_where_no_repair_acts(rng) -> None:
    th = np.sort(rng.uniform(0.0, 1.0, 50))
    np.testing.assert_allclose(
        frenet_serret(HELIX, th, speed_m_s=0.01), frenet_serret(HELIX, th), atol=TOL_CLOSED_FORM
    )


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: frenet_serret(HELIX, [0.3, 0.1]), "non-decreasing"),
        (lambda: frenet_serret(HELIX, [0.1, 1.5]), "outside"),
        (lambda: frenet_serret(HELIX, [0.1, 0.2], speed_m_s=0.0), "speed_m_s"),
        (lambda: frenet_serret(HELIX, [0.1, 0.2], speed_m_s=math.nan), "speed_m_s"),
        (lambda: frenet_serret(HELIX, [0.1], kq=5.0), "unknown option"),
        (
            lambda: frenet_serret(HELIX, [0.1], FrenetSerretGenerator(HELIX).params, k_q=2.0),
            "either params or options",
        ),
    ],
)
def test_invalid_input_is_refused_with_a_clear_message(call, message: str) -> None:
    with pytest.raises(InvalidInputError, match=message):
        call()


def test_parallel_transport_batch_does_not_depend_on_the_sampling(rng) -> None:
    """The PT batch function has no such weakness: its frame is a function of theta (the RMF is
    precomputed on a fixed grid), so any sampling gives the same frames."""
    probe = np.sort(rng.uniform(0.0, 1.0, 25))
    ref = parallel_transport(HELIX, probe)
    for sname, th in _samplings(rng).items():
        merged = np.union1d(th, probe)
        F = parallel_transport(HELIX, merged)
        np.testing.assert_array_equal(F[np.searchsorted(merged, probe)], ref, err_msg=sname)
