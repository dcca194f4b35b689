"""Schemas of the jobs resource: ``JobCreate`` (with its limits), ``QueuedPublic`` (the fields
an analysis shares), ``JobPublic``, ``JobsPublic``,
``GenerationPublic``, ``GenerationsPublic`` and ``BestPublic``.

The limits keep a request within the model's meaning, in SPEC's terms: dt from 1e-5 s (SPEC's
1 ms agrees with 0.1 ms; smaller steps only add rounding and cost) to 0.01 s; t_max and
step_time up to 1,000 s (10 × SPEC's 100 s); up to 200 values per grid axis (5 × SPEC's 40);
population 4 to 500 (10 × SPEC's 50); 1 to 1,000 generations (10 × SPEC's 100). Within them,
the work budget (:mod:`worker.budget`) bounds what one request may cost."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Self

from pydantic import BaseModel, Field, model_validator

import sim
from service.records import AttemptOutcome, JobStatus
from service.schemas.common import STRICT, Float, Int, Line
from worker.budget import Budget
from worker.fitness import Criterion
from worker.results import BestRuleSet, GenerationStats
from worker.settings import MIN_POPULATION, EvolutionSettings

MAX_AXIS_COUNT = 200
MAX_POPULATION = 500
MAX_GENERATIONS = 1000
MAX_T_MAX = 1000.0
MIN_DT = 1e-5
MAX_DT = 0.01
MAX_STIFFNESS = 1e7
MAX_PRIORITY = 1000
MAX_NAME = 200

_DEFAULT_GRID = sim.Grid()
_DEFAULT_SCENARIO = sim.Scenario()


class AxisIn(BaseModel):
    """``count`` values equally spaced from ``min`` to ``max`` inclusive."""

    model_config = STRICT

    min: Float
    max: Float
    count: Int = Field(ge=1, le=MAX_AXIS_COUNT)

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if self.count > 1 and not self.max > self.min:
            raise ValueError("max must exceed min when count > 1")
        return self


class AngleAxisIn(AxisIn):
    """Start angles of attack, degrees from the horizontal, in (0, 90]."""

    min: Float = Field(default=_DEFAULT_GRID.angles.min, gt=0, le=90)
    max: Float = Field(default=_DEFAULT_GRID.angles.max, gt=0, le=90)
    count: Int = Field(default=_DEFAULT_GRID.angles.count, ge=1, le=MAX_AXIS_COUNT)


class StiffnessAxisIn(AxisIn):
    """Start leg stiffnesses, N/m, in (0, 10⁷]."""

    min: Float = Field(default=_DEFAULT_GRID.stiffness.min, gt=0, le=MAX_STIFFNESS)
    max: Float = Field(default=_DEFAULT_GRID.stiffness.max, gt=0, le=MAX_STIFFNESS)
    count: Int = Field(default=_DEFAULT_GRID.stiffness.count, ge=1, le=MAX_AXIS_COUNT)


class GridIn(BaseModel):
    """The start grid (SPEC §2); SPEC's 40 × 40 by default."""

    model_config = STRICT

    angles: AngleAxisIn = Field(default_factory=AngleAxisIn)
    stiffness: StiffnessAxisIn = Field(default_factory=StiffnessAxisIn)

    def to_grid(self) -> sim.Grid:
        return sim.Grid(
            angles=sim.Axis(self.angles.min, self.angles.max, self.angles.count),
            stiffness=sim.Axis(self.stiffness.min, self.stiffness.max, self.stiffness.count),
        )


class ScenarioIn(BaseModel):
    """Time limit, integrator step and terrain step (SPEC §1); SPEC's values by default."""

    model_config = STRICT

    t_max: Float = Field(default=_DEFAULT_SCENARIO.t_max, gt=0, le=MAX_T_MAX, description="s")
    dt: Float = Field(
        default=_DEFAULT_SCENARIO.dt, ge=MIN_DT, le=MAX_DT, description="s, the RK4 step"
    )
    step_height: Float = Field(default=_DEFAULT_SCENARIO.step_height, ge=-100, le=100)
    step_time: Float = Field(default=_DEFAULT_SCENARIO.step_time, ge=0, le=MAX_T_MAX)

    def to_scenario(self) -> sim.Scenario:
        return sim.Scenario(
            t_max=self.t_max, dt=self.dt, step_height=self.step_height, step_time=self.step_time
        )


class JobCreate(BaseModel):
    """A request to evolve rule sets (SPEC §5)."""

    model_config = STRICT

    mode: sim.Mode
    criterion: Criterion
    generations: Int = Field(ge=1, le=MAX_GENERATIONS)
    population: Int = Field(default=50, ge=MIN_POPULATION, le=MAX_POPULATION)
    seed: Int = Field(default=0, ge=0, le=2**63 - 1)
    priority: Int = Field(default=0, ge=-MAX_PRIORITY, le=MAX_PRIORITY)
    name: Line | None = Field(default=None, max_length=MAX_NAME)
    grid: GridIn = Field(default_factory=GridIn)
    scenario: ScenarioIn = Field(default_factory=ScenarioIn)

    def to_settings(self) -> EvolutionSettings:
        return EvolutionSettings(
            mode=self.mode,
            criterion=self.criterion,
            generations=self.generations,
            population=self.population,
            seed=self.seed,
            grid=self.grid.to_grid(),
            scenario=self.scenario.to_scenario(),
        )


class AttemptPublic(BaseModel):
    number: int
    worker_id: str
    outcome: AttemptOutcome
    started_at: datetime
    ended_at: datetime | None
    start_generation: int
    end_generation: int | None
    error: str | None


class ProgressPublic(BaseModel):
    generation: int = Field(description="generations evaluated and recorded so far")
    total: int = Field(description="generations the job evaluates in all")


class BestSoFarPublic(BaseModel):
    genome: list[float]
    success_rate: float
    mean_recovery: float
    generation: int


class BudgetPublic(BaseModel):
    """The upper bound of a job's work (:mod:`worker.budget`), from its settings."""

    lanes: int = Field(description="runs of one rule set from one start, in all")
    steps_per_lane: int = Field(description="the most RK4 steps of dt one lane takes")
    lane_steps: int = Field(description="lanes × steps_per_lane; SLIPEVO_MAX_LANE_STEPS bounds it")
    lanes_per_call: int = Field(description="the most lanes one kernel call holds")
    bytes_per_call: int = Field(description="estimated peak memory of one kernel call, bytes")

    @classmethod
    def of(cls, budget: Budget) -> BudgetPublic:
        """The public form of ``budget`` (its fields and properties of the same names)."""
        return cls.model_validate(budget, from_attributes=True)


class QueuedPublic(BaseModel):
    """What every queued thing has (evolution jobs and analyses): identity, status, times and
    the work budget."""

    id: str
    name: str | None
    status: JobStatus
    error: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime
    attempts: list[AttemptPublic]
    budget: BudgetPublic


class JobPublic(QueuedPublic):
    priority: int
    mode: sim.Mode
    criterion: Criterion
    progress: ProgressPublic
    best: BestSoFarPublic | None
    settings: dict[str, Any]
    cancel_requested: bool


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int = Field(description="jobs that match the filters, on all pages")
    offset: int
    limit: int


class GenerationPublic(GenerationStats):
    """One recorded generation: its statistics (:class:`worker.results.GenerationStats`), the
    attempt that recorded it and when."""

    attempt: int
    created_at: datetime


class GenerationsPublic(BaseModel):
    job_id: str
    data: list[GenerationPublic]
    count: int


class BestPublic(BestRuleSet):
    """The best rule set of a job (``worker.run.best_record``, as ``slipevo evolve --out``)."""

    job_id: str
    status: JobStatus
