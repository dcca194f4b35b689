"""``make bench-polling``: 50 concurrent pollers of one running job, on SQLite and PostgreSQL.

For each database the script starts ``slipevo serve --no-worker`` and one ``slipevo worker
--workers local`` on a fresh database, submits a paper-sized online job (50 genomes, SPEC's
1,600 starts, 100 generations: its worker keeps a core busy for the whole run) and, once the
job is running, lets wrk (Debian's ``wrk`` package, a C load generator on loopback, on the same
two cores) hold ``--pollers`` connections that each send ``GET /v1/jobs/ID`` again as soon as
the last answer came, for ``--seconds``. It prints requests per second and the latency
percentiles wrk measured, and how many answers were not 200 (or, with ``--conditional``, not
200 or 304).

``--conditional``: pollers as the client and the dashboard poll — each request carries the ETag
of the last answer in ``If-None-Match`` (an unchanged job is a 304 without a body).
``--target fitness``: poll the job's fitness figure instead of its record.
``--source DIR``: run the service of another checkout of slipevo (a comparison).

PostgreSQL: the server at ``--postgres-url`` (default ``SLIPEVO_TEST_POSTGRES_URL``), a fresh
schema dropped afterwards; without a URL only SQLite is measured.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
from sqlalchemy import create_engine, make_url, text

ROOT = Path(__file__).resolve().parents[1]
#: Lua for wrk: send the ETag of the last answer back as If-None-Match.
CONDITIONAL_LUA = """
local etag = nil
request = function()
  if etag then return wrk.format("GET", nil, {["If-None-Match"] = etag}) end
  return wrk.format("GET")
end
response = function(status, headers, body)
  if headers["etag"] then etag = headers["etag"] end
end
"""
JOB = {"mode": "online", "criterion": "success_rate", "generations": 100, "seed": 1}
TARGETS = {"job": "/v1/jobs/{id}", "fitness": "/v1/jobs/{id}/plots/fitness.png"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pollers", type=int, default=50)
    parser.add_argument("--seconds", type=int, default=20)
    parser.add_argument("--conditional", action="store_true")
    parser.add_argument("--target", choices=sorted(TARGETS), default="job")
    parser.add_argument("--database", choices=["sqlite", "postgresql", "both"], default="both")
    parser.add_argument("--postgres-url", default=os.environ.get("SLIPEVO_TEST_POSTGRES_URL"))
    parser.add_argument("--source", type=Path, default=ROOT)
    args = parser.parse_args()
    if shutil.which("wrk") is None:
        sys.exit("error: wrk is not installed (Debian: apt-get install wrk)")
    kinds = ["sqlite", "postgresql"] if args.database == "both" else [args.database]
    if "postgresql" in kinds and not args.postgres_url:
        print("PostgreSQL skipped: no --postgres-url and SLIPEVO_TEST_POSTGRES_URL is unset")
        kinds.remove("postgresql")
    print(f"source {args.source}; {args.pollers} pollers of {args.target}, {args.seconds} s, "
          f"{'conditional' if args.conditional else 'plain'} GETs; load {_load()}")  # fmt: skip
    print(f"{'database':<11} {'req/s':>8} {'p50 ms':>7} {'p90 ms':>7} {'p99 ms':>7} "
          f"{'answers':>9} {'other':>6}")  # fmt: skip
    for kind in kinds:
        with _database(kind, args.postgres_url) as url:
            result = measure(url, args)
        print(f"{kind:<11} {result['rate']:>8.0f} {result['p50']:>7.1f} {result['p90']:>7.1f} "
              f"{result['p99']:>7.1f} {result['requests']:>9} {result['other']:>6}")  # fmt: skip


def measure(url: str, args: argparse.Namespace) -> dict[str, float]:
    """Serve ``url``, run a job, poll it with wrk; wrk's figures."""
    folder = Path(tempfile.mkdtemp(prefix="slipevo-bench-"))
    env = {
        **os.environ,
        "PYTHONPATH": str(args.source),
        "SLIPEVO_DATABASE_URL": url,
        "SLIPEVO_WORKERS": "local",
    }
    env.pop("SLIPEVO_API_TOKEN", None)
    port = _free_port()
    python = [sys.executable, "-m", "clients.cli"]
    log = (folder / "service.log").open("wb")
    if (args.source / "clients" / "cli" / "database.py").exists():  # older ones upgrade on open
        subprocess.run([*python, "db", "upgrade"], cwd=args.source, env=env, stdout=log,
                       stderr=log, check=True)  # fmt: skip
    server = subprocess.Popen([*python, "serve", "--no-worker", "--port", str(port)],
                              cwd=args.source, env=env, stdout=log, stderr=log)  # fmt: skip
    worker = subprocess.Popen([*python, "worker"], cwd=args.source, env=env, stdout=log, stderr=log)
    base = f"http://127.0.0.1:{port}"
    try:
        job_id = _running_job(base, args.target)
        return _wrk(base + TARGETS[args.target].format(id=job_id), args, folder)
    finally:
        for process in (worker, server):
            process.terminate()
        for process in (worker, server):
            try:
                process.wait(30)
            except subprocess.TimeoutExpired:
                process.kill()
        shutil.rmtree(folder, ignore_errors=True)


def _running_job(base: str, target: str) -> str:
    """Submit the job once the server answers; its id once it runs (with a generation, for
    the fitness figure)."""
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        try:
            job = httpx.post(f"{base}/v1/jobs", json=JOB, timeout=5).json()
            break
        except httpx.TransportError:
            time.sleep(0.2)
    while time.monotonic() < deadline:
        now = httpx.get(f"{base}/v1/jobs/{job['id']}", timeout=5).json()
        if now["status"] == "running" and (target == "job" or now["progress"]["generation"]):
            return str(job["id"])
        time.sleep(0.2)
    raise SystemExit("error: the job did not start")


def _wrk(url: str, args: argparse.Namespace, folder: Path) -> dict[str, float]:
    command = [
        "wrk",
        "-t2",
        f"-c{args.pollers}",
        f"-d{args.seconds}s",
        "--latency",
        "--timeout",
        "10s",
    ]
    if args.conditional:
        script = folder / "conditional.lua"
        script.write_text(CONDITIONAL_LUA)
        command += ["-s", str(script)]
    out = subprocess.run([*command, url], capture_output=True, text=True, check=True).stdout
    requests = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    other = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    return {
        "rate": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),  # type: ignore[union-attr]
        "p50": _ms(out, "50%"),
        "p90": _ms(out, "90%"),
        "p99": _ms(out, "99%"),
        "requests": requests,
        "other": int(other.group(1)) if other else 0,
    }


def _ms(out: str, percentile: str) -> float:
    value, unit = re.search(rf"{percentile}\s+([\d.]+)(us|ms|s)\b", out).groups()  # type: ignore[union-attr]
    return float(value) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


@contextmanager
def _database(kind: str, postgres_url: str | None) -> Iterator[str]:
    """A fresh SQLite file, or a fresh schema on the PostgreSQL server (dropped after)."""
    if kind == "sqlite":
        with tempfile.TemporaryDirectory(prefix="slipevo-bench-db-") as folder:
            yield f"sqlite:///{folder}/slipevo.db"
        return
    assert postgres_url is not None
    schema = f"slipevo_bench_{os.getpid()}"
    admin = create_engine(postgres_url)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        url = make_url(postgres_url).update_query_dict({"options": f"-csearch_path={schema}"})
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()
