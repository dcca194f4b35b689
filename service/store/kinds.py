"""The job kinds: what a kind of job is (:class:`JobKind`) and what registering one checks.

The queue (``jobs``, :mod:`~service.store.jobs`, :mod:`~service.store.leases`) knows nothing of
what a job computes. Each job kind is declared once, as a :class:`JobKind`, beside the handler
of its table — :mod:`~service.store.evolutions` declares ``evolution``,
:mod:`~service.store.analyses` one kind per analysis kind of
:data:`worker.analyses.ANALYSES` — and registered in one place, :data:`service.store.KINDS`
(:class:`Kinds`: a name longer than the ``jobs.kind`` column, :data:`NAME_LENGTH`, is refused
there). A kind has

- ``name``: the job's ``kind``;
- ``payload``: its settings type (``EvolutionSettings``, ``AnalysisSpec``): what a job is
  submitted with, stored as ``to_dict()`` and read back with ``from_dict``;
- ``table``: its handler in the store (a :class:`KindTable`, the SQL of its own table), which
  recognises its payload (:meth:`KindTable.accepts`) and creates the job's row from it
  (:meth:`KindTable.create`); reads its rows back as its jobs' record fields, the
  :class:`~service.records.Detail` (:meth:`KindTable.details`), and filters by mode
  (:meth:`KindTable.with_mode`); says how far a job got (:meth:`KindTable.progress`, what an
  attempt starts and ends at, which the retry rules read; :meth:`KindTable.done`, the same as a
  column of the job's version) and stores a succeeded job's result (:meth:`KindTable.succeed`);
- ``budget``: the work budget of a payload (:mod:`worker.budget`), which the service's limit
  applies to and the job's record shows;
- ``run``: how the job worker runs it (:class:`Run`; the job worker has one run for each,
  :data:`service.jobworker.RUNS`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Generic, Protocol, Self, TypeVar

from sqlalchemy import ColumnElement, String
from sqlalchemy.orm import Session

from service.models import Base, JobRow
from service.records import Detail
from worker.budget import Budget


class Payload(Protocol):
    """What a job is submitted with: its kind's settings (``EvolutionSettings``,
    ``AnalysisSpec``), stored as ``to_dict()``."""

    def to_dict(self) -> dict[str, Any]: ...

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self: ...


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
    def done(self) -> ColumnElement[int]:
        """:meth:`progress` as a column of a query on ``jobs``: the steps the job of the
        ``jobs`` row has completed (a correlated subquery)."""

    @abstractmethod
    def succeed(self, tx: Session, job_id: str, result: dict[str, Any] | None) -> None:
        """Store what the job computed as it succeeds (JSON-ready)."""


class Run(StrEnum):
    """How the job worker runs the jobs of a kind (one run of
    :class:`service.jobworker.JobWorker` each, :data:`service.jobworker.RUNS`)."""

    #: Generations from the last checkpoint, each recorded; then the best rule set's map.
    EVOLVE = "evolve"
    #: One step: the analysis; its result is stored as the job succeeds.
    ANALYSE = "analyse"


P = TypeVar("P", bound=Payload)


@dataclass(frozen=True)
class JobKind(Generic[P]):
    """One kind of job: its name, payload type, store handler, work budget and run (see the
    module)."""

    name: str
    payload: type[P]
    table: KindTable
    budget: Callable[[P], Budget]
    run: Run

    def load(self, settings: dict[str, Any]) -> P:
        """A stored job's payload (its record's ``settings``)."""
        return self.payload.from_dict(settings)

    def budget_of(self, settings: dict[str, Any]) -> Budget:
        """The work budget of a stored job (its record's ``settings``)."""
        return self.budget(self.load(settings))


def _length(column: ColumnElement[Any]) -> int:
    """The length of a VARCHAR column."""
    if not isinstance(column.type, String) or column.type.length is None:
        raise TypeError(f"{column} is not a VARCHAR of a given length")
    return column.type.length


#: The longest name a job kind may have: the length of the ``jobs.kind`` column
#: (:class:`service.models.JobRow`).
NAME_LENGTH = _length(JobRow.__table__.c["kind"])


class Kinds(Mapping[str, JobKind[Any]]):
    """Registered job kinds by name, in the order given. Refuses (``ValueError``) a name that is
    empty, longer than :data:`NAME_LENGTH` or given twice."""

    def __init__(self, *kinds: JobKind[Any]) -> None:
        self._kinds: dict[str, JobKind[Any]] = {}
        for kind in kinds:
            if not 1 <= len(kind.name) <= NAME_LENGTH:
                raise ValueError(
                    f"job kind {kind.name!r}: a kind's name has 1 to {NAME_LENGTH} characters "
                    "(the jobs.kind column)"
                )
            if kind.name in self._kinds:
                raise ValueError(f"job kind {kind.name!r} is registered twice")
            self._kinds[kind.name] = kind

    def __getitem__(self, name: str) -> JobKind[Any]:
        return self._kinds[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._kinds)

    def __len__(self) -> int:
        return len(self._kinds)

    def named(self, name: str) -> JobKind[Any]:
        """The kind ``name`` (``ValueError``: none is registered)."""
        try:
            return self._kinds[name]
        except KeyError:
            raise ValueError(f"no job kind {name!r}") from None

    def of(self, payload: Payload) -> JobKind[Any]:
        """The kind of the job ``payload`` is the settings of (``ValueError``: of none)."""
        for kind in self._kinds.values():
            if kind.table.accepts(payload):
                return kind
        raise ValueError(f"no job kind runs a {type(payload).__name__}")

    def tables(self, names: Iterable[str] | None = None) -> dict[KindTable, list[str]]:
        """The tables of the kinds ``names`` (all when None), each with its kinds' names."""
        return self.by_table((name, name) for name in (self if names is None else names))

    def by_table(self, kinds: Iterable[tuple[str, str]]) -> dict[KindTable, list[str]]:
        """(job id, kind) pairs grouped by their kinds' table: one query per table, not per
        job. Keys are the first handler seen for each table."""
        groups: dict[type[Base], tuple[KindTable, list[str]]] = {}
        for job_id, name in kinds:
            table = self.named(name).table
            groups.setdefault(table.row, (table, []))[1].append(job_id)
        return dict(groups.values())
