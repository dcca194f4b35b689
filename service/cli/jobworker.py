"""``slipevo worker``: claim queued jobs from the service's database and run them.

Evaluates on Ray by default (the cluster at ``RAY_ADDRESS``, or a local one started once for
all jobs) or in this process (``--workers local``). ``--concurrency N`` runs up to N jobs at once
(each its own claim and heartbeat, all on the one Ray connection or the local threads). SIGTERM
or Ctrl-C stops the worker within seconds (between kernel calls): every running job goes back to
the queue at its last checkpoint (a second signal ends the process at once; the jobs' leases
then expire and another worker resumes them). The database must be at this slipevo's schema
revision (``slipevo db upgrade``).
"""

from __future__ import annotations

import logging
import os
import signal
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Annotated, Any

import typer
from pydantic import ValidationError

from service.choices import MAX_WORKER_CONCURRENCY, WORKER_CONCURRENCY, LogFormat
from service.cli.errors import fail
from service.cli.schema import require_schema
from worker.run import Workers

if TYPE_CHECKING:
    from service.jobworker import JobWorker
    from service.settings import ServiceSettings  # pydantic-settings: only for a command

SERVICE_PANEL = "Service (default: the SLIPEVO_* environment variables)"

DatabaseUrlOption = Annotated[
    str | None,
    typer.Option(
        "--database-url",
        help="SQLAlchemy URL, e.g. postgresql+psycopg://user@host/db [SLIPEVO_DATABASE_URL; "
        "default: SQLite in --data-dir].",
        rich_help_panel=SERVICE_PANEL,
    ),
]
DataDirOption = Annotated[
    Path | None,
    typer.Option(
        "--data-dir",
        file_okay=False,
        help="Folder of the SQLite database [SLIPEVO_DATA_DIR; default ./data].",
        rich_help_panel=SERVICE_PANEL,
    ),
]
WorkersOption = Annotated[
    Workers | None,
    typer.Option(
        "--workers",
        case_sensitive=False,
        help="ray: the cluster at RAY_ADDRESS or a local one; local: this process "
        "[SLIPEVO_WORKERS; default ray].",
        rich_help_panel=SERVICE_PANEL,
    ),
]
RayCpusOption = Annotated[
    int | None,
    typer.Option(
        "--ray-cpus", min=1, help="CPUs of a local Ray cluster.", rich_help_panel=SERVICE_PANEL
    ),
]
#: Checked by the settings' bounds (``ServiceSettings.worker_concurrency``), named in the help.
ConcurrencyOption = Annotated[
    int | None,
    typer.Option(
        "--concurrency",
        help=f"Jobs one worker runs at once, 1–{MAX_WORKER_CONCURRENCY} "
        f"[SLIPEVO_WORKER_CONCURRENCY; default {WORKER_CONCURRENCY}].",
        rich_help_panel=SERVICE_PANEL,
    ),
]

LogFormatOption = Annotated[
    LogFormat | None,
    typer.Option(
        "--log-format",
        case_sensitive=False,
        help="plain: lines of text; json: one JSON object per line, with the job, worker, "
        "generation and request ids [SLIPEVO_LOG_FORMAT; default plain].",
        rich_help_panel=SERVICE_PANEL,
    ),
]


def service_settings(**overrides: Any) -> ServiceSettings:
    """The environment's settings with the options that were given; a bad one ends the
    command with one line naming its variable (exit status 2)."""
    from service.settings import ServiceSettings

    try:
        return ServiceSettings(**{k: v for k, v in overrides.items() if v is not None})
    except ValidationError as exc:
        reasons = [
            f"SLIPEVO_{'_'.join(str(p) for p in error['loc']).upper()}: "
            f"{error['msg'].removeprefix('Value error, ')}"
            for error in exc.errors()
        ]
        fail("; ".join(reasons))


def run_worker(
    settings: ServiceSettings,
    *,
    until_idle: bool = False,
    worker_id: str | None = None,
    parent_pid: int | None = None,
) -> None:
    """Open the store (refused in one line unless its schema is at this slipevo's revision) and
    run a job worker until it is stopped."""
    from service.jobworker import JobWorker, ray_session  # the store and Ray: only for a worker
    from service.queue import RetryStrategy
    from service.store import Store

    lower_priority(settings.worker_nice)  # before any thread starts: they all inherit it
    require_schema(settings.url, "worker")
    retry = RetryStrategy(
        settings.max_attempts,
        settings.retry_wait_seconds,
        max_worker_deaths=settings.max_worker_deaths,
    )
    store = Store.open(settings.url, retry=retry)
    try:
        worker = JobWorker(store, settings, worker_id=worker_id, parent_pid=parent_pid)
        with ray_session(worker.workers, settings.ray_cpus):
            stop_on_signals(worker)
            worker.run(until_idle=until_idle)
    finally:
        store.close()


def lower_priority(nice: int) -> None:
    """Run this process (and the threads and processes it starts from now on) at ``nice`` at
    least: the kernel then yields the CPU to an API server on the same machine."""
    current = os.getpriority(os.PRIO_PROCESS, 0)
    if nice > current:
        os.setpriority(os.PRIO_PROCESS, 0, nice)


def stop_on_signals(worker: JobWorker) -> None:
    """SIGTERM and SIGINT stop ``worker`` (every running job goes back to the queue at its last
    checkpoint); a second one kills."""

    def handle(signum: int, frame: FrameType | None) -> None:
        logging.getLogger("slipevo.jobworker").warning(
            "signal %d: stopping; the running jobs go back to the queue", signum
        )
        worker.stop.set()
        signal.signal(signum, signal.SIG_DFL)

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, handle)


def worker(
    database_url: DatabaseUrlOption = None,
    data_dir: DataDirOption = None,
    workers: WorkersOption = None,
    ray_cpus: RayCpusOption = None,
    concurrency: ConcurrencyOption = None,
    until_idle: Annotated[
        bool, typer.Option("--until-idle", help="Exit when no job is left to run.")
    ] = False,
    worker_id: Annotated[
        str | None, typer.Option("--worker-id", help="Default: host:pid:random.")
    ] = None,
    parent_pid: Annotated[int | None, typer.Option("--parent-pid", hidden=True)] = None,
    log_format: LogFormatOption = None,
) -> None:
    """Claim queued jobs and run them, checkpointing every generation."""
    from service import logs

    settings = service_settings(
        database_url=database_url,
        data_dir=data_dir,
        workers=workers,
        ray_cpus=ray_cpus,
        worker_concurrency=concurrency,
        log_format=log_format,
    )
    logs.configure(settings.log_format)
    run_worker(settings, until_idle=until_idle, worker_id=worker_id, parent_pid=parent_pid)


def register(app: typer.Typer) -> None:
    """Add ``worker`` to the app."""
    app.command("worker")(worker)
