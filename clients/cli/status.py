"""``slipevo status ID``: a job's status, progress, best so far and error (``--json``: as is)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from clients.cli.remote import JobIdArgument, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL

if TYPE_CHECKING:
    from service.schemas.jobs import JobPublic


def describe(job: JobPublic) -> list[str]:
    """The lines of ``slipevo status``."""
    lines = [
        f"job {job.id}" + (f" ({job.name})" if job.name else ""),
        f"status      {job.status}" + ("  (cancel requested)" if job.cancel_requested else ""),
        f"mode        {job.mode}, criterion {job.criterion}",
        f"progress    generation {job.progress.generation}/{job.progress.total}",
    ]
    if job.best is not None:
        lines.append(
            f"best        success {job.best.success_rate:.2f}%  mean recovery "
            f"{job.best.mean_recovery:.2f}  (generation {job.best.generation})"
        )
    lines.append(f"created     {job.created_at:%Y-%m-%d %H:%M:%S}")
    if job.submitted_by is not None:
        lines.append(f"by          {job.submitted_by}")
    if job.finished_at is not None:
        lines.append(f"finished    {job.finished_at:%Y-%m-%d %H:%M:%S}")
    lines.append(f"attempts    {len(job.attempts)}")
    if job.error:
        lines.append(f"error       {' '.join(job.error.split())}")
    return lines


def status(
    job_id: JobIdArgument,
    json_out: Annotated[bool, typer.Option("--json", help="Print the job as JSON.")] = False,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Show a job's status, progress and best rule set so far."""
    with connect(url, token) as client:
        job = client.job(job_id)
    if json_out:
        typer.echo(job.model_dump_json(indent=2))
        return
    out = Console(highlight=False)
    for line in describe(job):
        out.print(line, markup=False)


def register(app: typer.Typer) -> None:
    """Add ``status`` to the app."""
    app.command("status")(status)
