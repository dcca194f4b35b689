"""The settings of one evolution run (SPEC §5) and their JSON-ready form."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import sim
from worker.fitness import Criterion

MIN_POPULATION = 4  # the smallest population for which every part of a generation is non-empty


@dataclass(frozen=True)
class EvolutionSettings:
    """Everything that determines a run's results; the same settings give the same results.

    mode: when the rule sets learn (offline / online); criterion: what is optimised;
    generations: the number of populations evaluated (generation 0 is the random initial
    population, so the last one is ``generations - 1``); population: genomes per generation;
    seed: seeds ``numpy.random.default_rng`` (PCG64), the run's only source of randomness;
    grid, scenario, adapt, body, rules: passed to the simulation (SPEC §1–§4).
    """

    mode: sim.Mode = sim.Mode.ONLINE
    criterion: Criterion = Criterion.SUCCESS_RATE
    generations: int = 100
    population: int = 50
    seed: int = 0
    grid: sim.Grid = field(default_factory=sim.Grid)
    scenario: sim.Scenario = field(default_factory=sim.Scenario)
    adapt: sim.Adapt = sim.Adapt.BOTH
    body: sim.Body = field(default_factory=sim.Body)
    rules: sim.Rules = field(default_factory=sim.Rules)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", sim.Mode(self.mode))
        object.__setattr__(self, "criterion", Criterion(self.criterion))
        object.__setattr__(self, "adapt", sim.Adapt(self.adapt))
        if self.generations < 0:
            raise ValueError(f"generations must be >= 0, got {self.generations}")
        if self.population < MIN_POPULATION:
            raise ValueError(f"population must be >= {MIN_POPULATION}, got {self.population}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")

    def problem(self) -> sim.Problem:
        """The simulation problem of these settings."""
        return sim.make_problem(
            self.mode, scenario=self.scenario, adapt=self.adapt, body=self.body, rules=self.rules
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (enums as their strings, nested settings as dicts)."""
        data = asdict(self)
        for key in ("mode", "criterion", "adapt"):
            data[key] = str(data[key])
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EvolutionSettings:
        """The inverse of :meth:`to_dict`; missing keys take their defaults."""
        data = dict(data)
        if "grid" in data:
            data["grid"] = grid_from_dict(data["grid"])
        for key, kind in (("scenario", sim.Scenario), ("body", sim.Body), ("rules", sim.Rules)):
            if key in data:
                data[key] = kind(**data[key])
        return cls(**data)


def grid_from_dict(data: dict[str, Any]) -> sim.Grid:
    """A grid from ``asdict(grid)``: ``{"angles": {min, max, count}, "stiffness": {…}}``."""
    return sim.Grid(angles=sim.Axis(**data["angles"]), stiffness=sim.Axis(**data["stiffness"]))
