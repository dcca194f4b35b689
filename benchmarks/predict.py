"""``python -m benchmarks.predict``: a prediction — not a measurement — of one paper-scale job's
and the 15-run protocol's wall time on 8, 32 and 128 CPUs, from figures measured on the 2-core
machine (BENCHMARKS.md). The model (all times in seconds):

One generation of one job on N CPUs, in nodes of ``NODE_CPUS`` (one Ray task per node, its chunk
on the node's threads, so C = N / NODE_CPUS chunks)::

    T_gen(N) = t_serial + t_ray(C) + (1 + spread) · max(W / (N · e), w_max)

- W: the evaluation's work on one thread. From the paper-scale runs on 2 CPUs (wall T2 per
  generation): W = (T2 − t_serial − t_ray(1)) · 2e.
- e: the work done per CPU against one thread alone (the measured 2-thread speed-up 1.8 / 2).
- spread: the slowest of C strided chunks over their mean (a 1/32 chunk costs 3.0–3.2% of the
  whole against 3.125%, the halves 0::2 and 1::2 are 4% either side of their mean): 4%.
- w_max: the heaviest single lane, which one thread runs alone while the rest of the
  generation has ended (offline: 1.7% of a generation's work, the runaway lanes of the chunk
  benchmark; taken for both modes).
- t_ray(C): Ray's cost per evaluation: 0.01 s measured for one 2-CPU task (submission to
  result), plus an assumed 1 ms of the driver's per further task.
- t_serial: the GA's own step (2 ms for 50 genomes) and the generation's record in the database
  (``record_generation``: 76 ms median on SQLite, measured with the 2-core machine shared,
  load 9 — an upper bound); nothing overlaps them within one job.

A job is G = 100 generations. The 15-run protocol (6 offline, 6 online, 3 online on the
4-terrain set, whose lanes are 4 × an online run's: an upper bound, since falls end lanes
early) is either run back to back (``slipevo reproduce --full`` today: the sum of the jobs' own
times on N CPUs) or as one study with enough worker slots that every job runs at once on one
Ray cluster: then the wall is the larger of the throughput bound, all the evaluation work
spread over the N CPUs, (1 + spread) · ΣW·G / (N · e), and the longest job alone on N CPUs (its
critical path: its serial parts, Ray's cost and its heaviest lanes); the jobs' serial parts
overlap the others' evaluations.
"""

from __future__ import annotations

#: Wall time per generation of the paper-scale runs on 2 CPUs (Ray, 2 CPUs; BENCHMARKS.md
#: "Paper-scale runs": online 1 min 18 s, offline 7 min 30 s for 100 generations).
T2 = {"online": 78.0 / 100, "offline": 450.0 / 100}
GENERATIONS = 100
EFFICIENCY = 1.8 / 2  # per CPU, against one thread alone
SPREAD = 0.04
HEAVIEST_LANE = 0.017  # of a generation's work
RAY_FIRST, RAY_PER_TASK = 0.010, 0.001
SERIAL = 0.002 + 0.076
NODE_CPUS = 8
CPUS = (8, 32, 128)
#: The protocol's runs: (mode of the work per generation, work factor, how many).
PROTOCOL = (("offline", 1.0, 6), ("online", 1.0, 6), ("online", 4.0, 3))


def ray_cost(chunks: int) -> float:
    """Ray's cost of one evaluation of ``chunks`` tasks, s."""
    return RAY_FIRST + RAY_PER_TASK * (chunks - 1)


def work(mode: str) -> float:
    """W: one generation's evaluation work on one thread, s."""
    return (T2[mode] - SERIAL - ray_cost(1)) * 2 * EFFICIENCY


def generation(w: float, cpus: int) -> float:
    """T_gen on ``cpus`` CPUs of a generation of work ``w``, s."""
    chunks = max(1, cpus // NODE_CPUS)
    compute = max(w / (cpus * EFFICIENCY), HEAVIEST_LANE * w)
    return SERIAL + ray_cost(chunks) + (1 + SPREAD) * compute


def job(w: float, cpus: int) -> float:
    """One job's wall, s."""
    return GENERATIONS * generation(w, cpus)


def protocol(cpus: int) -> tuple[float, float]:
    """(back to back, one study with every job at once), s."""
    runs = [(work(mode) * factor, count) for mode, factor, count in PROTOCOL]
    serial = sum(count * job(w, cpus) for w, count in runs)
    total = sum(count * w * GENERATIONS for w, count in runs)
    throughput = (1 + SPREAD) * total / (cpus * EFFICIENCY)
    longest = max(job(w, cpus) for w, _ in runs)
    return serial, max(throughput, longest)


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 120 else f"{seconds:.0f} s"


def main() -> None:
    print(f"W per generation, one thread: online {work('online'):.2f} s, "
          f"offline {work('offline'):.2f} s")  # fmt: skip
    print(f"{'CPUs':>5} {'online job':>11} {'offline job':>12} {'protocol back to back':>22} "
          f"{'protocol as one study':>22}")  # fmt: skip
    for cpus in CPUS:
        serial, study = protocol(cpus)
        print(f"{cpus:>5} {_minutes(job(work('online'), cpus)):>11} "
              f"{_minutes(job(work('offline'), cpus)):>12} {_minutes(serial):>22} "
              f"{_minutes(study):>22}")  # fmt: skip


if __name__ == "__main__":
    main()
