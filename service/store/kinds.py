"""The registry of job kinds: the SQL of each kind's own table, behind one interface.

The queue (``jobs``, :mod:`~service.store.jobs`, :mod:`~service.store.leases`) knows nothing of
what a job computes. Each job kind has a handler (a :class:`KindTable`) registered under the
kind's name (:data:`service.records.JOB_KINDS`): :mod:`~service.store.evolutions` registers
``evolution``, :mod:`~service.store.analyses` one handler per analysis kind. A handler

- recognises its payload (:meth:`KindTable.accepts`: the settings object a job is submitted
  with) and creates the job's row in its table from it (:meth:`KindTable.create`);
- reads its rows back as the :class:`~service.records.Detail` of the jobs' records
  (:meth:`KindTable.details`) and filters by mode (:meth:`KindTable.with_mode`);
- says how far a job got (:meth:`KindTable.progress`: what an attempt starts and ends at, which
  the retry rules read) and stores a succeeded job's result (:meth:`KindTable.succeed`).

The job worker runs each kind with a run of its own, registered under the same names
(:data:`service.jobworker.RUNS`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any, Protocol

from sqlalchemy import ColumnElement
from sqlalchemy.orm import Session

from service.models import Base
from service.records import JOB_KINDS, Detail


class Payload(Protocol):
    """What a job is submitted with: its kind's settings (``EvolutionSettings``,
    ``AnalysisSpec``), stored as ``to_dict()``."""

    def to_dict(self) -> dict[str, Any]: ...


class KindTable(ABC):
    """The handler of one job kind in the store: the SQL of its own table (see the module)."""

    #: The ORM class of the kind's table (one row per job, primary key ``job_id``).
    row: type[Base]

    @abstractmethod
    def accepts(self, payload: Payload) -> bool:
        """Whether ``payload`` is the settings of a job of this kind."""

    @abstractmethod
    def create(self, tx: Session, job_id: str, payload: Payload) -> None:
        """Add the row of the new job ``job_id`` (its ``jobs`` row is flushed)."""

    @abstractmethod
    def details(self, tx: Session, job_ids: list[str]) -> dict[str, Detail]:
        """The details of the jobs ``job_ids`` (all of this kind), by id."""

    @abstractmethod
    def with_mode(self, mode: str) -> ColumnElement[bool]:
        """A condition on ``jobs``: the job's mode is ``mode``."""

    @abstractmethod
    def progress(self, tx: Session, job_id: str) -> int:
        """The steps the job has completed (an evolution's generations done)."""

    @abstractmethod
    def succeed(self, tx: Session, job_id: str, result: dict[str, Any] | None) -> None:
        """Store what the job computed as it succeeds (JSON-ready)."""


#: The handler of each job kind, by name; filled by the kinds' modules as they are imported.
REGISTRY: dict[str, KindTable] = {}


def register(kind: str, table: KindTable) -> None:
    """Make ``table`` the handler of ``kind`` (one of :data:`service.records.JOB_KINDS`)."""
    if kind not in JOB_KINDS:
        raise ValueError(f"{kind!r} is not a job kind")
    if kind in REGISTRY:
        raise ValueError(f"job kind {kind!r} has a handler already")
    REGISTRY[kind] = table


def table_for(kind: str) -> KindTable:
    """The handler of ``kind``."""
    try:
        return REGISTRY[kind]
    except KeyError:
        raise ValueError(f"no handler for job kind {kind!r}") from None


def kind_of(payload: Payload) -> str:
    """The kind of the job ``payload`` is the settings of (``ValueError``: of none)."""
    for kind, table in REGISTRY.items():
        if table.accepts(payload):
            return kind
    raise ValueError(f"no job kind runs a {type(payload).__name__}")


def by_table(kinds: Iterable[tuple[str, str]]) -> dict[KindTable, list[str]]:
    """(job id, kind) pairs grouped by the handler's table: one query per table, not per job.
    Keys are the first handler seen for each table."""
    groups: dict[type[Base], tuple[KindTable, list[str]]] = {}
    for job_id, kind in kinds:
        table = table_for(kind)
        groups.setdefault(table.row, (table, []))[1].append(job_id)
    return dict(groups.values())
