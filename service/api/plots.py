"""Figures of a job: ``GET /v1/jobs/{id}/plots/{name}.{png|svg}``.

- ``fitness``: best and mean fitness against generation (404 before the first generation);
- ``stability_map``: the stability map of the job's best rule set, computed by the job worker
  when the job succeeds (404 until then).

Figures are drawn by :mod:`worker.plots` (matplotlib, a fraction of a second) once per input:
the fitness curve once per (job, generations recorded, format), a stability map once per (job,
format); then served from :class:`service.api.polling.Renderings` with an ETag (304 when the
client has it).
"""

from __future__ import annotations

from collections.abc import Callable

from fastapi import APIRouter, HTTPException, Request, Response, status

from service.api.deps import StoreDep
from service.api.jobs import evolution, generation_public
from service.api.polling import (
    NOT_MODIFIED,
    IfNoneMatchHeader,
    Rendered,
    Renderings,
    conditional,
    in_threadpool,
)
from service.choices import JobPlot
from service.records import EVOLUTION, JobStatus
from service.schemas.common import Responses, responses
from service.store import JobNotFoundError
from worker.analyses import analysis_result
from worker.plots import PlotFormat, analysis_plot, fitness_plot

router = APIRouter(prefix="/jobs", tags=["jobs"])

MEDIA_TYPES = {PlotFormat.PNG: "image/png", PlotFormat.SVG: "image/svg+xml"}
#: OpenAPI: a figure's 200.
IMAGE: Responses = {
    200: {"content": {"image/png": {}, "image/svg+xml": {}}, "description": "The figure"}
}


async def plot_response(
    current: Callable[[], Rendered],
    fmt: PlotFormat,
    stem: Callable[[], str],
    if_none_match: str | None,
) -> Response:
    """An image response of the current rendering (304 when ``If-None-Match`` has it), named
    ``stem()`` (called after ``current``)."""

    def headers() -> dict[str, str]:
        return {"Content-Disposition": f'inline; filename="{stem()}.{fmt}"'}

    return await conditional(
        in_threadpool(current),
        media_type=MEDIA_TYPES[fmt],
        if_none_match=if_none_match,
        headers=headers,
    )


@router.get(
    "/{job_id}/plots/{name}.{fmt}",
    response_class=Response,
    responses={**IMAGE, **NOT_MODIFIED, **responses(404, 422)},
)
async def job_plot(
    job_id: str,
    name: JobPlot,
    fmt: PlotFormat,
    store: StoreDep,
    request: Request,
    if_none_match: IfNoneMatchHeader = None,
) -> Response:
    """A figure of the job as PNG or SVG."""
    renderings: Renderings = request.app.state.renderings

    def current() -> Rendered:
        version = store.job_version(job_id)
        if version.kind != EVOLUTION:
            raise JobNotFoundError(job_id)
        if name == JobPlot.FITNESS:
            if version.generations_done == 0:
                reason = f"job {job_id} has no generation yet"
                raise HTTPException(status.HTTP_404_NOT_FOUND, reason)
            key = version.generations_done
        else:
            if version.status != JobStatus.SUCCEEDED:
                raise HTTPException(
                    status.HTTP_404_NOT_FOUND,
                    f"job {job_id} is {version.status}: its stability map is computed when it "
                    "succeeds",
                )
            key = 0  # the map never changes once stored
        return renderings.get(("plot", job_id, name, fmt), key, draw)

    def draw() -> bytes:
        job = evolution(store.get_job(job_id))
        if name == JobPlot.FITNESS:
            generations = [generation_public(g) for g in store.generations(job_id)]
            title = f"{job.name or job.id}: {job.mode}, {job.criterion}"
            return fitness_plot(generations, criterion=str(job.criterion), title=title, fmt=fmt)
        assert job.result is not None  # succeeded
        return analysis_plot(analysis_result(job.result), fmt)

    return await plot_response(current, fmt, lambda: f"slipevo-{job_id}-{name}", if_none_match)
