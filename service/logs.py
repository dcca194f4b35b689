"""How the service's processes log: :func:`configure`, called once by every entry point (``slipevo
serve``, ``slipevo worker`` — the embedded worker of ``serve`` is one), in the format of
``SLIPEVO_LOG_FORMAT`` (:class:`service.choices.LogFormat`):

- ``plain`` (the default): ``2026-12-20 04:00:00,123 slipevo.jobworker INFO job …: generation
  2/3 recorded`` — the API's uvicorn keeps its own ``INFO:     …`` lines;
- ``json``: one JSON object per line, uvicorn's error and access loggers included: ``time``
  (ISO 8601, UTC, milliseconds), ``level``, ``logger``, ``message`` and, where the line has them,
  ``job_id``, ``worker_id``, ``generation`` and ``request_id``; an exception's traceback is the
  field ``exception`` (still one line: JSON escapes its newlines). Python's warnings and uncaught
  exceptions are logged too, so that nothing else is written.

The four context fields are :mod:`contextvars` (:data:`CONTEXT`) that the code running a job or
a request binds (:func:`bound`): the job worker in each job's thread (a new thread starts with an
empty context: each binds its own), the API per request (:mod:`service.api.requestid`). A
filter on the handler copies them onto every record (a record given them as ``extra`` keeps its
own).

The JSON lines are the standard library's ``json.dumps`` of a dict: the format is seven fixed
fields, which a formatter of twenty lines states exactly (python-json-logger would need as much
configuration — renames, a UTC timestamp, the context — and be one more dependency).
"""

from __future__ import annotations

import json
import logging
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from datetime import UTC, datetime
from types import TracebackType
from typing import Any

from service.choices import LogFormat

#: The job, the worker, the generation and the API request a line is about (None: none).
job_id: ContextVar[str | None] = ContextVar("job_id", default=None)
worker_id: ContextVar[str | None] = ContextVar("worker_id", default=None)
generation: ContextVar[int | None] = ContextVar("generation", default=None)
request_id: ContextVar[str | None] = ContextVar("request_id", default=None)
#: Every context field by its name in a JSON line (and on a record).
CONTEXT: dict[str, ContextVar[Any]] = {
    var.name: var for var in (job_id, worker_id, generation, request_id)
}
#: The plain format (the one slipevo always had).
PLAIN = "%(asctime)s %(name)s %(levelname)s %(message)s"


@contextmanager
def bound(**values: str | int) -> Iterator[None]:
    """Set the context fields ``values`` (names of :data:`CONTEXT`) for the lines logged inside
    (in this thread or task); they are as they were afterwards."""
    tokens = [(CONTEXT[name], CONTEXT[name].set(value)) for name, value in values.items()]
    try:
        yield
    finally:
        for var, token in reversed(tokens):
            var.reset(token)


class ContextFilter(logging.Filter):
    """Puts the context fields on every record that has not got them (None where unset)."""

    def filter(self, record: logging.LogRecord) -> bool:
        for name, var in CONTEXT.items():
            if getattr(record, name, None) is None:
                setattr(record, name, var.get())
        return True


class JsonFormatter(logging.Formatter):
    """A record as one JSON object on one line (the fields of this module's docstring)."""

    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC)
            .isoformat(timespec="milliseconds")
            .replace("+00:00", "Z"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        for name in CONTEXT:
            value = getattr(record, name, None)
            if value is not None:
                line[name] = value
        if record.exc_info:
            line["exception"] = self.formatException(record.exc_info)
        if record.stack_info:
            line["stack"] = self.formatStack(record.stack_info)
        return json.dumps(line, default=str)


def configure(log_format: LogFormat | str = LogFormat.PLAIN, level: int = logging.INFO) -> None:
    """Log every record of ``level`` and above to stderr in ``log_format``, this process's one
    logging configuration (any earlier one is replaced)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.addFilter(ContextFilter())
    as_json = LogFormat(log_format) is LogFormat.JSON
    handler.setFormatter(JsonFormatter() if as_json else logging.Formatter(PLAIN))
    logging.basicConfig(level=level, handlers=[handler], force=True)
    logging.getLogger("alembic").setLevel(logging.WARNING)  # the schema check's chatter
    if as_json:  # nothing bypasses the handler: warnings and uncaught exceptions are lines too
        logging.captureWarnings(True)
        sys.excepthook = _uncaught
        threading.excepthook = _uncaught_in_thread


def uvicorn_log_config(log_format: LogFormat | str) -> dict[str, Any] | None:
    """uvicorn's ``log_config`` for ``log_format``: plain keeps uvicorn's own (its ``INFO:     …``
    lines); json has none, so that its loggers (``uvicorn.error``, ``uvicorn.access``) propagate
    to the handler of :func:`configure`."""
    if LogFormat(log_format) is LogFormat.JSON:
        return None
    from uvicorn.config import LOGGING_CONFIG  # the web stack: only for the API

    return LOGGING_CONFIG


def _uncaught(
    kind: type[BaseException], value: BaseException, traceback: TracebackType | None
) -> None:
    logging.getLogger("slipevo").critical("uncaught exception", exc_info=(kind, value, traceback))


def _uncaught_in_thread(args: threading.ExceptHookArgs) -> None:
    if args.exc_value is None:
        return
    name = args.thread.name if args.thread is not None else "?"
    logging.getLogger("slipevo").critical(
        "uncaught exception in thread %s",
        name,
        exc_info=(args.exc_type, args.exc_value, args.exc_traceback),
    )
