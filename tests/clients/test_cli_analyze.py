"""``slipevo analyze`` here and ``slipevo plot file``: results equal the analyses run directly,
bad options are one error line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from small import TINY_GRID

import sim
from worker.analyses import AnalysisSpec, run_analysis
from worker.runners import LocalRunner

GENOME = "0,1,0,0.927211,0.3963,0,1,1,0.0400397,0.718711"
SMALL = ["--angles", "60:80:3", "--stiffness", "10000:40000:3", "--t-max", "4"]
GRID = TINY_GRID


def slipevo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "clients.cli", *args], capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_analyze_here_equals_the_analysis_and_plots_it(tmp_path: Path) -> None:
    out, figure = tmp_path / "sweep.json", tmp_path / "sweep.png"
    result = slipevo("analyze", "step_sweep", "--genome", GENOME, "--mode", "offline", *SMALL,
                     "--step-time", "2", "--step-heights", "-0.5,0", "-o", str(out),
                     "--plot", str(figure))  # fmt: skip
    assert result.returncode == 0, result.stderr
    spec = AnalysisSpec(kind="step_sweep", mode="offline", genome=sim.genome.parse(GENOME),
                        grid=GRID, scenario=sim.Scenario(t_max=4, step_time=2),
                        step_heights=(-0.5, 0))  # fmt: skip
    assert json.loads(out.read_text()) == run_analysis(spec, LocalRunner()).model_dump(mode="json")
    assert png_size(figure) == (900, 600)
    again = tmp_path / "again.svg"
    assert slipevo("plot", "file", str(out), "-o", str(again)).returncode == 0
    assert again.read_text().lstrip().startswith("<?xml")


def test_plot_file_draws_a_checkpoints_fitness_curve(tmp_path: Path) -> None:
    checkpoint, figure = tmp_path / "run.ckpt.json", tmp_path / "fitness.png"
    best = tmp_path / "best.json"
    evolve = slipevo("evolve", "--mode", "online", "--generations", "2", "--population", "6",
                     *SMALL, "--checkpoint", str(checkpoint), "--out", str(best))  # fmt: skip
    assert evolve.returncode == 0, evolve.stderr
    result = slipevo("plot", "file", str(checkpoint), "-o", str(figure))
    assert result.returncode == 0, result.stderr
    assert png_size(figure) == (900, 600)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["trajectory", "--genome", "baseline", "--start", "70x"], "expected ANGLE:STIFFNESS"),
        (["step_sweep", "--genome", "baseline"], "step_heights is required"),
        (["ablation"], "exactly one of --genome and --job"),
        (["ablation", "--genome", "1,2"], "10 comma-separated genes"),
        (["ablation", "--genome", "baseline", "--plot", "x.gif"], ".png or .svg"),
        (["nope", "--genome", "baseline"], "nope"),
    ],
)
def test_bad_analyze_options_are_one_error_line(args: list[str], message: str) -> None:
    result = slipevo("analyze", *args, *SMALL)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr
