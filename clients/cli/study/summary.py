"""``slipevo study summary ID``: a study's results as a table (``--json``, ``--csv``: the
service's own answer, ``GET /v1/studies/{id}/summary``).

One section per group (the variants equal in everything but the replicate axis), one row per
figure (success rate %, mean recovery in the runs' unit): runs finished of the group's runs,
mean ± sd, median, min–max, the group's best run's figure, and the difference of means from the
reference group with its bootstrap confidence interval and the two-sided Mann–Whitney U
p-value. Above the table: whether the study is complete (a running study is summarised over its
finished runs); below it: the study's best run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.study.follow import StudyIdArgument
from clients.cli.study.show import TABLE_WIDTH, values_text
from clients.defaults import DEFAULT_URL
from service.cli.errors import fail

if TYPE_CHECKING:
    from service.schemas.summaries import (
        Comparison,
        Described,
        GroupPublic,
        StudySummaryPublic,
    )

#: A figure not defined (no run finished, or sd of one run).
MISSING = "–"
#: The summary's figures: (field of a group, a run and a comparison; label; unit, None for the
#: group's recovery unit).
FIGURES: tuple[tuple[str, str, str | None], ...] = (
    ("success_rate", "success rate", "%"),
    ("mean_recovery", "mean recovery", None),
)


def number(value: float | None, digits: int = 2) -> str:
    """``12.35`` (``–`` for None)."""
    return MISSING if value is None else f"{value:.{digits}f}"


def signed(value: float | None, digits: int = 2) -> str:
    """``+1.25`` / ``-0.50`` (``–`` for None)."""
    return MISSING if value is None else f"{value:+.{digits}f}"


def p_text(value: float | None) -> str:
    """A p-value with three significant digits (``–`` for None)."""
    return MISSING if value is None else f"{value:.3g}"


def mean_sd(stats: Described) -> str:
    """``52.08 ± 3.61`` (the sd left out when undefined)."""
    if stats.mean is None:
        return MISSING
    return number(stats.mean) + ("" if stats.sd is None else f" ± {number(stats.sd)}")


def span(stats: Described) -> str:
    """``47.92–56.25`` (min–max)."""
    if stats.min is None:
        return MISSING
    return f"{number(stats.min)}–{number(stats.max)}"


def versus(comparison: Comparison | None) -> str:
    """``+4.17 [-2.08, +10.42]``: the difference of means and its confidence interval."""
    if comparison is None or comparison.difference is None:
        return MISSING
    interval = (
        "" if comparison.ci_low is None
        else f" [{signed(comparison.ci_low)}, {signed(comparison.ci_high)}]"
    )  # fmt: skip
    return signed(comparison.difference) + interval


def header(summary: StudySummaryPublic) -> str:
    """``study ID: 6/6 runs finished (complete)``, or the note of a study still running."""
    done = f"study {summary.study_id}: {summary.runs_finished}/{summary.runs_total} runs"
    if summary.complete:
        return f"{done} finished (complete)"
    return f"{done} finished so far (complete: false — the statistics are over these)"


def legend(summary: StudySummaryPublic) -> str:
    """What Δ and p mean, with the reference group and the bootstrap's settings."""
    boot = summary.bootstrap
    return (
        f"Δ: the group's mean − group {summary.reference}'s (the reference), with its "
        f"{boot.confidence:.0%} bootstrap CI ({boot.resamples} resamples, seed {boot.seed}); "
        f"p: two-sided Mann–Whitney U; n: runs finished of the group's; replicates over "
        f"{summary.replicate_over}"
    )


def group_rows(group: GroupPublic, reference: int) -> list[tuple[str, ...]]:
    """The table's two rows of a group: one per figure (label and n on the first only)."""
    label = f"{group.index}: {values_text(group.values)}"
    if group.index == reference:
        label += " (reference)"
    rows: list[tuple[str, ...]] = []
    for field, name, unit in FIGURES:
        stats: Described = getattr(group, field)
        versus_reference = group.versus_reference
        comparison = None if versus_reference is None else getattr(versus_reference, field)
        best = None if group.best is None else getattr(group.best, field)
        rows.append(
            (
                "" if rows else label,
                "" if rows else f"{group.n}/{group.runs_total}",
                f"{name} ({unit or group.recovery_unit})",
                mean_sd(stats),
                number(stats.median),
                span(stats),
                number(best),
                "" if versus_reference is None else versus(comparison),
                "" if versus_reference is None else p_text(comparison and comparison.p_value),
            )
        )
    return rows


#: The table's columns (left-aligned: the labels; right: the figures).
COLUMNS = ("group", "n", "figure", "mean ± sd", "median", "min–max", "best",
           "Δ vs reference [CI]", "p")  # fmt: skip


def summary_table(summary: StudySummaryPublic) -> Table:
    """The table of :mod:`this module <clients.cli.study.summary>`."""
    table = Table(title=header(summary), caption=legend(summary), caption_justify="left")
    for column in COLUMNS:
        table.add_column(column, justify="left" if column in ("group", "figure") else "right")
    for group in summary.groups:
        for row in group_rows(group, summary.reference):
            table.add_row(*row)
        table.add_section()
    return table


def best_line(summary: StudySummaryPublic) -> str | None:
    """The study's best run on one line (None before any run finished)."""
    run = summary.best
    if run is None:
        return None
    unit = summary.groups[run.group].recovery_unit
    return (
        f"best run: job {run.job_id} of group {run.group} ({summary.replicate_over} "
        f"{run.replicate}): success {run.success_rate:.2f}%, mean recovery "
        f"{run.mean_recovery:.2f} {unit} (generation {run.generation})"
    )


def summary(
    study_id: StudyIdArgument,
    reference: Annotated[
        int | None,
        typer.Option(
            "--reference", min=0, metavar="N", help="Compare with group N [default: the first]."
        ),
    ] = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the service's JSON summary instead.")
    ] = False,
    csv_out: Annotated[
        bool, typer.Option("--csv", help="Print the service's CSV (one row per group) instead.")
    ] = False,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Show a study's results: per group of replicates mean ± sd, median, best and the
    difference from the reference group with its CI and p-value."""
    if json_out and csv_out:
        fail("give --json or --csv, not both")
    from service.schemas.summaries import SummaryFormat

    with connect(url, token) as client:
        if json_out or csv_out:
            format = SummaryFormat.JSON if json_out else SummaryFormat.CSV
            text = client.study_summary_text(study_id, format, reference)
            typer.echo(text, nl=False)
            return
        result = client.study_summary(study_id, reference)
    out = Console(highlight=False, width=TABLE_WIDTH)
    out.print(summary_table(result))
    if result.note:
        out.print(f"note: {result.note}", markup=False, soft_wrap=True)
    line = best_line(result)
    if line is not None:
        hint = f"  (slipevo study best {result.study_id} -o best.json)"
        out.print(line + hint, markup=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``study summary`` to the app."""
    app.command("summary")(summary)
