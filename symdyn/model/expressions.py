"""A safe reader of mathematical expressions written by users, such as input laws.

:func:`parse_expression` turns text like ``"-0.5*y + 0.1*sin(omega*t)"`` into a sympy
expression without ever running it: the text is parsed by Python's :func:`ast.parse` and the
syntax tree is walked node by node, building sympy objects from a small whitelist. Nothing is
evaluated by Python, imported or looked up as an attribute. ``sympy.sympify`` and
``sympy.parse_expr`` call ``eval`` and must not be given text from users.

Allowed:

- numbers: integers and finite floats (``2``, ``0.5``, ``1e-3``); integer division is exact
  (``1/2`` is ``Rational(1, 2)``), as with ``sympify``;
- the names given by the caller (a model's states, inputs, parameters and ``t``) and the
  constants ``pi`` and ``E``; a declared name wins, so in a model with a parameter ``E``
  the name ``E`` is that parameter, not Euler's number;
- unary ``+`` and ``-``; binary ``+ - * / **``; parentheses;
- calls by plain name, with positional arguments only, of the functions in
  :data:`DEFAULT_FUNCTIONS` (``sin``, ``atan2``, ``sqrt``, ``min``, ...).

Everything else (attributes, subscripts, strings, comparisons, lambdas, comprehensions,
keyword arguments, ``^``, ...) raises :class:`ExpressionError`, whose message says what is
not allowed and lists what is.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import sympy as sp

from ..errors import ExpressionError, UndeclaredNameError

__all__ = [
    "AllowedFunction",
    "DEFAULT_FUNCTIONS",
    "CONSTANTS",
    "MAX_LENGTH",
    "MAX_DEPTH",
    "ExpressionError",
    "UndeclaredNameError",
    "parse_expression",
]

#: Longest text :func:`parse_expression` reads, in characters.
MAX_LENGTH: int = 2000

#: Deepest nesting :func:`parse_expression` reads. A chain ``a + b + c + ...`` counts as one
#: level however long it is; each parenthesis, unary sign, power or call adds one.
MAX_DEPTH: int = 100

# Integer powers such as 9**9**9 would make sympy compute a number with hundreds of millions of
# digits; refuse exact results larger than this many bits.
_MAX_EXACT_BITS = 100_000


@dataclass(frozen=True)
class AllowedFunction:
    """A function an expression may call: its sympy implementation and its number of arguments.

    Parameters
    ----------
    function : callable
        Builds the sympy expression from sympy arguments, e.g. ``sympy.sin``.
    min_args, max_args : int
        How many positional arguments it takes; ``max_args=None`` means no upper limit.

    Examples
    --------
    >>> AllowedFunction(sp.atan2, 2, 2).function(sp.Integer(1), sp.Integer(1))
    pi/4
    """

    function: Callable[..., sp.Expr]
    min_args: int = 1
    max_args: int | None = 1

    def arity(self) -> str:
        """The allowed number of arguments in words, e.g. ``"1 or 2"``."""
        if self.max_args == self.min_args:
            return str(self.min_args)
        if self.max_args is None:
            return f"{self.min_args} or more"
        if self.max_args == self.min_args + 1:
            return f"{self.min_args} or {self.max_args}"
        return f"{self.min_args} to {self.max_args}"


#: The functions an expression may call, by the name it calls them with.
DEFAULT_FUNCTIONS: Mapping[str, AllowedFunction] = MappingProxyType(
    {
        "sin": AllowedFunction(sp.sin),
        "cos": AllowedFunction(sp.cos),
        "tan": AllowedFunction(sp.tan),
        "asin": AllowedFunction(sp.asin),
        "acos": AllowedFunction(sp.acos),
        "atan": AllowedFunction(sp.atan),
        "atan2": AllowedFunction(sp.atan2, 2, 2),  # atan2(y, x), as in numpy and C
        "sinh": AllowedFunction(sp.sinh),
        "cosh": AllowedFunction(sp.cosh),
        "tanh": AllowedFunction(sp.tanh),
        "exp": AllowedFunction(sp.exp),
        "log": AllowedFunction(sp.log, 1, 2),  # log(x) natural, log(x, base)
        "sqrt": AllowedFunction(sp.sqrt),
        "abs": AllowedFunction(sp.Abs),
        "sign": AllowedFunction(sp.sign),
        "min": AllowedFunction(sp.Min, 1, None),
        "max": AllowedFunction(sp.Max, 1, None),
        "floor": AllowedFunction(sp.floor),
        "ceil": AllowedFunction(sp.ceiling),
    }
)

#: The constants an expression may use unless a declared name of the same spelling hides them.
CONSTANTS: Mapping[str, sp.Expr] = MappingProxyType({"pi": sp.pi, "E": sp.E})

_BINARY: dict[type[ast.operator], Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}

_REFUSED_OPERATORS: dict[type[ast.AST], str] = {
    ast.BitXor: "'^' is not a power here (in Python it is bitwise xor); write x**2 for x squared",
    ast.FloorDiv: "'//' is not allowed; write floor(a/b)",
    ast.Mod: "'%' is not allowed",
    ast.MatMult: "'@' is not allowed",
    ast.LShift: "'<<' is not allowed",
    ast.RShift: "'>>' is not allowed",
    ast.BitOr: "'|' is not allowed",
    ast.BitAnd: "'&' is not allowed",
    ast.Invert: "'~' is not allowed",
    ast.Not: "'not' is not allowed",
}

# What users most often try, named in their own words in the error message.
_NODE_WORDS: dict[type[ast.AST], str] = {
    ast.Attribute: "attribute access (a.b)",
    ast.Subscript: "subscripts (a[i])",
    ast.Lambda: "lambda functions",
    ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.GeneratorExp: "generator expressions",
    ast.Compare: "comparisons (<, ==, ...)",
    ast.BoolOp: "boolean operators (and, or)",
    ast.IfExp: "conditional expressions (a if c else b)",
    ast.JoinedStr: "f-strings",
    ast.Starred: "starred arguments (*a)",
    ast.NamedExpr: "assignment expressions (:=)",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Set: "sets",
    ast.Dict: "dicts",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slices",
}


def parse_expression(
    text: str,
    names: Mapping[str, sp.Basic],
    *,
    functions: Mapping[str, AllowedFunction] = DEFAULT_FUNCTIONS,
) -> sp.Expr:
    """A sympy expression read safely from text, with only whitelisted syntax and names.

    Parameters
    ----------
    text : str
        The expression, in Python syntax with ``**`` for powers, at most
        :data:`MAX_LENGTH` characters and :data:`MAX_DEPTH` levels deep.
    names : mapping of str to sympy.Symbol
        The names the text may use, e.g. ``model.namespace``. They hide the constants ``pi``
        and ``E`` of the same spelling. A declared name cannot be called as a function.
    functions : mapping of str to AllowedFunction
        The functions the text may call; :data:`DEFAULT_FUNCTIONS` unless given.

    Returns
    -------
    sympy.Expr
        The same expression as writing it with sympy (``sin`` is ``sympy.sin``, ``abs`` is
        ``sympy.Abs``, ``ceil`` is ``sympy.ceiling``, ``1/2`` is ``Rational(1, 2)``).

    Raises
    ------
    ExpressionError
        For any syntax, name or function that is not allowed, an infinite or undefined
        result (``1/0``), too long or too deep a text, or a text that is not a string.
    UndeclaredNameError
        (an :class:`ExpressionError` and an :class:`~symdyn.errors.UndeclaredSymbolError`)
        for a name that is not in ``names`` and is not a constant.

    Examples
    --------
    >>> x, t = sp.symbols("x t")
    >>> parse_expression("-0.5*x + sin(pi*t)", {"x": x, "t": t})
    -0.5*x + sin(pi*t)
    >>> parse_expression("E", {"E": sp.Symbol("E")}).is_Symbol
    True
    >>> parse_expression("open('x')", {})  # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    ExpressionError: expression "open('x')": 'open' is not an allowed function. ...
    """
    return _Reader(text, names, functions).read()


class _Reader:
    """One reading of one text: the allowed names and functions, and the error messages."""

    def __init__(
        self,
        text: object,
        names: Mapping[str, sp.Basic],
        functions: Mapping[str, AllowedFunction],
    ) -> None:
        self.text = text
        self.names = dict(names)
        self.functions = dict(functions)

    # ------------------------------------------------------------------ errors
    def allowed(self) -> str:
        names = sorted(self.names) + [c for c in CONSTANTS if c not in self.names]
        return (
            f"Allowed names: {', '.join(names)}. "
            f"Allowed functions: {', '.join(sorted(self.functions))}. "
            "Allowed syntax: numbers, + - * / **, parentheses, calls with positional arguments."
        )

    def error(self, what: str, kind: type[ExpressionError] = ExpressionError) -> ExpressionError:
        shown = self.text if len(str(self.text)) <= 80 else str(self.text)[:77] + "..."
        return kind(f"expression {shown!r}: {what}. {self.allowed()}")

    # ------------------------------------------------------------------ reading
    def read(self) -> sp.Expr:
        if not isinstance(self.text, str):
            raise ExpressionError(
                f"an expression must be a string, not {type(self.text).__name__}: {self.text!r}"
            )
        text = self.text.strip()
        if not text:
            raise self.error("it is empty")
        if len(text) > MAX_LENGTH:
            raise self.error(f"it is {len(text)} characters long; at most {MAX_LENGTH} are read")
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError as exc:  # also "too many nested parentheses"
            raise self.error(f"it is not valid syntax ({exc.msg})") from None
        except (ValueError, RecursionError, MemoryError) as exc:  # null bytes, parser limits
            raise self.error(f"it cannot be parsed ({type(exc).__name__})") from None
        try:
            expr = self.visit(tree.body, 0)
        except RecursionError:
            raise self.error(f"it is nested more than {MAX_DEPTH} levels deep") from None
        if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise self.error(f"it is infinite or undefined ({expr}), e.g. a division by zero")
        return expr

    def visit(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.error(f"it is nested more than {MAX_DEPTH} levels deep")
        if isinstance(node, ast.BinOp):
            return self.binary_chain(node, depth)
        if isinstance(node, ast.Constant):
            return self.constant(node.value)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.visit(node.operand, depth + 1)
            if isinstance(node.op, ast.UAdd):
                return +self.visit(node.operand, depth + 1)
            raise self.error(_REFUSED_OPERATORS[type(node.op)])
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        words = _NODE_WORDS.get(type(node), f"{type(node).__name__} syntax")
        raise self.error(f"not allowed: {words}")

    def binary_chain(self, node: ast.BinOp, depth: int) -> sp.Expr:
        # a + b + c + ... nests to the left; walk that spine in a loop, so that a long sum is
        # neither "too deep" nor a Python recursion per term.
        spine: list[ast.BinOp] = []
        left: ast.AST = node
        while isinstance(left, ast.BinOp):
            spine.append(left)
            left = left.left
        value = self.visit(left, depth + 1)
        terms: list[sp.Expr] = []  # a run of + and -, summed at once: Add is canonical
        for op_node in reversed(spine):
            op = type(op_node.op)
            if op not in _BINARY:
                raise self.error(_REFUSED_OPERATORS[op])
            right = self.visit(op_node.right, depth + 1)
            if op in (ast.Add, ast.Sub):
                terms = terms or [value]
                terms.append(right if op is ast.Add else -right)
                continue
            if terms:
                value, terms = sp.Add(*terms), []
            if op is ast.Pow:
                self.check_power(value, right)
            value = _BINARY[op](value, right)
        return sp.Add(*terms) if terms else value

    def constant(self, value: object) -> sp.Expr:
        # bool is an int subclass: True + 1 must not read as 2.
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            what = f"{value!r} is"
            if isinstance(value, (str, bytes)):
                what = "strings are"
            elif isinstance(value, complex):
                what = "complex numbers are"
            raise self.error(f"{what} not allowed; only real numbers are")
        if isinstance(value, int):
            return sp.Integer(value)
        number = sp.Float(value)
        if not number.is_finite:  # 1e400 reads as inf
            raise self.error("a number in it overflows to infinity")
        return number

    def name(self, name: str) -> sp.Expr:
        if name in self.names:
            return self.names[name]
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in self.functions:
            raise self.error(f"{name!r} is a function; call it, e.g. {name}(x)")
        raise self.error(f"names that are not declared: {name}", UndeclaredNameError)

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.error("only functions called by plain name, like sin(x), are allowed")
        fname = node.func.id
        if fname in self.names:
            raise self.error(
                f"{fname!r} is a declared quantity, not a function; write {fname}*(...) for a "
                "product"
            )
        if fname not in self.functions:
            raise self.error(f"{fname!r} is not an allowed function")
        if node.keywords:
            raise self.error(f"keyword arguments are not allowed (in the call of {fname})")
        allowed = self.functions[fname]
        n = len(node.args)
        if n < allowed.min_args or (allowed.max_args is not None and n > allowed.max_args):
            plural = "" if allowed.arity() == "1" else "s"
            raise self.error(f"{fname} takes {allowed.arity()} argument{plural}, got {n}")
        args = [self.visit(arg, depth + 1) for arg in node.args]
        try:
            return allowed.function(*args)
        except (TypeError, ValueError, ArithmeticError) as exc:
            raise self.error(f"{fname} cannot take these arguments ({exc})") from None

    def check_power(self, base: sp.Expr, exponent: sp.Expr) -> None:
        if not (base.is_Rational and exponent.is_Rational) or base in (0, 1, -1):
            return
        p, q = sp.fraction(base)
        bits = abs(float(exponent)) * max(int(p).bit_length(), int(q).bit_length())
        if bits > _MAX_EXACT_BITS:
            raise self.error(
                f"{base}**{exponent} is too large to compute exactly; write a float, "
                f"e.g. {float(base)}**{exponent}"
            )
