"""The small problems the tests share: a 4 × 4 and a 3 × 3 grid, quick evolution settings, and
offline evolutions whose generations take a while (to kill or cancel a job inside one)."""

from __future__ import annotations

from typing import Any

import sim
from worker.settings import EvolutionSettings

#: 4 × 4 starts around the region where rule sets differ most (both modes discriminate here).
SMALL_GRID = sim.Grid(angles=sim.Axis(60.0, 80.0, 4), stiffness=sim.Axis(10_000.0, 40_000.0, 4))
#: 3 × 3 starts in the same region, for tests that run many evaluations (CLI, reproduction).
TINY_GRID = sim.Grid(angles=sim.Axis(60.0, 80.0, 3), stiffness=sim.Axis(10_000.0, 40_000.0, 3))

#: Quick evolution settings: SMALL_GRID, t_max 5 s, at most 10 offline episodes, 10 genomes,
#: 3 generations, online, seed 7.
SMALL_SETTINGS: dict[str, Any] = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 3,
    "population": 10,
    "seed": 7,
    "grid": SMALL_GRID,
    "scenario": sim.Scenario(t_max=5.0),
    "rules": sim.Rules(max_episodes=10),
}


def small_settings(**overrides: Any) -> EvolutionSettings:
    """:data:`SMALL_SETTINGS` with ``overrides``."""
    return EvolutionSettings(**{**SMALL_SETTINGS, **overrides})


def slow_offline(*, seed: int, population: int, starts: int, generations: int) -> EvolutionSettings:
    """Offline evolution settings whose generations take long: ``starts`` × ``starts`` starts
    over SPEC's whole grid ranges (most lanes run many episodes of t_max 100 s)."""
    return EvolutionSettings(
        mode=sim.Mode.OFFLINE,
        criterion="success_rate",
        generations=generations,
        population=population,
        seed=seed,
        grid=sim.Grid(
            angles=sim.Axis(20.0, 90.0, starts), stiffness=sim.Axis(2_000.0, 80_000.0, starts)
        ),
        scenario=sim.Scenario(t_max=100.0),
    )
