"""``slipevo cancel ID``: cancel a job (a running one stops after its current generation)."""

from __future__ import annotations

import typer

from clients.cli.remote import JobIdArgument, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import JobStatus


def cancel(job_id: JobIdArgument, url: UrlOption = DEFAULT_URL, token: TokenOption = None) -> None:
    """Cancel a queued or running job (exit 1 for a finished one)."""
    with connect(url, token) as client:
        job = client.cancel(job_id)
    if job.status == JobStatus.CANCELLED:
        typer.echo(f"job {job.id} cancelled")
    else:
        typer.echo(f"job {job.id} {job.status}: cancel requested, it stops after this generation")


def register(app: typer.Typer) -> None:
    """Add ``cancel`` to the app."""
    app.command("cancel")(cancel)
