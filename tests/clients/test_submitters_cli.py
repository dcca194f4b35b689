"""Who submitted what from the client and the CLI, against a real ``slipevo serve``: the
client's list methods take ``submitted_by=`` (exactly that submitter's); ``slipevo jobs`` and
``slipevo study list`` take ``--submitted-by NAME`` and show a "by" column once a row has a
submitter (none before); ``slipevo status`` and ``slipevo study status`` name the submitter; a
bad ``--submitted-by`` is the server's 422 as one error line, exit 2.

The submitters are given with a plain SQL UPDATE of ``jobs.submitted_by`` and
``studies.submitted_by`` on the server's database: what is shown must be what the columns hold,
whoever wrote them.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from live_service import TINY_JOB, free_port, healthy, processes_in, wait_for
from sqlalchemy import update
from subprocesses import upgraded
from test_cli_service import one_error_line, slipevo
from typer.testing import CliRunner

from clients.cli.main import app
from clients.client import SlipevoClient
from service import db
from service.models import JobRow, StudyRow

ANALYSIS = {"kind": "stability_map", "genome": [0, 1, 0, 0.9, 0.4, 0, 1, 1, 0.04, 0.7],
            "mode": "online", "grid": TINY_JOB["grid"], "scenario": {"t_max": 2}}  # fmt: skip


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str]]:
    """``slipevo serve --no-worker`` on SQLite (nothing runs: the jobs stay queued): its base
    URL and database URL."""
    folder = tmp_path_factory.mktemp("submitters")
    processes = processes_in(folder)
    database_url = upgraded(f"sqlite:///{folder / 'slipevo.db'}")
    port = free_port()
    processes.start("serve", "--no-worker", "--port", str(port), "--database-url", database_url)
    url = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: healthy(url), 60, processes.output)
        yield url, database_url
    finally:
        processes.stop_all()


def submitted(database_url: str, name: str, *ids: str, studies: tuple[str, ...] = ()) -> None:
    """Record ``name`` as the submitter of the jobs ``ids`` and of the ``studies`` and their
    jobs: a plain SQL UPDATE on the server's database."""
    engine = db.make_engine(database_url)
    try:
        with db.writer(engine).begin() as connection:
            connection.execute(update(JobRow).where(JobRow.id.in_(ids)).values(submitted_by=name))
            for table, column in ((StudyRow, StudyRow.id), (JobRow, JobRow.study_id)):
                connection.execute(
                    update(table).where(column.in_(studies)).values(submitted_by=name)
                )
    finally:
        engine.dispose()


def cli(url: str, *args: str) -> str:
    """``slipevo ARGS --url URL`` in this process; its output (it must succeed)."""
    result = CliRunner().invoke(app, [*args, "--url", url])
    assert result.exit_code == 0, result.output
    return result.output


def row_of(output: str, item_id: str) -> list[str]:
    """The cells of the table line of ``item_id``."""
    (line,) = [line for line in output.splitlines() if item_id in line]
    return [cell.strip() for cell in line.strip().strip("│").split("│")]


def header_cells(output: str) -> list[str]:
    """The table's column names (the line that starts with its ``id`` column)."""
    (line,) = [line for line in output.splitlines() if line.strip("┃ ").startswith("id ")]
    return [cell.strip() for cell in line.strip().strip("┃").split("┃")]


def test_the_client_and_the_cli_filter_and_show_submitters(service: tuple[str, str]) -> None:
    url, database_url = service
    with SlipevoClient(url) as client:
        first, bobs, second, nobodys = (client.submit(**TINY_JOB).id for _ in range(4))
        analysis = client.submit_analysis(**ANALYSIS).id
        study = client.submit_study(name="cy's", base=TINY_JOB, replicates=1)
        base: dict[str, Any] = {**TINY_JOB, "seed": 9}
        other_study = client.submit_study(name="dee's", base=base, replicates=1).id

        before = cli(url, "jobs")
        assert "by" not in header_cells(before)  # no row has a submitter yet
        assert "by" not in header_cells(cli(url, "study", "list"))

        submitted(database_url, "ada", first, second, analysis)
        submitted(database_url, "bob", bobs)
        submitted(database_url, "cy", studies=(study.id,))
        submitted(database_url, "dee", studies=(other_study,))
        assert [j.id for j in client.jobs(submitted_by="ada").data] == [second, first]
        assert client.jobs(submitted_by="ada").count == 2
        assert [j.id for j in client.jobs(submitted_by="cy").data] == [study.jobs[0].job_id]
        assert client.jobs(submitted_by="nobody").count == 0
        assert [a.id for a in client.analyses(submitted_by="ada").data] == [analysis]
        assert client.analyses(submitted_by="bob").count == 0
        assert [s.id for s in client.studies(submitted_by="cy").data] == [study.id]
        assert client.studies().data[0].submitted_by == "dee"
        assert client.job(first).submitted_by == "ada"
        assert client.job(nobodys).submitted_by is None

    everyone = cli(url, "jobs")
    assert header_cells(everyone)[:3] == ["id", "name", "by"]
    for job_id, name in ((first, "ada"), (second, "ada"), (bobs, "bob")):
        assert row_of(everyone, job_id)[2] == name
    assert row_of(everyone, nobodys)[2] == ""
    adas = cli(url, "jobs", "--submitted-by", "ada")
    assert {job_id for job_id in (first, bobs, second, nobodys) if job_id in adas} == {
        first,
        second,
    }
    assert "jobs 1–2 of 2" in adas
    assert "jobs none of 0" in cli(url, "jobs", "--submitted-by", "Ada")  # exactly

    studies = cli(url, "study", "list")
    assert header_cells(studies)[:3] == ["id", "name", "by"]
    assert row_of(studies, study.id)[2] == "cy"
    cys = cli(url, "study", "list", "--submitted-by", "cy")
    assert study.id in cys and other_study not in cys and "studies 1–1 of 1" in cys

    assert "by          ada" in cli(url, "status", first)
    assert "by " not in cli(url, "status", nobodys)
    assert "by          cy" in cli(url, "study", "status", study.id)


def test_a_bad_submitter_filter_is_one_error_line(service: tuple[str, str]) -> None:
    url, _ = service
    for command in (["jobs"], ["study", "list"]):
        result = slipevo(*command, "--submitted-by", "x" * 101, url=url)
        assert result.returncode == 2, result.stderr
        assert "submitted_by" in one_error_line(result)


def test_the_list_commands_document_the_filter(tmp_path: Path) -> None:
    for command in (["jobs"], ["study", "list"]):
        result = CliRunner().invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
        assert result.exit_code == 0
        assert "--submitted-by" in result.output and "token" in result.output
