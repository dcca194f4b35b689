"""The words of a job's and a study's status are declared once (:mod:`service.choices`) and
reach the dashboard from the API (``GET /v1/defaults``' ``statuses``), not by a copy."""

from __future__ import annotations

import re
from pathlib import Path

from fastapi.testclient import TestClient

from service.choices import JobStatus, StudyStatus

ROOT = Path(__file__).resolve().parents[2]
#: A job's states as the queue takes them (queued → running → succeeded | failed | cancelled),
#: and the three after which nothing changes.
QUEUE = ["queued", "running", "succeeded", "failed", "cancelled"]
FINAL = ["succeeded", "failed", "cancelled"]


def test_the_defaults_name_every_status_and_the_final_ones(sqlite_client: TestClient) -> None:
    answer = sqlite_client.get("/v1/defaults")
    assert answer.status_code == 200
    assert answer.json()["statuses"] == {"all": QUEUE, "finished": FINAL}


def test_a_job_and_a_study_have_the_same_words_and_final_states() -> None:
    for status in (JobStatus, StudyStatus):
        assert [s.value for s in status] == QUEUE
        assert [s.value for s in status if s.finished] == FINAL


def test_the_dashboard_lists_no_statuses_of_its_own() -> None:
    """A module may name the one state it acts on (a succeeded job's map), but no line of the
    page names two or more: which states are final comes from the API."""
    word = re.compile(r"""["'](queued|running|succeeded|failed|cancelled)["']""")
    for module in sorted((ROOT / "service" / "dashboard").glob("*.js")):
        for number, line in enumerate(module.read_text().splitlines(), 1):
            assert len(word.findall(line)) < 2, f"{module.name}:{number}: {line.strip()}"
