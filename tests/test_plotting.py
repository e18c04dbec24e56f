"""Figures: every thesis figure draws from a result, with labelled axes and units; FS and PT
side by side; the rope wrap figure works with the RopeCheckResult contract; the 3D GIF renders.

Synthetic results (no simulation): the figures only read signals.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import pytest

from ropewind import plotting
from ropewind.sim.closed_loop import SIGNALS

K = 400  # samples of the synthetic run
UNIT = re.compile(r"\[[^\]]+\]")  # an axis label carries its unit in brackets


@dataclass
class FakeResult:
    signals: dict
    meta: dict = field(default_factory=dict)

    def __getitem__(self, k):
        return self.signals[k]


def fake_result(frame: str, rng) -> FakeResult:
    t = np.arange(K) * 0.01
    sig = {k: rng.normal(size=(K, w)) if w > 1 else rng.normal(size=K) for k, w in SIGNALS.items()}
    sig["t"] = t
    sig["phase"] = np.where(t < 1.0, 0.0, np.where(t < 2.0, 1.0, 2.0))
    sig["d"] = np.abs(sig["d"]) * 1e-4
    sig["theta_star"] = np.linspace(0.0, 1.0, K)
    sig["y_t"] = np.c_[0.5 + 0.1 * np.cos(t), 0.1 * np.sin(t), -0.1 + 0.01 * t]
    for k in ("B", "B_d"):
        v = sig[k]
        sig[k] = v / np.linalg.norm(v, axis=1, keepdims=True)
    return FakeResult(sig, {"frame": frame})


@pytest.fixture
def results(rng):
    return {"fs": fake_result("fs", rng), "pt": fake_result("pt", rng)}


@pytest.fixture
def robot():
    from ropewind.robot import lwr4

    return lwr4()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def _axes_2d(fig):
    return [a for a in fig.axes if a.name != "3d"]


@pytest.mark.parametrize("name", list(plotting.COMPARISON_FIGURES))
def test_comparison_figures_side_by_side_with_units(name, results, robot):
    fn, needs_robot, caption = plotting.COMPARISON_FIGURES[name]
    fig = fn(results, robot) if needs_robot else fn(results)
    axes = _axes_2d(fig)
    # two columns (FS | PT) of equally many rows
    cols = {round(a.get_position().x0, 3) for a in axes}
    assert len(cols) == 2
    assert all(UNIT.search(a.get_xlabel()) for a in axes if a.get_xlabel())
    assert any(a.get_xlabel() == "time t [s]" for a in axes)
    ylabels = [a.get_ylabel() for a in axes if a.get_ylabel()]
    assert ylabels and all(UNIT.search(y) for y in ylabels)
    titles = " ".join(a.get_title() for a in axes)
    assert "Frenet–Serret" in titles and "parallel transport" in titles
    assert re.search(r"Fig\. 4\.\d+", fig._suptitle.get_text() + caption)


def test_single_result_is_one_column(results):
    fig = plotting.fig_distance(results["fs"])
    assert len(_axes_2d(fig)) == 1


def test_joint_limits_drawn(results, robot):
    fig = plotting.fig_torques(results, robot)
    ax = _axes_2d(fig)[0]
    levels = sorted({round(line.get_ydata()[0], 6) for line in ax.lines[1:]})
    assert levels == pytest.approx(sorted([-robot.tau_max[0], robot.tau_max[0]]))


def test_path3d_labels_and_vectors(results):
    from ropewind.sim.scenario import default_scenario

    sc = default_scenario(check_files=False)
    fig = plotting.fig_path3d(results["pt"], rods=sc.rods)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [m]", "y [m]", "z [m]")
    labels = ax.get_legend_handles_labels()[1]
    assert {"B", "B_d", "TCP y_t"} <= set(labels)
    assert "4.14" in ax.get_title()


def test_save_all_and_comparison_write_pngs(results, robot, tmp_path):
    paths = plotting.save_all(results["fs"], tmp_path / "one", robot=robot)
    assert [p.stem for p in paths] == list(plotting.FIGURES)
    written = plotting.save_comparison(results, tmp_path / "cmp", robot=robot)
    assert list(written) == list(plotting.COMPARISON_FIGURES)
    for p in [*paths, *written.values()]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- the rope check contract: RopeCheckResult.rods = [RodResult(...)], .t
@dataclass
class FakeRod:
    name: str
    wrap_deg: np.ndarray
    final_wrap_deg: float
    turns_required: float
    first_contact_s: float | None
    unwrap_events: tuple = ()
    slid_off: bool = False
    wound: bool = True


@dataclass
class FakeRope:
    rods: list
    t: np.ndarray
    snag_intervals: tuple = ()


def test_fig_rope_wrap_contract():
    t = np.linspace(0.0, 10.0, 200)
    rope = FakeRope(
        [
            FakeRod("A", np.linspace(0, 380, 200), 380.0, 1.0, 1.0),
            FakeRod("B", np.zeros(200), 0.0, 1.0, None, wound=False),
        ],
        t,
    )
    fig = plotting.fig_rope_wrap(rope)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "wrap angle [°]" and ax.get_xlabel() == "time t [s]"
    labels = ax.get_legend_handles_labels()[1]
    assert any(lbl.startswith("A: 380°") and "wound" in lbl for lbl in labels)
    assert any(lbl.startswith("B:") and "not wound" in lbl for lbl in labels)
    # side by side, explicit times
    fig2 = plotting.fig_rope_wrap({"fs": rope, "pt": rope}, t={"fs": t, "pt": t})
    assert len(fig2.axes) == 2


def test_fig_rope_wrap_with_the_rope_module():
    rope_mod = pytest.importorskip("ropewind.winding.rope")
    rod = rope_mod.SimpleRod("A", base=(0, 0, 0), axis=(0, 0, 1), length_m=0.3, radius_m=0.015)
    t = np.linspace(0.0, 10.0, 801)
    ang = 2 * np.pi * 1.25 * t / 10.0
    p = np.c_[0.1 * np.cos(ang), 0.1 * np.sin(ang), np.full_like(t, 0.15)]
    res = rope_mod.check_rope(t, p, [0, 0, 1], anchor=(0.3, 0.0, 0.15), rods=[rod])
    fig = plotting.fig_rope_wrap(res)
    assert fig.axes[0].get_xlabel() == "time t [s]"


def test_fig_plan(rng):
    pts = np.cumsum(rng.normal(scale=0.02, size=(12, 3)), axis=0) + [0.5, 0.0, 0.0]
    fig = plotting.fig_plan(pts, pts, pts[:3], np.tile([0, 0, -1.0], (3, 1)),
                            np.tile([0, 0, -1.0], (3, 1)), unreachable_at=pts[5])  # fmt: skip
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "B_d (desired)" in labels and "first unreachable sample" in labels


def test_render_gif_from_scene(tmp_path):
    from PIL import Image

    from ropewind.robot import lwr4
    from ropewind.sim.scenario import default_scenario
    from ropewind.viewer import render_gif, scene_from_result

    robot = lwr4()
    sc = default_scenario(check_files=False)
    n = 50
    t = np.arange(n) * 0.1
    q = np.radians([10.0, 40.0, -15.0, -70.0, 20.0, 45.0, 30.0]) + 0.01 * t[:, None]
    y = np.array([robot.fk(qk)[:3, 3] for qk in q])
    B = np.array([robot.fk(qk)[:3, 2] for qk in q])
    res = FakeResult({"t": t, "q": q, "y_t": y, "B": B, "phase": np.full(n, 2.0)}, {})
    scene = scene_from_result(res, robot=robot, rods=sc.rods, anchor=sc.rope.anchor, rate_hz=5)
    assert scene.chain.shape[0] == scene.t.size and scene.chain.shape[2] == 3
    np.testing.assert_allclose(scene.chain[:, -1], scene.tcp, atol=1e-9)  # chain ends at the TCP
    data = render_gif(scene, tmp_path / "a.gif", n_frames=3, dpi=40)
    assert data[:6] in (b"GIF89a", b"GIF87a")
    assert Image.open(tmp_path / "a.gif").n_frames == 3


def test_rope_wrap_figure_says_why_a_rod_is_not_wound():
    """The legend gives the reason of each verdict; snag intervals are shaded."""
    from types import SimpleNamespace

    from ropewind.plotting import fig_rope_wrap

    t = np.linspace(0.0, 10.0, 101)
    short = SimpleNamespace(name="A", wrap_deg=np.linspace(0, 357, 101), final_wrap_deg=357.0,
                            turns_required=1.0, first_contact_s=1.0, unwrap_events=[(5.0, 59.0)],
                            slid_off=False, wound=False, snag_s=3.2)  # fmt: skip
    snagged = SimpleNamespace(name="B", wrap_deg=np.linspace(0, 386, 101), final_wrap_deg=386.0,
                              turns_required=1.0, first_contact_s=2.0, unwrap_events=[],
                              slid_off=False, wound=False, snag_s=6.4)  # fmt: skip
    wound = SimpleNamespace(name="C", wrap_deg=np.linspace(0, 481, 101), final_wrap_deg=481.0,
                            turns_required=1.0, first_contact_s=3.0, wound=True)  # fmt: skip
    rr = SimpleNamespace(rods=[short, snagged, wound], t=t, snag_intervals=[(2.0, 3.0), (6.0, 7.5)])
    fig = fig_rope_wrap(rr)
    ax = fig.axes[0]
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert "snag" in labels
    assert "A: 357° (not wound: 3° short, unwound 59°, snag 3.2 s)" in labels
    assert "B: 386° (not wound: snag 6.4 s)" in labels
    assert "C: 481° (wound)" in labels
    assert len(ax.patches) == 2  # one shaded span per snag interval


def test_long_series_are_drawn_as_their_min_max_envelope():
    """Every sample lies inside the drawn band of its bin, the extremes are drawn, the times
    stay in order; a short series is drawn as it is."""
    from ropewind.plotting import _series

    rng = np.random.default_rng(3)
    t = np.arange(56_001) * 1e-3
    y = np.sin(3 * t) + 0.01 * rng.standard_normal(t.size)
    y[12_345] = 5.0  # a one-sample spike must survive
    tt, yy = _series(t, y, bins=1000)
    assert tt.size == yy.size == 2000
    assert np.all(np.diff(tt) >= 0)
    assert yy.max() == y.max() == 5.0 and yy.min() == y.min()
    lo, hi = yy[0::2], yy[1::2]
    start = np.searchsorted(t, tt[0::2])
    for b in range(1000):
        seg = y[start[b] : start[b + 1] if b + 1 < 1000 else None]
        assert lo[b] == seg.min() and hi[b] == seg.max()
    short_t, short_y = _series(t[:500], y[:500], bins=1000)
    assert np.array_equal(short_y, y[:500]) and np.array_equal(short_t, t[:500])
