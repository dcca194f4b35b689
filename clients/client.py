"""``SlipevoClient``: the job service's REST API from Python, with typed results.

The results are the service's own pydantic schemas (:mod:`service.schemas`), so client and
server share one definition of every resource::

    from clients.client import SlipevoClient

    with SlipevoClient("http://127.0.0.1:8000") as api:
        job = api.submit(mode="online", criterion="success_rate", generations=20, seed=1)
        done = api.wait(job.id, on_progress=lambda j: print(j.progress.generation))
        best = api.best(job.id)

Errors: every failed request raises :class:`SlipevoError` with the HTTP status and the
server's message (``status`` is None when the server could not be reached). Idempotent calls
(GETs, and ``submit`` with an ``idempotency_key``) are retried on connection errors with
exponential backoff; other calls are sent once.

Following a job (:meth:`SlipevoClient.wait`, :meth:`SlipevoClient.wait_analysis`) is a
long-poll: each request carries the ETag of the state the client has and ``?wait=``, and the
service answers as soon as the job changed (or 304 after ``poll`` seconds), so the client
learns of every change at once with one request per change.

Importing the module loads httpx and the client alone: the schemas (and pydantic) are imported
when a call first needs them (:func:`sim.lazy.deferred_names`), a script pays for the kinds it
uses.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, TypeVar

import httpx

from clients.defaults import DEFAULT_URL, WAIT_SECONDS
from service.choices import (
    GONE_WITHIN_SECONDS,
    MAX_WAIT_SECONDS,
    BestFormat,
    JobStatus,
    StudyPlot,
    StudyStatus,
    SummaryFormat,
)
from sim.lazy import deferred_names

if TYPE_CHECKING:
    from pydantic import BaseModel
    from pydantic_core import to_jsonable_python

    from service.schemas.analyses import AnalysesPublic, AnalysisCreate, AnalysisPublic
    from service.schemas.genomes import GenomesPublic
    from service.schemas.jobs import (
        BestPublic,
        GenerationsPublic,
        JobCreate,
        JobPublic,
        JobsPublic,
    )
    from service.schemas.studies import StudiesPublic, StudyCreate, StudyPublic
    from service.schemas.summaries import StudySummaryPublic
    from service.schemas.workers import WorkersPublic
    from worker.plots import PlotFormat
else:  # the same names, imported on first use (sim.lazy): an import loads no schema
    globals().update(deferred_names(__name__))

__all__ = ["DEFAULT_URL", "SlipevoClient", "SlipevoError"]

#: The figures' format by default: ``PlotFormat.PNG``'s value (the value, so that the client
#: need not import :mod:`worker.plots`, which loads sim's declarations).
PNG = "png"

#: Transport errors after which a request may be sent again (it may not have reached the server,
#: or its answer was lost): retried for idempotent calls only.
RETRYABLE = (httpx.ConnectError, httpx.ConnectTimeout, httpx.ReadError, httpx.RemoteProtocolError)
#: Request-location prefixes that FastAPI puts before a field name in a 422 error.
_LOCATIONS = {"body", "query", "path", "header", "cookie"}

#: String forward references: at run time the names are deferred (see the imports).
Model = TypeVar("Model", bound="BaseModel")
Queued = TypeVar("Queued", "JobPublic", "AnalysisPublic", "StudyPublic")


class SlipevoError(Exception):
    """A request that failed: ``status`` is the HTTP status (None when no server answered)
    and ``message`` the server's explanation (FastAPI's ``detail``, one line)."""

    def __init__(self, status: int | None, message: str) -> None:
        super().__init__(status, message)
        self.status = status
        self.message = message

    def __str__(self) -> str:
        return self.message if self.status is None else f"{self.status}: {self.message}"


def error_message(response: httpx.Response) -> str:
    """The server's message of an error response, on one line (422 lists as "field: reason")."""
    try:
        detail = response.json()["detail"]
    except (ValueError, KeyError, TypeError):
        return response.text.strip() or response.reason_phrase
    if isinstance(detail, list):
        return "; ".join(_validation_item(item) for item in detail)
    return str(detail)


def _validation_item(item: Any) -> str:
    if not isinstance(item, dict):
        return str(item)
    location = [str(p) for p in item.get("loc", ())]
    if location and location[0] in _LOCATIONS:
        location = location[1:]
    field = ".".join(location)
    message = str(item.get("msg", item))
    return f"{field}: {message}" if field else message


class SlipevoClient:
    """A client of the slipevo job service at ``base_url`` (``token``: SLIPEVO_API_TOKEN).

    ``timeout`` is per request (seconds); idempotent requests are sent up to ``retries + 1``
    times on connection errors, waiting ``backoff × 2**n`` seconds before the n-th retry.
    ``transport`` replaces httpx's (tests, proxies).
    """

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        token: str | None = None,
        *,
        timeout: float = 10.0,
        retries: int = 3,
        backoff: float = 0.25,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        if retries < 0 or backoff < 0:
            raise ValueError("retries and backoff must be >= 0")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.base_url = base_url.rstrip("/")
        self.retries = retries
        self.backoff = backoff
        self.http = httpx.Client(
            base_url=self.base_url, headers=headers, timeout=timeout, transport=transport
        )

    def __enter__(self) -> SlipevoClient:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection pool."""
        self.http.close()

    # -- jobs ---------------------------------------------------------------------------------

    def submit(
        self,
        job: JobCreate | Mapping[str, Any] | None = None,
        *,
        idempotency_key: str | None = None,
        **fields: Any,
    ) -> JobPublic:
        """Queue a job (a :class:`JobCreate`, a mapping of its fields, or its fields as keywords:
        every setting of :class:`worker.settings.EvolutionSettings` — mode, criterion,
        generations, grid, scenario, body, … — and the queue's priority and name; ``GET
        /v1/defaults`` lists each with its default and bounds). A nested field may be
        given as its JSON form or as its settings dataclass (``body=sim.Body(mass=70)``,
        ``adapt=sim.Adapt.ANGLE``); a field not given takes the service's default (SPEC's).

        With ``idempotency_key`` the request is retried on connection errors and a repeat
        returns the job it created first. The server validates the fields (422 otherwise).
        """
        return _parse(JobPublic, self._create("/v1/jobs", job, idempotency_key, fields))

    def job(self, job_id: str) -> JobPublic:
        """A job: status, progress, best so far, attempts, error."""
        return _parse(JobPublic, self._get(f"/v1/jobs/{job_id}"))

    def jobs(
        self,
        status: JobStatus | str | None = None,
        mode: str | None = None,
        offset: int = 0,
        limit: int = 50,
        *,
        submitted_by: str | None = None,
    ) -> JobsPublic:
        """One page of jobs, newest first, optionally of one status and mode and submitted by
        the token named ``submitted_by``."""
        params = _params(
            status=status, mode=mode, submitted_by=submitted_by, offset=offset, limit=limit
        )
        return _parse(JobsPublic, self._get("/v1/jobs", params=params))

    def wait(
        self,
        job_id: str,
        on_progress: Callable[[JobPublic], None] | None = None,
        *,
        poll: float = WAIT_SECONDS,
        timeout: float | None = None,
    ) -> JobPublic:
        """Follow the job until it has finished; return its final state.

        Each request is held by the service until the job changes, at most ``poll`` seconds.
        ``on_progress`` is called with the job first and whenever its progress or status
        changed. ``timeout`` (seconds) raises :class:`SlipevoError` with status None.
        """
        seen: list[tuple[object, ...]] = []

        def changed(job: JobPublic) -> None:
            now = (job.status, job.progress.generation, job.cancel_requested)
            if on_progress is not None and now not in seen[-1:]:
                on_progress(job)
            seen.append(now)

        return self._follow(f"/v1/jobs/{job_id}", JobPublic, changed, poll, timeout, "job")

    def generations(self, job_id: str) -> GenerationsPublic:
        """Every recorded generation of the job: best, mean and median figures."""
        return _parse(GenerationsPublic, self._get(f"/v1/jobs/{job_id}/generations"))

    def best(self, job_id: str) -> BestPublic:
        """The job's best rule set so far (its final one once it succeeded)."""
        return _parse(BestPublic, self._get(f"/v1/jobs/{job_id}/best"))

    def best_text(self, job_id: str, format: BestFormat | str = BestFormat.JSON) -> str:
        """The best rule set as the server sends it: indented JSON, or CSV (header and row)."""
        if format not in set(BestFormat):
            choices = " or ".join(repr(f.value) for f in BestFormat)
            raise ValueError(f"format must be {choices}, got {format!r}")
        response = self._get(f"/v1/jobs/{job_id}/best", params={"format": str(format)})
        if format == BestFormat.CSV:
            return response.text
        return json.dumps(response.json(), indent=2) + "\n"

    def download_best(
        self, job_id: str, path: str | Path, format: BestFormat | str = BestFormat.JSON
    ) -> Path:
        """Write the best rule set to ``path`` as JSON or CSV; return the path."""
        path = Path(path)
        path.write_text(self.best_text(job_id, format))
        return path

    def cancel(self, job_id: str) -> JobPublic:
        """Cancel a job (a queued one at once, a running one after its current generation);
        409 for a finished job."""
        return _parse(JobPublic, self._request("POST", f"/v1/jobs/{job_id}/cancel"))

    def job_plot(self, job_id: str, name: str, format: PlotFormat | str = PNG) -> bytes:
        """A figure of the job (``fitness`` or ``stability_map``) as PNG or SVG bytes."""
        return self._get(f"/v1/jobs/{job_id}/plots/{name}.{format}").content

    # -- analyses -----------------------------------------------------------------------------

    def submit_analysis(
        self,
        analysis: AnalysisCreate | Mapping[str, Any] | None = None,
        *,
        idempotency_key: str | None = None,
        **fields: Any,
    ) -> AnalysisPublic:
        """Queue an analysis (an :class:`AnalysisCreate`, a mapping or keyword fields: kind,
        genome | job_id | non_adapting, mode, grid, scenario, adapt, body, rules, step_heights,
        starts, ...); grid, scenario, adapt, body and rules default to the job's with
        ``job_id``, else to SPEC's, and may be given as settings dataclasses too."""
        response = self._create("/v1/analyses", analysis, idempotency_key, fields)
        return _parse(AnalysisPublic, response)

    def analysis(self, analysis_id: str) -> AnalysisPublic:
        """An analysis: status and, once it has succeeded, its result."""
        return _parse(AnalysisPublic, self._get(f"/v1/analyses/{analysis_id}"))

    def analyses(
        self,
        status: JobStatus | str | None = None,
        kind: str | None = None,
        limit: int = 50,
        *,
        submitted_by: str | None = None,
    ) -> AnalysesPublic:
        """The newest analyses (without their results), optionally of one status and kind and
        submitted by the token named ``submitted_by``."""
        params = _params(status=status, kind=kind, submitted_by=submitted_by, limit=limit)
        return _parse(AnalysesPublic, self._get("/v1/analyses", params=params))

    def wait_analysis(
        self, analysis_id: str, *, poll: float = WAIT_SECONDS, timeout: float | None = None
    ) -> AnalysisPublic:
        """Follow the analysis until it has finished (as :meth:`wait`); its final state."""
        path = f"/v1/analyses/{analysis_id}"
        return self._follow(path, AnalysisPublic, lambda _: None, poll, timeout, "analysis")

    def analysis_plot(self, analysis_id: str, format: PlotFormat | str = PNG) -> bytes:
        """The figure of a succeeded analysis as PNG or SVG bytes."""
        return self._get(f"/v1/analyses/{analysis_id}/plot.{format}").content

    # -- studies ------------------------------------------------------------------------------

    def submit_study(
        self,
        study: StudyCreate | Mapping[str, Any] | None = None,
        *,
        idempotency_key: str | None = None,
        **fields: Any,
    ) -> StudyPublic:
        """Create a study (a :class:`StudyCreate`, a mapping of its fields, or keyword fields:
        name, base, vary, replicates, replicate_over): its jobs are queued at once, the full
        factorial of ``vary`` over ``base`` (a job request's fields, as :meth:`submit` takes
        them), ``replicates`` seeds fastest. The server checks every variant (422 naming it).

        With ``idempotency_key`` the request is retried on connection errors and a repeat
        returns the study it created first."""
        return _parse(StudyPublic, self._create("/v1/studies", study, idempotency_key, fields))

    def study(self, study_id: str) -> StudyPublic:
        """A study: status, counts per job status, progress, ETA and its jobs by index."""
        return _parse(StudyPublic, self._get(f"/v1/studies/{study_id}"))

    def studies(
        self,
        status: StudyStatus | str | None = None,
        name: str | None = None,
        offset: int = 0,
        limit: int = 50,
        *,
        submitted_by: str | None = None,
    ) -> StudiesPublic:
        """One page of studies, newest first, optionally of one status, with ``name`` in
        their name (case aside) and created by the token named ``submitted_by``."""
        params = _params(
            status=status, name=name, submitted_by=submitted_by, offset=offset, limit=limit
        )
        return _parse(StudiesPublic, self._get("/v1/studies", params=params))

    def wait_study(
        self,
        study_id: str,
        on_change: Callable[[StudyPublic], None] | None = None,
        *,
        poll: float = WAIT_SECONDS,
        timeout: float | None = None,
    ) -> StudyPublic:
        """Follow the study until every job has finished; return its final state.

        A long-poll as :meth:`wait`: ``on_change`` is called with the study first and whenever
        a job's status or generation changed. ``timeout`` (seconds) raises
        :class:`SlipevoError` with status None."""
        seen: list[tuple[object, ...]] = []

        def changed(study: StudyPublic) -> None:
            now = (study.status, *((j.status, j.progress.generation) for j in study.jobs))
            if on_change is not None and now not in seen[-1:]:
                on_change(study)
            seen.append(now)

        path = f"/v1/studies/{study_id}"
        return self._follow(path, StudyPublic, changed, poll, timeout, "study")

    def cancel_study(self, study_id: str) -> StudyPublic:
        """Cancel every job of the study not yet finished (running ones stop after their
        current generation)."""
        return _parse(StudyPublic, self._request("POST", f"/v1/studies/{study_id}/cancel"))

    def study_summary(self, study_id: str, reference: int | None = None) -> StudySummaryPublic:
        """The study's results: groups of replicates with their statistics, each against the
        reference group (``reference``: its index; the first by default), the best runs. A
        study still running is summarised over its finished runs (``complete`` false)."""
        params = _params(reference=reference)
        response = self._get(f"/v1/studies/{study_id}/summary", params=params)
        return _parse(StudySummaryPublic, response)

    def study_summary_text(
        self,
        study_id: str,
        format: SummaryFormat | str = SummaryFormat.CSV,
        reference: int | None = None,
    ) -> str:
        """The summary as the server sends it: CSV (one row per group), or indented JSON."""
        if format not in set(SummaryFormat):
            choices = " or ".join(repr(f.value) for f in SummaryFormat)
            raise ValueError(f"format must be {choices}, got {format!r}")
        params = _params(format=format, reference=reference)
        response = self._get(f"/v1/studies/{study_id}/summary", params=params)
        if format == SummaryFormat.CSV:
            return response.text
        return json.dumps(response.json(), indent=2) + "\n"

    def study_plot(
        self, study_id: str, name: StudyPlot | str, format: PlotFormat | str = PNG
    ) -> bytes:
        """A figure of the study (``curves``: every run's best so far per generation;
        ``boxes``: one box per group) as PNG or SVG bytes."""
        path = f"/v1/studies/{study_id}/plots/{name}"
        return self._get(path, params={"format": str(format)}).content

    def study_best_job(self, study_id: str) -> str:
        """The id of the job of the study's best run (by the summary); SlipevoError (status
        None) while no run has finished."""
        best = self.study_summary(study_id).best
        if best is None:
            raise SlipevoError(None, f"study {study_id} has no finished run yet")
        return best.job_id

    def study_best(self, study_id: str) -> BestPublic:
        """The study's best rule set: its best run's job's (as :meth:`best`, the format of
        ``GET /v1/jobs/{id}/best``)."""
        return self.best(self.study_best_job(study_id))

    def study_best_text(self, study_id: str, format: BestFormat | str = BestFormat.JSON) -> str:
        """The study's best rule set as :meth:`best_text` gives a job's (JSON or CSV)."""
        return self.best_text(self.study_best_job(study_id), format)

    # -- genomes ------------------------------------------------------------------------------

    def genomes(
        self, mode: str | None = None, criterion: str = "success_rate", limit: int = 10
    ) -> GenomesPublic:
        """The best rule sets across jobs (of ``mode``), best first by ``criterion``."""
        params = _params(mode=mode, criterion=criterion, limit=limit)
        return _parse(GenomesPublic, self._get("/v1/genomes", params=params))

    def workers(self, gone_within: float = GONE_WITHIN_SECONDS) -> WorkersPublic:
        """The job workers: every alive one, and those gone within ``gone_within`` seconds."""
        params = {"gone_within": gone_within}
        return _parse(WorkersPublic, self._get("/v1/workers", params=params))

    def healthy(self) -> bool:
        """True when ``/healthz`` answers 200 (the service and its database are up)."""
        try:
            return self._get("/healthz").status_code == 200
        except SlipevoError:
            return False

    # -- transport ----------------------------------------------------------------------------

    def _follow(
        self,
        path: str,
        model: type[Queued],
        on_change: Callable[[Queued], None],
        poll: float,
        timeout: float | None,
        what: str,
    ) -> Queued:
        """Long-poll ``path`` until the job or analysis there has finished (see the module)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        hold = max(0.0, min(poll, MAX_WAIT_SECONDS))
        etag: str | None = None
        while True:
            if deadline is not None:
                hold = max(0.0, min(hold, deadline - time.monotonic()))
            conditional = {"If-None-Match": etag} if etag else {}
            response = self._request(
                "GET",
                path,
                params={"wait": hold} if etag else None,
                headers=conditional,
                timeout=self.http.timeout.read + hold if self.http.timeout.read else None,
                idempotent=True,
            )
            if response.status_code != 304:
                current = _parse(model, response)
                on_change(current)
                if current.status.finished:
                    return current
                etag = response.headers.get("etag")
                if etag is None:  # no long-poll without an ETag: look again after ``poll``
                    time.sleep(poll)
            if deadline is not None and time.monotonic() >= deadline:
                name = f"{what} {path.rsplit('/', 1)[-1]}"
                raise SlipevoError(None, f"{name} did not finish within {timeout:g} s")

    def _create(
        self,
        path: str,
        model: BaseModel | Mapping[str, Any] | None,
        idempotency_key: str | None,
        fields: Mapping[str, Any],
    ) -> httpx.Response:
        """POST a new resource: a schema instance or mapping, updated with ``fields``."""
        if isinstance(model, BaseModel):
            body: dict[str, Any] = model.model_dump(mode="json", exclude_unset=True)
        else:
            body = dict(model or {})
        body.update(fields)
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        return self._request(
            "POST",
            path,
            json=to_jsonable_python(body),
            headers=headers,
            idempotent=idempotency_key is not None,
        )

    def _get(self, path: str, params: Mapping[str, Any] | None = None) -> httpx.Response:
        return self._request("GET", path, params=params, idempotent=True)

    def _request(
        self, method: str, path: str, *, idempotent: bool = False, **kwargs: Any
    ) -> httpx.Response:
        """Send once (or with retries when ``idempotent``); raise SlipevoError on failure."""
        attempts = self.retries + 1 if idempotent else 1
        for attempt in range(attempts):
            try:
                response = self.http.request(method, path, **kwargs)
                break
            except RETRYABLE as exc:
                if attempt + 1 >= attempts:
                    raise SlipevoError(None, self._unreachable(exc, attempts)) from exc
                time.sleep(self.backoff * 2**attempt)
            except httpx.TimeoutException as exc:
                raise SlipevoError(None, f"{self.base_url} did not answer in time") from exc
            except httpx.HTTPError as exc:
                raise SlipevoError(None, f"request to {self.base_url} failed: {exc}") from exc
        if response.is_error:
            raise SlipevoError(response.status_code, error_message(response))
        return response

    def _unreachable(self, exc: Exception, attempts: int) -> str:
        tries = "once" if attempts == 1 else f"{attempts} times"
        reason = " ".join(str(exc).split()) or type(exc).__name__
        return f"cannot reach the slipevo service at {self.base_url} (tried {tries}: {reason})"


def _params(**values: Any) -> dict[str, Any]:
    return {key: str(value) for key, value in values.items() if value is not None}


def _parse(model: type[Model], response: httpx.Response) -> Model:
    try:
        return model.model_validate_json(response.content)
    except ValueError as exc:
        message = f"unexpected answer to {response.request.url}: {' '.join(str(exc).split())}"
        raise SlipevoError(response.status_code, message) from exc
