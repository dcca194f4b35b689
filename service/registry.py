"""A job worker's entry in the workers registry (:mod:`service.store.workers`), kept from a
thread of its own.

:class:`Registration` registers the worker when entered (its id, host, PID, slipevo version,
concurrency, workers kind and lease), then heart-beats every ``interval`` seconds — and at once
whenever the worker says something changed (a job taken or ended) — with the ids of the jobs it
holds, its counts (jobs finished: succeeded; attempts failed: the run raised an error) and the
CPUs of the Ray cluster it sees; on exit (the worker's ``run`` ended: a stop by SIGTERM or
Ctrl-C, or ``--until-idle`` found no work, every job ended or given back first) it writes
``stopped_at``. Every time is the database's.

``ray_cpus`` is ``ray.cluster_resources()["CPU"]`` for a ``ray`` worker, read at each beat once
Ray is up in the process (a cluster that grows shows it); a ``local`` worker leaves it NULL (its
kernel threads are the host's, ``NUMBA_NUM_THREADS``: the host, not the registry, knows them).

Nothing in claiming depends on the registry: every write is wrapped so that a failure (the
table unwritable, the database away for a while) is logged and the jobs run on; a heartbeat
that finds no row (the registration failed, or the row was deleted) registers again.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
import threading
from collections.abc import Callable, Collection
from importlib import metadata
from types import TracebackType

from service.settings import ServiceSettings
from service.store import Store

log = logging.getLogger("slipevo.registry")


def version() -> str:
    """This slipevo's version (``unknown`` when it is not installed as a package)."""
    try:
        return metadata.version("slipevo")
    except metadata.PackageNotFoundError:
        return "unknown"


def ray_cpus() -> float | None:
    """The CPUs of the Ray cluster this process is connected to (None: Ray is not up here)."""
    ray = sys.modules.get("ray")  # never imported for this: a worker that uses Ray has it
    try:
        if ray is None or not ray.is_initialized():
            return None
        cpus = ray.cluster_resources().get("CPU")
    except Exception:  # Ray starting or shutting down: unknown this time (the row keeps its last)
        return None
    return None if cpus is None else float(cpus)


class Registration:
    """The registry entry of the worker ``worker_id`` while entered (see the module).

    The worker's lease is ``settings.lease_seconds`` and it beats every
    ``settings.heartbeat_interval`` seconds, as a claim's heartbeat; concurrency and workers:
    the worker's; held: the ids of the jobs it holds now (called from the registration's thread).
    """

    def __init__(
        self,
        store: Store,
        worker_id: str,
        settings: ServiceSettings,
        concurrency: int,
        workers: str,
        *,
        held: Callable[[], Collection[str]],
    ) -> None:
        self.store, self.worker_id, self.held = store, worker_id, held
        self.concurrency, self.workers = concurrency, str(workers)
        self.lease, self.interval = settings.lease_seconds, settings.heartbeat_interval
        self.finished = 0  # jobs run to success
        self.failed = 0  # attempts whose run raised an error
        self._registered = False
        self._failing = False  # the last write failed: the next failure is one line
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._done = threading.Event()
        self._thread: threading.Thread | None = None

    def job_finished(self) -> None:
        """Count a job run to success."""
        with self._lock:
            self.finished += 1
        self.changed()

    def attempt_failed(self) -> None:
        """Count an attempt whose run raised an error."""
        with self._lock:
            self.failed += 1
        self.changed()

    def changed(self) -> None:
        """Beat now (a job was taken or ended), not at the next interval."""
        self._wake.set()

    def __enter__(self) -> Registration:
        self._done.clear()
        with self._lock:
            self.finished = self.failed = 0  # a new registration counts from 0
        self._safely("registration", self._register)
        name = f"registry-{self.worker_id}"
        self._thread = threading.Thread(target=self._beat, name=name, daemon=True)
        self._thread.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._done.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()
        self._safely("stop", lambda: self._write(stopped=True))

    def _beat(self) -> None:
        while True:
            self._wake.wait(self.interval)
            self._wake.clear()
            if self._done.is_set():
                return
            self._safely("heartbeat", self._write)

    def _register(self) -> None:
        self.store.register_worker(
            self.worker_id,
            host=socket.gethostname(),
            pid=os.getpid(),
            version=version(),
            concurrency=self.concurrency,
            workers=self.workers,
            lease_seconds=self.lease,
            ray_cpus=self._cpus(),
        )
        self._registered = True

    def _write(self, *, stopped: bool = False) -> None:
        """One heartbeat (registering first when the row is missing)."""
        for _ in range(2):
            if not self._registered:
                self._register()
            with self._lock:
                finished, failed = self.finished, self.failed
            if self.store.beat_worker(
                self.worker_id,
                jobs=[] if stopped else list(self.held()),
                jobs_finished=finished,
                jobs_failed=failed,
                ray_cpus=self._cpus(),
                stopped=stopped,
            ):
                return
            self._registered = False

    def _cpus(self) -> float | None:
        return ray_cpus() if self.workers == "ray" else None

    def _safely(self, what: str, write: Callable[[], None]) -> None:
        """Run one registry write; a failure is only logged (the jobs never depend on it), with
        its traceback when the write before succeeded."""
        try:
            write()
        except Exception as exc:
            log.warning("worker %s: the registry's %s failed (%s); the jobs run on",
                        self.worker_id, what, exc, exc_info=not self._failing)  # fmt: skip
            self._failing = True
        else:
            self._failing = False
