"""Every bad input is a 4xx with a clear message, on SQLite and PostgreSQL: non-finite numbers,
text that is not one line of Unicode, oversized bodies, unbounded queries, booleans for
integers, floats for integers, subnormal numbers, duplicate JSON keys (422), bodies that are not
``application/json`` (415), repeated Idempotency-Key headers (400); 422 bodies are always lists
that never echo the input; ``Location`` is relative."""

from __future__ import annotations

import itertools
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote

import jsonschema
import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

from service.app import create_app
from service.settings import ServiceSettings
from sim.settings import SMALLEST

JOB = '{"mode": "online", "criterion": "success_rate", "generations": 2, %s}'
ANALYSIS = '{"kind": "trajectory", "genome": [0, 1, 0, 0.5, 0.4, 0, 1, 1, 0.04, 0.7], %s}'
NON_FINITE = ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"]
#: Every number of a job request (as a JSON fragment with ``{}`` for the value).
JOB_NUMBERS = [
    '"generations": {}, "mode": "online"',
    '"population": {}',
    '"seed": {}',
    '"priority": {}',
    '"grid": {{"angles": {{"min": {}}}}}',
    '"grid": {{"angles": {{"max": {}}}}}',
    '"grid": {{"stiffness": {{"count": {}}}}}',
    '"scenario": {{"t_max": {}}}',
    '"scenario": {{"dt": {}}}',
    '"scenario": {{"step_height": {}}}',
    '"scenario": {{"step_time": {}}}',
    '"scenario": {{"step_heights": [0, {}]}}',
]
ANALYSIS_NUMBERS = [
    '"mode": "online", "starts": [[{}, 20000]]',
    '"mode": "online", "starts": [[70, {}]]',
    '"mode": "online", "starts": [[70, 20000]], "scenario": {{"dt": {}}}',
]


def app_client(database_url: str) -> TestClient:
    return TestClient(
        create_app(ServiceSettings(database_url=upgraded(database_url))),
        raise_server_exceptions=False,
    )


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """The app on SQLite, shared by the tests of what the schema refuses."""
    with app_client(f"sqlite:///{tmp_path_factory.mktemp('bad') / 'bad.db'}") as test_client:
        yield test_client


@pytest.fixture
def backend(database_url: str) -> Iterator[TestClient]:
    """The app on a fresh SQLite and (with SLIPEVO_TEST_POSTGRES_URL) PostgreSQL database."""
    with app_client(database_url) as test_client:
        yield test_client


def post(client: TestClient, path: str, body: str | bytes, **headers: str) -> Any:
    headers = {"content-type": "application/json", **headers}
    return client.post(path, content=body, headers=headers)


def reasons(response: Any) -> list[dict[str, Any]]:
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert isinstance(detail, list) and detail
    for error in detail:
        assert set(error) <= {"type", "loc", "msg", "ctx"}  # never the input
    return list(detail)


@pytest.mark.parametrize("fragment", JOB_NUMBERS)
def test_non_finite_numbers_in_a_job_are_refused(client: TestClient, fragment: str) -> None:
    for value in NON_FINITE:
        body = "{" + fragment.format(value) + "}"
        if "generations" not in fragment:
            body = JOB % fragment.format(value)
        detail = reasons(post(client, "/v1/jobs", body))
        assert any("finite" in e["msg"] or "integer" in e["msg"] for e in detail), detail


@pytest.mark.parametrize("fragment", ANALYSIS_NUMBERS)
def test_non_finite_numbers_in_an_analysis_are_refused(client: TestClient, fragment: str) -> None:
    for value in NON_FINITE:
        detail = reasons(post(client, "/v1/analyses", ANALYSIS % fragment.format(value)))
        assert any("finite" in e["msg"] for e in detail), detail


def test_a_non_finite_gene_is_refused(client: TestClient) -> None:
    body = (
        '{"kind": "ablation", "mode": "online", "genome": [0, 1, 0, %s, 0.4, 0, 1, 1, 0.04, 0.7]}'
    )
    for value in NON_FINITE:
        detail = reasons(post(client, "/v1/analyses", body % value))
        assert detail[0]["loc"] == ["body", "genome", 3] and "finite" in detail[0]["msg"]


NAMES = ["\\ud800", "a\\udfffb", "\\u0000", "nul\\u0000inside", "line\\nbreak", "\\u001b[31m"]


def test_names_are_one_line_of_unicode(backend: TestClient) -> None:
    """A NUL would be a 500 on PostgreSQL, a lone surrogate a 500 on both."""
    for name in NAMES:
        fragment = f'"name": "{name}"'
        analysis = ANALYSIS % f'"mode": "online", "starts": [[70, 2e4]], {fragment}'
        for path, body in (("/v1/jobs", JOB % fragment), ("/v1/analyses", analysis)):
            (error,) = reasons(post(backend, path, body))
            assert error["loc"] == ["body", "name"], name
    assert backend.get("/v1/jobs").json()["count"] == 0
    assert backend.get("/v1/analyses").json()["count"] == 0


@pytest.mark.parametrize("job_id", ["abc\x00def", "0" * 31 + "\x00", "\udcff" * 3, "x" * 5000])
def test_ids_that_cannot_be_job_ids_are_404(backend: TestClient, job_id: str) -> None:
    client = backend
    path = quote(job_id, safe="", errors="surrogatepass")
    for method, url in (
        ("get", f"/v1/jobs/{path}"),
        ("post", f"/v1/jobs/{path}/cancel"),
        ("get", f"/v1/jobs/{path}/generations"),
        ("get", f"/v1/jobs/{path}/best"),
        ("get", f"/v1/jobs/{path}/plots/fitness.png"),
        ("get", f"/v1/analyses/{path}"),
        ("post", f"/v1/analyses/{path}/cancel"),
        ("get", f"/v1/analyses/{path}/plot.svg"),
    ):
        response = client.request(method, url)
        assert response.status_code == 404, (url, response.text)
        assert len(response.text) < 200  # the id is not echoed
    body = '{"kind": "ablation", "job_id": "abc\\u0000def"}'
    (error,) = reasons(post(client, "/v1/analyses", body))
    assert error["loc"] == ["body", "job_id"]


@pytest.mark.parametrize("path", ["/v1/jobs", "/v1/analyses"])
def test_offsets_are_bounded(client: TestClient, path: str) -> None:
    for offset in (2**63, 2**31, -1):
        (error,) = reasons(client.get(path, params={"offset": offset}))
        assert error["loc"] == ["query", "offset"]
    assert client.get(path, params={"offset": 2**31 - 1}).json()["data"] == []


def test_an_oversized_body_is_413_without_being_read(client: TestClient) -> None:
    name = b'"' + b"x" * 20_000_000 + b'"'
    start = time.monotonic()
    response = post(client, "/v1/jobs", b'{"name": ' + name + b"}")
    assert response.status_code == 413 and len(response.content) < 200
    assert "65536 bytes" in response.json()["detail"]
    genome = b"[" + b"0.5," * 10_000_000 + b"0.5]"
    response = post(client, "/v1/analyses", b'{"kind": "ablation", "genome": ' + genome + b"}")
    assert response.status_code == 413
    assert time.monotonic() - start < 5  # neither body was parsed

    def chunks() -> Iterator[bytes]:  # no Content-Length: refused once past the limit
        yield b'{"name": "'
        for _ in range(1000):
            yield b"y" * 10_000
        yield b'"}'

    response = client.post(
        "/v1/jobs", content=chunks(), headers={"content-type": "application/json"}
    )
    assert response.status_code == 413 and "65536 bytes" in response.json()["detail"]


def test_a_long_name_is_refused_without_echoing_it(client: TestClient) -> None:
    (error,) = reasons(post(client, "/v1/jobs", JOB % f'"name": "{"n" * 60_000}"'))
    assert error["loc"] == ["body", "name"] and len(error["msg"]) < 100


@pytest.mark.parametrize(
    ("fragment", "loc"),
    [
        ('"generations": true, "mode": "online"', ["body", "generations"]),
        ('"population": false', ["body", "population"]),
        ('"seed": "3"', ["body", "seed"]),
        ('"grid": {"angles": {"count": true}}', ["body", "grid", "angles", "count"]),
        ('"scenario": {"t_max": true}', ["body", "scenario", "t_max"]),
        ('"scenario": {"dt": "0.001"}', ["body", "scenario", "dt"]),
    ],
)
def test_booleans_and_strings_are_not_numbers(
    client: TestClient, fragment: str, loc: list[str]
) -> None:
    body = "{" + fragment + "}" if "generations" in fragment else JOB % fragment
    if "generations" in fragment:
        body = '{"criterion": "success_rate", ' + fragment + "}"
    (error,) = reasons(post(client, "/v1/jobs", body))
    assert error["loc"] == loc


#: Every integer of a job request (as a JSON fragment with ``{}`` for the value).
JOB_INTEGERS = [
    '"generations": {}, "mode": "online"',
    '"population": {}',
    '"seed": {}',
    '"priority": {}',
    '"grid": {{"angles": {{"count": {}}}}}',
    '"rules": {{"max_episodes": {}}}',
]


@pytest.mark.parametrize("fragment", JOB_INTEGERS)
def test_integer_fields_refuse_numbers_with_a_fraction_or_an_exponent(
    client: TestClient, fragment: str
) -> None:
    """``1e-400`` is 0.0 to JSON, ``8.0`` a float: neither is an integer."""
    for value in ("8.0", "1e-400", "1e1"):
        body = JOB % fragment.format(value)
        if "generations" in fragment:
            body = '{"criterion": "success_rate", ' + fragment.format(value) + "}"
        (error,) = reasons(post(client, "/v1/jobs", body))
        assert error["type"] == "int_type" and "integer" in error["msg"], (value, error)
    analysis = ANALYSIS % '"mode": "online", "starts": [[70, 2e4]], "priority": 1.0'
    (error,) = reasons(post(client, "/v1/analyses", analysis))
    assert error["loc"] == ["body", "priority"]
    assert client.get("/v1/jobs").json()["count"] == 0


#: Every number of a request that must be > 0 with no larger limit (``{}`` for the value).
POSITIVE = [
    '"scenario": {{"t_max": {}}}',
    '"body": {{"gravity": {}}}',
    '"body": {{"start_height": {}}}',
    '"body": {{"start_speed": {}}}',
    '"rules": {{"fixed_step_angle": {}}}',
    '"rules": {{"fixed_step_stiffness": {}}}',
    '"rules": {{"gain_angle": {}}}',
    '"rules": {{"gain_stiffness": {}}}',
    '"grid": {{"angles": {{"min": {}}}}}',
    '"grid": {{"stiffness": {{"min": {}}}}}',
]


@pytest.mark.parametrize("fragment", POSITIVE)
def test_positive_numbers_have_a_smallest_value_and_refuse_subnormals(
    client: TestClient, fragment: str
) -> None:
    loc = ["body", *re.findall(r'"(\w+)"', fragment)]
    for value in ("4.9e-324", "2.2e-308", "1e-300", "9.9e-10"):
        (error,) = reasons(post(client, "/v1/jobs", JOB % fragment.format(value)))
        assert error["loc"] == loc and "0.000000001" in error["msg"], (value, error)
        given = f'"mode": "online", {fragment.format(value)}'
        analysis = ANALYSIS.replace("trajectory", "stability_map") % given
        (error,) = reasons(post(client, "/v1/analyses", analysis))
        assert error["loc"] == loc, (value, error)
    if "gain" in fragment or "fixed" in fragment or "gravity" in fragment:
        accepted = post(client, "/v1/jobs", JOB % fragment.format(repr(SMALLEST)))
        assert accepted.status_code == 201, accepted.text  # the smallest value itself
    start = ANALYSIS % '"mode": "online", "starts": [[4.9e-324, 20000]]'
    assert reasons(post(client, "/v1/analyses", start))[0]["loc"] == ["body", "starts", 0, 0]


def test_duplicate_keys_are_a_422_naming_the_key(backend: TestClient) -> None:
    for body, loc in (
        (JOB % '"seed": 1, "seed": 2', ["body", "seed"]),
        (JOB % '"scenario": {"dt": 0.001, "t_max": 2, "dt": 0.002}', ["body", "scenario", "dt"]),
        (JOB.replace('"mode": "online"', '"mode": "online", "mode": "offline"') % '"seed": 1',
         ["body", "mode"]),
        (ANALYSIS % '"mode": "online", "starts": [[70, 2e4]], "genome": null',
         ["body", "genome"]),
    ):  # fmt: skip
        (error,) = reasons(
            post(backend, "/v1/jobs" if "criterion" in body else "/v1/analyses", body)
        )
        assert error == {
            "type": "json_duplicate_key",
            "loc": loc,
            "msg": f"duplicate key {loc[-1]!r}: a JSON object names each key once",
        }
    nested = (
        '{"kind": "ablation", "mode": "online", "scenario": {"step_heights": [{"a": 1, "a": 2}]}}'
    )
    assert reasons(post(backend, "/v1/analyses", nested))[0]["loc"] == [
        "body", "scenario", "step_heights", 0, "a"
    ]  # fmt: skip
    assert backend.get("/v1/jobs").json()["count"] == 0
    assert backend.get("/v1/analyses").json()["count"] == 0


@pytest.mark.parametrize(
    "content_type",
    [
        "application/vnd.foo+json",
        "application/json; charset=utf-16",
        "application/json; charset=latin-1",
        "application/json; boundary=x",
        "text/plain",
        "text/json",
        "application/x-www-form-urlencoded",
        None,
    ],
)
def test_a_body_that_is_not_application_json_is_415(
    backend: TestClient, content_type: str | None
) -> None:
    headers = {} if content_type is None else {"content-type": content_type}
    for path, body in (
        ("/v1/jobs", JOB % '"seed": 1'),
        ("/v1/analyses", ANALYSIS % '"mode": "online", "starts": [[70, 2e4]]'),
    ):
        response = backend.post(path, content=body.encode(), headers=headers)
        assert response.status_code == 415, (content_type, response.text)
        assert "application/json" in response.json()["detail"]
    assert backend.get("/v1/jobs").json()["count"] == 0
    for accepted in (
        "application/json",
        "application/json; charset=utf-8",
        'Application/JSON;Charset="UTF-8"',
    ):
        assert (
            post(backend, "/v1/jobs", JOB % '"seed": 1', **{"content-type": accepted}).status_code
            == 201
        )
    utf16 = (JOB % '"seed": 3').encode("utf-16")
    (error,) = reasons(post(backend, "/v1/jobs", utf16))  # labelled UTF-8 (JSON's own)
    assert error["loc"] == ["body"] and "utf-8" in error["msg"]


def test_a_repeated_idempotency_key_is_400(backend: TestClient) -> None:
    body = JOB % '"seed": 1'
    for keys in (["k1", "k2"], ["k1", "k1"]):
        response = backend.post(
            "/v1/jobs",
            content=body,
            headers=[("content-type", "application/json"), *(("idempotency-key", k) for k in keys)],
        )
        assert response.status_code == 400, response.text
        assert response.json() == {"detail": "give one Idempotency-Key header, not 2"}
    assert backend.get("/v1/jobs").json()["count"] == 0
    assert post(backend, "/v1/jobs", body, **{"idempotency-key": "k1"}).status_code == 201
    again = post(backend, "/v1/jobs", body, **{"idempotency-key": "k1"})
    assert again.status_code == 200 or again.status_code == 201, again.text
    assert backend.get("/v1/jobs").json()["count"] == 1


def test_booleans_are_not_integers(client: TestClient) -> None:
    booleans = ANALYSIS.replace("trajectory", "ablation") % '"mode": "online", "non_adapting": 0'
    assert reasons(post(client, "/v1/analyses", booleans))[0]["loc"] == ["body", "non_adapting"]


def test_every_422_is_a_list(client: TestClient) -> None:
    """Also the refusals that come after the schema: a reused idempotency key, a combination of
    fields, an unknown job to analyse."""
    key = {"Idempotency-Key": "k1"}
    assert post(client, "/v1/jobs", JOB % '"seed": 1', **key).status_code == 201
    assert reasons(post(client, "/v1/jobs", JOB % '"seed": 2', **key))[0]["loc"] == [
        "header",
        "idempotency-key",
    ]
    assert reasons(post(client, "/v1/jobs", JOB % '"seed": 2', **{"Idempotency-Key": "a b"}))
    unknown = '{"kind": "ablation", "job_id": "' + "0" * 32 + '"}'
    assert reasons(post(client, "/v1/analyses", unknown))[0]["loc"] == ["body", "job_id"]
    assert reasons(post(client, "/v1/jobs", "{not json"))[0]["type"] == "json_invalid"


def test_location_is_relative(client: TestClient) -> None:
    response = post(client, "/v1/jobs", JOB % '"seed": 1', host="evil.example")
    assert response.headers["location"] == f"/v1/jobs/{response.json()['id']}"
    body = ANALYSIS % '"mode": "online", "starts": [[70, 2e4]]'
    response = post(client, "/v1/analyses", body, host="evil.example")
    assert response.headers["location"] == f"/v1/analyses/{response.json()['id']}"


def test_a_405_names_every_method_of_the_path(client: TestClient) -> None:
    response = client.put("/v1/jobs")
    assert response.status_code == 405 and response.headers["allow"] == "GET, POST"
    assert client.delete("/v1/jobs/" + "0" * 32).headers["allow"] == "GET"


def test_every_status_a_route_returns_is_documented(tmp_path: Path) -> None:
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path}/o.db"))
    with TestClient(create_app(settings)) as c:
        paths = c.get("/openapi.json").json()["paths"]
    documented = {
        (path, method): set(operation["responses"])
        for path, operations in paths.items()
        for method, operation in operations.items()
    }
    assert {"201", "400", "401", "413", "415", "422"} <= documented[("/v1/jobs", "post")]
    assert {"201", "400", "401", "413", "415", "422"} <= documented[("/v1/analyses", "post")]
    assert {"200", "304", "401", "404", "422"} <= documented[("/v1/jobs/{job_id}", "get")]
    assert {"200", "401", "404", "409"} <= documented[("/v1/jobs/{job_id}/cancel", "post")]
    assert {"200", "401", "404", "409"} <= documented[("/v1/analyses/{analysis_id}/cancel", "post")]
    assert {"200", "401", "404", "422"} <= documented[("/v1/jobs/{job_id}/best", "get")]
    for (path, _), codes in documented.items():
        if path.startswith("/v1/"):
            assert "401" in codes, path


def _schema(client: TestClient, name: str) -> jsonschema.Draft202012Validator:
    """A JSON Schema validator of the OpenAPI schema's component ``name``."""
    document = client.get("/openapi.json").json()
    root = {"$ref": f"#/components/schemas/{name}", "components": document["components"]}
    return jsonschema.Draft202012Validator(root)


def test_the_cross_field_rules_are_in_the_openapi_schema(client: TestClient) -> None:
    """Every combination of rule set (genome, job_id, non_adapting), mode, kind and its options:
    the OpenAPI schema accepts exactly what the API accepts (a job_id's job must exist too,
    which no schema can say: the API's refusal is then about that job alone)."""
    genome = [0, 1, 0, 0.5, 0.4, 0, 1, 1, 0.04, 0.7]
    base = {"grid": {"angles": {"count": 2}, "stiffness": {"count": 2}}}
    base["scenario"] = {"t_max": 1}
    rule_sets: list[dict[str, Any]] = [
        {"genome": genome},
        {"job_id": "0" * 32},
        {"non_adapting": True},
        {"non_adapting": False},
        {},
        {"genome": genome, "job_id": "0" * 32},
        {"genome": genome, "non_adapting": True},
        {"genome": None, "non_adapting": True},
    ]
    options: list[dict[str, Any]] = [
        {},
        {"step_heights": [0.1]},
        {"starts": [[70, 20_000]]},
        {"step_heights": [0.1], "starts": [[70, 20_000]]},
        {"scenario": {"step_heights": [0, -0.1]}},
    ]
    checked = {True: 0, False: 0}
    schema = _schema(client, "AnalysisCreate")
    for kind in ("stability_map", "step_sweep", "ablation", "trajectory"):
        for rule_set, option, mode in itertools.product(
            rule_sets, options, ({"mode": "online"}, {})
        ):
            body = {"kind": kind, **base, **rule_set, **option, **mode}
            valid = schema.is_valid(body)
            response = client.post("/v1/analyses", json=body)
            checked[valid] += 1
            if not valid:
                assert response.status_code == 422, body
            elif "job_id" in body:
                (error,) = reasons(response)
                assert error["loc"] == ["body", "job_id"], (body, error)
            else:
                assert response.status_code == 201, (body, response.text)
    assert checked[True] >= 12 and checked[False] >= 200
    job = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4, **base}
    for scenario, accepted in (
        ({"step_height": 0, "step_heights": [0, -0.1]}, False),
        ({"step_height": 0.1, "step_heights": [0, -0.1]}, False),
        ({"step_height": 0.1, "step_heights": None}, True),
        ({"step_heights": [0, -0.1]}, True),
        ({"step_height": 0.1}, True),
    ):
        body = {**job, "scenario": scenario}
        assert _schema(client, "JobCreate").is_valid(body) is accepted, scenario
        assert (client.post("/v1/jobs", json=body).status_code == 201) is accepted, scenario
