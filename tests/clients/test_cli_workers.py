"""``slipevo workers`` against a real service (``slipevo serve`` and a ``slipevo worker`` on
SQLite): ``--json`` as the API answers, the table, ``--gone-within`` and a bad value."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
from typing import NamedTuple

import pytest
from live_service import TINY_JOB, processes_in, start_service, wait_for

from clients.client import SlipevoClient

pytestmark = pytest.mark.slow


def slipevo(*args: str, url: str) -> subprocess.CompletedProcess[str]:
    """Run ``slipevo ARGS`` (``SLIPEVO_URL=url``) and capture its output."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLIPEVO_")}
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        capture_output=True,
        text=True,
        env={**env, "SLIPEVO_URL": url},
        timeout=120,
    )


class Service(NamedTuple):
    url: str
    database_url: str


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """``slipevo serve`` on SQLite with a ``slipevo worker --workers local``."""
    folder = tmp_path_factory.mktemp("service")
    processes = processes_in(folder)
    database_url = f"sqlite:///{folder / 'slipevo.db'}"
    try:
        yield Service(start_service(processes, database_url, "--workers", "local"), database_url)
    finally:
        processes.stop_all()


@pytest.fixture(scope="module")
def service_url(service: Service) -> str:
    return service.url


@pytest.fixture(scope="module")
def worker_id(service_url: str) -> str:
    """The id of the service's worker, once it ran a tiny job to success."""
    with SlipevoClient(service_url) as client:
        job = client.submit(**TINY_JOB)
        assert client.wait(job.id, poll=1).status == "succeeded"
        done = lambda: [w for w in client.workers().data if w.jobs_finished == 1]  # noqa: E731
        (worker,) = wait_for(done, 30)
    return worker.id


def test_workers_json(service_url: str, worker_id: str) -> None:
    result = slipevo("workers", "--json", url=service_url)
    assert result.returncode == 0, result.stderr
    (worker,) = [w for w in json.loads(result.stdout)["data"] if w["id"] == worker_id]
    assert worker["state"] == "alive" and worker["gone_at"] is None
    assert (worker["jobs_finished"], worker["jobs_failed"], worker["jobs"]) == (1, 0, [])
    assert (worker["workers"], worker["ray_cpus"], worker["concurrency"]) == ("local", None, 1)


def test_workers_table_with_a_gone_one(service: Service, worker_id: str) -> None:
    """Another worker finds no work and stops at once, cleanly: gone."""
    with SlipevoClient(service.url) as client:
        (listed,) = [w for w in client.workers().data if w.id == worker_id]
    idle = ("worker", "--database-url", service.database_url, "--workers", "local",
            "--until-idle", "--worker-id", "idle-one")  # fmt: skip
    ran = subprocess.run([sys.executable, "-m", "clients.cli", *idle], capture_output=True)
    assert ran.returncode == 0, ran.stderr
    service_url = service.url
    result = slipevo("workers", url=service_url)
    assert result.returncode == 0, result.stderr
    assert "workers: 1 alive, 1 gone" in result.stdout, result.stdout
    lines = result.stdout.splitlines()
    (alive,) = [line for line in lines if worker_id in line]
    assert " alive " in alive and f" {listed.pid} " in alive and " local " in alive
    (gone,) = [line for line in lines if "idle-one" in line]
    assert " gone " in gone and " 0/1 " in gone
    shown = slipevo("workers", "--gone-within", "0", url=service_url).stdout
    assert "workers: 1 alive, 0 gone" in shown and "idle-one" not in shown


def test_a_bad_window_is_one_line_exit_2(service_url: str) -> None:
    result = slipevo("workers", "--gone-within", "-5", url=service_url)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "--gone-within" in lines[0]
