"""``slipevo serve`` is safe by default: no open service beyond loopback without a token
(SLIPEVO_API_TOKEN, or a token created in its database), and no token that locks everyone out.
No test here ever listens beyond loopback: the refused address (192.0.2.1, TEST-NET-1) is not
on this machine, so a server that did not refuse would fail to bind it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from service.cli.serve import is_loopback

#: An address of no interface here (RFC 5737): binding it fails, it is never served.
REMOTE = "192.0.2.1"


def slipevo(tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("SLIPEVO_")}
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        capture_output=True,
        text=True,
        env={**clean, "SLIPEVO_DATA_DIR": str(tmp_path / "data"), **env},
        timeout=60,
        cwd=tmp_path,
    )


def test_loopback_addresses() -> None:
    for host in ("127.0.0.1", "127.8.9.10", "::1", "localhost"):
        assert is_loopback(host), host
    for host in ("0.0.0.0", "::", "", "10.0.0.1", REMOTE, "example.org", "localhost.example"):
        assert not is_loopback(host), host


def test_serve_refuses_a_non_loopback_address_without_a_token(tmp_path: Path) -> None:
    result = slipevo(tmp_path, "serve", "--no-worker", "--host", REMOTE, "--port", "0")
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith(f"error: refusing to serve on {REMOTE} without an API token")
    assert "SLIPEVO_API_TOKEN" in line and "--allow-unauthenticated" in line
    assert "slipevo token create" in line


@pytest.mark.parametrize("extra", [["--allow-unauthenticated"], []])
def test_a_token_or_the_flag_lets_it_start(tmp_path: Path, extra: list[str]) -> None:
    """Past the check, the server tries to bind the address (and fails: it is not here)."""
    token = {} if extra else {"SLIPEVO_API_TOKEN": "s3cret"}
    assert slipevo(tmp_path, "db", "upgrade").returncode == 0
    args = ["serve", "--no-worker", "--host", REMOTE, "--port", "0", *extra]
    result = slipevo(tmp_path, *args, **token)
    assert "refusing" not in result.stderr
    assert result.returncode not in (0, 2) and "cannot assign requested address" in result.stderr


def test_a_token_in_the_database_lets_it_start(tmp_path: Path) -> None:
    """A database with a person's token (revoked, even: the API then refuses every request
    without a valid token, so the service is not open) is accepted like SLIPEVO_API_TOKEN."""
    assert slipevo(tmp_path, "db", "upgrade").returncode == 0
    args = ["serve", "--no-worker", "--host", REMOTE, "--port", "0"]
    assert "refusing" in slipevo(tmp_path, *args).stderr
    assert slipevo(tmp_path, "token", "create", "ops", "--role", "admin").returncode == 0
    assert slipevo(tmp_path, "token", "revoke", "ops").returncode == 0
    result = slipevo(tmp_path, *args)
    assert "refusing" not in result.stderr
    assert result.returncode not in (0, 2) and "cannot assign requested address" in result.stderr


@pytest.mark.parametrize("token", ["", " ", "\t \n"])
@pytest.mark.parametrize("command", [["serve", "--no-worker", "--port", "0"], ["worker"]])
def test_an_empty_or_blank_token_is_a_start_up_error(
    tmp_path: Path, token: str, command: list[str]
) -> None:
    result = slipevo(tmp_path, *command, SLIPEVO_API_TOKEN=token)
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: SLIPEVO_API_TOKEN: an empty or blank token locks every")
    assert "Traceback" not in result.stderr
