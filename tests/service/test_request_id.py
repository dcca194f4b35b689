"""``X-Request-ID``: every answer carries the request's own id when it is 1–64 characters of
``A-Z a-z 0-9 . _ -``, else a new one — 200s, 404s, 405s, 422s, 500s and the dashboard's static
files alike —, the lines logged while it is served have it as ``request_id``, and the OpenAPI
schema declares the header on every response."""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from loglines import captured
from subprocesses import upgraded

from service import logs
from service.api.requestid import HEADER, PATTERN
from service.app import create_app
from service.settings import ServiceSettings

NEW_ID = re.compile(r"[0-9a-f]{32}")
UNKNOWN_JOB = "/v1/jobs/" + "0" * 32


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    app = create_app(ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'api.db'}")))

    @app.get("/test/boom", include_in_schema=False)
    def boom() -> None:
        raise RuntimeError("boom")

    @app.get("/test/log", include_in_schema=False)
    def log_one() -> None:
        logging.getLogger("slipevo.test").warning("inside the request")

    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


ANSWERS = [
    ("GET", "/healthz", 200),
    ("GET", UNKNOWN_JOB, 404),
    ("DELETE", "/healthz", 405),
    ("POST", "/v1/jobs", 422),
    ("GET", "/", 200),  # the dashboard's page, a static file
    ("GET", "/test/boom", 500),
]


@pytest.mark.parametrize(("method", "path", "status"), ANSWERS)
def test_every_answer_carries_the_requests_own_id(
    client: TestClient, method: str, path: str, status: int
) -> None:
    for given in ["a", "req-1.2_X", "x" * 64]:
        response = client.request(method, path, headers={HEADER: given}, json={})
        assert response.status_code == status, response.text
        assert response.headers[HEADER] == given


@pytest.mark.parametrize(("method", "path", "status"), ANSWERS)
def test_an_answer_to_a_request_without_a_valid_id_carries_a_new_one(
    client: TestClient, method: str, path: str, status: int
) -> None:
    seen = set()
    for given in [None, b"", b"x" * 65, b"a b", b"a/b", "é".encode(), b"a\tb"]:
        headers = {} if given is None else {HEADER.encode(): given}
        response = client.request(method, path, headers=headers, json={})
        assert response.status_code == status, response.text
        assert NEW_ID.fullmatch(response.headers[HEADER]), response.headers
        seen.add(response.headers[HEADER])
    assert len(seen) == 7  # a new id each time


def test_the_lines_logged_while_serving_a_request_have_its_id(client: TestClient) -> None:
    with captured("slipevo.test") as lines:
        client.get("/test/log", headers={HEADER: "mine"})
        other = client.get("/test/log").headers[HEADER]
    assert [getattr(record, "request_id", None) for record in lines] == ["mine", other]
    assert logs.request_id.get() is None  # the test's own context never had one


def test_the_schema_declares_the_header_on_every_response(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    declared = schema["components"]["headers"][HEADER]
    assert declared["required"] is True and declared["schema"]["pattern"] == PATTERN
    responses = [
        response
        for operations in schema["paths"].values()
        for operation in operations.values()
        for response in operation["responses"].values()
    ]
    assert len(responses) > 50
    for response in responses:
        assert response["headers"][HEADER] == {"$ref": f"#/components/headers/{HEADER}"}
