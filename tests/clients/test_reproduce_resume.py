"""The reproduction is resumable: runs checkpointed in the results folder, finished ones skipped,
unfinished ones resumed to the numbers of an uninterrupted run; the top three rule sets."""

from __future__ import annotations

import subprocess
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from small import TINY_GRID
from typer.testing import CliRunner

import sim
from clients.cli.main import app
from clients.reproduce import (
    ClaimId,
    Config,
    ForeignCheckpointError,
    Output,
    Reproduction,
    StoppedError,
    reproduce,
)
from clients.reproduce.evolution import top_rule_sets
from clients.reproduce.experiments import full_config, run_specs
from clients.reproduce.results import GARun, RunGeneration
from clients.reproduce.robustness import rough_specs
from clients.reproduce.runs import RunsFolder, RunStatus
from worker.results import BestRuleSet
from worker.state import load_checkpoint, save_checkpoint

GRID = TINY_GRID
#: Tiny, three generations per run (so that a limit can stop a run half-way), no robustness.
TINY = Config(
    "tiny", grid=GRID, t_max=3.0, population=4, generations=3, seeds=(1,), paper_baseline=False,
    step_heights=(-2.5, 0.0, 0.3), terrain=None,
)  # fmt: skip
NAMES = ("offline_success_rate_s1", "offline_recovery_time_s1", "online_success_rate_s1",
         "online_recovery_time_s1")  # fmt: skip
VOLATILE = {"date", "machine", "timings", "command", "claims", "runs"}
RUN_VOLATILE = {"wall_s", "timed_generations", "generations_run"}


@pytest.fixture(scope="module")
def whole(tmp_path_factory: pytest.TempPathFactory) -> Reproduction:
    """An uninterrupted reproduction."""
    return reproduce(TINY, Output.at(tmp_path_factory.mktemp("whole")))


def _same_numbers(a: Reproduction, b: Reproduction) -> None:
    """Every number but the wall times and the work done now is the same."""
    assert a.model_dump(mode="json", exclude=VOLATILE) == b.model_dump(
        mode="json", exclude=VOLATILE
    )
    runs = [[r.model_dump(mode="json", exclude=RUN_VOLATILE) for r in x.runs] for x in (a, b)]
    assert runs[0] == runs[1]
    untimed = [[c for c in x.claims if not c.id.startswith("timing.")] for x in (a, b)]
    assert untimed[0] == untimed[1] and len(untimed[0]) >= 15


def _generation(folder: Path, name: str) -> int | None:
    path = folder / "runs" / f"{name}.ckpt.json"
    return load_checkpoint(path)[1].generation if path.exists() else None


def test_an_interrupted_reproduction_resumes_to_the_same_numbers(
    whole: Reproduction, tmp_path: Path
) -> None:
    out = Output.at(tmp_path)
    with pytest.raises(StoppedError):  # the first run, then one generation of the second
        reproduce(TINY, out, max_generations=4)
    assert [_generation(tmp_path, n) for n in NAMES] == [3, 1, None, None]
    assert not (tmp_path / "REPRODUCTION.md").exists()
    assert not (tmp_path / "runs" / f"{NAMES[1]}.best.json").exists()
    again = reproduce(TINY, out)
    assert [r.generations_run for r in again.runs] == [0, 2, 3, 3]
    _same_numbers(whole, again)
    assert [r.name for r in again.runs] == list(NAMES)
    assert (
        "1 finished before this invocation, 3 run or resumed now (8 generations)"
        in (tmp_path / "REPRODUCTION.md").read_text()
    )


def test_finished_runs_are_read_back_without_any_ga_work(tmp_path: Path) -> None:
    out = Output.at(tmp_path)
    first = reproduce(TINY, out)
    runs = tmp_path / "runs"
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in runs.iterdir()}
    again = reproduce(TINY, out, max_generations=0)  # no generation may run, none has to
    assert [r.generations_run for r in again.runs] == [0, 0, 0, 0]
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in runs.iterdir()} == before
    assert sorted(before) == sorted(
        f"{n}.{k}.json" for n in NAMES for k in ("ckpt", "best", "time")
    )
    _same_numbers(first, again)
    assert [r.wall_s for r in again.runs] == [r.wall_s for r in first.runs]  # recorded before


def test_a_checkpoint_of_other_settings_is_refused(tmp_path: Path) -> None:
    out = Output.at(tmp_path)
    with pytest.raises(StoppedError):
        reproduce(TINY, out, max_generations=1)
    path = tmp_path / "runs" / f"{NAMES[0]}.ckpt.json"
    settings, state = load_checkpoint(path)
    other = settings.from_dict({**settings.to_dict(), "seed": 2})
    save_checkpoint(path, other, state)
    with pytest.raises(ForeignCheckpointError, match="seed"):
        reproduce(TINY, out)
    result = CliRunner().invoke(app, ["reproduce", "--out-dir", str(tmp_path)])
    assert result.exit_code == 1 and "was made with other settings" in result.output
    assert "Traceback" not in result.output


def test_the_cli_stops_at_its_generation_limit_with_status_75(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["reproduce", "--out-dir", str(tmp_path), "--max-generations", "0"]
    )
    assert result.exit_code == 75, result.output
    assert "run again to continue" in result.output and not list(tmp_path.glob("runs/*.json"))


def test_commit_commits_each_runs_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for key, value in {
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@example.org",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@example.org",
    }.items():
        monkeypatch.setenv(key, value)  # fmt: skip
    subprocess.run(["git", "init", "--quiet", str(tmp_path)], check=True)
    (tmp_path / "other.txt").write_text("not the reproduction's\n")
    subprocess.run(["git", "-C", str(tmp_path), "add", "other.txt"], check=True)
    out = Output.at(tmp_path / "repro")
    with pytest.raises(StoppedError):
        reproduce(TINY, out, commit=True, max_generations=4)
    reproduce(TINY, out, commit=True)

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(tmp_path), *args], check=True,
                              capture_output=True, text=True).stdout  # fmt: skip

    subjects = git("log", "--reverse", "--format=%s").splitlines()
    assert [s.split(": ")[1] for s in subjects] == [
        f"{NAMES[0]} finished (3 generations)",
        f"{NAMES[1]} to generation 1 (resumable)",
        *(f"{n} finished (3 generations)" for n in NAMES[1:]),
    ]
    tracked = set(git("ls-files").split())
    assert tracked >= {f"repro/runs/{n}.{k}.json" for n in NAMES for k in ("ckpt", "best", "time")}
    assert "other.txt" not in git("show", "--name-only", "--format=", "HEAD")  # still staged only


DOCS = Path(__file__).parents[2] / "docs"


def test_the_committed_paper_scale_runs_are_finished_runs_of_the_full_protocol() -> None:
    """``make reproduce FULL=1`` in a checkout runs no GA generation for the committed runs."""
    folder = RunsFolder(DOCS / "reproduction" / "full" / "runs")
    config = full_config()
    specs = run_specs(config) + rough_specs(config)
    assert len(run_specs(config)) == 12
    for spec in specs:
        status, _ = folder.status(spec)
        if spec in run_specs(config):  # the terrain-set runs may not be there yet
            assert status == RunStatus.FINISHED, spec.name
        assert status in (RunStatus.FINISHED, RunStatus.MISSING), spec.name


def test_a_limit_during_the_terrain_set_runs_still_writes_the_report(tmp_path: Path) -> None:
    """The report says plainly that the terrain-set runs are not there yet; a rerun adds them."""
    rough = replace(TINY, terrain=(0.0, -2.5))
    out = Output.at(tmp_path)
    first = reproduce(rough, out, max_generations=12 + 1)  # the flat runs, one rough generation
    assert first.unfinished == ["online_success_rate_rough_s1"]
    assert first.robustness is not None and first.robustness.rough is None
    assert "with 0 of 1 finished" in first.robustness.missing
    report = (tmp_path / "REPRODUCTION.md").read_text()
    assert "**not there yet**" in report
    assert first.claim(ClaimId.ROBUSTNESS).verdict == "n/a"
    again = reproduce(rough, out)
    assert again.unfinished == [] and again.robustness is not None
    assert again.robustness.rough is not None and not again.robustness.missing
    assert [r.generations_run for r in again.runs] == [0, 0, 0, 0, 2]
    assert again.claim(ClaimId.ROBUSTNESS).verdict != "n/a"
    assert "not there yet" not in (tmp_path / "REPRODUCTION.md").read_text()


# --- the top three ---------------------------------------------------------------------------


def _run(name: str, genome: list[float], success: float, recovery: float, **extra: Any) -> GARun:
    """A hand-made run of one generation whose best rule set is ``genome``."""
    mode = extra.pop("mode", "online")
    stats = {"generation": 0, "best_genome": genome, "best_success_rate": success,
             "best_mean_recovery": recovery, "mean_success_rate": success,
             "median_success_rate": success, "mean_mean_recovery": recovery,
             "median_mean_recovery": recovery}  # fmt: skip
    unit = sim.Mode(mode).recovery_unit
    best = BestRuleSet(
        genome=genome, rendering=name, success_rate=success, mean_recovery=recovery,
        recovery_unit=unit, generation=0, generations_evaluated=1, settings={},
    )  # fmt: skip
    return GARun(name=name, mode=mode, criterion="success_rate", seed=1, wall_s=None, best=best,
                 history=[RunGeneration(**stats, recovery_unit=unit)], figure="f.png",
                 **extra)  # fmt: skip


def _genome(k: float) -> list[float]:
    return [0, 1, 0, k, 0.5, 0, 1, 1, 0.5, 0.5]


def test_the_top_three_are_the_most_successful_distinct_rule_sets() -> None:
    runs = [
        _run("a", _genome(0.1), 20.0, 90.0),
        _run("b", _genome(0.2), 25.0, 95.0),
        _run("c", _genome(0.2), 25.0, 95.0),  # b's genome again: counted once, as b
        _run("d", _genome(0.3), 25.0, 80.0),  # as successful as b, quicker: first
        _run("e", _genome(0.4), 90.0, 10.0, mode="offline"),  # another mode
        _run("f", _genome(0.5), 40.0, 50.0, terrain=[0.0, -2.5]),  # not on flat ground
        _run("g", _genome(0.6), 20.0, 90.0),  # a's figures exactly: a was earlier
        _run("h", _genome(0.7), 5.0, 99.0),
    ]
    assert [r.name for r in top_rule_sets(runs, "online")] == ["d", "b", "a"]
    assert [r.name for r in top_rule_sets(runs, "online", count=5)] == ["d", "b", "a", "g", "h"]
    assert [r.name for r in top_rule_sets(runs, "offline")] == ["e"]
    with pytest.raises(ValueError, match="no GA run"):
        top_rule_sets(runs[:1], "offline")


def test_the_maps_are_of_the_top_three(whole: Reproduction) -> None:
    for mode in ("offline", "online"):
        tops = top_rule_sets(whole.runs, mode)
        maps = whole.maps.top(mode)
        assert [m.genome for m in maps] == [r.best.genome for r in tops]
        assert [m.success_rate for m in maps] == [r.best.success_rate for r in tops]
        assert [m.figure for m in maps] == [
            f"map_{mode}_top{i}.png" for i in range(1, len(maps) + 1)
        ]
