"""Shared settings for the evolution-engine tests: small grids and short runs."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from small import SMALL_GRID
from small import small_settings as small

import sim
from worker.settings import EvolutionSettings


@pytest.fixture
def small_grid() -> sim.Grid:
    """SMALL_GRID (tests/helpers/small.py): 16 starts."""
    return SMALL_GRID


@pytest.fixture
def small_settings() -> Callable[..., EvolutionSettings]:
    """A factory of the shared quick settings (tests/helpers/small.py) with overrides."""
    return small


@pytest.fixture
def genomes() -> np.ndarray:
    """Eight fixed valid genomes, shape (8, 10), including a duplicate pair (rows 2 and 5)."""
    rng = np.random.default_rng(12345)
    out = np.empty((8, 10))
    out[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, size=(8, 6))
    out[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, size=(8, 4))
    out[5] = out[2]
    return out
