"""Each setting is declared once (:mod:`sim.settings`): the API's request models, its
``GET /v1/defaults``, the command-line options and the dashboard's form all derive from it."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Annotated, Any

import pytest
import typer
from annotated_types import Interval
from fastapi.testclient import TestClient
from pydantic import ValidationError
from typer.testing import CliRunner

import sim
from clients.cli import options
from clients.cli.ga import NO_GA, GAOptions, ga_options
from clients.cli.main import app as cli
from service.schemas.analyses import AnalysisCreate
from service.schemas.defaults import default_job, fields_of
from service.schemas.fingerprint import request_json
from service.schemas.jobs import GridIn, JobCreate, ScenarioIn, job_model
from service.schemas.settings import request_model
from service.schemas.table import table
from sim.settings import SMALLEST, Setting, check, describe, settings_of
from worker.fitness import Aggregate, Criterion
from worker.settings import EvolutionSettings

ROOT = Path(__file__).resolve().parents[2]
GRID_AXES = ("angles", "stiffness")


def _declared() -> dict[str, tuple[Any, Setting]]:
    """Every number field of JobCreate → (its default, its setting as a request sees it)."""
    out: dict[str, tuple[Any, Setting]] = {}
    for name in ("generations", "population", "seed"):
        out[name] = (getattr(EvolutionSettings(), name), settings_of(EvolutionSettings)[name][1])
    for name, (_, setting) in settings_of(sim.Scenario).items():
        if name != "shortcut":
            out[f"scenario.{name}"] = (getattr(sim.Scenario(), name), setting)
    for prefix, cls in (("body", sim.Body), ("rules", sim.Rules)):
        for name, (_, setting) in settings_of(cls).items():
            out[f"{prefix}.{name}"] = (getattr(cls(), name), setting)
    for axis in GRID_AXES:
        parent = settings_of(sim.Grid)[axis][1]
        for name, (_, setting) in settings_of(sim.Axis).items():
            if setting.inherit:
                setting = dataclasses.replace(setting, unit=parent.unit, limits=parent.limits)
            out[f"grid.{axis}.{name}"] = (getattr(getattr(sim.Grid(), axis), name), setting)
    return out


def test_defaults_are_the_settings_own_with_every_fields_bounds(sqlite_client: TestClient) -> None:
    answer = sqlite_client.get("/v1/defaults")
    assert answer.status_code == 200
    body = answer.json()
    assert JobCreate.model_validate(body["job"]).to_settings() == EvolutionSettings()
    assert body["job"]["generations"] == EvolutionSettings().generations == 100
    declared = _declared()
    choices = {"mode": sim.Mode, "criterion": Criterion, "aggregate": Aggregate, "adapt": sim.Adapt}
    # the queue's own fields, and the enum settings (a choice of their members' values)
    assert set(body["fields"]) == set(declared) | {"priority", "name"} | set(choices)
    for path, cls in choices.items():
        field = body["fields"][path]
        assert (field["kind"], field["choices"]) == ("choice", [m.value for m in cls]), path
        assert field["default"] == body["job"][path] == getattr(EvolutionSettings(), path).value
        assert field["required"] == (path in ("mode", "criterion")), path
    assert [body["fields"][k]["kind"] for k in ("priority", "name")] == ["integer", "text"]
    for path, (default, setting) in declared.items():
        field = body["fields"][path]
        bounds = setting.request
        assert field["default"] == default, path
        assert field["unit"] == (setting.unit or None), path
        assert field["help"] == setting.doc, path
        kind = "list" if setting.count else "integer" if isinstance(default, int) else "number"
        assert field["kind"] == kind, path
        expected = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
        assert {k: field[k] for k in expected} == expected, path
        if setting.count is not None:  # a list of numbers: the bounds are each value's
            assert (field["min_count"], field["max_count"]) == (setting.count.ge, setting.count.le)
            continue
        assert describe(setting, bounds) == field["description"], path


def test_the_openapi_schema_states_the_declared_bounds(sqlite_client: TestClient) -> None:
    schemas = sqlite_client.get("/openapi.json").json()["components"]["schemas"]
    dt = schemas["ScenarioIn"]["properties"]["dt"]
    assert (dt["minimum"], dt["maximum"], dt["default"]) == (1e-5, 0.01, sim.Scenario().dt)
    angle_max = schemas["AngleAxisIn"]["properties"]["max"]
    assert (angle_max["minimum"], angle_max["maximum"]) == (SMALLEST, 90)  # > 0, no subnormal
    population = schemas["JobCreate"]["properties"]["population"]
    assert (population["minimum"], population["maximum"], population["default"]) == (4, 500, 50)
    assert "generations" in schemas["JobCreate"]["required"]
    assert "shortcut" not in schemas["ScenarioIn"]["properties"]


def test_a_bound_declared_in_one_place_reaches_the_request_model_and_the_cli_help() -> None:
    """A dataclass with one setting: its request model and its option's help follow it."""

    @dataclasses.dataclass(frozen=True)
    class Toy:
        depth: Annotated[float, Setting("m", "how deep", ge=0, limits=Interval(le=3))] = 1.0

        def __post_init__(self) -> None:
            check(self)

    model = request_model(Toy, "ToyIn")
    assert model.model_validate({"depth": 3}).value() == Toy(3.0)
    assert model.model_validate({}).value() == Toy()
    for refused in (-1, 3.5):
        with pytest.raises(ValidationError):
            model.model_validate({"depth": refused})
    assert model.model_json_schema()["properties"]["depth"]["maximum"] == 3
    assert options.help_of(Toy, "depth") == "How deep; m, >= 0."
    assert Toy(5.0).depth == 5.0  # the model's own bound is the lower one only


def test_the_cli_options_take_their_help_and_defaults_from_the_settings() -> None:
    result = CliRunner().invoke(cli, ["evolve", "--help"], env={"COLUMNS": "300"})
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for cls, name in ((sim.Scenario, "dt"), (sim.Scenario, "t_max"), (EvolutionSettings, "seed")):
        assert options.help_of(cls, name) in text, name
    assert "default: 100" in text  # generations: EvolutionSettings'
    assert "default: 50" in text  # population
    assert "x>=4" in text  # population's bound, as typer shows it


def test_scenario_and_grid_requests_build_the_dataclasses() -> None:
    assert ScenarioIn().to_scenario() == sim.Scenario()
    assert GridIn().to_grid() == sim.Grid()
    with pytest.raises(ValidationError, match="max must exceed min"):
        GridIn.model_validate({"angles": {"min": 80, "max": 60}})


def test_the_docs_state_the_declared_limits() -> None:
    """README.md and docs/MODEL.md name the request limits; they are the declared ones."""
    root = ROOT
    scenario, ga = settings_of(sim.Scenario), settings_of(EvolutionSettings)
    dt = scenario["dt"][1].request
    most_time = scenario["t_max"][1].request.le
    assert scenario["step_time"][1].request.le == most_time
    population = ga["population"][1].request
    generations = ga["generations"][1].request
    axis = settings_of(sim.Axis)["count"][1].request
    phrases = [
        f"`dt` from {dt.ge:g} s to {dt.le:g} s".replace("e-0", "e-"),  # 1e-05: 1e-5
        f"up to {most_time:,.0f} s",
        f"{axis.le} values per grid axis",
        f"population {population.ge} to {population.le}",
        f"{generations.le:,} generations",
    ]
    body, rules = settings_of(sim.Body), settings_of(sim.Rules)
    mass, leg = body["mass"][1].request, body["leg_length"][1].request
    episodes = rules["max_episodes"][1].request
    phrases += [
        f"mass from {mass.ge:g} kg to {mass.le:,.0f} kg",
        f"leg length from {leg.ge:g} m to {leg.le:g} m",
        f"F_α up to {rules['fixed_step_angle'][1].request.le:g}°",
        f"U_α up to {rules['gain_angle'][1].request.le:,.0f}°",
        f"threshold from 0 to below {rules['threshold'][1].request.lt:g}",
        f"to {episodes.le:,} offline episodes",
    ]
    for doc in ("README.md", "docs/MODEL.md"):
        text = " ".join((root / doc).read_text().split())
        for phrase in phrases:
            assert phrase in text, (doc, phrase)


def test_a_requests_json_form_is_the_previous_releases() -> None:
    """The idempotency fingerprint hashes a request's JSON form (``request_json``): the derived
    models dump a request exactly as the hand-written ones of the previous release did (the
    fixture's strings), also now that they accept adapt, body and rules, so that a key used
    before an upgrade still replays its job after it; a request that sets one of those is
    another request."""
    fixture = ROOT / "tests" / "worker" / "fixtures" / "main_checkpoint.json"
    requests = json.loads(fixture.read_text())["requests"]
    job, job_json = requests["job"]
    analysis, analysis_json = requests["analysis"]
    assert request_json(JobCreate.model_validate(job)) == job_json
    assert request_json(AnalysisCreate.model_validate(analysis)) == analysis_json
    # a job's adapt, body and rules default to SPEC's: stating SPEC's is the same request
    defaults = {"adapt": "both", "body": {"mass": 80}, "rules": {"max_episodes": 100}}
    assert request_json(JobCreate.model_validate({**job, **defaults})) == job_json
    changed = (("adapt", "angle"), ("body", {"mass": 70}), ("rules", {"threshold": 0.5}))
    for model, request, text in (
        (JobCreate, job, job_json),
        (AnalysisCreate, analysis, analysis_json),
    ):
        for name, value in changed:
            other = request_json(model.model_validate({**request, name: value}))
            assert other != text and f'"{name}":' in other, name
    # so are a terrain set's fields (settings declared omit_default): at their defaults the
    # same request, given the other request
    scenario = job.get("scenario", {})
    same = {**job, "aggregate": "mean", "scenario": {**scenario, "step_heights": None}}
    assert request_json(JobCreate.model_validate(same)) == job_json
    rough = {**job, "aggregate": "min", "scenario": {"step_heights": [0, -1]}}
    other = request_json(JobCreate.model_validate(rough))
    assert '"aggregate":"min"' in other and '"step_heights":[0.0,-1.0]' in other


def test_a_request_model_builds_its_settings_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Validating a job request builds each settings dataclass once; converting it afterwards
    (``to_settings``) reuses what validation built."""
    built: list[str] = []
    for cls in (sim.Axis, sim.Scenario, EvolutionSettings):
        original = cls.__post_init__

        def counted(self: object, original: Any = original) -> None:
            built.append(type(self).__name__)
            original(self)

        monkeypatch.setattr(cls, "__post_init__", counted)
    job = JobCreate.model_validate(
        {"mode": "online", "criterion": "success_rate", "generations": 1}
    )
    once = ["Axis", "Axis", "EvolutionSettings", "Scenario"]
    assert sorted(built) == once
    settings = job.to_settings()
    assert sorted(built) == once
    assert settings.grid is job.grid.to_grid()


@dataclasses.dataclass(frozen=True)
class WithElites(EvolutionSettings):
    """The evolution settings and one made-up setting, declared here alone."""

    elites: Annotated[
        int,
        Setting("", "genomes kept unchanged", ge=0, limits=Interval(le=10), omit_default=True),
    ] = 0


def test_a_setting_declared_in_one_place_reaches_the_request_the_cli_and_the_defaults() -> None:
    """A setting added to the evolution settings (here a subclass's, in this file only) is a
    field of the job request, an option of the commands that take the GA's settings and a
    field of ``GET /v1/defaults``, each with its meaning, bounds and default."""
    model = job_model(WithElites)
    assert list(model.model_fields)[-1] == "elites"  # after the first release's fields
    required = {"mode": "online", "criterion": "success_rate", "generations": 3}
    assert model.model_validate({**required, "elites": 4}).to_settings().elites == 4
    with pytest.raises(ValidationError, match="less than or equal to 10"):
        model.model_validate({**required, "elites": 11})
    # omit_default: a request that leaves it out keeps its JSON form (and fingerprint)
    same = model.model_validate(required)
    assert request_json(same) == request_json(JobCreate.model_validate(required))

    field = fields_of(model, default_job(model))["elites"]
    assert (field.kind, field.default, field.ge, field.le) == ("integer", 0, 0, 10)
    assert (field.description, field.help) == (
        "genomes kept unchanged; in [0, 10]",
        "genomes kept unchanged",
    )

    assert "| `elites` | integer |  | `0` | in [0, 10] | genomes kept unchanged |" in table(model)

    got: list[GAOptions] = []

    @ga_options(settings_class=WithElites)
    def command(ga: GAOptions = NO_GA) -> None:
        got.append(ga)

    app = typer.Typer()
    app.command()(command)
    page = CliRunner().invoke(app, ["--help"], env={"COLUMNS": "200", "NO_COLOR": "1"})
    assert "--elites" in page.output and "Genomes kept unchanged; >= 0." in page.output
    assert CliRunner().invoke(app, ["--elites", "2", "--seed", "7"]).exit_code == 0
    assert got[-1].command_values()["elites"] == 2 and got[-1].values["seed"] == 7
    assert CliRunner().invoke(app, ["--elites", "-1"]).exit_code == 2  # its bound
    assert CliRunner().invoke(app, []).exit_code == 0
    assert got[-1].command_values()["elites"] == 0  # its default


def test_a_request_models_order_names_every_field_once() -> None:
    """``request_model``'s order fails at creation when it names a field twice, an unknown
    one, or leaves a declared one out without ``...`` (which stands for the rest)."""

    @dataclasses.dataclass(frozen=True)
    class Two:
        a: Annotated[int, Setting("", "one")] = 1
        b: Annotated[int, Setting("", "another")] = 2

    assert list(request_model(Two, "TwoIn", order=("b", "a")).model_fields) == ["b", "a"]
    assert list(request_model(Two, "TwoIn", order=("b", ...)).model_fields) == ["b", "a"]
    assert list(request_model(Two, "TwoIn").model_fields) == ["a", "b"]
    for order, problem in (
        (("a",), "missing: b"),
        (("a", "b", "c"), "unknown: c"),
        (("a", "b", "a"), "named twice: a"),
    ):
        with pytest.raises(TypeError, match=problem):
            request_model(Two, "TwoIn", order=order)
