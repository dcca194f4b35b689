"""Who submitted what on the dashboard, in a real headless Chromium (Debian's, driven by
playwright) on a real ``slipevo serve`` with ``SLIPEVO_API_TOKEN`` and people's tokens: the top
bar shows who the token is (``GET /v1/me``: "NAME (role)", or "open service" on a service
without tokens); the job and study lists have a "By" column (hidden while no row has a
submitter, as on an open service), followed live; the job list filters by submitter (its form,
or a name in the column) to exactly that submitter's jobs; a job's and a study's page say who
submitted it. Every job is submitted through the API with its person's token.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import httpx
import pytest
from dashboard_helpers import FAST, TOKEN, browser_page, chromium, healthy
from subprocesses import Processes, free_port, upgraded, wait_for

from service import db
from service.choices import Role
from service.store import Store

if TYPE_CHECKING:
    from playwright.sync_api import Page

GRID = {
    "angles": {"min": 60, "max": 80, "count": 3},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
}
JOB = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 4,
       "grid": GRID, "scenario": {"t_max": 2}}  # fmt: skip


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=FAST)
    yield running
    running.stop_all()


@pytest.fixture
def open_processes(tmp_path: Path) -> Iterator[Processes]:
    """Processes of a service without SLIPEVO_API_TOKEN (and no token in its database)."""
    folder = tmp_path / "open"
    folder.mkdir()
    running = Processes(folder)
    running.env.pop("SLIPEVO_API_TOKEN", None)
    yield running
    running.stop_all()


def serve(processes: Processes, database_url: str, env: dict[str, str] | None = None) -> str:
    """``slipevo serve --no-worker`` on the database (upgraded); its base URL."""
    upgraded(database_url)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    processes.start(
        "serve", "--no-worker", "--port", str(port), "--database-url", database_url, env=env
    )
    wait_for(lambda: healthy(url), 60, processes.output)
    return url


def create_tokens(database_url: str, *names: str) -> dict[str, str]:
    """A submit token for each of ``names`` in the server's database (as ``slipevo token
    create NAME --role submit`` makes it): name → token."""
    store = Store(db.make_engine(database_url))
    try:
        return {name: store.create_token(name, Role.SUBMIT)[1] for name in names}
    finally:
        store.close()


def shown_jobs(page: Page) -> list[str]:
    """The ids of the job list's rows, in order."""
    rows = page.locator("#jobs-body tr[data-job-id]")
    return [rows.nth(i).get_attribute("data-job-id") or "" for i in range(rows.count())]


@pytest.mark.slow
def test_the_dashboard_shows_who_submitted_what(
    tmp_path: Path, processes: Processes, open_processes: Processes
) -> None:
    executable = chromium()
    from playwright.sync_api import expect

    database_url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    url = serve(processes, database_url)
    tokens = {**create_tokens(database_url, "ada", "bob", "cy"), "api-token": TOKEN}

    def post(name: str, path: str, body: dict[str, Any]) -> str:
        headers = {"Authorization": f"Bearer {tokens[name]}"}
        response = httpx.post(f"{url}{path}", json=body, headers=headers, timeout=10)
        assert response.status_code == 201, response.text
        return str(response.json()["id"])

    first, bobs, second, shared = (
        post(name, "/v1/jobs", JOB) for name in ("ada", "bob", "ada", "api-token")
    )
    study = post("cy", "/v1/studies", {"name": "cy's study", "base": JOB, "replicates": 1})
    open_url = serve(open_processes, f"sqlite:///{tmp_path / 'open' / 'open.db'}")
    nobodys = httpx.post(f"{open_url}/v1/jobs", json=JOB, timeout=10).json()["id"]

    with browser_page(executable) as page:
        page.goto(f"{url}/")
        expect(page.locator("#token-role")).to_be_hidden()  # refused: no one yet
        page.get_by_label("Token", exact=True).fill(tokens["ada"])
        page.get_by_role("button", name="Save token").click()
        expect(page.locator("#token-role")).to_have_text("ada (submit)")

        # Everyone's jobs, each with who submitted it; a new one shows at once (the list is
        # followed with its long-poll).
        for job_id, name in ((first, "ada"), (second, "ada"), (bobs, "bob"),
                             (shared, "api-token")):  # fmt: skip
            by = page.locator(f'tr[data-job-id="{job_id}"] td.by')
            expect(by).to_have_text(name)
            expect(by).to_be_visible()
        expect(page.locator("#jobs-table th.by")).to_have_text("By")
        later = post("bob", "/v1/jobs", JOB)
        expect(page.locator(f'tr[data-job-id="{later}"] td.by')).to_have_text("bob")

        # The filter: exactly ada's jobs, newest first; an empty one shows everyone's.
        page.get_by_label("Submitted by", exact=True).fill("ada")
        page.get_by_role("button", name="Filter").click()
        expect(page).to_have_url(f"{url}/#/?submitted_by=ada")
        expect(page.locator("#jobs-count")).to_have_text("2 jobs submitted by ada")
        assert shown_jobs(page) == [second, first]
        page.get_by_label("Submitted by", exact=True).fill("nobody")
        page.get_by_role("button", name="Filter").click()
        expect(page.locator("#jobs-empty")).to_have_text("No jobs submitted by nobody.")
        page.get_by_label("Submitted by", exact=True).fill("")
        page.get_by_role("button", name="Filter").click()
        expect(page.locator("#jobs-count")).to_have_text("6 jobs")
        # A name in the column filters by it.
        page.locator(f'tr[data-job-id="{bobs}"]').get_by_role("button", name="bob").click()
        expect(page.locator("#jobs-count")).to_have_text("2 jobs submitted by bob")
        assert shown_jobs(page) == [later, bobs]
        expect(page.get_by_label("Submitted by", exact=True)).to_have_value("bob")

        # A job's page and a study's say who submitted it; the studies list has the column.
        page.goto(f"{url}/#/jobs/{first}")
        expect(page.locator("#job-submitter")).to_have_text("Submitted by ada")
        page.goto(f"{url}/#/jobs/{shared}")
        expect(page.locator("#job-submitter")).to_have_text("Submitted by api-token")
        page.get_by_role("link", name="Studies", exact=True).click()
        by = page.locator(f'tr[data-study-id="{study}"] td.by')
        expect(by).to_have_text("cy")
        expect(by).to_be_visible()
        page.goto(f"{url}/#/studies/{study}")
        expect(page.locator("#study-submitter")).to_have_text("Submitted by cy")

        # The shared token is the admin api-token.
        page.get_by_role("button", name="Forget token").click()
        page.get_by_label("Token", exact=True).fill(TOKEN)
        page.get_by_role("button", name="Save token").click()
        expect(page.locator("#token-role")).to_have_text("api-token (admin)")

        # A service without tokens: everyone is an anonymous admin, and nothing records who
        # submitted what (no "By" column; no "Submitted by" on a job's page).
        page.goto(f"{open_url}/")
        expect(page.locator("#token-role")).to_have_text("open service")
        expect(page.locator(f'tr[data-job-id="{nobodys}"]')).to_be_visible()
        expect(page.locator("#jobs-table th.by")).to_be_hidden()
        expect(page.locator(f'tr[data-job-id="{nobodys}"] td.by')).to_be_hidden()
        page.goto(f"{open_url}/#/jobs/{nobodys}")
        expect(page.locator("#job-title")).to_have_text(f"Job {nobodys[:8]}")
        expect(page.locator("#job-submitter")).to_be_hidden()
