"""Shared fixtures of the service tests: databases (SQLite always, PostgreSQL when
``SLIPEVO_TEST_POSTGRES_URL`` is set, each test in its own schema), stores with a settable
clock, small evolution settings and a fast fake evaluator."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from service_helpers import Clock, FakeEvaluator, database_url_for
from small import small_settings as small
from subprocesses import upgraded

import sim
from service import db
from service.app import create_app
from service.queue import RetryStrategy
from service.settings import ServiceSettings
from service.store import Store
from worker.settings import EvolutionSettings


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """An empty database: SQLite in tmp_path, or a fresh PostgreSQL schema."""
    yield from database_url_for(request.param, tmp_path)


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def make_store(database_url: str, clock: Clock) -> Iterator[Callable[..., Store]]:
    """Stores on the test database (upgraded once), all on the test clock's shift."""
    engines = []
    upgraded(database_url)

    def make(
        max_attempts: int = 3, wait_seconds: float = 0.0, max_worker_deaths: int = 10
    ) -> Store:
        engine = db.make_engine(database_url)
        engines.append(engine)
        retry = RetryStrategy(max_attempts, wait_seconds, max_worker_deaths=max_worker_deaths)
        return Store(engine, retry=retry, shift=clock)

    yield make
    for engine in engines:
        engine.dispose()


@pytest.fixture
def store(make_store: Callable[..., Store]) -> Store:
    return make_store()


@pytest.fixture
def small_settings() -> Callable[..., EvolutionSettings]:
    """A factory of the shared quick settings (tests/helpers/small.py) with 6 genomes and the
    default rules, and overrides."""

    def make(**overrides: Any) -> EvolutionSettings:
        return small(**{"population": 6, "rules": sim.Rules(), **overrides})

    return make


@pytest.fixture
def fake_evaluator() -> FakeEvaluator:
    return FakeEvaluator()


@pytest.fixture
def sqlite_client(tmp_path: Path) -> Iterator[TestClient]:
    """The app with its default settings on a fresh (upgraded) SQLite database."""
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'api.db'}"))
    with TestClient(create_app(settings)) as client:
        yield client
