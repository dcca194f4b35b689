"""Typed results: what an analysis, a generation of the GA and a finished run compute.

Every result is a frozen pydantic model whose JSON (``model.model_dump(mode="json")``) is what
the service stores and serves, ``slipevo analyze -o`` and ``slipevo evolve --out`` write and the
figures (:mod:`worker.plots`) draw. The worker builds them, the service parses what it stored
with :data:`ANALYSIS_RESULT` and documents them in its OpenAPI schema.

- :data:`AnalysisResult`: the result of one analysis, a union discriminated by ``kind``
  (:class:`StabilityMapResult`, :class:`StepSweepResult`, :class:`AblationResult`,
  :class:`TrajectoryResult`; the kinds are described in :mod:`worker.analyses`).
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

from enum import StrEnum
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    TypeAdapter,
    field_serializer,
)

import sim
from sim.genome import N_GENES
from sim.params import RecoveryUnit
from sim.settings import omit_defaults
from worker.fitness import Fitness

#: A per-start map of flags, A × K.
BoolMap = list[list[bool]]
#: A per-start map of numbers, A × K.
FloatMap = list[list[float]]
#: Ten genes (SPEC §3).
Genes = Annotated[list[float], Field(min_length=N_GENES, max_length=N_GENES)]


class AnalysisKind(StrEnum):
    """What an analysis computes (see :mod:`worker.analyses`)."""

    STABILITY_MAP = "stability_map"
    STEP_SWEEP = "step_sweep"
    ABLATION = "ablation"
    TRAJECTORY = "trajectory"


class Result(BaseModel):
    """What every result model shares: frozen (fields it does not name are ignored, so that a
    reader keeps working when a writer adds fields)."""

    model_config = ConfigDict(frozen=True)


class GridValues(Result):
    """The values of a start grid's two axes."""

    angles: list[float] = Field(description="start angles of attack, deg (A values)")
    stiffness: list[float] = Field(description="start leg stiffnesses, N/m (K values)")


class AnalysisResultBase(Result):
    """The fields of every analysis result: which analysis of which rule set, and how."""

    kind: AnalysisKind
    mode: sim.Mode
    genome: Genes | None = Field(description="the rule set's genes; null: the non-adapting model")
    rendering: str = Field(description="the rule set in words")
    recovery_unit: RecoveryUnit
    recovery_cap: float = Field(description="the recovery of a failed start: t_max or episodes")
    grid: GridValues
    scenario: sim.Scenario

    # No return annotation: pydantic then documents the scenario's fields (not "any").
    @field_serializer("scenario", mode="wrap")
    def _scenario(self, value: sim.Scenario, handler: SerializerFunctionWrapHandler):  # type: ignore[no-untyped-def]
        # the settings' own JSON form: no step_heights unless a terrain set (as before them)
        return omit_defaults(value, handler(value))


class StabilityMapResult(AnalysisResultBase):
    """Per start: success, recovery, final α and k; the non-adapting model on the same grid."""

    kind: Literal[AnalysisKind.STABILITY_MAP]
    success: BoolMap
    recovery: FloatMap
    success_rate: float = Field(description="%")
    mean_recovery: float
    final_alpha: FloatMap = Field(description="deg")
    final_k: FloatMap = Field(description="N/m")
    baseline_success: BoolMap = Field(description="the non-adapting model's success (the J)")
    baseline_success_rate: float = Field(description="%")
    baseline_mean_recovery: float


class StepSweepResult(AnalysisResultBase):
    """Per step height (at ``step_time``): the rule set's and the non-adapting model's figures."""

    kind: Literal[AnalysisKind.STEP_SWEEP]
    step_heights: list[float] = Field(description="m, negative = down")
    step_time: float = Field(description="s")
    success_rate: list[float] = Field(description="% per step height")
    mean_recovery: list[float]
    baseline_success_rate: list[float] = Field(description="% per step height")
    baseline_mean_recovery: list[float]


class AblationVariant(Result):
    """The rule set with only some of its halves (``adapt``) over the grid."""

    adapt: sim.Adapt
    success: BoolMap
    recovery: FloatMap
    success_rate: float = Field(description="%")
    mean_recovery: float


class AblationResult(AnalysisResultBase):
    """One variant per ``adapt``: both halves, angle only, stiffness only, none."""

    kind: Literal[AnalysisKind.ABLATION]
    variants: list[AblationVariant]


class TrajectoryRun(Result):
    """One traced start: the apex series, the body path (both thinned evenly when long) and the
    run's figures."""

    start: tuple[float, float] = Field(description="[angle deg, stiffness N/m]")
    apex_t: list[float] = Field(description="s, per apex")
    alpha: list[float] = Field(description="deg, in force after each apex's update")
    k: list[float] = Field(description="N/m, in force after each apex's update")
    episode: list[int] = Field(description="the episode of each apex (1 online)")
    path_t: list[float] = Field(description="s, per body path point")
    path_x: list[float] = Field(description="m")
    path_y: list[float] = Field(description="m")
    path_episode: list[int]
    thinned: bool = Field(description="whether the series were thinned")
    success: bool
    recovery: float
    final_alpha: float = Field(description="deg")
    final_k: float = Field(description="N/m")
    distance: float = Field(description="m")


class TrajectoryResult(AnalysisResultBase):
    """Traced starts over the non-adapting model's flat-ground map."""

    kind: Literal[AnalysisKind.TRAJECTORY]
    runs: list[TrajectoryRun]
    baseline_success: BoolMap = Field(description="the non-adapting model's success (flat)")


#: The result of one analysis, by its ``kind``.
AnalysisResult = Annotated[
    StabilityMapResult | StepSweepResult | AblationResult | TrajectoryResult,
    Field(discriminator="kind"),
]
#: Parses and dumps :data:`AnalysisResult` (e.g. ``ANALYSIS_RESULT.validate_python(stored)``).
ANALYSIS_RESULT: TypeAdapter[AnalysisResult] = TypeAdapter(AnalysisResult)


def analysis_result(data: Any) -> AnalysisResult:
    """``data`` (a stored or written result, or a model) as its typed result; pydantic's
    ValidationError (a ValueError) when it is not one."""
    return ANALYSIS_RESULT.validate_python(data)


class TerrainFigures(Result):
    """A rule set's figures on one terrain: the ground at ``step_height`` from the scenario's
    step_time on."""

    step_height: float = Field(description="m, negative = down")
    success_rate: float = Field(description="% of the starts on this terrain")
    mean_recovery: float = Field(description="over the starts on this terrain")


#: Per-terrain figures, one per terrain in the scenario's order.
Terrains = list[TerrainFigures]


def terrain_figures(
    step_heights: tuple[float, ...], success_rate: np.ndarray, mean_recovery: np.ndarray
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
    return terrain_figures(scenario.terrains, np.array([success_rate]), np.array([mean_recovery]))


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
