"""The studies resource: create a study (a named set of evolution jobs made from one request),
read it, list them, cancel one.

``POST /v1/studies`` expands the request (:mod:`service.studies`: the full factorial of its
``vary`` and ``replicates``, every variant validated as a job request and within
``SLIPEVO_MAX_LANE_STEPS``, the study within ``SLIPEVO_MAX_STUDY_VARIANTS`` and
``SLIPEVO_MAX_STUDY_LANE_STEPS``) and creates the study and all its jobs in one transaction.
Its jobs are ordinary evolution jobs (``GET /v1/jobs?study=ID``), named ``"NAME #INDEX"``, with
the base's (or the variant's) priority. A study's state, counts, progress, times and ETA are
derived from its jobs (:class:`service.records.StudyStatus`). A read of a study carries an ETag
and may be held until it changes (``?wait=``, :mod:`service.api.polling`), its version the
aggregate of its jobs' (:class:`service.records.StudyVersion`).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request, Response, status

from service.api.body import JsonRoute
from service.api.deps import PrincipalDep, SettingsDep, StoreDep
from service.api.errors import MAX_LOCATION, field_error, safe_text
from service.api.jobs import (
    CANCEL_ERRORS,
    CREATED,
    SUBMIT_ERRORS,
    SUBMITS,
    SubmittedByQuery,
    progress_public,
)
from service.api.polling import (
    ETAG_HEADERS,
    NOT_MODIFIED,
    IfNoneMatchHeader,
    WaitQuery,
    page_response,
    versioned_response,
)
from service.api.quotas import job_limit
from service.auth import Principal
from service.records import Study, StudyStatus
from service.schemas.common import KEY_PATTERN, LINE_PATTERN, MAX_OFFSET, responses
from service.schemas.fingerprint import fingerprint
from service.schemas.jobs import ProgressPublic
from service.schemas.studies import (
    MAX_STUDY_NAME,
    StudiesPublic,
    StudyCreate,
    StudyJobPublic,
    StudyOverviewPublic,
    StudyPublic,
)
from service.settings import ServiceSettings
from service.store import StudyJob
from service.studies import Limits, Refusal, StudyRefusedError, eta_seconds, expand

router = APIRouter(prefix="/studies", tags=["studies"], route_class=JsonRoute)

IdempotencyKeyHeader = Annotated[
    str | None,
    Header(
        pattern=KEY_PATTERN,
        description="a repeat with the same key returns the study it created (1 to 200 "
        "visible ASCII characters)",
    ),
]
OffsetQuery = Annotated[int, Query(ge=0, le=MAX_OFFSET)]
LimitQuery = Annotated[int, Query(ge=1, le=100)]
NameQuery = Annotated[
    str | None,
    Query(
        max_length=MAX_STUDY_NAME,
        pattern=LINE_PATTERN,
        description="only studies whose name contains this (case aside)",
    ),
]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=StudyPublic,
    responses={**CREATED, **responses(400, 413, 415, 422), **SUBMIT_ERRORS},
    dependencies=SUBMITS,
)
def create_study(
    study_in: StudyCreate,
    store: StoreDep,
    settings: SettingsDep,
    principal: PrincipalDep,
    request: Request,
    response: Response,
    idempotency_key: IdempotencyKeyHeader = None,
) -> StudyPublic:
    """Create a study and queue all its jobs (one transaction). Its variants: the full
    factorial of ``vary`` in the request's key order, the first key slowest, then the
    replicate axis of ``replicates`` (seed) as the fastest — or, when ``vary`` is a list of
    such objects, the union of their factorials in list order; each validated as a job request
    (a 422 names the variant, its values, the field and the reason). A repeated
    ``Idempotency-Key`` returns the study it created first (the same request again) or 422 (a
    different request). The token's quotas hold for each of its jobs (422: a job's work budget)
    and for all of them (429: queued and running jobs, the study's counted together)."""
    try:
        variants = expand(study_in, limits(settings, principal))
    except StudyRefusedError as refused:
        raise HTTPException(
            status.HTTP_422_UNPROCESSABLE_CONTENT, [_error(r) for r in refused.refusals]
        ) from None
    jobs = [
        StudyJob(
            payload=v.settings,
            priority=v.request.priority,
            name=f"{study_in.name} #{v.index}",
            variant=v.values,
            index=v.index,
        )
        for v in variants
    ]
    study, created = store.create_study(
        study_in.name,
        study_in.normalised(),
        study_in.replicate_over,
        jobs,
        idempotency_key=idempotency_key,
        fingerprint=fingerprint(study_in),
        submitted_by=principal.name,
        quota=principal.max_active_jobs,
    )
    if not created:
        response.headers["Idempotent-Replayed"] = "true"
    response.headers["Location"] = request.app.url_path_for("get_study", study_id=study.id)
    return study_public(study)


def limits(settings: ServiceSettings, principal: Principal) -> Limits:
    """What the service's settings and the token's quota let one study ask for."""
    return Limits(
        max_variants=settings.max_study_variants,
        job=job_limit(settings, principal),
        max_study_lane_steps=settings.max_study_lane_steps,
    )


def _error(refusal: Refusal) -> dict[str, object]:
    """A refusal as one item of a 422 (locations and message shortened, valid Unicode)."""
    loc = [p if isinstance(p, int) else safe_text(p, MAX_LOCATION) for p in refusal.loc]
    return field_error(loc, safe_text(refusal.msg), refusal.type, refusal.ctx)


@router.get(
    "",
    response_model=StudiesPublic,
    responses={200: {"headers": ETAG_HEADERS}, **NOT_MODIFIED, **responses(422)},
)
async def list_studies(
    store: StoreDep,
    status: StudyStatus | None = None,
    name: NameQuery = None,
    submitted_by: SubmittedByQuery = None,
    offset: OffsetQuery = 0,
    limit: LimitQuery = 20,
    wait: WaitQuery = 0.0,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """Studies, newest first, filtered by state, name and submitter, one page at a time (each
    without its jobs). With ``If-None-Match`` the page's ETag: 304 while it is unchanged;
    ``wait`` holds the answer until it changes (the page is read again every second)."""

    def page() -> StudiesPublic:
        studies, count = store.list_studies(
            status=status, name=name, submitted_by=submitted_by, offset=offset, limit=limit
        )
        return StudiesPublic(
            data=[overview_public(s) for s in studies], count=count, offset=offset, limit=limit
        )

    return await page_response(page, if_none_match=if_none_match, wait=wait)


@router.get(
    "/{study_id}",
    response_model=StudyPublic,
    responses={200: {"headers": ETAG_HEADERS}, **NOT_MODIFIED, **responses(404, 422)},
)
async def get_study(
    study_id: str,
    store: StoreDep,
    request: Request,
    wait: WaitQuery = 0.0,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """A study: its state (derived from its jobs'), jobs per state, generations done of all,
    times, an ETA from the pace so far, its request and budget, and each job's variant, state,
    progress and best so far. With ``If-None-Match`` its ETag: 304 while unchanged; ``wait``
    holds the answer until it changes (a long-poll)."""
    return await versioned_response(
        request,
        ("study", study_id),
        store,
        lambda: store.study_version(study_id),
        lambda: study_public(store.get_study(study_id)),
        if_none_match=if_none_match,
        wait=wait,
    )


@router.post(
    "/{study_id}/cancel", response_model=StudyPublic, responses=CANCEL_ERRORS, dependencies=SUBMITS
)
def cancel_study(study_id: str, store: StoreDep, principal: PrincipalDep) -> StudyPublic:
    """Cancel every job of the study not yet finished: queued ones at once, running ones after
    their current generation (409 when every job is finished; 403 for someone else's study,
    unless the token is an admin's)."""
    return study_public(store.cancel_study(study_id, by=principal.only_own))


def overview_public(study: Study) -> StudyOverviewPublic:
    """The public record of ``study`` without its jobs: its stored fields as they are (its
    budget: its lane-steps), and what its jobs' totals say of it."""
    totals = study.totals
    state = totals.status
    progress = ProgressPublic(generation=totals.generations_done, total=totals.generations_total)
    return StudyOverviewPublic.model_validate(
        {
            **vars(study),
            "status": state,
            "counts": totals.counts,
            "progress": progress,
            "started_at": totals.started_at,
            "finished_at": totals.finished_at if state.finished else None,
            "updated_at": max(study.created_at, totals.updated_at),
            "eta_seconds": eta_seconds(totals),
            "budget": study,
        },
        from_attributes=True,
    )


def study_public(study: Study) -> StudyPublic:
    """The public record of ``study``: :func:`overview_public` and each of its jobs."""
    jobs = [
        StudyJobPublic.model_validate(
            {
                "index": job.variant_index if job.variant_index is not None else i,
                "job_id": job.id,
                "variant": job.variant or {},
                "status": job.status,
                "progress": progress_public(job),
                "best": job.best,
            }
        )
        for i, job in enumerate(study.jobs)
    ]
    return StudyPublic(**dict(overview_public(study)), jobs=jobs)
