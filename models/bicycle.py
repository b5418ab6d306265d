"""Kinematic bicycle at constant speed, steered by angle, turn rate or curvature."""

from __future__ import annotations

from typing import Literal

import sympy as sp

from symdyn import (
    Input,
    Measurement,
    Model,
    OperatingPoint,
    Parameter,
    Singularity,
    State,
    curvature_to_turn_rate,
    planar_velocity,
    steering_to_turn_rate,
)

CONVENTIONS = """\
Planar inertial frame (x, y); heading theta measured from +x towards +y. The bicycle moves at
constant speed v along its heading; L is the wheelbase. Steering input choices (lecture):
steering angle delta, turn rate thetadot = v tan(delta) / L, or curvature
kappa = tan(delta) / L; symdyn.physics.steering converts between them in both directions.
The steering-angle form is singular at delta = +-pi/2."""

PARAMS = (
    Parameter("v", 1.0, "m/s", "forward speed (constant)"),
    Parameter("L", 1.0, "m", "wheelbase", positive=True),
)

STATES = (
    State("x", "m", "position, inertial x"),
    State("y", "m", "position, inertial y"),
    State("theta", "rad", "heading, from +x towards +y"),
)

_INPUTS = {
    # psd: the white noise on the input a filter assumes (steering jitter, 0.1 rad/sqrt(Hz))
    "steering_angle": Input(
        "delta",
        "rad",
        "front-wheel steering angle",
        lower=-sp.pi / 2,
        upper=sp.pi / 2,
        psd=0.01,
    ),  # fmt: skip
    "turn_rate": Input("omega", "rad/s", "turn rate thetadot", psd=0.01),
    "curvature": Input("kappa", "1/m", "path curvature 1/R", psd=1e-4),
}


def build(input: Literal["steering_angle", "turn_rate", "curvature"] = "steering_angle") -> Model:
    """The lecture's kinematic bicycle.

    Parameters
    ----------
    input : {"steering_angle", "turn_rate", "curvature"}
        Which command the model takes.
    """
    if input not in _INPUTS:
        raise ValueError(f"input must be one of {sorted(_INPUTS)}, not {input!r}")
    v, L = (p.symbol for p in PARAMS)
    x, y, theta = (s.symbol for s in STATES)
    command = _INPUTS[input]
    u = command.symbol
    if input == "steering_angle":
        turn_rate = steering_to_turn_rate(u, v, L)
    elif input == "curvature":
        turn_rate = curvature_to_turn_rate(u, v)
    else:
        turn_rate = u
    f = sp.Matrix.vstack(planar_velocity(v, theta), sp.Matrix([turn_rate]))
    singularities = ()
    if input == "steering_angle":
        singularities = (
            Singularity(sp.cos(u), "steering angle delta = +-pi/2: tan(delta) is infinite"),
        )
    return Model(
        name="bicycle",
        states=STATES,
        inputs=(command,),
        params=PARAMS,
        f=f,
        conventions=CONVENTIONS,
        operating_points=(
            OperatingPoint(
                "straight",
                x={"x": 0, "y": 0, "theta": 0},
                u={command.name: 0},
                description="driving straight along +x (the lecture's linearisation point)",
            ),
        ),
        singularities=singularities,
        measurements=(
            Measurement("x_fix", x, 0.1, "m", "position fix, x (e.g. GNSS, sigma 10 cm)"),
            Measurement("y_fix", y, 0.1, "m", "position fix, y (e.g. GNSS, sigma 10 cm)"),
        ),
        options={"input": input},
    )
