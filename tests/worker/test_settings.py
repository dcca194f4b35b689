"""Settings are declared once (a :class:`sim.settings.Setting` on each dataclass field) and the
JSON round trip of checkpoints and analysis specs reads the same declarations, while staying
readable for files written before: ``fixtures/main_checkpoint.json`` was written by the
previous release's own code (``save_checkpoint`` of ``initial_state``, ``AnalysisSpec.to_dict``
and the requests' ``model_dump_json``, at commit 7d2e0a6) with every setting away from its
default; the committed reproduction checkpoints too."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated

import pytest

import sim
from sim.settings import Interval, Setting, check, interval_text, settings_of, tighter
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.settings import EvolutionSettings
from worker.state import load_checkpoint

FIXTURES = Path(__file__).parent / "fixtures"
ROOT = Path(__file__).resolve().parents[2]
SETTINGS_CLASSES = [sim.Body, sim.Rules, sim.Scenario, sim.Axis, sim.Grid, EvolutionSettings]


@pytest.mark.parametrize("cls", SETTINGS_CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_declared_with_a_setting(cls: type) -> None:
    declared = settings_of(cls)
    assert list(declared) == [f.name for f in dataclasses.fields(cls)]
    for _, setting in declared.values():
        assert setting.doc
        request = setting.request  # the limits lie within the model's bounds
        assert tighter(request, setting.bounds) == request


def test_the_model_bounds_are_checked_with_the_field_its_unit_and_the_value() -> None:
    with pytest.raises(ValueError, match=r"^Scenario\.dt must be in \(0, 0\.01\] s, got 0\.02$"):
        sim.Scenario(dt=0.02)
    with pytest.raises(ValueError, match=r"^Body\.mass must be > 0 kg, got -1"):
        sim.Body(mass=-1)
    with pytest.raises(ValueError, match=r"^Rules\.max_episodes must be >= 1, got 0$"):
        sim.Rules(max_episodes=0)
    with pytest.raises(ValueError, match=r"^EvolutionSettings\.population must be >= 4, got 3$"):
        EvolutionSettings(population=3)
    with pytest.raises(ValueError, match=r"Scenario\.step_height must be finite"):
        sim.Scenario(step_height=float("nan"))
    with pytest.raises(ValueError, match="max must exceed min"):
        sim.Axis(5, 1, 3)
    sim.Scenario(dt=0.01, t_max=5000)  # the model's bounds, not a request's limits


def test_a_requests_bounds_are_the_tighter_of_the_models_and_the_limits() -> None:
    dt = settings_of(sim.Scenario)["dt"][1]
    assert dt.request == Interval(ge=1e-5, le=0.01)
    assert interval_text(dt.request) == "in [1e-05, 0.01]"
    assert tighter(Interval(gt=0), Interval(ge=0)) == Interval(gt=0)
    assert tighter(Interval(ge=1, le=9), Interval(gt=2, lt=9)) == Interval(gt=2, lt=9)
    assert interval_text(Interval()) == ""


def test_a_setting_declared_on_a_new_dataclass_is_checked() -> None:
    @dataclasses.dataclass(frozen=True)
    class Toy:
        width: Annotated[float, Setting("m", "how wide", gt=0, le=2)] = 1.0

        def __post_init__(self) -> None:
            check(self)

    Toy(2.0)
    with pytest.raises(ValueError, match=r"Toy\.width must be in \(0, 2\] m, got 2\.5"):
        Toy(2.5)


def test_settings_round_trip_through_json() -> None:
    settings = EvolutionSettings(
        mode="offline",
        criterion="recovery_time",
        generations=3,
        population=6,
        seed=5,
        grid=sim.Grid(sim.Axis(60, 80, 3), sim.Axis(1e4, 4e4, 2)),
        scenario=sim.Scenario(t_max=7, step_height=-0.5, shortcut=False),
        adapt="angle",
        body=sim.Body(mass=70),
        rules=sim.Rules(max_episodes=20, threshold=0.02),
    )
    data = json.loads(json.dumps(settings.to_dict()))
    expected = dataclasses.asdict(settings) | {
        "mode": "offline",
        "criterion": "recovery_time",
        "adapt": "angle",
    }
    # settings added later are left out at their defaults (so older documents re-dump as they were)
    del expected["aggregate"], expected["scenario"]["step_heights"]
    assert data == expected
    assert EvolutionSettings.from_dict(data) == settings
    with pytest.raises(ValueError, match="shortcutt"):
        EvolutionSettings.from_dict({**data, "scenario": {"shortcutt": True}})
    with pytest.raises(ValueError, match="dt"):
        EvolutionSettings.from_dict({**data, "scenario": {"dt": 0.5}})


def test_a_checkpoint_of_the_previous_release_loads_and_writes_the_same_json() -> None:
    """The fixture was written by the release before the settings were declared on their
    fields (its own ``save_checkpoint``), with every setting away from its default."""
    path = FIXTURES / "main_checkpoint.json"
    document = json.loads(path.read_text())
    settings, state = load_checkpoint(path)
    assert settings.to_dict() == document["settings"]
    assert settings.rules == sim.Rules(**document["settings"]["rules"])
    assert settings.adapt == sim.Adapt(document["settings"]["adapt"])
    assert state.generation == document["state"]["generation"]


@pytest.mark.parametrize(
    "path", sorted((ROOT / "docs" / "reproduction").rglob("*.ckpt.json")), ids=lambda p: p.name
)
def test_the_committed_reproduction_checkpoints_load(path: Path) -> None:
    settings, _ = load_checkpoint(path)
    assert settings.to_dict() == json.loads(path.read_text())["settings"]


def test_an_analysis_spec_of_the_previous_release_loads_with_the_defaults_it_ran_with() -> None:
    old = json.loads((FIXTURES / "main_checkpoint.json").read_text())["analysis_spec"]
    assert "rules" not in old and "adapt" not in old
    spec = AnalysisSpec.from_dict(old)
    assert spec.adapt == sim.Adapt.BOTH and spec.rules == sim.Rules() and spec.body == sim.Body()
    assert {k: v for k, v in spec.to_dict().items() if k in old} == old
    baseline = AnalysisSpec.from_dict({**old, "genome": None})
    assert baseline.adapt == sim.Adapt.NONE


def test_an_analysis_spec_carries_body_rules_and_adapt() -> None:
    spec = AnalysisSpec(
        kind=AnalysisKind.STABILITY_MAP,
        genome=(0, 1, 0, 0.5, 0.4, 0, 1, 1, 0.04, 0.7),
        adapt=sim.Adapt.ANGLE,
        body=sim.Body(mass=70),
        rules=sim.Rules(max_episodes=20),
    )
    problem = spec.problem()
    assert (problem.adapt, problem.body, problem.rules) == (spec.adapt, spec.body, spec.rules)
    assert AnalysisSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    assert spec.problem(adapt=sim.Adapt.NONE).rules == spec.rules
