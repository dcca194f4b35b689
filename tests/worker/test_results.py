"""worker.results: results stored before they were typed parse into their models and dump back
to the same JSON, bit for bit; today's analyses compute exactly those results; the figures draw
from them; generation statistics and best rule sets keep their JSON form.

``fixtures/stored_results.json`` holds one result of each kind as the release before typed
results computed and stored them (``fixtures/make_stored_results.py`` wrote it).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from worker import plots
from worker.analyses import AnalysisKind, AnalysisSpec, analysis_result, run_analysis
from worker.analyses.ablation import AblationResult
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.step_sweep import StepSweepResult
from worker.analyses.trajectory import TrajectoryResult
from worker.fitness import Fitness
from worker.results import GenerationStats
from worker.runners import LocalRunner

STORED = json.loads((Path(__file__).parent / "fixtures" / "stored_results.json").read_text())
BY_KIND = {entry["result"]["kind"]: entry for entry in STORED["results"]}
MODELS = {
    AnalysisKind.STABILITY_MAP: StabilityMapResult,
    AnalysisKind.STEP_SWEEP: StepSweepResult,
    AnalysisKind.ABLATION: AblationResult,
    AnalysisKind.TRAJECTORY: TrajectoryResult,
}


def same(a: Any, b: Any, where: str = "") -> None:
    """``a`` and ``b`` are the same JSON: the same keys in the same order, the same lists, bools
    as bools, and every number the same float bit for bit (an integral float may be written as
    an integer, as JSON does not tell them apart)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for key in a:
            same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, bool) or a is None or isinstance(a, str):
        assert type(a) is type(b) and a == b, where
    else:
        assert not isinstance(b, bool) and isinstance(b, int | float), where
        assert float(a).hex() == float(b).hex(), (where, a, b)


def test_the_fixture_has_every_kind() -> None:
    assert set(BY_KIND) == set(AnalysisKind)


@pytest.mark.parametrize("kind", list(AnalysisKind))
def test_a_stored_result_parses_into_its_model_and_round_trips(kind: AnalysisKind) -> None:
    stored = BY_KIND[kind]["result"]
    typed = analysis_result(stored)
    assert type(typed) is MODELS[kind] and typed.kind == kind
    same(stored, typed.model_dump(mode="json"))
    same(stored, json.loads(typed.model_dump_json()))
    assert analysis_result(json.loads(typed.model_dump_json())) == typed


@pytest.mark.parametrize("kind", list(AnalysisKind))
def test_todays_analysis_computes_the_stored_result_bit_for_bit(kind: AnalysisKind) -> None:
    entry = BY_KIND[kind]
    result = run_analysis(AnalysisSpec.from_dict(entry["spec"]), LocalRunner())
    assert type(result) is MODELS[kind]
    same(entry["result"], result.model_dump(mode="json"))


@pytest.mark.parametrize("kind", list(AnalysisKind))
def test_a_stored_result_is_drawn(kind: AnalysisKind) -> None:
    png = plots.analysis_plot(analysis_result(BY_KIND[kind]["result"]))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_a_result_of_another_shape_is_refused() -> None:
    stored = BY_KIND[AnalysisKind.STABILITY_MAP]["result"]
    with pytest.raises(ValueError, match="success"):
        analysis_result({k: v for k, v in stored.items() if k != "success"})
    with pytest.raises(ValueError, match="variants"):  # the kind decides the fields
        analysis_result(stored | {"kind": "ablation"})
    with pytest.raises(ValueError, match="histogram"):
        analysis_result(stored | {"kind": "histogram"})


def test_generation_stats_keep_their_json_and_check_the_genome() -> None:
    genomes = np.linspace(0.0, 1.0, 30).reshape(3, 10)
    fitness = Fitness(np.array([10.0, 50.0, 30.0]), np.array([9.0, 4.0, 7.5]))
    stats = GenerationStats.of(2, genomes, fitness, best=1)
    data = stats.to_dict()
    assert list(data) == [
        "generation", "best_genome", "best_success_rate", "best_mean_recovery",
        "mean_success_rate", "median_success_rate", "mean_mean_recovery", "median_mean_recovery",
    ]  # fmt: skip
    assert data["best_genome"] == genomes[1].tolist() and data["best_success_rate"] == 50.0
    assert data["mean_success_rate"] == 30.0 and data["median_mean_recovery"] == 7.5
    assert GenerationStats.from_dict(json.loads(json.dumps(data))) == stats
    with pytest.raises(ValueError, match="best_genome"):
        GenerationStats.from_dict(data | {"best_genome": [0.5] * 9})
