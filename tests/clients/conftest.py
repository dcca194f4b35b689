"""A real job service (API and a local job worker) shared by the tests of a module."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from live_service import processes_in, start_service


@pytest.fixture(scope="module")
def service_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The base URL of ``slipevo serve`` on SQLite with a ``slipevo worker --workers local``."""
    folder = tmp_path_factory.mktemp("service")
    processes = processes_in(folder)
    try:
        yield start_service(processes, f"sqlite:///{folder / 'slipevo.db'}", "--workers", "local")
    finally:
        processes.stop_all()
