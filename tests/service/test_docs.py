"""The numbers the docs state are the code's: the kernel's lanes per call, the service's
settings' defaults (README's table of variables) and the work budget at paper scale
(docs/MODEL.md). The request limits the docs state are checked in test_defaults.py."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import sim
from service.settings import ServiceSettings
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.budget import analysis_budget, evolution_budget
from worker.settings import EvolutionSettings

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", ROOT / "BENCHMARKS.md", *sorted((ROOT / "docs").glob("*.md"))]


def text(path: Path) -> str:
    """The file's text with every run of white space made one space (lines wrap anywhere)."""
    return " ".join(path.read_text().split())


def number(written: str) -> float:
    """A number as the docs write it: 65,536, 1e15, 8.0e13."""
    return float(written.replace(",", ""))


def test_the_lanes_per_call_the_docs_state_are_the_kernels() -> None:
    stated = [
        (path.name, number(found))
        for path in DOCS
        for found in re.findall(r"LANES_PER_CALL`? = ([\d,]+)", text(path))
    ]
    assert ("MODEL.md", sim.LANES_PER_CALL) in stated
    assert {value for _, value in stated} == {sim.LANES_PER_CALL}, stated


def test_the_readmes_table_of_variables_has_the_settings_defaults() -> None:
    rows = re.findall(r"^\| `SLIPEVO_(\w+)` \| ([^|]+) \|", (ROOT / "README.md").read_text(), re.M)
    fields = ServiceSettings.model_fields
    checked = set()
    for name, cell in rows:
        field = fields.get(name.lower())
        if field is None:  # not a service setting (SLIPEVO_URL, SLIPEVO_THREADS)
            continue
        cell = cell.strip()
        if cell == "unset":
            assert field.default is None, name
        elif cell.startswith("`"):
            value = cell.strip("`")
            if isinstance(field.default, bool):  # as the variable is written: true, false
                assert value == str(field.default).lower(), (name, value, field.default)
            elif isinstance(field.default, int | float):
                assert number(value) == field.default, (name, value, field.default)
            else:
                assert value == str(field.default), (name, value, field.default)
        else:  # said in words: derived from another setting or the machine
            assert field.default is None, (name, cell)
        checked.add(name.lower())
    assert checked == set(fields)  # every setting has its row


@pytest.mark.parametrize("doc", ["docs/MODEL.md"])
def test_the_paper_scale_budget_the_docs_state_is_the_budgets(doc: str) -> None:
    found = re.search(
        r"Paper scale: ([\d.e]+) lane-steps offline, ([\d.e]+) online; the default limit, "
        r"([\d.e]+), is sized to the paper's own work: a paper-scale offline evolution and any of "
        r"its analyses \(a 40-height offline step sweep on SPEC's grid is ([\d.e]+)\) fit, ten "
        r"paper-scale offline evolutions \(([\d.e]+)\) do not",
        text(ROOT / doc),
    )
    assert found, "the sentence is gone: update this test with it"
    offline, online = (
        evolution_budget(EvolutionSettings(mode=mode)).lane_steps for mode in ("offline", "online")
    )
    sweep = analysis_budget(
        AnalysisSpec(
            kind=AnalysisKind.STEP_SWEEP,
            mode="offline",
            genome=(0, 1, 0, 0.93, 0.4, 0, 1, 1, 0.04, 0.72),
            step_heights=tuple(-0.05 * i for i in range(40)),
        )
    ).lane_steps
    limit = ServiceSettings().max_lane_steps
    assert f"{offline:.1e}".replace("e+", "e") == found[1]
    assert f"{online:.1e}".replace("e+", "e") == found[2]
    assert number(found[3]) == limit
    assert f"{sweep:.1e}".replace("e+", "e") == found[4]
    assert f"{10 * offline:.1e}".replace("e+", "e") == found[5]
    assert offline + sweep <= limit < 10 * offline
