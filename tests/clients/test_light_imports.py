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
    "args",
    [(), ("evolve",), ("submit",), ("evaluate",), ("analyze",), ("serve",), ("plot",),
     ("study",), ("study", "submit"), ("study", "summary")],
)  # fmt: skip
def test_cli_help_is_light(args: tuple[str, ...]) -> None:
    assert heavy_modules(cli_help(*args)) == []


def test_cli_help_loads_no_http_client() -> None:
    """``--help`` shows the client's defaults (clients.defaults) without importing the client
    and httpx (which loads its own command line, click and rich, on import)."""
    for args in (("submit",), ("study", "submit"), ("study", "summary")):
        assert heavy_modules(cli_help(*args), ("httpx", "clients.client")) == [], args


#: What ``--help`` needs none of: NumPy, the modules that declare pydantic models (the
#: schemas, the store's records, the results, the analyses' specs and registry, the service's
#: settings and pydantic-settings), the lane runners and the GA. (Typer itself imports
#: pydantic's TypeAdapter to show a command's options.)
NOT_FOR_HELP = (
    "numpy",
    "pydantic_settings",
    "service.schemas",
    "service.records",
    "service.settings",
    "worker.analyses.spec",
    "worker.analyses.registry",
    "worker.results",
    "worker.runners",
    "worker.ga",
)


@pytest.mark.parametrize(
    "args", [(), ("evolve",), ("analyze",), ("watch",), ("jobs",), ("best",), ("plot", "file")]
)
def test_cli_help_builds_no_model(args: tuple[str, ...]) -> None:
    """The options are built from the settings dataclasses and light enums
    (:mod:`service.choices`, ``AnalysisKind``, ``Workers``); a command imports the schemas,
    NumPy and the run modules when it runs."""
    assert heavy_modules(cli_help(*args), NOT_FOR_HELP) == []


def test_the_client_loads_no_numpy_and_no_runs() -> None:
    """The client's typed results are the declarations alone: no NumPy, no lane runner."""
    code = "import clients.client"
    assert heavy_modules(code, ("numpy", "worker.runners", "worker.evaluators")) == []


def test_the_client_imports_no_schema() -> None:
    """``import clients.client`` costs httpx and the client: the schemas, pydantic's models
    and sim's declarations come with the first call that needs them
    (:func:`sim.lazy.deferred_names`; tests/clients/test_client.py makes that call in a fresh
    interpreter). Of ``sim`` the client loads only :mod:`sim.lazy` (and the package, which
    imports none of its modules)."""
    lazy = ("pydantic", "pydantic_core", "service.schemas", "sim.params", "sim.settings",
            "worker.plots")  # fmt: skip
    assert heavy_modules("import clients.client", lazy) == []


def test_the_client_figures_default_to_png() -> None:
    """The client's figure methods default to PlotFormat.PNG by its value (see PNG)."""
    from clients.client import PNG
    from worker.plots import PlotFormat

    assert PNG == PlotFormat.PNG


def test_the_api_app_builds_without_alembic_and_numpy() -> None:
    """Alembic is imported by the schema check when the store opens, not to build the app;
    NumPy by the requests that compute (a genome's validation, a checkpoint), not at idle;
    SQLAlchemy's PostgreSQL package (all its drivers' modules) by a PostgreSQL engine."""
    code = "from service.app import create_app\ncreate_app()"
    later = ("alembic", "numpy", "worker.state", "sqlalchemy.dialects.postgresql")
    assert heavy_modules(code, later) == []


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
