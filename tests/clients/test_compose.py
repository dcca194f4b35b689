"""docker-compose.yml and the Dockerfile, checked statically (no Docker engine runs here).

Every service's command names a real executable and real subcommands and options (per
``--help``), every build context and Dockerfile exists, every ``SLIPEVO_*`` variable is a field
of :class:`service.settings.ServiceSettings`, and the dependencies wait for health checks.
"""

from __future__ import annotations

import re
import shlex
import subprocess
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import yaml

from service.settings import ServiceSettings

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / ".venv" / "bin"
#: Environment variables the project reads besides its SLIPEVO_* settings.
OTHER_VARIABLES = {"RAY_ADDRESS"}
#: Variables of the postgres image.
POSTGRES_VARIABLES = {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB"}


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    return data


def services(compose: dict[str, Any]) -> dict[str, dict[str, Any]]:
    found: dict[str, dict[str, Any]] = compose["services"]
    return found


def commands(service: dict[str, Any]) -> list[list[str]]:
    """The command lines a service runs (``sh -c "a && b"`` is two)."""
    command = service.get("command")
    if command is None:
        return []
    words = shlex.split(command) if isinstance(command, str) else list(command)
    if words[:2] == ["sh", "-c"]:
        return [shlex.split(part) for part in re.split(r"&&|;", words[2])]
    return [words]


@cache
def help_text(*words: str) -> str:
    result = subprocess.run([str(BIN / words[0]), *words[1:], "--help"], capture_output=True)
    assert result.returncode == 0, (words, result.stderr)
    return " ".join(result.stdout.decode().split())


def split_options(words: list[str]) -> tuple[list[str], list[str]]:
    """The command words before the first option, and the option names."""
    i = next((n for n, w in enumerate(words) if w.startswith("-")), len(words))
    options = [w.split("=")[0] for w in words[i:] if w.startswith("-")]
    return words[:i], options


def test_the_file_parses_and_has_the_services(compose: dict[str, Any]) -> None:
    assert set(services(compose)) == {"postgres", "ray-head", "ray-worker", "api", "jobworker"}
    assert "pgdata" in compose["volumes"]
    postgres = services(compose)["postgres"]
    assert "pgdata:/var/lib/postgresql/data" in postgres["volumes"]
    assert "pg_isready" in " ".join(postgres["healthcheck"]["test"])


def test_every_command_and_option_exists(compose: dict[str, Any]) -> None:
    checked = 0
    for name, service in services(compose).items():
        for words in commands(service):
            program, options = split_options(words)
            if program[0] == "exec":
                program = program[1:]
            assert program[0] in {"slipevo", "ray"}, (name, words)
            assert (BIN / program[0]).exists(), program[0]
            text = help_text(*program)  # fails for an unknown subcommand
            for option in options:
                assert re.search(rf"(^|\s){re.escape(option)}[\s,/]", text), (name, option)
            checked += 1
    assert checked >= 5


def test_the_api_and_worker_commands(compose: dict[str, Any]) -> None:
    api = commands(services(compose)["api"])
    assert api[0][:2] == ["slipevo", "serve"] and "--no-worker" in api[0]
    assert "0.0.0.0" in api[0]
    worker = commands(services(compose)["jobworker"])[-1]
    assert worker[-4:] == ["slipevo", "worker", "--workers", "ray"]
    head = commands(services(compose)["ray-head"])[0]
    assert head[:3] == ["ray", "start", "--head"] and "--block" in head
    ray_worker = commands(services(compose)["ray-worker"])[0]
    assert ray_worker == ["ray", "start", "--address=ray-head:6379", "--block"]
    assert "deploy" not in services(compose)["ray-worker"]  # scalable: no container_name/replicas
    assert "container_name" not in services(compose)["ray-worker"]


def test_every_build_context_and_dockerfile_exists(compose: dict[str, Any]) -> None:
    built = [s for s in services(compose).values() if "build" in s]
    assert len(built) == 4
    for service in built:
        context = ROOT / service["build"]["context"]
        assert context.is_dir()
        dockerfile = context / service["build"].get("dockerfile", "Dockerfile")
        text = dockerfile.read_text()
        assert text.startswith("#") and "FROM python:3.11-slim" in text
        for source in re.findall(r"^COPY (\S+)", text, flags=re.MULTILINE):
            assert (context / source).exists(), source
        assert "pip install ." in text


def test_every_environment_variable_is_a_setting(compose: dict[str, Any]) -> None:
    fields = {f"SLIPEVO_{name.upper()}" for name in ServiceSettings.model_fields}
    seen: set[str] = set()
    for name, service in services(compose).items():
        environment = service.get("environment", {})
        for variable in environment:
            seen.add(variable)
            if variable.startswith("SLIPEVO_"):
                assert variable in fields, (name, variable)
            elif name == "postgres":
                assert variable in POSTGRES_VARIABLES, variable
            else:
                assert variable in OTHER_VARIABLES, (name, variable)
    assert {"SLIPEVO_DATABASE_URL", "RAY_ADDRESS"} <= seen
    for name in ("api", "jobworker"):
        url = services(compose)[name]["environment"]["SLIPEVO_DATABASE_URL"]
        assert url.startswith("postgresql+psycopg://") and "@postgres:5432/" in url
    assert services(compose)["jobworker"]["environment"]["RAY_ADDRESS"] == "ray-head:6379"


def test_health_checks_restart_policies_and_dependencies(compose: dict[str, Any]) -> None:
    all_services = services(compose)
    for name, service in all_services.items():
        assert service.get("restart") in {"unless-stopped", "always", "on-failure"}, name
        for dependency, condition in service.get("depends_on", {}).items():
            assert condition == {"condition": "service_healthy"}, (name, dependency)
            assert "healthcheck" in all_services[dependency], dependency
    assert "/healthz" in " ".join(all_services["api"]["healthcheck"]["test"])
    assert set(all_services["jobworker"]["depends_on"]) >= {"postgres", "ray-head"}
    assert set(all_services["api"]["depends_on"]) == {"postgres"}
