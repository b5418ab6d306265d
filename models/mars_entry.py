"""Planar Mars atmospheric entry of a lifting capsule, from entry interface to parachute deploy.

The equations are derived here, not typed in: the position ``r = (R + h) e_r`` and the velocity
``v = V (sin(gamma) e_r + cos(gamma) e_d)`` are written in the local vertical/downrange frame,
which turns at ``theta' = s'/R`` about the plane normal as the capsule flies downrange;
:func:`symdyn.transport_theorem` gives their inertial derivatives, and ``dr/dt = v`` together
with ``dv/dt = gravity + drag + lift`` (per unit mass) is solved for ``h', V', gamma', theta'``.
The result is the textbook planar entry system (checked symbolically in the tests)::

    h'     = V sin(gamma)
    V'     = -D/m - g sin(gamma)
    gamma' = (L/m) cos(sigma) / V - (g/V - V/(R + h)) cos(gamma)
    s'     = R V cos(gamma) / (R + h)

with ``rho = k_rho rho0 exp(-h/H)``, ``D/m = rho V^2 / (2 beta)``, ``L/m = LD D/m`` and
``g = mu / (R + h)^2``. The build option ``wind_input`` derives them again with a downrange
wind ``w_d``: the aerodynamic forces then follow the air-relative velocity (``derive_rhs``).

Sources (the values are representative of an MSL-class entry, not a flight reconstruction):

- Mars: NASA NSSDCA Mars Fact Sheet (nssdc.gsfc.nasa.gov/planetary/factsheet/marsfact.html):
  volumetric mean radius 3389.5 km; GM 0.042828e6 km^3/s^2 (used here to one more digit,
  42828.37 km^3/s^2, JPL's value); surface density about 0.020 kg/m^3; scale height 11.1 km.
- Vehicle and entry state: the Mars Science Laboratory EDL papers, Way et al., "Mars Science
  Laboratory: Entry, Descent, and Landing System Performance", IEEE Aerospace Conference 2007,
  and Prakash et al., "Mars Science Laboratory Entry, Descent, and Landing System Overview",
  IEEE Aerospace Conference 2008: hypersonic L/D about 0.24, ballistic coefficient about
  146 kg/m^2 (3.3 t in a 4.5 m aeroshell with C_D about 1.4), entry interface at 125 km at
  about 5.8 km/s relative to the planet and a flight-path angle near -15.5 deg, parachute
  deployment near 10 km altitude.
"""

from __future__ import annotations

import sympy as sp

from symdyn import (
    TIME,
    Constraint,
    Event,
    Input,
    Measurement,
    Model,
    OperatingPoint,
    Parameter,
    Singularity,
    State,
    transport_theorem,
)

CONVENTIONS = """\
Planar entry over a spherical, non-rotating Mars with an exponential atmosphere. States: h
altitude above the mean radius R, V speed relative to the planet, gamma flight-path angle
(the angle of the velocity above the local horizontal: negative while descending), s
downrange arc length at the surface (s = R theta, theta the central angle flown). Frame: the
local vertical/downrange frame (e_r up, e_d downrange, e_n = e_r x e_d the plane normal), which
turns at theta' = s'/R about e_n. Forces per unit mass: gravity mu/(R+h)^2 along -e_r; drag
D/m = rho V^2/(2 beta) opposite the velocity; lift L/m = LD D/m perpendicular to the velocity,
of which the component L cos(sigma) acts in the vertical plane (towards +e_r for sigma = 0,
lift up); the out-of-plane part L sin(sigma), which would steer crossrange, is not modelled.
sigma is the bank angle, bounded to [-pi, pi]. The equations are singular at V = 0 (gamma' has
1/V). Values are representative of an MSL-class capsule (see the module docstring for the
sources). The event "deploy" is the parachute deployment, h falling through h_deploy."""

#: Added to the conventions by ``build(wind_input=True)``.
WIND_CONVENTIONS = """ With the option wind_input, the air moves downrange at the input w_d
(> 0: a tailwind): drag and lift act along and across the air-relative velocity
v - w_d e_d, of speed V_a = sqrt(V^2 - 2 V w_d cos(gamma) + w_d^2), and scale with V_a^2; V
and gamma stay relative to the planet, and V_a = 0 is a declared singularity."""

PARAMS = (
    Parameter("beta", 146.0, "kg/m^2", "ballistic coefficient m/(C_D A)", r"\beta", positive=True),
    Parameter("LD", 0.24, "1", "lift-to-drag ratio L/D (hypersonic)", r"\left(L/D\right)"),
    Parameter("rho0", 0.020, "kg/m^3", "atmospheric density at h = 0", r"\rho_0", positive=True),
    Parameter("H", 11.1e3, "m", "atmospheric scale height", positive=True),
    Parameter(
        "k_rho", 1.0, "1", "density scale factor (atmosphere dispersion)", r"k_\rho", positive=True
    ),  # fmt: skip
    Parameter("R", 3389.5e3, "m", "Mars volumetric mean radius", positive=True),
    Parameter(
        "mu", 4.282837e13, "m^3/s^2", "Mars gravitational parameter GM", r"\mu", positive=True
    ),  # fmt: skip
    Parameter(
        "h_deploy", 10e3, "m", "parachute deployment altitude", r"h_\mathrm{deploy}", positive=True
    ),  # fmt: skip
)

STATES = (
    State("h", "m", "altitude above the mean radius R"),
    State("V", "m/s", "speed relative to the (non-rotating) planet"),
    State(
        "gamma", "rad", "flight-path angle above the local horizontal (< 0 descending)", r"\gamma"
    ),  # fmt: skip
    State("s", "m", "downrange arc length at the surface"),
)

INPUTS = (
    Input(
        "sigma",
        "rad",
        "bank angle; sigma = 0 is lift up",
        r"\sigma",
        lower=-sp.pi,
        upper=sp.pi,
        psd=1e-4,  # bank-angle noise of 0.01 rad/sqrt(Hz): the process noise a filter assumes
    ),  # fmt: skip
)

#: The entry interface of the "entry" operating point.
ENTRY_ALTITUDE = 125e3
ENTRY_SPEED = 5.8e3
ENTRY_FLIGHT_PATH_ANGLE = sp.Rational(-31, 2) * sp.pi / 180  # -15.5 deg
#: Nominal bank angle there, held constant: 60 deg keeps half the lift in the vertical plane,
#: in the middle of the range a guided entry of this class banks through.
ENTRY_BANK = sp.pi / 3


def _tidy(expr: sp.Expr, magnitudes: tuple[sp.Symbol, ...]) -> sp.Expr:
    """``expr``, which is linear in the force ``magnitudes``, as a sum of simplified terms."""
    terms = sp.collect(sp.expand(sp.trigsimp(expr)), magnitudes, evaluate=False)
    return sp.Add(*(sp.factor(sp.trigsimp(c)) * key for key, c in terms.items()))


def derive_rhs(wind: bool = False) -> sp.Matrix:
    """``[h', V', gamma', s']`` in the state, input and parameter symbols, derived.

    Parameters
    ----------
    wind : bool
        Fly through air that moves downrange at the input ``w_d`` (:data:`WIND_INPUT`): drag
        and lift then act along and across the air-relative velocity ``v - w_d e_d``, of
        speed ``V_a = sqrt(V^2 - 2 V w_d cos(gamma) + w_d^2)``, and scale with ``V_a^2``.

    Returns
    -------
    sympy.Matrix, shape (4, 1)

    Examples
    --------
    >>> derive_rhs()[0]
    V*sin(gamma)
    """
    t = TIME
    beta, LD, rho0, H, k_rho, R, mu, _ = (p.symbol for p in PARAMS)
    (sigma,) = (i.symbol for i in INPUTS)
    h, V, gamma, theta = (sp.Function(name)(t) for name in ("h", "V", "gamma", "theta"))
    # The force magnitudes per unit mass stay symbols while solving, so the solution keeps
    # the textbook's structure; the models of atmosphere and gravity are put in at the end.
    drag, lift, gravity = sp.Dummy("D"), sp.Dummy("L"), sp.Dummy("g")
    # frame (e_r, e_d, e_n) turning at theta' about e_n: e_r' = theta' e_d
    omega = sp.Matrix([0, 0, theta.diff(t)])
    r = sp.Matrix([R + h, 0, 0])
    v_hat = sp.Matrix([sp.sin(gamma), sp.cos(gamma), 0])
    # the air-relative velocity, of speed V_a (a symbol until the end), sets the aerodynamics
    wind_speed = WIND_INPUT.symbol if wind else sp.Integer(0)
    air_speed = sp.Dummy("V_a", positive=True) if wind else V
    air = (V * v_hat - wind_speed * sp.Matrix([0, 1, 0])) / air_speed
    lift_hat = sp.Matrix([air[1], -air[0], 0])  # air turned +90 deg towards e_r
    e_r = sp.Matrix([1, 0, 0])
    acceleration = -gravity * e_r - drag * air + lift * sp.cos(sigma) * lift_hat
    kinematics = transport_theorem(r, omega, t) - V * v_hat
    dynamics = transport_theorem(V * v_hat, omega, t) - acceleration
    # the e_n components are identically zero: the motion stays in the plane
    equations = [kinematics[0], kinematics[1], dynamics[0], dynamics[1]]
    functions = (h, V, gamma, theta)
    rates = sp.symbols("hdot Vdot gammadot thetadot", cls=sp.Dummy)
    equations = [e.subs({fn.diff(t): d for fn, d in zip(functions, rates)}) for e in equations]
    M, b = sp.linear_eq_to_matrix(equations, rates)
    hdot, Vdot, gammadot, thetadot = (_tidy(e, (drag, lift, gravity)) for e in M.LUsolve(b))
    rho = k_rho * rho0 * sp.exp(-h / H)
    drag_per_mass = rho * air_speed**2 / (2 * beta)
    forces = {
        drag: drag_per_mass,
        lift: LD * drag_per_mass,
        gravity: mu / (R + h) ** 2,
    }
    f = sp.Matrix([hdot, Vdot, gammadot, R * thetadot]).xreplace(forces)
    if wind:
        f = f.xreplace({air_speed: air_speed_of(V, gamma, wind_speed)})
    # the downrange angle theta itself enters nowhere: only its rate, now s'/R
    states = dict(zip(functions, (s.symbol for s in STATES[:3])))
    return f.xreplace(states)


def air_speed_of(V: sp.Expr, gamma: sp.Expr, wind: sp.Expr) -> sp.Expr:
    """The speed relative to air moving downrange at ``wind``: ``|V v_hat - wind e_d|``."""
    return sp.sqrt(V**2 - 2 * V * wind * sp.cos(gamma) + wind**2)


#: The downrange wind (``build(wind_input=True)``): the air's speed along e_d.
WIND_INPUT = Input(
    "w_d", "m/s", "downrange wind, the air's speed along e_d (> 0: a tailwind)", r"w_d",
    psd=100.0,  # 10 m/s/sqrt(Hz): the process noise a filter assumes for the wind
)  # fmt: skip


#: The density multiplier along the trajectory (``build(density_input=True)``).
DENSITY_INPUT = Input(
    "k_atm", "1", "density multiplier along the trajectory (1: the model atmosphere)",
    r"k_\mathrm{atm}", lower=0.0,
)  # fmt: skip


def build(density_input: bool = False, wind_input: bool = False) -> Model:
    """The planar Mars entry model (states h, V, gamma, s; input sigma).

    Parameters
    ----------
    density_input : bool
        Add the input ``k_atm``, a multiplier of the density (``rho = k_rho k_atm rho0
        exp(-h/H)``, 1 at the entry point, >= 0) for campaigns that drive it with a process
        in time (``[noise]``: a density perturbation along the trajectory), where the
        parameter ``k_rho`` is one constant per sample.
    wind_input : bool
        Add the input ``w_d``, a downrange wind (0 at the entry point): the aerodynamic forces
        follow the air-relative velocity (:func:`derive_rhs` with ``wind=True``). V and gamma
        stay the speed and flight-path angle relative to the planet.
    """
    LD, h_deploy, k_rho = PARAMS[1].symbol, PARAMS[7].symbol, PARAMS[4].symbol
    h, V, gamma, _ = (s.symbol for s in STATES)
    f = derive_rhs(wind=wind_input)
    inputs, bank = INPUTS, {"sigma": ENTRY_BANK}
    singular = [Singularity(V, "speed V = 0: the flight-path angle rate gamma' has 1/V")]
    if density_input:  # k_rho enters only through rho
        f = f.xreplace({k_rho: k_rho * DENSITY_INPUT.symbol})
        inputs, bank = (*inputs, DENSITY_INPUT), {**bank, "k_atm": 1}
    if wind_input:
        inputs, bank = (*inputs, WIND_INPUT), {**bank, "w_d": 0}
        singular.append(Singularity(
            air_speed_of(V, gamma, WIND_INPUT.symbol),
            "air-relative speed V_a = 0: the aerodynamic directions are undefined",
        ))  # fmt: skip
    options = {"density_input": density_input, "wind_input": wind_input}
    return Model(
        name="mars_entry",
        states=STATES,
        inputs=inputs,
        params=PARAMS,
        f=f,
        conventions=CONVENTIONS + (WIND_CONVENTIONS if wind_input else ""),
        operating_points=(
            OperatingPoint(
                "entry",
                x={
                    "h": ENTRY_ALTITUDE,
                    "V": ENTRY_SPEED,
                    "gamma": ENTRY_FLIGHT_PATH_ANGLE,
                    "s": 0,
                },  # fmt: skip
                u=bank,
                description=(
                    "entry interface, 125 km at 5.8 km/s, gamma = -15.5 deg, banked 60 deg; "
                    "not an equilibrium (the start of a trajectory)"
                ),
            ),
        ),
        constraints=(Constraint("lift-to-drag ratio LD", LD, kind="nonnegative"),),
        singularities=tuple(singular),
        events=(
            Event(
                "deploy",
                h - h_deploy,
                direction=-1,
                terminal=True,
                description="parachute deployment: the altitude falls through h_deploy",
            ),
        ),
        measurements=(
            Measurement("h_alt", h, 50.0, "m", "altitude, e.g. a radar altimeter (sigma 50 m)"),
            Measurement("V_nav", V, 1.0, "m/s", "speed from the navigation (sigma 1 m/s)"),
        ),
        options={k: True for k, on in options.items() if on},
    )
