"""Workers on hosts whose clocks are hours apart: every lease, heartbeat and retry time is the
database's, so neither worker takes the other's job nor runs one twice (SQLite and
PostgreSQL). Each worker's own clock is off by hours (it only serves its reports)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from contextlib import nullcontext
from datetime import datetime, timedelta

import numpy as np
import pytest
from service_helpers import FakeEvaluator

from service.jobworker import JobWorker
from service.records import AttemptOutcome, JobStatus
from service.settings import ServiceSettings
from service.store import Store, utcnow
from worker.fitness import Fitness
from worker.run import Workers
from worker.settings import EvolutionSettings

#: How far each worker's clock is off the true time (one behind, one ahead).
OFF = timedelta(hours=6)
#: Leases far shorter than the skew: with the hosts' clocks, each would steal the other's jobs.
#: Local threads for the final maps: the clocks are the subject, not Ray's start-up (which took
#: most of a loaded machine's minute here).
SERVICE = ServiceSettings(
    lease_seconds=30, heartbeat_seconds=0.05, poll_seconds=0.01, workers=Workers.LOCAL
)
#: Seconds a test waits for the other worker before it calls the run stuck (a deadlock guard,
#: not a bound on speed: a loaded 2-core machine is slow).
STUCK = 300


class Held(FakeEvaluator):
    """The fake evaluator that, before its second evaluation, says so and waits for ``go``."""

    def __init__(self, holding: threading.Event, go: threading.Event) -> None:
        self.holding, self.go, self.calls = holding, go, 0

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        self.calls += 1
        if self.calls == 2:
            self.holding.set()
            assert self.go.wait(STUCK), "the test never let the held worker go on"
        return super().evaluate(genomes)


def skewed(offset: timedelta) -> Callable[[], datetime]:
    return lambda: utcnow() + offset


def test_workers_hours_apart_neither_steal_nor_double_work(
    make_store: Callable[..., Store],
    small_settings: Callable[..., EvolutionSettings],
    caplog: pytest.LogCaptureFixture,
) -> None:
    """The worker 6 h behind holds a job between two generations while the worker 6 h ahead
    polls (requeueing expired leases before each claim and once idle) and runs the others."""
    caplog.set_level(logging.WARNING, logger="slipevo.jobworker")
    submitter = make_store()
    settings = small_settings(generations=3)
    held = submitter.create_job(settings)[0]
    holding, go = threading.Event(), threading.Event()
    behind = JobWorker(
        make_store(),
        SERVICE,
        worker_id="behind",
        evaluators=lambda s, w, c: nullcontext(Held(holding, go)),
        clock=skewed(-OFF),
    )
    thread = threading.Thread(target=behind.run, kwargs={"until_idle": True}, daemon=True)
    thread.start()
    try:
        assert holding.wait(STUCK), "the worker behind never claimed its job"
        others = [submitter.create_job(settings)[0] for _ in range(2)]
        ahead = JobWorker(
            make_store(),
            SERVICE,
            worker_id="ahead",
            evaluators=lambda s, w, c: nullcontext(FakeEvaluator()),
            clock=skewed(OFF),
        )
        ahead.run(until_idle=True)
        assert submitter.get_job(held.id).status == JobStatus.RUNNING  # still the behind one's
    finally:
        go.set()
        thread.join(STUCK)
    assert not thread.is_alive()
    for job, owner in [(held, "behind")] + [(other, "ahead") for other in others]:
        done = submitter.get_job(job.id)
        assert done.status == JobStatus.SUCCEEDED and done.generations_done == 3
        assert [(a.worker_id, a.outcome) for a in done.attempts] == [
            (owner, AttemptOutcome.SUCCEEDED)
        ]
        assert [(g.generation, g.attempt) for g in submitter.generations(job.id)] == [
            (0, 1),
            (1, 1),
            (2, 1),
        ]
    warnings = [r.getMessage() for r in caplog.records if "clock is" in r.getMessage()]
    assert any("behind" in w and "-2160" in w for w in warnings), warnings
    assert any("ahead" in w and "+2160" in w for w in warnings), warnings
