"""The workers registry as job workers keep it (SQLite and PostgreSQL):

- in this process: a worker's registry times are the database's clock (the store's shift moves
  it hours ahead of this host's, and the worker's own clock is hours behind); a job succeeds when
  the registry's table is gone (every registry write only logs); a heartbeat that finds its row
  deleted registers again;
- real ``slipevo worker`` processes: registration fields, heartbeats, the jobs held while they
  run, SIGTERM's clean stop (``stopped_at``, gone at once); the counts after a known sequence of
  jobs (two succeed, one fails both its attempts) and ``--until-idle``'s clean stop; a worker
  killed with SIGKILL is alive until its lease ends, then gone at its last heartbeat + lease
  (the store's shift moves the database's clock on), and its job resumes on another worker.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
from collections.abc import Callable, Iterator
from datetime import timedelta
from importlib import metadata
from pathlib import Path

import pytest
from service_helpers import Clock, listed_worker, open_live_store, url_of
from small import slow_offline, small_settings
from sqlalchemy import text
from subprocesses import Processes, wait_for

from service import db
from service.jobworker import JobWorker
from service.records import JobStatus, Liveness, WorkerRecord
from service.registry import Registration
from service.settings import ServiceSettings
from service.store import Store, utcnow
from worker.run import Workers
from worker.settings import EvolutionSettings

LEASE = 30.0  # long: a loaded machine may delay a beat; the store's shift skips the wait
WORKER_ENV = {
    "SLIPEVO_LEASE_SECONDS": str(LEASE),
    "SLIPEVO_HEARTBEAT_SECONDS": "0.2",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_WORKERS": "local",
    "SLIPEVO_WORKER_NICE": "0",
    "SLIPEVO_MAX_ATTEMPTS": "2",
}
#: In this process: local evaluation, quick heartbeats.
SERVICE = ServiceSettings(
    lease_seconds=LEASE, heartbeat_seconds=0.05, poll_seconds=0.01, workers=Workers.LOCAL
)
#: Seconds a test waits for a worker process (start-up on a loaded 2-core machine is slow).
PATIENCE = 120


def long_job(generations: int) -> EvolutionSettings:
    """An offline evolution of about a second per generation."""
    return slow_offline(seed=5, population=16, starts=20, generations=generations)


def quick_job(seed: int) -> EvolutionSettings:
    return small_settings(generations=1, population=4, seed=seed)


def break_payload(store: Store, job_id: str) -> None:
    """Make the job's run raise (its stored settings unreadable): every attempt fails."""
    with store.engine.begin() as connection:
        connection.execute(
            text("UPDATE jobs SET payload = :payload WHERE id = :id"),
            {"payload": '{"unreadable": true}', "id": job_id},
        )


# -- in this process --------------------------------------------------------------------------


def test_registry_times_are_the_databases(make_store: Callable[..., Store], clock: Clock) -> None:
    """The store's clock is 6 h ahead of this host's, the worker's own 6 h behind: the row's
    every time is the store's."""
    reader = make_store()
    clock.advance(6 * 3600)
    job = reader.create_job(quick_job(seed=1))[0]
    worker = JobWorker(
        make_store(), SERVICE, worker_id="w", clock=lambda: utcnow() - timedelta(hours=6)
    )
    before = utcnow()
    worker.run(until_idle=True)
    assert reader.get_job(job.id).status == JobStatus.SUCCEEDED
    row = listed_worker(reader, "w")
    assert row is not None
    for moment in (row.started_at, row.heartbeat_at, row.stopped_at):
        assert moment is not None and moment - before > timedelta(hours=5, minutes=59)
    assert row.state == Liveness.GONE and row.gone_at == row.stopped_at
    assert (row.jobs, row.jobs_finished, row.jobs_failed) == ((), 1, 0)
    assert (row.host, row.pid, row.workers, row.concurrency) == (
        socket.gethostname(),
        os.getpid(),
        "local",
        1,
    )


def test_a_job_succeeds_without_the_registry_table(
    database_url: str, store: Store, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.WARNING, logger="slipevo.registry")
    job = store.create_job(quick_job(seed=2))[0]
    with store.engine.begin() as connection:
        connection.execute(text("DROP TABLE workers"))
    JobWorker(store, SERVICE, worker_id="w").run(until_idle=True)
    assert store.get_job(job.id).status == JobStatus.SUCCEEDED
    failed = [r.getMessage() for r in caplog.records]
    assert any("registry's registration failed" in m for m in failed), failed
    assert any("registry's stop failed" in m for m in failed), failed


def test_a_deleted_row_is_registered_again(store: Store) -> None:
    """A heartbeat that finds no row registers again (with the counts the worker has)."""
    registration = Registration(store, "w", SERVICE, 3, "local", held=lambda: ["j"])
    with registration:
        registration.job_finished()
        wait_for(lambda: (row := listed_worker(store, "w")) and row.jobs_finished == 1, 10)
        with store.engine.begin() as connection:
            connection.execute(text("DELETE FROM workers"))
        registration.attempt_failed()
        again = wait_for(lambda: (row := listed_worker(store, "w")) and row.jobs_failed and row, 10)
        assert (again.jobs, again.jobs_finished, again.jobs_failed) == (("j",), 1, 1)
        assert again.concurrency == 3 and again.state == Liveness.ALIVE
    stopped = listed_worker(store, "w")
    assert stopped is not None and stopped.stopped_at is not None and stopped.jobs == ()


# -- real worker processes --------------------------------------------------------------------


@pytest.fixture(params=["sqlite", "postgresql"])
def live_store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Store]:
    yield from open_live_store(request.param, tmp_path)


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=WORKER_ENV)
    yield running
    running.stop_all(graceful=False)


def registered(store: Store, pid: int) -> Callable[[], WorkerRecord | None]:
    """The registry's row of the worker process ``pid`` (None: not registered yet)."""
    return lambda: next((w for w in store.list_workers() if w.pid == pid), None)


def holding(store: Store, pid: int, job_id: str) -> Callable[[], WorkerRecord | None]:
    """The row of worker ``pid`` once it says it holds ``job_id``."""
    row = registered(store, pid)

    def found() -> WorkerRecord | None:
        now = row()
        return now if now is not None and now.jobs == (job_id,) else None

    return found


def shifted(store: Store, seconds: float) -> Store:
    """A store on the same database whose clock is ``seconds`` ahead."""
    return Store(db.make_engine(url_of(store)), shift=lambda: timedelta(seconds=seconds))


@pytest.mark.slow
def test_a_worker_process_registers_beats_and_stops_on_sigterm(
    live_store: Store, processes: Processes
) -> None:
    job = live_store.create_job(long_job(generations=30))[0]
    worker = processes.start("worker", "--database-url", url_of(live_store), "--concurrency", "2")
    log = lambda: processes.log(worker)  # noqa: E731
    first = wait_for(holding(live_store, worker.pid, job.id), PATIENCE, log)
    assert first.state == Liveness.ALIVE and first.gone_at is None and first.stopped_at is None
    assert first.id.startswith(f"{socket.gethostname()}:{worker.pid}:")
    assert (first.host, first.version) == (socket.gethostname(), metadata.version("slipevo"))
    assert (first.concurrency, first.workers, first.ray_cpus) == (2, "local", None)
    assert first.lease_seconds == LEASE and first.started_at <= first.heartbeat_at
    assert live_store.get_job(job.id).attempts[-1].worker_id == first.id
    beat = lambda: listed_worker(live_store, first.id).heartbeat_at > first.heartbeat_at  # type: ignore[union-attr]  # noqa: E731
    wait_for(beat, 10, log)  # heart-beats on

    worker.send_signal(signal.SIGTERM)
    assert worker.wait(60) == 0, log()
    stopped = listed_worker(live_store, first.id)
    assert stopped is not None and stopped.state == Liveness.GONE
    assert stopped.stopped_at is not None and stopped.gone_at == stopped.stopped_at
    assert stopped.jobs == () and (stopped.jobs_finished, stopped.jobs_failed) == (0, 0)
    assert live_store.get_job(job.id).status == JobStatus.QUEUED  # given back, as before
    assert [w.id for w in live_store.list_workers(0)] == []


@pytest.mark.slow
def test_counts_after_a_known_sequence_and_until_idle_stop(
    live_store: Store, processes: Processes
) -> None:
    """Two jobs succeed, one fails both its attempts (SLIPEVO_MAX_ATTEMPTS 2)."""
    jobs = [live_store.create_job(quick_job(seed=seed))[0] for seed in (1, 2, 3)]
    break_payload(live_store, jobs[1].id)
    worker = processes.start("worker", "--database-url", url_of(live_store), "--until-idle")
    assert worker.wait(PATIENCE) == 0, processes.log(worker)
    statuses = [live_store.get_job(job.id).status for job in jobs]
    assert statuses == [JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.SUCCEEDED]
    row = registered(live_store, worker.pid)()
    assert row is not None, processes.log(worker)
    assert (row.jobs_finished, row.jobs_failed, row.jobs) == (2, 2, ())
    assert row.state == Liveness.GONE and row.stopped_at is not None
    assert row.gone_at == row.stopped_at


@pytest.mark.slow
def test_a_killed_worker_is_gone_after_its_lease_and_its_job_resumes(
    live_store: Store, processes: Processes
) -> None:
    job = live_store.create_job(long_job(generations=4))[0]
    killed = processes.start("worker", "--database-url", url_of(live_store))
    held = wait_for(holding(live_store, killed.pid, job.id), PATIENCE, processes.output)
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    dead = listed_worker(live_store, held.id)
    assert dead is not None and dead.state == Liveness.ALIVE  # within its lease still
    assert dead.jobs == (job.id,) and dead.stopped_at is None
    ahead = shifted(live_store, LEASE + 0.5)  # the database's clock after the lease
    try:
        gone = listed_worker(ahead, held.id)
    finally:
        ahead.close()
    assert gone is not None and gone.state == Liveness.GONE and gone.stopped_at is None
    assert gone.gone_at == gone.heartbeat_at + timedelta(seconds=LEASE)

    resumer = processes.start("worker", "--database-url", url_of(live_store), "--until-idle")
    assert resumer.wait(PATIENCE) == 0, processes.log(resumer)
    done = live_store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED, done.error
    row = registered(live_store, resumer.pid)()
    assert row is not None and (row.jobs_finished, row.jobs_failed) == (1, 0)
    assert [a.worker_id for a in done.attempts] == [held.id, row.id]
    listed = {w.id: w for w in live_store.list_workers()}
    assert listed[held.id].stopped_at is None and listed[held.id].jobs == (job.id,)
