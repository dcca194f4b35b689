"""``slipevo reproduce``'s code path on a tiny setting: files, and numbers checked independently."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from small import TINY_GRID
from typer.testing import CliRunner

import sim
from clients.cli.main import app
from clients.reproduce import (
    ClaimId,
    Config,
    Output,
    Reproduction,
    quick_config,
    reproduce,
)
from clients.reproduce.claims import claims
from clients.reproduce.experiments import TERRAIN
from clients.reproduce.report import report as make_report
from worker.state import load_checkpoint

GRID = TINY_GRID
TINY = Config(
    "tiny", grid=GRID, t_max=3.0, population=4, generations=2, seeds=(1,), paper_baseline=False,
    step_heights=(-2.5, -0.5, 0.0, 0.3),
)  # fmt: skip
PNGS = (
    "baseline_map.png",
    "fitness_offline_success_rate_s1.png",
    "fitness_offline_recovery_time_s1.png",
    "fitness_online_success_rate_s1.png",
    "fitness_online_recovery_time_s1.png",
    "map_offline_top1.png",
    "map_online_top1.png",
    "ablation_online.png",
    "trajectory_online.png",
    "step_2_5_offline.png",
    "step_2_5_online.png",
    "step_2_5_offline_vs_online.png",
    "step_sweep_online.png",
    "step_sweep_online_top1.png",
    "robustness_step_sweep.png",
    "robustness_flat.png",
    "robustness_rough.png",
    "fitness_online_success_rate_rough_s1.png",
)
REPORT = "REPRODUCTION.md"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Reproduction]:
    out = tmp_path_factory.mktemp("reproduce")
    return out, reproduce(TINY, Output.at(out), workers="local", command="slipevo reproduce --tiny")


def _row(report: str, claim: str) -> str:
    (line,) = [line for line in report.splitlines() if line.startswith(f"| {claim} |")]
    return line


def test_the_report_the_figures_and_results_json_are_written(
    run: tuple[Path, Reproduction],
) -> None:
    out, results = run
    for name in PNGS:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    written = (out / REPORT).read_text()
    assert "slipevo reproduce --tiny" in written and "**setting**: tiny" in written
    singles = {"step_2_5_offline.png", "step_2_5_online.png", "step_sweep_online_top1.png",
               "robustness_flat.png", "robustness_rough.png"}  # fmt: skip
    for name in set(PNGS) - singles:  # stacked or drawn together
        assert f"]({name})" in written, name
    saved = json.loads((out / "results.json").read_text())
    assert saved == results.model_dump(mode="json")
    assert Reproduction.model_validate(saved).model_dump(mode="json") == saved
    assert saved["claims"][0]["id"] == "baseline.success_rate" and len(results.claims) >= 15
    assert {r["verdict"] for r in saved["claims"]} <= {"agrees", "partly", "differs", "n/a"}
    assert set(results.timings) >= {"baseline", "evolution", "step sweep", "robustness", "total"}
    for run in results.runs:
        assert (out / "runs" / f"{run.name}.ckpt.json").exists()
        best = json.loads((out / "runs" / f"{run.name}.best.json").read_text())
        assert best == run.best.model_dump(mode="json")
    assert make_report(Reproduction.model_validate(saved)) == written


def test_claims_have_stable_ids_and_are_found_by_them(run: tuple[Path, Reproduction]) -> None:
    _, results = run
    ids = [row.id for row in results.claims]
    assert len(ids) == len(set(ids))
    assert set(ids) <= set(ClaimId) and ClaimId.STEP_ONLINE in ids
    row = results.claim(ClaimId.BASELINE_SUCCESS_RATE)
    assert row.claim == "Non-adapting model: success rate"
    assert row.slipevo.startswith(f"{results.baseline.success_rate:.2f}%")
    assert results.claim(ClaimId.offline_ga("recovery_time")).claim.startswith(
        "Offline GA, criterion recovery_time"
    )
    assert results.claim(ClaimId.timing("online")).verdict == "n/a"
    fewer = results.model_copy(update={"claims": results.claims[1:]})
    with pytest.raises(KeyError):
        fewer.claim(ClaimId.BASELINE_SUCCESS_RATE)


def test_the_baseline_row_is_the_non_adapting_model(run: tuple[Path, Reproduction]) -> None:
    out, results = run
    ev = sim.evaluate(None, "offline", grid=GRID, scenario=TINY.scenario())
    assert results.baseline.success_rate == float(ev.success_rate[0])
    assert results.baseline.mean_recovery == float(ev.mean_recovery[0])
    report = (out / REPORT).read_text()
    assert f"| {float(ev.success_rate[0]):.2f}% |" in _row(
        report, "Non-adapting model: success rate"
    )
    assert f"| {float(ev.mean_recovery[0]):.2f} episodes |" in _row(
        report, "Non-adapting model: mean recovery"
    )


def test_the_best_rule_sets_and_their_analyses_match_the_kernel(
    run: tuple[Path, Reproduction],
) -> None:
    out, results = run
    online = [r for r in results.runs if r.mode == "online"]
    best = max(online, key=lambda r: (r.best.success_rate, -r.best.mean_recovery))
    genome = np.array(best.best.genome)
    assert results.maps.of("online").genome == best.best.genome
    flat = TINY.scenario()
    ev = sim.evaluate(genome, "online", grid=GRID, scenario=flat)
    assert results.maps.of("online").success_rate == float(ev.success_rate[0])
    angle = sim.evaluate(genome, "online", grid=GRID, scenario=flat, adapt="angle")
    variants = {v.adapt: v for v in results.ablation.variants}
    assert variants[sim.Adapt.ANGLE].success_rate == float(angle.success_rate[0])
    down = sim.evaluate(None, "online", grid=GRID, scenario=replace(flat, step_height=-0.5))
    sweep = results.sweep.best
    assert sweep.step_time == TINY.t_max / 2
    at = sweep.step_heights.index(-0.5)
    assert sweep.baseline_success_rate[at] == float(down.success_rate[0])
    report = (out / REPORT).read_text()
    assert f"| {float(down.success_rate[0]):.2f}% |" in _row(
        report, "Non-adapting model at a −0.5 m step"
    )


def test_the_robustness_experiment_evolves_on_the_terrain_set(
    run: tuple[Path, Reproduction],
) -> None:
    """The terrain-set run's fitness is the mean over the terrains (the kernel's figures per
    terrain), and its best rule set's sweep is the kernel's."""
    out, results = run
    part = results.robustness
    assert part is not None and part.rough is not None and not part.missing
    (rough,) = [r for r in results.runs if r.terrain is not None]
    assert rough.name == "online_success_rate_rough_s1" and rough.terrain == list(
        TINY.terrain or ()
    )
    assert part.rough_runs == [rough.name] and part.flat_runs == ["online_success_rate_s1"]
    genome = np.array(rough.best.genome)
    per = [sim.evaluate(genome, "online", grid=GRID, scenario=TINY.scenario(h)) for h in TERRAIN]
    rates = [float(ev.success_rate[0]) for ev in per]
    assert [t.success_rate for t in rough.best.terrains] == rates
    assert rough.best.success_rate == pytest.approx(np.mean(rates))
    assert part.rough.genome == rough.best.genome
    assert part.rough.success_rate[part.rough.step_heights.index(-2.5)] == rates[-1]
    settings, _ = load_checkpoint(out / "runs" / f"{rough.name}.ckpt.json")
    assert settings.scenario.step_heights == TERRAIN and settings.aggregate == "mean"
    assert settings.scenario.step_time == TINY.t_max / 2
    report = (out / REPORT).read_text()
    assert "## Robustness: rules evolved on a terrain set" in report
    assert "**The answer.**" in report and "not there yet" not in report
    assert results.claim(ClaimId.ROBUSTNESS).verdict in ("agrees", "partly", "differs")


def test_the_step_start_is_the_papers(run: tuple[Path, Reproduction]) -> None:
    _, results = run
    for mode in ("offline", "online"):
        (trace,) = results.step.of(mode).runs
        assert trace.start == (69.0, 26_000.0)
        genome = np.array(results.maps.of(mode).genome)
        alone = sim.trace(genome, (69.0, 26_000.0), mode, scenario=TINY.scenario(-2.5))
        assert trace.success == alone.success


def test_the_settings_of_quick_and_the_command() -> None:
    quick = quick_config()
    assert (quick.grid.shape, quick.t_max, quick.seeds) == ((16, 16), 40.0, (1,))
    assert quick.scenario(-2.5).step_time == 20.0
    result = CliRunner().invoke(app, ["reproduce", "--help"])
    assert result.exit_code == 0 and "--full" in result.output and "--seeds" in result.output
    assert CliRunner().invoke(app, ["reproduce", "--seeds", "0"]).exit_code == 2


DOCS = Path(__file__).parents[2] / "docs"


@pytest.mark.parametrize(
    ("folder", "report"),
    [("reproduction/quick", "REPRODUCTION_QUICK.md"), ("reproduction/full", "REPRODUCTION.md")],
)
def test_the_committed_reproductions_read_back_and_report_the_same(
    folder: str, report: str
) -> None:
    """docs/REPRODUCTION_QUICK.md and docs/REPRODUCTION.md (paper scale) are their results.json's
    claims and report computed again."""
    saved = json.loads((DOCS / folder / "results.json").read_text())
    results = Reproduction.model_validate(saved)
    assert [row.model_dump(mode="json") for row in claims(results)] == saved["claims"]
    assert make_report(results) == (DOCS / report).read_text()
    for run in results.runs:  # every run's checkpoint is committed with it
        assert (DOCS / folder / "runs" / f"{run.name}.ckpt.json").exists(), run.name
