"""Every model setting a job may override (adapt, body, rules) goes through the API, the store,
the worker's evaluation, a resume and the stability map the worker stores: each figure is
checked against ``sim.evaluate`` (and ``evolve``) under the same settings, built here from the
request's values rather than read back from the service; and a value outside a setting's
meaningful range is a 422 naming the field and the reason."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from small import TINY_GRID

import sim
from service.jobworker import JobWorker
from service.records import AttemptOutcome
from service.settings import ServiceSettings
from service.store import Store
from sim.settings import settings_of
from worker.evaluators import Evaluator
from worker.fitness import Fitness
from worker.ga import evolve
from worker.run import Workers, evaluator_for
from worker.runners import Check
from worker.settings import EvolutionSettings

GRID = {
    "angles": {"min": 60, "max": 80, "count": 3},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
}
BODY = {"mass": 60, "leg_length": 0.95, "start_speed": 4.5}
RULES = {"fixed_step_angle": 4, "gain_angle": 80, "threshold": 0.02, "max_episodes": 6}
JOB = {
    "mode": "offline",
    "criterion": "success_rate",
    "generations": 4,
    "population": 4,
    "seed": 3,
    "grid": GRID,
    "scenario": {"t_max": 3},
    "adapt": "angle",
    "body": BODY,
    "rules": RULES,
}
#: The job's settings, built from the request's values (not the service's reading of them).
SETTINGS = EvolutionSettings(
    mode=sim.Mode.OFFLINE,
    generations=4,
    population=4,
    seed=3,
    grid=TINY_GRID,
    scenario=sim.Scenario(t_max=3),
    adapt=sim.Adapt.ANGLE,
    body=sim.Body(**BODY),
    rules=sim.Rules(**RULES),
)
SERVICE = ServiceSettings(lease_seconds=30, heartbeat_seconds=0.05, poll_seconds=0.01)
GENOME = [1, 1, 0, 0.8, 0.3, 1, 1, 1, 0.7, 0.1]


def _evaluate(genome: list[float] | None, settings: EvolutionSettings) -> sim.Evaluation:
    adapt = sim.Adapt.NONE if genome is None else settings.adapt
    return sim.evaluate(
        None if genome is None else np.array(genome),
        settings.mode,
        grid=settings.grid,
        scenario=settings.scenario,
        adapt=adapt,
        body=settings.body,
        rules=settings.rules,
    )


class _Stopping:
    """The real evaluator, that sets ``worker.stop`` after its ``after``-th evaluation."""

    def __init__(self, inner: Evaluator, worker: JobWorker, after: int) -> None:
        self.inner, self.worker, self.after, self.calls = inner, worker, after, 0

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        self.calls += 1
        if self.calls == self.after:
            self.worker.stop.set()
        return self.inner.evaluate(genomes)


def _stopping_after(worker: JobWorker, after: int) -> Any:
    @contextmanager
    def factory(settings: EvolutionSettings, workers: Workers, check: Check) -> Iterator[Evaluator]:
        # Not checked within a generation: the stop falls between two generations.
        with evaluator_for(settings, workers) as inner:
            yield _Stopping(inner, worker, after)

    return factory


def test_the_settings_go_through_the_api_the_worker_a_resume_and_the_stored_map(
    sqlite_client: TestClient,
) -> None:
    client = sqlite_client
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    created = client.post("/v1/jobs", json=JOB)
    assert created.status_code == 201, created.text
    job_id = created.json()["id"]
    shown = client.get(f"/v1/jobs/{job_id}").json()["settings"]
    assert shown["adapt"] == "angle"
    assert shown["body"] == {**sim.Body().__dict__, **BODY}
    assert shown["rules"] == {**sim.Rules().__dict__, **RULES}

    first = JobWorker(store, SERVICE, worker_id="first", workers="local")
    first.evaluators = _stopping_after(first, 2)
    first.run()  # stops after generation 2: the job goes back to the queue at its checkpoint
    assert store.get_job(job_id).generations_done == 2
    JobWorker(store, SERVICE, worker_id="second", workers="local").run(until_idle=True)
    done = store.get_job(job_id)
    assert [a.outcome for a in done.attempts] == [
        AttemptOutcome.RELEASED,
        AttemptOutcome.SUCCEEDED,
    ]
    with evaluator_for(SETTINGS, "local") as evaluator:
        uninterrupted = evolve(SETTINGS, evaluator)
    assert store.latest_checkpoint(job_id) == uninterrupted

    best = client.get(f"/v1/jobs/{job_id}/best").json()
    assert best["settings"] == SETTINGS.to_dict()
    rule = _evaluate(best["genome"], SETTINGS)
    assert best["success_rate"] == pytest.approx(float(rule.success_rate[0]))
    assert best["mean_recovery"] == pytest.approx(float(rule.mean_recovery[0]))
    spec_defaults = EvolutionSettings(mode=SETTINGS.mode, grid=SETTINGS.grid,
                                      scenario=SETTINGS.scenario)  # fmt: skip
    other = _evaluate(best["genome"], spec_defaults)
    assert other.recovery.tolist() != rule.recovery.tolist()  # the settings make a difference

    stored = done.result
    assert stored is not None and stored["kind"] == "stability_map"
    assert stored["genome"] == best["genome"]
    assert stored["success"] == rule.success[0].tolist()
    assert stored["recovery"] == rule.recovery[0].tolist()
    assert stored["final_alpha"] == rule.alpha[0].tolist()
    assert stored["final_k"] == rule.k[0].tolist()
    baseline = _evaluate(None, SETTINGS)
    assert stored["baseline_success"] == baseline.success[0].tolist()
    assert stored["baseline_mean_recovery"] == pytest.approx(float(baseline.mean_recovery[0]))

    # an analysis of the job's best rule set: the job's settings, but those the request gives
    # (each given one whole, as grid and scenario: its fields not given are SPEC's)
    override = {"kind": "ablation", "job_id": job_id, "body": {"mass": 90}, "adapt": "both"}
    answer = client.post("/v1/analyses", json=override)
    assert answer.status_code == 201, answer.text
    spec = answer.json()["spec"]
    assert spec["body"] == {**sim.Body().__dict__, "mass": 90.0}
    assert spec["adapt"] == "both" and spec["rules"] == SETTINGS.to_dict()["rules"]


def test_an_analysis_takes_adapt_body_and_rules(sqlite_client: TestClient) -> None:
    """Given, they rule (also over a job's own); not given, they are SPEC's."""
    client = sqlite_client
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    request = {"kind": "stability_map", "genome": GENOME, "mode": "offline", "grid": GRID,
               "scenario": {"t_max": 3}, "adapt": "angle", "body": BODY,
               "rules": RULES}  # fmt: skip
    answer = client.post("/v1/analyses", json=request)
    assert answer.status_code == 201, answer.text
    spec = answer.json()["spec"]
    assert (spec["adapt"], spec["body"], spec["rules"]) == (
        "angle",
        SETTINGS.to_dict()["body"],
        SETTINGS.to_dict()["rules"],
    )
    plain = {k: v for k, v in request.items() if k not in ("adapt", "body", "rules")}
    defaults = client.post("/v1/analyses", json=plain).json()["spec"]
    assert (defaults["adapt"], defaults["body"], defaults["rules"]) == (
        "both",
        EvolutionSettings().to_dict()["body"],
        EvolutionSettings().to_dict()["rules"],
    )
    JobWorker(store, SERVICE, workers="local").run(until_idle=True)
    result = client.get(f"/v1/analyses/{answer.json()['id']}").json()["result"]
    rule = _evaluate(GENOME, SETTINGS)
    assert result["success"] == rule.success[0].tolist()
    assert result["recovery"] == rule.recovery[0].tolist()
    assert result["recovery_cap"] == RULES["max_episodes"]


@pytest.mark.parametrize(
    ("path", "value", "reason"),
    [
        (("body", "mass"), 0, "greater than or equal to 0.1"),
        (("body", "mass"), -80, "greater than or equal to 0.1"),
        (("body", "leg_length"), 0, "greater than or equal to 0.01"),
        (("body", "gravity"), 0, "greater than or equal to 0.000000001"),  # sim.settings.SMALLEST
        (
            ("body", "gravity"),
            -9.81,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (
            ("body", "start_speed"),
            0,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (("body", "start_height"), 101, "less than or equal to 100"),
        (("body", "gravity"), "9.81", "valid number"),
        (("body", "weight"), 80, "Extra inputs"),
        (
            ("rules", "fixed_step_angle"),
            0,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (("rules", "fixed_step_angle"), 91, "less than or equal to 90"),
        (
            ("rules", "fixed_step_stiffness"),
            -5000,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (
            ("rules", "gain_angle"),
            0,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (
            ("rules", "gain_stiffness"),
            -1,
            "greater than or equal to 0.000000001",
        ),  # sim.settings.SMALLEST
        (("rules", "threshold"), -0.01, "greater than or equal to 0"),
        (("rules", "threshold"), 1, "less than 1"),
        (("rules", "max_episodes"), 0, "greater than or equal to 1"),
        (("rules", "max_episodes"), 2.5, "valid integer"),
        (("rules", "max_episodes"), 1001, "less than or equal to 1000"),
        (("adapt",), "legs", "'both', 'angle', 'stiffness' or 'none'"),
    ],
)
def test_a_meaningless_setting_is_a_422_naming_the_field(
    sqlite_client: TestClient, path: tuple[str, ...], value: Any, reason: str
) -> None:
    job: dict[str, Any] = {"mode": "online", "criterion": "success_rate", "generations": 1}
    analysis: dict[str, Any] = {"kind": "stability_map", "genome": GENOME, "mode": "online"}
    setting = {path[0]: value} if len(path) == 1 else {path[0]: {path[1]: value}}
    for route, request in (("/v1/jobs", job), ("/v1/analyses", analysis)):
        answer = sqlite_client.post(route, json={**request, **setting})
        assert answer.status_code == 422, (route, answer.text)
        (error,) = answer.json()["detail"]
        assert tuple(error["loc"]) == ("body", *path), (route, error)
        assert reason in error["msg"], (route, error)
    assert sqlite_client.get("/v1/jobs").json()["count"] == 0


def test_the_openapi_schema_states_the_body_and_rules_bounds(sqlite_client: TestClient) -> None:
    """JobCreate and AnalysisCreate carry BodyIn and RulesIn, with each setting's unit and the
    bounds a request accepts (the declarations', :mod:`sim.params`)."""
    schemas = sqlite_client.get("/openapi.json").json()["components"]["schemas"]
    for cls, name in ((sim.Body, "BodyIn"), (sim.Rules, "RulesIn")):
        properties = schemas[name]["properties"]
        assert set(properties) == set(settings_of(cls))
        for field, (_, setting) in settings_of(cls).items():
            bounds, shown = setting.request, properties[field]
            assert shown.get("minimum") == bounds.ge and shown.get("maximum") == bounds.le, field
            assert shown.get("exclusiveMinimum") == bounds.gt, field
            assert shown.get("exclusiveMaximum") == bounds.lt, field
            assert shown["default"] == getattr(cls(), field), field
            assert setting.unit in shown["description"], field
    assert schemas["BodyIn"]["properties"]["mass"]["description"].endswith("kg, in [0.1, 10000]")
    for request in ("JobCreate", "AnalysisCreate"):
        properties = schemas[request]["properties"]
        assert "body" in properties and "rules" in properties and "adapt" in properties, request
