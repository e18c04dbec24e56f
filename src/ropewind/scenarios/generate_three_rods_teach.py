"""Generate the recorded teach-in example of the default three-rod scenario (thesis Fig. 4.1/4.4).

Models a person hand-guiding the robot (gravity-compensated) around the three rods of
``docs/architecture.md`` (base frame at the shoulder, SI units) and writes
``three_rods_teach.csv`` (columns ``t,x,y,z``) next to this script::

    python src/ropewind/scenarios/generate_three_rods_teach.py [--out FILE] [--seed N]

The model:

* **Intended path** -- three loops joined by minimum-jerk (quintic Hermite) transitions that match
  position, tangent and curvature at both ends, so there are no cusps or back-and-forth motions:

  - rod A (vertical through (0.45, 0.30)): starts 0.10 m from the axis on the anchor side at
    z = -0.16 and winds 1.25 turns counter-clockwise (seen from above) while the radius
    settles from 0.10 to 0.08 m (a flat spiral, so the loop does not cross itself);
  - transition rising smoothly to z ~ -0.05 and over to rod B;
  - rod B (horizontal, axis along x through y = 0, z = -0.10, free end at x = 0.58): 1.25 turns
    at radius 0.08 m in the y-z plane, drifting from x = 0.63 to 0.66 (a helix about the rod):
    where the rope from rod A lands on it, so that the rope is laid normal to the rod;
  - transition down to rod C (vertical through (0.45, -0.30));
  - rod C: 1.25 turns counter-clockwise at radius 0.08 m, z descending from -0.15 to -0.17
    (a helix, the "torsion in the end part" of §4.4); then a 0.1 m lead-out.

* **Timing** -- speed about 0.07 m/s modulated by the two-thirds power law of human hand motion
  (v ~ curvature^(-1/3), slower in tight bends), a slow random speed variation of +-10 %,
  minimum-jerk (quintic smooth-step) acceleration from and deceleration to rest, and pauses of
  2.0 s at the start and 2.5 s at the end where the hand rests on the robot.
* **Hand** -- physiological tremor: band-limited noise 8-12 Hz with ~0.4 mm RMS (vector);
  slow drift: low-pass (< 0.05 Hz) noise with ~1.5 mm RMS per axis.
* **Recording** -- sampled at 100 Hz, positions rounded to 1 µm. The RNG is seeded, so the
  output is reproducible bit for bit.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

SEED = 20181101
FS_HZ = 100.0
SPEED_M_S = 0.07
PAUSE_START_S, PAUSE_END_S = 2.0, 2.5
RAMP_S = 1.2
TREMOR_BAND_HZ = (8.0, 12.0)
TREMOR_RMS_M = 0.0004
DRIFT_RMS_M = 0.0015
DRIFT_CUTOFF_HZ = 0.05

ROD_A = np.array([0.45, 0.30])  # vertical axis (x, y)
ROD_B_YZ = np.array([0.0, -0.10])  # horizontal axis along x (y, z)
ROD_C = np.array([0.45, -0.30])
LOOP_R = 0.08
Z_LOOP = -0.16
TURNS = 1.35  # turns around rod C
TURNS_A = 1.35  # turns around rod A
X_B = (0.63, 0.66)  # x of the loop about rod B, start and end [m]: where the rope from A lands
TURNS_B = 1.25  # turns around rod B (exit heading down towards rod C)
VIA_AB, VIA_AB_DIR = (0.62, 0.26, -0.05), (0.7, -0.6, 0.3)
VIA_BC, VIA_BC_DIR = (0.63, -0.21, -0.12), (-0.6, -0.6, -0.3)
LEAD_OUT_M = 0.15


def _smoothstep5(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk smooth step 10u³ - 15u⁴ + 6u⁵ on [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def loop_a(n: int = 4000) -> np.ndarray:
    """Rod A: flat spiral about the vertical axis, radius 0.10 -> 0.08 m, counter-clockwise."""
    u = np.linspace(0.0, 1.0, n)
    phi = math.radians(180.0) + 2.0 * math.pi * TURNS_A * u
    r = 0.10 - 0.015 * _smoothstep5(u / 0.8)
    return np.c_[ROD_A[0] + r * np.cos(phi), ROD_A[1] + r * np.sin(phi), np.full(n, Z_LOOP)]


def loop_b(n: int = 4000) -> np.ndarray:
    """Rod B: loop in the y-z plane about the horizontal axis, x drifting along X_B."""
    u = np.linspace(0.0, 1.0, n)
    psi = math.radians(45.0) + 2.0 * math.pi * TURNS_B * u
    r = 0.095 - 0.01 * _smoothstep5(u / 0.8)
    x = X_B[0] + (X_B[1] - X_B[0]) * u
    return np.c_[x, ROD_B_YZ[0] + r * np.cos(psi), ROD_B_YZ[1] + r * np.sin(psi)]


def loop_c(n: int = 4000) -> np.ndarray:
    """Rod C: helix about the vertical axis, z -0.15 -> -0.17 m, counter-clockwise."""
    u = np.linspace(0.0, 1.0, n)
    phi = math.radians(131.0) + 2.0 * math.pi * TURNS * u
    r = 0.095 - 0.01 * _smoothstep5(u / 0.8)
    return np.c_[ROD_C[0] + r * np.cos(phi), ROD_C[1] + r * np.sin(phi), Z_LOOP + 0.01 - 0.02 * u]


def end_geometry(p: np.ndarray, at_end: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Point, unit tangent (direction of travel) and curvature vector at one end of a piece."""
    q = p[-3:] if at_end else p[:3]
    d1 = (q[2] - q[0]) / 2.0
    d2 = q[2] - 2.0 * q[1] + q[0]
    ds = np.linalg.norm(d1)
    t = d1 / ds
    k = (d2 - (d2 @ t) * t) / ds**2
    return (p[-1] if at_end else p[0]), t, k


def hermite_blend(
    p0: np.ndarray,
    t0: np.ndarray,
    k0: np.ndarray,
    p1: np.ndarray,
    t1: np.ndarray,
    k1: np.ndarray,
    scale: float,
    n: int = 3000,
) -> np.ndarray:
    """Quintic (minimum-jerk) Hermite curve matching position, tangent and curvature."""
    u = np.linspace(0.0, 1.0, n)[:, None]
    L = scale
    h0 = 1 - 10 * u**3 + 15 * u**4 - 6 * u**5
    h1 = u - 6 * u**3 + 8 * u**4 - 3 * u**5
    h2 = 0.5 * (u**2 - 3 * u**3 + 3 * u**4 - u**5)
    h3 = 10 * u**3 - 15 * u**4 + 6 * u**5
    h4 = -4 * u**3 + 7 * u**4 - 3 * u**5
    h5 = 0.5 * (u**3 - 2 * u**4 + u**5)
    return h0 * p0 + h1 * (L * t0) + h2 * (L * L * k0) + h3 * p1 + h4 * (L * t1) + h5 * (L * L * k1)


def lead_out(p0: np.ndarray, t0: np.ndarray, k0: np.ndarray, length: float = 0.10) -> np.ndarray:
    """A straight-ish 0.1 m lead-out continuing the last loop with fading curvature."""
    p1 = p0 + length * t0 + 0.3 * length**2 * k0
    t1 = (p1 - p0) / np.linalg.norm(p1 - p0)
    return hermite_blend(p0, t0, k0, p1, t1, np.zeros(3), length, n=800)


def _via_blend(p: np.ndarray, q: np.ndarray, via: tuple, via_dir: tuple) -> np.ndarray:
    """Two minimum-jerk blends from the end of piece p through a via point to the start of q."""
    pa, ta, ka = end_geometry(p, True)
    pb, tb, kb = end_geometry(q, False)
    v = np.array(via, dtype=float)
    tv = np.array(via_dir, dtype=float)
    tv /= np.linalg.norm(tv)
    h1 = hermite_blend(pa, ta, ka, v, tv, np.zeros(3), float(np.linalg.norm(v - pa)))
    h2 = hermite_blend(v, tv, np.zeros(3), pb, tb, kb, float(np.linalg.norm(pb - v)))
    return np.concatenate((h1, h2[1:]))


def intended_path() -> np.ndarray:
    """The intended (tremor-free) path, densely sampled [m], shape (K, 3)."""
    a, b, c = loop_a(), loop_b(), loop_c()
    ab = _via_blend(a, b, VIA_AB, VIA_AB_DIR)  # lift towards z ~ -0.05 and over to rod B
    bc = _via_blend(b, c, VIA_BC, VIA_BC_DIR)  # down towards rod C
    pc1, tc1, kc1 = end_geometry(c, True)
    out = lead_out(pc1, tc1, kc1, LEAD_OUT_M)
    return np.concatenate((a, ab[1:], b[1:], bc[1:], c[1:], out[1:]))


def _band_noise(
    rng: np.random.Generator, n: int, band: tuple[float, float] | float, rms: float
) -> np.ndarray:
    w = rng.normal(size=(n + 2000, 3))
    if isinstance(band, tuple):
        sos = butter(2, band, btype="bandpass", fs=FS_HZ, output="sos")
    else:
        sos = butter(2, band, btype="low", fs=FS_HZ, output="sos")
    x = sosfiltfilt(sos, w, axis=0)[1000:-1000]
    return x * (rms / np.sqrt(np.mean(np.sum(x * x, axis=1)) / 3.0))


def generate(seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """Simulated recording: times [s] (K,) and positions [m] (K, 3)."""
    rng = np.random.default_rng(seed)
    path = intended_path()
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    S = float(s[-1])
    geo = CubicSpline(s, path, axis=0)
    kappa = np.linalg.norm(geo(s, 2), axis=1)
    # two-thirds power law: v ~ kappa^(-1/3), relative to a loop of radius LOOP_R
    v = SPEED_M_S * np.clip((kappa * LOOP_R + 1e-3) ** (-1.0 / 3.0), 0.8, 1.35)
    f1, f2 = rng.uniform(0.04, 0.08), rng.uniform(0.1, 0.2)
    ph1, ph2 = rng.uniform(0, 2 * math.pi, 2)
    v *= (
        1.0
        + 0.06 * np.sin(2 * math.pi * f1 * s / SPEED_M_S + ph1)
        + 0.04 * np.sin(2 * math.pi * f2 * s / SPEED_M_S + ph2)
    )
    v *= np.mean(1.0 / v) * SPEED_M_S  # mean pace (length / time) stays SPEED_M_S
    tau = np.concatenate(([0.0], np.cumsum(np.diff(s) * 2.0 / (v[1:] + v[:-1]))))
    T_nom = float(tau[-1])
    T_move = T_nom + RAMP_S  # each min-jerk ramp loses RAMP_S / 2 of nominal time
    dt = 1.0 / FS_HZ
    t_move = np.arange(0.0, T_move + dt / 2, dt)
    ramp = _smoothstep5(t_move / RAMP_S) * _smoothstep5((T_move - t_move) / RAMP_S)
    tau_t = np.concatenate(([0.0], np.cumsum(0.5 * (ramp[1:] + ramp[:-1]) * dt)))
    tau_t *= T_nom / tau_t[-1]
    s_t = np.interp(tau_t, tau, s)
    n0, n1 = int(round(PAUSE_START_S * FS_HZ)), int(round(PAUSE_END_S * FS_HZ))
    s_all = np.concatenate((np.zeros(n0), s_t, np.full(n1, S)))
    t = np.arange(s_all.size) * dt
    pos = geo(s_all)
    pos += _band_noise(rng, t.size, TREMOR_BAND_HZ, TREMOR_RMS_M / math.sqrt(3.0))
    pos += _band_noise(rng, t.size, DRIFT_CUTOFF_HZ, DRIFT_RMS_M)
    return t, np.round(pos, 6)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).with_name("three_rods_teach.csv")
    )
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(argv)
    t, pos = generate(args.seed)
    lines = [
        "# Simulated hand-guided teach-in around the three rods (docs/architecture.md).",
        f"# Generated by generate_three_rods_teach.py, seed {args.seed}; base frame at the "
        "shoulder; t [s], x y z [m].",
        "t,x,y,z",
    ]
    lines += [f"{ti:.2f},{x:.6f},{y:.6f},{z:.6f}" for ti, (x, y, z) in zip(t, pos, strict=True)]
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}: {t.size} samples, {t[-1]:.2f} s")


if __name__ == "__main__":
    main()
