"""The web dashboard at ``/``.

- the page and its ES modules are served, with JavaScript's content type, without the API token
  (the API itself still wants it); the modules import only each other (no dependency, no build
  step) and are all package data; the submit form's defaults and bounds are the API's
  (``GET /v1/defaults``);
- in a real headless Chromium (Debian's, driven by playwright) on a real ``slipevo serve`` and
  ``slipevo worker``: the page asks for the token, shows the empty job list, reports a 422 next
  to the form, submits a tiny job (with a body and an adapt of its own: the form's body and
  rules inputs are those ``GET /v1/defaults`` lists), follows it to ``succeeded`` in the list
  and shows its best rule set (read from the API's ``rendering``), fitness curve and stability
  map (loaded with the token: fetch → blob → object URL); downloads its JSON and its CSV (with
  the token); follows a job with the ETag long-poll (one held request, not a poll a second; none
  while hidden) and sees a change made elsewhere; cancels a job with its button; and after
  failed requests asks again after growing pauses.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
import time
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import parse_qs, urlsplit

import httpx
import pytest
from dashboard_helpers import (
    FAST,
    IMAGE_SHOWN,
    PLOT_WIDTH,
    TINY_GRID,
    TOKEN,
    browser_page,
    chromium,
    healthy,
)
from fastapi.testclient import TestClient
from pydantic import SecretStr
from subprocesses import Processes, free_port, upgraded, wait_for

import sim
from service.app import create_app
from service.schemas.jobs import JobCreate
from service.settings import ServiceSettings
from sim.settings import settings_of
from worker.settings import EvolutionSettings

if TYPE_CHECKING:
    from playwright.sync_api import Page, Request, Route

ROOT = Path(__file__).resolve().parents[2]
STATIC = ROOT / "service" / "dashboard"
#: What a module may import: another module of the folder, by a relative path.
IMPORT = re.compile(r'^import [^;]*? from "([^"]+)";$', re.MULTILINE | re.DOTALL)
#: A tiny job, as the form's fields: a 4 × 4 grid, 6 genomes, 2 generations, 10 s runs.
TINY_FORM = {
    "Generations": "2",
    "Population": "6",
    "Seed": "3",
    "Name": "dashboard test",
    "Scenario: t max (s)": "10",
    "Scenario: step time (s)": "4",
    "Scenario: step heights (m)": "0, -0.5",
}
#: A tiny job as a request body (for the jobs no worker runs).
QUEUED_JOB = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 6,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 4},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
    },
    "scenario": {"t_max": 10},
}
#: A rendering unlike any genome's (the page must show the API's, not one of its own).
OTHER_RENDERING = (
    "angle: Increase, rise Fixed 0.99, fall Unfixed 0.01; "
    "stiffness: Decrease, rise Unfixed 0.77, fall Fixed 0.66"
)
#: Make the page as hidden (or visible) as a background tab is, for its scripts.
SET_VISIBILITY = """(state) => {
    Object.defineProperty(document, "visibilityState", { configurable: true, get: () => state });
    document.dispatchEvent(new Event("visibilitychange"));
}"""


# ---- without a browser -------------------------------------------------------------------


def test_the_page_and_its_files_need_no_token(tmp_path: Path) -> None:
    database_url = upgraded(f"sqlite:///{tmp_path / 'slipevo.db'}")
    settings = ServiceSettings(database_url=database_url, api_token=SecretStr(TOKEN))
    with TestClient(create_app(settings)) as client:
        page = client.get("/")
        assert page.status_code == 200
        assert page.headers["content-type"].startswith("text/html")
        assert '<script type="module" src="/static/main.js"></script>' in page.text
        assert '<link rel="stylesheet" href="/static/style.css">' in page.text
        assert "<title>slipevo dashboard</title>" in page.text

        for module in sorted(STATIC.glob("*.js")):
            script = client.get(f"/static/{module.name}")
            assert script.status_code == 200, module.name
            assert script.headers["content-type"] == "text/javascript; charset=utf-8"
            assert script.headers["cache-control"] == "no-cache"
            assert script.text == module.read_text()
            again = client.get(
                f"/static/{module.name}", headers={"If-None-Match": script.headers["etag"]}
            )
            assert again.status_code == 304
        style = client.get("/static/style.css")
        assert style.status_code == 200
        assert style.headers["content-type"].startswith("text/css")
        assert client.get("/static/index.html").headers["content-type"].startswith("text/html")

        assert client.get("/static/no-such-file.js").status_code == 404
        assert client.get("/v1/jobs").status_code == 401  # the API still wants the token
        headers = {"Authorization": f"Bearer {TOKEN}"}
        assert client.get("/v1/jobs", headers=headers).status_code == 200
        assert "/" not in client.get("/openapi.json", headers=headers).json()["paths"]


def test_the_modules_import_only_each_other_and_are_package_data() -> None:
    """Every module main.js imports (and theirs) is a file of service/dashboard, named by a relative
    path (the browser loads it: nothing to install or build); every module is imported; the
    package data (pyproject.toml) holds every file of the folder."""
    modules = {path.name: path.read_text() for path in STATIC.glob("*.js")}
    reached, todo = set(), ["main.js"]
    while todo:
        name = todo.pop()
        reached.add(name)
        text = modules[name]
        specifiers = IMPORT.findall(text)
        assert len(specifiers) == text.count("import "), name  # no other import form
        for specifier in specifiers:
            assert specifier.startswith("./") and specifier[2:] in modules, (name, specifier)
            if specifier[2:] not in reached:
                todo.append(specifier[2:])
    assert reached == set(modules)
    assert "app.js" not in modules  # the one-script dashboard is gone
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = package_data["package-data"]["service"]
    for path in STATIC.rglob("*"):
        if path.is_file():
            relative = path.relative_to(ROOT / "service")
            assert any(relative.match(pattern) for pattern in patterns), relative


def test_the_form_takes_its_fields_defaults_and_bounds_from_the_api(tmp_path: Path) -> None:
    """The page states no field, default or bound of its own: form.js builds the job's controls
    from ``GET /v1/defaults`` (every field of JobCreate with its kind, choices, default and
    bounds; generations those of the evolution settings); the page's own controls are the
    study's (StudyCreate's name and replicates)."""
    html = (STATIC / "index.html").read_text()
    controls = re.findall(r"<(?:input|select) [^>]*>", html)
    every = {loc: tag for tag in controls if (loc := _attribute(tag, "data-loc")) is not None}
    assert set(every) == {"study.name", "study.replicates"}
    for loc, tag in every.items():
        assert _attribute(tag, "value") in (None, ""), loc
        assert _attribute(tag, "min") is None and _attribute(tag, "max") is None, loc
    assert " selected" not in html and "<option" not in html
    script = (STATIC / "form.js").read_text()
    assert 'api("/v1/defaults")' in script and "control.defaultValue" in script
    database_url = upgraded(f"sqlite:///{tmp_path / 'slipevo.db'}")
    with TestClient(create_app(ServiceSettings(database_url=database_url))) as client:
        defaults = client.get("/v1/defaults").json()
    job = defaults["job"]
    assert JobCreate.model_validate(job).to_settings() == EvolutionSettings()
    assert set(defaults["fields"]) >= {"mode", "criterion", "generations", "name", "body.mass"}
    for path in defaults["fields"]:  # named by the API alone, not by the page or its script
        assert f'"{path}"' not in script and f'"{path}"' not in html, path


def _attribute(tag: str, name: str) -> str | None:
    match = re.search(rf'\s{name}="([^"]*)"', tag)
    return match.group(1) if match else None


# ---- in a real browser -------------------------------------------------------------------


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=FAST)
    yield running
    running.stop_all()


@pytest.mark.slow
def test_a_job_from_the_form_to_its_results(tmp_path: Path, processes: Processes) -> None:
    executable = chromium()
    from playwright.sync_api import expect

    database_url = upgraded(f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}")
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    wait_for(lambda: healthy(url), 60, processes.output)
    worker = processes.start("worker", "--database-url", database_url, "--workers", "local")
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=10)

    with browser_page(executable) as page:
        requests: list[Request] = []
        page.on("request", requests.append)
        page.goto(f"{url}/")
        expect(page).to_have_title("slipevo dashboard")

        # The API wants the token: the page asks for it (again for a wrong one), then shows
        # the empty list.
        page.get_by_label("Token", exact=True).fill("not-the-token")
        page.get_by_role("button", name="Save token").click()
        expect(page.locator("#token-message")).to_contain_text("refused")
        page.get_by_label("Token", exact=True).fill(TOKEN)
        page.get_by_role("button", name="Save token").click()
        expect(page.locator("#token-panel")).to_be_hidden()
        expect(page.locator("#jobs-empty")).to_contain_text("No jobs yet")
        # The form's defaults are the service's (GET /v1/defaults), not the page's.
        generations = page.get_by_label("Generations", exact=True)
        expect(generations).to_have_value(str(EvolutionSettings().generations))
        expect(page.get_by_label("Population", exact=True)).to_have_attribute("min", "4")
        assert page.evaluate("localStorage.getItem('slipevo.apiToken')") == TOKEN

        # A refused job: the service's 422 is shown next to the field.
        for label, value in TINY_FORM.items():
            page.get_by_label(label, exact=True).fill(value)
        for selector, value in TINY_GRID.items():
            page.locator(selector).fill(value)
        page.get_by_label("Population", exact=True).fill("2")
        page.get_by_role("button", name="Submit job").click()
        expect(page.locator("#form-errors")).to_contain_text("greater than or equal to 4")
        expect(page.get_by_label("Population", exact=True)).to_have_attribute(
            "aria-invalid", "true"
        )
        expect(page.locator("#f-population + .field-error")).to_be_visible()

        # The model's settings: one input per body and rules setting of GET /v1/defaults.
        mass = page.get_by_label("Body: mass (kg)", exact=True)
        expect(mass).to_have_value(f"{sim.Body().mass:g}")
        expect(mass).to_have_attribute("min", f"{settings_of(sim.Body)['mass'][1].request.ge:g}")
        expect(page.get_by_label("Rules: max episodes", exact=True)).to_have_value(
            str(sim.Rules().max_episodes)
        )
        page.get_by_label("Adapt", exact=True).select_option("angle")
        mass.fill("70")

        # The tiny job: submitted, then its page.
        page.get_by_label("Population", exact=True).fill("6")
        page.get_by_role("button", name="Submit job").click()
        expect(page).to_have_url(re.compile(r"#/jobs/[^/]+$"))
        job_id = page.url.rsplit("/", 1)[1]
        expect(page.locator("#job-title")).to_have_text("dashboard test")
        expect(page.locator("#job-settings")).to_contain_text("70 kg, leg 1 m")

        # In the list, live, until it succeeded.
        page.get_by_role("link", name="All jobs").click()
        row = page.locator(f'tr[data-job-id="{job_id}"]')
        expect(row).to_be_visible()
        expect(row.get_by_role("link")).to_have_text("dashboard test")
        finished = re.compile(r"^(succeeded|failed|cancelled)$")
        expect(row.locator(".badge")).to_have_text(finished, timeout=90_000)
        job = api.get(f"/v1/jobs/{job_id}").json()
        assert job["status"] == "succeeded", (job, processes.output())
        assert job["settings"]["adapt"] == "angle"
        assert job["settings"]["body"] == dataclasses.asdict(sim.Body(mass=70))
        assert job["settings"]["rules"] == dataclasses.asdict(sim.Rules())
        expect(row.locator(".badge")).to_have_text("succeeded")
        expect(row.get_by_role("progressbar")).to_have_attribute("aria-valuenow", "2")
        expect(row.get_by_role("progressbar")).to_contain_text("2 / 2")

        # Its page: the best rule set and both figures.
        row.get_by_role("link").click()
        expect(page.locator("#job-status")).to_have_text("succeeded")
        best = api.get(f"/v1/jobs/{job_id}/best").json()
        expect(page.locator("#best-rendering")).to_have_text(best["rendering"])
        assert re.match(r"angle: (Increase|Decrease), rise (Fixed|Unfixed) ", best["rendering"])
        table = page.locator("#best-table")
        expect(table.get_by_role("row")).to_have_count(3)
        expect(table).to_contain_text("Angle of attack")
        expect(table).to_contain_text("Leg stiffness")
        expect(page.locator("#best-success")).to_have_text(f"{best['success_rate']:.2f} %")
        # A terrain set: the figures per terrain, as /best has them.
        assert [t["step_height"] for t in best["terrains"]] == [0.0, -0.5]
        terrains = page.locator("#best-terrains")
        expect(terrains.get_by_role("row")).to_have_count(3)
        for i, terrain in enumerate(best["terrains"]):
            row = terrains.get_by_role("row").nth(i + 1)
            expect(row.locator("th")).to_have_text(f"{terrain['step_height']:g} m")
            expect(row.locator("td").first).to_have_text(f"{terrain['success_rate']:.2f} %")
        expect(page.locator("#job-settings")).to_contain_text("terrain set: steps of 0, -0.5 m")
        expect(page.get_by_role("button", name="Download JSON")).to_be_visible()
        expect(page.get_by_role("link", name="Download CSV")).to_have_attribute(
            "href", f"/v1/jobs/{job_id}/best?format=csv"
        )
        for image in ("fitness-img", "map-img"):
            page.wait_for_function(IMAGE_SHOWN, arg=image, timeout=60_000)
        shown = page.evaluate(
            """() => ["fitness-img", "map-img"].map((id) => {
                const img = document.getElementById(id);
                return [img.naturalWidth, img.src.slice(0, 5)];
            })"""
        )
        assert shown == [[PLOT_WIDTH, "blob:"], [PLOT_WIDTH, "blob:"]], processes.output()
        expect(page.locator("#map-placeholder")).to_be_hidden()

        # The JSON download is the /best document.
        with page.expect_download() as download:
            page.get_by_role("button", name="Download JSON").click()
        saved = tmp_path / "best.json"
        download.value.save_as(saved)
        assert download.value.suggested_filename == f"slipevo-{job_id}-best.json"
        assert json.loads(saved.read_text()) == best

        # The CSV download is /best?format=csv, fetched with the token.
        with page.expect_download() as download:
            page.get_by_role("link", name="Download CSV").click()
        saved = tmp_path / "best.csv"
        download.value.save_as(saved)
        assert download.value.suggested_filename == f"slipevo-{job_id}-best.csv"
        assert saved.read_text() == api.get(f"/v1/jobs/{job_id}/best?format=csv").text
        _shows_the_rendering_of_the_api(page, job_id)

        # Without a worker, two more jobs stay queued: one followed, one cancelled.
        worker.terminate()
        worker.wait(30)
        followed, cancelled = (
            api.post("/v1/jobs", json={**QUEUED_JOB, "name": name}).json()["id"]
            for name in ("followed", "cancelled")
        )
        _follows_a_job_with_the_long_poll(page, api, requests, url, followed)
        page.goto(f"{url}/#/jobs/{cancelled}")
        expect(page.locator("#job-title")).to_have_text("cancelled")
        expect(page.locator("#job-status")).to_have_text("queued")
        page.get_by_role("button", name="Cancel job").click()
        expect(page.locator("#job-status")).to_have_text("cancelled")
        expect(page.get_by_role("button", name="Cancel job")).to_be_hidden()
        assert api.get(f"/v1/jobs/{cancelled}").json()["cancel_requested"] is True
        _asks_again_after_growing_pauses(page, cancelled)
    api.close()


def _shows_the_rendering_of_the_api(page: Page, job_id: str) -> None:
    """The best rule set's text and table are the ``rendering`` of ``GET …/best`` (here one
    that no genome of the page's has), not a reading of the genes."""
    from playwright.sync_api import expect

    def other_rendering(route: Route) -> None:
        response = route.fetch()
        route.fulfill(response=response, json={**response.json(), "rendering": OTHER_RENDERING})

    best = f"**/v1/jobs/{job_id}/best"
    page.route(best, other_rendering)
    page.reload()
    expect(page.locator("#best-rendering")).to_have_text(OTHER_RENDERING)
    rows = page.locator("#best-table tbody tr")
    expect(rows.nth(0).locator("th, td")).to_have_text(
        ["Angle of attack", "Increase", "Fixed 0.99", "Unfixed 0.01"]
    )
    expect(rows.nth(1).locator("th, td")).to_have_text(
        ["Leg stiffness", "Decrease", "Unfixed 0.77", "Fixed 0.66"]
    )
    page.unroute(best)


def _follows_a_job_with_the_long_poll(
    page: Page, api: httpx.Client, requests: list[Request], url: str, job_id: str
) -> None:
    """An unchanged job costs one held request (If-None-Match, ?wait=), not a request a
    second, and none while the page is hidden; a change made elsewhere shows at once."""
    from playwright.sync_api import expect

    page.goto(f"{url}/#/jobs/{job_id}")
    expect(page.locator("#job-status")).to_have_text("queued")
    expect(page.get_by_role("button", name="Cancel job")).to_be_visible()
    page.wait_for_timeout(3_000)  # the window in which a poller would have asked again and again
    reads = [r for r in requests if urlsplit(r.url).path == f"/v1/jobs/{job_id}"]
    assert len(reads) == 2, [r.url for r in reads]
    assert "if-none-match" not in reads[0].headers
    assert reads[1].headers["if-none-match"] == api.get(f"/v1/jobs/{job_id}").headers["etag"]
    assert parse_qs(urlsplit(reads[1].url).query) == {"wait": ["25"]}
    # Hidden, the page gives the held request back and asks nothing; shown, it asks again.
    page.evaluate(SET_VISIBILITY, "hidden")
    page.wait_for_timeout(1_500)
    assert reads[1].failure is not None
    assert [r for r in requests if urlsplit(r.url).path == f"/v1/jobs/{job_id}"] == reads
    with page.expect_request(lambda r: urlsplit(r.url).path == f"/v1/jobs/{job_id}") as again:
        page.evaluate(SET_VISIBILITY, "visible")
    assert again.value.headers["if-none-match"] == reads[1].headers["if-none-match"]
    assert api.post(f"/v1/jobs/{job_id}/cancel").json()["status"] == "cancelled"
    expect(page.locator("#job-status")).to_have_text("cancelled", timeout=5_000)


def _asks_again_after_growing_pauses(page: Page, newest_job: str) -> None:
    """The list's requests fail three times (no answer): the page says so, asks again after
    1 s, then 2 s, then shows the list (and no error)."""
    from playwright.sync_api import expect

    failed: list[float] = []

    def refuse(route: Route) -> None:
        if len(failed) < 3:
            failed.append(time.monotonic())
            route.abort()
        else:
            route.continue_()

    page.route(re.compile(r"/v1/jobs\?limit=50"), refuse)
    page.get_by_role("link", name="All jobs").click()
    expect(page.locator("#global-message")).to_contain_text("the service does not answer")
    expect(page.locator(f'tr[data-job-id="{newest_job}"]')).to_be_visible(timeout=20_000)
    expect(page.locator("#global-message")).to_be_hidden()
    pauses = [later - earlier for earlier, later in itertools.pairwise(failed)]
    assert len(pauses) == 2 and pauses[0] >= 0.9 and pauses[1] >= 1.9, pauses
    page.unroute(re.compile(r"/v1/jobs\?limit=50"))
