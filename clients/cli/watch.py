"""``slipevo watch ID``: follow a job live until it finishes (also ``slipevo submit --wait``).

On a terminal a progress bar shows the generation, the best and mean fitness (success rate %
/ mean recovery) and the ETA; otherwise one line per generation is printed on stderr. The
exit status is 0 when the job succeeded and 1 when it failed or was cancelled.

The job is followed with long-polls (:meth:`clients.client.SlipevoClient.wait`): the service
answers as soon as the job changes, so every generation shows at once, and an idle job costs
one request per ``--poll`` seconds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from clients.cli.progress import GenerationProgress, figures_text
from clients.cli.remote import API_ERROR, JobIdArgument, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL, WAIT_SECONDS
from service.choices import MAX_WAIT_SECONDS, JobStatus

if TYPE_CHECKING:
    from clients.client import SlipevoClient
    from service.schemas.jobs import JobPublic

PollOption = Annotated[
    float,
    typer.Option(
        "--poll",
        min=0.05,
        max=MAX_WAIT_SECONDS,
        help="The longest the service holds one look at the job (it answers as soon as the job "
        "changes).",
    ),
]


class LiveView:
    """Renders a job's progress (see :mod:`clients.cli.progress`)."""

    def __init__(self, client: SlipevoClient, console: Console | None = None) -> None:
        self.client = client
        self.view = GenerationProgress(console)

    def __enter__(self) -> LiveView:
        self.view.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.view.__exit__(*exc)

    def figures(self, job: JobPublic) -> str:
        """Best and mean fitness of the job's last recorded generation ("" before one)."""
        if job.progress.generation == 0:
            return ""
        generations = self.client.generations(job.id).data
        if not generations:
            return ""
        last = generations[-1]
        best = job.best
        best_sr, best_rec = (
            (best.success_rate, best.mean_recovery)
            if best is not None
            else (last.best_success_rate, last.best_mean_recovery)
        )
        return figures_text(best_sr, best_rec, last.mean_success_rate, last.mean_mean_recovery)

    def update(self, job: JobPublic) -> None:
        """Show ``job``'s new state (the ``on_progress`` of :meth:`SlipevoClient.wait`)."""
        self.view.show(
            job.progress.generation, job.progress.total, self.figures(job),
            label=f"job {job.id} {job.status}: generation",
        )  # fmt: skip


def follow(client: SlipevoClient, job_id: str, poll: float) -> JobPublic:
    """Watch the job until it finishes; report its end; exit 1 unless it succeeded."""
    with LiveView(client) as view:
        job = client.wait(job_id, on_progress=view.update, poll=poll)
    out = Console(highlight=False)
    if job.status != JobStatus.SUCCEEDED:
        reason = f": {' '.join(job.error.split())}" if job.error else ""
        typer.echo(f"error: job {job.id} {job.status}{reason}", err=True)
        raise typer.Exit(API_ERROR)
    best = job.best
    out.print(f"job {job.id} succeeded after {job.progress.generation} generations")
    if best is not None:
        out.print(
            f"best: success {best.success_rate:.2f}%  mean recovery {best.mean_recovery:.2f}  "
            f"(generation {best.generation})"
        )
    return job


def watch(
    job_id: JobIdArgument,
    poll: PollOption = WAIT_SECONDS,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """Follow a job live until it finishes (exit 1 if it failed or was cancelled)."""
    with connect(url, token) as client:
        follow(client, job_id, poll)


def register(app: typer.Typer) -> None:
    """Add ``watch`` to the app."""
    app.command("watch")(watch)
