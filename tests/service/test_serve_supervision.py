"""``slipevo serve`` supervises its embedded worker (real server and worker processes): kill -9
of the worker while a job runs makes ``/healthz`` answer 503 with the reason until a new worker
is started, which resumes the job within seconds; the job succeeds with the genome of an
uninterrupted run."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from subprocesses import Processes, free_port, upgraded, wait_for

from service.records import AttemptOutcome, JobStatus
from worker.ga import evolve
from worker.run import evaluator_for
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

ENV = {
    "SLIPEVO_LEASE_SECONDS": "60",  # the new worker must not wait for the lease
    "SLIPEVO_HEARTBEAT_SECONDS": "5",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_WORKERS": "local",
}
#: Offline, 16 × 16 starts over SPEC's ranges, t_max 100 s: generations of a fraction of a second.
JOB = {
    "mode": "offline",
    "criterion": "success_rate",
    "generations": 6,
    "population": 8,
    "seed": 12,
    "grid": {
        "angles": {"min": 20, "max": 90, "count": 16},
        "stiffness": {"min": 2_000, "max": 80_000, "count": 16},
    },
    "scenario": {"t_max": 100},
}


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=ENV)
    yield running
    running.stop_all(graceful=False)


def health(client: httpx.Client) -> tuple[int, dict[str, Any]] | None:
    try:
        response = client.get("/healthz")
    except httpx.TransportError:
        return None
    return response.status_code, response.json()


def worker_pids(server: subprocess.Popen[bytes]) -> list[int]:
    found = subprocess.run(["pgrep", "-P", str(server.pid)], capture_output=True, text=True)
    return [int(pid) for pid in found.stdout.split()]


def test_a_killed_embedded_worker_is_restarted(tmp_path: Path, processes: Processes) -> None:
    upgraded(f"sqlite:///{tmp_path / 'd' / 'slipevo.db'}")
    port = free_port()
    server = processes.start("serve", "--port", str(port), "--data-dir", str(tmp_path / "d"))
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    ok = wait_for(lambda: health(client), 60, lambda: processes.log(server))
    assert ok == (200, {"status": "ok", "database": "ok", "worker": "running"})
    job = client.post("/v1/jobs", json=JOB).json()
    read = lambda: client.get(f"/v1/jobs/{job['id']}").json()  # noqa: E731
    wait_for(lambda: read()["progress"]["generation"] >= 1, 120, lambda: processes.log(server))
    (first,) = worker_pids(server)
    subprocess.run(["kill", "-9", str(first)], check=True)
    killed_at = time.monotonic()
    down = wait_for(lambda: (h := health(client)) and h[0] == 503 and h, 10)
    assert down[1]["worker"] == "down" and f"pid {first}" in down[1]["reason"]
    resumed = wait_for(lambda: len(read()["attempts"]) == 2, 20, lambda: processes.log(server))
    assert resumed and time.monotonic() - killed_at < 20  # not after the 60 s lease
    (second,) = worker_pids(server)
    assert second != first
    assert health(client) == (200, {"status": "ok", "database": "ok", "worker": "running"})
    done = wait_for(
        lambda: JobStatus(read()["status"]).finished and read(), 180, lambda: processes.log(server)
    )
    assert done["status"] == "succeeded", done
    assert [a["outcome"] for a in done["attempts"]] == [
        AttemptOutcome.LEASE_EXPIRED,
        AttemptOutcome.SUCCEEDED,
    ]
    assert f"the embedded worker (pid {first}) died (killed by signal 9)" in processes.log(server)
    registry = {w["pid"]: w for w in client.get("/v1/workers").json()["data"]}  # both registered
    assert [registry[pid]["id"] for pid in (first, second)] == [
        a["worker_id"] for a in done["attempts"]
    ]
    assert registry[second]["state"] == "alive" and registry[second]["jobs_finished"] == 1
    assert registry[first]["stopped_at"] is None and registry[first]["jobs_finished"] == 0
    settings = EvolutionSettings.from_dict(done["settings"])
    with evaluator_for(settings, "local") as evaluator:
        final = evolve(settings, evaluator)
    assert final.best is not None
    best = client.get(f"/v1/jobs/{job['id']}/best").json()
    assert best["genome"] == final.best.genome.tolist()
