"""The dashboard's studies, in a real headless Chromium (Debian's, driven by playwright) on a real
``slipevo serve`` and ``slipevo worker``.

The form starts a study (its name, replicates and a varied field with its values; the service's
422s shown next to the study's fields, a variant's next to its varied field); the study's page
lists its jobs with their variants' values and links to their pages; a job's page links its
study and names its variant; the Studies list follows the study (ETag long-poll) until it
finished; the study's page shows the summary as ``GET /v1/studies/{id}/summary`` has it (one row
per group; n, mean ± sd, median, best, the difference against the reference with its interval and
p; the note on the runs it leaves out) and both figures; its button cancels a study.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path
from typing import TYPE_CHECKING, Any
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
from subprocesses import Processes, free_port, upgraded, wait_for

if TYPE_CHECKING:
    from playwright.sync_api import Page, Request

#: A tiny study's base job, as the form's fields: 4 genomes, 2 generations, 5 s runs (and
#: dashboard_helpers.TINY_GRID's 4 × 4 starts).
TINY_FORM = {
    "Generations": "2",
    "Population": "4",
    "Seed": "3",
    "Scenario: t max (s)": "5",
    "Study name": "mass study",
}
#: The same study as a request body (for the study no worker runs).
QUEUED_STUDY = {
    "name": "cancelled study",
    "base": {
        "mode": "online",
        "criterion": "success_rate",
        "generations": 2,
        "population": 4,
        "grid": {
            "angles": {"min": 60, "max": 80, "count": 4},
            "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
        },
        "scenario": {"t_max": 5},
    },
    "replicates": 2,
}
#: The variants of the form's study: body.mass 70 and 80 (slowest), each with seeds 3 and 4.
VARIANTS = [{"body.mass": m, "seed": s} for m in (70.0, 80.0) for s in (3, 4)]
FINISHED = re.compile(r"^(succeeded|failed|cancelled)$")


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=FAST)
    yield running
    running.stop_all()


def fixed(value: float, digits: int = 2) -> str:
    """``value`` as JavaScript's ``toFixed`` writes it: the exact binary value rounded half
    away from zero (Python's format rounds a tie such as 15.625 to even)."""
    exact = Decimal(value).quantize(Decimal(1).scaleb(-digits), rounding=ROUND_HALF_UP)
    return f"{exact:.{digits}f}"


def signed(value: float) -> str:
    """A difference as the page writes it: '+1.25', '-0.50', '0.00'."""
    return f"{'+' if value > 0 else ''}{fixed(value)}"


def mean_sd(stats: dict[str, Any]) -> str:
    """'12.50 ± 3.20', or the mean alone without an sd."""
    if stats["sd"] is None:
        return fixed(stats["mean"])
    return f"{fixed(stats['mean'])} ± {fixed(stats['sd'])}"


@pytest.mark.slow
def test_a_study_from_the_form_to_its_summary(
    database_url: str, tmp_path: Path, processes: Processes
) -> None:
    """On SQLite and PostgreSQL (the conftest's ``database_url``): the studies' reads and
    long-polls differ between the two (service/api/polling.py)."""
    executable = chromium()
    from playwright.sync_api import expect

    upgraded(database_url)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    wait_for(lambda: healthy(url), 60, processes.output)
    api = httpx.Client(base_url=url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30)

    with browser_page(executable) as page:
        requests: list[Request] = []
        page.on("request", requests.append)
        page.add_init_script(f"localStorage.setItem('slipevo.apiToken', '{TOKEN}')")

        page.goto(f"{url}/#/studies")
        expect(page.locator("#studies-empty")).to_contain_text("No studies yet")
        expect(page.get_by_role("link", name="Studies", exact=True)).to_have_attribute(
            "aria-current", "page"
        )

        study_id = _starts_a_study_from_the_form(page)
        study = api.get(f"/v1/studies/{study_id}").json()
        assert [job["variant"] for job in study["jobs"]] == VARIANTS
        assert study["request"]["base"]["population"] == 4
        assert study["status"] == "queued"
        _shows_the_queued_study(page, study)
        _follows_the_list_with_the_long_poll(page, requests, study)

        # A job's page links its study and names its variant; its button cancels the last.
        last = study["jobs"][3]
        page.get_by_role("link", name="mass study").click()
        page.locator(f'#study-jobs-body tr[data-job-id="{last["job_id"]}"] a').click()
        expect(page).to_have_url(re.compile(rf"#/jobs/{last['job_id']}$"))
        expect(page.locator("#job-variant")).to_have_text("body.mass = 80, seed = 4")
        page.get_by_role("button", name="Cancel job").click()
        expect(page.locator("#job-status")).to_have_text("cancelled")
        page.locator("#job-study-link").click()
        expect(page).to_have_url(re.compile(rf"#/studies/{study_id}$"))
        last_row = page.locator(f'#study-jobs-body tr[data-job-id="{last["job_id"]}"]')
        expect(last_row.locator(".badge")).to_have_text("cancelled")

        # A job worker runs the other three; the Studies list follows the study to its end.
        worker = processes.start("worker", "--database-url", database_url, "--workers", "local")
        page.get_by_role("link", name="All studies").click()
        row = page.locator(f'tr[data-study-id="{study_id}"]')
        expect(row.locator(".badge")).to_have_text(FINISHED, timeout=120_000)
        study = api.get(f"/v1/studies/{study_id}").json()
        assert study["status"] == "cancelled", (study, processes.output())
        assert study["counts"]["succeeded"] == 3, study["counts"]
        expect(row.locator(".counts")).to_have_text("3 succeeded · 1 cancelled")
        expect(row.get_by_role("progressbar")).to_have_attribute(
            "aria-valuenow", str(study["progress"]["generation"])
        )

        row.get_by_role("link").click()
        _shows_the_summary_and_figures(page, api, study_id)
        _compares_with_another_group(page, api, study_id, tmp_path)

        # A job's link and back.
        first = study["jobs"][0]["job_id"]
        page.locator(f'#study-jobs-body tr[data-job-id="{first}"] a').click()
        expect(page.locator("#job-status")).to_have_text("succeeded")
        link = page.locator("#job-study-link")
        expect(link).to_have_attribute("href", f"#/studies/{study_id}")
        expect(page.locator("#job-variant")).to_have_text("body.mass = 70, seed = 3")
        page.go_back()
        expect(page.locator("#study-title")).to_have_text("mass study")
        expect(page.locator("#summary-success_rate tbody tr")).to_have_count(2)
        # The jobs list links a study's job to its study.
        page.get_by_role("link", name="Jobs", exact=True).click()
        listed = page.locator(f'tr[data-job-id="{first}"]')
        expect(listed.get_by_role("link", name="its study")).to_have_attribute(
            "href", f"#/studies/{study_id}"
        )

        # Without a worker a study stays queued; its button cancels it.
        worker.terminate()
        worker.wait(30)
        queued = api.post("/v1/studies", json=QUEUED_STUDY).json()["id"]
        page.goto(f"{url}/#/studies/{queued}")
        expect(page.locator("#study-status")).to_have_text("queued")
        page.get_by_role("button", name="Cancel study").click()
        expect(page.locator("#study-status")).to_have_text("cancelled")
        expect(page.get_by_role("button", name="Cancel study")).to_be_hidden()
        assert api.get(f"/v1/studies/{queued}").json()["status"] == "cancelled"
    api.close()


def _starts_a_study_from_the_form(page: Page) -> str:
    """Fill the form with the tiny study; the service's 422s (the study's replicates, then a
    variant's mass) show next to their fields; the study's id once it was started."""
    from playwright.sync_api import expect

    page.get_by_role("link", name="Jobs", exact=True).click()
    expect(page.locator("#job-form")).to_have_attribute("data-defaults", "loaded")
    for label, value in TINY_FORM.items():
        page.get_by_label(label, exact=True).fill(value)
    for selector, value in TINY_GRID.items():
        page.locator(selector).fill(value)
    page.get_by_label("Varied field", exact=True).select_option("body.mass")
    values = page.get_by_label("Values of body.mass", exact=True)
    replicates = page.get_by_label("Replicates (seeds)", exact=True)

    replicates.fill("0")
    values.fill("70, 80")
    page.get_by_role("button", name="Start study").click()
    expect(page.locator("#form-errors")).to_contain_text("The service refused the study")
    expect(page.locator("#form-errors")).to_contain_text("greater than or equal to 1")
    expect(replicates).to_have_attribute("aria-invalid", "true")

    replicates.fill("2")
    values.fill("70, -1")
    page.get_by_role("button", name="Start study").click()
    expect(page.locator("#form-errors")).to_contain_text("variant 2 (body.mass=-1")
    expect(values).to_have_attribute("aria-invalid", "true")
    expect(replicates).not_to_have_attribute("aria-invalid", "true")

    values.fill("70, 80")
    _sends_every_varied_field(page)
    page.get_by_role("button", name="Start study").click()
    expect(page).to_have_url(re.compile(r"#/studies/[^/]+$"))
    return page.url.rsplit("/", 1)[1]


def _sends_every_varied_field(page: Page) -> None:
    """Two more varied fields: a terrain set's lists ("a ; b, c") and words; the request has
    all three in the rows' order; a variant the service refuses (a mode that is none) shows at
    its field's values; removed, the rows are gone from the request."""
    from playwright.sync_api import expect

    for path, text in (("scenario.step_heights", "0 ; 0, -0.5"), ("mode", "online, sideways")):
        page.get_by_role("button", name="Add a varied field").click()
        page.get_by_label("Varied field", exact=True).last.select_option(path)
        page.get_by_label(f"Values of {path}", exact=True).fill(text)
    with page.expect_request(
        lambda r: r.method == "POST" and r.url.endswith("/v1/studies")
    ) as sent:
        page.get_by_role("button", name="Start study").click()
    body = sent.value.post_data_json
    assert body is not None
    assert body["vary"] == {
        "body.mass": [70, 80],
        "scenario.step_heights": [[0], [0, -0.5]],
        "mode": ["online", "sideways"],
    }
    assert body["replicates"] == 2
    assert "name" not in body["base"]
    mode = page.get_by_label("Values of mode", exact=True)
    expect(mode).to_have_attribute("aria-invalid", "true")
    expect(page.locator("#form-errors")).to_contain_text("mode=sideways")
    for _ in range(2):
        page.get_by_role("button", name="Remove this varied field").last.click()
    expect(page.get_by_label("Varied field", exact=True)).to_have_count(1)


def _shows_the_queued_study(page: Page, study: dict[str, Any]) -> None:
    """The study's page: its name, status, counts and request; a row per job with its
    variant's values and a link to its page."""
    from playwright.sync_api import expect

    expect(page.locator("#study-title")).to_have_text("mass study")
    expect(page.locator("#study-status")).to_have_text("queued")
    expect(page.locator("#study-counts")).to_have_text("4 jobs: 4 queued")
    expect(page.locator("#study-request")).to_contain_text("Varies body.mass")
    expect(page.locator("#study-request")).to_contain_text("70 · 80")
    expect(page.locator("#study-jobs-head th")).to_have_text(
        ["Job", "body.mass", "seed", "Status", "Progress", "Best success", "Mean recovery"]
    )
    rows = page.locator("#study-jobs-body tr")
    expect(rows).to_have_count(4)
    for i, job in enumerate(study["jobs"]):
        cells = rows.nth(i).locator("td")
        expect(cells.nth(0).get_by_role("link")).to_have_attribute(
            "href", f"#/jobs/{job['job_id']}"
        )
        expect(cells.nth(1)).to_have_text(f"{job['variant']['body.mass']:g}")
        expect(cells.nth(2)).to_have_text(str(job["variant"]["seed"]))
    expect(page.get_by_role("button", name="Cancel study")).to_be_visible()


def _follows_the_list_with_the_long_poll(
    page: Page, requests: list[Request], study: dict[str, Any]
) -> None:
    """The Studies list shows the study; unchanged, it costs one held request (If-None-Match,
    ?wait=), not a request a second."""
    from playwright.sync_api import expect

    before = len(requests)
    page.get_by_role("link", name="Studies", exact=True).click()
    row = page.locator(f'tr[data-study-id="{study["id"]}"]')
    expect(row.get_by_role("link")).to_have_text("mass study")
    expect(row.locator(".badge")).to_have_text("queued")
    expect(row.locator(".counts")).to_have_text("4 queued")
    page.wait_for_timeout(3_000)
    reads = [r for r in requests[before:] if urlsplit(r.url).path == "/v1/studies"]
    assert len(reads) == 2, [r.url for r in reads]
    assert "if-none-match" not in reads[0].headers
    assert "if-none-match" in reads[1].headers
    assert parse_qs(urlsplit(reads[1].url).query) == {"limit": ["50"], "wait": ["25"]}


def _shows_the_summary_and_figures(page: Page, api: httpx.Client, study_id: str) -> None:
    """The summary table is the API's summary (a group of two runs, one of one: its last job
    was cancelled, which the note says), and both figures load."""
    from playwright.sync_api import expect

    expect(page.locator("#study-status")).to_have_text("cancelled")
    summary = api.get(f"/v1/studies/{study_id}/summary").json()
    assert [g["n"] for g in summary["groups"]] == [2, 1], summary
    assert summary["runs_finished"] == 3 and summary["note"], summary
    expect(page.locator("#summary-note")).to_contain_text("3 of 4")
    expect(page.locator("#summary-note")).to_contain_text("1 failed or cancelled")
    for figure in ("success_rate", "mean_recovery"):
        rows = page.locator(f"#summary-{figure} tbody tr")
        expect(rows).to_have_count(2)
        for i, group in enumerate(summary["groups"]):
            cells = rows.nth(i).locator("th, td")
            stats = group[figure]
            expect(cells.nth(0)).to_have_text(f"body.mass = {group['values']['body.mass']:g}")
            expect(cells.nth(1)).to_have_text(f"{group['n']} / 2")
            expect(cells.nth(2)).to_have_text(mean_sd(stats))
            expect(cells.nth(3)).to_have_text(fixed(stats["median"]))
            expect(cells.nth(4).get_by_role("link")).to_have_attribute(
                "href", f"#/jobs/{group['best']['job_id']}"
            )
            expect(cells.nth(4)).to_have_text(fixed(group["best"][figure]))
            if group["versus_reference"] is None:
                expect(cells.nth(5)).to_have_text("reference")
                continue
            versus = group["versus_reference"][figure]
            interval = f"{signed(versus['ci_low'])}, {signed(versus['ci_high'])}"
            expect(cells.nth(5)).to_have_text(f"{signed(versus['difference'])} [{interval}]")
            p = versus["p_value"]
            expect(cells.nth(6)).to_have_text("< 0.001" if p < 0.001 else fixed(p, 3))
    expect(page.locator("#summary-best a")).to_have_attribute(
        "href", f"#/jobs/{summary['best']['job_id']}"
    )
    for image in ("curves-img", "boxes-img"):
        page.wait_for_function(IMAGE_SHOWN, arg=image, timeout=60_000)
    shown = page.evaluate(
        """() => ["curves-img", "boxes-img"].map((id) => {
            const img = document.getElementById(id);
            return [img.naturalWidth, img.src.slice(0, 5)];
        })"""
    )
    assert shown == [[PLOT_WIDTH, "blob:"], [PLOT_WIDTH, "blob:"]]


def _compares_with_another_group(page: Page, api: httpx.Client, study_id: str, tmp: Path) -> None:
    """Choose the second group to compare with: the first is compared with it as
    ``?reference=1`` has it; the CSV download is that summary's CSV (fetched with the token)."""
    from playwright.sync_api import expect

    page.get_by_label("Compare with", exact=True).select_option(label="body.mass = 80")
    summary = api.get(f"/v1/studies/{study_id}/summary", params={"reference": 1}).json()
    versus = summary["groups"][0]["versus_reference"]["success_rate"]
    interval = f"{signed(versus['ci_low'])}, {signed(versus['ci_high'])}"
    cells = page.locator("#summary-success_rate tbody tr").nth(0).locator("th, td")
    expect(cells.nth(5)).to_have_text(f"{signed(versus['difference'])} [{interval}]")
    expect(page.locator("#summary-success_rate tbody tr").nth(1).locator("td").nth(4)).to_have_text(
        "reference"
    )
    with page.expect_download() as download:
        page.get_by_role("link", name="Download CSV").click()
    saved = tmp / "summary.csv"
    download.value.save_as(saved)
    assert download.value.suggested_filename == f"slipevo-study-{study_id}-summary.csv"
    csv = api.get(f"/v1/studies/{study_id}/summary", params={"format": "csv", "reference": 1})
    assert saved.read_text() == csv.text
