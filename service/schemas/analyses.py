"""Schemas of the analyses resource: ``AnalysisCreate``, ``AnalysisPublic``, ``AnalysesPublic``.

An analysis studies one rule set: ``genome`` (ten numbers), ``job_id`` (that job's best rule
set; mode, grid, scenario, adapt, body and rules default to the job's) or ``non_adapting`` (the
non-adapting model) — exactly one of the three. ``adapt``, ``body`` and ``rules`` came after
the first release: a request without them keeps its idempotency fingerprint
(:mod:`service.schemas.fingerprint`).

:meth:`AnalysisCreate.to_spec` is the one conversion of a request into an
:class:`worker.analyses.AnalysisSpec`: the service's ``POST /v1/analyses`` and
``slipevo analyze`` (here) both use it, so that they accept exactly the same requests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, Self

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool, model_validator

import sim
from service.schemas.common import BODY, Float, Line, PublicModel, json_number
from service.schemas.jobs import (
    MAX_NAME,
    BodyIn,
    GridIn,
    Name,
    Priority,
    QueuedPublic,
    RulesIn,
    ScenarioIn,
)
from service.schemas.settings import request_field
from service.schemas.stored import AnalysisSpecPublic
from sim import genome as gn
from sim.settings import settings_of
from worker.analyses import ANALYSES, AnalysisKind, AnalysisResult, AnalysisSpec, analysed_scenario
from worker.analyses.spec import MAX_STARTS, MAX_STEP_HEIGHTS
from worker.settings import EvolutionSettings

#: A binary gene (direction, rise and fall mode): 0 or 1.
Binary = Annotated[Literal[0, 1], BeforeValidator(json_number)]
#: A real gene (rise and fall amount).
Amount = Annotated[Float, Field(ge=gn.AMOUNT_MIN, le=gn.AMOUNT_MAX)]
if TYPE_CHECKING:
    Genome = tuple[float, ...]
else:  # the ten genes of SPEC §3, each with its own values, so that the schema states them
    Genome = tuple[tuple(Binary if i in gn.BINARY_GENES else Amount for i in range(gn.N_GENES))]
#: A step height of a sweep, m: the bounds of :attr:`sim.Scenario.step_height`.
StepHeight = Annotated[Float, request_field(settings_of(sim.Scenario)["step_height"][1])]


def _start_value(axis: str) -> Any:
    """A trajectory start's angle or stiffness: within the request bounds of that grid axis."""
    bounds = settings_of(sim.Grid)[axis][1].request
    sides: dict[str, Any] = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
    return Annotated[Float, Field(**{k: v for k, v in sides.items() if v is not None})]


if TYPE_CHECKING:
    Start = tuple[float, float]
else:  # [angle in degrees, stiffness in N/m], each within its grid axis's bounds
    Start = tuple[_start_value("angles"), _start_value("stiffness")]


def _given(field: str, kind: str) -> dict[str, Any]:
    """JSON Schema: ``field`` is given and not null (its value is of JSON type ``kind``)."""
    return {"required": [field], "properties": {field: {"type": kind}}}


#: The spec options of the analysis kinds (:attr:`worker.analyses.Analysis.options`, each a field
#: of the request too): option -> the kind that takes it.
OPTIONS: dict[str, AnalysisKind] = {
    option: kind for kind, analysis in ANALYSES.items() for option in analysis.options
}
#: The rules :meth:`AnalysisCreate._one_rule_set` checks, stated in the OpenAPI schema: exactly
#: one of genome, job_id and non_adapting: true; mode unless job_id; each option of
#: :data:`OPTIONS` with its kind and only with it (step_heights with step_sweep, starts with
#: trajectory); one terrain.
CROSS_FIELD_RULES: dict[str, Any] = {
    "allOf": [
        {
            "oneOf": [
                _given("genome", "array"),
                _given("job_id", "string"),
                {"required": ["non_adapting"], "properties": {"non_adapting": {"const": True}}},
            ]
        },
        {"anyOf": [_given("job_id", "string"), _given("mode", "string")]},
        *(
            {
                "if": {"properties": {"kind": {"const": kind.value}}},
                "then": _given(option, "array"),
                "else": {"not": _given(option, "array")},
            }
            for option, kind in OPTIONS.items()
        ),
        {
            "properties": {
                "scenario": {"anyOf": [{"type": "null"}, {"not": _given("step_heights", "array")}]}
            }
        },
    ]
}


class AnalysisCreate(BaseModel):
    """A request to analyse one rule set (see :mod:`worker.analyses` for the kinds)."""

    model_config = ConfigDict(**BODY, json_schema_extra=CROSS_FIELD_RULES)
    #: Left out of the idempotency fingerprint at their defaults (:mod:`.fingerprint`).
    added_fields: ClassVar[tuple[str, ...]] = ("adapt", "body", "rules")

    kind: AnalysisKind
    genome: Genome | None = Field(default=None, description="the rule set's ten genes (SPEC §3)")
    job_id: Line | None = Field(
        default=None, max_length=MAX_NAME, description="analyse this job's best rule set"
    )
    non_adapting: StrictBool = Field(default=False, description="analyse the non-adapting model")
    mode: sim.Mode | None = Field(default=None, description="required with genome/non_adapting")
    grid: GridIn | None = Field(default=None, description="default: the job's, else SPEC's")
    scenario: ScenarioIn | None = Field(default=None, description="default: the job's, else SPEC's")
    step_heights: list[StepHeight] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_STEP_HEIGHTS,
        description="step_sweep: step heights in m (negative: down) at scenario.step_time",
    )
    starts: list[Start] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_STARTS,
        description="trajectory: starts as [angle in degrees, stiffness in N/m]",
    )
    adapt: sim.Adapt | None = Field(
        default=None,
        description=f"which parameters the rules change; default: the job's, else "
        f"{sim.Adapt.BOTH.value!r} (non_adapting: none)",
    )
    body: BodyIn | None = Field(default=None, description="default: the job's, else SPEC's")
    rules: RulesIn | None = Field(default=None, description="default: the job's, else SPEC's")
    priority: Priority = 0
    name: Name = None

    @model_validator(mode="after")
    def _one_rule_set(self) -> Self:
        given = [self.genome is not None, self.job_id is not None, self.non_adapting]
        if sum(given) != 1:
            raise ValueError("give exactly one of genome, job_id and non_adapting: true")
        if self.job_id is None and self.mode is None:
            raise ValueError("mode is required unless job_id is given")
        for option, kind in OPTIONS.items():
            if (self.kind == kind) != (getattr(self, option) is not None):
                raise ValueError(f"{option} is required for {kind} and only for it")
        if self.job_id is None:
            self.to_spec()  # what the spec refuses beyond the fields' bounds
        return self

    def to_spec(
        self, job: EvolutionSettings | None = None, best: tuple[float, ...] | None = None
    ) -> AnalysisSpec:
        """The spec of this request; with ``job_id``, ``job`` is that job's settings and ``best``
        its best genome (mode, grid, scenario, adapt, body and rules default to the job's; a
        terrain set's scenario to its first terrain). ``ValueError`` for a combination the
        fields' bounds let through."""
        genome = self.genome if job is None else best
        base = job or EvolutionSettings(mode=self.mode or sim.Mode.ONLINE)
        return AnalysisSpec(
            kind=self.kind,
            mode=self.mode or base.mode,
            genome=None if genome is None else tuple(genome),
            grid=base.grid if self.grid is None else self.grid.to_grid(),
            scenario=analysed_scenario(base.scenario)
            if self.scenario is None
            else self.scenario.to_scenario(),
            **self._options(),
            adapt=base.adapt if self.adapt is None else self.adapt,
            body=base.body if self.body is None else self.body.to_body(),
            rules=base.rules if self.rules is None else self.rules.to_rules(),
        )

    def _options(self) -> dict[str, Any]:
        """The spec's options (:data:`OPTIONS`): the given ones as tuples, the others empty."""
        return {option: tuple(getattr(self, option) or ()) for option in OPTIONS}


class AnalysisSummary(QueuedPublic):
    """An analysis without its result (the list's rows)."""

    kind: AnalysisKind
    mode: sim.Mode
    genome: list[float] | None = Field(description="null: the non-adapting model")
    rendering: str
    spec: AnalysisSpecPublic = Field(description="worker.analyses.AnalysisSpec.to_dict()")


class AnalysisPublic(AnalysisSummary):
    """An analysis; ``result`` once it has succeeded (the fields of its kind, see
    :mod:`worker.results`)."""

    result: AnalysisResult | None = Field(description="null until the analysis has succeeded")


class AnalysesPublic(PublicModel):
    data: list[AnalysisSummary]
    count: int = Field(description="analyses that match the filters, on all pages")
    offset: int
    limit: int
