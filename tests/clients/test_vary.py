"""``--vary PATH=V1,V2,…`` (clients.cli.vary): values as JSON where they parse, lists in
brackets, strings otherwise; every malformed option a BadParameter naming --vary."""

from __future__ import annotations

import json
from typing import Any

import pytest
import typer

from clients.cli.vary import parse_vary, split_values


@pytest.mark.parametrize(
    ("text", "path", "values"),
    [
        ("body.mass=70,80.5,90", "body.mass", [70, 80.5, 90]),
        ("seed=0", "seed", [0]),
        ("criterion=success_rate,recovery_time", "criterion", ["success_rate", "recovery_time"]),
        ("adapt= both , none ", "adapt", ["both", "none"]),
        ("rules.threshold=1e-3,.5,+2", "rules.threshold", [0.001, 0.5, 2.0]),
        (
            "scenario.step_heights=null,[0,-0.5,-1,-2.5]",
            "scenario.step_heights",
            [None, [0, -0.5, -1, -2.5]],
        ),
        ("scenario.step_heights=[0],[0, 0.02]", "scenario.step_heights", [[0], [0, 0.02]]),
        ("scenario.step_heights=[0,-0.5]", "scenario.step_heights", [[0, -0.5]]),
        ('name="a,b",c', "name", ["a,b", "c"]),
        ('x="say \\"hi\\", [no]",true', "x", ['say "hi", [no]', True]),
        (
            'grid.angles={"min":60,"max":80,"count":3},{"min":20,"max":90,"count":3}',
            "grid.angles",
            [{"min": 60, "max": 80, "count": 3}, {"min": 20, "max": 90, "count": 3}],
        ),
        ("grid.angles.count=3,4", "grid.angles.count", [3, 4]),
    ],
)
def test_values(text: str, path: str, values: list[Any]) -> None:
    parsed = parse_vary([text])
    assert parsed == {path: values}
    # the numbers are the JSON numbers: an int stays an int
    assert json.dumps(parsed[path]) == json.dumps(values)


def test_options_keep_their_order() -> None:
    parsed = parse_vary(["seed=1,2", "body.mass=70,80", "mode=online,offline"])
    assert list(parsed) == ["seed", "body.mass", "mode"]


def test_split_keeps_nested_commas() -> None:
    found = split_values('[1,[2,3]],{"a":[4,5]},"6,7",8')
    assert found == ["[1,[2,3]]", '{"a":[4,5]}', '"6,7"', "8"]


@pytest.mark.parametrize(
    ("texts", "message"),
    [
        (["body.mass"], "expected PATH=V1,V2,…, got 'body.mass' (no '=')"),
        (["=1,2"], "expected a field path such as body.mass before '=', got nothing"),
        (["body..mass=1"], "got 'body..mass'"),
        (["body mass=1"], "got 'body mass'"),
        (["body.mass="], "body.mass: no values after '='"),
        (["body.mass=70,,80"], "body.mass: an empty value in '70,,80' (value 2)"),
        (["body.mass=70,"], "an empty value in '70,' (value 2)"),
        (["scenario.step_heights=[0,-0.5"], "unclosed '[' in '[0,-0.5'"),
        (["scenario.step_heights=0]"], "unbalanced ']' in '0]'"),
        (["scenario.step_heights=[0}"], "unbalanced '}' in '[0}'"),
        (["scenario.step_heights=[0,]"], "[0,] is not valid JSON"),
        (['name="a'], "unclosed '\"'"),
        (["body.mass=NaN"], "body.mass: NaN is not a finite number"),
        (["body.mass=-inf"], "body.mass: -inf is not a finite number"),
        (["body.mass=[1,Infinity]"], "Infinity is not a finite number"),
        (["seed=1,2", "seed=3"], "seed is varied twice; give all its values in one --vary seed=…"),
    ],
)
def test_bad_options_name_vary(texts: list[str], message: str) -> None:
    with pytest.raises(typer.BadParameter) as caught:
        parse_vary(texts)
    assert caught.value.param_hint == "'--vary'"
    assert message in caught.value.message
    assert "\n" not in caught.value.format_message()
