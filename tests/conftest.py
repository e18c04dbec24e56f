"""Pytest fixtures shared by all tests."""

from __future__ import annotations

import numpy as np
import pytest

SEED = 20181101  # the thesis was submitted in November 2018


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator: every test run draws the same numbers."""
    return np.random.default_rng(SEED)
