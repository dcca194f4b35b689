"""The jobs resource: submit, list, read, cancel; a job's generations and its best rule set.

Submitting needs the ``submit`` role, and so does cancelling (one's own jobs; an admin's: any
job). A submitted job's work budget (:mod:`worker.budget`) must be within
``SLIPEVO_MAX_LANE_STEPS`` and the token's quota (422 naming the estimate and the limit
otherwise), and the token's queued and running jobs within its quota (429,
:mod:`service.api.quotas`). Reads of a job and of the job list carry an ETag and may be held
until they change (``?wait=``, see :mod:`service.api.polling`).
"""

from __future__ import annotations

import csv
import io
from typing import Annotated, Any

from fastapi import APIRouter, Header, HTTPException, Query, Request, Response, status

import sim
from service.api.body import JsonRoute
from service.api.deps import PrincipalDep, Requires, SettingsDep, StoreDep
from service.api.errors import unprocessable
from service.api.polling import (
    ETAG_HEADERS,
    NOT_MODIFIED,
    IfNoneMatchHeader,
    WaitQuery,
    page_response,
    record_response,
)
from service.api.quotas import job_limit
from service.auth import Principal
from service.choices import MAX_TOKEN_NAME, TOKEN_NAME_PATTERN, BestFormat, Role
from service.records import EVOLUTION, Generation, Job, JobStatus
from service.schemas.analyses import AnalysisCreate
from service.schemas.common import KEY_PATTERN, MAX_OFFSET, Responses, responses
from service.schemas.fingerprint import fingerprint
from service.schemas.jobs import (
    BestPublic,
    BudgetPublic,
    GenerationPublic,
    GenerationsPublic,
    JobCreate,
    JobPublic,
    JobsPublic,
    ProgressPublic,
)
from service.store import KINDS, JobNotFoundError, Store
from service.studies import JobLimit
from worker.analyses import AnalysisSpec
from worker.run import best_record
from worker.settings import EvolutionSettings

router = APIRouter(prefix="/jobs", tags=["jobs"], route_class=JsonRoute)

IdempotencyKeyHeader = Annotated[
    str | None,
    Header(
        pattern=KEY_PATTERN,
        description="a repeat with the same key returns the job it created (1 to 200 visible "
        "ASCII characters)",
    ),
]
OffsetQuery = Annotated[int, Query(ge=0, le=MAX_OFFSET)]
StudyQuery = Annotated[
    str | None,
    Query(max_length=64, description="only the jobs of the study with this id (/v1/studies)"),
]
LimitQuery = Annotated[int, Query(ge=1, le=200)]
#: The filter by submitter of the lists of jobs, analyses and studies.
SubmittedByQuery = Annotated[
    str | None,
    Query(
        max_length=MAX_TOKEN_NAME,
        pattern=TOKEN_NAME_PATTERN,
        description="only those submitted by the token of this name (exactly; `api-token`: "
        "SLIPEVO_API_TOKEN)",
    ),
]

#: The CSV columns of ``GET /v1/jobs/{id}/best?format=csv`` (one header line, one row).
CSV_COLUMNS = (
    "job_id",
    *(f"gene_{i}" for i in range(1, 11)),
    "rendering",
    "success_rate",
    "mean_recovery",
    "recovery_unit",
    "generation",
    "generations_evaluated",
    "mode",
    "criterion",
    "seed",
    "aggregate",
    "terrain_step_heights",
    "terrain_success_rates",
    "terrain_mean_recoveries",
)
#: Separates the per-terrain values of one CSV cell (the terrain set's order).
CSV_LIST_SEPARATOR = ";"


LOCATION = {"description": "the new resource's path", "schema": {"type": "string"}}
CREATED: Responses = {201: {"headers": {"Location": LOCATION}}}
#: What a route that submits or cancels needs (cancelling: one's own; an admin's: anyone's).
SUBMITS = [Requires(Role.SUBMIT)]
#: The errors of a route that submits, beyond the request's own.
SUBMIT_ERRORS = responses(403, 429)
#: The errors of a route that cancels.
CANCEL_ERRORS = responses(403, 404, 409)


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=JobPublic,
    responses={**CREATED, **responses(400, 413, 415, 422), **SUBMIT_ERRORS},
    dependencies=SUBMITS,
)
def create_job(
    job_in: JobCreate,
    store: StoreDep,
    settings: SettingsDep,
    principal: PrincipalDep,
    request: Request,
    response: Response,
    idempotency_key: IdempotencyKeyHeader = None,
) -> JobPublic:
    """Queue a job. A repeated ``Idempotency-Key`` returns the job it created first (the
    same request again) or 422 (a different request). 422 too when its work budget exceeds
    ``SLIPEVO_MAX_LANE_STEPS`` or the token's quota; 429 when the token already holds its
    quota of queued and running jobs."""
    try:
        evolution_settings = job_in.to_settings()
    except ValueError as exc:  # a combination the schema's limits let through
        unprocessable(["body"], str(exc))
    limit = job_limit(settings, principal)
    job = enqueue(store, evolution_settings, job_in, idempotency_key, response, limit, principal)
    response.headers["Location"] = request.app.url_path_for("get_job", job_id=job.id)
    return job_public(job)


def enqueue(
    store: Store,
    settings: EvolutionSettings | AnalysisSpec,
    request_in: JobCreate | AnalysisCreate,
    idempotency_key: str | None,
    response: Response,
    limit: JobLimit,
    principal: Principal,
) -> Job:
    """Queue a job as ``principal``'s, within its quota of active jobs (or return the one an
    earlier request with this idempotency key made: ``Idempotent-Replayed: true``); a different
    request with a used key is a 422, and so is a job whose work budget exceeds ``limit``."""
    check_budget(settings, limit)
    job, created = store.create_job(
        settings,
        priority=request_in.priority,
        name=request_in.name,
        idempotency_key=idempotency_key,
        fingerprint=fingerprint(request_in),
        submitted_by=principal.name,
        quota=principal.max_active_jobs,
    )
    if not created:
        response.headers["Idempotent-Replayed"] = "true"
    return job


def check_budget(settings: EvolutionSettings | AnalysisSpec, limit: JobLimit) -> None:
    """422 naming the estimate and the limit (and what sets it) when the work budget exceeds
    the limit."""
    budget = KINDS.of(settings).budget(settings)
    if budget.lane_steps > limit.lane_steps:
        unprocessable(
            ["body"],
            f"this needs up to {budget.lane_steps:.3g} lane-steps ({budget.lanes:,} lanes × "
            f"{budget.steps_per_lane:,} RK4 steps each); the limit is {limit.lane_steps:.3g} "
            f"({limit.source}): fewer generations, genomes or starts, a shorter t_max "
            "or a larger dt",
            lane_steps=budget.lane_steps,
            limit=limit.lane_steps,
        )


@router.get(
    "",
    response_model=JobsPublic,
    responses={200: {"headers": ETAG_HEADERS}, **NOT_MODIFIED, **responses(422)},
)
async def list_jobs(
    store: StoreDep,
    status: JobStatus | None = None,
    mode: sim.Mode | None = None,
    study: StudyQuery = None,
    submitted_by: SubmittedByQuery = None,
    offset: OffsetQuery = 0,
    limit: LimitQuery = 50,
    wait: WaitQuery = 0.0,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """Jobs, newest first, filtered by status, mode, study and submitter, one page at a time.
    With ``If-None-Match`` the page's ETag: 304 while it is unchanged; ``wait`` holds the
    answer until it changes (a long-poll; the page is read again every second)."""

    def page() -> JobsPublic:
        jobs, count = store.list_jobs(
            status=status,
            mode=mode,
            kinds=(EVOLUTION,),
            study_id=study,
            submitted_by=submitted_by,
            offset=offset,
            limit=limit,
        )
        return JobsPublic(
            data=[job_public(j) for j in jobs], count=count, offset=offset, limit=limit
        )

    return await page_response(page, if_none_match=if_none_match, wait=wait)


@router.get(
    "/{job_id}",
    response_model=JobPublic,
    responses={200: {"headers": ETAG_HEADERS}, **NOT_MODIFIED, **responses(404, 422)},
)
async def get_job(
    job_id: str,
    store: StoreDep,
    request: Request,
    wait: WaitQuery = 0.0,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """A job: status, progress, best so far, timestamps, attempts, error, work budget. With
    ``If-None-Match`` its ETag: 304 while unchanged; ``wait`` holds the answer until it
    changes (a long-poll)."""
    return await record_response(
        request, store, job_id, evolution_public, if_none_match=if_none_match, wait=wait
    )


@router.post(
    "/{job_id}/cancel", response_model=JobPublic, responses=CANCEL_ERRORS, dependencies=SUBMITS
)
def cancel_job(job_id: str, store: StoreDep, principal: PrincipalDep) -> JobPublic:
    """Cancel a job: a queued one at once, a running one after its current generation
    (409 for a finished job; 403 for someone else's, unless the token is an admin's)."""
    evolution(store.get_job(job_id))
    return job_public(store.request_cancel(job_id, by=principal.only_own))


@router.get("/{job_id}/generations", response_model=GenerationsPublic, responses=responses(404))
def job_generations(job_id: str, store: StoreDep) -> GenerationsPublic:
    """Every recorded generation: best, mean and median figures and the best genome, with its
    figures per terrain."""
    evolution(store.get_job(job_id))
    data = [generation_public(g) for g in store.generations(job_id)]
    return GenerationsPublic(job_id=job_id, data=data, count=len(data))


@router.get(
    "/{job_id}/best",
    response_model=BestPublic,
    responses={200: {"content": {"text/csv": {}}}, **responses(404, 422)},
)
def job_best(
    job_id: str, store: StoreDep, format: BestFormat = BestFormat.JSON
) -> BestPublic | Response:
    """The best rule set so far (the final one once the job succeeded), as JSON or CSV."""
    job = evolution(store.get_job(job_id))
    state = store.latest_checkpoint(job_id)
    if state is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"job {job_id} has no generation yet")
    settings = EvolutionSettings.from_dict(job.settings)
    best = BestPublic(job_id=job.id, status=job.status, **best_record(settings, state).model_dump())
    if format == BestFormat.CSV:
        headers = {"Content-Disposition": f'attachment; filename="slipevo-{job.id}-best.csv"'}
        return Response(best_csv(best), media_type="text/csv", headers=headers)
    return best


def best_csv(best: BestPublic) -> str:
    """One header line and one row of :data:`CSV_COLUMNS`; floats in round-trip form; the
    per-terrain figures as three cells of :data:`CSV_LIST_SEPARATOR`-separated values, one per
    terrain."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    settings = EvolutionSettings.from_dict(best.settings.model_dump(mode="json"))

    def cell(values: list[float]) -> str:
        return CSV_LIST_SEPARATOR.join(repr(float(v)) for v in values)

    writer.writerow(
        [
            best.job_id,
            *(repr(g) for g in best.genome),
            best.rendering,
            repr(best.success_rate),
            repr(best.mean_recovery),
            best.recovery_unit,
            best.generation,
            best.generations_evaluated,
            settings.mode,
            settings.criterion,
            settings.seed,
            settings.aggregate,
            cell([t.step_height for t in best.terrains]),
            cell([t.success_rate for t in best.terrains]),
            cell([t.mean_recovery for t in best.terrains]),
        ]
    )
    return out.getvalue()


def evolution(job: Job) -> Job:
    """``job`` if it is an evolution; 404 otherwise (analyses live under /v1/analyses)."""
    if job.kind != EVOLUTION:
        raise JobNotFoundError(job.id)
    return job


def evolution_public(job: Job) -> JobPublic:
    """The public record of ``job`` if it is an evolution; 404 otherwise."""
    return job_public(evolution(job))


def job_public(job: Job) -> JobPublic:
    """The public record of an evolution: the stored job as it is (:func:`queued_fields`) and
    its progress."""
    return JobPublic.model_validate({**queued_fields(job), "progress": progress_public(job)})


def progress_public(job: Job) -> ProgressPublic:
    """An evolution's generations done and in all."""
    return ProgressPublic(generation=job.generations_done, total=job.generations_total)


def budget_public(job: Job) -> BudgetPublic:
    """The work budget of a stored job (its kind's)."""
    return BudgetPublic.of(KINDS.named(job.kind).budget_of(job.settings))


def queued_fields(job: Job) -> dict[str, Any]:
    """A stored job or analysis as its public model reads it: its fields and its kind's
    (:class:`~service.records.Detail`), each under its own name, and its work budget (the
    model keeps the fields it names, validated: the settings parsed into their typed model)."""
    return {**vars(job), **vars(job.detail), "budget": budget_public(job)}


def generation_public(generation: Generation) -> GenerationPublic:
    return GenerationPublic.model_validate(generation, from_attributes=True)
