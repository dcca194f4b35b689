"""``SlipevoClient`` against a real ``slipevo serve`` and job worker (subprocesses)."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from live_service import TINY_JOB, free_port

import sim
from clients.client import SlipevoClient, SlipevoError
from service.api.jobs import CSV_COLUMNS
from service.records import JobStatus
from service.schemas.jobs import GridIn, JobCreate, JobPublic, ScenarioIn

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def api(service_url: str) -> Any:
    with SlipevoClient(service_url, timeout=10) as client:
        yield client


@pytest.fixture(scope="module")
def done(api: SlipevoClient) -> tuple[JobPublic, list[JobPublic]]:
    """A tiny job, submitted and waited for; and what ``on_progress`` saw."""
    seen: list[JobPublic] = []
    job = api.submit(TINY_JOB, name="tiny")
    assert job.status == JobStatus.QUEUED and job.name == "tiny"
    final = api.wait(job.id, on_progress=seen.append, poll=0.1, timeout=120)
    return final, seen


def test_wait_returns_the_final_job_and_reports_progress(
    done: tuple[JobPublic, list[JobPublic]],
) -> None:
    final, seen = done
    assert final.status == JobStatus.SUCCEEDED, final.error
    assert final.progress.generation == final.progress.total == 2
    assert seen[-1] == final
    generations = [j.progress.generation for j in seen]
    assert generations == sorted(generations) and generations[0] == 0
    states = [(j.status, j.progress.generation) for j in seen]
    assert len(set(states)) == len(states)  # called only when something changed


def test_wait_follows_the_job_with_long_polls(api: SlipevoClient) -> None:
    """After the first read, every read names the state the client has (If-None-Match) and
    asks the service to hold the answer until the job changes (``wait``)."""
    sent: list[httpx.Request] = []
    api.http.event_hooks["request"].append(sent.append)
    try:
        job = api.submit({**TINY_JOB, "seed": 5})
        final = api.wait(job.id, poll=10, timeout=120)
    finally:
        api.http.event_hooks["request"].remove(sent.append)
    assert final.status == JobStatus.SUCCEEDED
    reads = [r for r in sent if r.method == "GET" and r.url.path == f"/v1/jobs/{job.id}"]
    assert len(reads) >= 2 and "if-none-match" not in reads[0].headers
    for read in reads[1:]:
        assert read.headers["if-none-match"].startswith('"')
        assert float(read.url.params["wait"]) > 0


def test_job_jobs_generations(api: SlipevoClient, done: tuple[JobPublic, Any]) -> None:
    final, _ = done
    assert api.job(final.id) == final
    succeeded = api.jobs(status="succeeded", mode="online", limit=200)
    assert final.id in [j.id for j in succeeded.data]
    assert all(j.status == JobStatus.SUCCEEDED for j in succeeded.data)
    assert final.id not in [j.id for j in api.jobs(mode="offline").data]
    page = api.jobs(offset=0, limit=1)
    assert page.limit == 1 and len(page.data) == 1 and page.count >= 1
    generations = api.generations(final.id)
    assert generations.job_id == final.id
    assert [g.generation for g in generations.data] == [0, 1]


def test_best_and_download_best(
    api: SlipevoClient, service_url: str, done: tuple[JobPublic, Any], tmp_path: Path
) -> None:
    final, _ = done
    raw = httpx.get(f"{service_url}/v1/jobs/{final.id}/best").json()
    best = api.best(final.id)
    assert best.model_dump(mode="json") == raw
    assert best.genome == final.best.genome  # type: ignore[union-attr]
    as_json = api.download_best(final.id, tmp_path / "best.json")
    assert json.loads(as_json.read_text()) == raw
    as_csv = api.download_best(final.id, tmp_path / "best.csv", format="csv")
    rows = list(csv.reader(as_csv.open()))
    assert rows[0] == list(CSV_COLUMNS)
    assert [float(g) for g in rows[1][1:11]] == raw["genome"]


def test_genomes(api: SlipevoClient, done: tuple[JobPublic, Any]) -> None:
    final, _ = done
    found = api.genomes(mode="online", criterion="success_rate", limit=3)
    assert 1 <= found.count <= 3
    rates = [g.success_rate for g in found.data]
    assert rates == sorted(rates, reverse=True)
    assert found.data[0].success_rate >= final.best.success_rate  # type: ignore[union-attr]
    assert api.genomes(mode="offline").count == 0


def test_submit_a_job_create_and_idempotency(api: SlipevoClient) -> None:
    job_in = JobCreate(
        mode="online",  # type: ignore[arg-type]
        criterion="recovery_time",  # type: ignore[arg-type]
        generations=1,
        population=4,
        grid=GridIn.model_validate(TINY_JOB["grid"]),
        scenario=ScenarioIn(t_max=5),
    )
    first = api.submit(job_in, idempotency_key="k-1")
    again = api.submit(job_in, idempotency_key="k-1")
    assert again.id == first.id and first.criterion == "recovery_time"
    with pytest.raises(SlipevoError) as conflict:
        api.submit(job_in.model_copy(update={"seed": 9}), idempotency_key="k-1")
    assert conflict.value.status == 422 and "k-1" in conflict.value.message
    assert api.wait(first.id, poll=0.1, timeout=120).status == JobStatus.SUCCEEDED


def test_submit_passes_adapt_body_and_rules(api: SlipevoClient) -> None:
    """As JSON or as the settings dataclasses; a request without them is the one before."""
    tiny = {**TINY_JOB, "generations": 1, "population": 4}
    job = api.submit(tiny, adapt=sim.Adapt.ANGLE, body=sim.Body(mass=70),
                     rules={"threshold": 0.02}, idempotency_key="model-2")  # fmt: skip
    assert job.settings.adapt == sim.Adapt.ANGLE  # typed (the service's EvolutionSettingsPublic)
    settings = job.settings.model_dump(mode="json")
    assert settings["body"] == dataclasses.asdict(sim.Body(mass=70))
    assert settings["rules"] == dataclasses.asdict(sim.Rules(threshold=0.02))
    with pytest.raises(SlipevoError) as conflict:
        api.submit(tiny, idempotency_key="model-2")
    assert conflict.value.status == 422
    with pytest.raises(SlipevoError) as refused:
        api.submit(tiny, body={"mass": -70})
    assert refused.value.status == 422 and "body.mass" in refused.value.message
    assert api.wait(job.id, poll=0.1, timeout=120).status == JobStatus.SUCCEEDED


def test_cancel_and_409(api: SlipevoClient) -> None:
    long = {**TINY_JOB, "generations": 200, "seed": 11}
    job = api.submit(long)
    cancelled = api.cancel(job.id)
    assert cancelled.status == JobStatus.CANCELLED or cancelled.cancel_requested
    final = api.wait(job.id, poll=0.1, timeout=60)
    assert final.status == JobStatus.CANCELLED
    with pytest.raises(SlipevoError) as finished:
        api.cancel(job.id)
    assert finished.value.status == 409
    assert "only queued or running jobs can be cancelled" in finished.value.message


def test_a_fresh_client_imports_the_schemas_on_first_use(
    api: SlipevoClient, service_url: str
) -> None:
    """In a new interpreter, ``import clients.client`` loads no schema and no pydantic model
    (sim.lazy.deferred_names); a submit and a cancel there build a :class:`JobCreate`, send it and
    return the service's own :class:`JobPublic`."""
    long = {**TINY_JOB, "generations": 200, "seed": 12}
    code = (
        "import json, sys\n"
        "from clients.client import JobCreate, SlipevoClient\n"
        "lazy = ('pydantic.main', 'service.schemas', 'service.schemas.jobs', 'sim.params')\n"
        "loaded = [m for m in lazy if m in sys.modules]\n"
        f"with SlipevoClient({service_url!r}) as client:\n"
        f"    job_in = JobCreate(**{long!r})\n"
        "    job = client.cancel(client.submit(job_in, name='fresh').id)\n"
        "from service.schemas.jobs import JobCreate as Create, JobPublic\n"
        "print(json.dumps({'loaded': loaded, 'id': job.id, 'name': job.name,\n"
        "    'types': [type(job) is JobPublic, isinstance(job_in, JobCreate),\n"
        "              type(job_in) is Create, isinstance(job, JobCreate)]}))\n"
    )
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert child.returncode == 0, child.stderr
    seen = json.loads(child.stdout)
    assert seen["loaded"] == []
    assert seen["types"] == [True, True, True, False] and seen["name"] == "fresh"
    assert api.wait(seen["id"], poll=0.1, timeout=60).status == JobStatus.CANCELLED


def test_unknown_job_is_404(api: SlipevoClient) -> None:
    for call in (api.job, api.best, api.cancel, api.generations):
        with pytest.raises(SlipevoError) as unknown:
            call("no-such-job")
        if call != api.generations:  # an unknown id's generations: an empty list
            assert unknown.value.status == 404
            assert unknown.value.message == "no job has the id no-such-job"


def test_invalid_fields_are_422_with_the_field(api: SlipevoClient) -> None:
    with pytest.raises(SlipevoError) as bad:
        api.submit({**TINY_JOB, "generations": 0, "population": 2})
    assert bad.value.status == 422
    assert "generations: Input should be greater than or equal to 1" in bad.value.message
    assert "population: Input should be greater than or equal to 4" in bad.value.message
    assert str(bad.value).startswith("422: ")
    with pytest.raises(SlipevoError) as query:
        api.jobs(limit=1000)
    assert query.value.status == 422 and query.value.message.startswith("limit: ")


class CountingTransport(httpx.HTTPTransport):
    """An httpx transport that counts the requests it was asked to send."""

    def __init__(self) -> None:
        super().__init__()
        self.sent: list[float] = []

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        self.sent.append(time.monotonic())
        return super().handle_request(request)


def test_a_refused_connection_is_retried_with_backoff_then_raised() -> None:
    transport = CountingTransport()
    url = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    client = SlipevoClient(url, retries=3, backoff=0.1, transport=transport)
    with pytest.raises(SlipevoError) as down:
        client.job("any")
    assert down.value.status is None
    assert down.value.message.startswith(f"cannot reach the slipevo service at {url}")
    assert "tried 4 times" in down.value.message
    assert len(transport.sent) == 4
    gaps = [b - a for a, b in zip(transport.sent, transport.sent[1:], strict=False)]
    for gap, expected in zip(gaps, (0.1, 0.2, 0.4), strict=True):
        assert expected <= gap < expected + 0.5, gaps


def test_only_idempotent_calls_are_retried() -> None:
    transport = CountingTransport()
    url = f"http://127.0.0.1:{free_port()}"
    client = SlipevoClient(url, retries=2, backoff=0.01, transport=transport)
    for call in (lambda: client.submit(TINY_JOB), lambda: client.cancel("x")):
        transport.sent.clear()
        with pytest.raises(SlipevoError, match="tried once"):
            call()
        assert len(transport.sent) == 1
    transport.sent.clear()
    with pytest.raises(SlipevoError, match="tried 3 times"):
        client.submit(TINY_JOB, idempotency_key="retry-me")
    assert len(transport.sent) == 3
