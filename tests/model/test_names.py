"""Names are identifiers: a model's name and every state, input and parameter name.

A name becomes a symbol read back from printed equations, and a folder or file name
(``symdyn generate`` writes ``<out>/<model>.py``), so "a/b" or "../x" is refused where it is
declared, with an identifier close to it in the message. A name that must read differently on
screen goes in the declaration's display (``latex``) name.
"""

from __future__ import annotations

import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, State
from symdyn.errors import ModelError
from symdyn.model.variables import check_identifier, identifier_suggestion

BAD = ["", "a/b", "../x", "../../../x/escaped", "1x", "class", "a b", "x-y", "a\\b", "x\0"]
NOT_STR = [None, 3, b"x", sp.Symbol("x")]
GOOD = ["x", "theta", "T1", "_x", "f_xp", "phi_dot", "I", "gamma"]


def _model(name: object) -> Model:
    x, u = sp.symbols("x u")
    return Model(name, [State("x")], [Input("u")], [Parameter("k", 1.0)], [-x + u])  # type: ignore[arg-type]


@pytest.mark.parametrize("name", BAD + NOT_STR, ids=repr)
def test_a_model_name_must_be_an_identifier(name: object) -> None:
    with pytest.raises(ModelError, match="model name"):
        _model(name)


@pytest.mark.parametrize("name", GOOD)
def test_identifier_model_names_build(name: str) -> None:
    assert _model(name).name == name


@pytest.mark.parametrize("declare", [
    lambda n: State(n), lambda n: Input(n), lambda n: Parameter(n, 1.0),
], ids=["state", "input", "parameter"])  # fmt: skip
@pytest.mark.parametrize("name", BAD + NOT_STR, ids=repr)
def test_a_declared_name_must_be_an_identifier(declare, name: object) -> None:
    with pytest.raises(ModelError, match="name"):
        declare(name)


@pytest.mark.parametrize("declare", [
    lambda n: State(n), lambda n: Input(n), lambda n: Parameter(n, 1.0),
], ids=["state", "input", "parameter"])  # fmt: skip
@pytest.mark.parametrize("name", GOOD)
def test_identifier_declared_names_are_accepted(declare, name: str) -> None:
    assert declare(name).name == name


@pytest.mark.parametrize(
    ("name", "suggestion"),
    [("a/b", "a_b"), ("../x", "x"), ("1x", "_1x"), ("class", "class_"), ("a b", "a_b"),
     ("", "x"), ("../../../x/escaped", "x_escaped")],
)  # fmt: skip
def test_the_error_suggests_an_identifier(name: str, suggestion: str) -> None:
    assert identifier_suggestion(name) == suggestion
    assert suggestion.isidentifier()
    with pytest.raises(ModelError, match=f"e.g. '{suggestion}'") as info:
        check_identifier(name, "model")
    message = str(info.value)
    assert "letters, digits and underscores" in message and "display" in message


def test_a_keyword_is_named_as_such() -> None:
    with pytest.raises(ModelError, match="keyword"):
        State("lambda")


def test_a_display_name_may_read_differently() -> None:
    # what must read differently on screen is the display name, never the identifier
    state = State("phi_dot", latex=r"\dot{\phi}")
    assert state.name == "phi_dot" and state.latex == r"\dot{\phi}"


def test_the_reserved_time_name_is_still_refused() -> None:
    with pytest.raises(ModelError, match="reserved for time"):
        State("t")
