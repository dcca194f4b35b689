"""The job worker: claims queued jobs and runs each with the run of its kind (:data:`RUNS`, by
the ``run`` of the job's kind in :data:`service.store.KINDS`) — evolutions with
:func:`worker.ga.evolve`, analyses with :func:`worker.analyses.run_analysis`.

For each claimed evolution the worker

- resumes from the job's last checkpoint (``GAState``) when it has one, so a job re-claimed
  after a crash continues where its last recorded generation left it;
- records every generation — statistics, checkpoint and genomes, with the wall time of its
  evaluation and the lanes the kernel ran for it (:class:`worker.evaluators.MeteredEvaluator`:
  new genomes × terrains × starts, cache hits cost none) — in one transaction
  (:meth:`service.store.Store.record_generation`) from the ``on_generation`` callback;
- heart-beats from a background thread, so the lease outlives a long generation;
- stops between generations when cancellation was requested (the job is cancelled) or when
  :attr:`JobWorker.stop` is set, e.g. by SIGTERM (the job goes back to the queue) — and within
  a long generation too, between its kernel calls (the job's check, below);
- gives up silently when its claim was lost (another worker owns the job now);
- once the last generation is recorded, computes the stability map of the best rule set
  (the ``stability_map`` analysis on the job's grid and scenario, a terrain set's first
  terrain), stored as the job's result.

An analysis is one step: run, then its result is stored as the job finishes.

A worker runs up to :attr:`JobWorker.concurrency` jobs at once (``SLIPEVO_WORKER_CONCURRENCY``,
default 1), each in a thread of its own with its own claim, heartbeat and check; one loop (the
thread that called :meth:`JobWorker.run`) looks for work and claims a job whenever a slot is
free. The jobs share the process's Ray connection (:func:`ray_session`, once per process) or its
kernel threads (local kernel calls take turns, :data:`sim.jit.LAUNCH_LOCK`; a call releases the
GIL, so one job's Python work runs beside another's kernel call). Each job's result is the one
it gets alone: its evolution depends on its own seed and settings only, and every lane's outcome
on its own inputs.

Every job of every kind is watched while it computes: the default evaluators and lane runners
get the job's own *check* (:mod:`worker.runners`; the factories are given it per claim, so jobs
running side by side never see each other's; :mod:`service.jobwatch`) that runs between kernel
calls of about a second each (and every second while Ray tasks run). It reads the job's
cancellation request from the database at most every :data:`service.jobwatch.CANCEL_POLL_SECONDS`,
so a cancelled job ends ``cancelled`` within seconds and the worker takes the next one; it also
stops the job when the worker is stopping (the job goes back to the queue) or its claim was lost.

Every lease, heartbeat and retry time is the database's (:class:`service.store.Store`), so
workers on hosts whose clocks disagree never take each other's jobs; the worker's own clock
only serves its reports (a warning when it is far from the database's).

Whenever the worker looks for work it first gives back to the queue the claims of workers that
are certainly gone (:mod:`service.identity`: their process on this host has ended, or they held
this worker's own explicit id before a restart — but for the jobs it runs now) — at once, so a
restarted worker resumes its jobs within a poll — then the claims whose lease expired.

While :meth:`JobWorker.run` runs, the worker keeps its entry in the workers registry
(:mod:`service.registry`: the jobs it holds, its counts, its heartbeat); nothing here depends on
it.
"""

from __future__ import annotations

import logging
import os
import threading
import traceback
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from datetime import datetime

import numpy as np

from service import identity, logs
from service.jobwatch import Heartbeat, Running, StopRequestedError, Watch
from service.records import Claim, JobStatus
from service.registry import Registration
from service.settings import ServiceSettings
from service.store import LeaseLostError, Store, utcnow
from service.store.kinds import Run
from worker.analyses import (
    AnalysisKind,
    AnalysisResult,
    AnalysisSpec,
    analysed_scenario,
    run_analysis,
)
from worker.evaluators import Evaluator, MeteredEvaluator
from worker.ga import evolve
from worker.raycluster import ray_started
from worker.run import Workers, evaluator_for, runner_for
from worker.runners import Check, LaneRunner
from worker.settings import EvolutionSettings
from worker.state import GAState

log = logging.getLogger("slipevo.jobworker")
#: Seconds between this host's clock and the database's beyond which a claim is reported.
CLOCK_SKEW_WARNING = 5.0

#: (settings, workers, the job's check) -> a context manager yielding an evaluator
#: (``worker.run.evaluator_for``).
EvaluatorFactory = Callable[[EvolutionSettings, Workers, Check], AbstractContextManager[Evaluator]]
#: (workers, the job's check) -> a context manager yielding a lane runner
#: (``worker.run.runner_for``).
RunnerFactory = Callable[[Workers, Check], AbstractContextManager[LaneRunner]]


@contextmanager
def ray_session(workers: Workers | str, ray_cpus: int | None = None) -> Iterator[None]:
    """Start (or connect to, with ``RAY_ADDRESS``) Ray once for all the jobs of a worker
    (:func:`worker.raycluster.ray_started`)."""
    if Workers(workers) != Workers.RAY:
        yield
        return
    with ray_started(ray_cpus):
        yield


class JobWorker:
    """Claims and runs jobs from ``store``, up to ``concurrency`` at once (None: the settings'
    ``worker_concurrency``), until :attr:`stop` is set."""

    def __init__(
        self,
        store: Store,
        settings: ServiceSettings,
        *,
        worker_id: str | None = None,
        workers: Workers | str | None = None,
        evaluators: EvaluatorFactory | None = None,
        runners: RunnerFactory | None = None,
        parent_pid: int | None = None,
        clock: Callable[[], datetime] = utcnow,
        concurrency: int | None = None,
    ) -> None:
        self.store = store
        self.settings = settings
        self.worker_id = worker_id or identity.worker_id()
        self.workers = Workers(workers or settings.workers)
        self.evaluators = evaluators or self._evaluator
        self.runners = runners or self._runner
        self.parent_pid = parent_pid
        #: This host's clock: reports only (the queue's times are the database's).
        self.clock = clock
        self.concurrency = concurrency or settings.worker_concurrency
        if self.concurrency < 1:
            raise ValueError("concurrency must be at least 1")
        self.stop = threading.Event()
        #: The jobs running now: job id -> the thread that runs it.
        self._held: dict[str, threading.Thread] = {}
        self._held_lock = threading.Lock()
        #: Set whenever a job's thread ends (a slot is free).
        self._freed = threading.Event()
        #: This worker's entry in the workers registry (:mod:`service.registry`), while it runs.
        self.registry = Registration(
            store, self.worker_id, settings, self.concurrency, self.workers, held=self.held
        )

    def _evaluator(
        self, settings: EvolutionSettings, workers: Workers, check: Check
    ) -> AbstractContextManager[Evaluator]:
        return evaluator_for(settings, workers, ray_cpus=self.settings.ray_cpus, check=check)

    def _runner(self, workers: Workers, check: Check) -> AbstractContextManager[LaneRunner]:
        return runner_for(workers, ray_cpus=self.settings.ray_cpus, check=check)

    def run(self, *, until_idle: bool = False) -> None:
        """Run jobs, up to :attr:`concurrency` at once, until stopped (or, with
        ``until_idle``, until the queue is empty and no job of this worker runs); returns once
        every job it took has ended (or was given back: an error of the loop itself, such as
        Ctrl-C in a program that runs it, stops them all first). Several jobs on Ray share one
        connection: :func:`ray_session` is held around them (``slipevo worker`` holds it for
        the whole process already)."""
        with logs.bound(worker_id=self.worker_id):  # the lines of the loop name this worker
            self._work(until_idle)

    def _work(self, until_idle: bool) -> None:
        log.info("worker %s started (%s, %d at once)", self.worker_id, self.workers,
                 self.concurrency)  # fmt: skip
        shared = self.concurrency > 1
        ray = ray_session(self.workers if shared else Workers.LOCAL, self.settings.ray_cpus)
        with ray, self.registry:
            try:
                self._loop(until_idle)
            except BaseException:
                self.stop.set()
                raise
            finally:
                for thread in self._threads():
                    thread.join()
        log.info("worker %s stopped", self.worker_id)

    def _loop(self, until_idle: bool) -> None:
        """Claim a job whenever a slot is free; wait for a slot, work or the stop otherwise."""
        while not self._stopping():
            self._freed.clear()
            if self.running() < self.concurrency:
                claim = self._poll()
                if claim is not None:
                    self._start(claim)
                    continue
                if until_idle and not self.running():
                    return
            if self.running():
                self._freed.wait(self.settings.poll_seconds)
            else:
                self.stop.wait(self.settings.poll_seconds)

    def running(self) -> int:
        """How many jobs this worker runs now."""
        return len(self.held())

    def held(self) -> list[str]:
        """The ids of the jobs this worker runs now."""
        with self._held_lock:
            return list(self._held)

    def _threads(self) -> list[threading.Thread]:
        with self._held_lock:
            return list(self._held.values())

    def _poll(self) -> Claim | None:
        """Requeue the claims of workers that are gone (but this worker's own running jobs)
        and expired leases, then claim one job; None when none was queued (or the database
        could not be read: the next poll tries again)."""
        gone = lambda holder: identity.is_gone(holder, self.worker_id)  # noqa: E731
        try:
            with self._held_lock:
                held = set(self._held)
            for job in self.store.requeue_orphans(gone, held=held):
                log.warning("job %s: its worker is gone, now %s", job.id, job.status)
            for job in self.store.requeue_expired_leases():
                log.warning("job %s: lease expired, now %s", job.id, job.status)
            claim = self.store.claim_next_job(self.worker_id, self.settings.lease_seconds)
        except Exception:  # e.g. the database is unreachable for a while: try again
            log.exception("worker %s: polling failed", self.worker_id)
            return None
        if claim is not None:
            self._report_skew(claim)
        return claim

    def _start(self, claim: Claim) -> None:
        """Run ``claim`` in a thread of its own (held until it ends)."""
        thread = threading.Thread(
            target=self._slot, args=(claim,), name=f"job-{claim.job.id}", daemon=True
        )
        with self._held_lock:
            self._held[claim.job.id] = thread
        thread.start()
        self.registry.changed()

    def _slot(self, claim: Claim) -> None:
        try:
            self.run_job(claim)
        finally:
            with self._held_lock:
                self._held.pop(claim.job.id, None)
            self._freed.set()
            self.registry.changed()

    def _report_skew(self, claim: Claim) -> None:
        """Warn when this host's clock is far from the database's (leases do not mind)."""
        skew = (self.clock() - claim.claimed_at).total_seconds()
        if abs(skew) > CLOCK_SKEW_WARNING:
            log.warning(
                "worker %s: this host's clock is %+.0f s off the database's (leases, heartbeats "
                "and retries follow the database's)",
                self.worker_id,
                skew,
            )

    def _stopping(self) -> bool:
        if self.parent_pid is not None and os.getppid() != self.parent_pid:
            self.stop.set()  # the process that started this worker is gone
        return self.stop.is_set()

    def run_job(self, claim: Claim) -> JobStatus | None:
        """Run one claimed job to its end; its final status (None when the claim was lost). The
        lines it logs name the job and this worker (:func:`service.logs.bound`: in the job's
        own thread, whose context starts empty)."""
        with logs.bound(job_id=claim.job.id, worker_id=self.worker_id):
            return self._attempt(claim)

    def _attempt(self, claim: Claim) -> JobStatus | None:
        job = claim.job
        lease, interval = self.settings.lease_seconds, self.settings.heartbeat_interval
        try:
            with Heartbeat(self.store, claim, lease, interval) as beat:
                running = Running(claim, beat, Watch(self.store, claim, beat, self._stopping))
                result = RUNS[self.store.kinds.named(job.kind).run](self, running)
            if beat.lost.is_set():
                raise LeaseLostError(f"job {job.id}: the heartbeat lost the lease")
            finished = self.store.finish(claim, result.model_dump(mode="json"))
            self.registry.job_finished()
            return finished.status
        except StopRequestedError as stop:
            end = self.store.cancel_running if stop.cancelled else self.store.release
            return end(claim).status
        except LeaseLostError:
            log.warning("job %s: attempt %d lost its lease; abandoned", job.id, claim.attempt)
            return None
        except Exception as exc:
            log.exception("job %s: attempt %d failed", job.id, claim.attempt)
            self.registry.attempt_failed()
            error = "".join(traceback.format_exception_only(exc)).strip()
            try:
                return self.store.fail(claim, error).status
            except LeaseLostError:
                return None

    def _evolve(self, job: Running) -> AnalysisResult:
        """Evolve from the last checkpoint; the stability map of the best rule set."""
        claim = job.claim
        settings = EvolutionSettings.from_dict(claim.job.settings)
        state = self.store.latest_checkpoint(claim.job.id)
        log.info("job %s: attempt %d from generation %d", claim.job.id, claim.attempt, _at(state))
        with self.evaluators(settings, self.workers, job.check) as evaluator:
            metered = MeteredEvaluator(evaluator, settings.grid, settings.scenario.terrains)
            final = evolve(
                settings,
                metered,
                state=state,
                on_generation=lambda new: self._record(claim, settings, new, job.beat, metered),
            )
        assert final.best is not None  # evolve ran at least one generation
        return self._run(best_map_spec(settings, final.best.genome), job.check)

    def _analyse(self, job: Running) -> AnalysisResult:
        claim = job.claim
        log.info("job %s: analysis %s, attempt %d", claim.job.id, claim.job.kind, claim.attempt)
        return self._run(AnalysisSpec.from_dict(claim.job.settings), job.check)

    def _run(self, spec: AnalysisSpec, check: Check) -> AnalysisResult:
        with self.runners(self.workers, check) as runner:
            return run_analysis(spec, runner)

    def _record(
        self,
        claim: Claim,
        settings: EvolutionSettings,
        state: GAState,
        beat: Heartbeat,
        metered: MeteredEvaluator,
    ) -> None:
        if beat.lost.is_set():
            raise LeaseLostError(f"job {claim.job.id}: the heartbeat lost the lease")
        lease = self.settings.lease_seconds
        seconds, lanes = metered.take()  # the generation's evaluation: wall time, kernel lanes
        with logs.bound(generation=state.generation):
            cancel = self.store.record_generation(
                claim, settings, state, lease, seconds=seconds, lanes=lanes
            )
            log.info("job %s: generation %d/%d recorded", claim.job.id, state.generation,
                     settings.generations)  # fmt: skip
        if state.generation >= settings.generations:
            return
        if cancel or self._stopping():
            raise StopRequestedError(cancelled=cancel)


#: The job worker's run of each :class:`~service.store.kinds.Run` (a job kind's ``run``):
#: (worker, the running job) -> the result the job stores.
RUNS: dict[Run, Callable[[JobWorker, Running], AnalysisResult]] = {
    Run.EVOLVE: JobWorker._evolve,
    Run.ANALYSE: JobWorker._analyse,
}


def best_map_spec(settings: EvolutionSettings, genome: np.ndarray) -> AnalysisSpec:
    """The stability map of ``genome`` under an evolution's own settings (mode, grid, scenario
    — a terrain set's first terrain —, adapt, body and rules)."""
    return AnalysisSpec(
        kind=AnalysisKind("stability_map"),
        mode=settings.mode,
        genome=tuple(float(g) for g in genome),
        grid=settings.grid,
        scenario=analysed_scenario(settings.scenario),
        adapt=settings.adapt,
        body=settings.body,
        rules=settings.rules,
    )


def _at(state: GAState | None) -> int:
    return 0 if state is None else state.generation
