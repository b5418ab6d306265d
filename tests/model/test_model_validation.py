"""Bad input gets a clear error: one test per case the foundation issue lists, and more."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from symdyn import (
    Input,
    Model,
    ModelError,
    NonFiniteError,
    OperatingPoint,
    Parameter,
    ParameterError,
    RigidBody,
    ShapeError,
    State,
    UndeclaredSymbolError,
    UnknownModelError,
    inertia_tensor,
    linearize,
    linearize_symbolic,
    load_model,
    rigid_body_6dof,
)

x, v, u, m, a = sp.symbols("x v u m a")


def small_model(**changes) -> Model:
    spec = dict(
        name="di",
        states=[State("x", "m"), State("v", "m/s")],
        inputs=[Input("u", "N")],
        params=[Parameter("m", 2.0, "kg", positive=True)],
        f=[v, u / m],
    )
    spec.update(changes)
    return Model(**spec)


def test_unknown_model_lists_the_valid_names():
    with pytest.raises(UnknownModelError) as info:
        load_model("hexacopter")
    message = str(info.value)
    for name in ("bicycle", "double_integrator", "point_mass_spacecraft", "quadrotor"):
        assert name in message
    with pytest.raises(UnknownModelError, match="no_such_file.py"):
        load_model("no_such_file.py")


def test_unknown_build_option_lists_the_options():
    with pytest.raises(ModelError, match="layout, tilt, attitude, max_thrust"):
        load_model("quadrotor", rotors=6)
    with pytest.raises(ValueError, match="'plus' or 'x'"):
        load_model("quadrotor", layout="hexa")


@pytest.mark.parametrize(
    ("x_value", "u_value", "match"),
    [
        ([0.0], [1.0], "2 states"),
        ([0.0, 0.0, 0.0], [1.0], "2 states"),
        ([[0.0, 0.0]], [1.0], "2 states"),
        ([0.0, 0.0], [1.0, 2.0], "1 inputs"),
        ({"x": 0.0}, [1.0], "missing \\['v'\\]"),
        ({"x": 0.0, "v": 0.0, "w": 1.0}, [1.0], "unknown \\['w'\\]"),
        ([0.0, "fast"], [1.0], "not numeric"),
    ],
)
def test_wrong_state_or_input_shapes(x_value, u_value, match):
    with pytest.raises(ShapeError, match=match):
        small_model().evaluate(x_value, u_value)


def test_missing_input_vector():
    with pytest.raises(ShapeError, match="give u"):
        small_model().evaluate([0.0, 0.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_state_or_input(bad):
    with pytest.raises(NonFiniteError, match="v="):
        small_model().evaluate([0.0, bad], [1.0])
    with pytest.raises(NonFiniteError, match="u="):
        small_model().evaluate([0.0, 0.0], [bad])


@pytest.mark.parametrize("bad", ["heavy", None, 1 + 2j, True, [1.0], sp.Symbol("q")])
def test_non_numeric_parameter(bad):
    with pytest.raises(ParameterError, match="'m' must be a real number"):
        small_model().param_values({"m": bad})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_parameter(bad):
    with pytest.raises(ParameterError, match="finite"):
        small_model().evaluate([0.0, 0.0], [1.0], params={"m": bad})
    with pytest.raises(ModelError, match="not finite"):
        Parameter("m", bad)


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_mass(bad):
    with pytest.raises(ParameterError, match="'m' .* must be positive"):
        small_model().param_values({"m": bad})
    with pytest.raises(ParameterError, match="must be positive"):
        load_model("quadrotor").evaluate(np.zeros(12), np.ones(4), params={"m": bad})
    with pytest.raises(ModelError, match="must be positive"):
        Parameter("m", bad, positive=True)


def test_unknown_parameter_name():
    with pytest.raises(ParameterError, match="no parameter 'mass'; parameters are m"):
        small_model().param_values({"mass": 1.0})


def full_inertia_model() -> Model:
    names = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
    defaults = (0.02, 0.03, 0.04, 0.001, -0.002, 0.0015)
    params = [Parameter("m", 1.0, positive=True)] + [
        Parameter(n, d) for n, d in zip(names, defaults)
    ]
    body = RigidBody(sp.Symbol("m"), inertia_tensor(*(sp.Symbol(n) for n in names)))
    eom = rigid_body_6dof(body, [])
    return Model("tumbler", eom.states, eom.inputs, params, eom.f,
                 constraints=eom.constraints, singularities=eom.singularities)  # fmt: skip


def test_inertia_not_positive_definite():
    model = full_inertia_model()
    model.param_values()  # the defaults are physical
    with pytest.raises(ParameterError, match="inertia tensor must be positive definite"):
        model.param_values({"Ixy": 0.05})  # positive diagonal, indefinite matrix
    with pytest.raises(ParameterError, match="'Ix' .* must be positive"):
        load_model("quadrotor").with_defaults(Ix=0.0)


def test_inertia_violating_triangle_inequality():
    with pytest.raises(ParameterError, match="triangle inequality"):
        load_model("quadrotor").param_values({"Iz": 0.05})
    # the flat-plate limit Ix + Iy = Iz (the default quadrotor) is physical
    load_model("quadrotor").param_values({"Ix": 0.011, "Iy": 0.009})


def test_negative_drag_coefficient():
    with pytest.raises(ParameterError, match="drag coefficient D"):
        load_model("quadrotor").param_values({"D": -0.1})


def test_undeclared_free_symbol():
    with pytest.raises(UndeclaredSymbolError, match="not declared: a"):
        small_model(f=[v, u / m + a])


def test_undefined_function_of_time():
    t = sp.Symbol("t")
    with pytest.raises(UndeclaredSymbolError, match="undefined functions"):
        small_model(f=[v, sp.Function("w")(t)])


def test_dynamicsymbols_get_the_path_to_a_model():
    # a user of sympy.physics.mechanics writes q(t) and q'(t): the message says what to do,
    # and the substitution it gives builds the model
    from sympy.physics.mechanics import dynamicsymbols

    t = sp.Symbol("t")
    q, w = dynamicsymbols("x v")
    f = [q.diff(t), u / m - q]
    with pytest.raises(UndeclaredSymbolError, match="dynamicsymbols are not states") as info:
        small_model(f=f)
    assert "x(t)" in str(info.value) and ".subs(" in str(info.value)
    model = small_model(f=[e.subs({q.diff(t): w}).subs({q: x, w: v}) for e in f])
    assert list(model.f) == [v, u / m - x]


def test_explicit_time_dependence_is_allowed():
    t = sp.Symbol("t")
    model = small_model(f=[v, sp.sin(t) / m])
    assert model.evaluate([0.0, 0.0], [0.0], t=math.pi / 2)[1] == pytest.approx(0.5)


@pytest.mark.parametrize("entry", [sp.zoo, sp.nan, sp.oo])
def test_infinite_entries(entry):
    with pytest.raises(ModelError, match="infinity or NaN"):
        small_model(f=[v, entry])


def test_wrong_f_length():
    with pytest.raises(ShapeError, match="one entry per state"):
        small_model(f=[v])


@pytest.mark.parametrize("name", ["f_x+", "2x", "lambda", "t", ""])
def test_invalid_names(name):
    with pytest.raises(ModelError):
        State(name)


def test_duplicate_names():
    with pytest.raises(ModelError, match="declared twice"):
        small_model(inputs=[Input("v")], f=[v, v / m])


def test_operating_point_must_name_every_state_and_input():
    with pytest.raises(ModelError, match="missing \\['v'\\]"):
        small_model(operating_points=[OperatingPoint("rest", {"x": 0}, {"u": 0})])
    with pytest.raises(UndeclaredSymbolError, match="not declared: a"):
        small_model(operating_points=[OperatingPoint("rest", {"x": a, "v": 0}, {"u": 0})])
    with pytest.raises(ModelError, match="no operating point 'hover'; it has: rest"):
        load_model("double_integrator").operating_point("hover")


def test_names_colliding_with_sympy_builtins_are_ordinary_symbols():
    """I, E, S, N, O, Q, gamma, beta, zeta would parse as sympy objects with plain sympify."""
    names = ["I", "E", "S", "N", "O", "Q", "gamma", "beta", "zeta"]
    syms = [sp.Symbol(n) for n in names]
    model = Model(
        "clash",
        [State("x")],
        [Input("u")],
        [Parameter(n, float(i + 2)) for i, n in enumerate(names)],
        [sp.Add(*syms) * sp.Symbol("x") + sp.Symbol("u")],
    )
    expected = sum(range(2, 2 + len(names)))
    assert model.evaluate([1.0], [0.5])[0] == pytest.approx(expected + 0.5)
    parsed = model.parse("I*E + gamma")
    assert parsed == syms[0] * syms[1] + syms[6]
    assert not parsed.has(sp.I) and not parsed.has(sp.E)
    with pytest.raises(UndeclaredSymbolError, match="not declared: w"):
        model.parse("w + I")


def test_symbols_with_assumptions_are_the_declared_quantities():
    """sp.Symbol("m", positive=True) is another sympy symbol than the declaration's plain m;
    the model maps it to the declared one by name, everywhere. References: the closed forms
    f = [v, u/m - k x], A = [[0, 1], [-k, 0]], B = [0, 1/m] (a mass on a spring)."""
    m_pos, k_pos = sp.symbols("m k", positive=True)
    x_real, u_real = sp.Symbol("x", real=True), sp.Symbol("u", real=True)
    model = small_model(
        inputs=[Input("u", "N", upper=10 * m_pos)],
        params=[Parameter("m", 2.0, positive=True), Parameter("k", 3.0)],
        f=[v, u_real / m_pos - k_pos * x_real],
        operating_points=[OperatingPoint("rest", {"x": 0, "v": 0}, {"u": 0 * m_pos})],
    )
    assert model.f.free_symbols == {model.symbol(n) for n in ("v", "u", "m", "k", "x")}
    assert model.evaluate([1.0, 0.0], [4.0])[1] == pytest.approx(4.0 / 2.0 - 3.0)
    assert model.evaluate([1.0, 0.0], [4.0], {"m": 4.0})[1] == pytest.approx(1.0 - 3.0)
    assert model.input_bounds({"m": 4.0})[1][0] == 40.0
    lin = linearize(model, "rest", params={"m": 4.0})
    np.testing.assert_array_equal(lin.A, [[0.0, 1.0], [-3.0, 0.0]])
    np.testing.assert_array_equal(lin.B, [[0.0], [0.25]])
    exact = linearize_symbolic(model, "rest")
    assert exact.B == sp.Matrix([0, 1 / model.symbol("m")])
    assert exact.A == sp.Matrix([[0, 1], [-model.symbol("k"), 0]])


def test_a_name_with_contradictory_assumptions_is_refused_saying_what_differs():
    m_pos, m_neg = sp.Symbol("m", positive=True), sp.Symbol("m", negative=True)
    with pytest.raises(ModelError, match="'m'") as info:
        small_model(f=[v, u / m_pos + u / m_neg])
    message = str(info.value)
    assert "positive=True" in message and "negative=True" in message
    assert "Allowed here" not in message


def test_undeclared_and_misplaced_symbols_are_never_allowed_and_missing_at_once():
    """A name is either undeclared or declared but not allowed where it is used: the message
    says which, and never lists a name both as missing and as allowed."""
    a_pos = sp.Symbol("a", positive=True)
    with pytest.raises(UndeclaredSymbolError, match="not declared: a") as info:
        small_model(f=[v, u / m + a_pos])
    assert "a," not in str(info.value).split("Allowed here:")[1]
    with pytest.raises(UndeclaredSymbolError) as info:
        small_model(inputs=[Input("u", upper=sp.Symbol("x", real=True))])
    message = str(info.value)
    assert "x (a state)" in message and "not declared" not in message
    assert "x" not in message.split("Allowed here:")[1].split(".")[0]


@pytest.mark.parametrize("bound", ["10", "print('x')", True, [1.0]])
def test_input_bounds_must_be_numbers_or_expressions(bound):
    with pytest.raises(ModelError, match="a bound must be a number"):
        Input("u", upper=bound)


@pytest.mark.parametrize("max_thrust", [0.0, -1.0])
def test_upper_bound_below_lower_bound(max_thrust):
    # the thruster refuses it when it is made (symdyn.physics.actuators), before the model
    with pytest.raises(ModelError, match="max_thrust must be a positive number"):
        load_model("point_mass_spacecraft", max_thrust=max_thrust)


def test_declared_name_shadowing_a_sympy_constant_used_in_the_model():
    with pytest.raises(ModelError, match="pi names both a declared quantity"):
        small_model(
            inputs=[Input("u", lower=-sp.pi / 2)],
            params=[Parameter("m", 2.0, positive=True), Parameter("pi", 3.0)],
        )


@pytest.mark.parametrize("tilt", [5, (0, math.nan), (0, "x"), (True, 0), [(0, 0)] * 3])
def test_bad_rotor_tilt(tilt):
    with pytest.raises(ValueError, match="tilt"):
        load_model("quadrotor", tilt=tilt)


def test_rotor_tilt_accepts_numpy_numbers():
    model = load_model("quadrotor", tilt=(np.float64(0.0), np.int64(0)))
    assert model.operating_point("hover").u["T1"] == model.symbol("m") * model.symbol("g") / 4
