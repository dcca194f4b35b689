"""Real ``slipevo serve`` and ``slipevo worker`` subprocesses for the client tests."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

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


class Processes:
    """Subprocesses (``python -m clients.cli ...``) with their output in files; killed at
    :meth:`stop_all`."""

    def __init__(self, folder: Path, env: dict[str, str] | None = None) -> None:
        self.folder = folder
        self.env = {**os.environ, **FAST, **(env or {})}
        self.running: list[subprocess.Popen[bytes]] = []
        self.logs: dict[int, Path] = {}

    def start(self, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
        log = self.folder / f"process-{len(self.logs)}.log"
        with log.open("wb") as out:
            process = subprocess.Popen(
                [sys.executable, "-m", "clients.cli", *args],
                cwd=self.folder,
                env={**self.env, **(env or {})},
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        self.running.append(process)
        self.logs[process.pid] = log
        return process

    def output(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.read_text()}" for p in self.logs.values())

    def stop_all(self) -> None:
        for process in self.running:
            if process.poll() is None:
                process.terminate()
        for process in self.running:
            try:
                process.wait(30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def wait_for(
    condition: Callable[[], Any], timeout: float, why: Callable[[], str] = lambda: ""
) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s\n{why()}")


def healthy(url: str) -> bool:
    try:
        return httpx.get(f"{url}/healthz", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def start_service(processes: Processes, database_url: str, *worker_args: str) -> str:
    """``slipevo serve --no-worker`` on a free port and a ``slipevo worker``; the base URL."""
    port = free_port()
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    url = f"http://127.0.0.1:{port}"
    wait_for(lambda: healthy(url), 60, processes.output)
    processes.start("worker", "--database-url", database_url, *worker_args)
    return url
