"""A deployment across hosts without Docker: every process on a "host" of its own (a network
namespace with its own address, see ``netns_hosts``), driven by the README's "Deploy / On several
machines" commands, each typed into a shell on the host it names.

Hosts: PostgreSQL (a server of the test's own, initdb into a temporary folder), the Ray head
and a Ray worker (2 CPUs each), the API, two job-worker hosts and a client. A job is submitted
from the client (``slipevo submit --wait``); at generation 2 every process of the first
job-worker host is killed at once (its slipevo worker and its Ray node: the host dies), the
README's job-worker commands then run on the second one, which takes the job over once the lease
has run out. The job succeeds with the best rule set that a local ``slipevo evolve`` of the same
settings finds, and Ray's state API shows that its chunks ran on both Ray nodes, the head and
the worker. Every namespace, veth pair and process goes away at the end, even on failure.
"""

from __future__ import annotations

import glob
import json
import os
import re
import secrets
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from deploy_helpers import (
    ROOT,
    ReadmeCommands,
    Shell,
    local_evolution,
    past_generation,
    run,
    same_best,
)
from netns_hosts import Host, Network, netns_missing
from subprocesses import wait_for

pytestmark = [pytest.mark.deploy, pytest.mark.slow]

BIN = ROOT / ".venv" / "bin"
CHUNK_TASK = "_run_remote_chunk"
DASHBOARD = "--address=http://127.0.0.1:8265"  # Ray's state API, on the head
#: Job-worker settings that keep the take-over quick (a lease of 5 s).
FAST = {"SLIPEVO_LEASE_SECONDS": "5", "SLIPEVO_HEARTBEAT_SECONDS": "0.5",
        "SLIPEVO_POLL_SECONDS": "0.2"}  # fmt: skip


def postgres_bin() -> Path | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    return Path(found[-1]).parent if found else None


@pytest.fixture
def network(tmp_path: Path) -> Iterator[Network]:
    if reason := netns_missing():
        pytest.skip(reason)
    # Not under /tmp: each host mounts a /tmp of its own over it.
    folder = Path(tempfile.mkdtemp(prefix="slipevo-hosts-", dir="/var/tmp"))
    folder.chmod(0o755)  # the database host's server runs as the user postgres
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLIPEVO_", "RAY_"))}
    env.update(PATH=f"{BIN}:{env['PATH']}", RAY_USAGE_STATS_ENABLED="0")
    created = Network(folder, env)
    try:
        created.start()
        yield created
    finally:
        created.close()
        shutil.rmtree(folder, ignore_errors=True)


def start_postgres(host: Host, password: str) -> str:
    """A PostgreSQL server on ``host`` (user and database ``slipevo``); its data folder."""
    pg = postgres_bin()
    if pg is None:
        pytest.skip("PostgreSQL's initdb is not installed (/usr/lib/postgresql/*/bin)")
    data = host.folder / "pgdata"
    shutil.chown(host.folder, "postgres")
    (host.folder / "password").write_text(password + "\n")
    as_postgres = ["runuser", "-u", "postgres", "--"]
    run(*as_postgres, pg / "initdb", "-D", data, "--username=slipevo", "--encoding=UTF8",
        "--locale=C.UTF-8", f"--pwfile={host.folder / 'password'}", "--auth-local=trust",
        "--auth-host=scram-sha-256", cwd=host.folder)  # fmt: skip
    with (data / "pg_hba.conf").open("a") as hba:
        hba.write(f"host all all {host.address.rsplit('.', 1)[0]}.0/24 scram-sha-256\n")
    subprocess.run(
        [*as_postgres, str(pg / "postgres"), "--single", "-D", str(data), "postgres"],
        input=b"CREATE DATABASE slipevo OWNER slipevo;\n", capture_output=True, check=True,
        cwd=host.folder,
    )  # fmt: skip
    log = (host.folder / "postgres.log").open("wb")
    subprocess.Popen(
        [*host.prefix(), *as_postgres, str(pg / "postgres"), "-D", str(data),
         "-c", f"listen_addresses={host.address}", "-k", str(host.folder)],
        stdout=log, stderr=subprocess.STDOUT, cwd=host.folder,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while subprocess.run([*host.prefix(), str(pg / "pg_isready"), "-h", host.address],
                         capture_output=True).returncode != 0:  # fmt: skip
        assert time.monotonic() < deadline, (host.folder / "postgres.log").read_text()
        time.sleep(0.2)
    return str(data)


def placeholders(command: str, values: dict[str, str]) -> str:
    """The README command with its placeholders (HEAD_HOST, API_TOKEN, ...) filled in."""
    for name, value in values.items():
        command = re.sub(rf"(?<![A-Z_]){name}(?![A-Z_])", value, command)
    return command


def job_status(client: Host, job_id: str, url: str, token: str) -> dict[str, Any]:
    out = client.run(BIN / "slipevo", "status", job_id, "--json", "--url", url, "--token", token)
    status: dict[str, Any] = json.loads(out)
    return status


def ray_state(head: Host, *args: str) -> Any:
    """``ray list ARGS`` through the head's dashboard (Ray's state API), as JSON."""
    return json.loads(head.run("ray", "list", *args, DASHBOARD, "--format", "json"))


def alive_nodes(head: Host) -> list[dict[str, Any]]:
    try:
        nodes: list[dict[str, Any]] = ray_state(head, "nodes", "--detail")
    except (AssertionError, json.JSONDecodeError):
        return []
    return [n for n in nodes if n["state"] == "ALIVE"]


def job_worker_host(host: Host, readme: ReadmeCommands, values: dict[str, str]) -> Shell:
    """The README's job-worker commands on ``host``: join Ray without CPUs, run the worker."""
    shell = host.shell()
    shell.run(placeholders(readme("export RAY_AUTH_TOKEN"), values))
    shell.run(placeholders(readme("ray start --address=HEAD_HOST:6379 --num-cpus=0"), values),
              timeout=120)  # fmt: skip
    shell.start(placeholders(readme("RAY_ADDRESS=HEAD_HOST:6379 slipevo worker"), values))
    return shell


def test_a_cluster_across_hosts_survives_losing_a_job_worker_host(network: Network) -> None:
    readme = ReadmeCommands("Deploy", "On several machines")
    db = network.add("db")
    head, worker = network.add("head"), network.add("worker")
    api, client = network.add("api"), network.add("client")
    first, second = network.add("job1", FAST), network.add("job2", FAST)
    values = {
        "RAY_TOKEN": secrets.token_hex(16),
        "API_TOKEN": secrets.token_hex(16),
        "PASSWORD": secrets.token_hex(16),
        "HEAD_HOST": head.address,
        "DB_HOST": db.address,
        "API_HOST": api.address,
    }
    start_postgres(db, values["PASSWORD"])

    # The Ray head and worker, each on its own host, with the cluster's token.
    for host, start in ((head, "ray start --head"), (worker, "ray start --address=HEAD_HOST:6379")):
        shell = host.shell()
        shell.run(placeholders(readme("export RAY_AUTH_TOKEN"), values))
        shell.run(placeholders(readme(start), values), timeout=120)
    head.env["RAY_AUTH_TOKEN"] = values["RAY_TOKEN"]  # for the test's own `ray list` there
    nodes = wait_for(lambda: len(n := alive_nodes(head)) == 2 and n, 120)
    ray_nodes = {n["node_ip"]: n["node_id"] for n in nodes}
    assert set(ray_nodes) == {head.address, worker.address}  # each host its own address

    # The API, then the first job-worker host.
    api_url = f"http://{api.address}:8000"
    api_shell = api.shell()
    api_shell.run(placeholders(readme("slipevo db upgrade"), values), timeout=120)
    api_shell.start(placeholders(readme("SLIPEVO_API_TOKEN=API_TOKEN slipevo serve"), values))
    health = ("curl", "-s", f"{api_url}/healthz")
    wait_for(lambda: '"ok"' in client.run(*health, timeout=10, check=False), 60)
    job_worker_host(first, readme, values)

    # A job from the client; at generation 2 the first job-worker host dies.
    submit = placeholders(readme("slipevo submit"), values)
    waiting = client.shell()
    waiting.start(submit)
    job_id = wait_for(lambda: re.search(r"job ([0-9a-f]{32})", waiting.output()), 60).group(1)
    wait_for(lambda: past_generation(2, waiting.output()), 300, network.logs)
    first.kill()
    assert "succeeded" not in waiting.output(), "the job ended before its host was killed"
    assert first.pids() == []

    # The second job-worker host takes the job over and finishes it.
    job_worker_host(second, readme, values)
    done_output = waiting.wait(timeout=600)
    assert f"job {job_id} succeeded" in done_output, done_output
    token = values["API_TOKEN"]
    done = job_status(client, job_id, api_url, token)
    lost, taken_over = done["attempts"]
    assert lost["outcome"] == "lease_expired" and taken_over["outcome"] == "succeeded"
    assert 2 <= taken_over["start_generation"] < done["progress"]["total"]

    # The result of an uninterrupted local run of the same settings.
    best = json.loads(client.run(BIN / "slipevo", "best", job_id, "--url", api_url,
                                 "--token", token))  # fmt: skip
    local = local_evolution(submit, client.folder)
    assert same_best(best, local), (best, local)

    # Ray's state API on the head: the chunks ran on both Ray nodes, and only there.
    tasks = ray_state(
        head, "tasks", "--filter", f"name={CHUNK_TASK}", "--detail", "--limit", "10000"
    )
    ran_on = {t["node_id"] for t in tasks if t["state"] == "FINISHED"}
    assert ran_on == set(ray_nodes.values()), (ran_on, ray_nodes)
    assert readme.unused() == []
