"""The registry of job kinds: every kind has one handler in the store and one run in the job
worker; each kind's data is in its own table, the queue's ``jobs`` row holds none of it; a
payload of no kind is refused before anything is written."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from sqlalchemy import inspect, text

import sim
from service.jobworker import RUNS
from service.records import ANALYSIS_KINDS, EVOLUTION, JOB_KINDS
from service.store import Store
from service.store.kinds import REGISTRY, kind_of
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.settings import EvolutionSettings

QUEUE_COLUMNS = {"seq", "id", "kind", "payload", "name", "status", "priority", "attempts",
                 "worker_id", "lease_expires_at", "not_before", "cancel_requested", "error",
                 "created_at", "started_at", "finished_at", "updated_at"}  # fmt: skip


def test_every_kind_has_a_handler_and_a_run() -> None:
    assert tuple(kind.value for kind in AnalysisKind) == ANALYSIS_KINDS
    assert (EVOLUTION, *ANALYSIS_KINDS) == JOB_KINDS
    assert set(REGISTRY) == set(JOB_KINDS) == set(RUNS) and len(REGISTRY) == len(JOB_KINDS)
    for kind in AnalysisKind:
        assert kind_of(AnalysisSpec(kind, **_options(kind))) == kind.value
    assert kind_of(EvolutionSettings()) == EVOLUTION
    with pytest.raises(ValueError, match="no job kind runs a Grid"):
        kind_of(sim.Grid())  # type: ignore[arg-type]


def _options(kind: AnalysisKind) -> dict[str, Any]:
    if kind == AnalysisKind.STEP_SWEEP:
        return {"step_heights": (0.1,)}
    if kind == AnalysisKind.TRAJECTORY:
        return {"starts": ((70.0, 20_000.0),)}
    return {}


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
        assert {c["name"] for c in inspect(connection).get_columns("jobs")} == QUEUE_COLUMNS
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
