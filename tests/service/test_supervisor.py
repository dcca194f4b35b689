"""The supervisor of ``serve``'s embedded worker, on real child processes: a killed child is
reaped, reported down with the reason and replaced, with a growing backoff while it keeps
dying; after :meth:`Supervisor.close` nothing is restarted.

What the tests observe is what runs: the processes the supervisor's ``start`` spawned (their
PIDs, whether each still exists), its ``report()`` (what ``/healthz`` shows) and its log."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from subprocesses import wait_for

from service.api.health import WorkerState
from service.cli import supervisor
from service.cli.supervisor import Supervisor


class Sleepers:
    """A ``start`` for the supervisor that spawns a sleeping Python each call and remembers
    every process it spawned, oldest first."""

    def __init__(self) -> None:
        self.started: list[subprocess.Popen[bytes]] = []

    def __call__(self) -> subprocess.Popen[bytes]:
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
        self.started.append(child)
        return child

    def alive(self) -> list[int]:
        """The PIDs of the spawned processes that still exist (a defunct one would too)."""
        return [c.pid for c in self.started if os.path.exists(f"/proc/{c.pid}")]


@pytest.fixture
def sleepers() -> Iterator[Sleepers]:
    spawned = Sleepers()
    yield spawned
    for child in spawned.started:
        child.kill()
        child.wait()


def test_a_killed_child_is_replaced_with_a_backoff(
    sleepers: Sleepers, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="slipevo.serve")
    watched = Supervisor(sleepers)
    try:
        [first] = sleepers.started
        assert watched.report().state == WorkerState.RUNNING
        first.send_signal(signal.SIGKILL)
        down = wait_for(lambda: watched.report().state == WorkerState.DOWN and watched.report(), 5)
        assert down.reason is not None and f"pid {first.pid}" in down.reason
        killed_at = time.monotonic()
        wait_for(lambda: watched.report().state == WorkerState.RUNNING, 10)
        assert len(sleepers.started) == 2  # one new process, no more
        second = sleepers.started[1]
        assert second.pid != first.pid and sleepers.alive() == [second.pid]  # the first reaped
        assert time.monotonic() - killed_at >= supervisor.FIRST_BACKOFF * 0.8  # it died young
        assert f"embedded worker restarted (pid {second.pid})" in caplog.messages
        second.send_signal(signal.SIGKILL)  # again, at once: the backoff doubles
        doubled = (
            f"killed by signal 9) after 0 s; restarting it in {2 * supervisor.FIRST_BACKOFF:.0f} s"
        )
        wait_for(lambda: doubled in (watched.report().reason or ""), 5)
        wait_for(lambda: len(sleepers.started) == 3, 10)
    finally:
        last = watched.close()
    assert last is sleepers.started[-1] and len(sleepers.started) == 3
    assert sleepers.alive() == [last.pid]


def test_nothing_is_restarted_after_close(sleepers: Sleepers) -> None:
    watched = Supervisor(sleepers)
    child = watched.close()
    assert [child] == sleepers.started
    child.kill()
    child.wait()
    time.sleep(3 * supervisor.WATCH_SECONDS)
    assert sleepers.started == [child] and sleepers.alive() == []
    assert watched.report().state == WorkerState.DOWN  # and /healthz says so
