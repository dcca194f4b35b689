"""Dependencies of the routers, as ``Annotated`` aliases: ``SettingsDep``, ``StoreDep``,
``PrincipalDep`` (who the request's bearer token is, :func:`service.auth.resolve`) and the
role a route needs, :func:`Requires` (``Requires(Role.READ)`` guards the whole ``/v1`` router
and ``/metrics``; a route that needs more adds its own). They are ``async``: the settings and
the store never block, and the token's lookup (one indexed read) runs on the event loop on
SQLite, in the thread pool on PostgreSQL.

401 (no token, an unknown or a revoked one) carries ``WWW-Authenticate: Bearer``; 403 (a known
token without the role) names the role needed and the token's.
"""

from __future__ import annotations

import logging
from typing import Annotated, Any

from fastapi import BackgroundTasks, Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.concurrency import run_in_threadpool

from service.auth import ForbiddenError, Principal, UnauthenticatedError, require, resolve
from service.choices import Role
from service.records import TokenRecord
from service.settings import ServiceSettings
from service.store import Store

log = logging.getLogger("slipevo.auth")

_bearer = HTTPBearer(
    auto_error=False,
    description="a person's token (slipevo token create) or SLIPEVO_API_TOKEN; none needed "
    "while the service has neither",
)


async def get_settings(request: Request) -> ServiceSettings:
    settings: ServiceSettings = request.app.state.settings
    return settings


async def get_store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


SettingsDep = Annotated[ServiceSettings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]


def unauthorized(reason: str) -> HTTPException:
    """A 401 that asks for a bearer token."""
    return HTTPException(
        status_code=status.HTTP_401_UNAUTHORIZED,
        detail=reason,
        headers={"WWW-Authenticate": "Bearer"},
    )


def forbidden(reason: str) -> HTTPException:
    return HTTPException(status_code=status.HTTP_403_FORBIDDEN, detail=reason)


async def get_principal(
    settings: SettingsDep,
    store: StoreDep,
    background: BackgroundTasks,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> Principal:
    """Who the request comes from (401 for no token, an unknown or a revoked one, unless the
    service is open). A token's ``last_used_at`` is written after the answer, at most once a
    minute."""
    given = None if credentials is None else credentials.credentials
    api_token = None if settings.api_token is None else settings.api_token.get_secret_value()

    def lookup() -> tuple[Principal, TokenRecord | None]:
        return resolve(given, api_token=api_token, tokens=store)

    try:
        if store.reads_are_local:
            principal, token = lookup()
        else:
            principal, token = await run_in_threadpool(lookup)
    except UnauthenticatedError as exc:
        raise unauthorized(str(exc)) from None
    if token is not None and token.touch_due:
        background.add_task(_touch, store, token.seq, token.name)
    return principal


def _touch(store: Store, seq: int, name: str) -> None:
    """Record that a token was used (a failure only logs: the answer is already sent)."""
    try:
        store.touch_token(seq)
    except Exception:
        log.exception("could not record when the token %r was last used", name)


PrincipalDep = Annotated[Principal, Depends(get_principal)]


def Requires(needed: Role) -> Any:  # noqa: N802 (it reads as the dependency it makes)
    """A dependency refusing (403) a principal whose role does not include ``needed``; use as
    ``dependencies=[Requires(Role.SUBMIT)]`` on a route or a router."""

    async def requires(principal: PrincipalDep) -> Principal:
        try:
            return require(principal, needed)
        except ForbiddenError as exc:
            raise forbidden(str(exc)) from None

    requires.__name__ = f"requires_{needed}"
    return Depends(requires)
