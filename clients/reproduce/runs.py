"""The reproduction's results folder of GA runs: every run checkpointed, finished runs skipped.

Each GA run of the protocol has a name, ``MODE_CRITERION_sSEED`` (``MODE_CRITERION_rough_sSEED``
for the robustness experiment's terrain-set runs), and up to three files in the runs folder:

- ``NAME.ckpt.json``: the GA state after the last evaluated generation with every generation's
  summary (:func:`worker.state.save_checkpoint`, the format of ``slipevo evolve --checkpoint``),
  written atomically after every generation;
- ``NAME.best.json``: the run's best rule set (``slipevo evolve --out``), once it is finished;
- ``NAME.time.json``: ``{"wall_s": …, "generations": …}``, the wall time (s) this tool spent on
  the run and over how many generations (absent for runs made by ``slipevo evolve``).

A run whose checkpoint has evaluated every generation is finished and not run again; one with
fewer is resumed from its checkpoint (the same results as an uninterrupted run, SPEC §5); a
missing one is started. A checkpoint made with other settings (but the number of generations,
which a resume may extend) is refused. With ``commit`` every written file is also committed with
git (at most every :data:`COMMIT_EVERY_S` s during a run, when it finishes, and when the
invocation stops half-way through it: a generation limit or Ctrl-C).
"""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import sim
from worker.fitness import Criterion
from worker.ga import evolve
from worker.results import BestRuleSet, GenerationStats
from worker.run import Workers, best_record, evaluator_for
from worker.settings import EvolutionSettings
from worker.state import GAState, load_checkpoint, save_checkpoint

COMMIT_EVERY_S = 600.0  # s: with commit, a run's checkpoint is committed at most this often
Log = Callable[[str], None]


class RunStatus(StrEnum):
    """Where a run of the protocol stands in the runs folder."""

    FINISHED = "finished"  # every generation evaluated
    UNFINISHED = "unfinished"  # a checkpoint with fewer generations
    MISSING = "missing"  # no checkpoint


class ForeignCheckpointError(ValueError):
    """A checkpoint in the runs folder was made with other settings than the protocol's."""


class StoppedError(Exception):
    """The generation limit of this invocation was reached; the checkpoints are kept."""


@dataclass(frozen=True)
class RunSpec:
    """One GA run of the protocol: its file name and settings."""

    name: str
    settings: EvolutionSettings


def run_name(mode: sim.Mode | str, criterion: Criterion | str, seed: int, rough: bool) -> str:
    """``MODE_CRITERION_sSEED`` or, for a terrain-set run, ``MODE_CRITERION_rough_sSEED``."""
    return f"{mode}_{criterion}{'_rough' if rough else ''}_s{seed}"


@dataclass
class Limit:
    """At most ``generations`` GA generations in this invocation (None: no limit)."""

    generations: int | None = None
    done: int = 0

    @property
    def spent(self) -> bool:
        return self.generations is not None and self.done >= self.generations

    def take(self, more: bool) -> None:
        """Count one generation; :class:`StoppedError` if the limit is reached and ``more``
        generations of the run remain."""
        self.done += 1
        if more:
            self.check()

    def check(self) -> None:
        """:class:`StoppedError` when no generation may run any more."""
        if self.spent:
            raise StoppedError(f"stopped after {self.done} GA generations (the limit)")


@dataclass(frozen=True)
class RunOutcome:
    """A finished run: every generation's statistics, its best rule set, the wall time
    recorded for it (s, over ``timed_generations``; None if none) and the generations
    evaluated now."""

    history: tuple[GenerationStats, ...]
    best: BestRuleSet
    wall_s: float | None
    timed_generations: int
    generations_run: int


class RunsFolder:
    """The GA runs of a reproduction in ``path`` (made if missing)."""

    def __init__(self, path: Path, *, commit: bool = False, log: Log = lambda line: None) -> None:
        self.path = Path(path)
        self.commit = commit
        self.log = log
        self.path.mkdir(parents=True, exist_ok=True)

    def file(self, spec: RunSpec, kind: str) -> Path:
        """``NAME.KIND.json`` (kind: ckpt, best or time)."""
        return self.path / f"{spec.name}.{kind}.json"

    def status(self, spec: RunSpec) -> tuple[RunStatus, GAState | None]:
        """The run's status and its checkpointed state (:class:`ForeignCheckpointError` if it was
        made with other settings)."""
        checkpoint = self.file(spec, "ckpt")
        if not checkpoint.exists():
            return RunStatus.MISSING, None
        settings, state = load_checkpoint(checkpoint)
        _check_same(checkpoint, settings, spec.settings, state)
        done = state.generation >= spec.settings.generations
        return (RunStatus.FINISHED if done else RunStatus.UNFINISHED), state

    def run(self, spec: RunSpec, workers: Workers, limit: Limit) -> RunOutcome:
        """The finished run: read back when finished, else resumed or started and checkpointed
        after every generation (:class:`StoppedError` when ``limit`` runs out)."""
        status, state = self.status(spec)
        wall_s, timed = self._time(spec)
        if status == RunStatus.FINISHED and state is not None:
            best = best_record(spec.settings, state)
            self._write_best(spec, best)
            return RunOutcome(state.history, best, wall_s, timed, 0)
        limit.check()
        self.log(
            f"  {spec.name}: {status}, from generation {0 if state is None else state.generation}"
        )
        try:
            outcome = self._evolve(spec, state, workers, limit, wall_s or 0.0, timed)
        except (StoppedError, KeyboardInterrupt):  # keep what is done
            if self.file(spec, "ckpt").exists():
                done = load_checkpoint(self.file(spec, "ckpt"))[1].generation
                self._commit(spec, f"to generation {done} (resumable)")
            raise
        self._write_best(spec, outcome.best)
        self._commit(spec, f"finished ({spec.settings.generations} generations)")
        return outcome

    def _evolve(
        self, spec: RunSpec, state: GAState | None, workers: Workers, limit: Limit,
        wall_s: float, timed: int,
    ) -> RunOutcome:  # fmt: skip
        """Evaluate the missing generations, checkpointing each (and its time) as it ends."""
        settings, clock = spec.settings, {"last": time.perf_counter(), "committed": time.time()}
        record = {"wall_s": wall_s, "timed": timed, "run": 0}

        def on_generation(new: GAState) -> None:
            now = time.perf_counter()
            record["wall_s"] += now - clock["last"]
            record["timed"] += 1
            record["run"] += 1
            clock["last"] = now
            save_checkpoint(self.file(spec, "ckpt"), settings, new)
            self._save_time(spec, record["wall_s"], int(record["timed"]))
            best = new.best
            assert best is not None
            self.log(
                f"  {spec.name}: generation {new.generation}/{settings.generations} best "
                f"{best.success_rate:.2f}% {best.mean_recovery:.2f} {settings.mode.recovery_unit}"
            )
            if self.commit and time.time() - clock["committed"] >= COMMIT_EVERY_S:
                self._commit(spec, f"to generation {new.generation} (resumable)")
                clock["committed"] = time.time()
            limit.take(more=new.generation < settings.generations)

        with evaluator_for(settings, workers) as evaluator:
            final = evolve(settings, evaluator, state=state, on_generation=on_generation)
        best = best_record(settings, final)
        wall = round(record["wall_s"], 3)  # as NAME.time.json keeps it
        return RunOutcome(final.history, best, wall, int(record["timed"]), int(record["run"]))

    def _time(self, spec: RunSpec) -> tuple[float | None, int]:
        path = self.file(spec, "time")
        if not path.exists():
            return None, 0
        data: dict[str, Any] = json.loads(path.read_text())
        return float(data["wall_s"]), int(data["generations"])

    def _save_time(self, spec: RunSpec, wall_s: float, generations: int) -> None:
        text = json.dumps({"wall_s": round(wall_s, 3), "generations": generations}) + "\n"
        self.file(spec, "time").write_text(text)

    def _write_best(self, spec: RunSpec, best: BestRuleSet) -> None:
        """``NAME.best.json`` of a finished run, when it is not there yet."""
        path = self.file(spec, "best")
        if not path.exists():
            write_best(path, best)

    def _commit(self, spec: RunSpec, what: str) -> None:
        """With ``commit``: git-commit the run's files (only those) in the folder's repository."""
        if not self.commit:
            return
        files = [
            str(p) for kind in ("ckpt", "best", "time") if (p := self.file(spec, kind)).exists()
        ]
        message = f"{self.path.as_posix()}: {spec.name} {what}"
        git = ["git", "-C", str(self.path)]
        subprocess.run([*git, "add", "--", *files], check=True, capture_output=True)
        staged = subprocess.run([*git, "diff", "--cached", "--quiet", "--", *files])
        if staged.returncode:  # something changed
            commit = [*git, "commit", "--quiet", "-m", message, "--", *files]
            subprocess.run(commit, check=True, capture_output=True)
            self.log(f"  committed {spec.name} ({what})")


def write_best(path: Path, best: BestRuleSet) -> None:
    """A run's best rule set as ``slipevo evolve --out`` writes it."""
    path.write_text(json.dumps(best.model_dump(mode="json"), indent=2) + "\n")


def _check_same(
    path: Path, stored: EvolutionSettings, wanted: EvolutionSettings, state: GAState
) -> None:
    """ValueError unless the checkpoint is of ``wanted`` (its generations may be fewer)."""
    have, want = stored.to_dict(), wanted.to_dict()
    have.pop("generations")
    want.pop("generations")
    differ = sorted(key for key in want if have.get(key) != want[key])
    if differ:
        raise ForeignCheckpointError(
            f"{path} was made with other settings ({', '.join(differ)}); move it away or "
            "choose another results folder"
        )
    if state.generation > wanted.generations:
        raise ForeignCheckpointError(
            f"{path} has {state.generation} generations, the protocol {wanted.generations}; "
            "move it away or choose another results folder"
        )
