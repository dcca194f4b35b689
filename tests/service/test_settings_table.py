"""docs/SETTINGS.md, the docs' table of a job request's fields, is the one
``python -m service.schemas.table`` generates from the declarations, and has a row per declared
setting with its default and a request's bounds."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import sim
from service.schemas.table import table
from sim.settings import interval_text, settings_of
from worker.settings import EvolutionSettings

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "SETTINGS.md"


def test_the_committed_table_is_the_generated_one() -> None:
    made = subprocess.run(
        [sys.executable, "-m", "service.schemas.table"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert made.stdout == table()
    assert PAGE.read_text() == made.stdout, "run: python -m service.schemas.table > " + str(PAGE)


def test_every_declared_setting_has_its_row() -> None:
    rows = {
        match.group(1): line
        for line in PAGE.read_text().splitlines()
        if (match := re.match(r"\| `([\w.]+)` \|", line))
    }
    settings = EvolutionSettings()
    for name, (kind, setting) in settings_of(EvolutionSettings).items():
        if dataclasses.is_dataclass(kind):
            continue  # a part: its settings have their rows
        assert setting.doc in rows[name] or setting.help in rows[name], name
    for part, cls in (("body", sim.Body), ("rules", sim.Rules), ("scenario", sim.Scenario)):
        for name, (_, setting) in settings_of(cls).items():
            if name == "shortcut":  # the service's choice, not a request's
                assert f"{part}.{name}" not in rows
                continue
            row = rows[f"{part}.{name}"]
            assert f"| {setting.doc} |" in row.replace("\\|", "|"), name
            default = getattr(getattr(settings, part), name)
            assert f"`{'null' if default is None else default}`" in row, name
    population = settings_of(EvolutionSettings)["population"][1].request
    assert f"| {interval_text(population)} |" in rows["population"]
    assert "| in [4, 500] |" in rows["population"]  # SPEC's 50, up to 10 × SPEC's
