"""How a request body is read: strictly, before its route sees it (:class:`JsonRoute`).

A route that takes a body (``POST /v1/jobs``, ``POST /v1/analyses``) refuses

- a body that is not ``application/json`` (optionally ``; charset=utf-8``; a missing
  Content-Type with a body, a ``+json`` type or another charset included): 415;
- two or more ``Idempotency-Key`` headers (which one would be meant?): 400;
- a body that is not UTF-8 (JSON's encoding; Python's parser would guess UTF-16 or UTF-32): 422;
- a JSON object that names a key twice (which JSON parsers resolve differently; Python's to the
  last): 422, ``loc`` ending in the key, in the service's 422 form (:mod:`service.api.errors`).

A body that is not JSON at all is left to FastAPI (422 ``json_invalid``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

from fastapi import HTTPException, Request, Response, status
from fastapi.routing import APIRoute

from service.api.errors import MAX_LOCATION, field_error, safe_text

#: The one media type a body may have, and the one charset it may name.
MEDIA_TYPE = "application/json"
CHARSET = "utf-8"
#: How much of an unsupported Content-Type a 415 names.
MAX_ECHOED_TYPE = 100


class JsonRoute(APIRoute):
    """A route whose body, when it takes one, is checked by :func:`check_body` first."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()
        if self.body_field is None:
            return handler

        async def strict(request: Request) -> Response:
            await check_body(request)
            return await handler(request)

        return strict


async def check_body(request: Request) -> None:
    """Raise the 400, 415 or 422 above for ``request``, else return (its body is read and kept
    for the route)."""
    keys = request.headers.getlist("idempotency-key")
    if len(keys) > 1:
        raise HTTPException(
            status.HTTP_400_BAD_REQUEST,
            f"give one Idempotency-Key header, not {len(keys)}",
        )
    types = request.headers.getlist("content-type")
    body = await request.body()
    if (types or body) and not (len(types) == 1 and is_json(types[0])):
        given = safe_text(", ".join(types), MAX_ECHOED_TYPE) if types else "none"
        raise HTTPException(
            status.HTTP_415_UNSUPPORTED_MEDIA_TYPE,
            f"the body must be {MEDIA_TYPE} (optionally; charset={CHARSET}), not {given}",
        )
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError:
        error = field_error(["body"], f"the body is not {CHARSET}", "json_invalid")
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, [error]) from None
    duplicate = duplicate_key(text)
    if duplicate is not None:
        loc = [p if isinstance(p, int) else safe_text(p, MAX_LOCATION) for p in duplicate]
        message = f"duplicate key {loc[-1]!r}: a JSON object names each key once"
        error = field_error(["body", *loc], message, "json_duplicate_key")
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, [error])


def is_json(content_type: str) -> bool:
    """Whether ``content_type`` is ``application/json``, with no parameter but ``charset=utf-8``
    (case and spaces aside)."""
    media, *parameters = content_type.split(";")
    if media.strip().lower() != MEDIA_TYPE:
        return False
    for parameter in parameters:
        name, _, value = parameter.partition("=")
        if name.strip().lower() != "charset" or value.strip().strip('"').lower() != CHARSET:
            return False
    return True


class _Pairs(list[tuple[str, Any]]):
    """A JSON object as parsed: its (key, value) pairs in order, duplicates kept."""


def duplicate_key(text: str) -> list[str | int] | None:
    """The location of the first key a JSON object of ``text`` names twice (the keys and
    indices down to it, the key last), or None (also when ``text`` is not JSON)."""
    try:
        document = json.loads(text, object_pairs_hook=_Pairs)
    except (ValueError, RecursionError):
        return None
    pending: list[tuple[list[str | int], Any]] = [([], document)]
    while pending:  # no recursion: a document may nest as deep as the parser allowed
        path, value = pending.pop()
        if isinstance(value, _Pairs):
            seen: set[str] = set()
            for key, _ in value:
                if key in seen:
                    return [*path, key]
                seen.add(key)
            pending.extend(([*path, key], item) for key, item in reversed(value))
        elif isinstance(value, list):
            pending.extend(([*path, i], item) for i, item in reversed(list(enumerate(value))))
    return None
