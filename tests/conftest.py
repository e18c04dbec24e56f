"""Pytest fixtures shared by all tests."""

from __future__ import annotations

import os

# MuJoCo picks its GL backend at first import: headless EGL for the offscreen renders.
if not os.environ.get("MUJOCO_GL"):
    os.environ["MUJOCO_GL"] = "egl"

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# No per-example deadline: tests assert function, never speed (benchmarks/ measures that), and a
# stall of a loaded machine or a first-call compilation would fail a property test on time alone.
# CI runs the property tests deterministically (same examples every run), so that a landing
# is never decided by a random draw; locally they explore new examples each run.
settings.register_profile("local", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "local")

SEED = 20181101  # the thesis was submitted in November 2018


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator: every test run draws the same numbers."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="module")
def shipped_path():
    """The spline of the shipped three-rod scenario (one per test module)."""
    from ropewind.sim.scenario import default_scenario
    from ropewind.sim.setup import build_path

    return build_path(default_scenario())
