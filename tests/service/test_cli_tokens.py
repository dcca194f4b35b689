"""``slipevo token create/list/revoke/quota`` on the database directly: a token printed once
(alone on stdout) and accepted by the API, never listed; a revoked one refused by the API at
once; quotas set and cleared; every bad input one ``error:`` line with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from clients.cli.main import app
from service import db
from service.app import create_app
from service.settings import ServiceSettings


@pytest.fixture
def data_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "data"
    settings = ServiceSettings(data_dir=folder)
    engine = db.make_engine(settings.url)
    try:
        db.upgrade(engine)
    finally:
        engine.dispose()
    return folder


def slipevo(data_dir: Path, *args: str) -> Any:
    env = {"SLIPEVO_DATA_DIR": str(data_dir), "SLIPEVO_DATABASE_URL": None}
    return CliRunner().invoke(app, list(args), env=env)


def refused(result: Any) -> str:
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ")
    return line


def test_a_token_is_printed_once_and_works_until_revoked(data_dir: Path) -> None:
    created = slipevo(data_dir, "token", "create", "alice", "--role", "submit",
                      "--max-active-jobs", "4")  # fmt: skip
    assert created.exit_code == 0, created.output
    (token,) = created.stdout.split()
    assert "shown only this once" in created.stderr
    listed = slipevo(data_dir, "token", "list", "--json")
    assert listed.exit_code == 0 and token not in listed.output
    (entry,) = json.loads(listed.stdout)
    assert entry["name"] == "alice" and entry["role"] == "submit"
    assert entry["max_active_jobs"] == 4 and entry["revoked_at"] is None
    table = slipevo(data_dir, "token", "list")
    assert "alice" in table.stdout and "submit" in table.stdout and token not in table.stdout
    with TestClient(create_app(ServiceSettings(data_dir=data_dir))) as client:
        bearer = {"Authorization": f"Bearer {token}"}
        me = client.get("/v1/me", headers=bearer)
        assert me.json() == {"name": "alice", "role": "submit", "max_active_jobs": 4,
                             "max_job_lane_steps": None}  # fmt: skip
        quota = slipevo(data_dir, "token", "quota", "alice", "--max-active-jobs", "none",
                        "--max-job-lane-steps", "2e9")  # fmt: skip
        assert quota.exit_code == 0, quota.output
        assert (
            quota.stdout.strip() == "token 'alice': max_active_jobs none, max_job_lane_steps 2e+09"
        )
        me = client.get("/v1/me", headers=bearer).json()
        assert (me["max_active_jobs"], me["max_job_lane_steps"]) == (None, 2e9)
        revoked = slipevo(data_dir, "token", "revoke", "alice")
        assert revoked.exit_code == 0 and revoked.stdout.startswith("token 'alice' revoked at")
        answer = client.get("/v1/me", headers=bearer)
        assert answer.status_code == 401 and "revoked" in answer.json()["detail"]
    again = slipevo(data_dir, "token", "revoke", "alice")
    assert again.exit_code == 0 and "was already revoked" in again.stdout
    assert json.loads(slipevo(data_dir, "token", "list", "--json").stdout)[0]["revoked_at"]


def test_bad_input_is_one_line(data_dir: Path) -> None:
    assert slipevo(data_dir, "token", "create", "bob", "--role", "read").exit_code == 0
    reasons = {
        ("create", "bob", "--role", "admin"): "a token named 'bob' exists",
        ("create", "api-token", "--role", "admin"): "SLIPEVO_API_TOKEN's name",
        ("create", "two words", "--role", "read"): "a token's name is 1 to 100",
        ("create", "carl", "--role", "read", "--max-active-jobs", "1"): "quotas are a submit",
        ("create", "dora", "--role", "owner"): "--role",
        ("revoke", "nobody"): "no token is named 'nobody'",
        ("quota", "nobody", "--max-active-jobs", "1"): "no token is named 'nobody'",
        ("quota", "bob", "--max-active-jobs", "1"): "quotas are a submit token's",
        ("quota", "bob", "--max-active-jobs", "x"): "not a number or none",
        ("quota", "bob", "--max-job-lane-steps", "-1"): "out of range",
    }
    for args, reason in reasons.items():
        assert reason in refused(slipevo(data_dir, "token", *args)), args
    assert [t["name"] for t in json.loads(slipevo(data_dir, "token", "list", "--json").stdout)] == [
        "bob"
    ]


def test_a_database_not_upgraded_is_refused_in_one_line(tmp_path: Path) -> None:
    result = slipevo(tmp_path / "empty", "token", "list")
    assert result.exit_code == 1 and "slipevo db upgrade" in result.stderr
