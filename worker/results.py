"""Typed results: what an analysis, a generation of the GA and a finished run compute.

Every result is a frozen pydantic model whose JSON (``model.model_dump(mode="json")``) is what
the service stores and serves, ``slipevo analyze -o`` and ``slipevo evolve --out`` write and the
figures (:mod:`worker.plots`) draw. The worker builds them, the service parses what it stored
(an analysis's with :func:`worker.analyses.analysis_result`) and documents them in its OpenAPI
schema.

- :data:`worker.analyses.AnalysisResult`: the result of one analysis, a union discriminated by
  ``kind`` (each kind's result model is declared in its module, :mod:`worker.analyses`).
- :class:`GenerationStats`: the figures of one evaluated generation (a run's ``history``).
- :class:`BestRuleSet`: the best rule set of a run.
- :class:`TerrainFigures`: a rule set's figures on one terrain of a run's terrain set (the
  ``terrains`` of the two above: one entry per step height, one for a single-terrain run).

Units: angles in degrees, stiffness in N/m, lengths in metres, times in seconds, success rates in
percent of the starts, recoveries in the result's ``recovery_unit`` (``seconds`` online,
``episodes`` offline; a failed start counts at ``recovery_cap``). Per-start arrays are nested
lists of shape A × K: row i is ``grid.angles[i]``, column j ``grid.stiffness[j]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
)

import sim
from sim.genome import N_GENES
from sim.params import RecoveryUnit

if TYPE_CHECKING:
    import numpy as np

    from worker.fitness import Fitness

#: A per-start map of flags, A × K.
BoolMap = list[list[bool]]
#: A per-start map of numbers, A × K.
FloatMap = list[list[float]]
#: Ten genes (SPEC §3).
Genes = Annotated[list[float], Field(min_length=N_GENES, max_length=N_GENES)]


class Result(BaseModel):
    """What every result model shares: frozen (fields it does not name are ignored, so that a
    reader keeps working when a writer adds fields); its validator and serializer are built
    when first used (the client imports every result model and parses a few)."""

    model_config = ConfigDict(frozen=True, defer_build=True)


class TerrainFigures(Result):
    """A rule set's figures on one terrain: the ground at ``step_height`` from the scenario's
    step_time on."""

    step_height: float = Field(description="m, negative = down")
    success_rate: float = Field(description="% of the starts on this terrain")
    mean_recovery: float = Field(description="over the starts on this terrain")


#: Per-terrain figures, one per terrain in the scenario's order.
Terrains = list[TerrainFigures]


def terrain_figures(
    step_heights: tuple[float, ...],
    success_rate: np.ndarray | Sequence[float],
    mean_recovery: np.ndarray | Sequence[float],
) -> Terrains:
    """One :class:`TerrainFigures` per step height (m) from figures of shape (T,)."""
    if not len(step_heights) == len(success_rate) == len(mean_recovery):
        raise ValueError(
            f"{len(step_heights)} terrains but {len(success_rate)} per-terrain figures"
        )
    return [
        TerrainFigures(step_height=h, success_rate=float(s), mean_recovery=float(r))
        for h, s, r in zip(step_heights, success_rate, mean_recovery, strict=True)
    ]


def single_terrain(scenario: sim.Scenario, success_rate: float, mean_recovery: float) -> Terrains:
    """The per-terrain figures of a single-terrain run from its two figures (what a record from
    before terrain sets, without per-terrain figures, reads as: its one terrain's figures are
    the run's). A terrain set's records always carry their own."""
    if scenario.is_terrain_set:
        raise ValueError("a terrain set's per-terrain figures cannot be derived")
    return terrain_figures(scenario.terrains, [success_rate], [mean_recovery])


class GenerationStats(Result):
    """Summary of one evaluated generation.

    best_*: the generation's best genome under the run's criterion and its two figures;
    mean_* and median_*: over the generation's genomes. Success rates in percent, recoveries in
    episodes (offline) or seconds (online). terrains: the best genome's figures per terrain
    (None in a record from before terrain sets: a single terrain, see :func:`single_terrain`).
    """

    generation: int = Field(description="0 for the first generation")
    best_genome: Genes
    best_success_rate: float
    best_mean_recovery: float
    mean_success_rate: float
    median_success_rate: float
    mean_mean_recovery: float
    median_mean_recovery: float
    terrains: Terrains | None = Field(
        default=None, description="the best's figures per step height of the terrain set"
    )

    @classmethod
    def of(
        cls,
        generation: int,
        genomes: np.ndarray,
        fitness: Fitness,
        best: int,
        step_heights: tuple[float, ...] | None = None,
    ) -> GenerationStats:
        """The summary of ``genomes`` (n, 10) with ``fitness``; ``best`` is the best's index;
        ``step_heights``: the scenario's terrains (m), None to record no per-terrain figures."""
        import numpy as np

        per_success, per_recovery = fitness.per_terrain()
        terrains = (
            None
            if step_heights is None
            else terrain_figures(step_heights, per_success[best], per_recovery[best])
        )
        return cls(
            generation=generation,
            best_genome=np.asarray(genomes[best], dtype=np.float64).tolist(),
            best_success_rate=float(fitness.success_rate[best]),
            best_mean_recovery=float(fitness.mean_recovery[best]),
            mean_success_rate=float(np.mean(fitness.success_rate)),
            median_success_rate=float(np.median(fitness.success_rate)),
            mean_mean_recovery=float(np.mean(fitness.mean_recovery)),
            median_mean_recovery=float(np.median(fitness.mean_recovery)),
            terrains=terrains,
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form (without ``terrains`` when there are none, as before terrain
        sets)."""
        data = self.model_dump(mode="json")
        if data["terrains"] is None:
            del data["terrains"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GenerationStats:
        """The inverse of :meth:`to_dict`."""
        return cls.model_validate(data)


class BestRuleSet(Result):
    """The best rule set of a run (``slipevo evolve --out``, ``GET /v1/jobs/{id}/best``)."""

    genome: Genes
    rendering: str = Field(description="the rule set in words")
    success_rate: float = Field(description="%")
    mean_recovery: float
    recovery_unit: RecoveryUnit
    generation: int = Field(description="the generation that first evaluated it")
    generations_evaluated: int
    settings: dict[str, Any] = Field(description="the run's settings")
    terrains: Terrains = Field(
        default_factory=list,
        description="its figures per step height of the run's terrain set (one entry for a "
        "single terrain; none in a record from before terrain sets); success_rate and "
        "mean_recovery are their aggregate",
    )
