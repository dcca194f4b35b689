"""The web dashboard: ``GET /`` serves ``service/static/index.html`` and ``/static`` the
folder's files (script and style sheet). Neither needs the API token: the page is public, and
the API calls it makes carry the token the user enters (kept in the browser's localStorage)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

#: The dashboard's files, inside the ``service`` package (installed as its package data).
STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
STATIC_PATH = "/static"

router = APIRouter(tags=["dashboard"], include_in_schema=False)


@router.get("/", response_class=FileResponse)
def index() -> FileResponse:
    """The dashboard's single page (job list, job pages, submit form)."""
    return FileResponse(
        STATIC_DIR / "index.html",
        media_type="text/html; charset=utf-8",
        headers={"Cache-Control": "no-cache"},
    )


def include_dashboard(app: FastAPI) -> None:
    """Serve the dashboard on ``app``: the page at ``/``, its files under ``/static``."""
    app.include_router(router)
    app.mount(STATIC_PATH, StaticFiles(directory=STATIC_DIR), name="static")
