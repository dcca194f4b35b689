"""Errors as the OpenAPI schema documents them (:mod:`service.schemas.common`).

- 422: every validation error becomes ``{type, loc, msg}`` (``ctx`` only where the service put
  figures in it). The request's input is never echoed: it may be huge, or not encodable as JSON
  (NaN, a lone surrogate); messages and locations are shortened and made valid Unicode.
- 413: :class:`BodyLimit` refuses a body larger than ``SLIPEVO_MAX_BODY_BYTES`` from its
  ``Content-Length`` before the request goes any further, and a chunked body as soon as it
  grows past the limit. (FastAPI's own ``max_body_size`` answers the first case in plain text,
  not in the documented JSON.)
- 405: ``Allow`` names every method of the path (Starlette names only the first route's).
- Store errors: unknown job or study 404, finished job or study 409, an idempotency key reused
  for another request 422; an unknown id is named only when it is short and printable; someone
  else's job or study to cancel 403; a token's quota of queued and running jobs used up 429.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any, NoReturn

from fastapi import FastAPI, HTTPException, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.store import (
    IdempotencyConflictError,
    JobFinishedError,
    JobNotFoundError,
    NotYoursError,
    QuotaExceededError,
    StoreError,
    StudyFinishedError,
    StudyNotFoundError,
    is_job_id,
)

#: At most this many reasons in one 422, each message at most this long.
MAX_ERRORS = 20
MAX_MESSAGE = 300
MAX_LOCATION = 80
#: A 404 names an unknown id up to this long (and printable).
MAX_ECHOED_ID = 64


def safe_text(text: str, most: int = MAX_MESSAGE) -> str:
    """``text`` shortened to ``most`` characters, as valid Unicode (lone surrogates replaced)."""
    if len(text) > most:
        text = text[: most - 1] + "…"
    return text.encode("utf-8", "replace").decode("utf-8")


def field_error(
    loc: Sequence[str | int], msg: str, kind: str = "value_error", ctx: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One item of a 422 body."""
    item: dict[str, Any] = {"type": kind, "loc": list(loc), "msg": msg}
    if ctx is not None:
        item["ctx"] = ctx
    return item


def unprocessable(loc: Sequence[str | int], msg: str, **ctx: Any) -> NoReturn:
    """Refuse the request with a 422 naming ``loc`` and ``msg`` (``ctx``: figures it names)."""
    raise HTTPException(
        status.HTTP_422_UNPROCESSABLE_CONTENT, [field_error(loc, msg, ctx=ctx or None)]
    )


def _public(error: dict[str, Any]) -> dict[str, Any]:
    """A pydantic error without its input and context, shortened and valid Unicode."""
    loc = [
        part if isinstance(part, int) else safe_text(str(part), MAX_LOCATION)
        for part in error.get("loc", ())
    ]
    message = str(error.get("msg", "invalid")).removeprefix("Value error, ")
    return field_error(loc, safe_text(message), safe_text(str(error.get("type", "value_error"))))


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [_public(error) for error in exc.errors()[:MAX_ERRORS]]
    return JSONResponse({"detail": errors}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)


def _store_detail(exc: StoreError) -> tuple[int, Any]:
    if isinstance(exc, QuotaExceededError):
        return status.HTTP_429_TOO_MANY_REQUESTS, str(exc)
    given = str(exc.args[0]) if exc.args else ""
    if isinstance(exc, NotYoursError):
        message = f"{given} is someone else's: only its submitter or an admin may cancel it"
        return status.HTTP_403_FORBIDDEN, message
    if isinstance(exc, JobNotFoundError):
        if is_job_id(given) or (given.isprintable() and len(given) <= MAX_ECHOED_ID):
            return status.HTTP_404_NOT_FOUND, f"no job has the id {given}"
        return status.HTTP_404_NOT_FOUND, "no job has this id (an id is 32 hexadecimal digits)"
    if isinstance(exc, StudyNotFoundError):
        if is_job_id(given) or (given.isprintable() and len(given) <= MAX_ECHOED_ID):
            return status.HTTP_404_NOT_FOUND, f"no study has the id {given}"
        return status.HTTP_404_NOT_FOUND, "no study has this id (an id is 32 hexadecimal digits)"
    if isinstance(exc, StudyFinishedError):
        return status.HTTP_409_CONFLICT, f"{given}: nothing left to cancel"
    if isinstance(exc, JobFinishedError):
        message = f"{given}: only queued or running jobs can be cancelled"
        return status.HTTP_409_CONFLICT, message
    if isinstance(exc, IdempotencyConflictError):
        msg = f"Idempotency-Key {given!r} was used for a different request"
        where = ["header", "idempotency-key"]
        return status.HTTP_422_UNPROCESSABLE_CONTENT, [field_error(where, msg)]
    return status.HTTP_500_INTERNAL_SERVER_ERROR, "internal store error"


async def _store_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StoreError)
    code, detail = _store_detail(exc)
    return JSONResponse({"detail": detail}, status_code=code)


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    """Starlette's and the routes' HTTP errors; a 405 names every method of its path."""
    assert isinstance(exc, StarletteHTTPException)
    headers = dict(exc.headers or {})
    if exc.status_code == status.HTTP_405_METHOD_NOT_ALLOWED:
        headers["Allow"] = ", ".join(_methods(request)) or headers.get("Allow", "")
    detail = exc.detail if isinstance(exc.detail, list) else safe_text(str(exc.detail))
    return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=headers)


def _methods(request: Request) -> list[str]:
    """Every method the OpenAPI schema documents for the request's path."""
    methods: set[str] = set()
    for template, operations in request.app.openapi()["paths"].items():
        pattern = re.sub(r"\\\{[^/]*?\\\}", "[^/]+", re.escape(template))
        if re.fullmatch(pattern, request.url.path):
            methods |= {method.upper() for method in operations}
    return sorted(methods)


def install(app: FastAPI, max_body_bytes: int) -> None:
    """The error handlers and the body limit on ``app``."""
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StoreError, _store_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_middleware(BodyLimit, max_bytes=max_body_bytes)


class BodyLimit:
    """ASGI middleware: 413 for a request body over ``max_bytes``, read no further."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope["headers"]).get(b"content-length")
        if declared is not None and not (declared.isdigit() and int(declared) <= self.max_bytes):
            response = JSONResponse(
                {"detail": self.reason}, status_code=status.HTTP_413_CONTENT_TOO_LARGE
            )
            await response(scope, receive, send)  # the body is never read
            return
        received = 0

        async def counting() -> Message:
            nonlocal received
            message = await receive()
            received += len(message.get("body", b""))
            if received > self.max_bytes:  # FastAPI passes it on to the error handlers
                raise HTTPException(status.HTTP_413_CONTENT_TOO_LARGE, self.reason)
            return message

        await self.app(scope, counting, send)

    @property
    def reason(self) -> str:
        return f"the request body is larger than {self.max_bytes} bytes"
