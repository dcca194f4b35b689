"""The API token (``SLIPEVO_API_TOKEN``) guards every route of the app but the ones listed in
:data:`OPEN`, on purpose (README, "Safe by default"): each route the app has is tried without the
token, with a wrong one and with the right one."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from starlette.routing import BaseRoute, Mount, Route
from subprocesses import upgraded

from service.api.dashboard import STATIC_DIR
from service.app import create_app
from service.settings import ServiceSettings

TOKEN = "s3cret"
#: The routes open without the token, and why: the liveness check (load balancers and compose's
#: health checks have no token), the dashboard's page and files (public; the API calls the page
#: makes carry the token its user enters) and the API's description (the schema and its viewers:
#: no stored data).
OPEN = {
    "/healthz": "liveness",
    "/": "the dashboard's page",
    "/static": "the dashboard's files",
    "/openapi.json": "the API's schema",
    "/docs": "the schema's viewer",
    "/docs/oauth2-redirect": "the schema viewer's helper",
    "/redoc": "the schema's other viewer",
}


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    url = upgraded(f"sqlite:///{tmp_path / 'token.db'}")
    settings = ServiceSettings(database_url=url, api_token=TOKEN)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def flat(routes: list[BaseRoute], prefix: str = "") -> Iterator[tuple[str, BaseRoute]]:
    """(full path, route) of every route, inside included routers too (FastAPI keeps those as
    one route each, holding the router and the prefix it was included with)."""
    for route in routes:
        router = getattr(route, "original_router", None)
        if router is None:
            yield prefix + getattr(route, "path", ""), route
        else:
            yield from flat(router.routes, prefix + route.include_context.prefix)  # type: ignore[attr-defined]


def requests(path: str, route: BaseRoute) -> list[tuple[str, str]]:
    """(method, URL) of each request ``route`` at ``path`` answers, parameters filled in."""
    if isinstance(route, Mount):
        first = sorted(file.name for file in STATIC_DIR.iterdir() if file.is_file())[0]
        return [("GET", f"{path}/{first}")]
    assert isinstance(route, APIRoute | Route), route
    url = re.sub(r"\{[^}]+\}", "0" * 32, path)
    return [(method, url) for method in sorted(route.methods or ()) if method != "HEAD"]


def test_every_route_but_the_open_ones_needs_the_token(client: TestClient) -> None:
    routes = list(flat(client.app.routes))  # type: ignore[attr-defined]
    paths = client.app.openapi()["paths"]  # type: ignore[attr-defined]
    assert set(paths) <= {path for path, _ in routes}  # none missed
    assert set(OPEN) <= {path for path, _ in routes}, "gone: update OPEN and README"
    protected = []
    for path, route in routes:
        for method, url in requests(path, route):
            body = {} if method in ("POST", "PUT", "PATCH") else None
            bare = client.request(method, url, json=body)
            wrong = client.request(method, url, json=body, headers={"Authorization": "Bearer x"})
            good = client.request(
                method, url, json=body, headers={"Authorization": f"Bearer {TOKEN}"}
            )
            assert good.status_code != 401, (method, url)
            if path in OPEN:
                assert bare.status_code == wrong.status_code == 200, (method, url)
            else:
                protected.append((method, path))
                assert bare.status_code == wrong.status_code == 401, (method, url)
                assert bare.headers["www-authenticate"] == "Bearer"
    # the protected ones are the /v1 API's operations, all of them
    operations = {(m.upper(), p) for p, ops in paths.items() if p not in OPEN for m in ops}
    assert sorted(protected) == sorted(operations) and len(operations) >= 14
