"""Shared settings for the evolution-engine tests: small grids and short runs."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import sim
from worker.settings import EvolutionSettings

#: 4 × 4 starts around the region where rule sets differ most (both modes discriminate here).
SMALL_GRID = sim.Grid(
    angles=sim.Axis(60.0, 80.0, 4), stiffness=sim.Axis(10_000.0, 40_000.0, 4)
)  # fmt: skip


@pytest.fixture
def small_grid() -> sim.Grid:
    """SMALL_GRID: 16 starts."""
    return SMALL_GRID


@pytest.fixture
def small_settings() -> Callable[..., EvolutionSettings]:
    """A factory of quick settings: SMALL_GRID, t_max 5 s, 10 genomes, 3 generations, online."""

    def make(**overrides: Any) -> EvolutionSettings:
        values: dict[str, Any] = {
            "mode": "online",
            "criterion": "success_rate",
            "generations": 3,
            "population": 10,
            "seed": 7,
            "grid": SMALL_GRID,
            "scenario": sim.Scenario(t_max=5.0),
            "rules": sim.Rules(max_episodes=10),
        }
        values.update(overrides)
        return EvolutionSettings(**values)

    return make


@pytest.fixture
def genomes() -> np.ndarray:
    """Eight fixed valid genomes, shape (8, 10), including a duplicate pair (rows 2 and 5)."""
    rng = np.random.default_rng(12345)
    out = np.empty((8, 10))
    out[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, size=(8, 6))
    out[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, size=(8, 4))
    out[5] = out[2]
    return out
