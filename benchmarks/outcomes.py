"""Per-lane outcomes of the benchmark population, recorded to a compact ``.npz`` and compared.

    python -m benchmarks.outcomes record tests/sim/fixtures/lockstep_outcomes.npz
    python -m benchmarks.outcomes compare tests/sim/fixtures/lockstep_outcomes.npz

Eight configurations: mode (online, offline) × terrain (flat; a −2.5 m step at 50 s) × the
SPEC §6 shortcut (on, off), each the 50 rule sets of ``benchmarks.run.population`` over SPEC's
default grid (80,000 lanes, t_max 100 s, dt 1 ms). Per lane and configuration the file keeps
the discrete outcome — ``success``, ``episodes``, a recovery ``rclass`` (:func:`recovery_class`)
— and, to explain a difference, ``hops`` and ``recovery`` and ``distance`` as float32.

``record`` runs the configurations in ``--jobs`` processes; ``compare`` evaluates every lane
with the ``sim`` on the import path and prints, per configuration, how many lanes differ in
their discrete outcome and the per-rule-set success-rate differences.
"""

from __future__ import annotations

import argparse
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

import sim
from benchmarks.run import population

STEP = -2.5  # m, the step of the "step" terrain, at Scenario's default step_time (50 s)
FIELDS = ("success", "episodes", "rclass", "hops", "recovery", "distance")
RULE_SETS = len(population("online"))  # 50, in both modes
LANES = RULE_SETS * sim.Grid().size  # 80,000 per configuration


class Config(NamedTuple):
    mode: str
    terrain: str  # "flat" or "step"
    shortcut: bool

    @property
    def key(self) -> str:
        return f"{self.mode}-{self.terrain}-{'on' if self.shortcut else 'off'}"

    def scenario(self) -> sim.Scenario:
        height = STEP if self.terrain == "step" else 0.0
        return sim.Scenario(step_height=height, shortcut=self.shortcut)


CONFIGS = tuple(
    Config(mode, terrain, shortcut)
    for mode in ("online", "offline")
    for terrain in ("flat", "step")
    for shortcut in (True, False)
)


def recovery_class(mode: str, success: np.ndarray, recovery: np.ndarray) -> np.ndarray:
    """A discrete summary of the recovery, shape of ``success``, int8.

    Offline the recovery is a count (failed episodes before the first surviving one), so the
    class is the count itself (max_episodes for a failure). Online it is a time: 0 = survived
    without a parameter change, 1 = survived after changing a parameter, 2 = fell (t_max).
    """
    if mode == "offline":
        return recovery.astype(np.int8)
    return np.where(success, (recovery > 0.0).astype(np.int8), np.int8(2)).astype(np.int8)


def run_config(config: Config, lanes: slice = slice(None)) -> dict[str, np.ndarray]:
    """The fields of :data:`FIELDS` for lanes ``lanes`` of one configuration."""
    genomes = population(config.mode)
    g_idx, alpha0, k0, _ = sim.lanes(genomes, sim.Grid(), (0.0,))
    problem = sim.make_problem(config.mode, scenario=config.scenario())
    out = sim.evaluate_lanes(genomes, g_idx[lanes], alpha0[lanes], k0[lanes], problem)
    return {
        "success": out.success.astype(bool),
        "episodes": out.episodes.astype(np.uint8),
        "rclass": recovery_class(config.mode, out.success, out.recovery),
        "hops": out.hops.astype(np.uint32),
        "recovery": out.recovery.astype(np.float32),
        "distance": out.distance.astype(np.float32),
    }


def _timed(config: Config) -> tuple[Config, dict[str, np.ndarray], float]:
    start = time.perf_counter()
    fields = run_config(config)
    return config, fields, time.perf_counter() - start


def record(path: Path, jobs: int) -> None:
    arrays: dict[str, np.ndarray] = {}
    revision = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    arrays["revision"] = np.array(revision)
    with ProcessPoolExecutor(jobs) as pool:
        for config, fields, wall in pool.map(_timed, CONFIGS):
            print(f"{config.key:20} {wall:7.1f} s  success {fields['success'].mean():.5f}")
            for name, values in fields.items():
                arrays[f"{config.key}/{name}"] = values
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB) from revision {revision}")


def load(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """{configuration key: {field: array of 80,000 lanes}} of a recorded file."""
    with np.load(path) as data:
        return {c.key: {f: data[f"{c.key}/{f}"] for f in FIELDS} for c in CONFIGS}


def differing(old: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> np.ndarray:
    """Lanes whose discrete outcome (success, episodes, recovery class) differs."""
    return np.flatnonzero(
        (old["success"] != new["success"])
        | (old["episodes"] != new["episodes"])
        | (old["rclass"] != new["rclass"])
    )


def success_rate_change(old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Per rule set, the change of success rate (percentage points), shape (50,), from the
    lanes of all 50 rule sets in order (all of them, or every n-th lane with n dividing the
    grid's 1,600 starts)."""
    per_rule_set = new.reshape(RULE_SETS, -1).mean(axis=1) - old.reshape(RULE_SETS, -1).mean(axis=1)
    return 100.0 * per_rule_set


def compare(path: Path, jobs: int) -> None:
    recorded = load(path)
    with ProcessPoolExecutor(jobs) as pool:
        for config, fields, wall in pool.map(_timed, CONFIGS):
            old = recorded[config.key]
            diff = differing(old, fields)
            change = np.abs(success_rate_change(old["success"], fields["success"])).max()
            same = 100.0 * (1.0 - diff.size / old["success"].size)
            print(
                f"{config.key:20} {wall:7.1f} s  same {same:8.4f}%  differ {diff.size:4d}  "
                f"max |Δ success| {change:.4f} pt  lanes {diff.tolist()[:20]}"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("record", "compare"))
    parser.add_argument("path", type=Path)
    parser.add_argument("--jobs", type=int, default=2, help="processes")
    args = parser.parse_args()
    (record if args.action == "record" else compare)(args.path, args.jobs)


if __name__ == "__main__":
    main()
