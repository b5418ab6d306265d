"""The one ``NAME=VALUE`` parser of the command line (:func:`symdyn.cli._common.key_values`).

Every repeatable NAME=VALUE option (``--param``, ``--x0`` and its old spelling ``--x``,
``--u``, ``-o``) goes through it; each passes its own converter (floats, JSON, expression text).
"""

from __future__ import annotations

import json
from typing import Any

import click
import pytest
from click.testing import CliRunner, Result

from symdyn.cli._common import build_option, key_values, param_option
from symdyn.cli.simulate_cmd import scenario_options


@click.command()
@param_option()
@build_option()
@click.option("--name", "names", multiple=True, metavar="NAME=TEXT", callback=key_values(str))
def echo(params: dict[str, float], options: dict[str, Any], names: dict[str, str]) -> None:
    click.echo(json.dumps({"params": params, "options": options, "names": names}))


@click.command()
@scenario_options
def scenario(laws: dict[str, str], **_: Any) -> None:
    click.echo(json.dumps(laws))


def run(*args: str) -> Result:
    return CliRunner().invoke(echo, list(args))


def parsed(*args: str) -> dict[str, Any]:
    result = run(*args)
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def test_good_items_with_each_option_s_converter() -> None:
    out = parsed(
        "--param", "m=2", "--param", " g =9.81",
        "-o", "layout=plus", "-o", "tilt=[0, 0.1]", "-o", "flag=true", "-o", "cap=null",
        "--name", "a= spaced ",
    )  # fmt: skip
    assert out["params"] == {"m": 2.0, "g": 9.81}  # the name is stripped
    assert out["options"] == {"layout": "plus", "tilt": [0, 0.1], "flag": True, "cap": None}
    assert out["names"] == {"a": " spaced "}  # the value is the converter's to strip
    assert parsed() == {"params": {}, "options": {}, "names": {}}


def test_a_value_may_hold_equals_signs() -> None:
    assert parsed("-o", "expr=a=b", "--name", "k==")["options"] == {"expr": "a=b"}
    assert parsed("--name", "k==")["names"] == {"k": "="}
    result = CliRunner().invoke(scenario, ["--t-final", "1", "--u", "delta=0.1*(t>=1)"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output) == {"delta": "0.1*(t>=1)"}


def test_an_empty_value_is_the_converter_s_to_judge() -> None:
    assert parsed("-o", "layout=")["options"] == {"layout": ""}
    empty = run("--param", "m=")
    assert empty.exit_code == 2 and "must be a number" in empty.output
    law = CliRunner().invoke(scenario, ["--t-final", "1", "--u", "delta= "])
    assert law.exit_code == 2
    assert "--u expects NAME=VALUE, got 'delta= ': the expression is empty" in law.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--param", "m"], "--param expects NAME=VALUE, got 'm'"),
        (["--param", "=1"], "--param expects NAME=VALUE, got '=1'"),
        (["--param", " =1"], "--param expects NAME=VALUE, got ' =1'"),
        (["-o", "layout"], "-o/--option expects KEY=VALUE, got 'layout'"),
        (["--name", ""], "--name expects NAME=TEXT, got ''"),
        (["--param", "m=abc"], "--param expects NAME=VALUE, got 'm=abc': VALUE must be a number"),
        (["--param", "m=nan"], "got 'm=nan': VALUE must be finite"),
        (["--param", "m=-inf"], "got 'm=-inf': VALUE must be finite"),
    ],
)
def test_a_bad_item_names_the_option_the_form_and_the_item(args: list[str], message: str) -> None:
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Try 'echo --help' for help." in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--param", "m=1", "--param", "m=2"], "--param: 'm' is given twice"),
        (["--param", "m=1", "--param", " m =1"], "--param: 'm' is given twice"),  # stripped
        (["-o", "layout=x", "-o", "layout=plus"], "-o/--option: 'layout' is given twice"),
    ],
)
def test_a_name_given_twice_is_refused(args: list[str], message: str) -> None:
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_a_law_given_twice_is_refused() -> None:
    result = CliRunner().invoke(scenario, ["--t-final", "1", "--u", "d=1", "--u", "d=2"])
    assert result.exit_code == 2 and "--u: 'd' is given twice" in result.output


def test_the_converter_s_value_error_becomes_a_usage_error() -> None:
    def even(text: str) -> int:
        if int(text) % 2:
            raise ValueError("VALUE must be even")
        return int(text)

    @click.command()
    @click.option("--n", "ns", multiple=True, metavar="NAME=N", callback=key_values(even))
    def count(ns: dict[str, int]) -> None:
        click.echo(json.dumps(ns))

    assert CliRunner().invoke(count, ["--n", "a=2", "--n", "b=4"]).output == '{"a": 2, "b": 4}\n'
    odd = CliRunner().invoke(count, ["--n", "a=3"])
    assert odd.exit_code == 2 and "--n expects NAME=N, got 'a=3': VALUE must be even" in odd.output
    word = CliRunner().invoke(count, ["--n", "a=x"])  # int()'s own ValueError
    assert word.exit_code == 2 and "--n expects NAME=N, got 'a=x': invalid literal" in word.output
