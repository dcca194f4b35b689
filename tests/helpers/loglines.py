"""The records one logger emits, with the context fields of :mod:`service.logs` on them (as the
handler of :func:`service.logs.configure` sees them), without touching the process's logging
configuration."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

from service import logs


class _Keep(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []
        self.addFilter(logs.ContextFilter())

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@contextmanager
def captured(name: str) -> Iterator[list[logging.LogRecord]]:
    """The records of the logger ``name`` (and its children) while inside."""
    handler = _Keep()
    logger = logging.getLogger(name)
    logger.addHandler(handler)
    try:
        yield handler.records
    finally:
        logger.removeHandler(handler)
