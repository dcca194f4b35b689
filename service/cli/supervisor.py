"""The supervisor of ``slipevo serve``'s embedded job worker: restarts it when it dies.

A daemon thread watches the worker child process. When it ends while the server runs (killed,
out of memory, crashed), the supervisor logs it, reaps it (no defunct process is left) and
starts a new one: at once after a worker that ran for :data:`STABLE_SECONDS` or more, else
after a backoff that doubles from :data:`FIRST_BACKOFF` to :data:`MAX_BACKOFF` seconds while it
keeps dying. Meanwhile :meth:`Supervisor.report` says ``down`` with the reason (``/healthz``
answers 503); the new worker resumes the dead one's job at once (its claim's process is gone,
:mod:`service.identity`).
"""

from __future__ import annotations

import logging
import subprocess
import threading
import time
from collections.abc import Callable

from service.api.health import WorkerReport, WorkerState

log = logging.getLogger("slipevo.serve")
#: A worker that ran this long (s) before it died is restarted at once.
STABLE_SECONDS = 30.0
#: The first and the longest wait (s) before restarting a worker that keeps dying.
FIRST_BACKOFF, MAX_BACKOFF = 1.0, 60.0
#: How often (s) the supervisor looks at its worker.
WATCH_SECONDS = 0.2


class Supervisor:
    """Runs the process ``start()`` makes and starts a new one whenever it ends, until
    :meth:`close`."""

    def __init__(self, start: Callable[[], subprocess.Popen[bytes]]) -> None:
        self._start = start
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._child = start()
        self._started = time.monotonic()
        self._backoff = 0.0
        self._down: str | None = None
        self._thread = threading.Thread(target=self._watch, name="supervisor", daemon=True)
        self._thread.start()

    def report(self) -> WorkerReport:
        """The worker's state for ``/healthz``."""
        down, child = self._down, self._child
        status = child.poll()
        if down is None and status is not None:  # not seen by the watcher yet
            down = f"{_death(child.pid, status)}; restarting it"
        if down is None:
            return WorkerReport(WorkerState.RUNNING)
        return WorkerReport(WorkerState.DOWN, down)

    def close(self) -> subprocess.Popen[bytes]:
        """Stop supervising (no restart from now on); the worker process, still running or not."""
        with self._lock:
            self._closed.set()
        self._thread.join()
        return self._child

    def _watch(self) -> None:
        while not self._closed.wait(WATCH_SECONDS):
            status = self._child.poll()
            if status is not None:
                self._restart(status)

    def _restart(self, status: int) -> None:
        lived = time.monotonic() - self._started
        stable = lived >= STABLE_SECONDS
        self._backoff = 0.0 if stable else min(max(FIRST_BACKOFF, 2 * self._backoff), MAX_BACKOFF)
        self._down = (
            f"{_death(self._child.pid, status)} after {lived:.0f} s; "
            f"restarting it in {self._backoff:.0f} s"
        )
        log.error("%s", self._down)
        if self._closed.wait(self._backoff):
            return
        with self._lock:
            if self._closed.is_set():
                return
            self._child = self._start()
            self._started = time.monotonic()
            self._down = None
        log.info("embedded worker restarted (pid %d)", self._child.pid)


def _death(pid: int, status: int) -> str:
    """How the worker ``pid`` ended (its ``Popen.returncode`` ``status``)."""
    how = f"killed by signal {-status}" if status < 0 else f"exit status {status}"
    return f"the embedded worker (pid {pid}) died ({how})"
