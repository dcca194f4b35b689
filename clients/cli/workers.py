"""``slipevo workers``: the job workers the service's registry knows, as a table (``--json``:
as the API answers): every alive one and those gone within ``--gone-within`` seconds."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from clients.cli.remote import TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import GONE_WITHIN_SECONDS, Liveness

if TYPE_CHECKING:
    from service.schemas.workers import WorkerPublic, WorkersPublic

COLUMNS = ("id", "state", "host", "pid", "version", "workers", "jobs", "finished", "failed",
           "started", "last heard", "gone at")  # fmt: skip


def _time(moment: datetime | None) -> str:
    return "" if moment is None else f"{moment:%Y-%m-%d %H:%M:%S}"


def _kind(worker: WorkerPublic) -> str:
    """``local``, or ``ray`` with its cluster's CPUs."""
    if worker.ray_cpus is None:
        return worker.workers
    return f"{worker.workers} ({worker.ray_cpus:g} CPUs)"


def workers_table(page: WorkersPublic) -> Table:
    """One row per worker: its id, state, host, PID, version, kind, jobs held of its
    concurrency (and their ids), counts and times (the database's, UTC)."""
    alive = sum(w.state == Liveness.ALIVE for w in page.data)
    table = Table(
        title=f"workers: {alive} alive, {len(page.data) - alive} gone",
        caption="times: the database's clock, UTC",
    )
    for column in COLUMNS:
        table.add_column(column, no_wrap=column in ("id", "state"))
    for worker in page.data:
        held = f"{len(worker.jobs)}/{worker.concurrency}"
        table.add_row(
            worker.id,
            str(worker.state),
            worker.host,
            str(worker.pid),
            worker.version,
            _kind(worker),
            "\n".join([held, *worker.jobs]),
            str(worker.jobs_finished),
            str(worker.jobs_failed),
            _time(worker.started_at),
            _time(worker.heartbeat_at),
            _time(worker.gone_at),
        )
    return table


def workers(
    gone_within: Annotated[
        float,
        typer.Option(
            "--gone-within",
            min=0,
            help="List the workers gone within this many seconds too (the alive ones always).",
        ),
    ] = GONE_WITHIN_SECONDS,
    json_out: Annotated[bool, typer.Option("--json", help="Print the answer as JSON.")] = False,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """List the job workers: alive ones, and those gone lately (with when)."""
    with connect(url, token) as client:
        page = client.workers(gone_within=gone_within)
    if json_out:
        typer.echo(page.model_dump_json(indent=2))
        return
    Console(width=200).print(workers_table(page))


def register(app: typer.Typer) -> None:
    """Add ``workers`` to the app."""
    app.command("workers")(workers)
