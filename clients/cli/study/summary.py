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

from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from clients.cli.errors import fail
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.study.follow import StudyIdArgument
from clients.cli.study.show import TABLE_WIDTH, values_text
from clients.defaults import DEFAULT_URL

if TYPE_CHECKING:
    from service.schemas.summaries import StudySummaryPublic

#: A figure not defined (no run finished, or sd of one run).
MISSING = "–"
#: The summary's figures: (field of a group, a run and a comparison; label; unit or None for the
#: summary's recovery unit; digits shown).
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


def mean_sd(stats: Any) -> str:
    """``52.08 ± 3.61`` (the sd left out when undefined)."""
    if stats is None or stats.mean is None:
        return MISSING
    return number(stats.mean) + ("" if stats.sd is None else f" ± {number(stats.sd)}")


def span(stats: Any) -> str:
    """``47.92–56.25`` (min–max)."""
    if stats is None or stats.min is None:
        return MISSING
    return f"{number(stats.min)}–{number(stats.max)}"


def versus(comparison: Any) -> str:
    """``+4.17 [-2.08, +10.42]``: the difference of means and its confidence interval."""
    if comparison is None or comparison.difference is None:
        return MISSING
    interval = (
        "" if comparison.ci_low is None
        else f" [{signed(comparison.ci_low)}, {signed(comparison.ci_high)}]"
    )  # fmt: skip
    return signed(comparison.difference) + interval


def header(summary: StudySummaryPublic) -> str:
    """``study ID: 6/6 runs finished (complete)`` or the note of a study still running."""
    state = (
        "complete"
        if summary.complete
        else "complete: false — the statistics are over the runs finished so far"
    )
    done = f"{summary.runs_finished}/{summary.runs_total} runs finished"
    return f"study {summary.study_id}: {done} ({state})"


def legend(summary: StudySummaryPublic) -> str:
    """What Δ and p mean, with the reference group and the bootstrap's settings."""
    boot = summary.bootstrap
    return (
        f"Δ: group mean − group {summary.reference}'s (the reference) with its "
        f"{boot.confidence:.0%} bootstrap CI ({boot.resamples} resamples, seed {boot.seed}); "
        f"p: two-sided Mann–Whitney U; replicates over {summary.replicate_over}"
    )


def summary_table(summary: StudySummaryPublic) -> Table:
    """The table of :mod:`this module <clients.cli.study.summary>`."""
    table = Table(title=header(summary), caption=legend(summary), caption_justify="left")
    for column in ("group", "n", "figure", "mean ± sd", "median", "min–max", "best",
                   "Δ vs reference [CI]", "p"):  # fmt: skip
        table.add_column(column, justify="left" if column in ("group", "figure") else "right")
    for group in summary.groups:
        label = f"{group.index}: {values_text(group.values)}"
        if group.index == summary.reference:
            label += " (reference)"
        for row, (field, name, unit) in enumerate(FIGURES):
            stats = getattr(group, field)
            comparison = (
                None if group.versus_reference is None
                else getattr(group.versus_reference, field)
            )  # fmt: skip
            best = None if group.best is None else getattr(group.best, field)
            table.add_row(
                label if row == 0 else "",
                f"{group.n}/{group.runs_total}" if row == 0 else "",
                f"{name} ({unit or summary.recovery_unit})",
                mean_sd(stats),
                number(None if stats is None else stats.median),
                span(stats),
                number(best),
                versus(comparison) if group.versus_reference is not None else "",
                p_text(None if comparison is None else comparison.p_value),
            )
        table.add_section()
    return table


def best_line(summary: StudySummaryPublic) -> str | None:
    """The study's best run on one line (None before any run finished)."""
    run = summary.best
    if run is None:
        return None
    group = next((g for g in summary.groups if any(r.job_id == run.job_id for r in g.runs)), None)
    where = "" if group is None else f" of group {group.index}"
    return (
        f"best run{where}: job {run.job_id} ({summary.replicate_over} {run.replicate}): "
        f"success {run.success_rate:.2f}%, mean recovery {run.mean_recovery:.2f} "
        f"{summary.recovery_unit} (generation {run.generation})"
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
    with connect(url, token) as client:
        if json_out or csv_out:
            text = client.study_summary_text(study_id, "json" if json_out else "csv", reference)
            typer.echo(text, nl=False)
            return
        result = client.study_summary(study_id, reference)
    out = Console(highlight=False, width=TABLE_WIDTH)
    out.print(summary_table(result))
    line = best_line(result)
    if line is not None:
        out.print(line + f"  (slipevo study best {result.study_id} -o best.json)", markup=False)


def register(app: typer.Typer) -> None:
    """Add ``study summary`` to the app."""
    app.command("summary")(summary)
