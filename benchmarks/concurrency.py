"""``make bench-concurrency``: six quick evolutions through the service, side by side, against
the same six run back to back with ``slipevo evolve``.

Setups (each on a fresh SQLite database behind ``slipevo serve --no-worker``, the jobs submitted
before any worker starts, the workers started with ``--until-idle``):

- ``evolve``: the six runs one after another, each its own ``slipevo evolve`` process (the
  reference: ``sum`` is its wall time);
- ``1 worker``: one ``slipevo worker``;
- ``2 workers``: two ``slipevo worker`` processes;
- ``concurrency 2``: one ``slipevo worker --concurrency 2``.

The six are submitted as one study (``POST /v1/studies``, ``replicates: 6``) when the server
has that route, else as six ``POST /v1/jobs`` (``--jobs`` forces the latter). For each setup the
script prints the wall time (from the first submission to the last worker's exit, worker
start-up included, as each ``evolve`` includes its own), its ratio to the back-to-back sum
(goal: ≤ 1.05), the share of the machine's CPU time that was busy (``/proc/stat``: every
process on the machine, other users' too), the share this benchmark's own processes used
(``getrusage`` of its finished children over wall × cores), the longest gap between two jobs of
one worker (the database's attempt times: from a job's end to the next job's start) and whether
every job's best genome is the one ``evolve`` found for the same seed.

Evaluation: ``--workers local`` (default; the kernel threads of each process) or ``ray`` (a local
Ray cluster per worker process). Workers run at the CPU priority of ``evolve`` (nice 0,
``SLIPEVO_WORKER_NICE=0``), so that other work on the machine slows both alike. ``--rounds N``
measures every setup N times, taking turns, and prints each setup's median wall (and its other
figures from that round). The load average after each setup is printed: the machine may be
shared, and everything else that runs on it shows in the busy share and the wall times; the
``cpu s`` column (this benchmark's own CPU seconds) is the least disturbed by it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
PYTHON = [sys.executable, "-m", "clients.cli"]
RUNS = 6
#: The six runs' shared settings: offline on SPEC's grid, a few small generations.
BASE: dict[str, Any] = {
    "mode": "offline",
    "criterion": "success_rate",
    "population": 10,
    "generations": 6,
    "grid": {
        "angles": {"min": 20.0, "max": 90.0, "count": 40},
        "stiffness": {"min": 2_000.0, "max": 80_000.0, "count": 40},
    },
    "scenario": {"t_max": 100.0},
}
#: (label, worker processes, jobs each runs at once).
SETUPS = [("1 worker", 1, 1), ("2 workers", 2, 1), ("concurrency 2", 1, 2)]


@dataclass(frozen=True)
class Measured:
    """One setup's figures."""

    wall: float  # s
    busy: float  # share of the machine's CPU time busy (all processes)
    own: float  # share of the machine's CPU time used by this benchmark's children
    gap: float | None  # s: the longest idle time of a worker slot between two of its jobs
    cpu: float  # s: CPU time of this benchmark's processes
    genomes: list[list[float]]  # each seed's best genome, in seed order


class Meter:
    """Wall time, the machine's busy CPU time (/proc/stat) and this process's finished
    children's CPU time (getrusage), from its start to :meth:`stop`."""

    def __init__(self) -> None:
        self.cores = os.cpu_count() or 1
        self._wall, self._stat, self._children = time.monotonic(), _stat(), _children_cpu()

    def stop(self) -> tuple[float, float, float, float]:
        """(wall s, busy share, own share, own CPU s)."""
        wall = time.monotonic() - self._wall
        busy_before, total_before = self._stat
        busy, total = _stat()
        cpu = _children_cpu() - self._children
        return (
            wall,
            (busy - busy_before) / max(total - total_before, 1),
            cpu / (wall * self.cores),
            cpu,
        )


def _stat() -> tuple[int, int]:
    """(busy, total) jiffies of all CPUs (busy: all but idle and iowait)."""
    fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
    total = sum(fields[:8])  # user nice system idle iowait irq softirq steal
    return total - fields[3] - fields[4], total


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", choices=["local", "ray"], default="local")
    parser.add_argument("--generations", type=int, default=BASE["generations"])
    parser.add_argument("--population", type=int, default=BASE["population"])
    parser.add_argument("--jobs", action="store_true", help="six POST /v1/jobs, not a study")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--source", type=Path, default=ROOT)
    args = parser.parse_args()
    base = {**BASE, "generations": args.generations, "population": args.population}
    folder = Path(tempfile.mkdtemp(prefix="slipevo-bench-concurrency-"))
    env = {**os.environ, "PYTHONPATH": str(args.source), "SLIPEVO_WORKERS": args.workers,
           "SLIPEVO_WORKER_NICE": "0"}  # fmt: skip
    env.pop("SLIPEVO_API_TOKEN", None)
    env.pop("SLIPEVO_DATABASE_URL", None)
    print(f"{RUNS} runs: {json.dumps(base)}; workers {args.workers}; {os.cpu_count()} cores")
    header = (f"{'setup':<15} {'load':>5} {'wall s':>7} {'ratio':>6} {'busy':>5} {'own':>5} "
              f"{'cpu s':>6} {'gap s':>6}  same genomes")  # fmt: skip
    print(header)
    rounds: dict[str, list[Measured]] = {}
    try:
        for number in range(args.rounds):
            reference = back_to_back(base, args, env, folder / f"evolve-{number}")
            rounds.setdefault("evolve", []).append(reference)
            _row("evolve", reference, reference.wall, reference.genomes)
            for label, processes, concurrency in SETUPS:
                where = folder / f"{label.replace(' ', '-')}-{number}"
                measured = service(base, args, env, where, processes, concurrency)
                rounds.setdefault(label, []).append(measured)
                _row(label, measured, reference.wall, reference.genomes)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    if args.rounds > 1:
        print(f"medians of {args.rounds} rounds (ratio: to the median back-to-back sum)")
        print(header)
        median = {label: _median(values) for label, values in rounds.items()}
        for label, m in median.items():
            _row(label, m, median["evolve"].wall, median["evolve"].genomes, load=False)


def _median(values: list[Measured]) -> Measured:
    """The round of the median wall time (the lower of the two middle ones)."""
    return sorted(values, key=lambda m: m.wall)[(len(values) - 1) // 2]


def _row(
    label: str, m: Measured, total: float, genomes: list[list[float]], *, load: bool = True
) -> None:
    gap = "" if m.gap is None else f"{m.gap:.2f}"
    same = "yes" if m.genomes == genomes else "NO"
    now = f"{os.getloadavg()[0]:>5.1f}" if load else f"{'':>5}"
    print(f"{label:<15} {now} {m.wall:>7.1f} {m.wall / total:>6.3f} "
          f"{m.busy:>5.0%} {m.own:>5.0%} {m.cpu:>6.1f} {gap:>6}  {same}", flush=True)  # fmt: skip


def back_to_back(
    base: dict[str, Any], args: argparse.Namespace, env: dict[str, str], folder: Path
) -> Measured:
    """The six runs, one ``slipevo evolve`` process after another."""
    folder.mkdir(parents=True, exist_ok=True)
    grid, t_max = base["grid"], base["scenario"]["t_max"]
    meter = Meter()
    for seed in range(1, RUNS + 1):
        command = [
            *PYTHON, "evolve", "--mode", base["mode"], "--criterion", base["criterion"],
            "--generations", str(base["generations"]), "--population", str(base["population"]),
            "--seed", str(seed), "--angles", _axis(grid["angles"]),
            "--stiffness", _axis(grid["stiffness"]), "--t-max", f"{t_max:g}",
            "--workers", args.workers, "--out", str(folder / f"s{seed}.json"),
        ]  # fmt: skip
        subprocess.run(command, cwd=args.source, env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, check=True)  # fmt: skip
    wall, busy, own, cpu = meter.stop()
    genomes = [json.loads((folder / f"s{s}.json").read_text())["genome"] for s in _seeds()]
    return Measured(wall, busy, own, None, cpu, genomes)


def _axis(axis: dict[str, float]) -> str:
    """A grid axis as ``slipevo evolve`` takes it: MIN:MAX:COUNT."""
    return f"{axis['min']:g}:{axis['max']:g}:{axis['count']:g}"


def _seeds() -> range:
    return range(1, RUNS + 1)


def service(
    base: dict[str, Any],
    args: argparse.Namespace,
    env: dict[str, str],
    folder: Path,
    processes: int,
    concurrency: int,
) -> Measured:
    """The six runs as jobs of a fresh service, run by ``processes`` workers of
    ``concurrency`` slots each."""
    folder.mkdir(parents=True, exist_ok=True)
    env = {**env, "SLIPEVO_DATABASE_URL": f"sqlite:///{folder / 'slipevo.db'}",
           "SLIPEVO_POLL_SECONDS": "0.2"}  # fmt: skip
    log = (folder / "service.log").open("wb")
    subprocess.run([*PYTHON, "db", "upgrade"], cwd=args.source, env=env, stdout=log,
                   stderr=log, check=True)  # fmt: skip
    port = _free_port()
    server = subprocess.Popen([*PYTHON, "serve", "--no-worker", "--port", str(port)],
                              cwd=args.source, env=env, stdout=log, stderr=log)  # fmt: skip
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
    try:
        _wait_healthy(client)
        meter = Meter()
        ids = _submit(client, base, args.jobs)
        worker = [*PYTHON, "worker", "--until-idle", "--concurrency", str(concurrency)]
        started = [
            subprocess.Popen(worker, cwd=args.source, env=env, stdout=log, stderr=log)
            for _ in range(processes)
        ]
        for process in started:
            if process.wait() != 0:
                raise SystemExit(f"error: a worker failed; see {folder / 'service.log'}")
        jobs = [client.get(f"/v1/jobs/{job_id}").json() for job_id in ids]
        if any(job["status"] != "succeeded" for job in jobs):
            raise SystemExit(f"error: not every job succeeded: {[j['status'] for j in jobs]}")
        genomes = [client.get(f"/v1/jobs/{job_id}/best").json()["genome"] for job_id in ids]
        server.terminate()
        server.wait(30)
        wall, busy, own, cpu = meter.stop()
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    return Measured(wall, busy, own, _longest_gap(jobs), cpu, genomes)


def _submit(client: httpx.Client, base: dict[str, Any], jobs_only: bool) -> list[str]:
    """The six jobs' ids in seed order: one study of ``replicates: 6`` when the server has
    ``POST /v1/studies`` (and not ``jobs_only``), else six jobs."""
    if not jobs_only:
        study = {"name": "bench", "base": {**base, "seed": 1}, "replicates": RUNS}
        answer = client.post("/v1/studies", json=study)
        if answer.status_code == 201:
            return [job["job_id"] for job in sorted(answer.json()["jobs"],
                                                    key=lambda j: j["index"])]  # fmt: skip
        if answer.status_code not in (404, 405):
            raise SystemExit(f"error: POST /v1/studies: {answer.status_code} {answer.text}")
    print("(as six POST /v1/jobs)", flush=True)
    ids = []
    for seed in _seeds():
        answer = client.post("/v1/jobs", json={**base, "seed": seed})
        answer.raise_for_status()
        ids.append(answer.json()["id"])
    return ids


def _longest_gap(jobs: list[dict[str, Any]]) -> float:
    """The longest time, s, from the end of one of a worker's jobs to the next start of one
    (the database's attempt times): how long a slot stood idle between two jobs."""
    by_worker: dict[str, list[tuple[datetime, datetime]]] = {}
    for job in jobs:
        for attempt in job["attempts"]:
            span = (_time(attempt["started_at"]), _time(attempt["ended_at"]))
            by_worker.setdefault(attempt["worker_id"], []).append(span)
    gaps = [0.0]
    for spans in by_worker.values():
        starts = sorted(start for start, _ in spans)
        for _, end in spans:
            later = [start for start in starts if start >= end]
            if later:
                gaps.append((later[0] - end).total_seconds())
    return max(gaps)


def _time(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def _wait_healthy(client: httpx.Client) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if client.get("/healthz").status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    raise SystemExit("error: the server did not start")


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


if __name__ == "__main__":
    main()
