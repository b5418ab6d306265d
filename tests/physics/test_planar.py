"""The planar (3-DOF) rigid body, rigid_body_3dof.

References: Newton's second law in closed form (a constant body-x force at a fixed heading:
x'' = F cos(theta) / m, y'' = F sin(theta) / m, so x(t) = F cos(theta) t^2 / (2 m)); a pure
couple (theta'' = M / I); the 6-DOF rigid body restricted to the plane (phi = theta = 0, z
fixed, p = q = 0), symbolically; a lander's hover by hand (each of two thrusters carries m g / 2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn import (
    Gravity,
    LinearDrag,
    Model,
    ModelError,
    Parameter,
    ParameterError,
    RigidBody,
    Thruster,
    rigid_body_3dof,
    rigid_body_6dof,
    simulate,
    trim,
)

m, inertia, l, g, D, a = sp.symbols("m I l g D a", positive=True)


def rows(eom):
    return dict(zip((s.name for s in eom.states), eom.f))


def test_a_body_x_force_at_a_fixed_heading_accelerates_along_the_heading():
    eom = rigid_body_3dof(m, inertia, [Thruster("F", (1, 0, 0))])
    F, theta, omega = sp.symbols("F theta omega")
    f = rows(eom)
    assert f["vx"] == F * sp.cos(theta) / m and f["vy"] == F * sp.sin(theta) / m
    assert f["omega"] == 0 and f["theta"] == omega  # a force through the centre: no moment
    assert [s.name for s in eom.states] == ["x", "y", "theta", "vx", "vy", "omega"]
    assert [s.unit for s in eom.states] == ["m", "m", "rad", "m/s", "m/s", "rad/s"]
    model = Model.from_eom("glider", eom, [Parameter("m", 2.0), Parameter("I", 0.5)])
    heading, force, t_final = 0.3, 4.0, 1.0
    run = simulate(model, {"theta": heading}, {"F": force}, t_final=t_final, dt=0.1)
    # rk4 integrates this quadratic in t exactly, up to round-off
    expected = force / 2.0 * t_final**2 / 2
    along = [expected * math.cos(heading), expected * math.sin(heading)]
    np.testing.assert_allclose(run.x_final[:2], along, rtol=1e-12)
    assert run.x_final[2] == heading


def test_a_pure_couple_turns_the_body_without_moving_it():
    """Two thrusters at x = +-l pushing along +y and -y: force F - F = 0, moment 2 l F."""
    couple = [Thruster("Fa", (0, 1, 0), position=(l, 0, 0)),
              Thruster("Fb", (0, -1, 0), position=(-l, 0, 0))]  # fmt: skip
    f = rows(rigid_body_3dof(m, inertia, couple))
    Fa, Fb, F = sp.symbols("Fa Fb F")
    equal = {Fa: F, Fb: F}
    assert sp.simplify(f["omega"] - l * (Fa + Fb) / inertia) == 0
    assert sp.simplify(f["omega"].xreplace(equal) - 2 * l * F / inertia) == 0
    assert f["vx"].xreplace(equal) == 0 and f["vy"].xreplace(equal) == 0


def test_the_planar_body_is_the_6dof_body_restricted_to_the_plane():
    loads = [Thruster("T", (sp.cos(a), sp.sin(a), 0), position=(-l, 0, 0)),
             Gravity(g, direction=(0, -1, 0)), LinearDrag(D)]  # fmt: skip
    planar = rigid_body_3dof(m, inertia, loads)
    Ix, Iy = sp.symbols("Ix Iy", positive=True)
    full = rigid_body_6dof(RigidBody(m, sp.diag(Ix, Iy, inertia)), loads)
    s6 = {name: sp.Symbol(name) for name in ("z", "vz", "phi", "theta", "psi", "p", "q", "r")}
    plane = {s6[name]: sp.Integer(0) for name in ("z", "vz", "phi", "theta", "p", "q")}
    rename = {s6["psi"]: sp.Symbol("theta"), s6["r"]: sp.Symbol("omega")}
    f6 = {s.name: sp.sympify(e).xreplace(plane).xreplace(rename)
          for s, e in zip(full.states, full.f)}  # fmt: skip
    f3 = rows(planar)
    pairs = {"x": "x", "y": "y", "psi": "theta", "vx": "vx", "vy": "vy", "r": "omega"}
    for six, three in pairs.items():
        assert sp.simplify(f6[six] - f3[three]) == 0, (six, f6[six], f3[three])
    for still in ("z", "vz", "phi", "theta", "p", "q"):  # the plane is invariant
        assert sp.simplify(f6[still]) == 0, still
    assert [i.name for i in planar.inputs] == [i.name for i in full.inputs] == ["T"]


def test_a_planar_lander_hovers_on_two_thrusters():
    """Reference: by hand, vertical balance 2 T = m g, moments l T - l T = 0."""
    lander = [Thruster("T1", (0, 1, 0), position=(-l, 0, 0)),
              Thruster("T2", (0, 1, 0), position=(l, 0, 0)),
              Gravity(g, direction=(0, -1, 0))]  # fmt: skip
    eom = rigid_body_3dof(m, inertia, lander)
    params = [Parameter("m", 3.0, positive=True), Parameter("I", 0.4, positive=True),
              Parameter("l", 0.5, positive=True), Parameter("g", 1.62, positive=True)]  # fmt: skip
    model = Model.from_eom("lander", eom, params)
    result = trim(model)
    half = model.symbol("m") * model.symbol("g") / 2  # the model's own symbols
    assert result.expressions == {"T1": half, "T2": half}
    np.testing.assert_allclose(result.u0, 3.0 * 1.62 / 2, rtol=1e-15)
    assert symdyn.rigid_body_3dof is rigid_body_3dof


def test_bad_planar_bodies_are_refused():
    with pytest.raises(ModelError, match=r"out of the x-y plane \(force z = g\*m\)"):
        rigid_body_3dof(m, inertia, [Gravity(g)])  # NED gravity: along z, out of the plane
    with pytest.raises(ModelError, match="moment x"):
        rigid_body_3dof(m, inertia, [Thruster("T", (0, 1, 0), position=(0, 0, 1))])
    with pytest.raises(ModelError, match="6 entries"):
        rigid_body_3dof(m, inertia, [], state_names=("x", "y", "psi"))
    with pytest.raises(ParameterError, match="moment of inertia about z"):
        rigid_body_3dof(1.0, -0.5, [])
    with pytest.raises(ParameterError, match="mass"):
        rigid_body_3dof(0.0, 1.0, [])
    eom = rigid_body_3dof(m, inertia, [Thruster("F", (1, 0, 0))])
    model = Model.from_eom("glider", eom, [Parameter("m", 1.0), Parameter("I", 1.0)])
    with pytest.raises(ParameterError, match="moment of inertia about z"):
        model.bind({"I": -1.0})


def test_state_names_can_be_chosen():
    eom = rigid_body_3dof(m, inertia, [Thruster("F", (1, 0, 0))],
                          state_names=("n", "e", "psi", "vn", "ve", "r"))  # fmt: skip
    f = rows(eom)
    assert f["psi"] == sp.Symbol("r") and f["vn"] == sp.Symbol("F") * sp.cos(sp.Symbol("psi")) / m
