"""A running job's companions in the job worker (:mod:`service.jobworker`): the heartbeat that
renews its lease from a thread of its own, and the check (:data:`worker.runners.Check`) its
kernel calls run between, which stops it when the worker stops, the claim was lost or its
cancellation was requested."""

from __future__ import annotations

import contextvars
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

from service.records import Claim
from service.store import LeaseLostError, Store

log = logging.getLogger("slipevo.jobworker")
#: The least seconds between two reads of a running job's cancellation request by its check.
CANCEL_POLL_SECONDS = 1.0


class StopRequestedError(Exception):
    """Raised from ``on_generation`` to stop ``evolve`` between two generations."""

    def __init__(self, cancelled: bool) -> None:
        super().__init__("cancelled" if cancelled else "worker stopping")
        self.cancelled = cancelled


class Heartbeat:
    """Renews a claim's lease every ``interval`` seconds in a daemon thread."""

    def __init__(self, store: Store, claim: Claim, lease: float, interval: float) -> None:
        self.store, self.claim, self.lease, self.interval = store, claim, lease, interval
        self.lost = threading.Event()
        self._done = threading.Event()
        name = f"heartbeat-{claim.job.id}"
        beat = contextvars.copy_context().run  # its lines name the job as the job's own do
        self._thread = threading.Thread(target=beat, args=(self._beat,), name=name, daemon=True)

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._done.set()
        self._thread.join()

    def _beat(self) -> None:
        while not self._done.wait(self.interval):
            try:
                if not self.store.heartbeat(self.claim, self.lease):
                    self.lost.set()
                    return
            except Exception:  # the database may come back before the lease runs out
                log.exception("heartbeat of job %s failed", self.claim.job.id)


class Watch:
    """The check of one running job (:data:`worker.runners.Check`), called between its kernel
    calls: raises :class:`LeaseLostError` when the heartbeat lost the claim and
    :class:`StopRequestedError` when the worker is stopping or cancellation was requested (read
    from the database at most every :data:`CANCEL_POLL_SECONDS`)."""

    def __init__(
        self, store: Store, claim: Claim, beat: Heartbeat, stopping: Callable[[], bool]
    ) -> None:
        self.store, self.claim, self.beat, self.stopping = store, claim, beat, stopping
        self._read_at = time.monotonic()  # the claim was just made: not cancelled then

    def __call__(self) -> None:
        if self.beat.lost.is_set():
            raise LeaseLostError(f"job {self.claim.job.id}: the heartbeat lost the lease")
        if self.stopping():
            raise StopRequestedError(cancelled=False)
        if time.monotonic() - self._read_at < CANCEL_POLL_SECONDS:
            return
        self._read_at = time.monotonic()
        try:
            asked = self.store.cancel_requested(self.claim)
        except Exception:  # the database may come back: not the job's fault, run on
            log.exception("job %s: reading its cancellation request failed", self.claim.job.id)
            return
        if asked:
            log.info("job %s: cancellation requested; stopping", self.claim.job.id)
            raise StopRequestedError(cancelled=True)


@dataclass(frozen=True)
class Running:
    """One claimed job while it runs: its claim, heartbeat and check."""

    claim: Claim
    beat: Heartbeat
    check: Watch
