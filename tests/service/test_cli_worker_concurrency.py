"""``--concurrency`` of ``slipevo worker`` and ``slipevo serve``: out of the setting's bounds it
is one ``error:`` line naming the variable (exit status 2); ``serve`` gives its embedded worker
the setting."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from subprocesses import Processes, free_port, upgraded, wait_for

from service.settings import MAX_WORKER_CONCURRENCY


def slipevo(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SLIPEVO_")}
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        capture_output=True,
        text=True,
        env={**clean, "SLIPEVO_DATA_DIR": str(tmp_path / "data")},
        timeout=120,
        cwd=tmp_path,
    )


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        ("0", "Input should be greater than or equal to 1"),
        (str(MAX_WORKER_CONCURRENCY + 1), f"less than or equal to {MAX_WORKER_CONCURRENCY}"),
    ],
)
@pytest.mark.parametrize("command", [["worker"], ["serve", "--no-worker", "--port", "0"]])
def test_a_concurrency_out_of_bounds_is_one_error_line(
    tmp_path: Path, command: list[str], value: str, reason: str
) -> None:
    result = slipevo(tmp_path, *command, "--concurrency", value)
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: SLIPEVO_WORKER_CONCURRENCY: ") and reason in line, line


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env={"SLIPEVO_WORKERS": "local"})
    yield running
    running.stop_all()


def test_serve_gives_its_worker_the_concurrency(tmp_path: Path, processes: Processes) -> None:
    url = upgraded(f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}")
    args = ["serve", "--port", str(free_port()), "--database-url", url, "--concurrency", "3"]
    server = processes.start(*args)
    wait_for(lambda: "(local, 3 at once)" in processes.log(server), 120, processes.output)
