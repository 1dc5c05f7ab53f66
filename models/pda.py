"""Piezoelectric displacement amplifier (PDA), seed 001 Eq. (1), with Bouc-Wen hysteresis.

Model (seed 001 Eq. 1; the paper gives no numbers except the PDA mass 0.096 kg)::

    m_eff x'' + c x' + k x = T_em (u_a - h) - f_p                                   (1)
    u_a' = (u - u_a) / tau_a                                (voltage amplifier, first order)
    h'   = A_bw u_a' - B_bw |u_a'| h - C_bw u_a' |h|          (Bouc-Wen hysteresis, in volts)

with ``m_eff = m + m_load(t)``.  Units: displacement ``x`` in **millimetres** (docs/equations.md#s001-units:
only mm keeps the paper's Mbar = 0.004 inside the TDE bound 0 < Mbar / (m/T_em) < 2), velocity in
mm/s, voltages in V, forces in N, masses in kg; ``x'' [mm/s^2] = 1000 (force [N]) / m_eff``.

Decisions (every value is *not from paper*; docs/equations.md#s001-plant-values):

* ``m = 0.05 kg`` effective moving mass of the output stage (the whole PDA weighs 0.096 kg; a
  flexure amplifier moves only part of it);
* first resonance ``f_n = 50 Hz`` -> ``k = m (2 pi 50)^2 = 4935 N/m``;
* damping ratio ``zeta = 0.15`` -> ``c = 2 zeta sqrt(k m) = 4.71 N s/m`` (aluminium flexure, lightly damped);
* static gain 1 um/V (~100 um stroke at ~100-150 V) -> ``T_em = k * 1e-6 m/V = 4.935e-3 N/V``;
  then ``m / T_em = 1.013e-2 V s^2/mm`` and ``Mbar / (m / T_em) = 0.39`` (TDE stable, bound 2);
* f_n = 50 Hz and 1 um/V are the reading that the case study's documented plant sweep picks by a rule
  stated before the sweep was run (:data:`smcgen.cases.pda.study.DEFAULT_RULE`); the earlier stand-in,
  f_n = 100 Hz (``k = 1.974e4 N/m``, ``c = 9.42 N s/m``, ``T_em = 0.01974 N/V``, ratio 1.58), is run
  beside it, labelled;
* Bouc-Wen ``A_bw = 0.3, B_bw = 0.02 1/V, C_bw = 0.005 1/V``: a common PEA fit, ``max |h| ~ A/(B+C) = 12 V``,
  i.e. about 8 % of 150 V;
* the Bouc-Wen model needs the rate of the voltage across the stack, which a zero-order-hold DAC
  does not have; the voltage amplifier is therefore modelled as a first-order lag with
  ``tau_a = 1/(2 pi 5 kHz)`` (a typical PEA amplifier small-signal bandwidth; the lag is part of the
  "unmodelled" dynamics the TDE absorbs).  This state is a decision of smcgen (docs/equations.md#s001-plant-values);
* sensitivity (measured with the 100 Hz stand-in, cos T = 1 s scene, MSTA-FONTSM): a 20 kHz amplifier instead of
  5 kHz halves the RMSE (0.45 -> 0.19 um), because the lag feeds the one-sample TDE error; the
  TDE ratio depends only on the resonance and the static gain K_s (m/T_em = 1/(K_s omega_n^2), the mass
  cancels): Mbar/(m/T_em) = Mbar K_s omega_n^2 = 0.39 at 50 Hz, 0.77 at 70 Hz, 1.58 at 100 Hz, i.e. the
  resonance decides on which side of 1 the TDE runs and whether an added load helps or hurts it;
* ``f_p`` and the load mass ``m_load`` are exogenous disturbance inputs (arrays per sample).
  Scene 4 adds the load to the moving mass; the load's weight is *not* applied (the PDA axis is
  taken horizontal, the paper does not say), so ``f_p = 0`` in every scene unless a caller sets it.
"""
from __future__ import annotations

import math

import casadi as ca

from smcgen.core.params import Param, ParamSet, nonnegative, positive
from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

__all__ = ["F_N", "PDA_TOTAL_MASS", "X_RANGE", "PDA", "PDACreep"]

M_EFF = 0.05
F_N = 50.0  # Hz: the reading picked by smcgen.cases.pda.study.DEFAULT_RULE (the earlier stand-in: 100 Hz)
ZETA = 0.15
K_STIFF = M_EFF * (2.0 * math.pi * F_N) ** 2
C_DAMP = 2.0 * ZETA * math.sqrt(K_STIFF * M_EFF)
T_EM = K_STIFF * 1e-6
TAU_A = 1.0 / (2.0 * math.pi * 5000.0)
PDA_TOTAL_MASS = 0.096  # kg, seed 001 Section 4 (the only plant number the paper gives)

NFP = "not from paper"

# Declared physical range of the measured displacement (not from paper; a law rejects a reading outside it).
X_RANGE = (-1.0, 1.0)
X_RANGE_REASON = "6.7 x the model's stroke at the amplifier's 150 V (1 um/V at rest): beyond it the flexure has failed"


class PDA(Plant):
    """The piezoelectric displacement amplifier with Bouc-Wen hysteresis, Eq. (1) (parameters: docs/equations.md#s001-plant-values)."""

    name = "pda"
    title = "Piezoelectric displacement amplifier (PDA) with Bouc-Wen hysteresis"
    source = "seed 001, Eq. (1); parameters docs/equations.md#s001-plant-values (not from paper)"
    states = (
        Signal("x", "mm", "output displacement"),
        Signal("v", "mm/s", "output velocity"),
        Signal("ua", "V", "voltage across the stack (amplifier output)"),
        Signal("h", "V", "Bouc-Wen hysteresis term"),
    )
    x0 = (0.0, 0.0, 0.0, 0.0)
    inputs = (Signal("u", "V", "amplifier command voltage"),)
    disturbances = (
        Signal("m_load", "kg", "load mass carried by the output (scene 4)"),
        Signal("f_p", "N", "unmodelled disturbance force f_p (Eq. 1)"),
    )
    d_nominal = (0.0, 0.0)
    outputs = (Signal("x", "mm", "measured displacement (laser sensor)", range=X_RANGE, range_reason=X_RANGE_REASON),)
    params = ParamSet(
        [
            Param("m", M_EFF, unit="kg", doc="effective moving mass (PDA total 0.096 kg)", symbol="m", eq="Eq. 1", conditions=(positive(),), source=NFP),
            Param("c", C_DAMP, unit="N s/m", doc="damping, zeta = 0.15", symbol="c", eq="Eq. 1", conditions=(nonnegative(),), source=NFP),
            Param("k", K_STIFF, unit="N/m", doc=f"stiffness, f_n = {F_N:g} Hz", symbol="k", eq="Eq. 1", conditions=(positive(),), source=NFP),
            Param("T_em", T_EM, unit="N/V", doc="electromechanical conversion coefficient, 1 um/V static", symbol="T_em", eq="Eq. 1", conditions=(positive(),), source=NFP),
            Param("tau_a", TAU_A, unit="s", doc="voltage-amplifier time constant (5 kHz)", symbol="tau_a", eq="-", conditions=(positive(),), source=NFP),
            Param("A_bw", 0.3, unit="-", doc="Bouc-Wen A", symbol="A", eq="Eq. 1 (h)", conditions=(nonnegative(),), source=NFP),
            Param("B_bw", 0.02, unit="1/V", doc="Bouc-Wen B", symbol="B", eq="Eq. 1 (h)", conditions=(nonnegative(),), source=NFP),
            Param("C_bw", 0.005, unit="1/V", doc="Bouc-Wen C", symbol="C", eq="Eq. 1 (h)", conditions=(), source=NFP),
        ]
    )

    def dynamics(self, x, u, d, th):
        m_eff = th.m + d.m_load
        force = th.T_em * (x.ua - x.h) - d.f_p  # N
        a = (1000.0 * force - th.c * x.v - th.k * x.x) / m_eff  # mm/s^2 (c v and k x in N * 1000)
        uadot = (u.u - x.ua) / th.tau_a
        hdot = th.A_bw * uadot - th.B_bw * ca.fabs(uadot) * x.h - th.C_bw * uadot * ca.fabs(x.h)
        return ca.vertcat(x.v, a, uadot, hdot)

    @staticmethod
    def nominal_inertia(values=None, m_load: float = 0.0) -> float:
        """m_eff / T_em in V s^2/mm, the 'true Mbar' the TDE gain is compared with (0 < Mbar/this < 2)."""
        v = PDA.params.defaults() | dict(values or {})
        return (v["m"] + m_load) / v["T_em"] / 1000.0


class PDACreep(PDA):
    """The PDA of :class:`PDA` with one linear creep element (not from paper).

    Creep of a piezo stack -- the slow drift of the displacement after a voltage change -- is
    modelled, as in the linear creep models of the PEA literature (a spring-damper element in
    series with the stack), by one first-order element acting on the stack's effective voltage::

        force = T_em (u_a - h + v_c) - f_p
        v_c'  = (gamma_c (u_a - h) - v_c) / tau_c

    so that after a voltage step the static displacement grows by the fraction ``gamma_c`` with time
    constant ``tau_c`` (x(t) = K_s u (1 + gamma_c (1 - exp(-t/tau_c))) at low frequency).  Piezo
    stacks creep by about 1-2 % of the displacement per time decade; over the 0.1-4 s of the seed 001
    scenes that is 2-3 %, i.e. ``gamma_c`` = 0.03 with ``tau_c`` = 1 s.  The TDE sees v_c only through
    its change over one sample.
    """

    name = "pda_creep"
    title = "Piezoelectric displacement amplifier (PDA) with Bouc-Wen hysteresis and creep"
    source = "seed 001, Eq. (1) (the paper names creep, gives no model); creep element not from paper"
    states = PDA.states + (Signal("vc", "V", "creep element: equivalent voltage of the slow drift"),)
    x0 = PDA.x0 + (0.0,)
    params = ParamSet(
        list(PDA.params)
        + [
            Param("gamma_c", 0.03, unit="-", doc="creep fraction of the static displacement", symbol="gamma_c", eq="-", conditions=(nonnegative(),), source=NFP),
            Param("tau_c", 1.0, unit="s", doc="creep time constant", symbol="tau_c", eq="-", conditions=(positive(),), source=NFP),
        ]
    )

    def dynamics(self, x, u, d, th):
        m_eff = th.m + d.m_load
        v_eff = x.ua - x.h
        force = th.T_em * (v_eff + x.vc) - d.f_p  # N
        a = (1000.0 * force - th.c * x.v - th.k * x.x) / m_eff  # mm/s^2
        uadot = (u.u - x.ua) / th.tau_a
        hdot = th.A_bw * uadot - th.B_bw * ca.fabs(uadot) * x.h - th.C_bw * uadot * ca.fabs(x.h)
        vcdot = (th.gamma_c * v_eff - x.vc) / th.tau_c
        return ca.vertcat(x.v, a, uadot, hdot, vcdot)
