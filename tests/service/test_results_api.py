"""Typed results through the API: the OpenAPI schema documents each analysis kind's result (and
the generation statistics and best rule sets), and results stored before results were typed are
served unchanged, figures included.

The stored results are ``tests/worker/fixtures/stored_results.json`` (one of each kind, as the
release before typed results stored them).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

from service.app import create_app
from service.settings import ServiceSettings
from service.store import Store
from worker.analyses import AnalysisSpec

FIXTURE = Path(__file__).parent.parent / "worker" / "fixtures" / "stored_results.json"
STORED = json.loads(FIXTURE.read_text())["results"]
KINDS = {
    "stability_map": "StabilityMapResult",
    "step_sweep": "StepSweepResult",
    "ablation": "AblationResult",
    "trajectory": "TrajectoryResult",
}


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'api.db'}"))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def _schema(client: TestClient) -> dict[str, Any]:
    response = client.get("/openapi.json")
    assert response.status_code == 200
    return dict(response.json()["components"]["schemas"])


def test_the_schema_documents_the_result_of_each_kind(client: TestClient) -> None:
    schemas = _schema(client)
    result = schemas["AnalysisPublic"]["properties"]["result"]
    (union,) = [option for option in result["anyOf"] if "oneOf" in option]
    mapping = union["discriminator"]["mapping"]
    assert union["discriminator"]["propertyName"] == "kind"
    assert mapping == {kind: f"#/components/schemas/{name}" for kind, name in KINDS.items()}
    for entry in STORED:  # every field a stored result has is in its kind's schema, required
        schema = schemas[KINDS[entry["result"]["kind"]]]
        assert set(schema["properties"]) == set(entry["result"])
        assert set(schema["required"]) == set(entry["result"])
        assert schema["properties"]["kind"]["const"] == entry["result"]["kind"]
    run = schemas["TrajectoryRun"]["properties"]
    assert set(run) >= {"start", "apex_t", "alpha", "k", "path_x", "success", "thinned"}
    assert schemas["AblationVariant"]["properties"]["adapt"] == {
        "$ref": "#/components/schemas/Adapt"
    }


def test_the_schema_documents_generations_and_the_best_rule_set(client: TestClient) -> None:
    schemas = _schema(client)
    stats = ("best_genome", "best_success_rate", "median_mean_recovery")
    assert set(schemas["GenerationPublic"]["properties"]) >= {"generation", "attempt", *stats}
    best = schemas["BestPublic"]["properties"]
    assert set(best) >= {"job_id", "status", "genome", "rendering", "recovery_unit", "settings"}
    assert best["recovery_unit"]["enum"] == ["seconds", "episodes"]


def _stored(store: Store, entry: dict[str, Any]) -> str:
    """An analysis of ``entry``'s spec, finished with its stored result as it is: its id."""
    job, _ = store.create_job(AnalysisSpec.from_dict(entry["spec"]))
    claim = store.claim_next_job("stored-results", 60.0)
    assert claim is not None and claim.job.id == job.id
    store.finish(claim, entry["result"])
    return job.id


@pytest.mark.parametrize("entry", STORED, ids=[e["result"]["kind"] for e in STORED])
def test_a_result_stored_before_typed_results_is_served_unchanged(
    client: TestClient, entry: dict[str, Any]
) -> None:
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    analysis_id = _stored(store, entry)
    response = client.get(f"/v1/analyses/{analysis_id}")
    assert response.status_code == 200
    served = response.json()
    assert served["status"] == "succeeded" and served["kind"] == entry["result"]["kind"]
    assert served["result"] == entry["result"]
    assert json.dumps(served["result"]) == json.dumps(entry["result"])
    figure = client.get(f"/v1/analyses/{analysis_id}/plot.png")
    assert figure.status_code == 200 and figure.content[:8] == b"\x89PNG\r\n\x1a\n"
