"""``slipevo genomes``: the best rule sets evaluated by any job, as a table."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

import sim
from clients.cli.ga import CriterionOption
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from worker.fitness import Criterion

if TYPE_CHECKING:
    from service.schemas.genomes import GenomesPublic


def genomes_table(found: GenomesPublic) -> Table:
    """One row per rule set: rank, job, genome, rendering, success, recovery, generation."""
    table = Table(title=f"best {found.count} rule sets")
    for column in ("#", "job", "genome", "rule set", "success", "mean recovery", "generation"):
        table.add_column(column)
    for rank, g in enumerate(found.data, start=1):
        table.add_row(
            str(rank),
            g.job_id,
            ",".join(f"{x:g}" for x in g.genome),
            g.rendering,
            f"{g.success_rate:.2f}%",
            f"{g.mean_recovery:.2f} {g.recovery_unit}",
            str(g.generation),
        )
    return table


def genomes(
    mode: Annotated[
        sim.Mode | None, typer.Option("--mode", case_sensitive=False, help="Only this mode.")
    ] = None,
    criterion: CriterionOption = Criterion.SUCCESS_RATE,
    top: Annotated[int, typer.Option("--top", min=1, max=100, help="How many.")] = 10,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """The best rule sets across all jobs, best first."""
    with connect(url, token) as client:
        found = client.genomes(mode=mode, criterion=criterion, limit=top)
    Console(width=200).print(genomes_table(found))


def register(app: typer.Typer) -> None:
    """Add ``genomes`` to the app."""
    app.command("genomes")(genomes)
