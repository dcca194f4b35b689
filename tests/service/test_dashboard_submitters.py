"""Who submitted what on the dashboard, in a real headless Chromium (Debian's, driven by
playwright) on a real ``slipevo serve``: the top bar shows who the token is (``GET /v1/me``:
"NAME (role)", or "open service" on a service without tokens); the job and study lists gain a
"By" column once a row has a submitter (followed live: the column appears when the list
changes); the job list filters by submitter (its form, or a name in the column) to exactly that
submitter's jobs; a job's and a study's page say who submitted it.

The submitters are given with a plain SQL UPDATE of ``jobs.submitted_by`` and
``studies.submitted_by`` on the server's database: what the page shows must be what the columns
hold, whoever wrote them.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import httpx
import pytest
from dashboard_helpers import CHROMIUM_ARGS, FAST, TOKEN, chromium, healthy
from sqlalchemy import update
from subprocesses import Processes, free_port, upgraded, wait_for

from service import db
from service.models import JobRow, StudyRow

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


def submitted(database_url: str, name: str, *ids: str, studies: tuple[str, ...] = ()) -> None:
    """Record ``name`` as the submitter of the jobs ``ids`` and of the ``studies`` and their
    jobs: a plain SQL UPDATE on the server's database."""
    engine = db.make_engine(database_url)
    try:
        with db.writer(engine).begin() as connection:
            connection.execute(update(JobRow).where(JobRow.id.in_(ids)).values(submitted_by=name))
            for table, column in ((StudyRow, StudyRow.id), (JobRow, JobRow.study_id)):
                connection.execute(
                    update(table).where(column.in_(studies)).values(submitted_by=name)
                )
    finally:
        engine.dispose()


def shown_jobs(page: Page) -> list[str]:
    """The ids of the job list's rows, in order."""
    rows = page.locator("#jobs-body tr[data-job-id]")
    return [rows.nth(i).get_attribute("data-job-id") or "" for i in range(rows.count())]


@pytest.mark.slow
def test_the_dashboard_shows_who_submitted_what(
    tmp_path: Path, processes: Processes, open_processes: Processes
) -> None:
    executable = chromium()
    from playwright.sync_api import expect, sync_playwright

    database_url = f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    url = serve(processes, database_url)
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=10)

    def post(path: str, body: dict[str, Any]) -> str:
        response = api.post(path, json=body)
        assert response.status_code == 201, response.text
        return str(response.json()["id"])

    first, bobs, second, nobodys = (post("/v1/jobs", JOB) for _ in range(4))
    study = post("/v1/studies", {"name": "cy's study", "base": JOB, "replicates": 1})
    open_url = serve(open_processes, f"sqlite:///{tmp_path / 'open' / 'open.db'}")

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=executable, headless=True, args=CHROMIUM_ARGS
        )
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 1000})
            page.set_default_timeout(15_000)
            errors: list[str] = []
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.goto(f"{url}/")
            expect(page.locator("#token-role")).to_be_hidden()  # refused: no one yet
            page.get_by_label("Token", exact=True).fill(TOKEN)
            page.get_by_role("button", name="Save token").click()
            expect(page.locator("#token-role")).to_have_text("api-token (admin)")

            # No submitter yet: no "By" column; once the columns say who, the list (followed
            # with its long-poll) shows it.
            expect(page.locator(f'tr[data-job-id="{nobodys}"]')).to_be_visible()
            expect(page.locator("#jobs-table th.by")).to_be_hidden()
            submitted(database_url, "ada", first, second)
            submitted(database_url, "bob", bobs)
            submitted(database_url, "cy", studies=(study,))
            expect(page.locator("#jobs-table th.by")).to_have_text("By", timeout=10_000)
            for job_id, name in ((first, "ada"), (second, "ada"), (bobs, "bob"), (nobodys, "—")):
                by = page.locator(f'tr[data-job-id="{job_id}"] td.by')
                expect(by).to_have_text(name)
                expect(by).to_be_visible()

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
            expect(page.locator("#jobs-count")).to_have_text("5 jobs")
            # A name in the column filters by it.
            page.locator(f'tr[data-job-id="{bobs}"]').get_by_role("button", name="bob").click()
            expect(page.locator("#jobs-count")).to_have_text("1 job submitted by bob")
            assert shown_jobs(page) == [bobs]
            expect(page.get_by_label("Submitted by", exact=True)).to_have_value("bob")

            # A job's page and a study's say who submitted it; the studies list has the column.
            page.goto(f"{url}/#/jobs/{first}")
            expect(page.locator("#job-submitter")).to_have_text("Submitted by ada")
            page.goto(f"{url}/#/jobs/{nobodys}")
            expect(page.locator("#job-title")).to_have_text(f"Job {nobodys[:8]}")
            expect(page.locator("#job-submitter")).to_be_hidden()
            page.get_by_role("link", name="Studies", exact=True).click()
            by = page.locator(f'tr[data-study-id="{study}"] td.by')
            expect(by).to_have_text("cy")
            expect(by).to_be_visible()
            page.goto(f"{url}/#/studies/{study}")
            expect(page.locator("#study-submitter")).to_have_text("Submitted by cy")

            # A service without tokens: everyone is an anonymous admin.
            page.goto(f"{open_url}/")
            expect(page.locator("#token-role")).to_have_text("open service")
            expect(page.locator("#jobs-empty")).to_contain_text("No jobs yet")
            assert errors == []
        finally:
            browser.close()
