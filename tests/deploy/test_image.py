"""slipevo's Docker image, built for real from the Dockerfile on a base made from Debian's
packages (no registry), and run: the CLI, an evaluation checked against SPEC §4's figure and the
host's own result, the user and caches it runs with, and the API of its default command.

Every container runs with ``--network none``: a network namespace with only loopback.
"""

from __future__ import annotations

import json
import secrets
import subprocess
import time
from pathlib import Path

import pytest
from deploy_helpers import run

# A cold first run builds the images in the fixtures (debootstrap, apt, pip): minutes.
pytestmark = [pytest.mark.deploy, pytest.mark.slow, pytest.mark.timeout(2400)]

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--angles", "60:80:5", "--stiffness", "10000:40000:5", "--t-max", "20"]


def in_container(image: str, *command: str, user: str | None = None) -> str:
    """``command`` in a new container of ``image`` (removed after); its stdout."""
    as_user = ["--user", user] if user else []
    return run("docker", "run", "--rm", "--network", "none", *as_user, image, *command).stdout


def test_the_cli_runs_and_evaluates_as_on_the_host(image: str) -> None:
    commands = in_container(image, "slipevo", "--help")
    for name in ("evaluate", "evolve", "serve", "worker", "submit"):
        assert name in commands

    # SPEC §4: the non-adapting model succeeds from 45 of the 1,600 starts (2.81%).
    full = json.loads(in_container(image, "slipevo", "evaluate", "--mode", "online",
                                   "--genome", "baseline", "--json"))  # fmt: skip
    assert (full["successes"], full["starts"]) == (45, 1600)
    assert full["success_rate"] == pytest.approx(2.8125)

    # A small grid and an adapting rule set: the image computes exactly what the host does.
    args = ["evaluate", "--mode", "offline", "--genome", "1,1,1,0.6,0.5,0,0,1,0.2,0.3",
            *SMALL, "--json"]  # fmt: skip
    host = run(ROOT / ".venv" / "bin" / "slipevo", *args).stdout
    assert json.loads(in_container(image, "slipevo", *args)) == json.loads(host)


def test_it_runs_as_its_own_user_with_writable_caches(image: str) -> None:
    check = """
        package=$(python3 -c 'import os, sim; print(os.path.dirname(sim.__file__))')
        id -un; echo "$package"
        test -w "$NUMBA_CACHE_DIR" && test -w "$MPLCONFIGDIR" && echo caches-writable
        test -w "$package" || echo site-packages-read-only
    """
    out = in_container(image, "sh", "-c", check).split()
    assert out[0] == "slipevo"
    assert "caches-writable" in out and "site-packages-read-only" in out
    assert out[1].startswith("/opt/slipevo/")  # the installed package, not a source tree
    # Any other user (docker run --user) may write the caches too.
    assert "caches-writable" in in_container(image, "sh", "-c", check, user="4321").split()


def test_the_default_command_serves_the_api(image: str) -> None:
    token = secrets.token_hex(16)
    name = f"slipevo-test-api-{secrets.token_hex(4)}"
    run("docker", "run", "-d", "--name", name, "--network", "none",
        "-e", f"SLIPEVO_API_TOKEN={token}", image)  # fmt: skip
    try:

        def curl(path: str, *headers: str) -> str:
            return run("docker", "exec", name, "curl", "-s", "-o", "/dev/null", "-w",
                       "%{http_code}", *headers, f"http://127.0.0.1:8000{path}",
                       check=False).stdout  # fmt: skip

        deadline = time.monotonic() + 120
        while curl("/healthz") != "200":
            assert time.monotonic() < deadline, run("docker", "logs", name, check=False).stderr
            time.sleep(1)
        assert curl("/v1/jobs") == "401"
        assert curl("/v1/jobs", "-H", f"Authorization: Bearer {token}") == "200"
        health = run("docker", "exec", name, "curl", "-fsS", "http://127.0.0.1:8000/healthz")
        assert json.loads(health.stdout) == {"status": "ok", "database": "ok", "worker": "running"}
    finally:
        subprocess.run(["docker", "rm", "-f", name], capture_output=True)
