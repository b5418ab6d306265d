"""Double integrator m x'' = u: a 1-D point mass pushed by a force."""

from __future__ import annotations

from symdyn import ForceInput, Measurement, Model, OperatingPoint, Parameter, point_mass

CONVENTIONS = """\
One inertial axis x; v = x'. The input u is a two-sided force along +x."""

PARAMS = (Parameter("m", 1.0, "kg", "mass", positive=True),)


def build() -> Model:
    """The lecture's double integrator (states x, v; input u; parameter m)."""
    (m,) = (p.symbol for p in PARAMS)
    # psd: a white force disturbance of 0.5 N^2 s, the process noise a filter assumes
    eom = point_mass(m, [ForceInput("u", description="force along +x", psd=0.5)], axes="x",
                     velocity_names=["v"])  # fmt: skip
    return Model.from_eom(
        "double_integrator",
        eom,
        PARAMS,
        conventions=CONVENTIONS,
        operating_points=(
            OperatingPoint("rest", x={"x": 0, "v": 0}, u={"u": 0}, description="at rest"),
        ),
        measurements=(
            Measurement(
                "x_fix",
                eom.states[0].symbol,
                0.01,
                "m",
                "position, e.g. from a range sensor (sigma 1 cm)",
            ),  # fmt: skip
        ),
    )
