"""Every response schema of ``/openapi.json`` is typed: no free-form object (``dict[str, Any]``)
or untyped value but the validation error's own ``ctx``; the settings of a job, a best rule set
and an analysis, and the defaults' job, document the fields of their one declaration; a stored
record is served as it was stored (its fields left out stay left out)."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

import sim
from service.schemas.stored import AnalysisSpecPublic, EvolutionSettingsPublic
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.settings import EvolutionSettings

#: The one free-form object allowed: the validation error's own context, the figures it names
#: (``ctx``; and the input it echoes in FastAPI's form, which some routes document).
ERROR_CONTEXT = {
    ("FieldErrorPublic", "ctx"),
    ("ValidationError", "ctx"),
    ("ValidationError", "input"),
}
#: Keys that make a schema typed (a type, a reference, a union or a fixed value).
TYPED = {"type", "$ref", "anyOf", "oneOf", "allOf", "enum", "const"}


@pytest.fixture(scope="module")
def openapi(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from subprocesses import upgraded

    from service.app import create_app
    from service.settings import ServiceSettings

    url = upgraded(f"sqlite:///{tmp_path_factory.mktemp('api') / 'api.db'}")
    with TestClient(create_app(ServiceSettings(database_url=url))) as client:
        schema: dict[str, Any] = client.get("/openapi.json").json()
    return schema


def response_schemas(openapi: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any]]]:
    """(where, schema) of every response body of every route."""
    for path, methods in openapi["paths"].items():
        for method, operation in methods.items():
            for code, response in operation.get("responses", {}).items():
                for media, content in response.get("content", {}).items():
                    if "schema" in content:
                        yield f"{method.upper()} {path} {code} {media}", content["schema"]


def untyped(openapi: dict[str, Any], schema: dict[str, Any], where: str) -> Iterator[str]:
    """The places below ``schema`` (following references) that hold a free-form object or an
    untyped value, but :data:`ERROR_CONTEXT`."""
    components = openapi["components"]["schemas"]
    seen: set[str] = set()

    def walk(node: dict[str, Any], at: str, owner: str | None) -> Iterator[str]:
        if "$ref" in node:
            name = node["$ref"].rsplit("/", 1)[-1]
            if name not in seen:
                seen.add(name)
                yield from walk(components[name], name, name)
            return
        if not TYPED & node.keys():
            yield f"{at}: untyped {node}"
        extra = node.get("additionalProperties")
        if node.get("type") == "object" and not node.get("properties") and not extra:
            yield f"{at}: an object of no declared fields"
        if extra is True or extra == {}:
            yield f"{at}: free-form values {node}"
        for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
            for i, item in enumerate(node.get(key, [])):
                yield from walk(item, f"{at}.{key}[{i}]", owner)
        if isinstance(node.get("items"), dict):
            yield from walk(node["items"], f"{at}[]", owner)
        if isinstance(extra, dict) and extra:
            yield from walk(extra, f"{at}{{}}", owner)
        for name, item in node.get("properties", {}).items():
            if (owner, name) not in ERROR_CONTEXT:
                yield from walk(item, f"{at}.{name}", None)

    yield from walk(schema, where, None)


def test_no_response_schema_holds_an_untyped_object(openapi: dict[str, Any]) -> None:
    found = [p for where, s in response_schemas(openapi) for p in untyped(openapi, s, where)]
    assert found == []


def test_the_walk_finds_a_free_form_object(openapi: dict[str, Any]) -> None:
    """The check above can fail: a ``dict[str, Any]`` field and an ``Any`` one are found."""
    schema = {
        "type": "object",
        "properties": {
            "settings": {"type": "object", "additionalProperties": True},
            "value": {"title": "Value"},
            "ctx": {"type": "object"},
        },
    }
    assert len(list(untyped(openapi, schema, "X"))) == 3


def _fields_of(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


@pytest.mark.parametrize(
    ("model", "field", "documented"),
    [
        ("JobPublic", "settings", EvolutionSettings),
        ("BestPublic", "settings", EvolutionSettings),
        ("AnalysisPublic", "spec", AnalysisSpec),
        ("AnalysisSummary", "spec", AnalysisSpec),
    ],
)
def test_settings_document_their_declared_fields(
    openapi: dict[str, Any], model: str, field: str, documented: type
) -> None:
    components = openapi["components"]["schemas"]

    def resolve(node: dict[str, Any]) -> dict[str, Any]:
        node = next((n for n in node.get("anyOf", [node]) if "$ref" in n), node)
        found: dict[str, Any] = components[node["$ref"].rsplit("/", 1)[-1]]
        return found

    schema = resolve(components[model]["properties"][field])
    assert list(schema["properties"]) == _fields_of(documented)
    grid = resolve(schema["properties"]["grid"])
    assert list(grid["properties"]) == _fields_of(sim.Grid)
    assert list(resolve(grid["properties"]["angles"])["properties"]) == _fields_of(sim.Axis)
    for name, cls in (("scenario", sim.Scenario), ("body", sim.Body), ("rules", sim.Rules)):
        assert list(resolve(schema["properties"][name])["properties"]) == _fields_of(cls)
    dt = resolve(schema["properties"]["scenario"])["properties"]["dt"]
    assert dt["exclusiveMinimum"] == 0 and "RK4 step" in dt["description"]


def test_defaults_job_is_a_job_request(openapi: dict[str, Any]) -> None:
    job = openapi["components"]["schemas"]["DefaultsPublic"]["properties"]["job"]
    assert job["$ref"].endswith("/JobCreate")


#: A job's settings as the first releases stored them: no adapt, body, rules or aggregate, no
#: terrain set (the settings added later).
OLD_SETTINGS: dict[str, Any] = {
    "mode": "offline",
    "criterion": "recovery_time",
    "generations": 3,
    "population": 4,
    "seed": 7,
    "grid": {
        "angles": {"min": 60.0, "max": 80.0, "count": 3},
        "stiffness": {"min": 10000.0, "max": 40000.0, "count": 3},
    },
    "scenario": {
        "t_max": 2.0,
        "dt": 0.001,
        "step_height": -0.5,
        "step_time": 1.0,
        "shortcut": True,
    },
}


def test_a_stored_record_is_served_as_stored() -> None:
    text = json.dumps(OLD_SETTINGS)
    assert EvolutionSettingsPublic.model_validate(OLD_SETTINGS).model_dump_json() == text.replace(
        ", ", ","
    ).replace(": ", ":")
    new = EvolutionSettings.from_dict(OLD_SETTINGS).to_dict()  # today's form: every field
    assert EvolutionSettingsPublic.model_validate(new).model_dump(mode="json") == new
    spec = AnalysisSpec(kind=AnalysisKind.STEP_SWEEP, step_heights=(0.0, -0.1)).to_dict()
    assert json.dumps(AnalysisSpecPublic.model_validate(spec).model_dump(mode="json")) == (
        json.dumps(spec)
    )
