"""The dashboard's Workers page, in a real headless Chromium (Debian's, driven by playwright) on
a real ``slipevo serve --no-worker`` and ``slipevo worker`` (SQLite): no worker yet; a worker
that runs a job shows as alive with the job it holds (a link to the job's page), its host, PID,
version and kind; after SIGTERM it shows as gone with when; the page asks ``GET /v1/workers``
again every few seconds, no more often."""

from __future__ import annotations

import re
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import httpx
import pytest
from dashboard_helpers import FAST, TOKEN, browser_page, chromium, healthy
from small import slow_offline
from subprocesses import Processes, free_port, upgraded, wait_for

from service.store import Store

if TYPE_CHECKING:
    from playwright.sync_api import Request

#: The page's refresh period (service/dashboard/workers.js REFRESH_MS), s.
REFRESH = 3.0


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env={**FAST, "SLIPEVO_WORKER_NICE": "0"})
    yield running
    running.stop_all()


@pytest.mark.slow
def test_the_workers_page_shows_alive_and_gone_workers(
    tmp_path: Path, processes: Processes
) -> None:
    executable = chromium()
    from playwright.sync_api import expect

    database_url = upgraded(f"sqlite:///{tmp_path / 'slipevo.db'}")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    wait_for(lambda: healthy(url), 60, processes.output)
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30)
    store = Store.open(database_url)
    with browser_page(executable, height=900) as page:
        asked: list[float] = []

        def seen(request: Request) -> None:
            if request.url.endswith("/v1/workers"):
                asked.append(time.monotonic())

        page.on("request", seen)
        page.add_init_script(f"localStorage.setItem('slipevo.apiToken', '{TOKEN}')")

        page.goto(f"{url}/#/workers")
        expect(page.locator("#workers-empty")).to_contain_text("No worker alive")
        link = page.get_by_role("link", name="Workers", exact=True)
        expect(link).to_have_attribute("aria-current", "page")

        job = store.create_job(slow_offline(seed=5, population=16, starts=20, generations=40))[0]
        worker = processes.start(
            "worker", "--database-url", database_url, "--workers", "local", "--concurrency", "2"
        )
        held = lambda: [w for w in api.get("/v1/workers").json()["data"] if w["jobs"]]  # noqa: E731
        (listed,) = wait_for(held, 120, processes.output)
        row = page.locator(f'#workers-body tr[data-worker-id="{listed["id"]}"]')
        expect(row.locator(".badge")).to_have_text("alive")
        expect(row).to_contain_text(f"pid {worker.pid}")
        expect(row).to_contain_text(f"slipevo {listed['version']}")
        expect(row).to_contain_text("local")
        expect(row).to_contain_text("1 / 2")
        expect(page.locator("#workers-count")).to_have_text("1 alive, 0 gone")
        job_link = row.get_by_role("link", name=job.id[:8])
        expect(job_link).to_have_attribute("href", f"#/jobs/{job.id}")

        worker.send_signal(signal.SIGTERM)
        assert worker.wait(60) == 0, processes.log(worker)
        expect(row.locator(".badge")).to_have_text("gone", timeout=3 * REFRESH * 1000)
        expect(row).to_contain_text("0 / 2")
        expect(row).to_contain_text("gone ")
        expect(page.locator("#workers-count")).to_have_text("0 alive, 1 gone")

        expect(row.get_by_role("link")).to_have_count(0)  # it holds no job any more
        assert len(asked) >= 3, asked  # asked again, and on average once a period (the
        # test sees a request when it next talks to the browser: a gap alone may be short)
        assert (asked[-1] - asked[0]) / (len(asked) - 1) > REFRESH * 0.8, asked
        page.goto(f"{url}/#/studies")
        expect(page.get_by_role("link", name="Studies", exact=True)).to_have_attribute(
            "aria-current", "page"
        )
        count = len(asked)
        time.sleep(REFRESH * 1.5)
        assert len(asked) == count  # another page: the workers are not asked any more
    store.close()
    assert re.match(r"^\d", listed["version"])
