"""``SLIPEVO_LOG_FORMAT=json`` (or ``--log-format json``): a small job's whole run through real
processes (``slipevo serve`` with its access log and its embedded ``slipevo worker``) writes
nothing but JSON lines, uvicorn's own included; the worker's lines about the job name the job and
the worker (its heartbeat thread's too), its generation lines the generation, the API's request
lines the request id the client got back. An exception is one line with its traceback as a
field. The plain format is the one it always was."""

from __future__ import annotations

import json
import re
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import httpx
import pytest
from loglines import captured
from subprocesses import Processes, free_port, upgraded, wait_for

from service import logs
from service.api.requestid import HEADER
from service.jobwatch import Heartbeat
from service.records import JobStatus
from service.store import Store
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

ENV = {"SLIPEVO_WORKERS": "local", "SLIPEVO_POLL_SECONDS": "0.1"}
#: A job of a second or two: online, 3 × 3 starts, t_max 5 s, 4 genomes, 2 generations.
JOB = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 7,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 5},
}
FIELDS = ["time", "level", "logger", "message"]
#: 2026-12-20 04:00:00,123 slipevo.jobworker INFO worker host:1:abc started (local, 1 at once)
PLAIN_STARTED = re.compile(
    r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3} slipevo\.jobworker INFO "
    r"worker (?P<worker>\S+) started \(local, 1 at once\)"
)


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=ENV)
    yield running
    running.stop_all()


def json_lines(text: str) -> list[dict[str, Any]]:
    """Every line of ``text`` as a JSON object with the four fields every line has (the test
    fails on any other line)."""
    entries = []
    for number, line in enumerate(text.splitlines(), 1):
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            pytest.fail(f"line {number} is not JSON: {line!r}\n{text}")
        assert isinstance(entry, dict) and list(entry)[:4] == FIELDS, line
        assert datetime.fromisoformat(entry["time"]).utcoffset() == UTC.utcoffset(None), line
        entries.append(entry)
    return entries


def test_a_small_jobs_run_logs_json_lines_with_their_ids(
    tmp_path: Path, processes: Processes
) -> None:
    upgraded(f"sqlite:///{tmp_path / 'd' / 'slipevo.db'}")
    port = free_port()
    server = processes.start(  # the option: serve passes it on to its worker
        "serve", "--port", str(port), "--data-dir", str(tmp_path / "d"), "--access-log",
        "--log-format", "JSON",
    )  # fmt: skip
    answered: list[httpx.Response] = []
    client = httpx.Client(
        base_url=f"http://127.0.0.1:{port}",
        timeout=10,
        event_hooks={"response": [answered.append]},
    )

    def up() -> bool:
        try:
            return client.get("/healthz").status_code == 200
        except httpx.TransportError:
            return False

    wait_for(up, 60, lambda: processes.log(server))
    created = client.post("/v1/jobs", json=JOB, headers={HEADER: "logs-test.1"})
    assert created.status_code == 201, created.text
    assert created.headers[HEADER] == "logs-test.1"
    job = created.json()["id"]
    unknown = client.get("/v1/jobs/" + "0" * 32, headers={HEADER: "not valid!"})
    assert unknown.status_code == 404 and re.fullmatch("[0-9a-f]{32}", unknown.headers[HEADER])
    done = wait_for(
        lambda: (
            JobStatus((read := client.get(f"/v1/jobs/{job}").json())["status"]).finished and read
        ),
        120,
        lambda: processes.log(server),
    )
    assert done["status"] == "succeeded", done
    processes.stop_all()
    assert server.returncode == 0, processes.log(server)

    lines = json_lines(processes.log(server))
    assert {"uvicorn.error", "slipevo.serve"} <= {line["logger"] for line in lines}
    access = {line["request_id"]: line for line in lines if line["logger"] == "uvicorn.access"}
    for response in answered:
        line = access[response.headers[HEADER]]
        request = response.request
        expected = f'"{request.method} {request.url.raw_path.decode()} HTTP/1.1" '
        assert expected + str(response.status_code) in line["message"], line
    assert len(access) == len(answered)  # one line each, every id distinct

    (started,) = [line for line in lines if " started (local, 1 at once)" in line["message"]]
    worker = started["worker_id"]
    assert started["message"] == f"worker {worker} started (local, 1 at once)"
    about_job = [line for line in lines if line["message"].startswith(f"job {job}: ")]
    assert about_job and all(
        line["job_id"] == job and line["worker_id"] == worker for line in about_job
    ), about_job
    recorded = {
        int(found["n"]): line["generation"]
        for line in about_job
        if (found := re.search(r"generation (?P<n>\d+)/2 recorded", line["message"]))
    }
    assert recorded == {1: 1, 2: 2}
    assert all("generation" not in line for line in lines if "recorded" not in line["message"])


def test_a_worker_takes_its_format_from_the_environment(
    tmp_path: Path, processes: Processes
) -> None:
    url = upgraded(f"sqlite:///{tmp_path / 'd' / 'slipevo.db'}")
    args = ["worker", "--until-idle", "--database-url", url, "--worker-id", "w-1"]
    worker = processes.start(*args, env={"SLIPEVO_LOG_FORMAT": "json"})
    assert worker.wait(120) == 0, processes.log(worker)
    lines = json_lines(processes.log(worker))
    assert [(line["message"], line.get("worker_id")) for line in lines] == [
        ("worker w-1 started (local, 1 at once)", "w-1"),
        ("worker w-1 stopped", "w-1"),
    ]


def test_the_plain_format_is_as_it_was(tmp_path: Path, processes: Processes) -> None:
    url = upgraded(f"sqlite:///{tmp_path / 'd' / 'slipevo.db'}")
    worker = processes.start("worker", "--until-idle", "--database-url", url)
    assert worker.wait(120) == 0, processes.log(worker)
    first = processes.log(worker).splitlines()[0]
    assert PLAIN_STARTED.fullmatch(first), first


def test_an_uncaught_exception_and_a_warning_are_json_lines_too(tmp_path: Path) -> None:
    program = (
        "import warnings\n"
        "from service import logs\n"
        "logs.configure('json')\n"
        "warnings.warn('careful')\n"
        "raise RuntimeError('boom')\n"
    )
    ran = subprocess.run(
        [sys.executable, "-c", program], capture_output=True, text=True, timeout=60
    )
    assert ran.returncode == 1 and ran.stdout == ""
    warned, crashed = json_lines(ran.stderr)
    assert warned["logger"] == "py.warnings" and "careful" in warned["message"]
    assert crashed["level"] == "CRITICAL" and crashed["message"] == "uncaught exception"
    assert crashed["exception"].startswith("Traceback (most recent call last):")
    assert crashed["exception"].endswith("RuntimeError: boom")


def test_a_jobs_heartbeat_thread_logs_with_the_jobs_ids(tmp_path: Path) -> None:
    path = tmp_path / "slipevo.db"
    store = Store.open(upgraded(f"sqlite:///{path}"))
    try:
        store.create_job(EvolutionSettings.from_dict(JOB))
        claim = store.claim_next_job("w-1", 60)
        assert claim is not None
        with sqlite3.connect(path) as db:  # every heartbeat fails from now on
            db.execute("ALTER TABLE jobs RENAME TO gone")
        with (
            captured("slipevo.jobworker") as lines,
            logs.bound(job_id=claim.job.id, worker_id="w-1"),
            Heartbeat(store, claim, 60, 0.05),
        ):
            wait_for(lambda: lines, 10)
    finally:
        store.close()
    assert lines[0].getMessage() == f"heartbeat of job {claim.job.id} failed"
    assert (getattr(lines[0], "job_id", None), getattr(lines[0], "worker_id", None)) == (
        claim.job.id,
        "w-1",
    )
