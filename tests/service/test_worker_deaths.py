"""A dead worker is not a failed attempt (real worker processes, SQLite and PostgreSQL).

- a job whose standalone worker is killed (SIGKILL) at five random moments of its first
  generation, with ``SLIPEVO_MAX_ATTEMPTS=3``, still succeeds, with the genome of an
  uninterrupted run;
- a job that kills every worker that runs it (``crashing_cli``: a test-only CLI whose evolutions
  ``os._exit`` in their first generation) fails after ``SLIPEVO_MAX_WORKER_DEATHS`` deaths in a
  row, with an error that says it is a poison job.
"""

from __future__ import annotations

import random
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from crashing_cli import EXIT_STATUS
from service_helpers import open_live_store, url_of
from small import slow_offline
from subprocesses import Processes, wait_for

from service.records import AttemptOutcome, JobStatus
from service.store import Store
from worker.ga import evolve
from worker.run import evaluator_for
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

WORKER_ENV = {
    "SLIPEVO_LEASE_SECONDS": "2",
    "SLIPEVO_HEARTBEAT_SECONDS": "0.3",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_WORKERS": "local",
    "SLIPEVO_MAX_ATTEMPTS": "3",
}
KILLS = 5
#: The latest moment after a claim at which a worker is killed, s (the issue's 0–0.6 s).
LATEST_KILL = 0.6


def first_generation_job(seed: int) -> EvolutionSettings:
    """Two generations of 16 genomes on 20 × 20 offline starts, so that a kill within 0.6 s of
    a claim lands in the first (the test checks that it did)."""
    return slow_offline(seed=seed, population=16, starts=20, generations=2)


@pytest.fixture(params=["sqlite", "postgresql"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Store]:
    yield from open_live_store(request.param, tmp_path)


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=WORKER_ENV)
    yield running
    running.stop_all(graceful=False)


def test_worker_deaths_do_not_wear_a_job_out(store: Store, processes: Processes) -> None:
    settings = first_generation_job(seed=3)
    job = store.create_job(settings)[0]
    draw = random.Random(23)
    moments = [draw.uniform(0, LATEST_KILL) for _ in range(KILLS)]
    for number, moment in enumerate(moments, start=1):
        worker = processes.start("worker", "--database-url", url_of(store))
        claimed = lambda: len(store.get_job(job.id).attempts) >= number  # noqa: B023, E731
        wait_for(claimed, 120, lambda: processes.log(worker))  # noqa: B023
        time.sleep(moment)
        worker.send_signal(signal.SIGKILL)
        worker.wait()
        killed = store.get_job(job.id)
        assert killed.generations_done == 0, "the kill missed the first generation"
        assert killed.status == JobStatus.RUNNING and killed.attempts[-1].number == number
    last = processes.start("worker", "--database-url", url_of(store))
    done = wait_for(
        lambda: (job_ := store.get_job(job.id)).status.finished and job_,
        180,
        lambda: processes.log(last),
    )
    assert done.status == JobStatus.SUCCEEDED, done.error
    assert done.error is None
    outcomes = [a.outcome for a in done.attempts]
    assert outcomes == [AttemptOutcome.LEASE_EXPIRED] * KILLS + [AttemptOutcome.SUCCEEDED]
    assert all("is gone" in (a.error or "") for a in done.attempts[:KILLS])
    with evaluator_for(settings, "local") as evaluator:
        uninterrupted = evolve(settings, evaluator)
    assert uninterrupted.best is not None
    final = store.latest_checkpoint(job.id)
    assert final is not None and final.best is not None
    assert final.best.genome.tolist() == uninterrupted.best.genome.tolist()
    assert final.history == uninterrupted.history


def test_a_poison_job_fails_after_its_bound(store: Store, processes: Processes) -> None:
    """SLIPEVO_MAX_ATTEMPTS 1, SLIPEVO_MAX_WORKER_DEATHS 3: three workers die in the job's run
    without failing it; the fourth finds the third dead and fails the job as a poison job."""
    job = store.create_job(first_generation_job(seed=4))[0]
    env = {"SLIPEVO_MAX_ATTEMPTS": "1", "SLIPEVO_MAX_WORKER_DEATHS": "3"}
    statuses: list[int] = []
    for _ in range(6):
        if store.get_job(job.id).status.finished:
            break
        args = ("worker", "--database-url", url_of(store), "--until-idle")
        worker = processes.start(*args, env=env, module="crashing_cli")
        statuses.append(worker.wait(120))
    assert statuses == [EXIT_STATUS] * 3 + [0], processes.output()
    done = store.get_job(job.id)
    assert done.status == JobStatus.FAILED
    assert [a.outcome for a in done.attempts] == [AttemptOutcome.LEASE_EXPIRED] * 3
    assert done.error is not None
    assert done.error.startswith(
        "gave up after its worker died 3 times in a row without progress (a poison job?): "
        "attempt 3: worker "
    )
    assert done.error.endswith(" is gone")
