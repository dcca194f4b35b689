"""A study's summary from its runs (service.summaries, pure): groups, replicate statistics,
bests, the reference and the CSV, against independent NumPy and SciPy computations."""

from __future__ import annotations

import csv
import io
import json
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from percentile_bootstrap import scipy_interval
from scipy import stats

import sim
from service.api.summaries import summary_version
from service.records import BestSoFar, JobStatus, StudyVersion
from service.schemas.summaries import BootstrapPublic
from service.summaries import (
    BOOTSTRAP,
    CSV_COLUMNS,
    StudyRun,
    UnknownReferenceError,
    group_label,
    summarise,
    summary_csv,
)
from worker.fitness import Criterion

#: Per (mass, seed): the final best's success rate and mean recovery.
FIGURES = {
    (70.0, 1): (62.5, 3.0),
    (70.0, 2): (75.0, 2.5),
    (70.0, 3): (50.0, 4.0),
    (90.0, 1): (87.5, 2.0),
    (90.0, 2): (75.0, 1.5),
    (90.0, 3): (93.75, 2.25),
}


def run(
    index: int,
    variant: dict[str, Any],
    figures: tuple[float, float] | None,
    *,
    status: JobStatus = JobStatus.SUCCEEDED,
    mode: sim.Mode = sim.Mode.OFFLINE,
    criterion: Criterion = Criterion.SUCCESS_RATE,
) -> StudyRun:
    best = None
    if figures is not None:
        best = BestSoFar(genome=[float(index)] * 10, success_rate=figures[0],
                         mean_recovery=figures[1], generation=index % 3)  # fmt: skip
    return StudyRun(index=index, job_id=f"job{index}", variant=variant, status=status,
                    mode=mode, criterion=criterion, best=best)  # fmt: skip


def mass_study() -> list[StudyRun]:
    """2 masses × 3 seeds, in the study's order (mass slowest)."""
    return [
        run(i, {"body.mass": mass, "seed": seed}, figures)
        for i, ((mass, seed), figures) in enumerate(FIGURES.items())
    ]


def figures_of(mass: float, k: int) -> np.ndarray:
    return np.array([f[k] for (m, _), f in FIGURES.items() if m == mass])


def test_the_served_bootstrap_is_the_documented_one() -> None:
    """Every summary's intervals: 10,000 resamples, seed 0, 95 % (README, API answers)."""
    assert (BOOTSTRAP.resamples, BOOTSTRAP.seed, BOOTSTRAP.confidence) == (10_000, 0, 0.95)


def test_groups_statistics_and_comparison() -> None:
    summary = summarise("study1", mass_study(), replicate_over="seed")
    assert (summary.complete, summary.note, summary.runs_finished, summary.runs_total) == (
        True, None, 6, 6)  # fmt: skip
    assert summary.recovery_unit == "episodes"
    assert [g.values for g in summary.groups] == [{"body.mass": 70.0}, {"body.mass": 90.0}]
    assert [r.replicate for r in summary.groups[0].runs] == [1, 2, 3]
    for group, mass in zip(summary.groups, (70.0, 90.0), strict=True):
        for k, name in enumerate(("success_rate", "mean_recovery")):
            values = figures_of(mass, k)
            described = getattr(group, name)
            assert described.mean == pytest.approx(values.mean(), rel=1e-15)
            assert described.sd == pytest.approx(values.std(ddof=1), rel=1e-15)
            assert described.median == np.median(values)
            assert (described.min, described.max) == (values.min(), values.max())
    assert summary.groups[0].versus_reference is None
    versus = summary.groups[1].versus_reference
    assert versus is not None and versus.mean_recovery is not None
    for k, compared in enumerate((versus.success_rate, versus.mean_recovery)):
        a, b = figures_of(90.0, k), figures_of(70.0, k)
        assert compared.difference == pytest.approx(a.mean() - b.mean(), rel=1e-15)
        assert compared.p_value == stats.mannwhitneyu(a, b, alternative="two-sided").pvalue
        low, high = scipy_interval(a, b, resamples=BOOTSTRAP.resamples, seed=BOOTSTRAP.seed,
                                   confidence=BOOTSTRAP.confidence)  # fmt: skip
        assert (compared.ci_low, compared.ci_high) == pytest.approx((low, high), abs=1e-9)
        assert (compared.n, compared.n_reference) == (3, 3)
    # success rate: 93.75 is the best of the heavy group and of the study
    assert summary.groups[1].best is not None and summary.groups[1].best.job_id == "job5"
    assert summary.best is not None and summary.best.job_id == "job5"
    assert summary.best.group == 1 and summary.best.genome == [5.0] * 10


def test_the_reference_and_an_unknown_one() -> None:
    summary = summarise("s", mass_study(), replicate_over="seed", reference=1)
    assert summary.reference == 1
    assert summary.groups[1].versus_reference is None
    versus = summary.groups[0].versus_reference
    assert versus is not None
    expected = figures_of(70.0, 0).mean() - figures_of(90.0, 0).mean()
    assert versus.success_rate.difference == pytest.approx(expected, rel=1e-15)
    for bad in (2, -1):
        with pytest.raises(UnknownReferenceError, match="2 groups"):
            summarise("s", mass_study(), replicate_over="seed", reference=bad)


def test_the_best_follows_the_criterion() -> None:
    runs = [
        run(i, {"seed": seed}, figures, criterion=Criterion.RECOVERY_TIME)
        for i, (seed, figures) in enumerate([(1, (50.0, 2.0)), (2, (100.0, 3.0)), (3, (75.0, 2.0))])
    ]
    summary = summarise("s", runs, replicate_over="seed")
    assert len(summary.groups) == 1 and summary.groups[0].values == {}
    # lowest recovery 2.0 twice: the higher success rate (75) wins the tie
    assert summary.best is not None and summary.best.job_id == "job2"
    assert summary.groups[0].versus_reference is None


def test_a_running_study_is_summarised_over_its_finished_runs() -> None:
    runs = mass_study()
    runs[1] = run(1, runs[1].variant, (10.0, 9.0), status=JobStatus.RUNNING)  # a best so far
    runs[4] = run(4, runs[4].variant, None, status=JobStatus.QUEUED)
    runs[5] = run(5, runs[5].variant, None, status=JobStatus.FAILED)
    summary = summarise("s", runs, replicate_over="seed")
    assert not summary.complete
    assert summary.note == (
        "summarised over its finished runs: 3 of 6; 2 not finished yet; 1 failed or cancelled"
    )
    assert (summary.runs_finished, [g.n for g in summary.groups]) == (3, [2, 1])
    assert [g.runs_total for g in summary.groups] == [3, 3]
    light = figures_of(70.0, 0)[[0, 2]]
    assert summary.groups[0].success_rate.mean == pytest.approx(light.mean())
    assert summary.groups[1].success_rate.sd is None  # one run
    versus = summary.groups[1].versus_reference
    assert versus is not None and (versus.success_rate.n, versus.success_rate.n_reference) == (1, 2)


def test_a_group_without_runs_has_null_figures() -> None:
    runs = mass_study()
    runs = [run(r.index, r.variant, None, status=JobStatus.QUEUED) if r.index >= 3 else r
            for r in runs]  # fmt: skip
    summary = summarise("s", runs, replicate_over="seed")
    empty = summary.groups[1]
    assert (empty.n, empty.best, empty.success_rate.mean, empty.success_rate.sd) == (
        0,
        None,
        None,
        None,
    )
    assert empty.versus_reference is not None
    compared = empty.versus_reference.success_rate
    assert (compared.difference, compared.ci_low, compared.p_value) == (None, None, None)
    assert (compared.n, compared.n_reference) == (0, 3)


def test_groups_over_another_axis_and_mixed_modes() -> None:
    """replicate_over a middle path; modes differ: no common unit, no recovery comparison."""
    runs = [
        run(i, {"mode": mode, "body.mass": mass}, (50.0 + i, 2.0 + i), mode=sim.Mode(mode))
        for i, (mode, mass) in enumerate(
            [("offline", 70.0), ("offline", 90.0), ("online", 70.0), ("online", 90.0)]
        )
    ]
    summary = summarise("s", runs, replicate_over="body.mass")
    assert [g.values for g in summary.groups] == [{"mode": "offline"}, {"mode": "online"}]
    assert [r.replicate for r in summary.groups[1].runs] == [70.0, 90.0]
    assert summary.recovery_unit is None
    assert [g.recovery_unit for g in summary.groups] == ["episodes", "seconds"]
    versus = summary.groups[1].versus_reference
    assert versus is not None and versus.mean_recovery is None
    assert versus.success_rate.difference == pytest.approx(2.0)


def test_list_values_group_and_label() -> None:
    heights = [[0.0], [0.0, 0.02]]
    runs = [
        run(2 * h + s, {"scenario.step_heights": heights[h], "seed": s}, (50.0 + s, 1.0))
        for h in range(2)
        for s in range(2)
    ]
    summary = summarise("s", runs, replicate_over="seed")
    assert [g.values["scenario.step_heights"] for g in summary.groups] == heights
    assert group_label(summary.groups[1].values) == "scenario.step_heights=[0.0, 0.02]"
    assert group_label({}) == "all runs"


def test_the_bootstrap_is_reproducible_and_stated() -> None:
    small = BootstrapPublic(resamples=500, seed=5, confidence=0.9)
    first = summarise("s", mass_study(), replicate_over="seed", bootstrap=small)
    again = summarise("s", mass_study(), replicate_over="seed", bootstrap=small)
    assert first == again and first.bootstrap == small
    versus = first.groups[1].versus_reference
    assert versus is not None
    low, high = scipy_interval(figures_of(90.0, 0), figures_of(70.0, 0), resamples=500, seed=5,
                               confidence=0.9)  # fmt: skip
    assert (versus.success_rate.ci_low, versus.success_rate.ci_high) == pytest.approx(
        (low, high), abs=1e-9)  # fmt: skip


def test_csv_one_row_per_group() -> None:
    summary = summarise("s", mass_study(), replicate_over="seed")
    rows = list(csv.reader(io.StringIO(summary_csv(summary))))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 1 + len(summary.groups)
    assert len(set(CSV_COLUMNS)) == len(CSV_COLUMNS)
    reference, heavy = (dict(zip(CSV_COLUMNS, row, strict=True)) for row in rows[1:])
    assert json.loads(heavy["values"]) == {"body.mass": 90.0}
    assert float(heavy["success_rate_mean"]) == summary.groups[1].success_rate.mean
    assert float(heavy["success_rate_sd"]) == summary.groups[1].success_rate.sd
    versus = summary.groups[1].versus_reference
    assert versus is not None and versus.mean_recovery is not None
    assert float(heavy["mean_recovery_p_value"]) == versus.mean_recovery.p_value
    assert float(heavy["success_rate_ci_high"]) == versus.success_rate.ci_high
    assert (heavy["best_job_id"], heavy["n"], heavy["n_reference"]) == ("job5", "3", "3")
    assert reference["success_rate_difference"] == "" and reference["n_reference"] == ""


def test_the_readme_names_every_csv_column() -> None:
    readme = (Path(__file__).parents[2] / "README.md").read_text()
    section = readme[readme.index("**A study's summary**") :]
    section = " ".join(section[: section.index("```")].split())  # the paragraph, one line
    per_figure = {s for found in re.findall(r"`FIGURE_([a-z_|]+)`", section)
                  for s in found.split("|")}  # fmt: skip
    for column in CSV_COLUMNS:
        figure = next((f for f in ("success_rate", "mean_recovery") if column.startswith(f"{f}_")),
                      None)  # fmt: skip
        if figure is None:
            assert f"`{column}`" in section, column
        else:
            assert column.removeprefix(f"{figure}_") in per_figure, column


def test_the_summary_changes_only_with_its_finished_jobs() -> None:
    """A running job's generations, heartbeats and a queued job starting leave the summary's
    version as it is; a job finishing changes it."""
    day = datetime(2026, 1, 1, tzinfo=UTC)
    before = StudyVersion(jobs=4, updated_at=day, attempts=2, generations_done=3,
                          cancel_requested=0, states=(2, 1, 1, 0, 0))  # fmt: skip
    later = before._replace(updated_at=day.replace(day=2), attempts=3, generations_done=5,
                            states=(1, 2, 1, 0, 0))  # fmt: skip
    assert summary_version(later) == summary_version(before) == (4, 1, 0, 0)
    for finished in ((1, 1, 2, 0, 0), (1, 1, 1, 1, 0), (1, 1, 1, 0, 1)):
        assert summary_version(before._replace(states=finished)) != summary_version(before)


def test_groups_of_different_criteria_rank_the_study_best_by_the_reference() -> None:
    figures = [(90.0, 5.0), (60.0, 1.0), (80.0, 4.0), (50.0, 2.0)]
    runs = [
        run(i, {"criterion": str(c), "seed": i % 2}, f, criterion=c)
        for i, (c, f) in enumerate(
            zip([Criterion.SUCCESS_RATE] * 2 + [Criterion.RECOVERY_TIME] * 2, figures, strict=True)
        )
    ]
    by_success = summarise("s", runs, replicate_over="seed")
    by_recovery = summarise("s", runs, replicate_over="seed", reference=1)
    assert [g.criterion for g in by_success.groups] == ["success_rate", "recovery_time"]
    assert [g.best.job_id for g in by_success.groups if g.best] == ["job0", "job3"]
    assert by_success.best is not None and by_success.best.job_id == "job0"  # 90 %
    assert by_recovery.best is not None and by_recovery.best.job_id == "job1"  # 1.0
