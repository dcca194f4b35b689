"""Schemas of the jobs resource: ``JobCreate`` (with its limits), ``QueuedPublic`` (the fields
an analysis shares), ``JobPublic``, ``JobsPublic``,
``GenerationPublic``, ``GenerationsPublic`` and ``BestPublic``. The choices ``BestFormat`` (of
``GET /jobs/{id}/best``) and ``JobPlot`` (the figures of ``GET /jobs/{id}/plots/{name}``) are
declared in :mod:`service.choices`.

``JobCreate``, ``GridIn``, ``ScenarioIn``, ``BodyIn`` and ``RulesIn`` are derived from the
settings dataclasses (:class:`worker.settings.EvolutionSettings`, :class:`sim.Grid`,
:class:`sim.Scenario`, :class:`sim.Body`, :class:`sim.Rules`), whose
fields declare each setting's default, unit, bounds and a request's limits; the limits keep a
request within the model's meaning, in SPEC's terms: dt from 1e-5 s (SPEC's 1 ms agrees with
0.1 ms; smaller steps only add rounding and cost) to 0.01 s; t_max and step_time up to 1,000 s
(10 × SPEC's 100 s); up to 200 values per grid axis (5 × SPEC's 40); population 4 to 500
(10 × SPEC's 50); 1 to 1,000 generations (10 × SPEC's 100); the body, the rules' scales and
the online threshold positive (:mod:`sim.params` states each one's range). Within them, the
work budget (:mod:`worker.budget`) bounds what one request may cost.

``adapt``, ``body`` and ``rules`` came after the first release: a request that leaves them at
their defaults keeps its idempotency fingerprint (:mod:`service.schemas.fingerprint`)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

from pydantic import (
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    model_validator,
)

import sim
from service.records import Attempt, BestSoFar, Generation, JobStatus
from service.schemas.common import BODY, STRICT, Int, Line, PublicModel, SubmittedBy
from service.schemas.settings import SettingsIn, request_model
from service.schemas.stored import EvolutionSettingsPublic
from sim.settings import settings_of
from worker.budget import Budget
from worker.fitness import Criterion
from worker.results import BestRuleSet
from worker.settings import EvolutionSettings

MAX_PRIORITY = 1000
MAX_NAME = 200


#: What a queued request has besides its settings: a priority (higher runs first) and a name.
Priority = Annotated[Int, Field(ge=-MAX_PRIORITY, le=MAX_PRIORITY)]
Name = Annotated[Line | None, Field(max_length=MAX_NAME)]


class JobCreateBase(SettingsIn):
    """A request to evolve rule sets (SPEC §5)."""

    model_config = BODY
    #: Left out of the idempotency fingerprint at their defaults (:mod:`.fingerprint`).
    added_fields: ClassVar[tuple[str, ...]] = ("adapt", "body", "rules")

    if TYPE_CHECKING:  # fields of JobCreate that are not settings
        priority: int
        name: str | None

    def to_settings(self) -> EvolutionSettings:
        settings: EvolutionSettings = self.value()
        return settings


class GridInBase(SettingsIn):
    def to_grid(self) -> sim.Grid:
        grid: sim.Grid = self.value()
        return grid


class ScenarioInBase(SettingsIn):
    #: The OpenAPI schema states the exclusive fields (:meth:`_one_terrain_field`).
    model_config = ConfigDict(
        **STRICT,
        json_schema_extra={
            "not": {
                "required": ["step_height", "step_heights"],
                "properties": {"step_heights": {"type": "array"}},
            }
        },
    )

    def to_scenario(self) -> sim.Scenario:
        scenario: sim.Scenario = self.value()
        return scenario

    @model_validator(mode="before")
    @classmethod
    def _one_terrain_field(cls, data: Any) -> Any:
        """``step_height`` and ``step_heights`` are exclusive, even when step_height is 0."""
        if (
            isinstance(data, dict)
            and data.get("step_heights") is not None
            and "step_height" in data
        ):
            raise ValueError(
                "step_height and step_heights are exclusive: give one step height or a "
                "terrain set (step_heights), not both"
            )
        return data


class BodyInBase(SettingsIn):
    def to_body(self) -> sim.Body:
        body: sim.Body = self.value()
        return body


class RulesInBase(SettingsIn):
    def to_rules(self) -> sim.Rules:
        rules: sim.Rules = self.value()
        return rules


def _axis_model(name: str, field: str, doc: str) -> type[SettingsIn]:
    setting = settings_of(sim.Grid)[field][1]
    default = getattr(sim.Grid(), field)
    return request_model(sim.Axis, name, doc=doc, parent=setting, defaults=default)


def job_model(settings_class: type) -> type[SettingsIn]:
    """The request model ``JobCreate`` of the evolution settings ``settings_class`` (one field
    per setting, and the queue's priority and name, in the order of the first release's
    fingerprints): a setting declared later comes last (the ``...`` of the order; declared
    ``omit_default``, it leaves the JSON form of a request that does not set it as it was)."""
    return request_model(
        settings_class,
        "JobCreate",
        doc="A request to evolve rule sets (SPEC §5).",
        base=JobCreateBase,
        required=("mode", "criterion", "generations"),
        nested={"grid": GridIn, "scenario": ScenarioIn, "body": BodyIn, "rules": RulesIn},
        extra={"priority": (Priority, 0), "name": (Name, None)},
        order=("mode", "criterion", "generations", "population", "seed", "priority", "name",
               "grid", "scenario", "aggregate", "adapt", "body", "rules", ...),
    )  # fmt: skip


if TYPE_CHECKING:

    class GridIn(GridInBase): ...

    class ScenarioIn(ScenarioInBase): ...

    class BodyIn(BodyInBase): ...

    class RulesIn(RulesInBase): ...

    class JobCreate(JobCreateBase): ...

else:
    AngleAxisIn = _axis_model(
        "AngleAxisIn", "angles", "Start angles of attack, degrees from the horizontal."
    )
    StiffnessAxisIn = _axis_model("StiffnessAxisIn", "stiffness", "Start leg stiffnesses, N/m.")
    GridIn = request_model(
        sim.Grid,
        "GridIn",
        doc="The start grid (SPEC §2); SPEC's 40 × 40 by default.",
        base=GridInBase,
        nested={"angles": AngleAxisIn, "stiffness": StiffnessAxisIn},
    )
    ScenarioIn = request_model(
        sim.Scenario,
        "ScenarioIn",
        doc="Time limit, integrator step and terrain step (SPEC §1); SPEC's values by default.",
        base=ScenarioInBase,
        exclude=("shortcut",),
    )
    BodyIn = request_model(
        sim.Body,
        "BodyIn",
        doc="The hopper and its start apex (SPEC §1); SPEC's values by default.",
        base=BodyInBase,
    )
    RulesIn = request_model(
        sim.Rules,
        "RulesIn",
        doc="The rule update's scales and the online threshold (SPEC §3, §4); SPEC's by default.",
        base=RulesInBase,
    )
    JobCreate = job_model(EvolutionSettings)


class AttemptPublic(Attempt):
    # The record as it is (:class:`service.records.Attempt`).
    pass


class ProgressPublic(PublicModel):
    generation: int = Field(description="generations evaluated and recorded so far")
    total: int = Field(description="generations the job evaluates in all")


class BestSoFarPublic(BestSoFar):
    # The record as it is (:class:`service.records.BestSoFar`).
    pass


class BudgetPublic(PublicModel):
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


class QueuedPublic(PublicModel):
    """What every queued thing has (evolution jobs and analyses): identity, status, times, the
    work budget and who submitted it."""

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
    submitted_by: SubmittedBy = None


#: A value a study varies a job request's field over: a JSON scalar (a number, a string such
#: as a mode, a boolean, null) or a list of them (a list-valued field such as
#: ``scenario.step_heights``), kept as given (an integer stays an integer); each variant's job
#: request checks it (:mod:`service.schemas.studies`).
VariantScalar = StrictBool | StrictInt | StrictFloat | Line | None
VariantValue = VariantScalar | list[VariantScalar]


class JobPublic(QueuedPublic):
    priority: int
    mode: sim.Mode
    criterion: Criterion
    progress: ProgressPublic
    best: BestSoFarPublic | None
    settings: EvolutionSettingsPublic
    cancel_requested: bool
    #: Defaults for a client of a service from before studies (whose answers lack them).
    study_id: str | None = Field(
        default=None, description="the study that made this job (null: none, see /v1/studies)"
    )
    variant: dict[str, VariantValue] | None = Field(
        default=None, description="its variant's values in its study (path → value), else null"
    )


class JobsPublic(PublicModel):
    data: list[JobPublic]
    count: int = Field(description="jobs that match the filters, on all pages")
    offset: int
    limit: int


class GenerationPublic(Generation):
    """One recorded generation: its statistics (:class:`worker.results.GenerationStats`), the
    attempt that recorded it and when (the store's record as it is)."""


class GenerationsPublic(PublicModel):
    job_id: str
    data: list[GenerationPublic]
    count: int


class BestPublic(BestRuleSet):
    """The best rule set of a job (``worker.run.best_record``, as ``slipevo evolve --out``)."""

    job_id: str
    status: JobStatus
    #: Typed here (the worker's record keeps the settings' JSON form as a dict).
    settings: EvolutionSettingsPublic = Field(description="the run's settings")  # type: ignore[assignment]
