"""Point-mass spacecraft with six one-sided thrusters along +-X, +-Y, +-Z."""

from __future__ import annotations

from symdyn import Gravity, Measurement, Model, OperatingPoint, Parameter, Thruster, point_mass

CONVENTIONS = """\
Inertial frame with z up; gravity acts along -z. The spacecraft is a point: its thrusters are
fixed to inertial directions. Six one-sided thrusters push along +X, -X, +Y, -Y, +Z, -Z with
thrusts f_xp (the lecture's f_{x+}), f_xm (f_{x-}), ... f_zm, each >= 0."""

PARAMS = (
    Parameter("m", 1.0, "kg", "spacecraft mass", positive=True),
    Parameter("g", 9.81, "m/s^2", "gravitational acceleration", positive=True),
)

_THRUSTERS = (
    ("f_xp", (1, 0, 0), "f_{x+}", "thrust along +X"),
    ("f_xm", (-1, 0, 0), "f_{x-}", "thrust along -X"),
    ("f_yp", (0, 1, 0), "f_{y+}", "thrust along +Y"),
    ("f_ym", (0, -1, 0), "f_{y-}", "thrust along -Y"),
    ("f_zp", (0, 0, 1), "f_{z+}", "thrust along +Z"),
    ("f_zm", (0, 0, -1), "f_{z-}", "thrust along -Z"),
)


def build(max_thrust: float | None = None) -> Model:
    """The lecture's point-mass spacecraft.

    Parameters
    ----------
    max_thrust : float, optional
        Upper bound of every thruster (N); unbounded above when omitted.
    """
    m, g = (p.symbol for p in PARAMS)
    thrusters = [
        Thruster(
            name, direction, max_thrust=max_thrust, latex=latex, description=desc, psd=1e-4
        )  # thrust noise of 0.01 N/sqrt(Hz), the process noise a filter assumes
        for name, direction, latex, desc in _THRUSTERS
    ]
    eom = point_mass(m, [*thrusters, Gravity(g, direction=(0, 0, -1))])
    hover = {t.name: 0 for t in thrusters} | {"f_zp": m * g}
    return Model.from_eom(
        "point_mass_spacecraft",
        eom,
        PARAMS,
        conventions=CONVENTIONS,
        operating_points=(
            OperatingPoint(
                "hover",
                x={s.name: 0 for s in eom.states},
                u=hover,
                description="at rest at the origin, +Z thruster balancing gravity",
            ),
        ),
        measurements=tuple(
            Measurement(
                f"{s.name}_fix",
                s.symbol,
                0.5,
                "m",
                f"position fix, {s.name} (e.g. GNSS or a relative-navigation sensor, sigma 0.5 m)",
            )
            for s in eom.states[:3]
        ),
        options={"max_thrust": max_thrust},
    )
