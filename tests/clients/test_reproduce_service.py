"""``slipevo reproduce --url``: the protocol through a real service with two job workers writes the
results.json (every figure and genome) and report a local ``slipevo reproduce`` writes; a second
invocation finds the same study and queues nothing."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from live_service import processes_in, start_service
from small import TINY_GRID
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from typer.testing import CliRunner

from clients.cli.main import app
from clients.reproduce import Config, Reproduction
from clients.reproduce.experiments import run_specs
from clients.reproduce.report import report as make_report
from clients.reproduce.robustness import rough_specs

#: The tiny setting of test_reproduce.py: 3 × 3 starts, 3 s runs, 4 genomes, 2 generations.
TINY = Config(
    "tiny", grid=TINY_GRID, t_max=3.0, population=4, generations=2, seeds=(1,),
    paper_baseline=False, step_heights=(-2.5, -0.5, 0.0, 0.3),
)  # fmt: skip
#: What may differ between two reproductions of the same setting: when, where and how long.
VOLATILE = {"date", "machine", "timings", "command", "workers", "claims", "runs"}
#: A GA run's timings (and the work done by this invocation).
RUN_VOLATILE = {"wall_s", "timed_generations", "generations_run"}
POSTGRES_ENV = "SLIPEVO_TEST_POSTGRES_URL"


def _database(kind: str, folder: Path) -> Iterator[str]:
    """A SQLite file, or a fresh schema of the PostgreSQL server (skipped without one)."""
    if kind == "sqlite":
        yield f"sqlite:///{folder / 'slipevo.db'}"
        return
    base = os.environ.get(POSTGRES_ENV)
    if not base:
        pytest.skip(f"{POSTGRES_ENV} is not set: the PostgreSQL variant is skipped")
    schema = f"slipevo_test_{os.getpid()}_{time.monotonic_ns() % 10**9}"
    admin = create_engine(base)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(base).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


@pytest.fixture(scope="module")
def config_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("config") / "tiny.json"
    path.write_text(json.dumps(TINY.to_dict()))
    return path


def _reproduce(config: Path, out: Path, *options: str) -> dict[str, Any]:
    """``slipevo reproduce --config CONFIG --out-dir OUT [options]``; its results.json."""
    args = ["reproduce", "--config", str(config), "--out-dir", str(out), *options]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    saved: dict[str, Any] = json.loads((out / "results.json").read_text())
    return saved


@pytest.fixture(scope="module")
def local(config_file: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A local ``slipevo reproduce`` of the tiny setting: its results.json."""
    return _reproduce(config_file, tmp_path_factory.mktemp("local"))


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def service(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[str]:
    """``slipevo serve`` with two ``slipevo worker`` processes: the base URL."""
    folder = tmp_path_factory.mktemp(f"service-{request.param}")
    processes = processes_in(folder)
    try:
        for database in _database(request.param, folder):
            url = start_service(processes, database, "--workers", "local")
            processes.start("worker", "--database-url", database, "--workers", "local")
            yield url
            processes.stop_all()
    finally:
        processes.stop_all()


def _same(a: dict[str, Any], b: dict[str, Any]) -> None:
    """Every number, genome and figure path equal; the timings and where they ran aside."""
    assert {k: v for k, v in a.items() if k not in VOLATILE} == {
        k: v for k, v in b.items() if k not in VOLATILE
    }
    runs = [
        [{k: v for k, v in r.items() if k not in RUN_VOLATILE} for r in x["runs"]] for x in (a, b)
    ]
    assert runs[0] == runs[1] and len(runs[0]) == len(run_specs(TINY) + rough_specs(TINY))
    untimed = [[c for c in x["claims"] if not c["id"].startswith("timing.")] for x in (a, b)]
    assert untimed[0] == untimed[1] and len(untimed[0]) >= 15


def _counts(url: str) -> tuple[int, int]:
    """Evolution jobs and analyses on the service."""
    jobs = httpx.get(f"{url}/v1/jobs", params={"limit": 1}).json()["count"]
    analyses = httpx.get(f"{url}/v1/analyses", params={"limit": 1}).json()["count"]
    return jobs, analyses


@pytest.fixture(scope="module")
def remote(
    service: str, config_file: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, Any]]:
    """``slipevo reproduce --url`` of the tiny setting: its results folder and results.json."""
    out = tmp_path_factory.mktemp("remote")
    start = time.perf_counter()
    saved = _reproduce(config_file, out, "--url", service)
    print(f"\nreproduce --url took {time.perf_counter() - start:.1f} s")
    return out, saved


def test_the_protocol_through_the_service_writes_the_local_results(
    service: str, local: dict[str, Any], remote: tuple[Path, dict[str, Any]]
) -> None:
    out, results = remote
    _same(local, results)
    assert results["workers"] == f"service {service}"
    assert all(run["generations_run"] == TINY.generations for run in results["runs"])
    # the report is the local one but for when, where and how long
    timed = {k: local[k] for k in VOLATILE}
    assert make_report(Reproduction.model_validate({**results, **timed})) == make_report(
        Reproduction.model_validate(local)
    )
    assert (out / "REPRODUCTION.md").read_text() == make_report(
        Reproduction.model_validate(results)
    )
    for run in results["runs"]:
        best = json.loads((out / "runs" / f"{run['name']}.best.json").read_text())
        assert best == run["best"]


def test_the_runs_are_one_study_taken_by_both_workers(
    service: str, remote: tuple[Path, dict[str, Any]]
) -> None:
    out, results = remote
    record = json.loads((out / "runs" / "study.json").read_text())
    study = httpx.get(f"{service}/v1/studies/{record['study_id']}").json()
    assert study["status"] == "succeeded" and len(study["jobs"]) == len(results["runs"])
    assert record["jobs"] == {
        r["name"]: j["job_id"] for r, j in zip(results["runs"], study["jobs"], strict=True)
    }
    flat, rough = study["request"]["vary"]  # mode × criterion, then the terrain-set run
    assert flat == {"mode": ["offline", "online"], "criterion": ["success_rate", "recovery_time"]}
    assert rough["scenario.step_heights"] == [list(TINY.terrain or ())]
    workers = set()
    for job in study["jobs"]:
        attempts = httpx.get(f"{service}/v1/jobs/{job['job_id']}").json()["attempts"]
        workers |= {a["worker_id"] for a in attempts}
    assert len(workers) == 2, workers


def test_a_second_invocation_follows_the_same_study_and_queues_nothing(
    service: str, remote: tuple[Path, dict[str, Any]], config_file: Path, tmp_path: Path
) -> None:
    out, results = remote
    before = _counts(service)
    again = _reproduce(config_file, tmp_path, "--url", service)
    assert _counts(service) == before
    assert (tmp_path / "runs" / "study.json").read_text() == (
        out / "runs" / "study.json"
    ).read_text()
    _same(results, again)
    assert all(run["generations_run"] == 0 for run in again["runs"])


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--url", "http://127.0.0.1:9", "--workers", "ray"], "--workers: only without --url"),
        (["--url", "http://127.0.0.1:9", "--commit", "--max-generations", "3"],
         "--max-generations, --commit: only without --url"),
        (["--seeds", "2"], "--config takes the settings from its file"),
    ],
)  # fmt: skip
def test_options_that_do_not_go_together_are_one_error_line(
    config_file: Path, tmp_path: Path, options: list[str], message: str
) -> None:
    args = ["reproduce", "--config", str(config_file), "--out-dir", str(tmp_path), *options]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and result.output.count("error:") == 1, result.output
    assert message in result.output
    assert not (tmp_path / "results.json").exists()


def test_a_config_that_is_no_reproductions_is_one_error_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**TINY.to_dict(), "generation": 3}))
    result = CliRunner().invoke(
        app, ["reproduce", "--config", str(bad), "--out-dir", str(tmp_path)]
    )
    assert result.exit_code == 2 and "unknown fields: generation" in result.output


def test_a_service_that_is_down_is_one_error_line(config_file: Path, tmp_path: Path) -> None:
    args = ["reproduce", "--config", str(config_file), "--out-dir", str(tmp_path),
            "--url", "http://127.0.0.1:9"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1 and result.output.startswith("error: cannot reach"), result.output
