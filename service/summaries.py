"""A study's summary from its jobs' records: groups over the replicate axis, replicate statistics
(:mod:`worker.replicates`) and each group against a reference; its CSV form.

Pure: :func:`summarise` reads :class:`StudyRun` values the API builds from the store's records
and never the store itself. SciPy is imported when the first comparison is computed.

Choices:
- a run is a *succeeded* job (its final best rule set); failed, cancelled and unfinished jobs
  count in ``runs_total`` only, and the summary's ``note`` says so;
- a group's best is the best of its runs under its runs' criterion (:func:`worker.operators.rank`,
  the first of equals in variant order); the study's best is the best of all runs under their
  shared criterion, the reference group's when the groups differ in criterion;
- every comparison's bootstrap is seeded alike (:data:`BOOTSTRAP`), so changing the reference
  or adding groups does not change another pair's interval.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import sim
from service.records import BestSoFar, Job, JobStatus
from service.schemas.summaries import (
    BootstrapPublic,
    Comparison,
    Described,
    GroupPublic,
    RunPublic,
    StudySummaryPublic,
    VersusReference,
)
from sim.params import RecoveryUnit
from worker.fitness import Criterion
from worker.replicates import (
    GroupRuns,
    RunCurve,
    best_index,
    bootstrap_differences,
    describe,
    mann_whitney_p,
)
from worker.results import GenerationStats

#: The bootstrap of every summary: 10,000 resamples, seed 0, 95 % intervals.
BOOTSTRAP = BootstrapPublic(resamples=10_000, seed=0, confidence=0.95)
#: The two figures a summary describes and compares, as named in every record.
FIGURES = ("success_rate", "mean_recovery")


class UnknownReferenceError(ValueError):
    """A reference group index the summary does not have."""


@dataclass(frozen=True)
class StudyRun:
    """What a summary reads of one job of a study.

    index: the variant's 0-based index; variant: its values (every varied path); mode and
    criterion: the job's; best: its best so far (the final one once it succeeded).
    """

    index: int
    job_id: str
    variant: dict[str, Any]
    status: JobStatus
    mode: sim.Mode
    criterion: Criterion
    best: BestSoFar | None

    @classmethod
    def of(cls, job: Job, index: int) -> StudyRun:
        """The run of a stored job of a study (``index``: its variant's index, when the record
        has none)."""
        return cls(
            index=job.variant_index if job.variant_index is not None else index,
            job_id=job.id,
            variant=job.variant or {},
            status=job.status,
            mode=sim.Mode(job.mode),
            criterion=Criterion(job.criterion or Criterion.SUCCESS_RATE),
            best=job.best,
        )

    @property
    def finished_run(self) -> bool:
        """Whether the summary counts it: succeeded, with its best."""
        return self.status == JobStatus.SUCCEEDED and self.best is not None


@dataclass(frozen=True)
class Group:
    """The variants of one group (in variant order) and their values without the replicate
    axis."""

    index: int
    values: dict[str, Any]
    members: tuple[StudyRun, ...]

    @property
    def finished(self) -> tuple[StudyRun, ...]:
        return tuple(run for run in self.members if run.finished_run)

    @property
    def criterion(self) -> Criterion:
        return self.members[0].criterion

    @property
    def recovery_unit(self) -> RecoveryUnit:
        return self.members[0].mode.recovery_unit

    def figures(self, name: str) -> list[float]:
        """One figure (:data:`FIGURES`) of its finished runs' bests, in variant order."""
        return [float(getattr(run.best, name)) for run in self.finished]


def groups_of(runs: Iterable[StudyRun], replicate_over: str) -> list[Group]:
    """The runs grouped by their values without ``replicate_over``, in the order of each
    group's first variant (the runs sorted by index first)."""
    keyed: dict[str, list[StudyRun]] = {}
    for run in sorted(runs, key=lambda r: r.index):
        values = {k: v for k, v in run.variant.items() if k != replicate_over}
        keyed.setdefault(json.dumps(values, sort_keys=True), []).append(run)
    return [
        Group(i, {k: v for k, v in members[0].variant.items() if k != replicate_over},
              tuple(members))
        for i, members in enumerate(keyed.values())
    ]  # fmt: skip


def group_label(values: dict[str, Any]) -> str:
    """``path=value, …`` of a group's values (``all runs`` when nothing but the replicate
    axis varies)."""
    if not values:
        return "all runs"
    return ", ".join(f"{path}={json.dumps(value)}" for path, value in values.items())


def summarise(
    study_id: str,
    runs: Sequence[StudyRun],
    *,
    replicate_over: str,
    reference: int = 0,
    bootstrap: BootstrapPublic = BOOTSTRAP,
) -> StudySummaryPublic:
    """The summary of a study of ``runs`` (every job of the study) against group ``reference``
    (UnknownReferenceError for an index no group has)."""
    groups = groups_of(runs, replicate_over)
    if not 0 <= reference < len(groups):
        raise UnknownReferenceError(
            f"the study has {len(groups)} groups (0 to {len(groups) - 1}), not {reference}"
        )
    base = groups[reference]
    public = [
        group_public(g, None if g is base else base, bootstrap, replicate_over) for g in groups
    ]
    finished = [run for group in public for run in group.runs]
    criterion = shared_criterion(groups) or base.criterion
    return StudySummaryPublic(
        study_id=study_id,
        complete=all(run.status.finished for run in runs),
        note=note(runs),
        runs_finished=len(finished),
        runs_total=len(runs),
        replicate_over=replicate_over,
        reference=reference,
        bootstrap=bootstrap,
        recovery_unit=shared_unit(groups),
        groups=public,
        best=best_run(finished, criterion),
    )


def shared_criterion(groups: Sequence[Group]) -> Criterion | None:
    """The criterion of every group, None when they differ."""
    criteria = {group.criterion for group in groups}
    return criteria.pop() if len(criteria) == 1 else None


def shared_unit(groups: Sequence[Group]) -> RecoveryUnit | None:
    """The recovery unit of every group, None when they differ."""
    units = {group.recovery_unit for group in groups}
    return units.pop() if len(units) == 1 else None


def figure_groups(
    groups: Sequence[Group], generations_of: Callable[[str], Sequence[GenerationStats]]
) -> list[GroupRuns]:
    """What a study's figures draw of its groups: each finished run's best-so-far curve (its
    recorded generations, ``generations_of(job_id)``) and final figures, in variant order."""
    drawn = []
    for group in groups:
        runs = group.finished
        curves = tuple(RunCurve.of(generations_of(run.job_id), run.criterion) for run in runs)
        drawn.append(
            GroupRuns(
                label=group_label(group.values),
                curves=curves,
                success_rate=np.array(group.figures("success_rate")),
                mean_recovery=np.array(group.figures("mean_recovery")),
            )
        )
    return drawn


def note(runs: Sequence[StudyRun]) -> str | None:
    """What the summary leaves out, or None when every job succeeded."""
    counted = sum(run.finished_run for run in runs)
    if counted == len(runs):
        return None
    unfinished = sum(not run.status.finished for run in runs)
    lost = len(runs) - counted - unfinished
    parts = [f"summarised over its finished runs: {counted} of {len(runs)}"]
    if unfinished:
        parts.append(f"{unfinished} not finished yet")
    if lost:
        parts.append(f"{lost} failed or cancelled")
    return "; ".join(parts)


def group_public(
    group: Group, reference: Group | None, bootstrap: BootstrapPublic, replicate_over: str
) -> GroupPublic:
    """One group's record; compared with ``reference`` unless it is the reference (None)."""
    runs = [run_public(run, group.index, replicate_over) for run in group.finished]
    return GroupPublic(
        index=group.index,
        values=group.values,
        n=len(runs),
        runs_total=len(group.members),
        criterion=group.criterion,
        recovery_unit=group.recovery_unit,
        runs=runs,
        success_rate=describe(group.figures("success_rate")),
        mean_recovery=describe(group.figures("mean_recovery")),
        best=best_run(runs, group.criterion),
        versus_reference=None if reference is None else versus(group, reference, bootstrap),
    )


def run_public(run: StudyRun, group: int, replicate_over: str) -> RunPublic:
    assert run.best is not None
    return RunPublic(
        job_id=run.job_id,
        index=run.index,
        group=group,
        replicate=run.variant.get(replicate_over),
        success_rate=run.best.success_rate,
        mean_recovery=run.best.mean_recovery,
        generation=run.best.generation,
        genome=list(run.best.genome),
    )


def best_run(runs: Sequence[RunPublic], criterion: Criterion) -> RunPublic | None:
    """The best of ``runs`` under ``criterion``'s ordering (the first of equals); None for none."""
    if not runs:
        return None
    success = [run.success_rate for run in runs]
    recovery = [run.mean_recovery for run in runs]
    return runs[best_index(success, recovery, criterion=criterion)]


def versus(group: Group, reference: Group, bootstrap: BootstrapPublic) -> VersusReference:
    """The group's two figures against the reference's (recoveries only in the same unit),
    the bootstrap's resample indices drawn once for both."""
    names = FIGURES if group.recovery_unit == reference.recovery_unit else FIGURES[:1]
    found = comparisons(
        [group.figures(name) for name in names],
        [reference.figures(name) for name in names],
        bootstrap,
    )
    return VersusReference(
        success_rate=found[0], mean_recovery=found[1] if len(found) > 1 else None
    )


def comparisons(
    values: Sequence[Sequence[float]],
    references: Sequence[Sequence[float]],
    bootstrap: BootstrapPublic,
) -> list[Comparison]:
    """Per figure of the same two groups of runs, the difference of means with its bootstrap
    interval and the Mann–Whitney p; null figures when either group has no run."""
    n, n_reference = len(values[0]), len(references[0])
    if n == 0 or n_reference == 0:
        empty = Comparison(difference=None, ci_low=None, ci_high=None, p_value=None, n=n,
                           n_reference=n_reference)  # fmt: skip
        return [empty] * len(values)
    intervals = bootstrap_differences(
        values,
        references,
        resamples=bootstrap.resamples,
        seed=bootstrap.seed,
        confidence=bootstrap.confidence,
    )
    return [
        Comparison(
            difference=interval.difference,
            ci_low=interval.ci_low,
            ci_high=interval.ci_high,
            p_value=mann_whitney_p(figure, reference),
            n=n,
            n_reference=n_reference,
        )
        for interval, figure, reference in zip(intervals, values, references, strict=True)
    ]


#: The described statistics, as :class:`Described` names them.
STATISTICS = tuple(Described.model_fields)
#: The comparison figures, as :class:`Comparison` names them (n and n_reference apart).
COMPARED = ("difference", "ci_low", "ci_high", "p_value")
#: The CSV columns of ``GET /v1/studies/{id}/summary?format=csv``, one row per group: the
#: group, its values as one JSON object, its runs, each figure's statistics, its best run and
#: each figure against the reference (empty cells for null).
CSV_COLUMNS = (
    "group",
    "values",
    "n",
    "runs_total",
    "criterion",
    "recovery_unit",
    *(f"{figure}_{stat}" for figure in FIGURES for stat in STATISTICS),
    "best_job_id",
    *(f"best_{figure}" for figure in FIGURES),
    "best_generation",
    "reference",
    "n_reference",
    *(f"{figure}_{stat}" for figure in FIGURES for stat in COMPARED),
)


def summary_csv(summary: StudySummaryPublic) -> str:
    """One header line (:data:`CSV_COLUMNS`) and one row per group; floats in round-trip
    form."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for group in summary.groups:
        row = csv_row(group, summary.reference)
        writer.writerow([cell(row[column]) for column in CSV_COLUMNS])
    return out.getvalue()


def csv_row(group: GroupPublic, reference: int) -> dict[str, Any]:
    """A group's CSV cells by column."""
    row: dict[str, Any] = {
        "group": group.index,
        "values": json.dumps(group.values),
        "n": group.n,
        "runs_total": group.runs_total,
        "criterion": group.criterion,
        "recovery_unit": group.recovery_unit,
        "best_job_id": group.best.job_id if group.best else None,
        "best_generation": group.best.generation if group.best else None,
        "reference": reference,
        "n_reference": None,
    }
    versus_reference = group.versus_reference
    for figure in FIGURES:
        stats: Described = getattr(group, figure)
        row |= {f"{figure}_{stat}": getattr(stats, stat) for stat in STATISTICS}
        row[f"best_{figure}"] = getattr(group.best, figure) if group.best else None
        compared = getattr(versus_reference, figure) if versus_reference else None
        row |= {f"{figure}_{stat}": getattr(compared, stat, None) for stat in COMPARED}
        if compared is not None:
            row["n_reference"] = compared.n_reference
    return row


def cell(value: Any) -> str:
    """A CSV cell: empty for None, round-trip text for floats."""
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)
