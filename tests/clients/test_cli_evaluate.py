"""``slipevo evaluate``: JSON figures, the terminal map, genomes files and one-line errors."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import oracle
import pytest
from typer.testing import CliRunner

import sim
from clients.cli.main import app

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--angles", "60:80:5", "--stiffness", "10000:40000:5", "--t-max", "10"]
#: 5 × 5 starts: a stability map the terminal can show whole.
CLI_GRID = sim.Grid(angles=sim.Axis(60, 80, 5), stiffness=sim.Axis(10_000, 40_000, 5))
GENOME = "1,0,1,0.5,0.3,1,0,1,0.5,0.5"
OTHER = [0, 1, 0, 0.2, 0.8, 1, 1, 0, 0.4, 0.6]
ROW = re.compile(r"^\s*\d+\.\d°\s")


@pytest.fixture
def runner() -> CliRunner:
    return CliRunner()


def run(runner: CliRunner, *args: str) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``slipevo ARGS``."""
    result = runner.invoke(app, list(args), env={"COLUMNS": "120"})
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_json_equals_an_independent_evaluation(runner: CliRunner, mode: str) -> None:
    code, out, err = run(runner, "evaluate", "--mode", mode, "--genome", GENOME, *SMALL, "--json")
    assert code == 0, err
    (line,) = out.splitlines()
    record = json.loads(line)
    genome = [1, 0, 1, 0.5, 0.3, 1, 0, 1, 0.5, 0.5]
    # the reference model of tests/sim, lane by lane: not the kernel the CLI runs
    ev = oracle.expected(genome, mode, CLI_GRID, sim.Scenario(t_max=10))
    assert record["genome"] == genome
    assert record["rendering"] == sim.genome.render(sim.genome.parse(GENOME))
    assert record["mode"] == mode
    assert record["successes"] == int(ev.success.sum()) > 0
    assert record["success_rate"] == ev.success_rate
    assert record["mean_recovery"] == pytest.approx(ev.mean_recovery, abs=1e-6)
    assert record["starts"] == 25
    assert record["recovery_unit"] == ("episodes" if mode == "offline" else "seconds")
    assert record["grid"] == {
        "angles": {"min": 60.0, "max": 80.0, "count": 5},
        "stiffness": {"min": 10_000.0, "max": 40_000.0, "count": 5},
    }
    assert record["scenario"] == {
        "t_max": 10.0,
        "dt": 0.001,
        "step_height": 0.0,
        "step_time": 50.0,
        "shortcut": True,
    }


def test_json_scenario_options_reach_the_model(runner: CliRunner) -> None:
    args = ["--dt", "0.002", "--step-height", "-0.1", "--step-time", "5", "--no-shortcut"]
    code, out, err = run(
        runner, "evaluate", "--mode", "online", "-g", "baseline", *SMALL, *args, "--json"
    )
    assert code == 0, err
    record = json.loads(out)
    scenario = sim.Scenario(t_max=10, dt=0.002, step_height=-0.1, step_time=5, shortcut=False)
    ev = sim.evaluate(None, "online", grid=CLI_GRID, scenario=scenario)
    assert record["genome"] is None
    assert record["rendering"] == sim.genome.NON_ADAPTING
    assert record["adapt"] == "none"
    assert record["scenario"] == {
        "t_max": 10.0,
        "dt": 0.002,
        "step_height": -0.1,
        "step_time": 5.0,
        "shortcut": False,
    }
    assert (record["success_rate"], record["mean_recovery"]) == (
        float(ev.success_rate[0]),
        float(ev.mean_recovery[0]),
    )


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_baseline_on_the_default_grid_matches_spec(runner: CliRunner, mode: str) -> None:
    code, out, err = run(runner, "evaluate", "--mode", mode, "--genome", "baseline")
    assert code == 0, err
    assert "2.81%" in out
    assert "45 of 1,600 starts" in out
    unit = "episodes" if mode == "offline" else "seconds"
    assert f"97.19 {unit}" in out
    rows = [line for line in out.splitlines() if ROW.match(line)]
    assert len(rows) == 40
    assert rows[0].lstrip().startswith("90.0°")
    assert rows[-1].lstrip().startswith("20.0°")


def test_terminal_map_has_a_row_per_angle(runner: CliRunner) -> None:
    code, out, err = run(
        runner,
        "evaluate",
        "--mode",
        "online",
        "--genome",
        GENOME,
        "--angles",
        "50:80:7",
        "--stiffness",
        "10000:40000:6",
        "--t-max",
        "10",
    )
    assert code == 0, err
    lines = out.splitlines()
    rows = [line for line in lines if ROW.match(line)]
    assert [r.split("°")[0].strip() for r in rows] == [
        "80.0",
        "75.0",
        "70.0",
        "65.0",
        "60.0",
        "55.0",
        "50.0",
    ]
    ev = sim.evaluate(
        sim.genome.parse(GENOME),
        "online",
        grid=sim.Grid(sim.Axis(50, 80, 7), sim.Axis(10_000, 40_000, 6)),
        scenario=sim.Scenario(t_max=10),
    )
    for row, success in zip(rows, ev.success[0][::-1], strict=True):
        cells = row.split("° ", 1)[1]
        assert len(cells.rstrip()) <= 12  # six columns, two characters each
        assert cells.count("·") == int((~success).sum())
    assert any("k₀ (kN/m)" in line and "10" in line and "40" in line for line in lines)
    assert any(line.startswith("recovery (fast → slow):") for line in lines)
    assert "failed (" in out


def test_genomes_file_gives_a_line_per_genome(runner: CliRunner, tmp_path: Path) -> None:
    path = tmp_path / "genomes.json"
    genomes = [[float(v) for v in GENOME.split(",")], OTHER]
    path.write_text(json.dumps(genomes))
    code, out, err = run(
        runner, "evaluate", "--mode", "offline", "--genomes-file", str(path), *SMALL, "--json"
    )
    assert code == 0, err
    records = [json.loads(line) for line in out.splitlines()]
    assert len(records) == 2
    ev = sim.evaluate(np.array(genomes), "offline", grid=CLI_GRID, scenario=sim.Scenario(t_max=10))
    assert [r["genome"] for r in records] == genomes
    assert [r["success_rate"] for r in records] == ev.success_rate.tolist()
    assert [r["mean_recovery"] for r in records] == ev.mean_recovery.tolist()
    # and without --json: two headers, two maps
    code, out, err = run(
        runner, "evaluate", "--mode", "offline", "--genomes-file", str(path), *SMALL
    )
    assert code == 0, err
    assert len([line for line in out.splitlines() if ROW.match(line)]) == 10


def _write(tmp_path: Path, name: str, text: str | bytes) -> str:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return str(path)


BAD_INPUTS = {
    "non-binary gene": (["--genome", "1,0.5,0,0.5,0.5,1,0,0,0.5,0.5"], "gene 2 must be 0 or 1"),
    "too few genes": (["--genome", "1,0,1"], "expected 10 comma-separated genes"),
    "too many genes": (["--genome", ",".join(["1"] * 11)], "got 11 values"),
    "amount out of range": (["--genome", "1,0,0,0.5,2,1,0,0,0.5,0.5"], "gene 5 must be in"),
    "not numbers": (["--genome", "a,b,c,d,e,f,g,h,i,j"], "ten comma-separated numbers"),
    "axis without count": (["--genome", "baseline", "--angles", "20:90"], "MIN:MAX:COUNT"),
    "axis count zero": (["--genome", "baseline", "--stiffness", "1:2:0"], "count must be >= 1"),
    "axis reversed": (["--genome", "baseline", "--angles", "90:20:4"], "must exceed"),
    "dt zero": (["--genome", "baseline", "--dt", "0"], "'--dt': must be in (0, 0.01]"),
    "dt negative": (["--genome", "baseline", "--dt", "-0.001"], "'--dt'"),
    "t-max zero": (["--genome", "baseline", "--t-max", "0"], "'--t-max'"),
    "t-max not a number": (["--genome", "baseline", "--t-max", "abc"], "'--t-max'"),
    "t-max infinite": (["--genome", "baseline", "--t-max", "inf"], "finite"),
    "step-time negative": (["--genome", "baseline", "--step-time", "-1"], "'--step-time'"),
    "no genome": ([], "give --genome"),
    "both genome options": (["--genome", "baseline", "--genomes-file", "x.json"], "not both"),
    "missing file": (["--genomes-file", "{tmp}/missing.json"], "cannot read"),
    "directory": (["--genomes-file", "{tmp}"], "cannot read"),
    "not JSON": (["--genomes-file", "{bad_json}"], "not valid JSON"),
    "not UTF-8": (["--genomes-file", "{binary}"], "not a UTF-8 text file"),
    "not a list": (["--genomes-file", "{not_list}"], "expected a JSON list of genomes"),
    "empty list": (["--genomes-file", "{empty}"], "expected a JSON list of genomes"),
    "short genome": (["--genomes-file", "{short}"], "genome 1: expected a JSON list"),
    "invalid genome": (["--genomes-file", "{invalid}"], "genome 2: gene 10 must be in"),
    "unknown option": (["--genome", "baseline", "--bogus"], "No such option: --bogus"),
}


@pytest.mark.parametrize("case", BAD_INPUTS, ids=list(BAD_INPUTS))
def test_bad_input_is_one_line_and_status_2(runner: CliRunner, tmp_path: Path, case: str) -> None:
    files = {
        "tmp": str(tmp_path),
        "bad_json": _write(tmp_path, "bad.json", "[[1, 0,"),
        "binary": _write(tmp_path, "binary.json", b"\xff\xfe\x00"),
        "not_list": _write(tmp_path, "dict.json", '{"genome": [1]}'),
        "empty": _write(tmp_path, "empty.json", "[]"),
        "short": _write(tmp_path, "short.json", "[[1, 0, 0]]"),
        "invalid": _write(tmp_path, "invalid.json", json.dumps([OTHER, [*OTHER[:9], 1.5]])),
    }
    args, expected = BAD_INPUTS[case]
    args = [a.format(**files) for a in args]
    code, out, err = run(runner, "evaluate", "--mode", "online", *SMALL, *args)
    assert code == 2
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert expected in lines[0]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["evaluate", "--mode", "sideways", "--genome", "baseline"], "'--mode'"),
        (["evaluate", "--genome", "baseline"], "Missing option '--mode'"),
        (["evalute"], "Did you mean 'evaluate'"),
    ],
)
def test_bad_mode_or_command_is_one_line(runner: CliRunner, args: list[str], expected: str) -> None:
    code, _, err = run(runner, *args)
    assert code == 2
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: ") and expected in err


def test_help_lists_evaluate(runner: CliRunner) -> None:
    code, out, _ = run(runner, "--help")
    assert code == 0
    assert "evaluate" in out
    code, out, _ = run(runner, "evaluate", "--help")
    assert code == 0
    for option in (
        "--mode",
        "--genome",
        "--genomes-file",
        "--angles",
        "--stiffness",
        "--t-max",
        "--dt",
        "--step-height",
        "--step-time",
        "--no-shortcut",
        "--json",
    ):
        assert option in out


def test_console_script_runs() -> None:
    script = Path(sys.executable).with_name("slipevo")
    if not script.exists():
        script = ROOT / ".venv" / "bin" / "slipevo"
    args = [str(script), "evaluate", "--mode", "online", "--genome", "baseline", *SMALL]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert sim.genome.NON_ADAPTING in proc.stdout
    assert "of 25 starts" in proc.stdout
    assert len([line for line in proc.stdout.splitlines() if ROW.match(line)]) == 5
    bad = subprocess.run([*args[:-6], "--dt", "0"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
