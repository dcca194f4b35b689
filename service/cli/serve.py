"""``slipevo serve``: the REST API (OpenAPI at /docs) and, by default, an embedded job worker.

The worker is a child process (``slipevo worker``, running up to ``--concurrency`` jobs at
once) on the same database; it stops when the server stops (within seconds: every running job
goes back to the queue at its last checkpoint) or when the server process is gone. When it
dies, ``serve`` logs it and starts a new one (:mod:`service.cli.supervisor`, with a backoff
while it keeps dying); ``/healthz`` answers 503 while it is down. The database must be at this
slipevo's schema revision (``slipevo db upgrade``): ``serve`` refuses to start otherwise.

Safe by default: on an address other than loopback (127.0.0.0/8, ::1, ``localhost``) the
service refuses to start while it would be open — no ``SLIPEVO_API_TOKEN`` and no token ever
created in its database (``slipevo token create``; a revoked one counts: the service stays
closed once a token was created, see :mod:`service.auth`) — unless ``--allow-unauthenticated``
is given; an empty or blank token is a start-up error (it would lock every client out).
"""

from __future__ import annotations

import ipaddress
import logging
import os
import signal
import subprocess
import sys
from types import FrameType
from typing import TYPE_CHECKING, Annotated

import typer

from service.cli.errors import fail
from service.cli.jobworker import (
    ConcurrencyOption,
    DatabaseUrlOption,
    DataDirOption,
    LogFormatOption,
    RayCpusOption,
    WorkersOption,
    service_settings,
)
from service.cli.schema import engine_for, require_schema

if TYPE_CHECKING:
    from service.settings import ServiceSettings

log = logging.getLogger("slipevo.serve")
#: Seconds the server waits for open requests (a long-poll holds one up to a minute) on stop.
GRACEFUL_SECONDS = 5


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (a name other than ``localhost`` is not)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_exposure(host: str, settings: ServiceSettings, allow_unauthenticated: bool) -> None:
    """Refuse to serve a non-loopback address while the service would be open (one line, exit
    status 2): without ``SLIPEVO_API_TOKEN`` and without any token in the database."""
    if settings.api_token is not None or allow_unauthenticated or is_loopback(host):
        return
    if not database_has_tokens(settings.url):
        fail(
            f"refusing to serve on {host} without an API token: anyone who can reach it could "
            "submit and cancel jobs; set SLIPEVO_API_TOKEN or create a token (slipevo token "
            "create NAME --role admin), or pass --allow-unauthenticated"
        )


def database_has_tokens(url: str) -> bool:
    """Whether the API on this database asks every request for a token (a token was created
    in it: :meth:`service.store.Store.has_tokens`); False for a database not at this slipevo's
    revision (``serve`` refuses it next)."""
    from service import db
    from service.store import Store

    with engine_for(url) as engine:
        try:
            db.check_schema(engine)
        except db.SchemaVersionError:
            return False
        store = Store(engine)
        try:
            return store.has_tokens()
        finally:
            store.close()


def serve(
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option("--port", min=0, max=65535, help="Port.")] = 8000,
    worker: Annotated[
        bool, typer.Option("--worker/--no-worker", help="Run an embedded job worker.")
    ] = True,
    database_url: DatabaseUrlOption = None,
    data_dir: DataDirOption = None,
    workers: WorkersOption = None,
    ray_cpus: RayCpusOption = None,
    concurrency: ConcurrencyOption = None,
    shutdown_timeout: Annotated[
        float,
        typer.Option(
            "--shutdown-timeout", min=0, help="Seconds the worker may take to stop gracefully."
        ),
    ] = 300.0,
    access_log: Annotated[
        bool,
        typer.Option(
            "--access-log/--no-access-log",
            help="Log every request (off by default: pollers would fill the log and slow it).",
        ),
    ] = False,
    log_format: LogFormatOption = None,
    allow_unauthenticated: Annotated[
        bool,
        typer.Option(
            "--allow-unauthenticated",
            help="Serve a non-loopback address without SLIPEVO_API_TOKEN (open to anyone who "
            "can reach it).",
        ),
    ] = False,
) -> None:
    """Run the job service: the API on HOST:PORT and, unless --no-worker, a job worker."""
    settings = service_settings(
        database_url=database_url,
        data_dir=data_dir,
        workers=workers,
        ray_cpus=ray_cpus,
        worker_concurrency=concurrency,
        log_format=log_format,
    )
    check_exposure(host, settings, allow_unauthenticated)
    require_schema(settings.url, "serve")  # before the worker and the app start
    from service import logs

    logs.configure(settings.log_format)
    from service.cli.supervisor import Supervisor  # the web stack: only for this command

    supervisor = Supervisor(lambda: start_worker(settings)) if worker else None
    signals: list[int] = []

    def remember(signum: int, frame: FrameType | None) -> None:
        signals.append(signum)  # uvicorn re-raises the signal it stopped for: end normally

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, remember)
    import uvicorn  # the web stack: only for the command that serves

    from service.app import create_app

    try:
        config = uvicorn.Config(
            create_app(settings, embedded_worker=None if supervisor is None else supervisor.report),
            host=host,
            port=port,
            access_log=access_log,
            log_config=logs.uvicorn_log_config(settings.log_format),
            timeout_graceful_shutdown=GRACEFUL_SECONDS,
        )
        server = uvicorn.Server(config)
        server.run()
    finally:
        if supervisor is not None:
            stop_worker(supervisor.close(), shutdown_timeout)


def start_worker(settings: ServiceSettings) -> subprocess.Popen[bytes]:
    """``slipevo worker`` as a child process on the same settings."""
    command = [sys.executable, "-m", "clients.cli", "worker", "--parent-pid", str(os.getpid())]
    env = dict(
        os.environ,
        SLIPEVO_DATABASE_URL=settings.url,
        SLIPEVO_WORKERS=settings.workers,
        SLIPEVO_WORKER_CONCURRENCY=str(settings.worker_concurrency),
        SLIPEVO_LOG_FORMAT=settings.log_format,
    )
    if settings.ray_cpus is not None:
        env["SLIPEVO_RAY_CPUS"] = str(settings.ray_cpus)
    log.info(
        "starting the embedded worker (%s, %d jobs at once)",
        settings.workers,
        settings.worker_concurrency,
    )
    return subprocess.Popen(command, env=env)


def stop_worker(child: subprocess.Popen[bytes], timeout: float) -> None:
    """SIGTERM the worker and wait for it; kill it after ``timeout`` seconds."""
    if child.poll() is not None:
        return
    child.send_signal(signal.SIGTERM)
    try:
        child.wait(timeout)
    except subprocess.TimeoutExpired:
        log.warning("the worker did not stop in %.0f s: killed", timeout)
        child.kill()
        child.wait()


def register(app: typer.Typer) -> None:
    """Add ``serve`` to the app."""
    app.command("serve")(serve)
