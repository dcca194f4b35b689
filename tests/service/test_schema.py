"""The OpenAPI schema is the truth: a bounded schemathesis run (every check, with the token, a
fixed seed) against ``slipevo serve`` finds no server error and no answer that differs from the
schema, on SQLite and PostgreSQL.

The database holds one succeeded job and one succeeded analysis before the run, and the
operations that read what a finished job has (its best rule set, generations, figures) are
given their ids, so that their 200s are checked too; every other id is generated (and the
stateful phase follows the ``Location`` of the jobs and analyses it creates).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from service_helpers import database_url_for
from small import TINY_GRID
from subprocesses import Processes, free_port, upgraded, wait_for

import sim
from service.jobworker import JobWorker
from service.settings import ServiceSettings
from service.store import Store
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

TOKEN = "schema-test-token"
SEED = 20261215
MAX_EXAMPLES = 25
#: SLIPEVO_MAX_LANE_STEPS of the server under test: beyond any request the schema allows (a
#: setting, not a schema rule; the server runs no worker).
NO_BUDGET = "1e30"
HOOKS = Path(__file__).with_name("schemathesis_hooks.py")
GRID = TINY_GRID
#: Schema-valid requests must be accepted (positive_data_acceptance): the cross-field rules are
#: in the schema; what it cannot state is arranged by the hooks (``schemathesis_hooks.py``: the
#: job an analysis names, one request per idempotency key, axes in order) and the server's
#: budget (:data:`NO_BUDGET`).
#: A study is the exception: its variants combine values of many fields, and what a combination
#: must satisfy (each variant's cross-field rules, the variant count, the summed budget) is not
#: a rule of its JSON Schema, so a schema-valid study may be a 422 (its answer is still checked
#: against the schema; tests/service/test_studies*.py check what is refused and why). So is a
#: summary's ``reference``: which group indices a study has is its data, not its schema's.
#: A 401 is a failure everywhere (schemathesis's default accepts it as a positive answer): the
#: run sends the token, so a refused token means the service or the run is wrong.
CONFIG = """
[checks.positive_data_acceptance]
expected-statuses = ["2xx", "3xx", "403", "404", "409", "429", "5xx"]

[[operations]]
include-name = ["POST /v1/jobs", "POST /v1/analyses"]
checks.positive_data_acceptance.expected-statuses = ["2xx"]

[[operations]]
include-name = ["POST /v1/studies", "GET /v1/studies/{{study_id}}/summary"]
checks.positive_data_acceptance.expected-statuses = ["2xx", "422"]

[[operations]]
include-path-regex = "^/v1/jobs/\\\\{{job_id\\\\}}/(best|generations|plots)"
parameters = {{ job_id = "{job}" }}

[[operations]]
include-path-regex = "^/v1/analyses/\\\\{{analysis_id\\\\}}/plot"
parameters = {{ analysis_id = "{analysis}" }}
"""


def seed(url: str) -> tuple[str, str]:
    """A succeeded evolution and a succeeded analysis, run here: their ids."""
    store = Store.open(upgraded(url))
    try:
        settings = EvolutionSettings(
            generations=2, population=4, grid=GRID, scenario=sim.Scenario(t_max=2)
        )
        job = store.create_job(settings)[0]
        spec = AnalysisSpec(AnalysisKind.STABILITY_MAP, grid=GRID, scenario=sim.Scenario(t_max=2))
        analysis = store.create_job(spec)[0]
        JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)
        assert store.get_job(job.id).status == store.get_job(analysis.id).status == "succeeded"
        return job.id, analysis.id
    finally:
        store.close()


@pytest.mark.parametrize("kind", ["sqlite", "postgresql"])
def test_schemathesis_finds_no_server_error_and_no_schema_violation(
    kind: str, tmp_path: Path
) -> None:
    for url in database_url_for(kind, tmp_path):
        job, analysis = seed(url)
        config = tmp_path / "schemathesis.toml"
        config.write_text(CONFIG.format(job=job, analysis=analysis))
        env = {
            "SLIPEVO_API_TOKEN": TOKEN,
            "SLIPEVO_MAX_LANE_STEPS": NO_BUDGET,
            "SLIPEVO_MAX_STUDY_LANE_STEPS": NO_BUDGET,
        }
        processes = Processes(tmp_path, env=env)
        try:
            run = _schemathesis(config, _serve(processes, url), tmp_path, job)
        finally:
            processes.stop_all()
        summary = run.stdout[run.stdout.find("=== SUMMARY") :]
        assert run.returncode == 0, run.stdout[-12_000:] + run.stderr[-2000:]
        assert "Stateful" in summary and "generated" in summary


def _serve(processes: Processes, url: str) -> str:
    """``slipevo serve --no-worker`` on ``url`` and a free port: its base URL once healthy."""
    port = free_port()
    server = processes.start("serve", "--no-worker", "--port", str(port), "--database-url", url)
    base = f"http://127.0.0.1:{port}"
    wait_for(lambda: _healthy(base), 60, lambda: processes.log(server))
    return base


def _schemathesis(
    config: Path, base: str, folder: Path, job: str
) -> subprocess.CompletedProcess[str]:
    """``schemathesis run`` of every check, phase by phase, bounded by MAX_EXAMPLES, with the
    hooks (``job``: the succeeded job an analysis may name)."""
    command = [sys.executable, "-m", "schemathesis.cli", "--config-file", str(config), "run"]
    command += [f"{base}/openapi.json", "--checks", "all", "--seed", str(SEED)]
    command += ["--max-examples", str(MAX_EXAMPLES), "--header", f"Authorization: Bearer {TOKEN}"]
    command += ["--phases", "examples,coverage,fuzzing,stateful", "--continue-on-failure"]
    command += ["--generation-database", "none", "--workers", "1", "--no-color"]
    path = os.pathsep.join(filter(None, [str(HOOKS.parent), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "PYTHONPATH": path, "SCHEMATHESIS_HOOKS": HOOKS.stem}
    env["SLIPEVO_SCHEMA_JOB"] = job
    return subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=folder, env=env)


def _healthy(base: str) -> bool:
    try:
        return httpx.get(f"{base}/healthz", timeout=2).status_code == 200
    except httpx.TransportError:
        return False
