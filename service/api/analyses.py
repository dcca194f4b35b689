"""The analyses resource: submit an analysis of a rule set, list, read, cancel, plot.

An analysis is a job of its own kind: queued, claimed and run by the job workers like an
evolution (on Ray when they use it), its result stored with the job.
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, Response, status

import sim
from service.api.body import JsonRoute
from service.api.deps import PrincipalDep, SettingsDep, StoreDep
from service.api.errors import unprocessable
from service.api.jobs import (
    CANCEL_ERRORS,
    CREATED,
    SUBMIT_ERRORS,
    SUBMITS,
    IdempotencyKeyHeader,
    LimitQuery,
    OffsetQuery,
    SubmittedByQuery,
    enqueue,
    queued_fields,
)
from service.api.plots import IMAGE, plot_response
from service.api.polling import (
    ETAG_HEADERS,
    NOT_MODIFIED,
    IfNoneMatchHeader,
    Rendered,
    Renderings,
    WaitQuery,
    record_response,
)
from service.api.quotas import job_limit
from service.records import ANALYSIS_KINDS, EVOLUTION, Job, JobStatus, is_analysis
from service.schemas.analyses import AnalysesPublic, AnalysisCreate, AnalysisPublic, AnalysisSummary
from service.schemas.common import responses
from service.store import JobNotFoundError, Store
from worker.analyses import NON_ADAPTING, AnalysisKind, AnalysisSpec, analysis_result
from worker.plots import PlotFormat, analysis_plot
from worker.settings import EvolutionSettings

router = APIRouter(prefix="/analyses", tags=["analyses"], route_class=JsonRoute)


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=AnalysisPublic,
    responses={**CREATED, **responses(400, 413, 415, 422), **SUBMIT_ERRORS},
    dependencies=SUBMITS,
)
def create_analysis(
    analysis_in: AnalysisCreate,
    store: StoreDep,
    settings: SettingsDep,
    principal: PrincipalDep,
    request: Request,
    response: Response,
    idempotency_key: IdempotencyKeyHeader = None,
) -> AnalysisPublic:
    """Queue an analysis of a genome, of a job's best rule set or of the non-adapting model
    (422 when its work budget exceeds ``SLIPEVO_MAX_LANE_STEPS`` or the token's quota; 429 when
    the token already holds its quota of queued and running jobs)."""
    spec = analysis_spec(analysis_in, store)
    limit = job_limit(settings, principal)
    job = enqueue(store, spec, analysis_in, idempotency_key, response, limit, principal)
    response.headers["Location"] = request.app.url_path_for("get_analysis", analysis_id=job.id)
    return analysis_public(analysis_of(job))


@router.get("", response_model=AnalysesPublic, responses=responses(422))
def list_analyses(
    store: StoreDep,
    status: JobStatus | None = None,
    kind: AnalysisKind | None = None,
    submitted_by: SubmittedByQuery = None,
    offset: OffsetQuery = 0,
    limit: LimitQuery = 50,
) -> AnalysesPublic:
    """Analyses without their results, newest first, filtered by status, kind and submitter."""
    kinds = ANALYSIS_KINDS if kind is None else (kind.value,)
    jobs, count = store.list_jobs(
        status=status, kinds=kinds, submitted_by=submitted_by, offset=offset, limit=limit
    )
    data = [analysis_summary(job) for job in jobs]
    return AnalysesPublic(data=data, count=count, offset=offset, limit=limit)


@router.get(
    "/{analysis_id}",
    response_model=AnalysisPublic,
    responses={200: {"headers": ETAG_HEADERS}, **NOT_MODIFIED, **responses(404, 422)},
)
async def get_analysis(
    analysis_id: str,
    store: StoreDep,
    request: Request,
    wait: WaitQuery = 0.0,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """An analysis: status, timestamps, attempts and, once it has succeeded, its result; an
    ETag, 304 and ``wait`` as for jobs."""
    return await record_response(
        request, store, analysis_id, analysis_record, if_none_match=if_none_match, wait=wait
    )


@router.post(
    "/{analysis_id}/cancel",
    response_model=AnalysisPublic,
    responses=CANCEL_ERRORS,
    dependencies=SUBMITS,
)
def cancel_analysis(analysis_id: str, store: StoreDep, principal: PrincipalDep) -> AnalysisPublic:
    """Cancel a queued analysis (a running one finishes; 409 for a finished one; 403 for
    someone else's, unless the token is an admin's)."""
    analysis_of(store.get_job(analysis_id))
    return analysis_public(store.request_cancel(analysis_id, by=principal.only_own))


@router.get(
    "/{analysis_id}/plot.{fmt}",
    response_class=Response,
    responses={**IMAGE, **NOT_MODIFIED, **responses(404, 422)},
)
async def analysis_plot_image(
    analysis_id: str,
    fmt: PlotFormat,
    store: StoreDep,
    request: Request,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """The analysis's figure as PNG or SVG (404 until it has succeeded); drawn once."""
    renderings: Renderings = request.app.state.renderings
    kinds: list[str] = []

    def current() -> Rendered:
        version = store.job_version(analysis_id)
        if not is_analysis(version.kind):
            raise JobNotFoundError(analysis_id)
        kinds.append(version.kind)
        if version.status != JobStatus.SUCCEEDED:
            raise HTTPException(
                status.HTTP_404_NOT_FOUND, f"analysis {analysis_id} is {version.status}"
            )
        return renderings.get(  # a result never changes once stored
            ("plot", analysis_id, fmt), version.status, lambda: draw(store.get_job(analysis_id))
        )

    def draw(job: Job) -> bytes:
        assert job.result is not None  # succeeded
        return analysis_plot(analysis_result(job.result), fmt)

    stem = lambda: f"slipevo-{analysis_id}-{kinds[-1]}"  # noqa: E731
    return await plot_response(current, fmt, stem, if_none_match)


def analysis_spec(analysis_in: AnalysisCreate, store: Store) -> AnalysisSpec:
    """The spec of a request (:meth:`AnalysisCreate.to_spec`); for ``job_id``, that job's best
    rule set and settings."""
    try:
        if analysis_in.job_id is None:
            return analysis_in.to_spec()
        job = _evolution(store, analysis_in.job_id)
        assert job.best is not None
        settings = EvolutionSettings.from_dict(job.settings)
        return analysis_in.to_spec(settings, tuple(job.best.genome))
    except ValueError as exc:  # a combination the schema's limits let through
        unprocessable(["body"], str(exc))


def _evolution(store: Store, job_id: str) -> Job:
    """The evolution job ``job_id`` with a best rule set, else a 422 naming ``job_id``."""
    try:
        job = store.get_job(job_id)
    except JobNotFoundError:
        job = None
    if job is None or job.kind != EVOLUTION:
        reason = f"no evolution job has the id {job_id}"
    elif job.best is None:
        reason = f"job {job_id} has not evaluated a generation yet"
    else:
        return job
    unprocessable(["body", "job_id"], reason)


def analysis_of(job: Job) -> Job:
    """``job`` if it is an analysis; 404 otherwise (evolutions live under /v1/jobs)."""
    if not is_analysis(job.kind):
        raise JobNotFoundError(job.id)
    return job


def analysis_summary(job: Job) -> AnalysisSummary:
    """An analysis's list row."""
    spec = AnalysisSpec.from_dict(job.settings)
    return AnalysisSummary.model_validate(
        {
            **queued_fields(job),
            "kind": spec.kind,
            "mode": spec.mode,
            "genome": spec.genome,
            "rendering": NON_ADAPTING if spec.genome is None else sim.genome.render(spec.genes[0]),
            "spec": job.settings,
        }
    )


def analysis_record(job: Job) -> AnalysisPublic:
    """The public record of ``job`` if it is an analysis; 404 otherwise."""
    return analysis_public(analysis_of(job))


def analysis_public(job: Job) -> AnalysisPublic:
    """The public record of an analysis, its stored result parsed into its typed model."""
    result = None if job.result is None else analysis_result(job.result)
    return AnalysisPublic(**analysis_summary(job).model_dump(), result=result)
