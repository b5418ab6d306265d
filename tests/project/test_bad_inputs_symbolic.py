"""Bad inputs through every symbolic and linear route (issue 13, item 1, part one).

One table per kind of bad input (a time step, a time, a state vector, a singular point, an
overflowing exponential, a complex model), each run through every route that takes it:
``Model.evaluate``, ``linearize``, ``linearize_symbolic``, ``discretize``,
``discretize_symbolic``, ``Discretization.evaluate``, ``expm_numeric``, ``lti_response`` and
``trim``. Each case asserts the error's type and that the message names the argument (or the
point and the entries); the CLI's ``linearize``, ``discretize`` and ``pipeline`` must turn the
same inputs into a usage error (exit 2) without a traceback.

The guards live in the shared checks (``symdyn.checks``, ``symdyn.linear.matrix_checks``) and
the model's point guards (``symdyn.model.point_guards``), so one table covers every route.
"""

from __future__ import annotations

import math
import re
import textwrap
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from symdyn import Input, Model, OperatingPoint, Parameter, State, load_model
from symdyn.cli import main
from symdyn.errors import (
    GimbalLockError,
    ModelError,
    NonFiniteError,
    NonFiniteTimeStepError,
    ParameterError,
    ShapeError,
    TimeStepError,
    UnknownMethodError,
)
from symdyn.linear.discretize import discretize, discretize_symbolic
from symdyn.linear.expm import expm_numeric
from symdyn.linear.linearize import linearize, linearize_symbolic
from symdyn.linear.lti import lti_response
from symdyn.linear.trim import trim

NAN, INF = math.nan, math.inf
X, V, U, T = sp.symbols("x v u t")
A_DI = [[0.0, 1.0], [0.0, 0.0]]  # the double integrator, unit mass
B_DI = [[0.0], [1.0]]
DT = sp.Symbol("dt", positive=True)
#: Ad(dt), Bd(dt) of the double integrator in closed form: evaluated at each bad dt below.
EXACT = discretize_symbolic(sp.Matrix(A_DI), sp.Matrix(B_DI), DT)

DI = load_model("double_integrator")
QUAD = load_model("quadrotor")
#: f = 1/x + u: singular at x = 0 (no singularity declared: the non-finite check finds it).
INV = Model("inv", [State("x")], [Input("u")], [], [1 / X + U])
#: f = sqrt(x) + u: finite at x = 0, its derivative is not; nan for x < 0.
ROOT = Model("root", [State("x")], [Input("u")], [], [sp.sqrt(X) + U])


@pytest.fixture(autouse=True)
def _quiet() -> Any:
    # the non-equilibrium warnings of linearising at arbitrary points are not under test
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


# ------------------------------------------------------------------------------ time steps
DT_ROUTES: dict[str, Callable[[Any], Any]] = {
    "discretize": lambda dt: discretize(A_DI, B_DI, dt),
    "discretize_symbolic": lambda dt: discretize_symbolic(sp.Matrix(A_DI), sp.Matrix(B_DI), dt),
    "Discretization.evaluate": lambda dt: EXACT.evaluate({"dt": dt}),
}
#: (dt, error): dt = 0 would give Ad = I and dt < 0 the backwards map; every route refuses.
BAD_DT = [
    (0, TimeStepError),
    (-1, TimeStepError),
    (NAN, NonFiniteTimeStepError),
    (INF, NonFiniteTimeStepError),
    ("0.1", TimeStepError),
    (True, TimeStepError),
]


@pytest.mark.parametrize("route", DT_ROUTES)
@pytest.mark.parametrize(("dt", "error"), BAD_DT, ids=repr)
def test_a_bad_time_step_is_refused_on_every_route(route: str, dt: Any, error: type) -> None:
    with pytest.raises(error, match=r"\bdt\b"):
        DT_ROUTES[route](dt)


@pytest.mark.parametrize("route", DT_ROUTES)
def test_a_good_time_step_gives_the_same_matrices_on_every_route(route: str) -> None:
    """The guard changes nothing for a valid dt: Ad = [[1, dt], [0, 1]], Bd = [dt^2/2, dt]."""
    d = DT_ROUTES[route](sp.Rational(1, 10) if route == "discretize_symbolic" else 0.1)
    Ad, Bd = np.array(d.Ad, dtype=float), np.array(d.Bd, dtype=float)
    # closed form; 1e-15: the numeric route's expm is exact to rounding here
    np.testing.assert_allclose(Ad, [[1.0, 0.1], [0.0, 1.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Bd, [[0.005], [0.1]], rtol=0, atol=1e-15)


def test_a_symbolic_time_step_known_to_be_negative_is_refused() -> None:
    with pytest.raises(TimeStepError, match="dt must be positive"):
        discretize_symbolic(sp.Matrix(A_DI), sp.Matrix(B_DI), sp.Symbol("h", negative=True))


def test_a_composite_symbolic_time_step_is_checked_at_its_value() -> None:
    h = sp.Symbol("h", positive=True)
    d = discretize_symbolic(sp.Matrix(A_DI), sp.Matrix(B_DI), 2 * h)
    assert d.evaluate({"h": 0.05}).dt == pytest.approx(0.1, rel=1e-15)  # 2 * 0.05, rounding
    with pytest.raises(TimeStepError, match=r"time step 2\*h .* got -2\.0"):
        d.evaluate({"h": -1})


# ------------------------------------------------------------------------------------ times
T_ROUTES: dict[str, Callable[[Any], Any]] = {
    "Model.evaluate": lambda t: DI.evaluate([0.0, 0.0], [0.0], t=t),
    "linearize": lambda t: linearize(DI, "rest", t=t),
    "linearize_symbolic": lambda t: linearize_symbolic(DI, "rest", t=t),
    "expm_numeric": lambda t: expm_numeric(A_DI, t),
    "lti_response": lambda t: lti_response(sp.Matrix(A_DI), sp.Matrix(B_DI), [0, 0], 1, t),
}
BAD_T = [(NAN, NonFiniteError), (INF, NonFiniteError), ("0.1", ShapeError), (True, ShapeError)]


@pytest.mark.parametrize("route", T_ROUTES)
@pytest.mark.parametrize(("t", "error"), BAD_T, ids=repr)
def test_a_bad_time_is_refused_on_every_route(route: str, t: Any, error: type) -> None:
    with pytest.raises(error, match=r"\bt\b"):
        T_ROUTES[route](t)


@pytest.mark.parametrize("route", ["Model.evaluate", "linearize", "expm_numeric"])
def test_a_negative_time_is_a_time_not_an_error(route: str) -> None:
    """Unlike a time step, a time may be negative: e^{-A} is the inverse of e^{A}."""
    T_ROUTES[route](-1.0)


@pytest.mark.parametrize("t", [0, -1])
def test_lti_response_takes_the_time_symbol_not_a_number(t: int) -> None:
    with pytest.raises(ShapeError, match="t must be a sympy Symbol"):
        T_ROUTES["lti_response"](t)


# ----------------------------------------------------------------------------------- states
X_ROUTES: dict[str, Callable[[Any], Any]] = {
    "Model.evaluate": lambda x: DI.evaluate(x, [0.0]),
    "linearize": lambda x: linearize(DI, x=x, u=[0.0]),
    "linearize_symbolic": lambda x: linearize_symbolic(DI, x=x, u=[0]),
    "trim": lambda x: trim(DI, x=x),
}
BAD_X = [
    ("nan", [NAN, 0.0], NonFiniteError, r"\bx\b.*nan"),
    ("inf", [INF, 0.0], NonFiniteError, r"\bx\b.*inf"),
    ("too long", [1.0, 2.0, 3.0], ShapeError, "2 states"),
]


@pytest.mark.parametrize("route", X_ROUTES)
@pytest.mark.parametrize(("x", "error", "words"), [c[1:] for c in BAD_X], ids=[c[0] for c in BAD_X])
def test_a_bad_state_is_refused_on_every_route(route: str, x: Any, error: type, words: str) -> None:
    with pytest.raises(error, match=words):
        X_ROUTES[route](x)


@pytest.mark.parametrize("route", X_ROUTES)
def test_an_unknown_state_name_is_refused_and_named(route: str) -> None:
    # Model.evaluate's mapping check is a ShapeError ("must name exactly"), the point
    # resolution of the others a ModelError with a suggestion: both are ValueErrors
    with pytest.raises((ShapeError, ModelError), match="foo"):
        X_ROUTES[route]({"foo": 1.0, "v": 0.0})


def test_unknown_names_and_methods_elsewhere() -> None:
    with pytest.raises(ModelError, match="no state 'foo'"):
        trim(DI, free_states=["foo"])
    with pytest.raises(ModelError, match="no operating point 'rst'.*'rest'"):
        linearize(DI, "rst")
    with pytest.raises(ParameterError, match="no parameter 'mm'.*'m'"):
        linearize(DI, "rest", params={"mm": 1.0})
    with pytest.raises(UnknownMethodError, match="unknown trim method 'foo'"):
        trim(DI, method="foo")  # type: ignore[arg-type]


# ------------------------------------------------------------------------- singular points
def _evaluate_at(model: Model, at: str | None, x: dict[str, Any]) -> Any:
    x0, u0 = model.operating_point_values(at) if at else (np.zeros(model.n_states), [0.0])
    state = dict(zip(model.state_names, x0.tolist())) | {k: float(v) for k, v in x.items()}
    return model.evaluate(state, u0)


#: route(model, operating point or None, state values overriding it)
POINT_ROUTES: dict[str, Callable[[Model, str | None, dict[str, Any]], Any]] = {
    "Model.evaluate": _evaluate_at,
    "linearize": lambda m, at, x: linearize(m, at, x=x, u=None if at else [0.0]),
    "linearize_symbolic": lambda m, at, x: linearize_symbolic(m, at, x=x, u=None if at else [0]),
    "trim": lambda m, at, x: trim(m, x=x),
}


@pytest.mark.parametrize("route", POINT_ROUTES)
@pytest.mark.parametrize("theta", [sp.pi / 2, np.pi / 2], ids=["exact", "float"])
def test_gimbal_lock_is_the_declared_error_on_every_route(route: str, theta: Any) -> None:
    """The quadrotor's 3-2-1 Euler rates divide by cos(theta): its declared guard fires,
    never a matrix of zoo (symbolic) or 1e16 (numeric)."""
    x = {"theta": theta if route in ("linearize_symbolic", "trim") else float(theta)}
    with pytest.raises(GimbalLockError, match=r"gimbal lock.*theta"):
        POINT_ROUTES[route](QUAD, "hover", x)


@pytest.mark.parametrize("route", POINT_ROUTES)
def test_one_over_x_at_zero_names_the_point_and_the_entries(route: str) -> None:
    with pytest.raises(
        NonFiniteError, match=r"model 'inv'.*not finite at .*x = 0.*(d\(x\)/dt|f0\[x\]) = "
    ):
        POINT_ROUTES[route](INV, None, {"x": 0})


def test_the_entries_named_are_those_that_are_not_finite() -> None:
    with pytest.raises(NonFiniteError) as numeric:
        linearize(INV, x=[0.0], u=[0.0])
    assert "f0[x] = inf" in str(numeric.value) and "A[x, x] = -inf" in str(numeric.value)
    assert "B[x, u]" not in str(numeric.value)  # B = 1 is finite
    with pytest.raises(NonFiniteError) as exact:
        linearize_symbolic(INV, x=[0], u=[0])
    assert "f0[x] = zoo" in str(exact.value) and "A[x, x] = zoo" in str(exact.value)
    # sqrt(x): f is finite at 0, its derivative 1/(2 sqrt(x)) is not
    with pytest.raises(NonFiniteError, match=r"A\[x, x\] = inf") as root:
        linearize(ROOT, x=[0.0], u=[0.0])
    assert "f0[x]" not in str(root.value)
    with pytest.raises(NonFiniteError, match=r"x = -1 .*d\(x\)/dt = nan"):
        ROOT.evaluate([-1.0], [0.0])


def test_the_general_symbolic_point_is_not_a_singular_point() -> None:
    """Without a point the Jacobians stay symbolic (1/x is fine): nothing to refuse."""
    lin = linearize_symbolic(INV)
    assert lin.A[0, 0] == -1 / X**2


def test_a_singular_exact_discretisation_names_the_values_and_entries() -> None:
    a = sp.Symbol("a")
    d = discretize_symbolic(sp.Matrix([[a]]), sp.Matrix([1]), DT)  # Bd = (e^{a dt} - 1)/a
    with pytest.raises(NonFiniteError, match=r"exact Bd is not finite at a = 0, dt = 0.1.*Bd\["):
        d.evaluate({"a": 0.0, "dt": 0.1})
    with pytest.raises(NonFiniteError, match="value of a must be a finite real number"):
        d.evaluate({"a": NAN, "dt": 0.1})
    with pytest.raises(ParameterError, match="value of a must be a finite real number"):
        d.evaluate({"a": "1", "dt": 0.1})


# ---------------------------------------------------------------------------- overflow
OVERFLOW_ROUTES: dict[str, Callable[[], Any]] = {
    "expm_numeric": lambda: expm_numeric([[1000.0]]),
    "discretize zoh": lambda: discretize([[1000.0]], [[1.0]], 1.0),
    "discretize foh": lambda: discretize([[1000.0]], [[1.0]], 1.0, "foh"),
    "discretize euler": lambda: discretize([[1e308]], [[1.0]], 10.0, "euler"),
}


@pytest.mark.parametrize("route", OVERFLOW_ROUTES)
def test_an_overflowing_exponential_is_an_error_saying_what_to_do(route: str) -> None:
    step = "t" if route == "expm_numeric" else "dt"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's overflow warnings are replaced, not added to
        with pytest.raises(
            NonFiniteError, match=rf"overflows.*\|\|A {step}\|\| = .*smaller {step}"
        ):
            OVERFLOW_ROUTES[route]()


def test_the_overflow_message_gives_the_norm() -> None:
    with pytest.raises(NonFiniteError, match=r"\|\|A t\|\| = 1000,"):
        expm_numeric([[1000.0]])
    # just inside the float range it is a number: e^700 ~ 1.01e304 (closed form)
    assert expm_numeric([[700.0]])[0, 0] == pytest.approx(math.exp(700.0), rel=1e-12)


# ------------------------------------------------------------------------- complex models
COMPLEX = [
    ("I x", sp.I * X),
    ("exp(I x)", sp.exp(sp.I * X)),
    ("complex float", (1 + 2j) * X),
    ("log(-1)", sp.log(-1) * X),
    ("sqrt(-1 - x^2)", sp.sqrt(-1 - X**2)),
    ("x + log(-m), m > 0", X + sp.log(-sp.Symbol("m"))),
]


@pytest.mark.parametrize("rate", [c[1] for c in COMPLEX], ids=[c[0] for c in COMPLEX])
def test_a_complex_model_is_refused_at_declaration_naming_the_equation(rate: sp.Expr) -> None:
    with pytest.raises(ModelError, match=r"model 'c': f row 'v' \(d\(v\)/dt = .*complex-valued"):
        Model("c", [State("x"), State("v")], [], [Parameter("m", 1.0, positive=True)], [V, rate])


def test_complex_values_elsewhere_in_a_model_are_refused() -> None:
    with pytest.raises(ModelError, match="operating point p.x is complex-valued"):
        Model(
            "c", [State("x")], [], [], [-X], operating_points=[OperatingPoint("p", {"x": sp.I}, {})]
        )
    with pytest.raises(ModelError, match="complex-valued"):
        DI.parse("sqrt(-1)")


def test_real_models_that_merely_could_be_complex_are_accepted() -> None:
    """sqrt(x) is real for x >= 0: only a row non-real for every real value is refused."""
    assert ROOT.n_states == 1
    for name in ("bicycle", "double_integrator", "mars_entry", "point_mass_spacecraft"):
        load_model(name)


# ------------------------------------------------------------------------------------ CLI
def _write(tmp_path: Path, name: str, body: str) -> str:
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return str(path)


INV_FILE = """\
    import sympy as sp
    from symdyn import Input, Model, OperatingPoint, State

    def build():
        x, u = sp.symbols("x u")
        return Model("inv", [State("x")], [Input("u")], [], [1 / x + u],
                     operating_points=[OperatingPoint("zero", {"x": 0}, {"u": 0})])
"""
FAST_FILE = """\
    import sympy as sp
    from symdyn import Input, Model, Parameter, State

    def build():
        x, u, a = sp.symbols("x u a")
        return Model("fast", [State("x")], [Input("u")], [Parameter("a", 1000.0)], [a * x + u])
"""


def _cli(*args: str) -> Any:
    result = CliRunner().invoke(main, list(args))
    text = result.output + (result.stderr if result.stderr_bytes is not None else "")
    assert "Traceback" not in text, text
    assert not isinstance(result.exception, Exception) or isinstance(
        result.exception, SystemExit
    ), repr(result.exception)
    return result, text


@pytest.mark.parametrize(
    ("command", "words"),
    [
        (["linearize", "{inv}", "--x0", "x=0"], r"not finite at x = 0.*f0\[x\] = inf"),
        (["linearize", "{inv}", "--x0", "x=0", "--symbolic"], r"not finite at x = 0.*zoo"),
        (["linearize", "quadrotor", "--at", "hover", "--x0", f"theta={np.pi / 2!r}"],
         "gimbal lock"),
        (["discretize", "{inv}", "--x0", "x=0", "--dt", "0.1"], "not finite at x = 0"),
        (["discretize", "{fast}", "--dt", "1"], r"overflows.*smaller dt"),
        (["discretize", "double_integrator", "--dt", "0"], r"--dt.*> 0, got 0"),
        (["discretize", "double_integrator", "--dt", "-1"], r"--dt.*> 0, got -1"),
        (["discretize", "double_integrator", "--dt", "nan"], r"--dt.*got nan"),
        (["discretize", "double_integrator", "--dt", "inf"], r"--dt.*got inf"),
        (["pipeline", "{inv}"], r"not finite at x = 0"),
    ],
    ids=["1/x", "1/x symbolic", "gimbal lock", "discretize 1/x", "overflow", "dt 0", "dt -1",
         "dt nan", "dt inf", "pipeline 1/x"],
)  # fmt: skip
def test_the_cli_refuses_with_exit_2_and_no_traceback(
    tmp_path: Path, command: list[str], words: str
) -> None:
    files = {"inv": _write(tmp_path, "inv", INV_FILE), "fast": _write(tmp_path, "fast", FAST_FILE)}
    args = [a.format(**files) for a in command]
    if args[0] == "pipeline":
        args += ["--out", str(tmp_path / "out")]
    result, text = _cli(*args)
    assert result.exit_code == 2, text
    assert re.search(words, " ".join(text.split())), text  # click wraps: compare it flat
