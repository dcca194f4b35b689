"""Helpers of the service tests (imported by the tests and conftest as ``service_helpers``)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from datetime import timedelta
from pathlib import Path
from uuid import uuid4

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, make_url, text

from service.jobworker import JobWorker
from service.records import WorkerRecord
from service.settings import ServiceSettings
from service.store import Store
from worker.fitness import Fitness

#: A window of gone workers longer than any test runs, s.
EVER = 1e9

POSTGRES_ENV = "SLIPEVO_TEST_POSTGRES_URL"


class Clock:
    """A settable shift of the database's clock for the store (``Store(shift=...)``): leases
    expire when it is advanced, without waiting."""

    def __init__(self) -> None:
        self.shift = timedelta(0)

    def __call__(self) -> timedelta:
        return self.shift

    def advance(self, seconds: float) -> None:
        self.shift += timedelta(seconds=seconds)


class FakeEvaluator:
    """Deterministic made-up fitness (no simulation): fast store and queue tests."""

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        genes = np.asarray(genomes, dtype=float)
        success = np.round(100 * genes[:, 3] * genes[:, 8], 6)
        recovery = np.round(10 * genes[:, 4] + genes[:, 0], 6)
        return Fitness(success, recovery)


def postgres_base_url() -> str | None:
    return os.environ.get(POSTGRES_ENV) or None


def fresh_schema_url(base: str) -> tuple[str, Callable[[], None]]:
    """A URL on a new, empty schema of the server at ``base``, and a function dropping it."""
    schema = f"slipevo_test_{uuid4().hex[:12]}"
    admin = create_engine(base)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(base).update_query_dict({"options": f"-csearch_path={schema}"})

    def drop() -> None:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()

    return url.render_as_string(hide_password=False), drop


def database_url_for(kind: str, tmp_path: Path) -> Iterator[str]:
    if kind == "sqlite":
        yield f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
        return
    base = postgres_base_url()
    if base is None:
        pytest.skip(f"{POSTGRES_ENV} is not set: the PostgreSQL variant is skipped")
    url, drop = fresh_schema_url(base)
    try:
        yield url
    finally:
        drop()


def open_live_store(kind: str, tmp_path: Path) -> Iterator[Store]:
    """A store on a new, upgraded database of ``kind`` (``sqlite`` or ``postgresql``) that
    worker processes open too: its URL is :func:`url_of` the store; closed afterwards."""
    from subprocesses import upgraded

    for url in database_url_for(kind, tmp_path):
        opened = Store.open(upgraded(url))
        opened.url = url  # type: ignore[attr-defined]
        try:
            yield opened
        finally:
            opened.close()


def url_of(store: Store) -> str:
    """The database URL of an :func:`open_live_store`."""
    return str(store.url)  # type: ignore[attr-defined]


def listed_worker(store: Store, worker_id: str) -> WorkerRecord | None:
    """The registry's record of ``worker_id`` as the listing has it, however long ago it went
    (None: no such worker)."""
    return next((w for w in store.list_workers(EVER) if w.id == worker_id), None)


def run_queue(client: TestClient) -> None:
    """Run every job queued on the app's store in this process (local evaluation)."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)
