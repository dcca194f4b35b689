"""Helpers of the dashboard's browser tests (imported as ``dashboard_helpers``): the test
token and job-worker settings, Debian's chromium and its arguments, the tiny grid as the form's
inputs, a server's health check and a page of the browser."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import httpx
import pytest

if TYPE_CHECKING:
    from playwright.sync_api import Page

TOKEN = "dashboard-test-token"
#: Job-worker settings that keep the test's job moving quickly.
FAST = {
    "SLIPEVO_LEASE_SECONDS": "5",
    "SLIPEVO_HEARTBEAT_SECONDS": "0.5",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_API_TOKEN": TOKEN,
}
#: Debian's chromium, headless, kept off the (closed) network but for the test's server.
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: The figures' width in pixels (worker/plots: 9 × 6 in at 100 dpi).
PLOT_WIDTH = 900
#: A 4 × 4 grid of starts (tests/helpers/small.py's SMALL_GRID) as the form's inputs.
TINY_GRID = {
    "#f-grid-angles-min": "60",
    "#f-grid-angles-max": "80",
    "#f-grid-angles-count": "4",
    "#f-grid-stiffness-min": "10000",
    "#f-grid-stiffness-max": "40000",
    "#f-grid-stiffness-count": "4",
}
#: Whether an <img> (by id) shows a loaded image.
IMAGE_SHOWN = """(id) => {
    const img = document.getElementById(id);
    return !img.hidden && img.complete && img.naturalWidth > 0;
}"""


def healthy(url: str) -> bool:
    try:
        return httpx.get(f"{url}/healthz", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def chromium() -> str:
    """Debian's chromium, or skip the test."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.skip("the playwright package is not installed")
    executable = shutil.which("chromium")
    if executable is None:
        pytest.skip("no chromium executable on PATH (Debian: apt-get install chromium)")
    return executable


@contextmanager
def browser_page(executable: str, *, height: int = 1000) -> Iterator[Page]:
    """A page of headless ``executable`` (:func:`chromium`), 1280 × ``height`` pixels, every
    wait 15 s at most; once the block ends, the test fails if the page's script raised."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=executable, headless=True, args=CHROMIUM_ARGS
        )
        try:
            page = browser.new_page(viewport={"width": 1280, "height": height})
            page.set_default_timeout(15_000)
            errors: list[str] = []
            page.on("pageerror", lambda error: errors.append(str(error)))
            yield page
            assert errors == []
        finally:
            browser.close()
