"""Schemas of a study's summary (``GET /v1/studies/{id}/summary``): its groups of replicate runs,
their figures across replicates and each group against a reference group.

A group is the study's variants equal in every varied path but the replicate axis
(``replicate_over``, ``seed`` by default), in variant order; its ``values`` are the variant's
values without the replicate axis. A run is a succeeded job of the study, its figures those of
its final best rule set. Success rates in % of the starts, recoveries in ``recovery_unit``
(``seconds`` online, ``episodes`` offline).
"""

from __future__ import annotations

from pydantic import BaseModel, Field

from service.choices import StudyPlot as StudyPlot  # declared there for light processes
from service.choices import SummaryFormat as SummaryFormat
from service.schemas.jobs import VariantValue
from sim.params import RecoveryUnit
from worker.described import Described as Described  # one figure across a group's runs
from worker.fitness import Criterion


class RunPublic(BaseModel):
    """One finished run of a study: its job, its replicate and its final best rule set."""

    job_id: str
    index: int = Field(description="the variant's 0-based index in the study")
    group: int = Field(description="the index of the run's group")
    replicate: VariantValue = Field(
        description="its value of the replicate axis (null if not varied)"
    )
    success_rate: float = Field(description="% of the starts, of its best rule set")
    mean_recovery: float = Field(description="of its best rule set, in the group's unit")
    generation: int = Field(description="the generation its best was found in")
    genome: list[float] = Field(description="its best rule set's ten genes")


class Comparison(BaseModel):
    """One figure of a group against the reference group's: the difference of means (group −
    reference), its bootstrap confidence interval (percentile, resampling each group with
    replacement; see the summary's ``bootstrap``) and the two-sided Mann–Whitney U test's p
    (scipy.stats.mannwhitneyu: exact for small samples without ties, the normal approximation
    otherwise). Figures null when either group has no finished run."""

    difference: float | None = Field(description="mean − the reference's mean")
    ci_low: float | None
    ci_high: float | None
    p_value: float | None
    n: int = Field(description="the group's runs compared")
    n_reference: int = Field(description="the reference group's runs compared")


class VersusReference(BaseModel):
    """A group's two figures against the reference group's."""

    success_rate: Comparison
    mean_recovery: Comparison | None = Field(
        description="null when the two groups' recoveries are in different units"
    )


class GroupPublic(BaseModel):
    """One group: the variants that differ only in the replicate axis, and their runs."""

    index: int = Field(description="0-based, in the order of the groups' first variants")
    values: dict[str, VariantValue] = Field(
        description="its varied paths' values, the replicate axis left out"
    )
    n: int = Field(description="runs finished (succeeded)")
    runs_total: int = Field(description="its variants, in all")
    criterion: Criterion = Field(description="the criterion its runs optimise")
    recovery_unit: RecoveryUnit
    runs: list[RunPublic] = Field(description="its finished runs, in variant order")
    success_rate: Described
    mean_recovery: Described
    best: RunPublic | None = Field(description="its best run under its criterion's ordering")
    versus_reference: VersusReference | None = Field(description="null for the reference group")


class BootstrapPublic(BaseModel):
    """How the confidence intervals are drawn: every comparison uses a fresh
    ``numpy.random.default_rng(seed)`` and ``resamples`` resamples of each group, so an interval
    is reproducible from the two groups' figures alone (:func:`worker.replicates.
    bootstrap_difference`)."""

    resamples: int
    seed: int
    confidence: float


class StudySummaryPublic(BaseModel):
    """A study's runs, grouped over the replicate axis, with replicate statistics."""

    study_id: str
    complete: bool = Field(description="whether every job of the study has finished")
    note: str | None = Field(
        description="what the summary leaves out: unfinished, failed or cancelled runs"
    )
    runs_finished: int = Field(description="succeeded runs, summarised")
    runs_total: int = Field(description="the study's jobs")
    replicate_over: str
    reference: int = Field(description="the index of the group the others are compared with")
    bootstrap: BootstrapPublic
    recovery_unit: RecoveryUnit | None = Field(
        description="the runs' recovery unit; null when the groups differ in mode"
    )
    groups: list[GroupPublic]
    best: RunPublic | None = Field(
        description="the study's best run: under its runs' criterion (the reference group's "
        "when the groups differ in criterion)"
    )
