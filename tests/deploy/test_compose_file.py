"""docker-compose.yml, the Dockerfile and the test override compose.netns.yml, checked without a
Docker engine (test_compose_stack.py runs them).

Every service's command names a real executable and real subcommands and options (per
``--help``), every build context and Dockerfile exists, every ``SLIPEVO_*`` variable is a field
of :class:`service.settings.ServiceSettings`, the dependencies wait for health checks, the
secrets have no defaults, nothing but the API is published (and the optional Prometheus on the
host's loopback), the override changes commands only in address and port options, and both
Compose v2 and v1 accept the file. The Prometheus service of the profile ``metrics`` scrapes the
API's ``/metrics`` with the API token as deploy/prometheus.yml says (and Prometheus's own
``promtool`` accepts that file, where it is installed).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import yaml
from deploy_helpers import compose_v2_binary
from sqlalchemy import make_url

from service.api.metrics import PATH as METRICS_PATH
from service.settings import ServiceSettings

ROOT = Path(__file__).resolve().parents[2]
PROMETHEUS_CONFIG = ROOT / "deploy" / "prometheus.yml"
BIN = ROOT / ".venv" / "bin"
OVERRIDE = Path(__file__).resolve().parent / "compose.netns.yml"
#: Environment variables the services read besides slipevo's SLIPEVO_* settings.
OTHER_VARIABLES = {"RAY_ADDRESS", "RAY_AUTH_TOKEN", "RAY_USAGE_STATS_ENABLED", "PGPASSWORD"}
#: Variables of the postgres image.
POSTGRES_VARIABLES = {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB"}
#: What the user must set (.env): none has a default in the file.
SECRETS = ("SLIPEVO_API_TOKEN", "POSTGRES_PASSWORD", "RAY_AUTH_TOKEN")
SECRET_VALUES = {name: f"secret-{n}" for n, name in enumerate(SECRETS)}
#: Options the override may change: where a process listens or connects.
ADDRESS_OPTIONS = {"--address", "--host", "--port", "--dashboard-agent-listen-port"}


class Loader(yaml.SafeLoader):
    """PyYAML with Compose v2's ``!reset`` tag (an emptied value)."""


Loader.add_constructor("!reset", lambda loader, node: None)


def load(path: Path) -> dict[str, Any]:
    data: dict[str, Any] = yaml.load(path.read_text(), Loader=Loader)
    return data


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return load(ROOT / "docker-compose.yml")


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
    assert set(services(compose)) == {
        "postgres", "ray-head", "ray-worker", "api", "jobworker", "prometheus"
    }  # fmt: skip
    assert {"pgdata", "prometheus"} <= set(compose["volumes"])
    postgres = services(compose)["postgres"]
    assert "pgdata:/var/lib/postgresql/data" in postgres["volumes"]
    assert "pg_isready" in " ".join(postgres["healthcheck"]["test"])


def test_every_command_and_option_exists(compose: dict[str, Any]) -> None:
    checked = 0
    for name, service in [*services(compose).items(), *services(load(OVERRIDE)).items()]:
        if name == "netns":  # the override's namespace holder: sleeps
            continue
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
    assert checked >= 7


def test_the_api_and_worker_commands(compose: dict[str, Any]) -> None:
    api = commands(services(compose)["api"])
    assert api[0] == ["slipevo", "db", "upgrade"]  # the schema before the API and the worker
    assert api[-1][:3] == ["exec", "slipevo", "serve"] and "--no-worker" in api[-1]
    assert "0.0.0.0" in api[-1]
    assert "api" in services(compose)["jobworker"]["depends_on"]
    worker = commands(services(compose)["jobworker"])[-1]
    assert worker[-4:] == ["slipevo", "worker", "--workers", "ray"]
    head = commands(services(compose)["ray-head"])[0]
    assert head[:3] == ["ray", "start", "--head"] and "--block" in head
    ray_worker = commands(services(compose)["ray-worker"])[0]
    assert ray_worker == ["ray", "start", "--address=ray-head:6379", "--block"]
    assert "deploy" not in services(compose)["ray-worker"]  # scalable: no container_name/replicas
    assert "container_name" not in services(compose)["ray-worker"]


def test_one_service_builds_the_image_the_others_run(compose: dict[str, Any]) -> None:
    """Built once: Compose labels each service's build, so images built by several services
    would differ, and the next `up` would recreate every container but the last built."""
    built = {n: s for n, s in services(compose).items() if "build" in s}
    assert list(built) == ["ray-head"]
    runners = [n for n, s in services(compose).items() if s.get("image") == "slipevo:latest"]
    assert sorted(runners) == ["api", "jobworker", "ray-head", "ray-worker"]
    for name in runners:
        assert services(compose)[name]["pull_policy"] == "never", name
    build = built["ray-head"]["build"]
    context = ROOT / build["context"]
    assert context.is_dir()
    text = (context / build.get("dockerfile", "Dockerfile")).read_text()
    assert text.startswith("#")
    assert "ARG BASE_IMAGE=python:3.11-slim\nFROM ${BASE_IMAGE}\n" in text
    assert build["args"]["BASE_IMAGE"] == "${BASE_IMAGE:-python:3.11-slim}"
    for source in re.findall(r"^COPY (\S+)", text, flags=re.MULTILINE):
        assert (context / source).exists(), source
    assert "pip install --no-deps /src" in text
    assert "USER slipevo" in text and "NUMBA_CACHE_DIR=" in text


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
    assert {"SLIPEVO_DATABASE_URL", "RAY_ADDRESS", "SLIPEVO_API_TOKEN"} <= seen
    for name in ("api", "jobworker"):
        url = services(compose)[name]["environment"]["SLIPEVO_DATABASE_URL"]
        assert url.startswith("postgresql+psycopg://") and "@postgres:5432/" in url
    assert services(compose)["jobworker"]["environment"]["RAY_ADDRESS"] == "ray-head:6379"


def test_the_secrets_come_from_the_user(compose: dict[str, Any]) -> None:
    """Every secret is a required variable (``${NAME:?...}``): no default, no literal."""
    text = (ROOT / "docker-compose.yml").read_text()
    for name in SECRETS:
        uses = re.findall(rf"\$\{{{name}([^}}]*)\}}", text)
        assert uses and all(use.startswith(":?") for use in uses), (name, uses)
    for service in services(compose).values():
        for variable, value in service.get("environment", {}).items():
            if variable in {*SECRETS, "PGPASSWORD"}:
                assert str(value).startswith("${") and ":?" in str(value), (variable, value)
    for name in ("api", "jobworker"):  # the password reaches libpq as PGPASSWORD
        url = make_url(services(compose)[name]["environment"]["SLIPEVO_DATABASE_URL"])
        assert url.password is None and "PGPASSWORD" in services(compose)[name]["environment"]
    for name in ("ray-head", "ray-worker", "jobworker"):
        assert "RAY_AUTH_TOKEN" in services(compose)[name]["environment"], name


def test_only_the_api_is_published(compose: dict[str, Any]) -> None:
    published = {n: s["ports"] for n, s in services(compose).items() if s.get("ports")}
    assert published == {  # not Ray's GCS, dashboard or client port
        "api": ["8000:8000"],
        "prometheus": ["127.0.0.1:9090:9090"],  # its UI has no login: the host's loopback only
    }
    assert not any("expose" in s for s in services(compose).values())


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


def test_the_override_changes_only_addresses_and_ports(compose: dict[str, Any]) -> None:
    override = services(load(OVERRIDE))
    assert set(override) == {"netns", *services(compose)}
    for name, service in override.items():
        if name == "netns":
            assert service["network_mode"] == "none"
            continue
        assert service["network_mode"] == "service:netns", name
        if "command" not in service:
            continue
        for mine, theirs in zip(commands(service), commands(services(compose)[name]), strict=True):
            added = [w.split("=")[0] for w in mine if w not in theirs]
            removed = [w.split("=")[0] for w in theirs if w not in mine]
            assert set(added + removed) <= ADDRESS_OPTIONS, (name, added, removed)
    assert override["api"]["ports"] is None  # !reset: nothing published from the namespace


def test_the_prometheus_profile_scrapes_the_api_with_the_token(compose: dict[str, Any]) -> None:
    """Only in the profile ``metrics``; its configuration (mounted where its command reads it)
    scrapes the API's port and metrics path with a bearer token from a file that its start
    writes from SLIPEVO_API_TOKEN into a tmpfs."""
    all_services = services(compose)
    assert {n: s["profiles"] for n, s in all_services.items() if "profiles" in s} == {
        "prometheus": ["metrics"]
    }
    prometheus = all_services["prometheus"]
    assert prometheus["image"].startswith("prom/prometheus:v")
    assert prometheus["depends_on"] == {"api": {"condition": "service_healthy"}}
    shell, option, script = prometheus["entrypoint"]
    assert (shell, option) == ("sh", "-c")
    steps = [shlex.split(step) for step in script.split("&&")]
    assert steps[0] == ["umask", "077"]
    write, start = steps[1], steps[2]
    assert write[:3] == ["printf", "%s", "$$SLIPEVO_API_TOKEN"] and write[3] == ">"
    token_file = write[4]
    assert start[:2] == ["exec", "/bin/prometheus"]
    config_path = next(w.split("=", 1)[1] for w in start if w.startswith("--config.file="))
    assert f"./deploy/prometheus.yml:{config_path}:ro" in prometheus["volumes"]
    assert str(Path(token_file).parent) in prometheus["tmpfs"]
    assert prometheus["environment"]["SLIPEVO_API_TOKEN"].startswith("${SLIPEVO_API_TOKEN:?")

    config = load(PROMETHEUS_CONFIG)
    (scrape,) = config["scrape_configs"]
    assert scrape["metrics_path"] == METRICS_PATH
    assert scrape["authorization"] == {"type": "Bearer", "credentials_file": token_file}
    api_command = commands(all_services["api"])[-1]
    port = api_command[api_command.index("--port") + 1]
    assert scrape["static_configs"] == [{"targets": [f"api:{port}"]}]


def test_promtool_accepts_the_prometheus_configuration(tmp_path: Path) -> None:
    promtool = shutil.which("promtool")
    if promtool is None:
        pytest.skip("promtool (Debian's prometheus) is not installed")
    config = load(PROMETHEUS_CONFIG)
    token = tmp_path / "api-token"  # the file the service writes at start
    token.write_text("secret")
    config["scrape_configs"][0]["authorization"]["credentials_file"] = str(token)
    local = tmp_path / "prometheus.yml"
    local.write_text(yaml.safe_dump(config))
    result = subprocess.run(
        [promtool, "check", "config", str(local)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr


def compose_config(program: list[str], *files: Path) -> subprocess.CompletedProcess[str]:
    options = [word for path in files for word in ("-f", str(path))]
    env = {**os.environ, **SECRET_VALUES, "TEST_IMAGE": "x", "TEST_DEBIAN_IMAGE": "y"}
    return subprocess.run(
        [*program, *options, "config", "-q"], capture_output=True, text=True, env=env, cwd=ROOT
    )


def test_compose_v2_accepts_the_file_and_the_override() -> None:
    compose_v2 = compose_v2_binary()
    if compose_v2 is None:
        pytest.skip("Compose v2 (the compose-go package) is not installed")
    compose_file = ROOT / "docker-compose.yml"
    assert compose_config([str(compose_v2)], compose_file).returncode == 0
    assert compose_config([str(compose_v2)], compose_file, OVERRIDE).returncode == 0
    missing = subprocess.run(
        [str(compose_v2), "--env-file", "/dev/null", "-f", str(compose_file), "config", "-q"],
        capture_output=True,
        text=True,
        env={k: v for k, v in os.environ.items() if k not in SECRETS},
    )
    assert missing.returncode != 0 and "in .env (README, Deploy)" in missing.stderr


def test_compose_v1_accepts_the_file() -> None:
    compose_v1 = shutil.which("docker-compose", path="/usr/bin:/usr/local/bin")
    if compose_v1 is None or "version 1." not in subprocess.getoutput(f"{compose_v1} version"):
        pytest.skip("Compose v1 (Debian's docker-compose) is not installed")
    result = compose_config([compose_v1], ROOT / "docker-compose.yml")
    assert result.returncode == 0, result.stderr
