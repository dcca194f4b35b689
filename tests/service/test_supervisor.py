"""The supervisor of ``serve``'s embedded worker, on real child processes: a killed child is
reaped, reported down with the reason and replaced, with a growing backoff while it keeps
dying; after :meth:`Supervisor.close` nothing is restarted."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from subprocesses import wait_for

from service.api.health import WorkerState
from service.cli import supervisor
from service.cli.supervisor import Supervisor


def sleeper() -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])


def test_a_killed_child_is_replaced_with_a_backoff() -> None:
    watched = Supervisor(sleeper)
    try:
        first = watched.child
        assert watched.report().state == WorkerState.RUNNING
        first.send_signal(signal.SIGKILL)
        down = wait_for(lambda: watched.report().state == WorkerState.DOWN and watched.report(), 5)
        assert down.reason is not None and f"pid {first.pid}" in down.reason
        killed_at = time.monotonic()
        wait_for(lambda: watched.report().state == WorkerState.RUNNING, 10)
        second = watched.child
        assert second.pid != first.pid and watched.restarts == 1
        assert time.monotonic() - killed_at >= supervisor.FIRST_BACKOFF * 0.8  # it died young
        assert not os.path.exists(f"/proc/{first.pid}")  # reaped, not defunct
        second.send_signal(signal.SIGKILL)  # again, at once: the backoff doubles
        doubled = (
            f"killed by signal 9) after 0 s; restarting it in {2 * supervisor.FIRST_BACKOFF:.0f} s"
        )
        wait_for(lambda: doubled in (watched.report().reason or ""), 5)
        wait_for(lambda: watched.restarts == 2, 10)
    finally:
        last = watched.close()
        last.kill()
        last.wait()
    assert watched.restarts == 2


def test_nothing_is_restarted_after_close() -> None:
    watched = Supervisor(sleeper)
    child = watched.close()
    child.kill()
    child.wait()
    time.sleep(3 * supervisor.WATCH_SECONDS)
    assert watched.child is child and watched.restarts == 0
