"""The compose stack for real: docker-compose.yml with the test override compose.netns.yml,
driven by the README's "Deploy" commands (each one run, in a shell, as a person would type them).

The override puts every service into one network namespace of its own (that of its `netns`
service); the README's shell runs in it too (``nsenter --net``), so ``localhost:8000`` is the
API there, as it would be on the Docker host. In order:

1. write `.env`, ``docker compose up --build`` with two Ray workers (one CPU each);
2. ``slipevo submit --wait`` (the host's .venv) a small job; at generation 2 ``docker kill`` the
   job worker's container, then ``docker compose up -d --scale ray-worker=3`` starts it again
   (and a third Ray worker): the job resumes from its checkpoint (a second attempt that starts
   past generation 0) and succeeds;
3. its best rule set (``slipevo best``) is the one a local ``slipevo evolve`` of the same
   settings finds, to the last digit;
4. Ray's state API (``ray list tasks`` in the job worker's container) shows the chunk tasks ran
   on both original Ray worker containers, and only on Ray worker containers;
5. ``/metrics``, scraped from inside the stack (curl in the job worker's container, to the API
   by its service name), refuses a request without the token and shows the job: succeeded after
   two attempts (one a retry), each of its generations timed, a job worker alive;
6. ``docker compose down`` keeps the database volume, ``down -v`` leaves no container, network
   or volume of the project behind.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from deploy_helpers import (
    BUILD_TIMEOUT,
    ROOT,
    ReadmeCommands,
    Shell,
    compose_env,
    local_evolution,
    past_generation,
    run,
    same_best,
)
from prometheus_client.parser import text_string_to_metric_families
from subprocesses import wait_for

# A cold first run builds the images in the fixtures (debootstrap, apt, pip): minutes.
pytestmark = [pytest.mark.deploy, pytest.mark.slow, pytest.mark.timeout(2400)]

OVERRIDE = "tests/deploy/compose.netns.yml"
CHUNK_TASK = "_run_remote_chunk"
#: What a copy of the project needs to build and run the stack (no .git, .venv, caches, .env).
IGNORED = shutil.ignore_patterns(
    ".git", ".venv", ".env", "data", "__pycache__", "*.egg-info", "build", ".*_cache"
)


class Stack:
    """The compose project of one test: its folder, environment and docker commands."""

    def __init__(self, folder: Path, env: dict[str, str]) -> None:
        self.folder = folder
        self.name = env["COMPOSE_PROJECT_NAME"]
        self.env = env

    def compose(self, *args: str, timeout: float = 300) -> str:
        return run(
            "docker", "compose", *args, env=self.env, cwd=self.folder, timeout=timeout
        ).stdout

    def containers(self, service: str) -> list[str]:
        return self.compose("ps", "-q", service).split()

    def in_netns(self) -> list[str]:
        """A command prefix that enters the project's network namespace."""
        pid = run("docker", "inspect", "-f", "{{.State.Pid}}", self.containers("netns")[0])
        return ["nsenter", f"--net=/proc/{pid.stdout.strip()}/ns/net", "--"]

    def leftovers(self) -> dict[str, list[str]]:
        """The project's containers, networks and volumes that still exist."""
        label = f"label=com.docker.compose.project={self.name}"
        return {
            kind: run("docker", *command, "--filter", label).stdout.split()
            for kind, command in {
                "containers": ["ps", "-aq"],
                "networks": ["network", "ls", "-q"],
                "volumes": ["volume", "ls", "-q"],
            }.items()
        }

    def ray(self, *args: str) -> Any:
        """``ray ARGS --format json`` in the job worker's container (Ray's state API)."""
        out = self.compose("exec", "-T", "jobworker", "ray", *args, "--format", "json")
        return json.loads(out)


@pytest.fixture
def stack(image: str, python_base: str, debian: str, tmp_path: Path) -> Iterator[Stack]:
    """A copy of the project and the compose environment; everything is removed at the end."""
    extra = compose_env(tmp_path)
    if extra is None:
        pytest.skip("Docker Compose v2 is unavailable (no `docker compose`, no compose-go)")
    folder = tmp_path / "slipevo"
    shutil.copytree(ROOT, folder, ignore=IGNORED)
    (folder / ".venv").symlink_to(ROOT / ".venv")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLIPEVO_", "RAY_"))}
    env.update(
        extra,
        COMPOSE_FILE=f"docker-compose.yml:{OVERRIDE}",
        COMPOSE_PROJECT_NAME=f"slipevo-test-{uuid.uuid4().hex[:8]}",
        BASE_IMAGE=python_base,
        TEST_IMAGE=image,
        TEST_DEBIAN_IMAGE=debian,
    )
    created = Stack(folder, env)
    try:
        yield created
    finally:
        subprocess.run(
            ["docker", "compose", "down", "-v", "--timeout", "5"],
            env=env, cwd=folder, capture_output=True, timeout=300,
        )  # fmt: skip


def alive_nodes(stack: Stack) -> list[dict[str, Any]]:
    try:
        nodes: list[dict[str, Any]] = stack.ray("list", "nodes", "--detail")
    except (AssertionError, json.JSONDecodeError):  # the container or its Ray node not up yet
        return []
    return [n for n in nodes if n["state"] == "ALIVE"]


def node_id(container: str) -> str:
    """The Ray node id of a Ray worker container (Ray's per-node files in its session folder)."""
    files = run("docker", "exec", container, "ls", "/tmp/ray/session_latest").stdout
    ids = set(re.findall(r"_port_([0-9a-f]{56})\b", files))
    assert len(ids) == 1, files
    return ids.pop()


def api_token(stack: Stack) -> str:
    """The API token the README's first commands wrote into `.env`."""
    token = re.search(r"^SLIPEVO_API_TOKEN=(\S+)$", (stack.folder / ".env").read_text(), re.M)
    assert token
    return token.group(1)


def job_status(stack: Stack, job_id: str) -> dict[str, Any]:
    """The job as ``slipevo status --json`` prints it (the host's CLI, in the namespace)."""
    out = run(
        *stack.in_netns(), ROOT / ".venv" / "bin" / "slipevo", "status", job_id, "--json",
        "--url", "http://localhost:8000", "--token", api_token(stack),
    )  # fmt: skip
    status: dict[str, Any] = json.loads(out.stdout)
    return status


def scrape(stack: Stack, *headers: str) -> str:
    """``curl`` of the API's /metrics from the job worker's container (``-H`` each header): the
    body, or the status code when it is not a 200."""
    options = [word for header in headers for word in ("-H", header)]
    return stack.compose(
        "exec", "-T", "jobworker", "curl", "-sS", *options, "-w", "\n%{http_code}",
        "http://api:8000/metrics",
    )  # fmt: skip


def metric_samples(text: str) -> dict[tuple[str, frozenset[tuple[str, str]]], float]:
    """Every sample of a Prometheus text exposition, by name and labels."""
    return {
        (sample.name, frozenset(sample.labels.items())): sample.value
        for family in text_string_to_metric_families(text)
        for sample in family.samples
    }


def test_the_compose_stack_runs_resumes_and_goes_away(stack: Stack, tmp_path: Path) -> None:
    readme = ReadmeCommands("Deploy", "With Docker Compose")
    other = Shell([], stack.folder, stack.env, tmp_path / "other-shell.log")  # a second terminal
    shell: Shell | None = None
    try:
        for line in ('echo "SLIPEVO_API_TOKEN', 'echo "POSTGRES_PASSWORD', 'echo "RAY_AUTH_TOKEN'):
            other.run(readme(line))
        stack.compose("up", "-d", "netns")  # the namespace that every service joins
        shell = Shell(stack.in_netns(), stack.folder, stack.env, tmp_path / "shell.log")
        shell.run(readme("docker compose up --build"), timeout=BUILD_TIMEOUT)
        listed = shell.run(readme("docker compose ps"))
        for service in ("postgres", "ray-head", "ray-worker-2", "api", "jobworker"):
            assert f"-{service}" in listed, listed
        # the head, two workers (1 CPU each) and the job worker's node (no CPU)
        nodes = wait_for(lambda: len(n := alive_nodes(stack)) == 4 and n, 180, stack_logs(stack))
        assert sorted(n["resources_total"].get("CPU", 0) for n in nodes) == [0, 0, 1, 1]
        workers = {c: node_id(c) for c in stack.containers("ray-worker")}
        assert len(workers) == 2

        # A job, its job worker killed mid-job, started again: it resumes and succeeds.
        shell.run(readme(". ./.env"))
        submit = readme(".venv/bin/slipevo submit")
        shell.start(submit)
        job_id = wait_for(lambda: re.search(r"job ([0-9a-f]{32})", shell.output()), 60).group(1)
        jobworker = stack.containers("jobworker")[0]
        wait_for(lambda: past_generation(2, shell.output()), 300, shell.output)
        run("docker", "kill", jobworker)
        assert "succeeded" not in shell.output(), "the job ended before its worker was killed"
        other.run(readme("docker compose up -d --scale ray-worker=3"), timeout=300)
        waited = shell.wait(timeout=900)
        assert f"job {job_id} succeeded" in waited, waited
        done = job_status(stack, job_id)
        first, second = done["attempts"]
        assert first["outcome"] == "lease_expired" and second["outcome"] == "succeeded"
        assert second["worker_id"] != first["worker_id"]
        assert 2 <= second["start_generation"] < done["progress"]["total"]  # from its checkpoint

        # /metrics from inside the stack: the token is needed; the job's figures are the DB's.
        assert scrape(stack).rsplit("\n", 1)[-1] == "401"
        body, code = scrape(stack, f"Authorization: Bearer {api_token(stack)}").rsplit("\n", 1)
        assert code == "200", body
        samples = metric_samples(body)
        evolution = frozenset({("kind", "evolution")})
        assert samples[("slipevo_jobs", evolution | {("status", "succeeded")})] == 1
        assert samples[("slipevo_jobs_started_total", evolution)] == 2  # killed, then resumed
        assert samples[("slipevo_jobs_retried_total", evolution)] == 1
        generations = samples[("slipevo_generation_seconds_count", frozenset())]
        assert generations == done["progress"]["total"]  # each generation recorded once, timed
        assert samples[("slipevo_generation_lanes_per_second_count", frozenset())] == generations
        assert samples[("slipevo_workers_alive", frozenset())] >= 1  # the restarted job worker

        # The same best rule set as an uninterrupted local run of the same settings.
        assert job_id in shell.run(readme(".venv/bin/slipevo jobs"))
        shell.run(readme(".venv/bin/slipevo best").replace("JOB_ID", job_id))
        best = json.loads((stack.folder / "best.json").read_text())
        local = local_evolution(submit, tmp_path)
        assert same_best(best, local), (best, local)

        # Ray's state API: the chunks ran on the Ray worker containers, on both original ones.
        tasks = stack.ray("list", "tasks", "--filter", f"name={CHUNK_TASK}", "--detail",
                          "--limit", "10000")  # fmt: skip
        ran_on = {t["node_id"] for t in tasks if t["state"] == "FINISHED"}
        all_workers = {c: node_id(c) for c in stack.containers("ray-worker")}
        assert set(workers.values()) <= ran_on <= set(all_workers.values()), (ran_on, all_workers)
        status = shell.run(readme("docker compose exec jobworker ray status"))
        assert "/3.0 CPU" in status, status  # three workers of one CPU each now
        logs = shell.run(readme("docker compose logs jobworker"))
        assert f"job {job_id}: attempt 2 from generation {second['start_generation']}" in logs

        # down keeps the database's volume; down -v leaves nothing of the project behind.
        shell.run(readme("docker compose down"), timeout=300)
        kept = stack.leftovers()
        assert kept["containers"] == [] and len(kept["volumes"]) == 1, kept
        shell.run(readme("docker compose down -v"), timeout=300)
        assert stack.leftovers() == {"containers": [], "networks": [], "volumes": []}
        assert readme.unused() == []
    finally:
        other.close()
        if shell is not None:
            shell.close()


def stack_logs(stack: Stack) -> Any:
    return lambda: subprocess.run(
        ["docker", "compose", "logs", "--tail", "30"],
        env=stack.env, cwd=stack.folder, capture_output=True, text=True,
    ).stdout  # fmt: skip
