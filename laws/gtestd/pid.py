"""Traditional PID baseline, seed 000 Eq. (63)::

    alpha = K_tp e + K_ti int e dt + K_td D(e)

Sign decision (docs/equations.md#s000-pid-sign, confidence medium): Table 4 prints 0.1, 0.2, 0.05, but the plant's input gain
is negative (-28.4 K/(s rad)), so positive gains are positive feedback; the defaults are the
printed magnitudes with a minus sign, and the condition "gains < 0" is enforced.

The derivative ``D(e)`` (structural options; the paper names a Simulink PID but gives neither):

* ``derivative="filtered"`` (default, not from paper): the first-order filtered derivative
  N s / (s + N) of a Simulink PID block, filter coefficient ``N`` (default 100, the block's default),
  discretised by ``filter_method`` (default ``"backward_euler"``: its pole 1/(1 + N Ts) is stable for
  every N Ts and it tends to the unfiltered difference as N -> infinity; ``"forward_euler"`` is the
  discrete PID block's default, ``"tustin"`` the bilinear form);
* ``derivative="unfiltered"`` (hazard): ``edot = dT1*/dt - (T1_k - T1_(k-1)) / Ts``.  Its loop
  through the plant slope has the pole -K_td dTdot1/dalpha, up to -2.8 for the paper's K_td, so it
  diverges within 1 ms (:class:`smcgen.laws.gtestd.analysis.PIDAnalysis` derives the loop from this law's graph).
"""
from __future__ import annotations

import math

import sympy as sp

from smcgen.core.law import Law, Option
from smcgen.core.params import Param, ParameterError, ParamSet, negative
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.memory import integral, windup_freeze
from smcgen.laws.gtestd.common import ALPHA_LIMITS, INPUTS, check_alpha_limits, errors, limit
from smcgen.laws.gtestd import equations as m
from smcgen.laws.gtestd.analysis import PIDAnalysis, PLANT_ASSUMPTIONS
from smcgen.laws.blocks.pid import FILTER_METHODS, filtered_derivative

__all__ = ["PID", "PIDRetuned"]

DERIVATIVES = ("filtered", "unfiltered")


class PID(Law):
    """The PID baseline, Eq. (63), with the gains of Table 4."""

    name = "gtestd_pid"
    title = "PID"
    case = "gtestd"
    source = "seed 000, Eq. (63), Table 4"
    inputs = INPUTS
    option_docs = (
        ALPHA_LIMITS,
        Option("derivative", "derivative D(e): filtered N s/(s + N) or unfiltered backward difference (docs/equations.md#s000-pid)"),
        Option("N", "derivative filter coefficient [1/s]", applies=lambda o: o["derivative"] == "filtered"),
        Option("filter_method", "discretisation of the derivative filter", applies=lambda o: o["derivative"] == "filtered"),
    )
    outputs = (Signal("alpha", "rad", "firing angle"), Signal("e", "K", "tracking error"))
    params = ParamSet(
        [
            Param("K_tp", -0.1, unit="rad/K", doc="proportional gain (Table 4 magnitude, sign restored)", symbol="K_tp", eq="Eq. 63, Table 4", conditions=(negative(),)),
            Param("K_ti", -0.2, unit="rad/(K s)", doc="integral gain", symbol="K_ti", eq="Eq. 63, Table 4", conditions=(negative(),)),
            Param("K_td", -0.05, unit="rad s/K", doc="derivative gain", symbol="K_td", eq="Eq. 63, Table 4", conditions=(negative(),)),
        ]
    )

    @classmethod
    def default_options(cls):
        # derivative "filtered" with N = 100: not from paper (Simulink PID block default); "unfiltered": hazard
        return {"alpha_limits": None, "derivative": "filtered", "N": 100.0, "filter_method": "backward_euler"}

    def validate_options(self):
        o = self.options
        o["alpha_limits"] = check_alpha_limits(self.title, o["alpha_limits"])
        if o["derivative"] not in DERIVATIVES:
            raise ParameterError(f"{self.title}: option derivative = {o['derivative']!r} violates derivative in {DERIVATIVES} (Eq. 63)")
        if o["filter_method"] not in FILTER_METHODS:
            raise ParameterError(f"{self.title}: option filter_method = {o['filter_method']!r} violates filter_method in {FILTER_METHODS}")
        N = o["N"]
        if not (isinstance(N, (int, float)) and not isinstance(N, bool) and math.isfinite(N) and N > 0):
            raise ParameterError(f"{self.title}: option N = {N!r} violates N > 0 and finite (derivative filter N s/(s + N))")
        o["N"] = float(N)
        if o["filter_method"] == "forward_euler" and o["derivative"] == "filtered" and not N * self.Ts < 2.0:
            raise ParameterError(
                f"{self.title}: option N = {N!r} violates N Ts < 2 (forward-Euler filter pole 1 - N Ts inside the unit circle, Ts = {self.Ts!r})"
            )

    def define(self, b):
        o = self.options
        if o["derivative"] == "filtered":
            e = b.inp.T1_ref - b.inp.T1
            edot = filtered_derivative(b, "D_e", e, o["N"], o["filter_method"])
        else:
            e, edot = errors(b)
        p = b.p
        lim = o["alpha_limits"]
        int_e = integral(b, "int_e", e)
        alpha = b.tag("alpha", p.K_tp * e + p.K_ti * int_e.value + p.K_td * edot, eq="Eq. 63",
                      doc="firing angle before the actuator limits", role="control")
        int_e.commit(windup_freeze(alpha, lim, p.K_ti * e))  # anti-windup when alpha is limited
        b.output("alpha", limit(alpha, lim))
        b.output("e", e)

    def math(self):
        Kp, Ki, Kd = sp.symbols("K_tp K_ti K_td", negative=True)
        out = [m.error(), ("control (no switching part)", sp.Eq(m.alpha, Kp * m.e + Ki * m.integral(m.e) + Kd * m.edot), "Eq. 63")]
        if self.options["derivative"] == "filtered":
            s, N = sp.symbols("s N", positive=True)
            out.append(("filtered derivative (not from paper)", sp.Eq(sp.Symbol("D(s)") / sp.Symbol("E(s)"), N * s / (s + N)),
                        f"Simulink PID block structure, N = {self.options['N']:g}, {self.options['filter_method']}"))
        return out

    @property
    def assumptions(self):
        return PLANT_ASSUMPTIONS

    def analysis(self):
        return PIDAnalysis(self, self.plant)


class PIDRetuned(PID):
    """PID with the derivative gain re-tuned to K_td = -0.01 (labelled re-tuned set, NOT the paper's).

    Why: with the measured derivative, alpha_k depends on K_td (T_k - T_(k-1))/Ts and hence on
    alpha_(k-1) through the plant slope dTdot/dalpha in [-56.9, 0] K/(s rad) (Eq. 3).  The loop gain
    of that fast loop is K_td * dTdot/dalpha, up to 0.05 * 56.9 = 2.8 > 1 for the paper's K_td = -0.05,
    so the unfiltered one-sample difference diverges with the paper's gains (measured: within 1 ms at
    Ts = 2e-5 s; with the filtered derivative of :class:`PID` they track).  K_td = -0.01 keeps it at <= 0.57.  K_tp and K_ti keep the paper's magnitudes.  This variant keeps the unfiltered
    derivative (``derivative="unfiltered"`` by default); the paper's gains with the filtered
    derivative are :class:`PID`.
    """

    @classmethod
    def default_options(cls):
        return {**PID.default_options(), "derivative": "unfiltered"}

    name = "gtestd_pid_retuned"
    title = "PID (re-tuned K_td)"
    params = ParamSet(
        [
            PID.params["K_tp"],
            PID.params["K_ti"],
            Param("K_td", -0.01, unit="rad s/K", doc="derivative gain, re-tuned (paper: -0.05)", symbol="K_td", eq="Eq. 63", conditions=(negative(),), source="not from paper"),
        ]
    )
