"""``slipevo study status ID`` (``--json``), ``study list``, ``study cancel ID`` and ``study best
ID`` (the study's best rule set, in the format of ``slipevo best``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from clients.cli.best import BestFormatOption, BestOutOption
from clients.cli.remote import SubmittedByOption, TokenOption, UrlOption, connect
from clients.cli.study.follow import StudyIdArgument, counts_text, finished_jobs
from clients.defaults import DEFAULT_URL
from service.choices import BestFormat, StudyStatus

if TYPE_CHECKING:
    from service.schemas.studies import StudiesPublic, StudyPublic

#: The widest a table is drawn (a pipe has no width of its own).
TABLE_WIDTH = 160


def values_text(values: dict[str, Any]) -> str:
    """A variant's values on one line: ``body.mass=80, scenario.step_heights=[0, -0.5]`` (as
    the summary's CSV labels a group)."""
    from service.summaries import group_label

    return group_label(values)


def describe(study: StudyPublic) -> list[str]:
    """The summary lines of ``slipevo study status``."""
    counts = counts_text(study)
    lines = [
        f"study {study.id} ({study.name})",
        f"status      {study.status}",
        f"jobs        {finished_jobs(study)}/{study.variants} finished: {counts}",
        f"progress    generation {study.progress.generation}/{study.progress.total}",
    ]
    if study.eta_seconds is not None and not study.status.finished:
        lines.append(f"eta         {study.eta_seconds:.0f} s")
    lines.append(f"created     {study.created_at:%Y-%m-%d %H:%M:%S}")
    if study.submitted_by is not None:
        lines.append(f"by          {study.submitted_by}")
    if study.started_at is not None:
        lines.append(f"started     {study.started_at:%Y-%m-%d %H:%M:%S}")
    if study.finished_at is not None:
        lines.append(f"finished    {study.finished_at:%Y-%m-%d %H:%M:%S}")
    lines.append(f"budget      {study.budget.lane_steps:.3g} lane-steps")
    return lines


def jobs_table(study: StudyPublic) -> Table:
    """One row per job of the study: index, job id, variant, status, progress, best so far."""
    table = Table(title=f"jobs of study {study.id}")
    for column in ("#", "job", "variant", "status", "progress", "best"):
        table.add_column(column, no_wrap=column in ("#", "job"))
    for job in study.jobs:
        best = "" if job.best is None else (
            f"{job.best.success_rate:.2f}% / {job.best.mean_recovery:.2f}"
        )  # fmt: skip
        table.add_row(str(job.index), job.job_id, values_text(job.variant), str(job.status),
                      f"{job.progress.generation}/{job.progress.total}", best)  # fmt: skip
    return table


def status(
    study_id: StudyIdArgument,
    json_out: Annotated[bool, typer.Option("--json", help="Print the study as JSON.")] = False,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Show a study's status, counts per job status, progress and its jobs."""
    with connect(url, token) as client:
        study = client.study(study_id)
    if json_out:
        typer.echo(study.model_dump_json(indent=2))
        return
    out = Console(highlight=False, width=TABLE_WIDTH)
    for line in describe(study):
        out.print(line, markup=False, soft_wrap=True)
    out.print(jobs_table(study))


def studies_table(page: StudiesPublic) -> Table:
    """One row per study: id, name, who submitted it ("by", when any row has a submitter),
    status, jobs finished, progress, created."""
    shown = f"{page.offset + 1}–{page.offset + len(page.data)}" if page.data else "none"
    table = Table(title=f"studies {shown} of {page.count}")
    by = any(study.submitted_by for study in page.data)
    columns = ("id", "name", *(("by",) if by else ()), "status", "jobs", "progress", "created")
    for column in columns:
        table.add_column(column, no_wrap=column == "id")
    for study in page.data:
        table.add_row(
            study.id,
            study.name,
            *((study.submitted_by or "",) if by else ()),
            str(study.status),
            f"{finished_jobs(study)}/{study.variants}",
            f"{study.progress.generation}/{study.progress.total}",
            f"{study.created_at:%Y-%m-%d %H:%M:%S}",
        )
    return table


def list_studies(
    status: Annotated[
        str | None,
        typer.Option(
            "--status",
            metavar=f"[{'|'.join(StudyStatus)}]",
            help="Only these.",
        ),
    ] = None,
    name: Annotated[
        str | None,
        typer.Option("--name", help="Only studies whose name contains this (case aside)."),
    ] = None,
    offset: Annotated[int, typer.Option("--offset", min=0, help="Skip this many.")] = 0,
    limit: Annotated[int, typer.Option("--limit", min=1, max=100, help="At most this many.")] = 20,
    submitted_by: SubmittedByOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """List the service's studies, newest first."""
    with connect(url, token) as client:
        page = client.studies(
            status=status, name=name, offset=offset, limit=limit, submitted_by=submitted_by
        )
    Console(width=TABLE_WIDTH).print(studies_table(page))


def cancel(
    study_id: StudyIdArgument, url: UrlOption = DEFAULT_URL, token: TokenOption = None
) -> None:
    """Cancel every job of a study not yet finished (running ones after their generation)."""
    with connect(url, token) as client:
        study = client.cancel_study(study_id)
    counts = counts_text(study)
    if study.status.finished:
        typer.echo(f"study {study.id} {study.status} ({counts})")
    else:
        typer.echo(
            f"study {study.id} {study.status}: cancel requested; running jobs stop after their "
            f"current generation ({counts})"
        )


def best(
    study_id: StudyIdArgument,
    out: BestOutOption = None,
    format: BestFormatOption = BestFormat.JSON,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Print or download the study's best rule set: its best run's (as slipevo best)."""
    with connect(url, token) as client:
        text = client.study_best_text(study_id, format)
    if out is None:
        typer.echo(text, nl=False)
        return
    out.write_text(text)
    typer.echo(f"wrote {out}", err=True)


def register(app: typer.Typer) -> None:
    """Add ``study status``, ``list``, ``cancel`` and ``best`` to the app."""
    app.command("status")(status)
    app.command("list")(list_studies)
    app.command("cancel")(cancel)
    app.command("best")(best)
