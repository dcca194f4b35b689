"""A RayEvaluator that starts its own 1-CPU Ray gives the local results, and stops its Ray."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from worker.evaluators import CachingEvaluator, LocalEvaluator, RayEvaluator
from worker.ga import evolve
from worker.settings import EvolutionSettings

ray = pytest.importorskip("ray")

SettingsFactory = Callable[..., EvolutionSettings]


def test_own_one_cpu_cluster_gives_local_results(
    small_settings: SettingsFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    if ray.is_initialized():
        ray.shutdown()
    settings = small_settings()
    local = evolve(settings, CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid)))
    with RayEvaluator(settings.problem(), settings.grid, num_cpus=1) as evaluator:
        assert ray.is_initialized()
        assert evaluator.cluster_cpus() == 1
        remote = evolve(settings, CachingEvaluator(evaluator))
        assert len(evaluator.last_node_ids) == 1  # 1 CPU × 1 chunk per CPU
    assert not ray.is_initialized()
    assert remote.to_json() == local.to_json()
