"""The workers registry in the store (SQLite and PostgreSQL): registration, heartbeats on the
database's clock (moved on with the store's shift, never by waiting), alive and gone with when,
the listing's window and order."""

from __future__ import annotations

from datetime import timedelta

from service_helpers import Clock, listed_worker

from service.records import Liveness
from service.store import Store

LEASE = 10.0


def register(store: Store, worker_id: str, lease: float = LEASE) -> None:
    store.register_worker(
        worker_id,
        host="h",
        pid=42,
        version="0.1.0",
        concurrency=2,
        workers="local",
        lease_seconds=lease,
    )


def test_a_registered_worker_is_alive_until_its_lease_ends(store: Store, clock: Clock) -> None:
    register(store, "w1")
    first = listed_worker(store, "w1")
    assert first is not None and first.state == Liveness.ALIVE and first.gone_at is None
    assert (first.host, first.pid, first.version, first.concurrency) == ("h", 42, "0.1.0", 2)
    assert (first.workers, first.ray_cpus, first.lease_seconds) == ("local", None, LEASE)
    assert first.jobs == () and (first.jobs_finished, first.jobs_failed) == (0, 0)
    assert first.started_at == first.heartbeat_at and first.stopped_at is None

    clock.advance(3)
    assert store.beat_worker("w1", jobs=["b", "a"], jobs_finished=2, jobs_failed=1, ray_cpus=8)
    beat = listed_worker(store, "w1")
    assert beat is not None
    assert beat.heartbeat_at - first.heartbeat_at >= timedelta(seconds=3)  # the shifted clock
    assert beat.started_at == first.started_at
    assert beat.jobs == ("a", "b") and (beat.jobs_finished, beat.jobs_failed) == (2, 1)
    assert beat.ray_cpus == 8.0

    clock.advance(LEASE - 0.5)
    assert listed_worker(store, "w1").state == Liveness.ALIVE  # type: ignore[union-attr]
    clock.advance(1)
    gone = listed_worker(store, "w1")
    assert gone is not None and gone.state == Liveness.GONE
    assert gone.gone_at == beat.heartbeat_at + timedelta(seconds=LEASE)
    assert not store.beat_worker("nobody", jobs=[], jobs_finished=0, jobs_failed=0)


def test_a_clean_stop_is_gone_at_once(store: Store, clock: Clock) -> None:
    register(store, "w1")
    clock.advance(1)
    assert store.beat_worker("w1", jobs=[], jobs_finished=1, jobs_failed=0, stopped=True)
    stopped = listed_worker(store, "w1")
    assert stopped is not None and stopped.state == Liveness.GONE
    assert stopped.stopped_at is not None and stopped.gone_at == stopped.stopped_at
    assert stopped.stopped_at == stopped.heartbeat_at
    register(store, "w1")  # the same id started again (--worker-id): a fresh start
    again = listed_worker(store, "w1")
    assert again is not None and again.state == Liveness.ALIVE and again.stopped_at is None
    assert again.jobs_finished == 0 and again.started_at > stopped.started_at


def test_the_listing_keeps_the_alive_and_the_recently_gone(store: Store, clock: Clock) -> None:
    register(store, "killed", lease=5)  # never heard from again
    register(store, "stopped")
    store.beat_worker("stopped", jobs=[], jobs_finished=0, jobs_failed=0, stopped=True)
    clock.advance(100)
    register(store, "old-alive", lease=1000)
    clock.advance(100)
    register(store, "alive")
    listed = store.list_workers()
    assert [w.id for w in listed] == ["old-alive", "alive", "killed", "stopped"]
    assert [w.state for w in listed] == [Liveness.ALIVE] * 2 + [Liveness.GONE] * 2
    assert [w.id for w in store.list_workers(150)] == ["old-alive", "alive"]
    assert [w.id for w in store.list_workers(196)] == ["old-alive", "alive", "killed"]
    assert [w.id for w in store.list_workers(0)] == ["old-alive", "alive"]
    clock.advance(3600)
    assert [w.id for w in store.list_workers()] == ["old-alive", "alive"]  # gone within the hour
    assert [w.state for w in store.list_workers()] == [Liveness.GONE] * 2
