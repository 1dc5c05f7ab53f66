"""Four-wheel omnidirectional mobile robot (FOMR), yaw-plane four-wheel model: the simulation truth.

Seed 002 Eqs. (1)-(3) with the tyre forces of Eqs. (6)-(7), written in body coordinates for the four
wheels i = 1 (front left), 2 (front right), 3 (rear left), 4 (rear right) at
``(x_i, y_i) = (l_f, d_f/2), (l_f, -d_f/2), (-l_r, d_r/2), (-l_r, -d_r/2)``::

    m v_x (dbeta/dt + gamma) = sum_i F_Y,i + F_bump                                       (1)
    I_z dgamma/dt            = sum_i ( x_i F_Y,i - y_i F_X,i ) + M_bump                     (2)+(3)
    F_Y,i = F_xi sin delta_i + F_yi cos delta_i,    F_X,i = F_xi cos delta_i - F_yi sin delta_i

Steer angles: delta_1 = delta_2 = delta_f, delta_3 = delta_4 = -k delta_f (the paper's rear angle
delta_r = k delta_f counted in the counter-phase sense, docs/equations.md#s002-rear-steer-sign).  With these geometric
signs Eq. (1) and Eq. (2) are the paper's (the rear sums with "F sin - F cos" are the front form at
-delta_r) and the longitudinal terms ``-y_i F_X,i`` give Eq. (3),
``M = 0.5 d_f (F_x2 - F_x1) cos delta_f + 0.5 d_r (F_x4 - F_x3) cos delta_r``.

Tyres (the truth is nonlinear where Eq. (7) is linear):

* slip angle ``alpha_i = atan2(v_x beta + x_i gamma, v_x - y_i gamma) - delta_i``
  (small-angle limit: Eq. (7)'s ``beta + l_f gamma/v_x - delta_f``, ``beta - l_r gamma/v_x + delta_r``);
* lateral force ``F_yi = -kappa_i mu_p F_z,i tanh(c_i alpha_i / (mu_p F_z,i))``: slope c_i (Eq. 7) at
  small slip, saturating at the friction limit mu_p F_z,i (not from paper);
* longitudinal force from the slip ratio, Eq. (6): the yaw-moment command is shared by the four
  wheels as differential traction, ``F_cmd = M_z / (d_f cos delta_f + d_r cos delta_r)`` (+ on the
  right wheels, - on the left), the wheel servos set the slip ratio ``r_s = F_cmd / c_x`` (i.e.
  ``R W = v_x / (1 - r_s)`` for traction), and the tyre delivers
  ``F_xi = kappa_i mu_p F_z,i tanh(c_x r_s,i / (mu_p F_z,i))``;
* static wheel loads ``F_z = m g l_r / (2 L)`` front, ``m g l_f / (2 L)`` rear (L = l_f + l_r).

Harsh terrain (Section IV.A.1, Section V.A), as disturbance inputs given per sample:

* oiled ground -- ``kappa_1 .. kappa_4`` in (0, 1]: the friction/stiffness factor of each wheel
  (1 = dry floor); an oil patch scales both the cornering stiffness and the friction limit of the
  wheels on it ("wheel slip and lateral sway, failing to generate sufficient yaw moment");
* uneven ground -- ``F_bump`` [N] lateral force and ``M_bump`` [N m] yaw moment of bump impacts
  (a bump under wheel i with lateral impulse force F gives F_bump = F, M_bump = x_i F).

Parameters the paper does not give are marked ``not from paper`` (docs/equations.md#s002-parameters).  The wheel
radius R enters only through the slip-ratio definition of Eq. (6); the yaw-plane dynamics are written
in the slip ratio, so R does not appear in them.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from smcgen.core.params import Param, ParamSet, positive
from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

from smcgen.models.fomr_single_track import BETA, GAMMA, INVERTIBLE, MODEL_PARAMS

__all__ = ["wheel_geometry", "FOMR", "terrain"]

TRUTH_PARAMS = list(MODEL_PARAMS) + [
    Param("d_f", 0.53, unit="m", doc="front track width (Table 1 width 0.53 m)", symbol="d_f", eq="Eq. 3", conditions=(positive(),), source="not from paper"),
    Param("d_r", 0.53, unit="m", doc="rear track width", symbol="d_r", eq="Eq. 3", conditions=(positive(),), source="not from paper"),
    Param("mu_p", 0.8, unit="-", doc="peak tyre-floor friction coefficient (dry factory floor)", symbol="mu", eq="Eqs. 6-7",
          conditions=(positive(),), source="not from paper"),
    Param("c_x", 2.0e4, unit="N", doc="longitudinal slip stiffness per wheel", symbol="c_i", eq="Eq. 6", conditions=(positive(),), source="not from paper"),
    Param("R", 0.1, unit="m", doc="wheel radius (only in the slip-ratio definition)", symbol="R", eq="Eq. 6", conditions=(positive(),), source="not from paper"),
    Param("g", 9.81, unit="m/s^2", doc="gravity", symbol="g", eq="-", conditions=(positive(),)),
]


def wheel_geometry(th):
    """[(x_i, y_i, c_i, F_z,i, steer factor)] for wheels 1..4 (steer factor: 1 front, -k rear)."""
    L = th["l_f"] + th["l_r"]
    Fzf = th["m"] * th["g"] * th["l_r"] / (2.0 * L)
    Fzr = th["m"] * th["g"] * th["l_f"] / (2.0 * L)
    return [
        (th["l_f"], 0.5 * th["d_f"], th["c_f"], Fzf, 1.0),
        (th["l_f"], -0.5 * th["d_f"], th["c_f"], Fzf, 1.0),
        (-th["l_r"], 0.5 * th["d_r"], th["c_r"], Fzr, -th["k"]),
        (-th["l_r"], -0.5 * th["d_r"], th["c_r"], Fzr, -th["k"]),
    ]


class FOMR(Plant):
    """The four-wheel yaw-plane model of the omnidirectional robot (the truth model), Eqs. (1)-(3), (6)-(7), Table 1."""

    name = "fomr"
    title = "Four-wheel omnidirectional mobile robot, four-wheel yaw-plane model (truth)"
    source = "seed 002, Eqs. (1)-(3), (6)-(7), Table 1"
    states = (Signal("beta", "rad", "sideslip angle"), Signal("gamma", "rad/s", "yaw rate"))
    x0 = (0.0, 0.0)
    inputs = (Signal("delta_f", "rad", "virtual front steer angle"), Signal("M_z", "N m", "yaw moment command"))
    disturbances = (
        Signal("kappa1", "-", "friction/stiffness factor, front-left wheel (oil)"),
        Signal("kappa2", "-", "friction/stiffness factor, front-right wheel (oil)"),
        Signal("kappa3", "-", "friction/stiffness factor, rear-left wheel (oil)"),
        Signal("kappa4", "-", "friction/stiffness factor, rear-right wheel (oil)"),
        Signal("F_bump", "N", "lateral bump force (uneven ground)"),
        Signal("M_bump", "N m", "bump yaw moment (uneven ground)"),
    )
    d_nominal = (1.0, 1.0, 1.0, 1.0, 0.0, 0.0)
    outputs = (BETA, GAMMA)
    params = ParamSet(TRUTH_PARAMS, [INVERTIBLE])

    def dynamics(self, x, u, d, th):
        vx = th.v_x
        kap = [d.kappa1, d.kappa2, d.kappa3, d.kappa4]
        geo = wheel_geometry(th)
        delta_r = -th.k * u.delta_f
        F_cmd = u.M_z / (th.d_f * ca.cos(u.delta_f) + th.d_r * ca.cos(delta_r))
        FY = 0.0
        MZ = 0.0
        for i, (xi, yi, ci, Fz, steer) in enumerate(geo):
            delta = steer * u.delta_f
            alpha = ca.atan2(vx * x.beta + xi * x.gamma, vx - yi * x.gamma) - delta
            Fmax = th.mu_p * Fz
            Fy = -kap[i] * Fmax * ca.tanh(ci * alpha / Fmax)
            side = 1.0 if i in (1, 3) else -1.0  # right wheels push forward for M_z > 0
            rs = side * F_cmd / th.c_x
            Fx = kap[i] * Fmax * ca.tanh(th.c_x * rs / Fmax)
            FYi = Fx * ca.sin(delta) + Fy * ca.cos(delta)
            FXi = Fx * ca.cos(delta) - Fy * ca.sin(delta)
            FY = FY + FYi
            MZ = MZ + xi * FYi - yi * FXi
        beta_dot = (FY + d.F_bump) / (th.m * vx) - x.gamma
        gamma_dot = (MZ + d.M_bump) / th.I_z
        return ca.vertcat(beta_dot, gamma_dot)


# oil / bump helpers for the scenarios ------------------------------------------------------------

def terrain(t: np.ndarray, oil=(), bumps=(), values: dict | None = None) -> np.ndarray:
    """Disturbance array (N, 6) for the sample times ``t``.

    ``oil``: [(t_on, t_off, wheels (1-based), kappa)], the factor ramps in/out over 0.1 s;
    ``bumps``: [(t_hit, duration, wheel, F_peak)], half-sine lateral force pulses under one wheel.
    """
    v = FOMR.params.defaults() | dict(values or {})
    t = np.asarray(t, dtype=float)
    D = np.zeros((t.size, 6))
    D[:, :4] = 1.0
    for t_on, t_off, wheels, kappa in oil:
        ramp = np.clip(np.minimum((t - t_on) / 0.1, (t_off - t) / 0.1), 0.0, 1.0)
        for w in wheels:
            D[:, w - 1] = np.minimum(D[:, w - 1], 1.0 - (1.0 - kappa) * ramp)
    xs = [v["l_f"], v["l_f"], -v["l_r"], -v["l_r"]]
    for t_hit, dur, wheel, F in bumps:
        pulse = np.where((t >= t_hit) & (t <= t_hit + dur), np.sin(np.pi * (t - t_hit) / dur), 0.0)
        D[:, 4] += F * pulse
        D[:, 5] += xs[wheel - 1] * F * pulse
    return D
