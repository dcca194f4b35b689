"""``slipevo jobs``: the service's jobs, newest first, as a table."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

import sim
from clients.cli.remote import SubmittedByOption, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import JobStatus

if TYPE_CHECKING:
    from service.schemas.jobs import JobsPublic


def jobs_table(page: JobsPublic) -> Table:
    """One row per job: id, name, who submitted it ("by", when any row has a submitter),
    status, mode, criterion, progress, best, created."""
    shown = f"{page.offset + 1}–{page.offset + len(page.data)}" if page.data else "none"
    table = Table(title=f"jobs {shown} of {page.count}")
    by = any(job.submitted_by for job in page.data)
    columns = ("id", "name", *(("by",) if by else ()), "status", "mode", "criterion",
               "progress", "best", "created")  # fmt: skip
    for column in columns:
        table.add_column(column, no_wrap=column == "id")
    for job in page.data:
        best = "" if job.best is None else f"{job.best.success_rate:.2f}%"
        table.add_row(
            job.id,
            job.name or "",
            *((job.submitted_by or "",) if by else ()),
            str(job.status),
            str(job.mode),
            str(job.criterion),
            f"{job.progress.generation}/{job.progress.total}",
            best,
            f"{job.created_at:%Y-%m-%d %H:%M:%S}",
        )
    return table


def jobs(
    status: Annotated[
        JobStatus | None, typer.Option("--status", case_sensitive=False, help="Only these.")
    ] = None,
    mode: Annotated[
        sim.Mode | None, typer.Option("--mode", case_sensitive=False, help="Only this mode.")
    ] = None,
    offset: Annotated[int, typer.Option("--offset", min=0, help="Skip this many.")] = 0,
    limit: Annotated[int, typer.Option("--limit", min=1, max=200, help="At most this many.")] = 50,
    submitted_by: SubmittedByOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """List the service's jobs, newest first."""
    with connect(url, token) as client:
        page = client.jobs(
            status=status, mode=mode, offset=offset, limit=limit, submitted_by=submitted_by
        )
    Console(width=160).print(jobs_table(page))


def register(app: typer.Typer) -> None:
    """Add ``jobs`` to the app."""
    app.command("jobs")(jobs)
