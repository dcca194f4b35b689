"""A real two-node Ray cluster: the job worker's chunks run on both nodes.

A Ray head (``ray start --head`` on 127.0.0.1, its own ports, 1 CPU) and a second node joining
it (1 CPU and a custom resource ``second``) are started in the foreground (``--block``); the
job service runs ``slipevo worker --workers ray`` with ``RAY_ADDRESS`` at the head. A job is
completed through the API and Ray's own state API (``ray.util.state``, served by the head's
dashboard) shows that its ``_run_remote_chunk`` tasks ran on both nodes. Both nodes are
stopped at the end by ending the two ``ray start --block`` processes (and their process
groups), which stops only this test's cluster, not other Ray processes on the machine.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from live_service import TINY_JOB, free_port, processes_in, start_service, wait_for

from clients.client import SlipevoClient
from service.records import JobStatus
from worker.runners import CHUNKS_PER_CPU

pytestmark = pytest.mark.slow

RAY = Path(__file__).resolve().parents[2] / ".venv" / "bin" / "ray"
CHUNK_TASK = "_run_remote_chunk"


class Cluster:
    """The two ``ray start --block`` processes and the addresses of the cluster."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.port = free_port()
        self.dashboard_port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.dashboard = f"http://127.0.0.1:{self.dashboard_port}"
        # Ray's socket paths must stay short: a temp dir of its own under /tmp.
        self.temp_dir = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))
        self.processes: list[subprocess.Popen[bytes]] = []

    def start(self, name: str, *args: str) -> None:
        log = (self.folder / f"{name}.log").open("wb")
        self.processes.append(
            subprocess.Popen(
                [str(RAY), "start", "--block", *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: stopped as one below
                env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"},
            )
        )

    def logs(self) -> str:
        return "\n".join(p.read_text(errors="replace") for p in self.folder.glob("*.log"))

    def stop(self) -> None:
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in reversed(self.processes):
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(30)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)  # anything of this node left behind
            process.wait()
        shutil.rmtree(self.temp_dir, ignore_errors=True)


def alive_nodes(dashboard: str) -> list[Any]:
    from ray.util.state import list_nodes

    try:
        return [n for n in list_nodes(address=dashboard) if n.state == "ALIVE"]
    except Exception:  # the dashboard is not up yet
        return []


def chunk_tasks(dashboard: str) -> list[Any]:
    from ray.util.state import list_tasks

    tasks = list_tasks(
        address=dashboard, filters=[("name", "=", CHUNK_TASK)], detail=True, limit=10_000
    )
    return [t for t in tasks if t.state == "FINISHED"]


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    if not RAY.exists():
        pytest.skip(f"`ray start` is unavailable ({RAY} does not exist)")
    started = Cluster(tmp_path)
    try:
        started.start(
            "head",
            "--head",
            "--node-ip-address=127.0.0.1",
            f"--port={started.port}",
            "--num-cpus=1",
            "--include-dashboard=true",
            "--dashboard-host=127.0.0.1",
            f"--dashboard-port={started.dashboard_port}",
            f"--temp-dir={started.temp_dir}",
            "--disable-usage-stats",
        )
        try:
            wait_for(lambda: alive_nodes(started.dashboard), 60)
        except AssertionError:
            if started.processes[0].poll() is not None:
                pytest.skip(f"`ray start --head` failed here:\n{started.logs()[-2000:]}")
            raise
        started.start(
            "second",
            f"--address={started.address}",
            "--node-ip-address=127.0.0.1",
            "--num-cpus=1",
            "--resources=" + json.dumps({"second": 1}),
            "--disable-usage-stats",
        )
        wait_for(lambda: len(alive_nodes(started.dashboard)) == 2, 60, started.logs)
        yield started
    finally:
        started.stop()


def test_a_job_runs_its_chunks_on_both_nodes(cluster: Cluster, tmp_path: Path) -> None:
    nodes = {n.node_id: n for n in alive_nodes(cluster.dashboard)}
    second = [i for i, n in nodes.items() if n.resources_total.get("second") == 1]
    assert len(nodes) == 2 and len(second) == 1

    processes = processes_in(tmp_path, env={"RAY_ADDRESS": cluster.address})
    try:
        url = start_service(processes, f"sqlite:///{tmp_path / 'slipevo.db'}", "--workers", "ray")
        with SlipevoClient(url) as api:
            job = api.submit({**TINY_JOB, "generations": 4, "seed": 8})
            done = api.wait(job.id, poll=0.2, timeout=120)
        assert done.status == JobStatus.SUCCEEDED, (done.error, processes.output())
    finally:
        processes.stop_all()

    # 4 evaluations, then the stability map of the best rule set (the rule set and the
    # non-adapting model), each in CHUNKS_PER_CPU chunks per CPU of the cluster (2): Ray tasks.
    expected = 6 * 2 * CHUNKS_PER_CPU
    tasks = wait_for(lambda: (t := chunk_tasks(cluster.dashboard)) and len(t) >= expected and t, 30)
    assert len(tasks) == expected, [t.node_id for t in tasks]
    ran_on = {t.node_id for t in tasks}
    assert ran_on == set(nodes), (ran_on, set(nodes))
    assert second[0] in ran_on  # the joined node did work
