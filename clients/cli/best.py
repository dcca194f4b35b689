"""``slipevo best ID``: a job's best rule set, as JSON or CSV, on stdout or in a file (-o)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clients.cli.remote import JobIdArgument, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import BestFormat

#: The options of a best rule set's download (``best``, ``study best``).
BestOutOption = Annotated[
    Path | None, typer.Option("-o", "--out", dir_okay=False, help="Write it to this file.")
]
BestFormatOption = Annotated[
    BestFormat, typer.Option("--format", case_sensitive=False, help="json or csv.")
]


def best(
    job_id: JobIdArgument,
    out: BestOutOption = None,
    format: BestFormatOption = BestFormat.JSON,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Print or download a job's best rule set (as GET /v1/jobs/ID/best)."""
    with connect(url, token) as client:
        if out is None:
            typer.echo(client.best_text(job_id, format), nl=False)
            return
        client.download_best(job_id, out, format)
    typer.echo(f"wrote {out}", err=True)


def register(app: typer.Typer) -> None:
    """Add ``best`` to the app."""
    app.command("best")(best)
