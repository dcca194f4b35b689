"""The reproduction on a job service (``slipevo reproduce --url``): the :class:`Executor` whose
GA runs are one study and whose analyses are analysis jobs.

:meth:`ServiceExecutor.start` submits the protocol's GA runs as one study
(:func:`~clients.reproduce.requests.study_request`) with an ``Idempotency-Key`` derived from the
request's fingerprint, so that a second invocation of the same reproduction finds the study the
first made (running or finished) and follows it instead of queuing the runs again; it checks
that the study's jobs are the runs, in order, and follows it until every job has finished.
:meth:`ServiceExecutor.run` reads a run's generations and best rule set from the service
(``GET /v1/jobs/{id}/generations`` and ``/best``): the numbers a local run's checkpoint holds.
Each analysis is an analysis job with an ``Idempotency-Key`` of its own request's fingerprint.

What differs from a local run is timing only: a run's ``wall_s`` is the time its attempts took
on the job workers (over all its generations), and ``generations_run`` the generations the
service evaluated while this invocation followed the study. The runs folder gets each run's
``NAME.best.json`` (as a local run's) and ``study.json`` (the service, the study and each run's
job), not checkpoints: the service keeps those.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from pathlib import Path

from clients.client import SlipevoClient
from clients.reproduce.executors import Analyse, service_label
from clients.reproduce.requests import analysis_request, fingerprint, study_request
from clients.reproduce.runs import Log, RunOutcome, RunSpec, write_best
from service.records import JobStatus, StudyStatus
from service.schemas.jobs import JobPublic
from service.schemas.studies import StudyPublic
from worker.analyses import AnalysisResult, AnalysisSpec
from worker.results import BestRuleSet, GenerationStats
from worker.settings import EvolutionSettings

#: The prefix of the Idempotency-Keys of a reproduction's study and analyses.
KEY_PREFIX = "slipevo-reproduce"
#: Makes the context in which a study is followed: it yields what to call on every change.
Progress = Callable[[], AbstractContextManager[Callable[[StudyPublic], None]]]
#: How many hex digits of a request's fingerprint its key holds.
KEY_DIGITS = 40


class ServiceRunError(RuntimeError):
    """The service did not run what the reproduction asked (a failed job, other settings)."""


def idempotency_key(kind: str, request: dict[str, object]) -> str:
    """The key of a request: the same request, the same key (see the module)."""
    return f"{KEY_PREFIX}-{kind}-{fingerprint(request)[:KEY_DIGITS]}"


class ServiceExecutor:
    """GA runs and analyses on the job service behind ``client``.

    name: the study's name; runs: the runs folder (``NAME.best.json``, ``study.json``);
    progress: a context, entered while the study is followed, that yields what to call with the
    study whenever it changed (a progress bar).
    """

    def __init__(
        self,
        client: SlipevoClient,
        name: str,
        runs: Path,
        *,
        progress: Progress = lambda: nullcontext(lambda study: None),
        log: Log = lambda line: None,
    ) -> None:
        self.client = client
        self.name = name
        self.folder = Path(runs)
        self.progress = progress
        self.log = log
        self.jobs: dict[str, JobPublic] = {}  # run name -> its finished job
        self.first_seen: dict[str, int] = {}  # run name -> its generation when first seen

    @property
    def label(self) -> str:
        return service_label(self.client.base_url)

    def start(self, specs: Sequence[RunSpec]) -> None:
        """Submit (or find) the study of ``specs`` and follow it until all its jobs finished."""
        request = study_request(self.name, [spec.settings for spec in specs])
        key = idempotency_key("study", request)
        study = self.client.submit_study(request, idempotency_key=key)
        self.log(f"study {study.id}: {len(study.jobs)} GA runs, {study.status}")
        if [job.index for job in study.jobs] != list(range(len(specs))):
            raise ServiceRunError(f"study {study.id} has {len(study.jobs)} jobs, not {len(specs)}")
        seen = {job.index: job.progress.generation for job in study.jobs}
        self.first_seen = {spec.name: seen[i] for i, spec in enumerate(specs)}
        self._write_study(study, specs)
        with self.progress() as on_change:
            final = self.client.wait_study(study.id, on_change)
        self.log(f"study {final.id}: {final.status}")
        if final.status != StudyStatus.SUCCEEDED:
            raise ServiceRunError(_failure(final))
        for job, spec in zip(final.jobs, specs, strict=True):
            self.jobs[spec.name] = self.client.job(job.job_id)
            _check_settings(self.jobs[spec.name], spec.settings)

    def run(self, spec: RunSpec) -> RunOutcome:
        """The finished run of ``spec``: its generations and best rule set from the service."""
        job = self.jobs[spec.name]
        fields = set(GenerationStats.model_fields)
        history = tuple(
            GenerationStats.model_validate(g.model_dump(include=fields))
            for g in self.client.generations(job.id).data
        )
        if [g.generation for g in history] != list(range(spec.settings.generations)):
            raise ServiceRunError(f"job {job.id} has not recorded every generation")
        public = self.client.best(job.id)
        best = BestRuleSet.model_validate(
            {**public.model_dump(exclude={"job_id", "status", "settings"}),
             "settings": spec.settings.to_dict()}
        )  # fmt: skip
        write_best(self.folder / f"{spec.name}.best.json", best)
        wall = sum(
            (a.ended_at - a.started_at).total_seconds()
            for a in job.attempts
            if a.ended_at is not None
        )
        total = job.progress.generation
        return RunOutcome(history, best, round(wall, 3), total, total - self.first_seen[spec.name])

    def analyses(self) -> AbstractContextManager[Analyse]:
        """Each analysis an analysis job, followed until it has finished."""
        return self._analyses()

    @contextmanager
    def _analyses(self) -> Iterator[Analyse]:
        yield self.analyse

    def analyse(self, spec: AnalysisSpec) -> AnalysisResult:
        """Submit (or find) the analysis of ``spec``; its result once it has succeeded."""
        request = analysis_request(spec)
        key = idempotency_key("analysis", request)
        analysis = self.client.submit_analysis(request, idempotency_key=key)
        done = self.client.wait_analysis(analysis.id)
        if done.status != JobStatus.SUCCEEDED or done.result is None:
            raise ServiceRunError(f"analysis {done.id} ({spec.kind}) {done.status}: {done.error}")
        self.log(f"  analysis {done.id}: {spec.kind} of {spec.mode}")
        return done.result

    def _write_study(self, study: StudyPublic, specs: Sequence[RunSpec]) -> None:
        """``study.json``: where the runs are (the service, the study, each run's job)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        jobs = {spec.name: job.job_id for spec, job in zip(specs, study.jobs, strict=True)}
        record = {"url": self.client.base_url, "study_id": study.id, "jobs": jobs}
        (self.folder / "study.json").write_text(json.dumps(record, indent=2) + "\n")


def _check_settings(job: JobPublic, wanted: EvolutionSettings) -> None:
    """ServiceRunError unless the job ran with the run's settings."""
    have = EvolutionSettings.from_dict(job.settings.model_dump(mode="json"))
    if have != wanted:
        raise ServiceRunError(f"job {job.id} ran with {have.to_dict()}, not {wanted.to_dict()}")


def _failure(study: StudyPublic) -> str:
    """Why a finished study is not a reproduction: its jobs that did not succeed."""
    bad = [f"#{j.index} {j.job_id} {j.status}" for j in study.jobs if j.status != "succeeded"]
    return f"study {study.id} {study.status}: {', '.join(bad)}"
