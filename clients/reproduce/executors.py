"""Where a reproduction's work executes: the one seam between the protocol and the machines.

The protocol (:mod:`clients.reproduce.protocol`) asks an :class:`Executor` for two things
only: the outcome of each GA run of a :class:`~clients.reproduce.runs.RunSpec` (its
generations, its best rule set and its timing, a :class:`~clients.reproduce.runs.RunOutcome`)
and the result of each :class:`~worker.analyses.AnalysisSpec`. Which runs, which rule sets,
which analyses, the figures, results.json and the report are the protocol's, written once.

- :class:`LocalExecutor`: this process (or the Ray cluster), every GA run checkpointed in the
  results folder's ``runs/`` (:class:`~clients.reproduce.runs.RunsFolder`);
- :class:`clients.reproduce.service.ServiceExecutor`: a job service — the GA runs as one study,
  the analyses as analysis jobs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from typing import Protocol

from clients.reproduce.runs import Limit, RunOutcome, RunsFolder, RunSpec
from worker.analyses import AnalysisResult, AnalysisSpec, run_analysis
from worker.run import Workers, runner_for

#: Runs one analysis; its result.
Analyse = Callable[[AnalysisSpec], AnalysisResult]
#: The first word of a job service executor's label (results.json's ``workers``).
SERVICE = "service"


def service_label(url: str) -> str:
    """The label of the executor on the job service at ``url``."""
    return f"{SERVICE} {url}"


def on_service(label: str) -> bool:
    """Whether ``label`` (results.json's ``workers``) is a job service's."""
    return label.split(" ", 1)[0] == SERVICE


class Executor(Protocol):
    """Runs a reproduction's GA runs and analyses (see the module)."""

    @property
    def label(self) -> str:
        """Where the work ran, for results.json's ``workers`` and the report."""
        ...

    def start(self, specs: Sequence[RunSpec]) -> None:
        """Every GA run the protocol will ask for, in the protocol's order, before the first
        :meth:`run` (a service queues them all at once)."""
        ...

    def run(self, spec: RunSpec) -> RunOutcome:
        """The finished GA run of ``spec`` (one of :meth:`start`'s)."""
        ...

    def analyses(self) -> AbstractContextManager[Analyse]:
        """A context in which analyses run (a lane runner's lifetime, a connection)."""
        ...


@dataclass(frozen=True)
class LocalExecutor:
    """GA runs and analyses here (``workers``: this process or Ray), the runs checkpointed in
    ``folder``; at most ``limit`` GA generations in this invocation."""

    workers: Workers
    folder: RunsFolder
    limit: Limit

    @property
    def label(self) -> str:
        return str(self.workers)

    def start(self, specs: Sequence[RunSpec]) -> None:
        """Nothing to do: each run is made (or read back) when it is asked for."""

    def run(self, spec: RunSpec) -> RunOutcome:
        """Read back, resumed or started in the runs folder (:meth:`RunsFolder.run`)."""
        return self.folder.run(spec, self.workers, self.limit)

    @contextmanager
    def _analyses(self) -> Iterator[Analyse]:
        with runner_for(self.workers) as runner:
            yield lambda spec: run_analysis(spec, runner)

    def analyses(self) -> AbstractContextManager[Analyse]:
        """One lane runner for every analysis."""
        return self._analyses()
