"""Schemas of the studies resource: ``StudyCreate`` (a named set of evolution jobs made from one
request), ``StudyStatus`` (declared with the records, :class:`service.records.StudyStatus`, as
``JobStatus`` is), ``StudyRequestPublic``, ``StudyJobPublic``, ``StudyBudgetPublic``,
``StudyOverviewPublic`` (a study in the list), ``StudyPublic`` (with its jobs) and
``StudiesPublic``.

A study's jobs are the full factorial of its ``vary``: for every combination of the listed
values, the ``base`` job request with each path set to its value. The order: ``vary``'s keys in
the request's order, the first key slowest (as nested loops, the last key innermost); the
replicate axis of ``replicates: N`` (``seed`` over N consecutive seeds from the base's) comes
last, the fastest. Variant indices are 0-based in that order, so a group's replicates are
contiguous. :mod:`service.studies` expands and checks a request.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    Field,
    SerializationInfo,
    SerializerFunctionWrapHandler,
    TypeAdapter,
    ValidatorFunctionWrapHandler,
    WrapValidator,
    field_serializer,
)

from service.records import JobStatus, StudyStatus
from service.schemas.common import BODY, STRICT, Int, Line, SubmittedBy
from service.schemas.jobs import (
    MAX_NAME,
    BestSoFarPublic,
    JobCreate,
    ProgressPublic,
    VariantValue,
)

#: The path ``replicates`` varies, and the default replicate axis of a study's summary.
SEED = "seed"
#: The longest study name: its jobs are named ``"{name} #{index}"`` within a job name's limit.
MAX_STUDY_NAME = MAX_NAME - 10
#: The longest path of ``vary`` (a dotted field path of a job request).
MAX_PATH = 100
#: The most replicates one request may ask for (the variant-count setting bounds it further).
MAX_REPLICATES = 100_000

StudyName = Annotated[Line, Field(min_length=1, max_length=MAX_STUDY_NAME)]
#: (No text pattern: a key of ``vary`` names a known field or is refused as unknown.)
Path = Annotated[str, Field(min_length=1, max_length=MAX_PATH)]
Values = Annotated[list[VariantValue], Field(min_length=1)]
#: One factorial of ``vary``: paths → the values each takes.
Factorial = dict[Path, Values]
Factorials = Annotated[list[Factorial], Field(min_length=1)]
_FACTORIAL: TypeAdapter[Factorial] = TypeAdapter(Factorial, config=STRICT)
_FACTORIALS: TypeAdapter[list[Factorial]] = TypeAdapter(Factorials, config=STRICT)


def _one_or_a_list(value: Any, handler: ValidatorFunctionWrapHandler) -> Any:
    """``vary`` as one factorial (an object) or a list of them; a bad value's error located in
    it as it is, without the names of the union's members."""
    return (_FACTORIALS if isinstance(value, list) else _FACTORIAL).validate_python(value)


#: ``vary``: one factorial, or a list of them (their union).
Vary = Annotated[Factorial | Factorials, WrapValidator(_one_or_a_list)]


class StudyCreate(BaseModel):
    """A request to run a study: the full factorial of ``vary`` over ``base``.

    Order of the variants: ``vary``'s keys in the request's order, the first key slowest; the
    replicate axis of ``replicates`` is the last, fastest-varying key. Variant index 0-based.
    ``vary`` may be a list of such objects: the union of their factorials, each in that order
    (``replicates`` the last axis of each), one after the other; a job's variant holds the
    paths of its own object.
    """

    model_config = BODY

    name: StudyName = Field(description="the study's name; its jobs are named 'NAME #INDEX'")
    base: JobCreate = Field(description="the job request every variant starts from")
    vary: Vary = Field(
        default_factory=dict,
        description=(
            "dotted paths of a job request's fields (seed, criterion, body.mass, "
            "scenario.step_heights, grid.angles.count, …: every field that holds a value, "
            "but name) → the values each takes (a non-empty list; a list-valued field varies "
            "over a list of lists). The study is the full factorial, the first key slowest. "
            "Or a non-empty list of such objects: the union of their factorials, in order "
            "(their keys may differ; no two variants the same request)"
        ),
    )
    replicates: Annotated[Int, Field(ge=1, le=MAX_REPLICATES)] | None = Field(
        default=None,
        description=(
            "shorthand for varying seed over this many consecutive seeds from the base's, as "
            "the last (fastest) axis; not together with seed in vary"
        ),
    )
    replicate_over: Path = Field(
        default=SEED,
        description=(
            "the varied path whose values are replicates of one group in the summary "
            "(seed by default)"
        ),
    )

    def factorials(self) -> list[Factorial]:
        """``vary`` as a list of factorials (an object is one), in order."""
        return [self.vary] if isinstance(self.vary, dict) else list(self.vary)

    def normalised(self) -> dict[str, Any]:
        """The request as stored (a study's ``request``): ``base`` as submitted (unset fields
        left out), every other field with its default filled in."""
        return {
            "name": self.name,
            "base": self.base.model_dump(mode="json", exclude_unset=True),
            "vary": self.vary,
            "replicates": self.replicates,
            "replicate_over": self.replicate_over,
        }


class StudyRequestPublic(StudyCreate):
    """A study's request as stored (:meth:`StudyCreate.normalised`): ``base`` as submitted,
    the fields it left unset left out (they hold the job request's defaults)."""

    # No return annotation: pydantic then documents the field's own schema (JobCreate).
    @field_serializer("base", mode="wrap")
    def _as_submitted(  # type: ignore[no-untyped-def]
        self, base: JobCreate, handler: SerializerFunctionWrapHandler, info: SerializationInfo
    ):
        mode = "json" if info.mode_is_json() else "python"
        return base.model_dump(mode=mode, exclude_unset=True)


class StudyJobPublic(BaseModel):
    """One job of a study: its variant (index and values) and where it stands."""

    index: int = Field(description="the variant's 0-based index in the study's order")
    job_id: str
    variant: dict[str, VariantValue] = Field(
        description="the variant's values: every varied path (the replicate axis included)"
    )
    status: JobStatus
    progress: ProgressPublic
    best: BestSoFarPublic | None


class StudyBudgetPublic(BaseModel):
    """The upper bound of a study's work: its jobs' budgets summed (:mod:`worker.budget`)."""

    lane_steps: int = Field(
        description="the jobs' lane-steps summed; SLIPEVO_MAX_STUDY_LANE_STEPS bounds it"
    )
    max_job_lane_steps: int = Field(
        description="the largest one job's lane-steps; SLIPEVO_MAX_LANE_STEPS bounds it"
    )


class StudyOverviewPublic(BaseModel):
    """A study as the study list shows it: its request and its state derived from its jobs'
    (:class:`StudyPublic` adds the jobs themselves)."""

    id: str
    name: str
    status: StudyStatus
    counts: dict[JobStatus, int] = Field(description="jobs per status, every status present")
    variants: int = Field(description="the study's jobs, in all")
    progress: ProgressPublic = Field(description="generations done and in all, over its jobs")
    created_at: datetime
    started_at: datetime | None = Field(description="when its first job started")
    finished_at: datetime | None = Field(description="when its last job finished (all did)")
    updated_at: datetime = Field(description="the latest change of the study or its jobs")
    eta_seconds: float | None = Field(
        description=(
            "remaining generations × the pace so far (seconds of wall time per generation "
            "since the first start); null before any generation, 0 once finished"
        )
    )
    replicate_over: str
    request: StudyRequestPublic = Field(description="the request as stored")
    budget: StudyBudgetPublic
    submitted_by: SubmittedBy = None


class StudyPublic(StudyOverviewPublic):
    """A study: its request, its state derived from its jobs' and its jobs (by index)."""

    jobs: list[StudyJobPublic] = Field(description="the study's jobs, by index")


class StudiesPublic(BaseModel):
    """A page of studies, newest first (each without its jobs: ``GET /v1/studies/{id}`` and
    ``GET /v1/jobs?study=ID`` have them)."""

    data: list[StudyOverviewPublic]
    count: int = Field(description="studies that match the filters, on all pages")
    offset: int
    limit: int
