"""The web dashboard: ``GET /`` serves ``service/dashboard/index.html`` and ``/static`` the
folder's files (ES modules, ``main.js`` first, and the style sheet). Neither needs the API token:
the page is public, and the API calls it makes carry the token the user enters (kept in the
browser's localStorage)."""

from __future__ import annotations

import os
from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.responses import Response
from starlette.types import Scope

#: The dashboard's files, inside the ``service`` package (installed as its package data).
STATIC_DIR = Path(__file__).resolve().parent.parent / "dashboard"
STATIC_PATH = "/static"
#: The content types of the dashboard's files by suffix, whatever the system's MIME table says
#: (a browser runs an ES module only when served as JavaScript).
MEDIA_TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".html": "text/html; charset=utf-8",
}

router = APIRouter(tags=["dashboard"], include_in_schema=False)


@router.get("/", response_class=FileResponse)
def index() -> FileResponse:
    """The dashboard's single page (job list, job pages, submit form)."""
    return FileResponse(
        STATIC_DIR / "index.html",
        media_type=MEDIA_TYPES[".html"],
        headers={"Cache-Control": "no-cache"},
    )


class DashboardFiles(StaticFiles):
    """The dashboard's files with their :data:`MEDIA_TYPES` and ``Cache-Control: no-cache``:
    the browser revalidates each (a 304 while unchanged), so after an upgrade it never runs
    the page with modules of two versions."""

    def file_response(
        self,
        full_path: str | os.PathLike[str],
        stat_result: os.stat_result,
        scope: Scope,
        status_code: int = 200,
    ) -> Response:
        response = super().file_response(full_path, stat_result, scope, status_code)
        media_type = MEDIA_TYPES.get(Path(full_path).suffix)
        if media_type is not None and "content-type" in response.headers:
            response.headers["content-type"] = media_type
        response.headers["cache-control"] = "no-cache"
        return response


def include_dashboard(app: FastAPI) -> None:
    """Serve the dashboard on ``app``: the page at ``/``, its files under ``/static``."""
    app.include_router(router)
    app.mount(STATIC_PATH, DashboardFiles(directory=STATIC_DIR), name="static")
