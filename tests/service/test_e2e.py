"""End to end with real processes: ``slipevo serve`` and ``slipevo worker`` as subprocesses.

- a submitted job succeeds and its best rule set equals ``slipevo evolve``'s with the same seed;
- a worker killed with SIGKILL mid-job: a new worker resumes from the last checkpoint, the
  result equals an uninterrupted run, no generation is missing or duplicated;
- SIGTERM gives the running job back to the queue at its checkpoint;
- two workers on one database never run the same job (SQLite and PostgreSQL);
- a job whose worker is killed three times succeeds (each attempt made progress), and a
  restarted worker resumes its dead predecessor's job at once, not after the lease.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import database_url_for
from subprocesses import Processes, free_port, upgraded, wait_for

from service.records import AttemptOutcome, JobStatus
from service.store import Store
from worker.ga import evolve
from worker.run import evaluator_for
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
#: Worker settings that make a lost lease visible within seconds.
FAST_LEASES = {
    "SLIPEVO_LEASE_SECONDS": "2",
    "SLIPEVO_HEARTBEAT_SECONDS": "0.3",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_WORKERS": "local",
}
GRID = {
    "angles": {"min": 60, "max": 80, "count": 4},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
}
#: A job slow enough (about 0.7 s a generation) to be killed in the middle.


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=FAST_LEASES)
    yield running
    running.stop_all(graceful=False)


def start_server(processes: Processes, database_url: str) -> httpx.Client:
    """``slipevo serve --no-worker`` on a free port; a client once /healthz answers."""
    port = free_port()
    server = processes.start(
        "serve", "--no-worker", "--port", str(port), "--database-url", upgraded(database_url)
    )
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    wait_for(lambda: _healthy(client), 60, lambda: processes.log(server))
    return client


def _healthy(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


def start_worker(
    processes: Processes, database_url: str, *args: str, env: dict[str, str] | None = None
) -> subprocess.Popen[bytes]:
    return processes.start("worker", "--database-url", database_url, *args, env=env)


def job_in(generations: int, seed: int, grid: dict[str, Any] = GRID) -> dict[str, Any]:
    return {
        "mode": "online",
        "criterion": "success_rate",
        "generations": generations,
        "population": 8,
        "seed": seed,
        "grid": grid,
        "scenario": {"t_max": 10},
    }


def slow_job_in(generations: int, seed: int) -> dict[str, Any]:
    """A job whose generations take long enough (about 0.2 s each with the compiled kernel) for
    a test to kill its worker between two of them: offline, 16 × 16 starts over SPEC's ranges,
    t_max 100 s."""
    grid = {
        "angles": {"min": 20, "max": 90, "count": 16},
        "stiffness": {"min": 2_000, "max": 80_000, "count": 16},
    }
    return {**job_in(generations, seed, grid), "mode": "offline", "scenario": {"t_max": 100}}


def finished(client: httpx.Client, job_id: str) -> dict[str, Any] | None:
    job: dict[str, Any] = client.get(f"/v1/jobs/{job_id}").json()
    return job if JobStatus(job["status"]).finished else None


def uninterrupted(job: dict[str, Any]) -> Any:
    settings = EvolutionSettings.from_dict(job["settings"])
    with evaluator_for(settings, "local") as evaluator:
        return evolve(settings, evaluator)


@pytest.mark.parametrize("workers", ["local", "ray"])
def test_a_job_equals_slipevo_evolve(tmp_path: Path, processes: Processes, workers: str) -> None:
    url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    client = start_server(processes, url)
    worker = start_worker(processes, url, "--workers", workers, "--ray-cpus", "1")
    job = client.post("/v1/jobs", json=job_in(3, seed=21)).json()
    done = wait_for(lambda: finished(client, job["id"]), 120, lambda: processes.log(worker))
    assert done["status"] == "succeeded", done
    best = client.get(f"/v1/jobs/{job['id']}/best").json()

    out = tmp_path / "evolve.json"
    evolve_args = ["--mode", "online", "--criterion", "success_rate", "--generations", "3"]
    evolve_args += ["--population", "8", "--seed", "21", "--angles", "60:80:4"]
    evolve_args += ["--stiffness", "10000:40000:4", "--t-max", "10", "--out", str(out)]
    subprocess.run(
        [sys.executable, "-m", "clients.cli", "evolve", *evolve_args],
        check=True,
        capture_output=True,
        cwd=tmp_path,
    )
    expected = json.loads(out.read_text())
    for key in ("genome", "rendering", "success_rate", "mean_recovery", "recovery_unit"):
        assert best[key] == expected[key], key
    assert best["generation"] == expected["generation"]
    assert best["generations_evaluated"] == expected["generations_evaluated"] == 3
    assert best["settings"] == expected["settings"]
    csv_text = client.get(f"/v1/jobs/{job['id']}/best", params={"format": "csv"}).text
    assert repr(expected["genome"][3]) in csv_text


def test_serve_runs_an_embedded_worker_and_stops_cleanly(
    tmp_path: Path, processes: Processes
) -> None:
    port = free_port()
    upgraded(f"sqlite:///{tmp_path / 'd' / 'slipevo.db'}")  # the database of --data-dir
    server = processes.start("serve", "--port", str(port), "--data-dir", str(tmp_path / "d"))
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    wait_for(lambda: _healthy(client), 60, lambda: processes.log(server))
    job = client.post("/v1/jobs", json=job_in(2, seed=4)).json()
    done = wait_for(lambda: finished(client, job["id"]), 120, lambda: processes.log(server))
    assert done["status"] == "succeeded"
    assert (tmp_path / "d" / "slipevo.db").exists()
    children = subprocess.run(
        ["pgrep", "-P", str(server.pid)], capture_output=True, text=True
    ).stdout.split()
    assert len(children) == 1  # the embedded worker
    server.send_signal(signal.SIGTERM)
    assert server.wait(60) == 0, processes.log(server)
    assert not os.path.exists(f"/proc/{children[0]}") or _zombie(children[0])


def _zombie(pid: str) -> bool:
    status = Path(f"/proc/{pid}/status").read_text()
    return "State:\tZ" in status


def test_a_killed_worker_is_resumed_from_its_checkpoint(
    tmp_path: Path, processes: Processes
) -> None:
    url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    client = start_server(processes, url)
    job = client.post("/v1/jobs", json=slow_job_in(8, seed=5)).json()
    first = start_worker(processes, url)
    progress = lambda: client.get(f"/v1/jobs/{job['id']}").json()["progress"]["generation"]  # noqa: E731
    wait_for(lambda: progress() >= 2, 120, lambda: processes.log(first))
    first.send_signal(signal.SIGKILL)
    first.wait()
    at_kill = client.get(f"/v1/jobs/{job['id']}").json()
    assert at_kill["status"] == "running" and 2 <= at_kill["progress"]["generation"] < 8

    second = start_worker(processes, url)
    done = wait_for(lambda: finished(client, job["id"]), 180, lambda: processes.log(second))
    assert done["status"] == "succeeded", done
    outcomes = [a["outcome"] for a in done["attempts"]]
    assert outcomes == [AttemptOutcome.LEASE_EXPIRED, AttemptOutcome.SUCCEEDED]
    resumed_at = done["attempts"][1]["start_generation"]
    assert resumed_at == at_kill["progress"]["generation"] == done["attempts"][0]["end_generation"]
    assert f"attempt 2 from generation {resumed_at}" in processes.log(second)

    generations = client.get(f"/v1/jobs/{job['id']}/generations").json()["data"]
    assert [g["generation"] for g in generations] == list(range(8))
    assert [g["attempt"] for g in generations] == [1] * resumed_at + [2] * (8 - resumed_at)
    final = uninterrupted(done)
    for got, stats in zip(generations, final.history, strict=True):
        assert got["best_genome"] == stats.best_genome
        assert got["mean_mean_recovery"] == stats.mean_mean_recovery
    best = client.get(f"/v1/jobs/{job['id']}/best").json()
    assert best["genome"] == final.best.genome.tolist()
    assert (best["success_rate"], best["mean_recovery"]) == (
        final.best.success_rate,
        final.best.mean_recovery,
    )


def test_sigterm_gives_the_job_back(tmp_path: Path, processes: Processes) -> None:
    url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    store = Store.open(upgraded(url))
    job, _ = store.create_job(EvolutionSettings.from_dict(slow_job_in(8, seed=9)))
    worker = start_worker(processes, url)
    wait_for(
        lambda: store.get_job(job.id).generations_done >= 1, 120, lambda: processes.log(worker)
    )
    worker.send_signal(signal.SIGTERM)
    assert worker.wait(60) == 0
    after = store.get_job(job.id)
    assert after.status == JobStatus.QUEUED and after.generations_done < 8
    assert after.attempts[0].outcome == AttemptOutcome.RELEASED
    assert store.latest_checkpoint(job.id).generation == after.generations_done  # type: ignore[union-attr]
    store.close()


@pytest.mark.parametrize("kind", ["sqlite", "postgresql"])
def test_two_workers_never_run_the_same_job(
    kind: str, tmp_path: Path, processes: Processes
) -> None:
    for url in database_url_for(kind, tmp_path):
        store = Store.open(upgraded(url))
        small = {**job_in(2, seed=0), "population": 4}
        ids = []
        for seed in range(12):
            settings = EvolutionSettings.from_dict({**small, "seed": seed})
            ids.append(store.create_job(settings)[0].id)
        workers = [
            start_worker(processes, url, "--until-idle", "--worker-id", f"w{i}") for i in (0, 1)
        ]
        for worker in workers:
            assert worker.wait(180) == 0, processes.log(worker)
        started = {
            f"w{i}": re.findall(r"job (\w+): attempt \d+ from", processes.log(w))
            for i, w in enumerate(workers)
        }
        every = started["w0"] + started["w1"]
        assert started["w0"] and started["w1"]  # both worked, concurrently
        assert sorted(every) == sorted(ids)  # each job was started once, by one worker
        for job_id in ids:
            job = store.get_job(job_id)
            assert job.status == JobStatus.SUCCEEDED and len(job.attempts) == 1
            owner = "w0" if job_id in started["w0"] else "w1"
            assert job.attempts[0].worker_id == owner
            assert [g.attempt for g in store.generations(job_id)] == [1, 1]
        store.close()


def test_a_job_killed_three_times_still_succeeds(tmp_path: Path, processes: Processes) -> None:
    """SIGKILL after each new generation, three times (SLIPEVO_MAX_ATTEMPTS is 3): every
    attempt made progress, so none counts against the job; each restart resumes it at once
    (the claim's process is gone) and the result equals an uninterrupted run."""
    url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    client = start_server(processes, url)
    job = client.post("/v1/jobs", json=slow_job_in(12, seed=8)).json()
    progress = lambda: client.get(f"/v1/jobs/{job['id']}").json()["progress"]["generation"]  # noqa: E731
    for _ in range(3):
        before = progress()
        worker = start_worker(processes, url, env={"SLIPEVO_MAX_ATTEMPTS": "3"})
        wait_for(lambda: progress() > before, 120, lambda: processes.log(worker))  # noqa: B023
        worker.send_signal(signal.SIGKILL)
        worker.wait()
    last = start_worker(processes, url, env={"SLIPEVO_MAX_ATTEMPTS": "3"})
    done = wait_for(lambda: finished(client, job["id"]), 180, lambda: processes.log(last))
    assert done["status"] == "succeeded", done
    assert done["error"] is None
    outcomes = [a["outcome"] for a in done["attempts"]]
    assert outcomes == [AttemptOutcome.LEASE_EXPIRED] * 3 + [AttemptOutcome.SUCCEEDED]
    assert all("is gone" in a["error"] for a in done["attempts"][:3])
    generations = client.get(f"/v1/jobs/{job['id']}/generations").json()["data"]
    assert [g["generation"] for g in generations] == list(range(12))
    final = uninterrupted(done)
    assert generations[-1]["best_genome"] == final.history[-1].best_genome


@pytest.mark.parametrize("kind", ["sqlite", "postgresql"])
def test_a_restarted_worker_resumes_its_job_within_seconds(
    kind: str, tmp_path: Path, processes: Processes
) -> None:
    """With a 60 s lease: the restarted worker finds the claim of its dead predecessor and
    resumes the job at once, not after the lease."""
    for url in database_url_for(kind, tmp_path):
        resume_after_a_restart(processes, url)


def resume_after_a_restart(processes: Processes, url: str) -> None:
    client = start_server(processes, url)
    job = client.post("/v1/jobs", json=slow_job_in(4, seed=2)).json()
    slow_lease = {"SLIPEVO_LEASE_SECONDS": "60", "SLIPEVO_HEARTBEAT_SECONDS": "20"}
    first = start_worker(processes, url, env=slow_lease)
    read = lambda: client.get(f"/v1/jobs/{job['id']}").json()  # noqa: E731
    wait_for(lambda: read()["progress"]["generation"] >= 1, 120, lambda: processes.log(first))
    first.send_signal(signal.SIGKILL)
    first.wait()
    killed_at = time.monotonic()
    second = start_worker(processes, url, env=slow_lease)
    resumed = wait_for(
        lambda: len(read()["attempts"]) == 2 and read(), 20, lambda: processes.log(second)
    )
    assert time.monotonic() - killed_at < 20  # the lease had 40 s or more left
    assert resumed["attempts"][0]["outcome"] == AttemptOutcome.LEASE_EXPIRED
    done = wait_for(lambda: finished(client, job["id"]), 120, lambda: processes.log(second))
    assert done["status"] == "succeeded" and done["error"] is None
