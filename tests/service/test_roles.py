"""Every route of the app × every kind of caller, and the exact answer: 401 (no token, a wrong
one, a revoked one), 403 (a known token without the role, or a cancel of someone else's job or
study), or the route's normal answer. The table :data:`ROUTES` names each route's need; a route
the app has and the table lacks fails the test (add it, and say in README which role it needs).

The routes open to anyone, and why (README, "Tokens and roles"): the liveness check (load
balancers and compose's health checks have no token), the dashboard's page and files (public:
the API calls the page makes carry the token its user enters) and the API's description (the
schema and its viewers: no stored data).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from service_helpers import database_url_for
from starlette.routing import BaseRoute, Mount, Route
from subprocesses import upgraded

from service.api.dashboard import STATIC_DIR
from service.app import create_app
from service.choices import Role
from service.settings import ServiceSettings
from service.store import Store

API_TOKEN = "s3cret-shared"
MISSING = "0" * 32
GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
GRID = {"angles": {"min": 60, "max": 80, "count": 2},
        "stiffness": {"min": 1e4, "max": 4e4, "count": 2}}  # fmt: skip
JOB = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4,
       "seed": 4, "grid": GRID, "scenario": {"t_max": 1}}  # fmt: skip
ANALYSIS = {"kind": "stability_map", "genome": GENOME, "mode": "online", "grid": GRID,
            "scenario": {"t_max": 1}}  # fmt: skip
STUDY = {"name": "roles", "base": JOB, "replicates": 1}


class Need(StrEnum):
    """What a route asks of its caller."""

    OPEN = "open"  # nothing
    READ = "read"  # the read role
    SUBMIT = "submit"  # the submit role
    OWN = "own"  # the submit role, and the job or study its own (an admin: anyone's)


@dataclass(frozen=True)
class Expect:
    """A route's need, the request that tries it ({job}, {analysis}, {study}: the submitter's;
    {missing}: an id of nothing), its body, and its normal answers."""

    need: Need
    url: str
    ok: frozenset[int]
    body: dict[str, Any] | None = None


def expect(need: Need, url: str, *ok: int, body: dict[str, Any] | None = None) -> Expect:
    return Expect(need, url, frozenset(ok), body)


#: (method, route path) → what it needs and how it is tried. Plots are tried on missing ids: a
#: 404 (drawing one would take seconds); cancels may find the job cancelled already (409).
ROUTES: dict[tuple[str, str], Expect] = {
    ("GET", "/healthz"): expect(Need.OPEN, "/healthz", 200),
    ("GET", "/"): expect(Need.OPEN, "/", 200),
    ("GET", "/static"): expect(Need.OPEN, "/static/main.js", 200),
    ("GET", "/openapi.json"): expect(Need.OPEN, "/openapi.json", 200),
    ("GET", "/docs"): expect(Need.OPEN, "/docs", 200),
    ("GET", "/docs/oauth2-redirect"): expect(Need.OPEN, "/docs/oauth2-redirect", 200),
    ("GET", "/redoc"): expect(Need.OPEN, "/redoc", 200),
    ("GET", "/v1/me"): expect(Need.READ, "/v1/me", 200),
    ("GET", "/v1/defaults"): expect(Need.READ, "/v1/defaults", 200),
    ("GET", "/v1/genomes"): expect(Need.READ, "/v1/genomes", 200),
    ("GET", "/v1/jobs"): expect(Need.READ, "/v1/jobs", 200),
    ("POST", "/v1/jobs"): expect(Need.SUBMIT, "/v1/jobs", 201, body=JOB),
    ("GET", "/v1/jobs/{job_id}"): expect(Need.READ, "/v1/jobs/{job}", 200),
    ("POST", "/v1/jobs/{job_id}/cancel"): expect(Need.OWN, "/v1/jobs/{job}/cancel", 200, 409),
    ("GET", "/v1/jobs/{job_id}/generations"): expect(Need.READ, "/v1/jobs/{job}/generations", 200),
    ("GET", "/v1/jobs/{job_id}/best"): expect(Need.READ, "/v1/jobs/{job}/best", 404),
    ("GET", "/v1/jobs/{job_id}/plots/{name}.{fmt}"): expect(
        Need.READ, "/v1/jobs/{missing}/plots/fitness.svg", 404
    ),
    ("GET", "/v1/analyses"): expect(Need.READ, "/v1/analyses", 200),
    ("POST", "/v1/analyses"): expect(Need.SUBMIT, "/v1/analyses", 201, body=ANALYSIS),
    ("GET", "/v1/analyses/{analysis_id}"): expect(Need.READ, "/v1/analyses/{analysis}", 200),
    ("POST", "/v1/analyses/{analysis_id}/cancel"): expect(
        Need.OWN, "/v1/analyses/{analysis}/cancel", 200, 409
    ),
    ("GET", "/v1/analyses/{analysis_id}/plot.{fmt}"): expect(
        Need.READ, "/v1/analyses/{missing}/plot.svg", 404
    ),
    ("GET", "/v1/studies"): expect(Need.READ, "/v1/studies", 200),
    ("POST", "/v1/studies"): expect(Need.SUBMIT, "/v1/studies", 201, body=STUDY),
    ("GET", "/v1/studies/{study_id}"): expect(Need.READ, "/v1/studies/{study}", 200),
    ("POST", "/v1/studies/{study_id}/cancel"): expect(
        Need.OWN, "/v1/studies/{study}/cancel", 200, 409
    ),
    ("GET", "/v1/studies/{study_id}/summary"): expect(
        Need.READ, "/v1/studies/{study}/summary", 200
    ),
    ("GET", "/v1/studies/{study_id}/plots/{name}"): expect(
        Need.READ, "/v1/studies/{missing}/plots/curves", 404
    ),
}


class Caller(StrEnum):
    """Who tries a route: nobody, a made-up token, a revoked one, one of each role, another
    submit token (not the submitter of {job}, {analysis}, {study}), SLIPEVO_API_TOKEN."""

    NONE = "none"
    WRONG = "wrong"
    REVOKED = "revoked"
    READ = "read"
    SUBMIT = "submit"
    OTHER = "other"
    ADMIN = "admin"
    SHARED = "shared"


#: The role of each caller that has one.
ROLES = {
    Caller.READ: Role.READ,
    Caller.SUBMIT: Role.SUBMIT,
    Caller.OTHER: Role.SUBMIT,
    Caller.ADMIN: Role.ADMIN,
    Caller.REVOKED: Role.ADMIN,
}


def expected(need: Need, caller: Caller) -> int | None:
    """The status ``caller`` gets from a route that needs ``need`` (None: its normal answer)."""
    if need == Need.OPEN:
        return None
    if caller in (Caller.NONE, Caller.WRONG, Caller.REVOKED):
        return 401
    if caller in (Caller.ADMIN, Caller.SHARED) or need == Need.READ:
        return None
    if caller == Caller.READ:
        return 403
    return 403 if need == Need.OWN and caller == Caller.OTHER else None


def flat(routes: list[BaseRoute], prefix: str = "") -> Iterator[tuple[str, BaseRoute]]:
    """(full path, route) of every route, inside included routers too (FastAPI keeps those as
    one route each, holding the router and the prefix it was included with)."""
    for route in routes:
        router = getattr(route, "original_router", None)
        if router is None:
            yield prefix + getattr(route, "path", ""), route
        else:
            yield from flat(router.routes, prefix + route.include_context.prefix)  # type: ignore[attr-defined]


def app_routes(client: TestClient) -> set[tuple[str, str]]:
    """(method, path) of every route of the app (HEAD aside: Starlette adds it to GETs)."""
    found = set()
    for path, route in flat(client.app.routes):  # type: ignore[attr-defined]
        if isinstance(route, Mount):
            assert route.path == "/static" and (STATIC_DIR / "main.js").is_file()
            found.add(("GET", path))
            continue
        assert isinstance(route, APIRoute | Route), route
        found |= {(method, path) for method in route.methods or () if method != "HEAD"}
    return found


@dataclass
class Setup:
    """A client, the tokens of each caller and the submitter's job, analysis and study."""

    client: TestClient
    tokens: dict[Caller, str]
    ids: dict[str, str]

    def headers(self, caller: Caller) -> dict[str, str]:
        token = self.tokens.get(caller)
        return {} if token is None else {"Authorization": f"Bearer {token}"}

    def call(self, method: str, expect: Expect, caller: Caller) -> Any:
        url = expect.url.format(missing=MISSING, **self.ids)
        return self.client.request(method, url, json=expect.body, headers=self.headers(caller))


def set_up(client: TestClient, shared: bool) -> Setup:
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    tokens = {Caller.WRONG: "not-a-token-of-this-service"}
    for caller, role in ROLES.items():
        tokens[caller] = store.create_token(caller.value, role)[1]
    store.revoke_token(Caller.REVOKED.value)
    if shared:
        tokens[Caller.SHARED] = API_TOKEN
    setup = Setup(client, tokens, {})
    by = setup.headers(Caller.SUBMIT)
    for key, path, body in (("job", "/v1/jobs", JOB), ("analysis", "/v1/analyses", ANALYSIS),
                            ("study", "/v1/studies", STUDY)):  # fmt: skip
        created = client.post(path, json=body, headers=by)
        assert created.status_code == 201, created.text
        setup.ids[key] = created.json()["id"]
    return setup


def client_on(url: str, shared: bool) -> TestClient:
    settings = ServiceSettings(database_url=upgraded(url), api_token=API_TOKEN if shared else None)
    return TestClient(create_app(settings))


def check_table(setup: Setup, callers: list[Caller], routes: set[tuple[str, str]]) -> int:
    """Try ``routes`` as each caller; the number of requests made."""
    tried = 0
    for method, path in sorted(routes):
        want = ROUTES[method, path]
        for caller in callers:
            answer = setup.call(method, want, caller)
            status = expected(want.need, caller)
            where = (method, path, caller.value, answer.status_code, answer.text[:200])
            tried += 1
            if status is None:
                assert answer.status_code in want.ok, where
                continue
            assert answer.status_code == status, where
            if status == 401:
                assert answer.headers["www-authenticate"] == "Bearer", where
            else:
                assert "role" in answer.json()["detail"] or "else's" in answer.json()["detail"]
    return tried


@pytest.mark.parametrize("shared", [True, False], ids=["with-api-token", "tokens-only"])
def test_every_route_answers_every_caller_as_its_role_says(tmp_path: Path, shared: bool) -> None:
    with client_on(f"sqlite:///{tmp_path / 'roles.db'}", shared) as client:
        routes = app_routes(client)
        assert routes == set(ROUTES), (
            f"routes without an expectation: {sorted(routes - set(ROUTES))}; "
            f"expectations of no route: {sorted(set(ROUTES) - routes)}"
        )
        setup = set_up(client, shared)
        callers = [c for c in Caller if shared or c != Caller.SHARED]
        assert check_table(setup, callers, routes) == len(ROUTES) * len(callers)


def test_an_open_service_lets_everyone_in_as_an_admin(tmp_path: Path) -> None:
    """No SLIPEVO_API_TOKEN and no token ever created: as before tokens, every route answers
    anyone, with or without a token."""
    with client_on(f"sqlite:///{tmp_path / 'open.db'}", shared=False) as client:
        assert client.get("/v1/me").json() == {
            "name": None,
            "role": "admin",
            "max_active_jobs": None,
            "max_job_lane_steps": None,
        }
        setup = Setup(client, {Caller.WRONG: "anything"}, {})
        for key, path, body in (("job", "/v1/jobs", JOB), ("analysis", "/v1/analyses", ANALYSIS),
                                ("study", "/v1/studies", STUDY)):  # fmt: skip
            setup.ids[key] = client.post(path, json=body).json()["id"]
        for (method, _), want in sorted(ROUTES.items()):
            for caller in (Caller.NONE, Caller.WRONG):
                answer = setup.call(method, want, caller)
                assert answer.status_code in want.ok, (method, want.url, answer.text[:200])


def test_the_last_token_revoked_leaves_the_service_closed(tmp_path: Path) -> None:
    """Once a token was created, a service without SLIPEVO_API_TOKEN asks every request for
    one, even after every token is revoked: revoking must never open a deployment."""
    with client_on(f"sqlite:///{tmp_path / 'closed.db'}", shared=False) as client:
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        assert client.get("/v1/jobs").status_code == 200
        _, token = store.create_token("only", Role.ADMIN)
        assert client.get("/v1/jobs").status_code == 401
        bearer = {"Authorization": f"Bearer {token}"}
        assert client.get("/v1/jobs", headers=bearer).status_code == 200
        store.revoke_token("only")
        assert client.get("/v1/jobs", headers=bearer).status_code == 401
        assert client.get("/v1/jobs").status_code == 401
        assert client.get("/healthz").status_code == 200


@pytest.mark.parametrize("kind", ["postgresql"])
def test_the_table_holds_on_postgresql(tmp_path: Path, kind: str) -> None:
    """A smaller subset on PostgreSQL (the lookup runs in the thread pool there): the reads,
    a submission and a cancel, for each caller."""
    for url in database_url_for(kind, tmp_path):
        with client_on(url, shared=True) as client:
            setup = set_up(client, shared=True)
            subset = {
                ("GET", "/v1/me"),
                ("GET", "/v1/jobs/{job_id}"),
                ("POST", "/v1/jobs"),
                ("POST", "/v1/jobs/{job_id}/cancel"),
                ("POST", "/v1/studies/{study_id}/cancel"),
                ("GET", "/healthz"),
            }
            assert check_table(setup, list(Caller), subset) == len(subset) * len(Caller)
