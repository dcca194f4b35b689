"""Figures of a job: ``GET /v1/jobs/{id}/plots/{name}.{png|svg}``.

- ``fitness``: best and mean fitness against generation (404 before the first generation);
- ``stability_map``: the stability map of the job's best rule set, computed by the job worker
  when the job succeeds (404 until then).

Figures are drawn by :mod:`worker.plots` on each request (matplotlib, a fraction of a second).
"""

from __future__ import annotations

from enum import StrEnum

from fastapi import APIRouter, HTTPException, Response, status

from service.api.deps import StoreDep
from service.api.jobs import evolution, generation_public
from service.schemas.common import responses
from worker.plots import PlotFormat, analysis_plot, fitness_plot

router = APIRouter(prefix="/jobs", tags=["jobs"])

MEDIA_TYPES = {PlotFormat.PNG: "image/png", PlotFormat.SVG: "image/svg+xml"}


class JobPlot(StrEnum):
    FITNESS = "fitness"
    STABILITY_MAP = "stability_map"


def plot_response(image: bytes, fmt: PlotFormat, stem: str) -> Response:
    """An image response, not cached (the figure changes as the job runs)."""
    headers = {
        "Content-Disposition": f'inline; filename="{stem}.{fmt}"',
        "Cache-Control": "no-store",
    }
    return Response(image, media_type=MEDIA_TYPES[fmt], headers=headers)


@router.get(
    "/{job_id}/plots/{name}.{fmt}",
    response_class=Response,
    responses={200: {"content": {"image/png": {}, "image/svg+xml": {}}}, **responses(404, 422)},
)
def job_plot(job_id: str, name: JobPlot, fmt: PlotFormat, store: StoreDep) -> Response:
    """A figure of the job as PNG or SVG."""
    job = evolution(store.get_job(job_id))
    if name == JobPlot.FITNESS:
        generations = [generation_public(g).model_dump() for g in store.generations(job_id)]
        if not generations:
            raise HTTPException(status.HTTP_404_NOT_FOUND, f"job {job_id} has no generation yet")
        title = f"{job.name or job.id}: {job.mode}, {job.criterion}"
        image = fitness_plot(generations, criterion=str(job.criterion), title=title, fmt=fmt)
    else:
        if job.result is None:
            raise HTTPException(
                status.HTTP_404_NOT_FOUND,
                f"job {job_id} is {job.status}: its stability map is computed when it succeeds",
            )
        image = analysis_plot(job.result, fmt)
    return plot_response(image, fmt, f"slipevo-{job.id}-{name}")
