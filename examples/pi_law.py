"""A PI law with anti-windup, written with smcgen's blocks: a template for a law of your own.

    e = y_ref - y                                          (tracking error)
    I_k = I_(k-1) + Ts e_k                                 (integral, backward rectangle)
    v = Kp e + Ki I_k                                      (unlimited control)
    u = min(max(v, u_min), u_max)                          (actuator limits)
    I_k is kept (I_(k-1)) while v is beyond a limit and Ki e drives it further out   (anti-windup)

Structural options (fixed when the law is built): ``output`` (the plant output the law measures; its
inputs are ``<output>`` and ``<output>_ref``), ``setpoint`` (a number: a fixed set point, and then
``<output>`` is the only input), ``control`` (name of the control output), ``u_limits``
(``(u_min, u_max)`` or None), ``unit`` (unit of the output).  Gains ``Kp``, ``Ki`` are runtime
parameters (fields of the generated C parameter struct): other defaults with ``gains={...}``.

Conditions, for the plant model ``y = b / (s (s + a)) u`` (a motor position loop; ``a``, ``b`` are
assumptions, ``assume={...}`` or ``smcgen inspect --set a=...``): the closed loop without limits is
``s^3 + a s^2 + b Kp s + b Ki = 0``, Hurwitz (Routh) iff ``a > 0``, ``b Kp > 0``, ``b Ki > 0`` and
``a Kp > Ki``.

Several instances of the class live side by side with their own ``name=`` (and ``title=``)::

    PI(1e-3, name="motor_pi", output="theta", control="V", gains={"Kp": 2.0, "Ki": 10.0})
    PI(1e-3, name="motor_pi_soft", output="theta", control="V", gains={"Kp": 0.5, "Ki": 1.0})
"""
from __future__ import annotations

import math

import casadi as ca
import sympy as sp

from smcgen.core import CheckResult, Law, Param, ParameterError, ParamSet, Signal, positive
from smcgen.core.mathview import MathItem
from smcgen.laws.blocks.memory import integral, windup_freeze

GAINS = ParamSet([
    Param("Kp", 2.0, unit="(u units)/(y units)", doc="proportional gain", symbol="K_p", eq="PI law", conditions=(positive(),), source="user"),
    Param("Ki", 10.0, unit="(u units)/((y units) s)", doc="integral gain", symbol="K_i", eq="PI law", conditions=(positive(),), source="user"),
])
PLANT_MODEL = ParamSet([
    Param("a", 38.0, unit="1/s", doc="pole of the assumed plant b/(s (s + a))", symbol="a", eq="plant model", conditions=(positive(),), source="user"),
    Param("b", 1250.0, unit="(y units)/(s^2 u units)", doc="gain of the assumed plant b/(s (s + a))", symbol="b", eq="plant model",
          conditions=(positive(),), source="user"),
])


class PI(Law):
    """PI with conditional-integration anti-windup (see the module docstring)."""

    name = "pi"
    title = "PI with anti-windup"
    source = "PI law with conditional integration (textbook)"

    def __init__(self, Ts: float, name: str | None = None, title: str | None = None, gains: dict | None = None,
                 assume: dict | None = None, **options):
        super().__init__(Ts, name=name, title=title, **options)
        self.params = GAINS.with_defaults(gains, self.title, "gain")
        self.assumptions = PLANT_MODEL.with_defaults(assume, self.title, "assumption")
        y, unit = self.options["output"], self.options["unit"]
        self.inputs = (Signal(y, unit, "measured output"),) + (
            (Signal(f"{y}_ref", unit, "reference"),) if self.options["setpoint"] is None else ())
        self.outputs = (Signal(self.options["control"], "-", "control signal (limited)"),
                        Signal("e", unit, "tracking error y_ref - y"))

    @classmethod
    def default_options(cls):
        return {"output": "y", "setpoint": None, "control": "u", "u_limits": None, "unit": "-"}

    def validate_options(self):
        o = self.options
        if o["setpoint"] is not None and not (isinstance(o["setpoint"], (int, float)) and math.isfinite(o["setpoint"])):
            raise ParameterError(f"{self.title}: option setpoint = {o['setpoint']!r} violates setpoint a finite number")
        if o["u_limits"] is not None:
            lo, hi = (float(v) for v in o["u_limits"])
            if not lo < hi:
                raise ParameterError(f"{self.title}: option u_limits = {o['u_limits']!r} violates u_min < u_max")
            o["u_limits"] = (lo, hi)

    def define(self, b):
        o, p = self.options, b.p
        y = b.inp[o["output"]]
        ref = b.inp[f"{o['output']}_ref"] if o["setpoint"] is None else float(o["setpoint"])
        e = b.tag("e", ref - y, "PI law", "tracking error", "error")
        int_e = integral(b, "int_e", e)  # I_k = I_(k-1) + Ts e_k, committed below (anti-windup)
        v = b.tag("v", p.Kp * e + p.Ki * int_e.value, "PI law", "control before the limits", "control")
        lim = o["u_limits"]
        int_e.commit(windup_freeze(v, lim, p.Ki * e))  # no integration into a saturated actuator
        u = v if lim is None else ca.fmin(ca.fmax(v, lim[0]), lim[1])
        b.output(o["control"], u)
        b.output("e", e)

    def math(self):
        e, integral, v = sp.symbols("e I v", real=True)
        Kp, Ki, a, bb = sp.symbols("K_p K_i a b", positive=True)
        s = sp.Symbol("s")
        out = [
            ("control", sp.Eq(v, Kp * e + Ki * integral), "PI law"),
            ("integral", sp.Eq(sp.Symbol("I_k"), sp.Symbol("I_k-1") + sp.Symbol("T_s") * e), "backward rectangle"),
        ]
        if self.options["u_limits"] is not None:
            lo, hi = self.options["u_limits"]
            out += [("limited control", sp.Eq(sp.Symbol(self.options["control"]), sp.Min(sp.Max(v, lo), hi)), "actuator limits"),
                    MathItem("anti-windup", "I_k = I_(k-1) while v > u_max and Ki e > 0, or v < u_min and Ki e < 0",
                             "conditional integration", is_text=True)]
        out.append(("closed loop (no limits)", sp.Eq(s**3 + a * s**2 + bb * Kp * s + bb * Ki, 0), "plant b/(s (s + a))"))
        return out

    def conditions(self, values, assumptions=None):
        a = self.assumptions.resolve(f"{self.title} assumptions", assumptions)
        Kp, Ki = values["Kp"], values["Ki"]
        wc = math.sqrt(a["b"] * Kp)
        return [
            CheckResult("routh", "a Kp > Ki (Routh-Hurwitz of s^3 + a s^2 + b Kp s + b Ki)", "closed loop (no limits)",
                        a["a"] * Kp > Ki, value=a["a"] * Kp, bound=Ki, relation=">",
                        detail=f"a = {a['a']:g} 1/s, b = {a['b']:g}: a Kp = {a['a'] * Kp:g}, Ki = {Ki:g}",
                        latex=r"a K_p > K_i"),
            CheckResult("sampling", "Ts sqrt(b Kp) < 0.2 (the loop's fast mode is resolved at Ts)", "sampling",
                        self.Ts * wc < 0.2, value=self.Ts * wc, bound=0.2, required=False,
                        detail=f"sqrt(b Kp) = {wc:.4g} rad/s, Ts = {self.Ts:g} s"),
        ]

