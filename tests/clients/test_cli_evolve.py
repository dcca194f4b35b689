"""``slipevo evolve`` end to end: best.json, checkpoints and resume, Ray, bad input."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import sim
from clients.cli.main import app
from worker.evaluators import LocalEvaluator
from worker.ga import evolve
from worker.settings import EvolutionSettings

SMALL = ["--angles", "55:80:5", "--stiffness", "10000:45000:5", "--t-max", "10"]
RUN = ["evolve", "--mode", "online", "--population", "8", "--seed", "3", *SMALL]


def _settings(generations: int) -> EvolutionSettings:
    return EvolutionSettings(
        mode=sim.Mode.ONLINE,
        generations=generations,
        population=8,
        seed=3,
        grid=sim.Grid(sim.Axis(55, 80, 5), sim.Axis(10_000, 45_000, 5)),
        scenario=sim.Scenario(t_max=10.0),
    )


def test_best_json_equals_the_library_run(tmp_path: Path) -> None:
    out = tmp_path / "best.json"
    result = CliRunner().invoke(app, [*RUN, "--generations", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    best = json.loads(out.read_text())
    settings = _settings(3)
    final = evolve(settings, LocalEvaluator(settings.problem(), settings.grid))
    assert final.best is not None
    assert best["genome"] == final.best.genome.tolist()
    assert best["success_rate"] == final.best.success_rate
    assert best["mean_recovery"] == final.best.mean_recovery
    assert best["rendering"] == sim.genome.render(final.best.genome)
    assert best["settings"]["population"] == 8 and best["settings"]["mode"] == "online"
    # The figures are the genome's own: re-evaluate it independently.
    ev = sim.evaluate(np.array(best["genome"]), "online", grid=settings.grid,
                      scenario=settings.scenario)  # fmt: skip
    assert float(ev.success_rate[0]) == best["success_rate"]


def test_one_line_per_generation_when_not_a_terminal() -> None:
    result = CliRunner().invoke(app, [*RUN, "--generations", "2"])
    assert result.exit_code == 0, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("generation ")]
    assert [line.split()[1] for line in lines] == ["1/2", "2/2"]


def test_resume_in_a_new_process_equals_one_run(tmp_path: Path) -> None:
    whole, half = tmp_path / "whole.json", tmp_path / "half.json"
    check = tmp_path / "ck.json"
    assert CliRunner().invoke(app, [*RUN, "--generations", "4", "--out", str(whole)]).exit_code == 0
    assert (
        CliRunner().invoke(app, [*RUN, "--generations", "2", "--checkpoint", str(check)]).exit_code
        == 0
    )
    slipevo = Path(sys.executable).with_name("slipevo")
    done = subprocess.run(
        [str(slipevo), "evolve", "--mode", "online", "--resume", str(check), "--generations", "4",
         "--out", str(half)],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    a, b = json.loads(whole.read_text()), json.loads(half.read_text())
    assert a == b
    assert json.loads(check.read_text())["state"]["generation"] == 4


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--population", "2"], "--population"),
        (["--criterion", "speed"], "--criterion"),
        (["--workers", "gpu"], "--workers"),
        (["--generations", "0"], "--generations"),
        (["--dt", "-1"], "--dt"),
        (["--step-heights", "0,x"], "--step-heights"),
        (["--step-heights=0,100.5"], "--step-heights"),
        (["--step-heights", ",".join(["0"] * 17)], "must hold in [1, 16] values"),
        (["--step-height", "-1", "--step-heights", "0,-1"], "'--step-height', '--step-heights'"),
        (["--step-height", "0", "--step-heights", "0,-1"], "'--step-height', '--step-heights'"),
        (["--aggregate", "max"], "--aggregate"),
    ],
)
def test_bad_options_exit_2_with_one_line(args: list[str], message: str) -> None:
    result = CliRunner().invoke(app, [*RUN, "--generations", "1", *args])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert message in result.output


def test_resume_of_a_file_that_is_not_a_checkpoint(tmp_path: Path) -> None:
    bogus = tmp_path / "x.json"
    bogus.write_text('{"hello": 1}')
    result = CliRunner().invoke(app, ["evolve", "--mode", "online", "--resume", str(bogus)])
    assert result.exit_code == 2
    assert "not a slipevo checkpoint" in result.output


def test_ray_workers_give_the_local_result(tmp_path: Path) -> None:
    local, ray = tmp_path / "local.json", tmp_path / "ray.json"
    args = [*RUN, "--generations", "2"]
    assert CliRunner().invoke(app, [*args, "--out", str(local)]).exit_code == 0
    result = CliRunner().invoke(app, [*args, "--workers", "ray", "--ray-cpus", "2",
                                      "--out", str(ray)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert json.loads(local.read_text()) == json.loads(ray.read_text())


@pytest.mark.parametrize("aggregate", ["mean", "min"])
def test_a_terrain_set_run_reports_each_terrain(tmp_path: Path, aggregate: str) -> None:
    out = tmp_path / "best.json"
    terrains = ["--step-heights=-0.5,0,0.1", "--step-time", "4", "--aggregate", aggregate]
    result = CliRunner().invoke(app, [*RUN, "--generations", "2", *terrains, "--out", str(out)])
    assert result.exit_code == 0, result.output
    best = json.loads(out.read_text())
    scenario = sim.Scenario(t_max=10.0, step_time=4.0, step_heights=(-0.5, 0.0, 0.1))
    settings = dataclasses.replace(_settings(2), scenario=scenario, aggregate=aggregate)
    assert EvolutionSettings.from_dict(best["settings"]) == settings
    final = evolve(settings, LocalEvaluator(settings.problem(), settings.grid))
    assert final.best is not None and best["genome"] == final.best.genome.tolist()
    for terrain, height in zip(best["terrains"], scenario.step_heights, strict=True):
        ev = sim.evaluate(np.array(best["genome"]), "online", grid=settings.grid,
                          scenario=scenario.on_terrain(height))  # fmt: skip
        assert (terrain["step_height"], terrain["success_rate"], terrain["mean_recovery"]) == (
            height,
            float(ev.success_rate[0]),
            float(ev.mean_recovery[0]),
        )
        assert f"step {height:g} m: success {terrain['success_rate']:.2f}%" in result.output
