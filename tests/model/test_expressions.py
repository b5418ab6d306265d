"""The safe expression reader: same results as sympy, every function, every refusal, no eval."""

from __future__ import annotations

import ast
import builtins
import sys

import pytest
import sympy as sp

from symdyn import SymdynError, UndeclaredSymbolError
from symdyn.model import expressions
from symdyn.model.expressions import (
    DEFAULT_FUNCTIONS,
    MAX_DEPTH,
    MAX_LENGTH,
    AllowedFunction,
    ExpressionError,
    UndeclaredNameError,
    parse_expression,
)

x, y, t, m, g = sp.symbols("x y t m g")
NAMES = {"x": x, "y": y, "t": t, "m": m, "g": g}


@pytest.fixture(autouse=True)
def no_eval(monkeypatch):
    """Reference: the reader must never call eval or exec; any call fails the test.

    The import system runs module code with exec (sympy imports lazily); that alone is let
    through.
    """
    real = {"eval": builtins.eval, "exec": builtins.exec}

    def tripwire(name):
        def guarded(*args, **kwargs):
            caller = sys._getframe(1).f_globals.get("__name__", "")
            if not caller.startswith("importlib"):
                raise AssertionError(f"{name} called from {caller} with {args!r}")
            return real[name](*args, **kwargs)

        return guarded

    for name in real:
        monkeypatch.setattr(builtins, name, tripwire(name))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x", x),
        ("2", sp.Integer(2)),
        ("0.5", sp.Float(0.5)),
        ("1e-3", sp.Float(1e-3)),
        ("-x", -x),
        ("+x", x),
        ("x + y - 1", x + y - 1),
        ("x - (y - 1)*2", x - (y - 1) * 2),
        ("m*g/4", m * g / 4),
        ("1/2", sp.Rational(1, 2)),
        ("x/2 - y", x / 2 - y),
        ("x**2", x**2),
        ("-x**2", -(x**2)),
        ("x**y**2", x ** (y**2)),
        ("(x + y)**2", (x + y) ** 2),
        ("2**-1", sp.Rational(1, 2)),
        ("0.1*sin(0.5*t)", 0.1 * sp.sin(0.5 * t)),
        ("-0.5*y + 0.1*sin(pi*t)", -0.5 * y + 0.1 * sp.sin(sp.pi * t)),
        ("E**x", sp.E**x),
        ("2*pi", 2 * sp.pi),
        ("((((x))))", x),
        ("  x + 1  ", x + 1),
        ("x -\ty", x - y),
    ],
)
def test_builds_the_same_expression_as_sympy(text, expected):
    """Reference: the same expression written with sympy's operators and functions."""
    result = parse_expression(text, NAMES)
    assert result == expected
    assert sp.srepr(result) == sp.srepr(expected)


SYMPY_OF = {
    "sin": (sp.sin, 1),
    "cos": (sp.cos, 1),
    "tan": (sp.tan, 1),
    "asin": (sp.asin, 1),
    "acos": (sp.acos, 1),
    "atan": (sp.atan, 1),
    "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1),
    "cosh": (sp.cosh, 1),
    "tanh": (sp.tanh, 1),
    "exp": (sp.exp, 1),
    "log": (sp.log, 1),
    "sqrt": (sp.sqrt, 1),
    "abs": (sp.Abs, 1),
    "sign": (sp.sign, 1),
    "min": (sp.Min, 2),
    "max": (sp.Max, 2),
    "floor": (sp.floor, 1),
    "ceil": (sp.ceiling, 1),
}


def test_the_whitelist_is_exactly_the_documented_functions():
    """Reference: the function list of the brief (sin ... ceil)."""
    assert set(DEFAULT_FUNCTIONS) == set(SYMPY_OF)


@pytest.mark.parametrize("name", sorted(SYMPY_OF))
def test_every_allowed_function_maps_to_its_sympy_function(name):
    """Reference: the sympy function of the same meaning, applied to the same arguments."""
    fn, nargs = SYMPY_OF[name]
    args = [x, y][:nargs]
    text = f"{name}({', '.join(map(str, args))})"
    assert parse_expression(text, NAMES) == fn(*args)


def test_log_with_a_base_and_min_max_with_many_arguments():
    """Reference: sympy.log(x, b), sympy.Min/Max of three arguments."""
    assert parse_expression("log(x, 10)", NAMES) == sp.log(x, 10)
    assert parse_expression("min(x, y, 1)", NAMES) == sp.Min(x, y, 1)
    assert parse_expression("max(x, y, t)", NAMES) == sp.Max(x, y, t)


def test_a_declared_name_hides_the_constant_of_the_same_spelling():
    """Reference: the documented rule (a model's parameter E is its symbol, not e)."""
    E, pi = sp.Symbol("E"), sp.Symbol("pi")
    assert parse_expression("E*x", {"E": E, "x": x}) == E * x
    assert parse_expression("2*pi", {"pi": pi}) == 2 * pi
    assert not parse_expression("E + pi", {"E": E, "pi": pi}).has(sp.E, sp.pi)
    assert parse_expression("E", {}) == sp.E


def test_model_namespace_with_names_sympy_would_misread():
    """Reference: test_model_validation's clash model: I, E, gamma stay ordinary symbols."""
    names = {n: sp.Symbol(n) for n in ("I", "E", "S", "N", "O", "Q", "gamma")}
    parsed = parse_expression("I*E + gamma", names)
    assert parsed == names["I"] * names["E"] + names["gamma"]
    assert not parsed.has(sp.I) and not parsed.has(sp.E)


def test_custom_function_table():
    """Reference: a caller-supplied whitelist replaces the default one."""
    only_sin = {"sine": AllowedFunction(sp.sin)}
    assert parse_expression("sine(x)", NAMES, functions=only_sin) == sp.sin(x)
    with pytest.raises(ExpressionError, match="'cos' is not an allowed function"):
        parse_expression("cos(x)", NAMES, functions=only_sin)


REFUSED = [
    ("x.real", "attribute access"),
    ("x[0]", "subscripts"),
    ("lambda: 1", "lambda"),
    ("[x for x in ()]", "comprehensions"),
    ("{x for x in ()}", "comprehensions"),
    ("(x for x in ())", "generator"),
    ("sin(x=1)", "keyword arguments"),
    ("x < 1", "comparisons"),
    ("x == y", "comparisons"),
    ("x and y", "boolean operators"),
    ("not x", "'not' is not allowed"),
    ("1 if 1 else 2", "conditional expressions"),
    ("f'{x}'", "f-strings"),
    ("sin(*x)", "starred"),
    ("'abc'", "strings are not allowed"),
    ("b'abc'", "strings are not allowed"),
    ("None", "None is not allowed"),
    ("True", "True is not allowed"),
    ("False + 1", "False is not allowed"),
    ("1j", "complex numbers"),
    ("...", "Ellipsis is not allowed"),
    ("x^2", r"write x\*\*2"),
    ("x // 2", "floor"),
    ("x % 2", "'%' is not allowed"),
    ("x @ y", "'@'"),
    ("x << 1", "'<<'"),
    ("x | y", "'|'"),
    ("x & y", "'&'"),
    ("~x", "'~'"),
    ("(x, y)", "tuples"),
    ("[x]", "lists"),
    ("{'a': 1}", "dicts"),
    ("(y := 1)", "assignment"),
    ("foo(x)", "'foo' is not an allowed function"),
    ("x(2)", "declared quantity, not a function"),
    ("sin", "'sin' is a function"),
    ("sin(x)(y)", "plain name"),
    ("sin(x, y)", "sin takes 1 argument, got 2"),
    ("atan2(x)", "atan2 takes 2 arguments, got 1"),
    ("min()", "min takes 1 or more arguments, got 0"),
    ("1/0", "infinite or undefined"),
    ("log(0)", "infinite or undefined"),
    ("1e400", "overflows to infinity"),
    ("", "empty"),
    ("   ", "empty"),
    ("x +", "not valid syntax"),
    ("x = 1", "not valid syntax"),
    ("x\n+1", "not valid syntax"),
    ("import os", "not valid syntax"),
    ("x\x00", "not valid syntax"),
]


@pytest.mark.parametrize(("text", "message"), REFUSED)
def test_everything_else_is_refused_with_a_message(text, message):
    """Reference: the brief's list of refused syntax; each message says what is not allowed."""
    with pytest.raises(ExpressionError, match=message) as info:
        parse_expression(text, NAMES)
    assert isinstance(info.value, SymdynError) and isinstance(info.value, ValueError)


def test_messages_list_the_allowed_names_and_functions():
    """Reference: the brief (the message lists the allowed names and functions)."""
    with pytest.raises(ExpressionError) as info:
        parse_expression("x.__class__", NAMES)
    message = str(info.value)
    assert "Allowed names: g, m, t, x, y, pi, E" in message
    for fn in DEFAULT_FUNCTIONS:
        assert fn in message
    assert "x.__class__" in message


def test_unknown_names_are_undeclared_symbols():
    """Reference: Model.parse's contract (UndeclaredSymbolError, 'not declared: w')."""
    with pytest.raises(UndeclaredNameError, match="not declared: w") as info:
        parse_expression("w + x", NAMES)
    assert isinstance(info.value, UndeclaredSymbolError)
    assert isinstance(info.value, ExpressionError)


CANARY_ATTEMPTS = [
    "__import__('os').system('touch {canary}')",
    "__import__('pathlib').Path('{canary}').touch()",
    "open('{canary}', 'w')",
    "().__class__.__bases__[0]",
    "().__class__.__bases__[0].__subclasses__()",
    "x.__class__",
    "lambda: open('{canary}', 'w')",
    "[open('{canary}', 'w') for _ in (1,)]",
    "eval('1')",
    "eval(\"open('{canary}', 'w')\")",
    "exec(\"open('{canary}', 'w')\")",
    "compile('1', 'x', 'eval')",
    "getattr(x, '__class__')",
    "globals()",
    "__builtins__",
    "1 if open('{canary}', 'w') else 2",
    "sin(open('{canary}', 'w'))",
    "f\"{{open('{canary}', 'w')}}\"",
    "(__import__('os').system('touch {canary}'), 1)[1]",
    "x.__init__.__globals__['__builtins__']",
]


@pytest.mark.parametrize("attempt", CANARY_ATTEMPTS)
def test_injection_attempts_are_refused_and_never_run(attempt, tmp_path):
    """Reference: a canary file the attempt would create must not exist afterwards."""
    canary = tmp_path / "canary"
    text = attempt.format(canary=canary)
    with pytest.raises(ExpressionError):
        parse_expression(text, NAMES)
    assert not canary.exists()


def test_length_limit():
    """Reference: MAX_LENGTH (2000 characters)."""
    assert parse_expression("+".join(["x"] * 1000), NAMES) == 1000 * x  # 1999 characters
    with pytest.raises(ExpressionError, match=f"at most {MAX_LENGTH}"):
        parse_expression("x" + "+x" * 1000, NAMES)


def test_depth_limit_but_long_sums_are_fine():
    """Reference: MAX_DEPTH counts nesting, not the terms of a flat sum."""
    deep = "(" * 50 + "x" + ")" * 50
    assert parse_expression(deep, NAMES) == x  # parentheses without operators add no node
    assert parse_expression("-" * MAX_DEPTH + "x", NAMES) == x
    for text in ("-" * (MAX_DEPTH + 1) + "x", "x**" * 120 + "x", "sin(" * 150 + "x" + ")" * 150):
        with pytest.raises(ExpressionError, match="nested|not valid syntax"):
            parse_expression(text, NAMES)
    terms = "+".join(f"{c}" for c in ["x", "y"] * 400)
    assert parse_expression(terms, NAMES) == 400 * x + 400 * y


def test_huge_exact_powers_are_refused_before_any_work(monkeypatch):
    """Reference: 9**9**9 has 370 million digits; computing it would hang the caller. A bound
    on work, not on seconds (which depend on the machine): every exact power the reader does
    compute is recorded, and none may exceed 10**6 bits (a millisecond's work anywhere)."""
    real_pow = expressions._BINARY[ast.Pow]
    computed_bits = []

    def counting_pow(base, exponent):
        if base.is_Rational and exponent.is_Rational and base not in (0, 1, -1):
            p, q = sp.fraction(base)
            size = abs(float(exponent)) * max(int(p).bit_length(), int(q).bit_length())
            assert size <= 10**6, f"the reader computed {base}**{exponent} (~{size:.3g} bits)"
            computed_bits.append(size)
        return real_pow(base, exponent)

    monkeypatch.setitem(expressions._BINARY, ast.Pow, counting_pow)
    for text in ("9**9**9", "10**10**6", "(10**100)**10000", "2**(10**6/3)"):
        with pytest.raises(ExpressionError, match="too large"):
            parse_expression(text, NAMES)
    assert parse_expression("2**100", NAMES) == sp.Integer(2) ** 100
    assert parse_expression("x**(10**10)", NAMES) == x ** (10**10)
    assert parse_expression("2.0**10**10", NAMES).is_Float
    assert computed_bits  # the recorder saw the small powers (9**9, 10**100, ...): it is wired in


@pytest.mark.parametrize("text", [1, 1.5, None, b"x", sp.Symbol("x")])
def test_text_must_be_a_string(text):
    """Reference: the signature (text: str); other types are refused, not converted."""
    with pytest.raises(ExpressionError, match="must be a string"):
        parse_expression(text, NAMES)


def test_the_eval_tripwire_works():
    """Reference: sympy.parse_expr uses exec and eval, so the autouse tripwire must catch it."""
    with pytest.raises(AssertionError, match="(eval|exec) called from sympy"):
        sp.parse_expr("1 + 1")
