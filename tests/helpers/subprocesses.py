"""Helpers for tests that run real processes (servers, job workers): shared by every package's
tests (``pythonpath = ["tests/helpers"]`` in pyproject.toml makes this importable)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from service import db

HELPERS = Path(__file__).resolve().parent


def upgraded(url: str, revision: str = "head") -> str:
    """``url``, its database upgraded to this slipevo's schema (what ``slipevo db upgrade``
    does, run in this process): the service and its workers refuse any other. ``revision``:
    to an older one instead (a database as an earlier release wrote it)."""
    engine = db.make_engine(url)
    try:
        db.upgrade(engine, revision)
    finally:
        engine.dispose()
    return url


class Processes:
    """Subprocesses (``python -m clients.cli ...``) of one test, with their output in files.

    ``env`` is added to this process's environment for every start. :meth:`stop_all` kills them
    (``graceful``: SIGTERM first, then SIGKILL after 30 s).
    """

    def __init__(self, folder: Path, env: dict[str, str] | None = None) -> None:
        self.folder = folder
        self.env = {**os.environ, **(env or {})}
        paths = [str(HELPERS), *filter(None, [self.env.get("PYTHONPATH")])]
        self.env["PYTHONPATH"] = os.pathsep.join(paths)  # the helpers' modules for ``module``
        self.running: list[subprocess.Popen[bytes]] = []
        self.logs: dict[int, Path] = {}

    def start(
        self, *args: str, env: dict[str, str] | None = None, module: str = "clients.cli"
    ) -> subprocess.Popen[bytes]:
        """``python -m module *args`` (``module``: the CLI, or a module of tests/helpers)."""
        log = self.folder / f"process-{len(self.logs)}.log"
        with log.open("wb") as out:
            process = subprocess.Popen(
                [sys.executable, "-m", module, *args],
                cwd=self.folder,
                env={**self.env, **(env or {})},
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        self.running.append(process)
        self.logs[process.pid] = log
        return process

    def log(self, process: subprocess.Popen[bytes]) -> str:
        """The output of one process so far."""
        return self.logs[process.pid].read_text()

    def output(self) -> str:
        """The output of every process so far."""
        return "\n".join(f"--- {p.name}\n{p.read_text()}" for p in self.logs.values())

    def stop_all(self, *, graceful: bool = True) -> None:
        for process in self.running:
            if process.poll() is None:
                process.terminate() if graceful else process.kill()
        for process in self.running:
            try:
                process.wait(30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def wait_for(
    condition: Callable[[], Any], timeout: float, why: Callable[[], str] = lambda: ""
) -> Any:
    """Poll ``condition`` until it is truthy (its value is returned) or fail after ``timeout``
    seconds, with ``why()`` in the message."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s\n{why()}")
