"""``slipevo study watch ID``: follow a study live until every job has finished (also
``slipevo study submit --wait``).

On a terminal a progress bar shows the generations done of all the study's jobs, the jobs
finished and the ETA (the service's, from the pace so far), with one bar per job for a study of
up to :data:`MAX_JOB_BARS` jobs; otherwise one line is printed on stderr whenever a job's status
or generation changes. The exit status is 0 when every job succeeded and 1 when any failed or
was cancelled.

The study is followed with long-polls (:meth:`clients.client.SlipevoClient.wait_study`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn

from clients.cli.remote import API_ERROR, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL, WAIT_SECONDS
from service.choices import MAX_WAIT_SECONDS, JobStatus, StudyStatus

if TYPE_CHECKING:
    from clients.client import SlipevoClient
    from service.schemas.studies import StudyOverviewPublic, StudyPublic

#: The most jobs shown with a bar each on a terminal (a larger study shows its total only).
MAX_JOB_BARS = 24

StudyIdArgument = Annotated[str, typer.Argument(metavar="ID", help="The study's id.")]
PollOption = Annotated[
    float,
    typer.Option(
        "--poll",
        min=0.05,
        max=MAX_WAIT_SECONDS,
        help="The longest the service holds one look at the study (it answers as soon as a "
        "job changes).",
    ),
]


def finished_jobs(study: StudyOverviewPublic) -> int:
    """How many of the study's jobs have finished (succeeded, failed or cancelled)."""
    return sum(count for status, count in study.counts.items() if status.finished)


def counts_text(study: StudyOverviewPublic, finished_only: bool = False) -> str:
    """``3 succeeded, 1 running`` (the statuses with jobs, in the statuses' order)."""
    return ", ".join(
        f"{count} {status}"
        for status, count in study.counts.items()
        if count and (status.finished or not finished_only)
    )


def progress_line(study: StudyPublic) -> str:
    """``study ID running: 3/12 jobs finished (3 succeeded), 2 running, generation 14/36, ETA
    42 s``."""
    counts = counts_text(study, finished_only=True)
    running = study.counts.get(JobStatus.RUNNING, 0)
    return (
        f"study {study.id} {study.status}: {finished_jobs(study)}/{study.variants} jobs finished"
        + (f" ({counts})" if counts else "")
        + f", {running} running, generation {study.progress.generation}/{study.progress.total}"
        + eta_text(study)
    )


def eta_text(study: StudyPublic) -> str:
    """``, ETA 42 s`` (the service's, from the pace so far), or "" without one or once done."""
    if study.eta_seconds is None or study.status.finished:
        return ""
    return f", ETA {study.eta_seconds:.0f} s"


class StudyProgress:
    """A context manager; :meth:`show` is the ``on_change`` of
    :meth:`SlipevoClient.wait_study`."""

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(stderr=True, highlight=False, soft_wrap=True)
        self.started = time.perf_counter()
        self.bar: Progress | None = None
        self.tasks: dict[str, TaskID] = {}
        if self.console.is_terminal:
            self.bar = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total} gen  {task.fields[state]}"),
                console=self.console,
            )

    def __enter__(self) -> StudyProgress:
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()

    def show(self, study: StudyPublic) -> None:
        """Show the study's new state: the bars, or one line (with the time since the start)."""
        if self.bar is None:
            elapsed = time.perf_counter() - self.started
            self.console.print(f"{progress_line(study)}  ({elapsed:.1f} s)", markup=False)
            return
        state = f"{finished_jobs(study)}/{study.variants} jobs finished{eta_text(study)}"
        self._task("study", f"study {study.id}", study.progress.total,
                   study.progress.generation, state)  # fmt: skip
        if study.variants > MAX_JOB_BARS:
            return
        for job in study.jobs:
            self._task(job.job_id, f"  #{job.index} {job.job_id}", job.progress.total,
                       job.progress.generation, str(job.status))  # fmt: skip

    def _task(self, key: str, label: str, total: int, done: int, state: str) -> None:
        assert self.bar is not None
        if key not in self.tasks:
            self.tasks[key] = self.bar.add_task(label, total=total, completed=0, state="")
        self.bar.update(self.tasks[key], total=total, completed=done, state=state)


def follow(client: SlipevoClient, study_id: str, poll: float) -> StudyPublic:
    """Watch the study until it finishes; report its end; exit 1 unless every job succeeded."""
    with StudyProgress() as view:
        study = client.wait_study(study_id, on_change=view.show, poll=poll)
    if study.status != StudyStatus.SUCCEEDED:
        typer.echo(f"error: study {study.id} {study.status} ({counts_text(study)})", err=True)
        raise typer.Exit(API_ERROR)
    typer.echo(
        f"study {study.id} succeeded: {study.variants} jobs, "
        f"{study.progress.generation} generations (slipevo study summary {study.id})"
    )
    return study


def watch(
    study_id: StudyIdArgument,
    poll: PollOption = WAIT_SECONDS,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Follow a study live until every job finished (exit 1 if any failed or was cancelled)."""
    with connect(url, token) as client:
        follow(client, study_id, poll)


def register(app: typer.Typer) -> None:
    """Add ``study watch`` to the app."""
    app.command("watch")(watch)
