"""The model's settings on the command line: ``--adapt``, the body and rules options and
``--settings FILE`` reach the model in ``evaluate``, ``evolve`` (and its ``--resume``) and
``analyze`` (checked against ``sim.evaluate``, ``evolve`` and ``run_analysis`` under settings
built here); an option given overrides the file; a bad file is one line naming the field."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from small import TINY_GRID
from typer.testing import CliRunner

import sim
from clients.cli.main import app
from worker.analyses import AnalysisKind, AnalysisSpec, run_analysis
from worker.ga import evolve
from worker.run import evaluator_for
from worker.runners import LocalRunner
from worker.settings import EvolutionSettings

GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
#: A settings file: grid, scenario, adapt, body and rules away from SPEC's.
FILE: dict[str, Any] = {
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 3},
    "adapt": "stiffness",
    "body": {"mass": 60, "start_speed": 4.5},
    "rules": {"fixed_step_angle": 4, "gain_angle": 80, "max_episodes": 6},
}
#: The file's model with the options ``--adapt angle --mass 70 --threshold 0.02`` over it.
GRID = TINY_GRID
SCENARIO = sim.Scenario(t_max=3)
BODY = sim.Body(mass=70, start_speed=4.5)
RULES = sim.Rules(fixed_step_angle=4, gain_angle=80, max_episodes=6, threshold=0.02)
OVERRIDES = ["--adapt", "angle", "--mass", "70", "--threshold", "0.02"]


def _file(tmp_path: Path, data: object, name: str = "settings.json") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def _run(*args: str) -> Any:
    return CliRunner().invoke(app, list(args), env={"COLUMNS": "200"})


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_evaluate_takes_the_file_and_the_options_over_it(tmp_path: Path, mode: str) -> None:
    path = _file(tmp_path, FILE)
    genome = ",".join(str(g) for g in GENOME)
    result = _run("evaluate", "--mode", mode, "-g", genome, "--settings", str(path),
                  *OVERRIDES, "--json")  # fmt: skip
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)
    expected = sim.evaluate(np.array(GENOME), mode, grid=GRID, scenario=SCENARIO,
                            adapt="angle", body=BODY, rules=RULES)  # fmt: skip
    assert record["adapt"] == "angle" and record["starts"] == GRID.size
    assert record["success_rate"] == pytest.approx(float(expected.success_rate[0]))
    assert record["mean_recovery"] == pytest.approx(float(expected.mean_recovery[0]))
    spec = sim.evaluate(np.array(GENOME), mode, grid=GRID, scenario=SCENARIO)
    assert (record["success_rate"], record["mean_recovery"]) != (
        float(spec.success_rate[0]),
        float(spec.mean_recovery[0]),
    )  # the model's settings make a difference here
    # the grid and scenario options given override the file's too
    result = _run("evaluate", "--mode", mode, "-g", genome, "--settings", str(path),
                  "--angles", "65:75:2", "--json")  # fmt: skip
    assert json.loads(result.stdout)["grid"]["angles"] == {"min": 65, "max": 75, "count": 2}
    assert json.loads(result.stdout)["scenario"]["t_max"] == 3


def test_evolve_and_its_resume_keep_the_settings(tmp_path: Path) -> None:
    """A run of 2 generations resumed to 3 equals one run of 3 under the same settings; the
    best rule set's figures are ``sim.evaluate``'s under them."""
    path = _file(tmp_path, {**FILE, "population": 4, "seed": 5, "criterion": "recovery_time"})
    check, out = tmp_path / "run.ckpt.json", tmp_path / "best.json"
    args = ["evolve", "--mode", "offline", "--settings", str(path), *OVERRIDES]
    first = _run(*args, "--generations", "2", "--checkpoint", str(check))
    assert first.exit_code == 0, first.output
    refused = _run("evolve", "--mode", "offline", "--resume", str(check), "--adapt", "both")
    assert refused.exit_code == 2 and "'--resume'" in refused.output
    resumed = _run("evolve", "--mode", "offline", "--resume", str(check),
                   "--generations", "3", "--out", str(out))  # fmt: skip
    assert resumed.exit_code == 0, resumed.output
    best = json.loads(out.read_text())
    settings = EvolutionSettings(
        mode="offline", criterion="recovery_time", generations=3, population=4, seed=5,
        grid=GRID, scenario=SCENARIO, adapt="angle", body=BODY, rules=RULES,
    )  # fmt: skip
    assert best["settings"] == settings.to_dict()
    with evaluator_for(settings, "local") as evaluator:
        once = evolve(settings, evaluator)
    assert once.best is not None and best["genome"] == once.best.genome.tolist()
    figures = sim.evaluate(np.array(best["genome"]), "offline", grid=GRID, scenario=SCENARIO,
                           adapt="angle", body=BODY, rules=RULES)  # fmt: skip
    assert best["success_rate"] == pytest.approx(float(figures.success_rate[0]))
    assert best["mean_recovery"] == pytest.approx(float(figures.mean_recovery[0]))


def test_analyze_here_takes_the_file_and_the_options(tmp_path: Path) -> None:
    path = _file(tmp_path, FILE)
    genome = ",".join(str(g) for g in GENOME)
    result = _run("analyze", "stability_map", "--mode", "offline", "--genome", genome,
                  "--settings", str(path), *OVERRIDES)  # fmt: skip
    assert result.exit_code == 0, result.output
    got = json.loads(result.stdout)
    spec = AnalysisSpec(kind=AnalysisKind.STABILITY_MAP, mode=sim.Mode.OFFLINE,
                        genome=tuple(float(g) for g in GENOME), grid=GRID, scenario=SCENARIO,
                        adapt=sim.Adapt.ANGLE, body=BODY, rules=RULES)  # fmt: skip
    expected = run_analysis(spec, LocalRunner())
    assert got == expected.model_dump(mode="json")
    assert got["recovery_cap"] == RULES.max_episodes


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "is not valid JSON: Expecting property name"),
        ([1, 2], "expected a JSON object of settings"),
        ({"colour": "red"}, "colour: not a setting this command takes"),
        ({"mode": "online"}, "mode: not a setting this command takes"),
        ({"body": {"mass": -1}}, "body.mass: Input should be greater than 0"),
        ({"body": {"weight": 80}}, "body.weight: Unexpected keyword argument"),
        ({"rules": {"max_episodes": 0}}, "rules.max_episodes: Input should be greater than"),
        ({"rules": {"gain_angle": 0}}, "rules.gain_angle: Input should be greater than 0"),
        ({"body": {"gravity": 5e-324}}, "gravity"),  # subnormal (sim.settings)
        ({"adapt": "legs"}, "adapt: Input should be 'both', 'angle', 'stiffness' or 'none'"),
        ({"grid": {"angles": {"min": 80, "max": 60, "count": 3}}}, "grid.angles"),
    ],
)
def test_a_bad_settings_file_is_one_line_naming_the_field(
    tmp_path: Path, content: object, message: str
) -> None:
    path = _file(tmp_path, content)
    for command in (["evaluate", "-g", "baseline"], ["evolve"], ["analyze", "ablation", "-g",
                    "baseline"], ["submit"]):  # fmt: skip
        result = _run(*command, "--mode", "online", "--settings", str(path))
        assert result.exit_code == 2, (command, result.output)
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (command, result.output)
        assert "'--settings'" in lines[0] and str(path) in lines[0], lines[0]
        assert message in lines[0], (command, lines[0])


def test_a_missing_file_and_a_bad_option(tmp_path: Path) -> None:
    result = _run("evaluate", "--mode", "online", "-g", "baseline", "--settings",
                  str(tmp_path / "none.json"))  # fmt: skip
    assert result.exit_code == 2 and "'--settings'" in result.output
    result = _run("evaluate", "--mode", "online", "-g", "baseline", "--gravity", "-9.81")
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "'--gravity': Input should be greater than 0" in result.output


def test_the_options_are_derived_from_the_declarations() -> None:
    """Every body and rules setting has its option, with its meaning, unit and bounds."""
    from clients.cli import options
    from sim.settings import settings_of

    text = " ".join(_run("evolve", "--help").output.split())
    for cls in (sim.Body, sim.Rules):
        for name in settings_of(cls):
            assert f"--{name.replace('_', '-')}" in text, name
    # the help of one of them, as the declaration states it
    assert options.help_of(sim.Body, "mass") in text
    assert "--adapt" in text and "--settings" in text


def test_a_terrain_set_from_the_file_or_the_options(tmp_path: Path) -> None:
    """A terrain set (``scenario.step_heights``, ``aggregate``) may come from the file or from
    ``--step-heights``; the ``--step-height`` option left at its default does not make it two
    terrain fields, but a step height the file gives beside ``--step-heights`` is refused."""
    rough = {**FILE, "population": 4, "scenario": {"t_max": 3, "step_heights": [0, -1]}}
    for args, data in (
        ([], {**rough, "aggregate": "min"}),
        (["--step-heights=0,-1", "--aggregate", "min"], {**FILE, "population": 4}),
    ):
        out = tmp_path / "best.json"
        path = _file(tmp_path, data)
        ran = _run("evolve", "--mode", "online", "--settings", str(path), "--generations", "1",
                   *args, "--out", str(out))  # fmt: skip
        assert ran.exit_code == 0, ran.output
        best = json.loads(out.read_text())
        assert best["settings"]["scenario"]["step_heights"] == [0.0, -1.0]
        assert best["settings"]["aggregate"] == "min"
        assert [t["step_height"] for t in best["terrains"]] == [0.0, -1.0]
    both = _file(tmp_path, {**FILE, "scenario": {"step_height": -0.5}})
    refused = _run("evolve", "--mode", "online", "--settings", str(both), "--step-heights=0,-1")
    assert refused.exit_code == 2, refused.output
