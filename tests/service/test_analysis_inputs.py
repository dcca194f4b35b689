"""``POST /v1/analyses`` and ``slipevo analyze`` (here) share one request → spec conversion
(:meth:`AnalysisCreate.to_spec`): the same inputs are accepted or refused by both, and an
accepted one becomes the same spec; an analysis of a job's best rule set runs under the job's
own settings (adapt, body and rules as well as mode, grid and scenario)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import typer
from fastapi.testclient import TestClient
from subprocesses import upgraded

import sim
from clients.cli.analyze import local_spec
from service.app import create_app
from service.jobworker import JobWorker, best_map_spec
from service.settings import ServiceSettings
from service.store import Store
from worker.analyses import AnalysisSpec
from worker.settings import EvolutionSettings

GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
GRID = {
    "angles": {"min": 60, "max": 80, "count": 3},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
}
BASE = {"genome": GENOME, "mode": "online", "grid": GRID, "scenario": {"t_max": 3}}
SWEEP = {**BASE, "kind": "step_sweep"}
TRAJECTORY = {**BASE, "kind": "trajectory"}
#: name → (request, accepted by both?)
INPUTS: dict[str, tuple[dict[str, Any], bool]] = {
    "a map": ({**BASE, "kind": "stability_map"}, True),
    "the non-adapting model": (
        {**SWEEP, "genome": None, "non_adapting": True, "step_heights": [-0.5]},
        True,
    ),
    "a sweep at ±100 m": ({**SWEEP, "step_heights": [-100, 100]}, True),
    "a step beyond 100 m": ({**SWEEP, "step_heights": [0, 100.5]}, False),
    "a step below -100 m": ({**SWEEP, "step_heights": [-101]}, False),
    "no step heights": (SWEEP, False),
    "too many step heights": ({**SWEEP, "step_heights": [0.0] * 41}, False),
    "a start at 90°": ({**TRAJECTORY, "starts": [[90, 20_000]]}, True),
    "a start beyond 90°": ({**TRAJECTORY, "starts": [[95, 20_000]]}, False),
    "a start at 0 N/m": ({**TRAJECTORY, "starts": [[70, 0]]}, False),
    "starts for a map": ({**BASE, "kind": "stability_map", "starts": [[70, 2e4]]}, False),
    "dt below 1e-5 s": ({**BASE, "kind": "ablation", "scenario": {"dt": 1e-6}}, False),
    "t_max beyond 1000 s": ({**BASE, "kind": "ablation", "scenario": {"t_max": 1001}}, False),
    "an axis of 201": (
        {**BASE, "kind": "ablation", "grid": {"angles": {"count": 201}}},
        False,
    ),
    "a reversed axis": (
        {**BASE, "kind": "ablation", "grid": {"angles": {"min": 80, "max": 60}}},
        False,
    ),
    "a gene out of range": (
        {**BASE, "kind": "ablation", "genome": [*GENOME[:3], 1.5, *GENOME[4:]]},
        False,
    ),
    "no mode": ({"kind": "ablation", "genome": GENOME}, False),
    "an unknown field": ({**BASE, "kind": "ablation", "colour": "red"}, False),
}


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    database = tmp_path_factory.mktemp("inputs") / "api.db"
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{database}"))
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.mark.parametrize("name", list(INPUTS))
def test_the_service_and_analyze_here_accept_the_same_inputs(client: TestClient, name: str) -> None:
    request, accepted = INPUTS[name]
    request = {k: v for k, v in request.items() if v is not None}
    answer = client.post("/v1/analyses", json=request)
    try:
        spec: AnalysisSpec | None = local_spec(request)
    except typer.BadParameter:
        spec = None
    assert (answer.status_code == 201) is accepted, answer.text
    assert (spec is not None) is accepted
    if spec is not None:
        assert answer.json()["spec"] == spec.to_dict()
    else:
        assert answer.status_code == 422


def test_an_analysis_of_a_job_runs_under_the_jobs_own_settings(sqlite_client: TestClient) -> None:
    """The job's final map (stored by its worker) and an analysis of its best rule set both
    run with the job's adapt, body and rules: offline, the recovery of a failed start is the
    job's max_episodes (7), not SPEC's 100."""
    client = sqlite_client
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    settings = EvolutionSettings(
        mode="offline",
        generations=1,
        population=4,
        grid=sim.Grid(sim.Axis(60, 80, 2), sim.Axis(1e4, 4e4, 2)),
        scenario=sim.Scenario(t_max=3),
        adapt="angle",
        body=sim.Body(mass=70),
        rules=sim.Rules(max_episodes=7, gain_angle=50),
    )
    job, _ = store.create_job(settings)
    JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)
    done = client.get(f"/v1/jobs/{job.id}").json()
    assert done["status"] == "succeeded", done
    final_map = store.get_job(job.id).result
    assert final_map is not None and final_map["recovery_cap"] == 7.0

    answer = client.post("/v1/analyses", json={"kind": "stability_map", "job_id": job.id})
    assert answer.status_code == 201, answer.text
    spec = AnalysisSpec.from_dict(answer.json()["spec"])
    assert (spec.adapt, spec.body, spec.rules) == (settings.adapt, settings.body, settings.rules)
    assert (spec.mode, spec.grid, spec.scenario) == (
        settings.mode,
        settings.grid,
        settings.scenario,
    )
    best = best_map_spec(settings, np.array(spec.genome))
    assert best == spec
