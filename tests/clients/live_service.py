"""Real ``slipevo serve`` and ``slipevo worker`` subprocesses for the client tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
from subprocesses import Processes, free_port, upgraded, wait_for

__all__ = ["FAST", "TINY_JOB", "TINY_OPTIONS", "Processes", "free_port", "healthy",
           "processes_in", "start_service", "wait_for"]  # fmt: skip

#: Job-worker settings that keep a test's jobs moving quickly.
FAST = {
    "SLIPEVO_LEASE_SECONDS": "5",
    "SLIPEVO_HEARTBEAT_SECONDS": "0.5",
    "SLIPEVO_POLL_SECONDS": "0.1",
}
#: A tiny job: a 4 × 4 grid, 6 genomes, 2 generations, 10 s runs.
TINY_JOB: dict[str, Any] = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 6,
    "seed": 3,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 4},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
    },
    "scenario": {"t_max": 10},
}
#: The same job as ``slipevo submit`` options.
TINY_OPTIONS = [
    "--mode",
    "online",
    "--generations",
    "2",
    "--population",
    "6",
    "--seed",
    "3",
    "--angles",
    "60:80:4",
    "--stiffness",
    "10000:40000:4",
    "--t-max",
    "10",
]


def processes_in(folder: Path, env: dict[str, str] | None = None) -> Processes:
    """:class:`Processes` whose job workers use the :data:`FAST` settings."""
    return Processes(folder, {**FAST, **(env or {})})


def healthy(url: str) -> bool:
    try:
        return httpx.get(f"{url}/healthz", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def start_service(processes: Processes, database_url: str, *worker_args: str) -> str:
    """``slipevo serve --no-worker`` on a free port and a ``slipevo worker``; the base URL."""
    port = free_port()
    upgraded(database_url)
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    url = f"http://127.0.0.1:{port}"
    wait_for(lambda: healthy(url), 60, processes.output)
    processes.start("worker", "--database-url", database_url, *worker_args)
    return url
