"""People's API tokens: create (the token returned once, only its SHA-256 kept), list, revoke,
set quotas, look up by hash; and the quota every submission of a ``submit`` token is held to.

- A name is 1 to :data:`~service.choices.MAX_TOKEN_NAME` characters of
  :data:`~service.choices.TOKEN_NAME_PATTERN`; ``api-token`` is ``SLIPEVO_API_TOKEN``'s and
  refused. A name is never reused, not even a revoked token's (:class:`TokenExistsError`): the
  jobs a name submitted stay one person's, and a revoked token's name keeps refusing.
- Quotas are a ``submit`` token's only (a ``read`` token submits nothing, an ``admin``'s are
  the service's): the most queued and running jobs it may hold, and the largest work budget of
  one job; None: no quota of its own.
- ``last_used_at`` is written at most once every :data:`TOUCH_SECONDS` per token (a lookup says
  when it is due, :meth:`TokensMixin.touch_token` writes it only if still due): a request is a
  read, not a write.
- The quota of active jobs is checked in the transaction that inserts the jobs
  (:func:`hold_quota`): on PostgreSQL the token's row is locked ``FOR UPDATE``
  first, so two submissions of one token at its limit are counted one after the other; SQLite
  serialises writers already.
"""

from __future__ import annotations

import math
import re
import secrets
from datetime import timedelta
from enum import Enum
from typing import Any

from sqlalchemy import Row, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.auth import API_TOKEN_NAME, matches, token_hash
from service.choices import MAX_TOKEN_NAME, TOKEN_NAME_PATTERN, Role
from service.models import JobRow, TokenRow
from service.records import JobStatus, TokenRecord
from service.store.base import DatabaseNow, StoreBase, StoreError
from service.store.convert import record_of

#: ``last_used_at`` is written at most this often per token, seconds.
TOUCH_SECONDS = 60.0
#: Bytes of randomness of a new token (``secrets.token_urlsafe``: 43 characters).
TOKEN_BYTES = 32
_NAME = re.compile(TOKEN_NAME_PATTERN)
#: The job states a quota of active jobs counts.
ACTIVE = (JobStatus.QUEUED, JobStatus.RUNNING)


class TokenNotFoundError(StoreError):
    """No token has this name."""


class TokenExistsError(StoreError):
    """A token (revoked or not) already has this name."""


class QuotaExceededError(StoreError):
    """A submission would take its token over its quota of queued and running jobs."""

    def __init__(self, name: str, limit: int, active: int, adding: int) -> None:
        super().__init__(name, limit, active, adding)
        self.name, self.limit, self.active, self.adding = name, limit, active, adding

    def __str__(self) -> str:
        jobs = "job" if self.adding == 1 else "jobs"
        return (
            f"the token {self.name!r} may hold at most {self.limit} queued and running jobs "
            f"(its quota max_active_jobs); it holds {self.active} and this adds {self.adding} "
            f"{jobs}: wait for some to finish, or ask an admin to raise the quota"
        )


class Keep(Enum):
    """A quota left as it is (:meth:`TokensMixin.set_token_quota`)."""

    KEEP = "keep"


KEEP = Keep.KEEP


def check_name(name: str) -> None:
    """``ValueError`` unless ``name`` may name a new token."""
    if not 1 <= len(name) <= MAX_TOKEN_NAME or _NAME.fullmatch(name) is None:
        raise ValueError(
            f"a token's name is 1 to {MAX_TOKEN_NAME} letters, digits and . _ @ - "
            "(starting with a letter or a digit)"
        )
    if name == API_TOKEN_NAME:
        raise ValueError(f"{API_TOKEN_NAME!r} is SLIPEVO_API_TOKEN's name: choose another")


def check_quota(role: Role, max_active_jobs: int | None, max_job_lane_steps: float | None) -> None:
    """``ValueError`` unless these quotas may be a ``role`` token's (a submit token's only)."""
    if max_active_jobs is not None and max_active_jobs < 0:
        raise ValueError("max_active_jobs is 0 or more (none: no quota)")
    if max_job_lane_steps is not None and not 0 < max_job_lane_steps < math.inf:
        raise ValueError("max_job_lane_steps is a number above 0 (none: the service's limit)")
    quota = max_active_jobs is not None or max_job_lane_steps is not None
    if quota and role != Role.SUBMIT:
        raise ValueError(
            f"quotas are a submit token's: a {role} token "
            + ("submits nothing" if role == Role.READ else "has the service's limits")
        )


class TokensMixin(StoreBase):
    """People's API tokens (see the module)."""

    #: Set once a token exists: tokens are never deleted, so it stays so.
    _any_token = False

    def create_token(
        self,
        name: str,
        role: Role,
        *,
        max_active_jobs: int | None = None,
        max_job_lane_steps: float | None = None,
    ) -> tuple[TokenRecord, str]:
        """A new token named ``name`` with ``role`` and quotas: its record and the token (the
        one time it is seen). ``ValueError`` for a bad name or quota,
        :class:`TokenExistsError` for a name taken (by a revoked token too)."""
        check_name(name)
        check_quota(role, max_active_jobs, max_job_lane_steps)
        token = secrets.token_urlsafe(TOKEN_BYTES)
        try:
            with self._writing() as tx:
                if tx.scalar(select(TokenRow.seq).where(TokenRow.name == name)) is not None:
                    raise TokenExistsError(name)
                row = TokenRow(
                    name=name,
                    role=role,
                    token_hash=token_hash(token),
                    created_at=self._now(tx),
                    max_active_jobs=max_active_jobs,
                    max_job_lane_steps=max_job_lane_steps,
                )
                tx.add(row)
                tx.flush()
                return _record(row), token
        except IntegrityError:  # another creation took the name in the meantime
            raise TokenExistsError(name) from None

    def list_tokens(self) -> list[TokenRecord]:
        """Every token, revoked ones too, in the order they were created."""
        with self._reading() as tx:
            return [_record(row) for row in tx.scalars(select(TokenRow).order_by(TokenRow.seq))]

    def get_token(self, name: str) -> TokenRecord:
        """The token named ``name`` (:class:`TokenNotFoundError` for none)."""
        with self._reading() as tx:
            return _record(self._token_row(tx, name))

    def revoke_token(self, name: str) -> TokenRecord:
        """Revoke the token ``name`` (refused from the next request on); revoking a revoked
        token changes nothing. :class:`TokenNotFoundError` for no such token."""
        with self._writing() as tx:
            row = self._token_row(tx, name, lock=True)
            if row.revoked_at is None:
                row.revoked_at = self._now(tx)
            tx.flush()
            return _record(row)

    def set_token_quota(
        self,
        name: str,
        *,
        max_active_jobs: int | Keep | None = KEEP,
        max_job_lane_steps: float | Keep | None = KEEP,
    ) -> TokenRecord:
        """Change the quotas of the token ``name`` (:data:`KEEP`: as it is; None: no quota of
        its own). ``ValueError`` for a quota its role cannot have."""
        with self._writing() as tx:
            row = self._token_row(tx, name, lock=True)
            active = row.max_active_jobs if max_active_jobs is KEEP else max_active_jobs
            steps = row.max_job_lane_steps if max_job_lane_steps is KEEP else max_job_lane_steps
            check_quota(row.role, active, steps)
            row.max_active_jobs, row.max_job_lane_steps = active, steps
            tx.flush()
            return _record(row)

    def has_tokens(self) -> bool:
        """Whether any token was ever created (revoked ones count: tokens are never deleted,
        and a service whose last token was revoked stays closed)."""
        if not self._any_token:
            self._any_token = self._peek(select(TokenRow.seq).limit(1)) is not None
        return self._any_token

    def token_by_hash(self, digest: str) -> TokenRecord | None:
        """The token whose SHA-256 is ``digest`` (revoked ones too), or None: one indexed read,
        outside any transaction; the hash compared again in constant time."""
        if len(digest) != 64:
            return None
        columns = TokenRow.__table__.columns
        found = self._peek(select(*columns, DatabaseNow()).where(TokenRow.token_hash == digest))
        if found is None or not matches(found.token_hash, digest):
            return None
        *_, now = found
        used = found.last_used_at
        due = used is None or now + self._shift() - used >= timedelta(seconds=TOUCH_SECONDS)
        return _record(found, touch_due=due)

    def touch_token(self, seq: int) -> None:
        """Set the token's ``last_used_at`` to now unless it was set less than
        :data:`TOUCH_SECONDS` ago (several processes may try at once: one writes)."""
        with self._writing() as tx:
            now = self._now(tx)
            tx.execute(
                update(TokenRow)
                .where(
                    TokenRow.seq == seq,
                    or_(
                        TokenRow.last_used_at.is_(None),
                        TokenRow.last_used_at <= now - timedelta(seconds=TOUCH_SECONDS),
                    ),
                )
                .values(last_used_at=now)
            )

    def _token_row(self, tx: Session, name: str, *, lock: bool = False) -> TokenRow:
        query = select(TokenRow).where(TokenRow.name == name)
        row = tx.scalar(query.with_for_update() if lock else query)
        if row is None:
            raise TokenNotFoundError(name)
        return row


def hold_quota(tx: Session, submitted_by: str | None, quota: int | None, adding: int) -> None:
    """Refuse (:class:`QuotaExceededError`) ``adding`` more jobs of ``submitted_by`` when
    they would take its queued and running jobs over ``quota`` (None: no quota). Locks the
    token's row first (PostgreSQL), so the count holds until ``tx`` commits its jobs."""
    if quota is None or submitted_by is None:
        return
    tx.execute(select(TokenRow.seq).where(TokenRow.name == submitted_by).with_for_update())
    active = (
        tx.scalar(
            select(func.count())
            .select_from(JobRow)
            .where(JobRow.submitted_by == submitted_by, JobRow.status.in_(ACTIVE))
        )
        or 0
    )
    if active + adding > quota:
        raise QuotaExceededError(submitted_by, quota, active, adding)


def _record(row: TokenRow | Row[Any], *, touch_due: bool = False) -> TokenRecord:
    """The record of a token's row (an ORM row, or its columns as a lookup reads them)."""
    return record_of(TokenRecord, row, role=Role(row.role), touch_due=touch_due)
