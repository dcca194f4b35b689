"""``slipevo study …`` end to end, against a real server and job worker; and its command line
(every job option of ``slipevo submit``, bad ``--vary`` input) without one."""

from __future__ import annotations

from typing import Any

import pytest
import typer
from small import TINY_GRID
from test_cli_options import parameters, parameters_of
from test_cli_service import one_error_line, slipevo

from clients.cli.main import app

#: A tiny study's base job: TINY_GRID, t_max 5 s, population 4, 2 generations, online, seed 5.
BASE_OPTIONS = [
    "--mode", "online", "--generations", "2", "--population", "4", "--seed", "5",
    "--angles", f"{TINY_GRID.angles.min:g}:{TINY_GRID.angles.max:g}:{TINY_GRID.angles.count}",
    "--stiffness",
    f"{TINY_GRID.stiffness.min:g}:{TINY_GRID.stiffness.max:g}:{TINY_GRID.stiffness.count}",
    "--t-max", "5",
]  # fmt: skip
#: The options of ``study submit`` that differ from ``submit``'s of the same name, and its own.
STUDY_OWN = {"name", "mode", "priority", "idempotency_key", "wait"}
STUDY_ADDED = ["vary", "replicates", "replicate_over"]


def study_parameters(command: str) -> list[dict[str, Any]]:
    """The click parameters of ``slipevo study COMMAND`` (as test_cli_options describes them)."""
    group = typer.main.get_command(app).commands["study"]  # type: ignore[attr-defined]
    return parameters_of(group.commands[command])


def test_study_submit_takes_every_job_option_of_submit() -> None:
    submit = {p["name"]: p for p in parameters("submit")}
    study = {p["name"]: p for p in study_parameters("submit")}
    assert set(study) == set(submit) | set(STUDY_ADDED)
    for name, parameter in submit.items():
        if name not in STUDY_OWN:
            assert study[name] == parameter, name
    assert study["name"]["required"] and not submit["name"]["required"]
    assert submit["mode"]["required"] and not study["mode"]["required"]
    assert study["vary"]["multiple"] and study["vary"]["metavar"] == "PATH=V1,V2,…"


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        (
            ["body.mass"],
            "error: Invalid value for '--vary': expected PATH=V1,V2,…, got 'body.mass'",
        ),
        (["body.mass=70,,80"], "body.mass: an empty value in '70,,80' (value 2)"),
        (["scenario.step_heights=[0,-0.5"], "unclosed '['"),
        (["body.mass=nan"], "nan is not a finite number"),
        (["seed=1", "seed=2"], "seed is varied twice"),
    ],
)
def test_bad_vary_is_one_line_exit_2(vary: list[str], message: str) -> None:
    """Refused before any request (no server at the default URL is needed)."""
    args = [arg for text in vary for arg in ("--vary", text)]
    result = slipevo("study", "submit", "--name", "bad", *BASE_OPTIONS, *args)
    assert result.returncode == 2, result.stderr
    assert message in one_error_line(result)


def test_mode_is_required_unless_varied() -> None:
    options = [o for o in BASE_OPTIONS if o not in ("--mode", "online")]
    result = slipevo("study", "submit", "--name", "m", *options)
    assert result.returncode == 2
    assert one_error_line(result) == (
        "error: Invalid value for '--mode': give --mode, or vary it (--vary mode=offline,online)"
    )
