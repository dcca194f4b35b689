"""The registry of job kinds: every registered kind has all its parts (a payload type, a store
handler, a work budget, a run of the job worker; an analysis kind also its module, result model,
run, batches and options, and its options' rules in the request's schema), a name that
fits the ``jobs.kind`` column, and its data in its own table (the queue's ``jobs`` row holds
none of it); a payload of no kind is refused before anything is written."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import fields, replace
from typing import Any, Literal, get_args

import pytest
from service_helpers import FakeEvaluator
from sqlalchemy import inspect, text

import sim
from service.jobworker import RUNS
from service.models import JobRow
from service.records import ANALYSIS_KINDS, EVOLUTION
from service.schemas.analyses import CROSS_FIELD_RULES, OPTIONS, AnalysisCreate
from service.store import KINDS, Store
from service.store.kinds import NAME_LENGTH, JobKind, Kinds, KindTable, Run
from worker.analyses import ANALYSES, AnalysisKind, AnalysisResult, AnalysisSpec
from worker.budget import Budget, analysis_budget
from worker.ga import initial_state, step
from worker.settings import EvolutionSettings

QUEUE_COLUMNS = {"seq", "id", "kind", "payload", "name", "status", "priority", "attempts",
                 "worker_id", "lease_expires_at", "not_before", "cancel_requested", "error",
                 "created_at", "started_at", "finished_at", "updated_at"}  # fmt: skip
#: Which study made a job, and its variant: of every kind's job alike (the queue never reads them).
STUDY_COLUMNS = {"study_id", "variant", "variant_index"}
#: Who submitted a job (its token's name): of every kind's job alike, read by no part of the queue.
SUBMITTER_COLUMNS = {"submitted_by"}
#: A value of each analysis option (``Analysis.options``) for the examples of its kind.
OPTION_EXAMPLES: dict[str, Any] = {"step_heights": (0.1,), "starts": ((70.0, 20_000.0),)}
SMALL = sim.Grid(sim.Axis(60, 80, 2), sim.Axis(10_000, 40_000, 3))


def example(kind: JobKind[Any]) -> Any:
    """A payload of ``kind``: its payload type's defaults (an analysis: of its kind, with an
    example of each of its options)."""
    if kind.payload is AnalysisSpec:
        analysis = ANALYSES[AnalysisKind(kind.name)]
        options = {option: OPTION_EXAMPLES[option] for option in analysis.options}
        return AnalysisSpec(analysis.kind, grid=SMALL, **options)
    return kind.payload()


def test_every_job_kind_has_all_its_parts() -> None:
    assert list(KINDS) == [EVOLUTION, *ANALYSIS_KINDS] and Store.kinds is KINDS
    assert set(RUNS) == set(Run)
    for name, kind in KINDS.items():
        assert kind.name == name and 1 <= len(name) <= NAME_LENGTH
        assert isinstance(kind.table, KindTable) and kind.run in RUNS
        payload = example(kind)
        assert type(payload) is kind.payload and KINDS.of(payload) is kind
        assert kind.load(payload.to_dict()) == payload
        budget = kind.budget(payload)
        assert isinstance(budget, Budget) and budget.lanes > 0 and budget.lane_steps > 0
        assert kind.budget_of(payload.to_dict()) == budget
    with pytest.raises(ValueError, match="no job kind runs a Grid"):
        KINDS.of(sim.Grid())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no job kind 'nonesuch'"):
        KINDS.named("nonesuch")


def test_every_analysis_kind_has_all_its_parts() -> None:
    """Each analysis kind's result model is in the results' union (with its own ``kind``), its
    options are fields of the spec (refused by the other kinds; every field that is empty by
    default is one kind's option) and its batches are its budget; tests/worker/test_plots.py
    draws each kind's figure."""
    assert list(ANALYSES) == list(AnalysisKind)
    (union, *_) = get_args(AnalysisResult)
    assert {analysis.result for analysis in ANALYSES.values()} == set(get_args(union))
    # the spec's fields that are empty by default are the kinds' options, each of one kind
    options = [option for analysis in ANALYSES.values() for option in analysis.options]
    empty = {f.name for f in fields(AnalysisSpec) if f.default == ()}
    assert sorted(options) == sorted(empty) and set(options) <= set(OPTION_EXAMPLES)
    for kind, analysis in ANALYSES.items():
        assert analysis.kind == kind
        assert analysis.result.model_fields["kind"].annotation == Literal[kind.value]
        assert callable(analysis.run)
        spec = example(KINDS[kind.value])
        batches = analysis.batches(spec)
        assert batches and all(lanes > 0 for lanes in batches)
        assert analysis_budget(spec).lanes == sum(batches)
        for other in ANALYSES.values():
            for option in set(other.options) - set(analysis.options):
                with pytest.raises(ValueError, match=f"{option} is an option of {other.kind}"):
                    replace(spec, **{option: OPTION_EXAMPLES[option]})


def test_each_analysis_kind_is_one_module() -> None:
    """An analysis kind's parts are all declared in its own module, ``worker.analyses.NAME``,
    whose ``ANALYSIS`` is its registered descriptor (the spec options it takes are declared
    beside the spec's fields, :data:`worker.analyses.spec.OPTIONS`)."""
    for kind, analysis in ANALYSES.items():
        module = sys.modules[f"worker.analyses.{kind.value}"]
        assert module.ANALYSIS is analysis
        parts = (analysis.result, analysis.run, analysis.batches)
        assert {part.__module__ for part in parts} == {module.__name__}


def test_the_requests_option_rules_follow_the_analysis_options() -> None:
    """Each kind's options are fields of the request, required with that kind and refused with
    every other one, by the validator and in the OpenAPI rules."""
    owners = {option: a.kind for a in ANALYSES.values() for option in a.options}
    stated = {rule["then"]["required"][0]: rule["if"]["properties"]["kind"]["const"]
              for rule in CROSS_FIELD_RULES["allOf"] if "if" in rule}  # fmt: skip
    assert stated == {option: kind.value for option, kind in owners.items()} and owners == OPTIONS
    wire = {"step_heights": [0.1], "starts": [[70.0, 20_000.0]]}
    assert set(owners) == set(wire) and set(owners) <= set(AnalysisCreate.model_fields)
    for kind in ANALYSES:
        request = {"kind": kind.value, "non_adapting": True, "mode": "online"}
        own = {option: wire[option] for option in owners if owners[option] == kind}
        spec = AnalysisCreate.model_validate({**request, **own}).to_spec()
        assert {o: getattr(spec, o) for o in owners} == {
            o: OPTION_EXAMPLES[o] if o in own else () for o in owners
        }
        for option in own:
            with pytest.raises(ValueError, match=f"{option} is required for {kind} and only"):
                AnalysisCreate.model_validate(request)
        for option in set(owners) - set(own):
            with pytest.raises(ValueError, match=f"{option} is required for {owners[option]}"):
                AnalysisCreate.model_validate({**request, **own, option: wire[option]})


def test_a_name_longer_than_the_kind_column_is_refused() -> None:
    column = inspect(JobRow).columns["kind"]
    assert column.type.length == NAME_LENGTH  # type: ignore[attr-defined]
    evolution = KINDS[EVOLUTION]

    def named(name: str) -> JobKind[Any]:
        return JobKind(name, evolution.payload, evolution.table, evolution.budget, evolution.run)

    assert list(Kinds(named("k" * NAME_LENGTH))) == ["k" * NAME_LENGTH]
    for name in ("k" * (NAME_LENGTH + 1), ""):
        with pytest.raises(ValueError, match=f"1 to {NAME_LENGTH} characters"):
            Kinds(named(name))
    with pytest.raises(ValueError, match="registered twice"):
        Kinds(named("twice"), named("twice"))


def test_each_kind_keeps_its_data_in_its_own_table(
    store: Store, small_settings: Callable[..., EvolutionSettings]
) -> None:
    evolution = store.create_job(small_settings(mode="offline"))[0]
    analysis = store.create_job(
        AnalysisSpec(AnalysisKind.ABLATION, genome=(0, 1, 0, 0.9, 0.4, 0, 1, 1, 0.04, 0.7))
    )[0]
    with pytest.raises(ValueError):
        store.create_job(sim.Grid())  # type: ignore[arg-type]
    with store.engine.connect() as connection:
        columns = {c["name"] for c in inspect(connection).get_columns("jobs")}
        assert columns == QUEUE_COLUMNS | STUDY_COLUMNS | SUBMITTER_COLUMNS
        jobs = connection.execute(text("SELECT id, kind FROM jobs ORDER BY seq")).all()
        evolutions = connection.execute(text("SELECT job_id, mode, criterion FROM evolutions"))
        analyses = connection.execute(text("SELECT job_id, mode, result FROM analyses"))
        assert [tuple(r) for r in jobs] == [(evolution.id, "evolution"), (analysis.id, "ablation")]
        assert [tuple(r) for r in evolutions] == [(evolution.id, "offline", "success_rate")]
        assert [tuple(r) for r in analyses] == [(analysis.id, "online", None)]
    assert [j.id for j in store.list_jobs(mode="offline")[0]] == [evolution.id]
    assert [j.id for j in store.list_jobs(mode="online")[0]] == [analysis.id]
    assert store.get_job(analysis.id).generations_total == 1
    assert store.get_job(evolution.id).generations_total == 3


def test_a_jobs_version_follows_its_kinds_progress(
    store: Store, small_settings: Callable[..., EvolutionSettings]
) -> None:
    """The version's progress is read from each kind's own table: an evolution's generations
    done, an analysis's one step once its result is stored."""
    settings = small_settings(generations=2)
    evolution = store.create_job(settings, priority=1)[0]
    analysis = store.create_job(AnalysisSpec(AnalysisKind.STABILITY_MAP))[0]
    assert store.job_version(evolution.id).generations_done == 0
    assert store.job_version(analysis.id).generations_done == 0
    claim = store.claim_next_job("w", 60)
    assert claim is not None and claim.job.id == evolution.id
    state = initial_state(settings)
    for done in (1, 2):
        state = step(state, settings, FakeEvaluator())
        store.record_generation(claim, settings, state, 60)
        assert store.job_version(evolution.id).generations_done == done
    claim = store.claim_next_job("w", 60)
    assert claim is not None and claim.job.id == analysis.id
    store.finish(claim, {"kind": "stability_map"})
    assert store.job_version(analysis.id).generations_done == 1
    assert store.job_version(evolution.id).kind == EVOLUTION
