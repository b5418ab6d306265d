"""Reference values shared by several test files, each derived by hand (not by symdyn).

:func:`tumbling_thrusts`: rotor thrusts of the quadrotor (plus layout) that tumble it in 5 s,
the manoeuvre both quaternion test files fly.

:func:`hover_jacobians`: the quadrotor (plus layout) linearised at hover, from its equations
by small perturbations of the 3-2-1 DCM and Euler's equation. States [x y z vx vy vz phi
theta psi p q r], inputs T1..T4:

- x' = v;
- v' = -D v / m + g (-theta, phi, 0) - sum(dT) e_z / m (drag, gravity tilting the thrust,
  thrust along -z);
- (phi, theta, psi)' = (p, q, r);
- (p, q, r)' = (l (T4 - T2) / Ix, l (T1 - T3) / Iy, k (T1 - T2 + T3 - T4) / Iz) (arm and
  yaw torques).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = ["hover_jacobians", "tumbling_thrusts"]


def hover_jacobians(m, g, l, k, Ix, Iy, Iz, D) -> tuple[sp.Matrix, sp.Matrix]:
    """``(A, B)`` at hover, as sympy matrices; works on numbers and on symbols."""
    A = sp.zeros(12, 12)
    A[0:3, 3:6] = sp.eye(3)
    A[3:6, 3:6] = -D / m * sp.eye(3)
    A[3, 7] = -g
    A[4, 6] = g
    A[6:9, 9:12] = sp.eye(3)
    B = sp.zeros(12, 4)
    B[5, :] = sp.Matrix([[-1 / m] * 4])
    B[9, :] = sp.Matrix([[0, -l / Ix, 0, l / Ix]])
    B[10, :] = sp.Matrix([[l / Iy, 0, -l / Iy, 0]])
    B[11, :] = sp.Matrix([[k / Iz, -k / Iz, k / Iz, -k / Iz]])
    return A, B


def tumbling_thrusts(t: float) -> np.ndarray:
    """Hover thrusts (9.81 / 4 N each) with a differential part that tumbles the quadrotor in
    5 s: roll and yaw through about 160 deg, pitch to about 79 deg (|cos theta| > 0.19,
    still clear of gimbal lock, where the Euler model could not follow)."""
    hover = 9.81 / 4
    return hover + np.array([0.02 * np.sin(2 * t), 0.015 * np.cos(3 * t),
                             -0.02 * np.sin(2 * t), -0.015 * np.cos(1.5 * t)])  # fmt: skip
