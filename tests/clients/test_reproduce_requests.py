"""The reproduction's work as service requests: a job per GA run, one study of them all, an
analysis per analysis spec — each one the service's schema turns back into the same settings."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest
from small import TINY_GRID

import sim
from clients.reproduce import full_config, quick_config
from clients.reproduce.experiments import PAPER_START, run_specs
from clients.reproduce.requests import (
    analysis_request,
    expand,
    fingerprint,
    job_request,
    study_request,
)
from clients.reproduce.robustness import rough_specs
from service.api.studies import limits
from service.auth import OPEN
from service.schemas.analyses import AnalysisCreate
from service.schemas.jobs import JobCreate
from service.schemas.studies import StudyCreate
from service.settings import ServiceSettings
from service.studies import expand as expand_study
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.settings import EvolutionSettings

#: A service's default limits (the paper's protocol fits them), for a token without quotas.
LIMITS = limits(ServiceSettings(), OPEN)
GENOME = (1.0, 0.0, 1.0, 0.5, 0.2, 0.0, 1.0, 0.0, 0.4, 0.3)


@pytest.mark.parametrize("config", [quick_config(), quick_config(2), full_config()])
def test_the_protocol_is_one_study_of_two_factorials(config: Any) -> None:
    specs = run_specs(config) + rough_specs(config)
    study = study_request("protocol", [spec.settings for spec in specs])
    served = expand_study(StudyCreate.model_validate(study), LIMITS)  # the service's expansion
    assert [v.settings for v in served] == [spec.settings for spec in specs]
    flat, rough = study["vary"]
    assert flat["mode"] == ["offline", "online"]
    assert flat["criterion"] == ["success_rate", "recovery_time"]
    assert rough["scenario.step_heights"] == [list(config.terrain)]
    assert rough["mode"] == ["online"] and rough["criterion"] == ["success_rate"]
    seeds = list(config.seeds)
    assert (flat.get("seed", seeds), rough.get("seed", seeds)) == (seeds, seeds)
    # the variants, by hand: the base with each object's values, the first key slowest
    base = study["base"]
    made = []
    for factorial in study["vary"]:
        for mode in factorial["mode"]:
            for criterion in factorial["criterion"]:
                for seed in factorial.get("seed", [base["seed"]]):
                    request = {**base, "mode": mode, "criterion": criterion, "seed": seed}
                    if "scenario.step_heights" in factorial:
                        (heights,) = factorial["scenario.step_heights"]
                        request["scenario"] = {**base.get("scenario", {}), "step_heights": heights}
                    made.append(JobCreate.model_validate(request).to_settings())
    assert made == [spec.settings for spec in specs]
    assert expand(study) == [job_request(spec.settings) for spec in specs]


def test_runs_that_are_no_factorial_are_one_object_each() -> None:
    base = EvolutionSettings(mode="online", criterion="success_rate", generations=2, seed=1)
    runs = [base, replace(base, seed=2, population=10), replace(base, seed=3)]
    study = study_request("odd", runs)
    assert study["vary"] == [{"seed": [1]}, {"seed": [2], "population": [10]}, {"seed": [3]}]
    assert [JobCreate.model_validate(r).to_settings() for r in expand(study)] == runs


def test_a_job_request_leaves_the_defaults_out_and_gives_the_settings_back() -> None:
    settings = EvolutionSettings(
        mode="online", criterion="success_rate", generations=3, grid=TINY_GRID,
        scenario=sim.Scenario(t_max=3.0, step_heights=(0.0, -0.5), step_time=1.5),
    )  # fmt: skip
    request = job_request(settings)
    assert request["scenario"] == {"t_max": 3.0, "step_heights": [0.0, -0.5], "step_time": 1.5}
    assert "body" not in request and "rules" not in request
    assert JobCreate.model_validate(request).to_settings() == settings
    with pytest.raises(ValueError, match="shortcut"):
        job_request(replace(settings, scenario=replace(settings.scenario, shortcut=False)))


@pytest.mark.parametrize(
    "spec",
    [
        AnalysisSpec(kind=AnalysisKind.STABILITY_MAP, mode=sim.Mode.OFFLINE, grid=TINY_GRID),
        AnalysisSpec(kind=AnalysisKind.STABILITY_MAP, genome=GENOME, grid=TINY_GRID),
        AnalysisSpec(kind=AnalysisKind.ABLATION, genome=GENOME, scenario=sim.Scenario(t_max=3)),
        AnalysisSpec(
            kind=AnalysisKind.TRAJECTORY,
            genome=GENOME,
            starts=(PAPER_START,),
            scenario=sim.Scenario(t_max=3.0, step_height=-2.5, step_time=1.5),
        ),
        AnalysisSpec(kind=AnalysisKind.STEP_SWEEP, genome=GENOME, step_heights=(-0.5, 0.3)),
    ],
)
def test_an_analysis_request_is_the_spec(spec: AnalysisSpec) -> None:
    request = analysis_request(spec)
    assert AnalysisCreate.model_validate(request).to_spec() == spec
    assert ("non_adapting" in request) == (spec.genome is None)


def test_the_fingerprint_is_of_the_content() -> None:
    a = {"name": "x", "vary": [{"seed": [1, 2]}], "base": {"mode": "online"}}
    b = {"base": {"mode": "online"}, "vary": [{"seed": [1, 2]}], "name": "x"}
    assert fingerprint(a) == fingerprint(b) != fingerprint({**a, "name": "y"})
