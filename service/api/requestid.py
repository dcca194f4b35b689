"""The request id: every answer of the API carries ``X-Request-ID``, and every line logged while
the request is served has it as ``request_id`` (:mod:`service.logs`).

The id is the request's own ``X-Request-ID`` when that is 1–64 characters of ``A-Z a-z 0-9 . _
-`` (a proxy's or a client's id, so one id follows a request through every log), else a new
one (32 hexadecimal digits). :class:`RequestId` is the outermost layer of the app
(:class:`App`), so its 500s, 404s, 422s, 413s and static files have it too.
"""

from __future__ import annotations

import re
import uuid
from typing import Any

from fastapi import FastAPI
from starlette.datastructures import MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service import logs

HEADER = "X-Request-ID"
#: An id taken from the request as it is.
PATTERN = r"^[A-Za-z0-9._-]{1,64}$"
_ACCEPTED = re.compile(PATTERN)


def request_id(given: str | None) -> str:
    """The id of a request whose ``X-Request-ID`` is ``given`` (None: it has none)."""
    if given is not None and _ACCEPTED.fullmatch(given):
        return given
    return uuid.uuid4().hex


class RequestId:
    """ASGI middleware: binds the request id (:data:`service.logs.request_id`) and sends it back.

    The id stays bound for the rest of the request's task (every ASGI server runs each request
    in a task of its own), so that the server's own lines about it — its access line, the
    traceback of an error — have it too."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = [value for name, value in scope["headers"] if name == b"x-request-id"]
        rid = request_id(given[0].decode("latin-1") if len(given) == 1 else None)
        logs.request_id.set(rid)

        async def answer(message: Message) -> None:
            if message["type"] == "http.response.start":
                MutableHeaders(scope=message)[HEADER] = rid
            await send(message)

        await self.app(scope, receive, answer)


class App(FastAPI):
    """FastAPI whose outermost layer is :class:`RequestId`, outside even Starlette's
    ``ServerErrorMiddleware`` (which answers a 500 beyond the reach of ``add_middleware``)."""

    def build_middleware_stack(self) -> ASGIApp:
        return RequestId(super().build_middleware_stack())


def declare(app: FastAPI) -> None:
    """Declare the header on every response of ``app``'s OpenAPI schema (one definition in
    ``components.headers``)."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = build()
        schema.setdefault("components", {}).setdefault("headers", {})[HEADER] = {
            "description": "The request's own X-Request-ID when it is 1–64 characters of "
            "A-Z a-z 0-9 . _ -, else a new id; the API's log lines about the request have it "
            "as request_id.",
            "required": True,
            "schema": {"type": "string", "pattern": PATTERN},
        }
        reference = {"$ref": f"#/components/headers/{HEADER}"}
        for operations in schema.get("paths", {}).values():
            for operation in operations.values():
                for response in operation.get("responses", {}).values():
                    response.setdefault("headers", {})[HEADER] = reference
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
