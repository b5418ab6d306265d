"""A spacecraft with three reaction wheels (a gyrostat): its attitude as a unit quaternion."""

from __future__ import annotations

import sympy as sp

from symdyn import (
    Constraint,
    Input,
    Measurement,
    Model,
    OperatingPoint,
    Parameter,
    State,
    quaternion_rate,
    transport_theorem,
)

CONVENTIONS = """\
Attitude only (the orbit is not modelled). Body frame fixed to the spacecraft, its axes the
principal axes of the whole vehicle, wheels included. Attitude: the unit quaternion
(q0, q1, q2, q3), scalar first, rotating body coordinates into inertial ones (q0 = 1: body
axes along the inertial ones); q' = 1/2 q (x) (0, p, q, r). Body rates (p, q, r) about
x_B, y_B, z_B. Three reaction wheels spin about x_B, y_B and z_B; h1, h2, h3 are their
absolute angular momenta about their axes (wheel inertia times the wheel's inertial spin
rate), so the vehicle's angular momentum is H = J_s omega + h, J_s the inertia less the
wheels' axial inertia. A wheel's motor torque tau_i spins it up (h_i' = tau_i) and the body
the other way. Thrusters fire in pairs: n_x, n_y, n_z are the couples they apply (no net
force). Euler's equation comes from the transport theorem, dH/dt|_inertial = n."""

PARAMS = (
    Parameter("Jx", 10.0, "kg m^2", "vehicle moment of inertia about x_B, wheels included",
              positive=True, latex="J_x"),
    Parameter("Jy", 12.0, "kg m^2", "vehicle moment of inertia about y_B, wheels included",
              positive=True, latex="J_y"),
    Parameter("Jz", 8.0, "kg m^2", "vehicle moment of inertia about z_B, wheels included",
              positive=True, latex="J_z"),
    Parameter("Jw", 0.01, "kg m^2", "axial moment of inertia of each wheel", positive=True,
              latex="J_w"),
    Parameter("tau_max", 0.1, "N m", "largest wheel motor torque", positive=True,
              latex=r"\tau_{max}"),
    Parameter("n_max", 1.0, "N m", "largest thruster couple about each axis", positive=True,
              latex="n_{max}"),
)  # fmt: skip

_STATES = (
    *(State(f"q{i}", "1", f"attitude quaternion, {part}", latex=f"q_{i}")
      for i, part in enumerate(("scalar part", "x part", "y part", "z part"))),
    State("p", "rad/s", "body roll rate"),
    State("q", "rad/s", "body pitch rate"),
    State("r", "rad/s", "body yaw rate"),
    *(State(f"h{i}", "N m s", f"wheel {i} angular momentum about {axis}_B", latex=f"h_{i}")
      for i, axis in ((1, "x"), (2, "y"), (3, "z"))),
)  # fmt: skip


def _inputs(tau_max: sp.Symbol, n_max: sp.Symbol) -> tuple[Input, ...]:
    wheels = tuple(Input(f"tau{i}", "N m", f"motor torque of wheel {i}", lower=-tau_max,
                         upper=tau_max, latex=fr"\tau_{i}") for i in (1, 2, 3))  # fmt: skip
    couples = tuple(Input(f"n_{axis}", "N m", f"thruster couple about {axis}_B", lower=-n_max,
                          upper=n_max, psd=1e-6) for axis in "xyz")  # fmt: skip
    return wheels + couples


def build() -> Model:
    """The reaction-wheel spacecraft (10 states, 6 inputs)."""
    Jx, Jy, Jz, Jw, tau_max, n_max = (p.symbol for p in PARAMS)
    inputs = _inputs(tau_max, n_max)
    q = sp.Matrix([s.symbol for s in _STATES[:4]])
    omega = sp.Matrix([s.symbol for s in _STATES[4:7]])
    h = sp.Matrix([s.symbol for s in _STATES[7:]])
    tau = sp.Matrix([i.symbol for i in inputs[:3]])
    couple = sp.Matrix([i.symbol for i in inputs[3:]])
    J_s = sp.diag(Jx - Jw, Jy - Jw, Jz - Jw)
    # Euler's equation of the gyrostat from the transport theorem: with omega(t), h(t)
    # functions of time, dH/dt|_I = J_s omega' + h' + omega x H = n
    t = sp.Symbol("t")
    w_t = sp.Matrix([sp.Function(f"w{i}")(t) for i in range(3)])
    h_t = sp.Matrix([sp.Function(f"hw{i}")(t) for i in range(3)])
    dH = transport_theorem(J_s * w_t + h_t, w_t, t)
    rates = sp.Matrix(sp.symbols("wdot0:3"))
    at_now = {**{w_t[i].diff(t): rates[i] for i in range(3)},
              **{h_t[i].diff(t): tau[i] for i in range(3)}}  # fmt: skip
    at_now_states = {**dict(zip(w_t, omega)), **dict(zip(h_t, h))}
    euler = dH.xreplace(at_now).xreplace(at_now_states) - couple
    solved = sp.solve(list(euler), list(rates), dict=True)[0]
    f = sp.Matrix.vstack(quaternion_rate(q, omega), sp.Matrix([solved[r] for r in rates]), tau)
    rest_x = {s.name: 1 if s.name == "q0" else 0 for s in _STATES}
    return Model(
        "reaction_wheel_spacecraft", _STATES, inputs, PARAMS, f,
        conventions=CONVENTIONS,
        operating_points=(
            OperatingPoint("rest", x=rest_x, u={i.name: 0 for i in inputs},
                           description="at rest, body axes along the inertial ones"),
            OperatingPoint("momentum_bias", x={**rest_x, "h2": 1.0},
                           u={i.name: 0 for i in inputs},
                           description="at rest with 1 N m s stored in wheel 2 (a "
                                       "momentum-bias vehicle, stiff about x and z)"),
        ),
        constraints=tuple(Constraint(f"{axis}_B inertia less the wheel's", J - Jw, "positive")
                          for axis, J in (("x", Jx), ("y", Jy), ("z", Jz))),
        measurements=(
            *(Measurement(f"{s.name}_gyro", s.symbol, 1e-4, "rad/s",
                          f"gyro, body {axis} (sigma 1e-4 rad/s)")
              for s, axis in zip(_STATES[4:7], "xyz")),
            *(Measurement(f"{s.name}_star", s.symbol, 1e-5, "1",
                          f"star tracker, quaternion {s.name} (sigma 1e-5)")
              for s in _STATES[1:4]),
        ),
        quaternions=(("q0", "q1", "q2", "q3"),),
    )  # fmt: skip
