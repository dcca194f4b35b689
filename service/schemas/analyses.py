"""Schemas of the analyses resource: ``AnalysisCreate``, ``AnalysisPublic``, ``AnalysesPublic``.

An analysis studies one rule set: ``genome`` (ten numbers), ``job_id`` (that job's best rule
set; mode, grid and scenario default to the job's) or ``non_adapting`` (the model without
adaptation) — exactly one of the three.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal, Self

from pydantic import BaseModel, BeforeValidator, Field, StrictBool, field_validator, model_validator

import sim
from service.schemas.common import STRICT, Float, Int, Line, json_number
from service.schemas.jobs import MAX_NAME, MAX_PRIORITY, GridIn, QueuedPublic, ScenarioIn
from sim import genome as gn
from worker.analyses import MAX_STARTS, MAX_STEP_HEIGHTS, AnalysisKind
from worker.results import AnalysisResult

#: A binary gene (direction, rise and fall mode): 0 or 1.
Binary = Annotated[Literal[0, 1], BeforeValidator(json_number)]
#: A real gene (rise and fall amount).
Amount = Annotated[Float, Field(ge=gn.AMOUNT_MIN, le=gn.AMOUNT_MAX)]
if TYPE_CHECKING:
    Genome = tuple[float, ...]
else:  # the ten genes of SPEC §3, each with its own values, so that the schema states them
    Genome = tuple[tuple(Binary if i in gn.BINARY_GENES else Amount for i in range(gn.N_GENES))]


class AnalysisCreate(BaseModel):
    """A request to analyse one rule set (see :mod:`worker.analyses` for the kinds)."""

    model_config = STRICT

    kind: AnalysisKind
    genome: Genome | None = Field(default=None, description="the rule set's ten genes (SPEC §3)")
    job_id: Line | None = Field(
        default=None, max_length=MAX_NAME, description="analyse this job's best rule set"
    )
    non_adapting: StrictBool = Field(default=False, description="analyse the non-adapting model")
    mode: sim.Mode | None = Field(default=None, description="required with genome/non_adapting")
    grid: GridIn | None = Field(default=None, description="default: the job's, else SPEC's")
    scenario: ScenarioIn | None = Field(default=None, description="default: the job's, else SPEC's")
    step_heights: list[Float] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_STEP_HEIGHTS,
        description="step_sweep: step heights in m (negative: down) at scenario.step_time",
    )
    starts: list[tuple[Float, Float]] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_STARTS,
        description="trajectory: starts as [angle in degrees, stiffness in N/m]",
    )
    priority: Int = Field(default=0, ge=-MAX_PRIORITY, le=MAX_PRIORITY)
    name: Line | None = Field(default=None, max_length=MAX_NAME)

    @field_validator("step_heights")
    @classmethod
    def _bounded_heights(cls, heights: list[float] | None) -> list[float] | None:
        if heights is not None and not all(-100 <= h <= 100 for h in heights):
            raise ValueError("step heights must be within ±100 m")
        return heights

    @model_validator(mode="after")
    def _one_rule_set(self) -> Self:
        given = [self.genome is not None, self.job_id is not None, self.non_adapting]
        if sum(given) != 1:
            raise ValueError("give exactly one of genome, job_id and non_adapting: true")
        if self.job_id is None and self.mode is None:
            raise ValueError("mode is required unless job_id is given")
        if (self.kind == AnalysisKind.STEP_SWEEP) != (self.step_heights is not None):
            raise ValueError("step_heights is required for step_sweep and only for it")
        if (self.kind == AnalysisKind.TRAJECTORY) != (self.starts is not None):
            raise ValueError("starts is required for trajectory and only for it")
        return self


class AnalysisSummary(QueuedPublic):
    """An analysis without its result (the list's rows)."""

    kind: AnalysisKind
    mode: sim.Mode
    genome: list[float] | None = Field(description="null: the non-adapting model")
    rendering: str
    spec: dict[str, Any] = Field(description="worker.analyses.AnalysisSpec.to_dict()")


class AnalysisPublic(AnalysisSummary):
    """An analysis; ``result`` once it has succeeded (the fields of its kind, see
    :mod:`worker.results`)."""

    result: AnalysisResult | None = Field(description="null until the analysis has succeeded")


class AnalysesPublic(BaseModel):
    data: list[AnalysisSummary]
    count: int = Field(description="analyses that match the filters, on all pages")
    offset: int
    limit: int
