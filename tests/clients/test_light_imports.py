"""Light processes: the client, the CLI's help and the API load neither Numba, Ray, Matplotlib
nor SciPy (issue 21 point 1).

Each entry point runs in a fresh interpreter (the test process itself has loaded everything),
which prints the heavy modules it ended up with. The processes that evaluate load the kernel
when they first run it; the API loads Matplotlib only for a figure request.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from live_service import TINY_JOB
from subprocesses import upgraded

#: The modules a light process must not load.
HEAVY = ("numba", "ray", "matplotlib", "scipy")


def heavy_modules(code: str, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    """The modules of ``heavy`` that a fresh interpreter running ``code`` has loaded at its end."""
    report = f"import json, sys; print(json.dumps([m for m in {heavy!r} if m in sys.modules]))"
    child = subprocess.run(
        [sys.executable, "-c", f"{code}\n{report}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert child.returncode == 0, child.stderr
    loaded: list[str] = json.loads(child.stdout.splitlines()[-1])
    return loaded


def cli_help(*args: str) -> str:
    """Code that runs ``slipevo ARGS --help`` (``python -m clients.cli``) in this interpreter."""
    argv = ["slipevo", *args, "--help"]
    return (
        "import runpy, sys\n"
        f"sys.argv = {argv!r}\n"
        "try:\n"
        "    runpy.run_module('clients.cli', run_name='__main__')\n"
        "except SystemExit as exit:\n"
        "    assert exit.code in (0, None), exit.code\n"
    )


@pytest.mark.parametrize(
    "code",
    [
        "import clients.client",
        "from clients.client import SlipevoClient",
        "import sim, sim.params, sim.settings, sim.genome, sim.problem",
        "import worker.settings, worker.budget, worker.analyses, worker.plots, worker.results",
        "import worker.replicates, service.summaries, service.api.summaries",
    ],
)
def test_imports_are_light(code: str) -> None:
    assert heavy_modules(code) == []


@pytest.mark.parametrize(
    "args", [(), ("evolve",), ("submit",), ("evaluate",), ("analyze",), ("serve",), ("plot",)]
)
def test_cli_help_is_light(args: tuple[str, ...]) -> None:
    assert heavy_modules(cli_help(*args)) == []


def test_cli_help_loads_no_http_client() -> None:
    """``--help`` shows the client's defaults (clients.defaults) without importing the client
    and httpx (which loads its own command line, click and rich, on import)."""
    assert heavy_modules(cli_help("submit"), ("httpx", "clients.client")) == []


def test_the_api_app_builds_without_alembic() -> None:
    """Alembic is imported by the schema check when the store opens, not to build the app."""
    code = "from service.app import create_app\ncreate_app()"
    assert heavy_modules(code, ("alembic",)) == []


def test_api_is_light_at_idle_and_while_it_takes_jobs(tmp_path: Path) -> None:
    """The app as ``slipevo serve`` creates it, started, answering reads and taking a job and
    an analysis (their budgets are checked here too): no kernel, no Ray, no Matplotlib."""
    url = upgraded(f"sqlite:///{tmp_path / 'api.db'}")
    analysis = {"kind": "stability_map", "non_adapting": True, "mode": "online",
                "grid": TINY_JOB["grid"]}  # fmt: skip
    requests = [
        ("get", "/healthz", None),
        ("get", "/v1/defaults", None),
        ("post", "/v1/jobs", TINY_JOB),
        ("get", "/v1/jobs", None),
        ("post", "/v1/analyses", analysis),
        ("get", "/v1/analyses", None),
        ("get", "/v1/genomes?mode=online", None),
        ("get", "/", None),
    ]
    code = (
        "from fastapi.testclient import TestClient\n"
        "from service.app import create_app\n"
        "from service.settings import ServiceSettings\n"
        f"app = create_app(ServiceSettings(database_url={url!r}))\n"
        "with TestClient(app) as client:\n"
        f"    for method, path, body in {requests!r}:\n"
        "        response = client.request(method, path, json=body)\n"
        "        assert response.status_code in (200, 201), (path, response.text)\n"
    )
    assert heavy_modules(code) == []


def test_the_check_sees_what_an_evaluating_process_loads() -> None:
    """The same check on a process that evaluates: the kernel is there (so a light result
    above is not an artefact of the check)."""
    code = (
        "import sim\n"
        "grid = sim.Grid(sim.Axis(60, 70, 2), sim.Axis(2e4, 3e4, 2))\n"
        "sim.evaluate(None, 'online', grid=grid, scenario=sim.Scenario(t_max=1.0))\n"
    )
    assert heavy_modules(code) == ["numba", "scipy"]  # Numba loads SciPy (its LAPACK bindings)
