"""A request's idempotency fingerprint: the SHA-256 of its JSON form (:func:`request_json`).

A repeated ``Idempotency-Key`` replays its job only when the request's fingerprint is the one
stored with the key. A field added to a request model after requests were first fingerprinted
would change the JSON form of every request, even of one that does not use it, and so refuse a
key used before the upgrade; a model therefore names such fields in its ``added_fields`` class
variable, and the JSON form leaves each of them out while it holds its default (at any depth:
nested request models are searched too). A request that sets one keeps it in its fingerprint.
"""

from __future__ import annotations

import hashlib
from typing import Any

from pydantic import BaseModel

__all__ = ["fingerprint", "request_json"]


def fingerprint(request: BaseModel) -> str:
    """The hex SHA-256 of :func:`request_json` (64 characters)."""
    return hashlib.sha256(request_json(request).encode()).hexdigest()


def request_json(request: BaseModel) -> str:
    """``request.model_dump_json()`` without the ``added_fields`` that hold their defaults."""
    return request.model_dump_json(exclude=_unused(request) or None)


def _unused(model: BaseModel) -> dict[str, Any]:
    """pydantic's nested ``exclude`` of the added fields at their defaults in ``model``."""
    added: tuple[str, ...] = getattr(type(model), "added_fields", ())
    found: dict[str, Any] = {}
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        if name in added and _same(value, info.get_default(call_default_factory=True)):
            found[name] = True
        elif isinstance(value, BaseModel) and (inner := _unused(value)):
            found[name] = inner
    return found


def _same(value: Any, default: Any) -> bool:
    if isinstance(value, BaseModel) and isinstance(default, BaseModel):
        return bool(value.model_dump() == default.model_dump())
    return bool(value == default)
