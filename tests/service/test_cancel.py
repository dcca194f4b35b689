"""Cancel stops any job within seconds, and its worker then takes the next one:

- a step sweep that would run for hours (the issue's: 40 heights on a 200 × 200 grid, t_max
  1000 s, dt 1e-5 s), cancelled 5 s after it started, through real server and worker processes;
- an evolution whose first generation takes several seconds, cancelled in it (the in-process
  job worker with the real evaluator), ends without recording a generation (SQLite and
  PostgreSQL).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest
from small import slow_offline
from subprocesses import Processes, free_port, upgraded, wait_for

from service.jobworker import JobWorker
from service.records import AttemptOutcome, JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
#: The issue's sweep: about 2 h of both cores of the test machine (lane_steps 3.2e14).
HOURS_LONG_SWEEP = {
    "kind": "step_sweep",
    "mode": "online",
    "genome": GENOME,
    "grid": {
        "angles": {"min": 20, "max": 90, "count": 200},
        "stiffness": {"min": 2_000, "max": 80_000, "count": 200},
    },
    "scenario": {"t_max": 1000, "dt": 1e-5},
    "step_heights": [round(-0.02 + 0.001 * i, 3) for i in range(40)],
}
SMALL_JOB = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 1,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 5},
}
#: Seconds within which a cancelled job must have ended.
CANCEL_WITHIN = 15


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    env = {
        "SLIPEVO_POLL_SECONDS": "0.1",
        "SLIPEVO_WORKERS": "local",
        "SLIPEVO_MAX_LANE_STEPS": "1e15",  # the sweep's budget, whatever the default
    }
    running = Processes(tmp_path, env=env)
    yield running
    running.stop_all(graceful=False)


def _healthy(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


def test_an_hours_long_analysis_is_cancelled_within_seconds(
    tmp_path: Path, processes: Processes
) -> None:
    url = upgraded(f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}")
    port = free_port()
    server = processes.start("serve", "--no-worker", "--port", str(port), "--database-url", url)
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    wait_for(lambda: _healthy(client), 60, lambda: processes.log(server))
    sweep = client.post("/v1/analyses", json=HOURS_LONG_SWEEP)
    assert sweep.status_code == 201, sweep.text
    analysis = sweep.json()
    job = client.post("/v1/jobs", json=SMALL_JOB).json()  # queued behind it
    worker = processes.start("worker", "--database-url", url)
    read = lambda: client.get(f"/v1/analyses/{analysis['id']}").json()  # noqa: E731
    wait_for(lambda: read()["status"] == "running", 120, lambda: processes.log(worker))
    time.sleep(5)
    assert read()["status"] == "running"
    assert client.post(f"/v1/analyses/{analysis['id']}/cancel").status_code == 200
    asked = time.monotonic()
    done = wait_for(
        lambda: read()["status"] != "running" and read(),
        CANCEL_WITHIN,
        lambda: processes.log(worker),
    )
    assert time.monotonic() - asked < CANCEL_WITHIN
    assert done["status"] == "cancelled"
    assert [a["outcome"] for a in done["attempts"]] == [AttemptOutcome.CANCELLED]
    after = wait_for(
        lambda: (j := client.get(f"/v1/jobs/{job['id']}").json())["status"] == "succeeded" and j,
        120,
        lambda: processes.log(worker),
    )
    assert after["progress"]["generation"] == 2


def long_generation(seed: int) -> EvolutionSettings:
    """Three generations of 200 genomes on 60 × 60 offline starts: 25 s a generation on two
    quiet cores here (50 genomes on 40 × 40 took ~3 s and could end its generation before the
    cancel was seen)."""
    return slow_offline(seed=seed, population=200, starts=60, generations=3)


def test_an_evolution_is_cancelled_within_its_generation(
    make_store: Callable[..., Store], small_settings: Callable[..., EvolutionSettings]
) -> None:
    store = Store(make_store().engine)  # the database's clock, not shifted
    long = store.create_job(long_generation(seed=6))[0]
    small = store.create_job(small_settings(generations=2))[0]
    service = ServiceSettings(lease_seconds=30, poll_seconds=0.05)
    worker = JobWorker(store, service, workers="local")
    thread = threading.Thread(target=worker.run, daemon=True)
    thread.start()
    try:
        wait_for(lambda: store.get_job(long.id).status == JobStatus.RUNNING, 60)
        time.sleep(2)
        assert store.get_job(long.id).generations_done == 0  # still in its first generation
        store.request_cancel(long.id)
        asked = time.monotonic()
        wait_for(lambda: store.get_job(long.id).status.finished, 10)
        assert time.monotonic() - asked < 10
        cancelled = store.get_job(long.id)
        assert cancelled.status == JobStatus.CANCELLED and cancelled.generations_done == 0
        assert [a.outcome for a in cancelled.attempts] == [AttemptOutcome.CANCELLED]
        wait_for(lambda: store.get_job(small.id).status == JobStatus.SUCCEEDED, 60)
    finally:
        worker.stop.set()
        thread.join(60)
