"""A study's results: ``GET /v1/studies/{id}/summary`` (JSON or CSV) and its figures,
``GET /v1/studies/{id}/plots/{curves|boxes}?format=png|svg``.

The summary (:func:`service.summaries.summarise`) groups the study's jobs over its replicate
axis and compares every group with a reference group (``?reference=``, the first by default;
422 for an index no group has). It is computed once per state of the study's finished jobs
(:func:`summary_version`: a running job's generations change nothing it shows) and format,
then served from :class:`service.api.polling.Renderings` with an ETag (304 when the client has
it); a study still running is summarised over its finished runs (``complete: false``). The
figures are drawn by :mod:`worker.plots` (Matplotlib and SciPy are imported on the first
request that needs them).
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response

from service.api.deps import StoreDep
from service.api.errors import unprocessable
from service.api.plots import IMAGE, plot_response
from service.api.polling import (
    ETAG_HEADERS,
    NOT_MODIFIED,
    IfNoneMatchHeader,
    Rendered,
    Renderings,
    conditional,
    in_threadpool,
    json_of,
)
from service.records import JobStatus, Study, StudyVersion
from service.schemas.common import responses
from service.schemas.summaries import StudyPlot, StudySummaryPublic, SummaryFormat
from service.store import Store
from service.summaries import (
    StudyRun,
    UnknownReferenceError,
    figure_groups,
    groups_of,
    shared_criterion,
    shared_unit,
    summarise,
    summary_csv,
)
from worker.plots import PlotFormat, study_plot

router = APIRouter(prefix="/studies", tags=["studies"])

ReferenceQuery = Annotated[
    int, Query(ge=0, description="the index of the group the others are compared with")
]
MEDIA_TYPES = {SummaryFormat.JSON: "application/json", SummaryFormat.CSV: "text/csv"}
#: What each figure's title says after the study's name.
TITLES = {StudyPlot.CURVES: "every run's best so far", StudyPlot.BOXES: "each group's runs"}


def summary_version(version: StudyVersion) -> tuple[int, ...]:
    """What a summary and the figures depend on of a study's version: its jobs in each final
    state (a finished job never changes again; its best is final), so a generation of a
    running job leaves them as they are."""
    states = list(JobStatus)
    return (version.jobs, *(version.states[states.index(s)] for s in states if s.finished))


def runs_of(study: Study) -> list[StudyRun]:
    """The summary's view of the study's jobs."""
    return [StudyRun.of(job, i) for i, job in enumerate(study.jobs)]


def study_summary(store: Store, study_id: str, reference: int) -> StudySummaryPublic:
    """The summary of a stored study (422 naming ``reference`` for an unknown group)."""
    study = store.get_study(study_id)
    try:
        return summarise(
            study.id, runs_of(study), replicate_over=study.replicate_over, reference=reference
        )
    except UnknownReferenceError as unknown:
        unprocessable(["query", "reference"], str(unknown))


@router.get(
    "/{study_id}/summary",
    response_model=StudySummaryPublic,
    responses={
        200: {"content": {"text/csv": {}}, "headers": ETAG_HEADERS},
        **NOT_MODIFIED,
        **responses(404, 422),
    },
)
async def get_summary(
    study_id: str,
    store: StoreDep,
    request: Request,
    reference: ReferenceQuery = 0,
    format: SummaryFormat = SummaryFormat.JSON,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """The study's groups (its variants equal in all but the replicate axis), each with its
    finished runs, the mean, sd, median, min and max of both figures across its replicates,
    its best run, and against the reference group the difference of means with a seeded 95 %
    bootstrap interval and a two-sided Mann–Whitney U p; the study's best run. As JSON, or as
    CSV with one row per group (:data:`service.summaries.CSV_COLUMNS`)."""
    renderings: Renderings = request.app.state.renderings

    def current() -> Rendered:
        version = summary_version(store.study_version(study_id))
        return renderings.get(("summary", study_id, reference, format), version, draw)

    def draw() -> bytes:
        summary = study_summary(store, study_id, reference)
        if format == SummaryFormat.CSV:
            return summary_csv(summary).encode()
        return json_of(summary)

    headers = None
    if format == SummaryFormat.CSV:
        name = f"slipevo-study-{study_id}-summary.csv"
        headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    return await conditional(
        in_threadpool(current),
        media_type=MEDIA_TYPES[format],
        if_none_match=if_none_match,
        headers=(lambda: headers) if headers else None,
    )


@router.get(
    "/{study_id}/plots/{name}",
    response_class=Response,
    responses={**IMAGE, **NOT_MODIFIED, **responses(404, 422)},
)
async def study_plot_image(
    study_id: str,
    name: StudyPlot,
    store: StoreDep,
    request: Request,
    format: PlotFormat = PlotFormat.PNG,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """A figure of the study's finished runs as PNG or SVG: ``curves``, every run's best so
    far against generation coloured by group with each group's median bold; ``boxes``, one box
    per group of its runs' final figures with the runs as points."""
    renderings: Renderings = request.app.state.renderings

    def current() -> Rendered:
        version = summary_version(store.study_version(study_id))
        return renderings.get(("study-plot", study_id, name, format), version, draw)

    def draw() -> bytes:
        study = store.get_study(study_id)
        groups = groups_of(runs_of(study), study.replicate_over)
        drawn = figure_groups(groups, store.generations)
        title = f"{study.name}: {TITLES[name]}"
        return study_plot(name, drawn, criterion=shared_criterion(groups),
                          recovery_unit=shared_unit(groups), title=title, fmt=format)  # fmt: skip

    return await plot_response(current, format, lambda: f"slipevo-study-{study_id}-{name}",
                               if_none_match)  # fmt: skip
