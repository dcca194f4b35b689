"""Every bad input is a 4xx with a clear message, on SQLite and PostgreSQL: non-finite numbers,
text that is not one line of Unicode, oversized bodies, unbounded queries, booleans for
integers; 422 bodies are always lists that never echo the input; ``Location`` is relative."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

from service.app import create_app
from service.settings import ServiceSettings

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


def test_integral_numbers_are_integers(client: TestClient) -> None:
    response = post(client, "/v1/jobs", JOB % '"population": 8.0')  # JSON Schema's integer
    assert response.status_code == 201 and response.json()["settings"]["population"] == 8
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
    assert {"201", "401", "413", "422"} <= documented[("/v1/jobs", "post")]
    assert {"200", "304", "401", "404", "422"} <= documented[("/v1/jobs/{job_id}", "get")]
    assert {"200", "401", "404", "409"} <= documented[("/v1/jobs/{job_id}/cancel", "post")]
    assert {"200", "401", "404", "409"} <= documented[("/v1/analyses/{analysis_id}/cancel", "post")]
    assert {"200", "401", "404", "422"} <= documented[("/v1/jobs/{job_id}/best", "get")]
    for (path, _), codes in documented.items():
        if path.startswith("/v1/"):
            assert "401" in codes, path
