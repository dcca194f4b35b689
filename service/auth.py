"""Who is asking: a request's bearer token resolved to a :class:`Principal` (:func:`resolve`).

- ``SLIPEVO_API_TOKEN`` (compared in constant time) is the admin :data:`API_TOKEN_NAME`, as it
  always was: every deployment that has it keeps working;
- a person's token (``slipevo token create NAME --role ROLE``, :mod:`service.store.tokens`) is
  looked up by its SHA-256 and is that person, with its role and quotas; a revoked one is
  refused at the next request;
- the service is *open* (everyone an anonymous admin, :data:`OPEN`, as before tokens) only while
  ``SLIPEVO_API_TOKEN`` is unset and no token was ever created in its database: once one was,
  every request needs a token, even after every token is revoked (revoking the last token must
  not open a deployment to anyone who can reach it).

Nothing here knows HTTP: :class:`UnauthenticatedError` (401) and :class:`ForbiddenError` (403)
are raised for :mod:`service.api.deps` to answer.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from service.choices import Role

if TYPE_CHECKING:
    from service.records import TokenRecord

#: The principal ``SLIPEVO_API_TOKEN`` is (``slipevo token create api-token`` is refused).
API_TOKEN_NAME = "api-token"


@dataclass(frozen=True)
class Principal:
    """Who a request comes from: the token's ``name`` (None: an open service, whose every user
    is an anonymous admin), its ``role`` and its quotas (a ``submit`` token's; None: none of its
    own): the most queued and running jobs it may hold, the largest work budget of one job
    (lane-steps; the service's ``SLIPEVO_MAX_LANE_STEPS`` still applies)."""

    name: str | None
    role: Role
    max_active_jobs: int | None = None
    max_job_lane_steps: float | None = None

    def may(self, needed: Role) -> bool:
        """Whether this principal's role includes ``needed``."""
        return self.role.may(needed)

    @property
    def only_own(self) -> str | None:
        """The submitter whose jobs and studies alone it may cancel (None: anyone's, an
        admin's cancel)."""
        return None if self.role == Role.ADMIN else self.name


#: Everyone on an open service (no ``SLIPEVO_API_TOKEN``, no token ever created).
OPEN = Principal(None, Role.ADMIN)
#: Whoever holds ``SLIPEVO_API_TOKEN``.
API_TOKEN = Principal(API_TOKEN_NAME, Role.ADMIN)


class UnauthenticatedError(Exception):
    """No token, or one the service does not know (or revoked): HTTP 401."""


class ForbiddenError(Exception):
    """A known token whose role does not include what the request needs: HTTP 403."""


def token_hash(token: str) -> str:
    """The SHA-256 of ``token`` (64 hexadecimal digits): what the database keeps of it."""
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).hexdigest()


def matches(given: str, expected: str) -> bool:
    """Whether ``given`` is ``expected``, compared in constant time."""
    return secrets.compare_digest(
        given.encode("utf-8", "surrogatepass"), expected.encode("utf-8", "surrogatepass")
    )


def require(principal: Principal, needed: Role) -> Principal:
    """``principal`` if its role includes ``needed``; else :class:`ForbiddenError` naming both."""
    if not principal.may(needed):
        raise ForbiddenError(
            f"this needs a token with the role {needed} or above; the token "
            f"{principal.name!r} has the role {principal.role}"
        )
    return principal


class TokenSource(Protocol):
    """Where people's tokens are kept (:class:`service.store.Store`)."""

    def has_tokens(self) -> bool: ...

    def token_by_hash(self, digest: str) -> TokenRecord | None: ...


def resolve(
    given: str | None, *, api_token: str | None, tokens: TokenSource
) -> tuple[Principal, TokenRecord | None]:
    """Who the bearer token ``given`` (None: no token) is, and its stored token (None for
    ``SLIPEVO_API_TOKEN`` and an open service): :class:`UnauthenticatedError` for no token, an
    unknown one or a revoked one, unless the service is open (see the module)."""
    if api_token is None and not tokens.has_tokens():
        return OPEN, None
    if given is None:
        raise UnauthenticatedError("a bearer token is required (Authorization: Bearer TOKEN)")
    if api_token is not None and matches(given, api_token):
        return API_TOKEN, None
    found = tokens.token_by_hash(token_hash(given))
    if found is None:
        raise UnauthenticatedError("this token is not one of the service's")
    if found.revoked:
        raise UnauthenticatedError(f"the token {found.name!r} was revoked")
    submit = found.role == Role.SUBMIT  # only a submit token's quotas apply
    principal = Principal(
        found.name,
        found.role,
        found.max_active_jobs if submit else None,
        found.max_job_lane_steps if submit else None,
    )
    return principal, found
