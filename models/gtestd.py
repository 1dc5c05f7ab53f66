"""Quartz-lamp ground thermal environment simulation test device (GTESTD), seed 000.

Model, seed 000 Eq. (3) (two minus signs lost in the extraction restored, docs/equations.md#s000-plant, confidence high)::

    dT1/dt = [ P(alpha) - A eps sigma F T1^4 ] / (c m + A beta + lambda)
    P(alpha) = (U_I^2 / R) [ sin(2 alpha) / (2 pi) + (pi - alpha) / pi ]          (Eq. 2)

``alpha`` is the thyristor firing angle (alpha = 0 full power, alpha = pi zero power).  The
filament resistance ``R`` is an exogenous disturbance input (nominal 3.08 Ohm); Case III drives it
by :func:`resistance_case3`.  The denominator lumps J/K, W/K and W/(m K) exactly as the paper does.

The true ultra-local input gain is ``dTdot/dalpha = -U_I^2 / (pi R (c m + A beta + lambda))
= -28.4 K/(s rad)``: negative, which is why the TDE gain chi must be -2000 (docs/equations.md#s000-chi-sign).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from smcgen.core.params import Param, ParamSet, positive
from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

__all__ = ["T0", "T1_RANGE", "TARGET_COEFFS", "target", "target_dot", "resistance_case3", "GTESTD",
           "GTESTDTemperatureResistance"]

T0 = 289.1  # K, initial temperature = T1*(0) (Assumption 4: e(0) = 0); not stated explicitly

# Declared physical range of the measured temperature (not from paper; a law rejects a reading outside it).
T1_RANGE = (0.0, 4000.0)
T1_RANGE_REASON = "absolute zero to above the melting point of tungsten (3695 K): a filament reading outside it is a sensor fault"
# Declared state range of the temperature-dependent resistance variant (not from paper): the device heats from T0.
T1_TCR_RANGE = (200.0, 4000.0)
T1_TCR_RANGE_REASON = ("the linear law R0 (1 + c_R (T1 - T0)) from below the ambient start T0 = 289 K (the device only heats) "
                       "to the output's upper bound; below T0 - 1/c_R = 67 K it gives R <= 0")

# Target temperature, seed 000 Section 4.1, lost minus signs restored (docs/equations.md#s000-target, confidence high):
# coefficients of t^8 ... t^0.
TARGET_COEFFS = (-1.44e-7, 1.835e-5, -5.538e-4, -0.00386, 0.4455, -7.239, 30.19, 194.6, 289.1)


def target(t):
    """T1*(t) in K (t in s)."""
    return np.polyval(TARGET_COEFFS, np.asarray(t, dtype=float))


def target_dot(t):
    """dT1*/dt in K/s."""
    return np.polyval(np.polyder(TARGET_COEFFS), np.asarray(t, dtype=float))


def resistance_case3(t, R0: float = 3.08, c: float = 0.0045):
    """Case III internal disturbance, printed form R = 3.08 (1 + 0.0045 dT1*/dt) (docs/equations.md#s000-case3-resistance, confidence medium)."""
    return R0 * (1.0 + c * target_dot(t))


class GTESTD(Plant):
    """The quartz-lamp ground thermal test device, Eqs. (2)-(3), Section 4.2."""

    name = "gtestd"
    title = "Quartz-lamp ground thermal test device (GTESTD)"
    source = "seed 000, Eqs. (2)-(3), Section 4.2"
    states = (Signal("T1", "K", "quartz-lamp (filament) temperature"),)
    x0 = (T0,)
    inputs = (Signal("alpha", "rad", "thyristor firing angle"),)
    disturbances = (Signal("R", "Ohm", "filament resistance (Case III disturbance)"),)
    d_nominal = (3.08,)
    outputs = (Signal("T1", "K", "measured temperature", range=T1_RANGE, range_reason=T1_RANGE_REASON),)
    params = ParamSet(
        [
            Param("U_I", 220.0, unit="V", doc="source voltage (RMS)", symbol="U_I", eq="Sec. 4.2", conditions=(positive(),)),
            Param("c", 130.0, unit="J/(kg K)", doc="specific heat capacity", symbol="c", eq="Sec. 4.2", conditions=(positive(),)),
            Param("m", 0.0146, unit="kg", doc="filament mass (14.6 g)", symbol="m", eq="Sec. 4.2", conditions=(positive(),)),
            Param("A", 2.9e-3, unit="m^2", doc="filament surface (printed '2.9 x 10 3')", symbol="A", eq="Sec. 4.2", conditions=(positive(),)),
            Param("eps", 0.97, unit="-", doc="blackness coefficient", symbol="epsilon", eq="Sec. 4.2", conditions=(positive(),)),
            Param("beta", 11.6, unit="W/(m^2 K)", doc="convective coefficient", symbol="beta", eq="Sec. 4.2", conditions=(positive(),)),
            Param("sigma", 5.67e-8, unit="W/(m^2 K^4)", doc="Stefan-Boltzmann constant", symbol="sigma", eq="Sec. 4.2", conditions=(positive(),)),
            Param("lam", 174.0, unit="W/(m K)", doc="lumped 'radiate heat transfer' coefficient", symbol="lambda", eq="Sec. 4.2", conditions=(positive(),)),
            Param("F", 1.0, unit="-", doc="angle factor", symbol="F", eq="Sec. 4.2", conditions=(positive(),)),
        ]
    )

    def dynamics(self, x, u, d, th):
        P = (th.U_I**2 / d.R) * (ca.sin(2.0 * u.alpha) / (2.0 * math.pi) + (math.pi - u.alpha) / math.pi)
        return (P - th.A * th.eps * th.sigma * th.F * x.T1**4) / (th.c * th.m + th.A * th.beta + th.lam)

    @staticmethod
    def true_input_gain(values=None) -> float:
        """Linear part of Eq. (3) in alpha: -U_I^2 / (pi R (c m + A beta + lambda)) [K/(s rad)]."""
        v = GTESTD.params.defaults() | dict(values or {})
        return -v["U_I"] ** 2 / (math.pi * 3.08 * (v["c"] * v["m"] + v["A"] * v["beta"] + v["lam"]))


class GTESTDTemperatureResistance(GTESTD):
    """GTESTD whose filament resistance follows its temperature, R = R0 (1 + c_R (T1 - T0)).

    The physically motivated reading of the Case III disturbance (docs/equations.md#s000-case3-resistance):
    0.0045 1/K is tungsten's temperature coefficient of resistance.  The disturbance input R is
    ignored here (kept so the plant has the same signals as :class:`GTESTD`).
    """

    name = "gtestd_tcr"
    title = "GTESTD with temperature-dependent filament resistance"
    # the range the linear resistance law is a model for (not from paper): R <= 0 below T0 - 1/c_R = 67 K
    states = (Signal("T1", "K", "quartz-lamp (filament) temperature", range=T1_TCR_RANGE, range_reason=T1_TCR_RANGE_REASON),)
    params = ParamSet(
        list(GTESTD.params)
        + [
            Param("R0", 3.08, unit="Ohm", doc="filament resistance at T0", symbol="R", eq="Sec. 4.2", conditions=(positive(),)),
            Param("c_R", 0.0045, unit="1/K", doc="temperature coefficient of resistance", symbol="-", eq="Case III", conditions=(), source="not from paper"),
            Param("T0", T0, unit="K", doc="reference temperature", symbol="T0", eq="Sec. 4.2", conditions=(positive(),)),
        ]
    )

    def dynamics(self, x, u, d, th):
        R = th.R0 * (1.0 + th.c_R * (x.T1 - th.T0))
        P = (th.U_I**2 / R) * (ca.sin(2.0 * u.alpha) / (2.0 * math.pi) + (math.pi - u.alpha) / math.pi)
        return (P - th.A * th.eps * th.sigma * th.F * x.T1**4) / (th.c * th.m + th.A * th.beta + th.lam)
