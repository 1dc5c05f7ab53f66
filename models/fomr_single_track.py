"""FOMR single-track lateral model, seed 002 Eq. (8): the design model of the controllers.

State x = (beta, gamma) (sideslip angle [rad], yaw rate [rad/s]), input u = (delta_f, M_z)
(virtual front steer angle [rad], direct yaw moment from the wheel traction torques [N m]),
lumped disturbance d = (d1, d2) [rad/s, rad/s^2]::

    xdot = A x + B u + d                                                               (8)

    A = [[ -2(c_f + c_r)/(m v_x),        2(c_r l_r - c_f l_f)/(m v_x^2) - 1 ],
         [  2(c_r l_r - c_f l_f)/I_z,   -2(c_r l_r^2 + c_f l_f^2)/(I_z v_x)  ]]
    B = [[  2(c_f - k c_r)/(m v_x),      0     ],
         [  2(k c_r l_r + c_f l_f)/I_z,  1/I_z ]]

It follows from the single-track equations (4)-(5) with the small-angle tyre forces of Eq. (7),
``F_yf = -2 c_f (beta + l_f gamma/v_x - delta_f)``, ``F_yr = -2 c_r (beta - l_r gamma/v_x + delta_r)``
(the printed ``l_f`` in ``F_yr`` is a typo for ``l_r``) and ``delta_r = k delta_f``.  The rear steer
angle is counted positive in the *counter-phase* sense: this is the only convention under which
Eqs. (1), (2), (7) and the printed sign pattern of B agree (docs/equations.md#s002-rear-steer-sign).  The
entry a22 is rebuilt from (5) + (7) (the extraction shows only minus signs in row 2).

det B = 2 (c_f - k c_r) / (m v_x I_z): the model is invertible (Eq. 13) iff c_f != k c_r and
v_x != 0; the parameter set refuses c_f = k c_r with a one-line error.

Values the paper lacks (l_f, l_r, c_f, c_r, v_x, k) are chosen as in docs/equations.md#s002-parameters and marked
``not from paper``: c = 1.5e4 N/rad per wheel (about 6 x the static wheel load per rad),
l_f = 0.33 m, l_r = 0.37 m (wheelbase 0.70 m < the 0.96 m body length, slight front CG offset so
that a12, a21 != 0), v_x = 1 m/s (max speed 1.5 m/s), k = 0 (front steering only, the Ackermann
mode of Case 1).
"""
from __future__ import annotations

import casadi as ca

from smcgen.core.params import Param, ParamSet, Relation, positive
from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

__all__ = ["BETA", "state_matrices", "FOMRSingleTrack"]

MODEL_PARAMS = [
    Param("m", 1000.0, unit="kg", doc="total mass (Table 1 'Total 1000 kg')", symbol="m", eq="Table 1", conditions=(positive(),)),
    Param("I_z", 130.0, unit="kg m^2", doc="yaw moment of inertia", symbol="I_z", eq="Table 1", conditions=(positive(),)),
    Param("l_f", 0.33, unit="m", doc="CG to front axle", symbol="l_f", eq="Eqs. 2, 5, 7", conditions=(positive(),), source="not from paper"),
    Param("l_r", 0.37, unit="m", doc="CG to rear axle", symbol="l_r", eq="Eqs. 2, 5, 7", conditions=(positive(),), source="not from paper"),
    Param("c_f", 1.5e4, unit="N/rad", doc="front cornering stiffness per wheel", symbol="c_f", eq="Eq. 7", conditions=(positive(),), source="not from paper"),
    Param("c_r", 1.5e4, unit="N/rad", doc="rear cornering stiffness per wheel", symbol="c_r", eq="Eq. 7", conditions=(positive(),), source="not from paper"),
    Param("v_x", 1.0, unit="m/s", doc="longitudinal speed (constant)", symbol="v_x", eq="Eq. 8", conditions=(positive(),), source="not from paper"),
    Param("k", 0.0, unit="-", doc="rear/front steer ratio delta_r = k delta_f (counter-phase positive)", symbol="k", eq="Eq. 8",
          conditions=(), source="not from paper"),
]

# Declared physical ranges of the measured outputs (not from paper; a law rejects a reading outside them).
BETA = Signal("beta", "rad", "sideslip angle", range=(-3.141592653589793, 3.141592653589793),
              range_reason="an angle between the velocity and the heading")
GAMMA = Signal("gamma", "rad/s", "yaw rate", range=(-20.0, 20.0),
               range_reason="2.5 x the friction limit mu_p g / v_x = 7.8 rad/s of the robot at v_x = 1 m/s")

INVERTIBLE = Relation("c_f != k c_r (det B = 2(c_f - k c_r)/(m v_x I_z) != 0, invertibility)", ("c_f", "k", "c_r"),
                      lambda cf, k, cr: cf != k * cr, "Eq. 13")


def state_matrices(th):
    """A and B of Eq. (8) as 2 x 2 CasADi SX from a mapping with the MODEL_PARAMS names."""
    m, Iz, lf, lr, cf, cr, vx, k = (th[n] for n in ("m", "I_z", "l_f", "l_r", "c_f", "c_r", "v_x", "k"))
    a11 = -2.0 * (cf + cr) / (m * vx)
    a12 = 2.0 * (cr * lr - cf * lf) / (m * vx * vx) - 1.0
    a21 = 2.0 * (cr * lr - cf * lf) / Iz
    a22 = -2.0 * (cr * lr * lr + cf * lf * lf) / (Iz * vx)
    b11 = 2.0 * (cf - k * cr) / (m * vx)
    b21 = 2.0 * (k * cr * lr + cf * lf) / Iz
    b22 = 1.0 / Iz
    A = ca.vertcat(ca.horzcat(a11, a12), ca.horzcat(a21, a22))
    B = ca.vertcat(ca.horzcat(b11, 0.0), ca.horzcat(b21, b22))
    return A, B


class FOMRSingleTrack(Plant):
    """The single-track lateral model of the robot (the design model), Eqs. (4)-(8): ``xdot = A x + B u + d``."""

    name = "fomr_single_track"
    title = "FOMR single-track lateral model (design model)"
    source = "seed 002, Eqs. (4)-(8)"
    states = (Signal("beta", "rad", "sideslip angle"), Signal("gamma", "rad/s", "yaw rate"))
    x0 = (0.0, 0.0)
    inputs = (Signal("delta_f", "rad", "virtual front steer angle"), Signal("M_z", "N m", "direct yaw moment"))
    disturbances = (Signal("d1", "rad/s", "lumped disturbance on dbeta/dt"),
                    Signal("d2", "rad/s^2", "lumped disturbance on dgamma/dt"))
    d_nominal = (0.0, 0.0)
    outputs = (BETA, GAMMA)
    params = ParamSet(list(MODEL_PARAMS), [INVERTIBLE])

    def dynamics(self, x, u, d, th):
        A, B = state_matrices(th)
        X = ca.vertcat(x.beta, x.gamma)
        U = ca.vertcat(u.delta_f, u.M_z)
        return ca.mtimes(A, X) + ca.mtimes(B, U) + ca.vertcat(d.d1, d.d2)
