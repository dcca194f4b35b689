"""``slipevo db upgrade`` and ``db current``, and ``serve`` and ``worker`` refusing, in one line
naming ``slipevo db upgrade``, a database that is not at this slipevo's revision."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import text

from service import db
from service.settings import ServiceSettings

HEAD = db.head_revision()
#: The two commands that use the database, on a free port and with nothing to do.
COMMANDS = [
    ["serve", "--no-worker", "--port", "0"],
    ["worker", "--until-idle", "--workers", "local"],
]


def slipevo(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SLIPEVO_")}
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        capture_output=True,
        text=True,
        env={**clean, "SLIPEVO_DATA_DIR": str(tmp_path / "data")},
        timeout=120,
        cwd=tmp_path,
    )


def url_of(tmp_path: Path) -> str:
    return ServiceSettings(data_dir=tmp_path / "data").url


def refusal(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    (line,) = result.stderr.strip().splitlines()
    return line


@pytest.mark.parametrize("command", COMMANDS)
def test_a_new_database_is_refused_until_upgraded(tmp_path: Path, command: list[str]) -> None:
    line = refusal(slipevo(tmp_path, *command))
    assert line.startswith(f"error: slipevo {command[0]}: the database has no tables yet")
    assert line.endswith("run `slipevo db upgrade` first")
    current = slipevo(tmp_path, "db", "current")
    assert current.returncode == 0 and current.stdout.startswith("none (")
    upgrade = slipevo(tmp_path, "db", "upgrade")
    assert upgrade.returncode == 0, upgrade.stderr
    assert upgrade.stdout.strip() == f"database at revision {HEAD} (was none)"
    assert slipevo(tmp_path, "db", "upgrade").stdout.strip() == f"database at revision {HEAD}"
    assert slipevo(tmp_path, "db", "current").stdout.strip() == f"{HEAD} (up to date)"
    if command[0] == "worker":  # the server would run until stopped
        worked = slipevo(tmp_path, *command)
        assert worked.returncode == 0, worked.stderr


def test_a_database_behind_or_ahead_is_refused(tmp_path: Path) -> None:
    engine = db.make_engine(url_of(tmp_path))
    db.upgrade(engine, "0001")
    line = refusal(slipevo(tmp_path, *COMMANDS[1]))
    assert f"at revision 0001, behind this slipevo's {HEAD}" in line
    assert line.endswith("run `slipevo db upgrade` first")
    assert slipevo(tmp_path, "db", "current").stdout.startswith("0001 (")
    db.upgrade(engine)
    with engine.begin() as connection:
        connection.execute(text("UPDATE alembic_version SET version_num = 'f00d'"))
    engine.dispose()
    line = refusal(slipevo(tmp_path, *COMMANDS[0]))
    assert "f00d, unknown to this slipevo" in line and line.endswith("use a newer slipevo")
