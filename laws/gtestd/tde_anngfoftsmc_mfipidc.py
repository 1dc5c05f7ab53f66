"""Proposed TDE-ANNGFOFTSMC-MFIPIDC, seed 000 Eqs. (42)-(49)::

    s      = eta e + int_0^t Upsilon [ D^phi e + (1/iota) sig(e)^(p/q) ] dtau - eta e(0)       (30)
    g0_hat = W_hat^T H(x),  x = [e, edot],  dW_hat/dt = varsigma eta H(x) |s|                 (44), (46)
    alpha  = (1/chi) [ -G_hat + dT1*/dt + (kappa/eta + g0_hat) sign(s)
                       + (1/eta) Upsilon ( D^phi e + (1/iota) sig(e)^(p/q) ) ]                  (49)

H is the cubic-B-spline RBF activation of Eq. (45) (normaliser 4 h^2 as printed, option ``"h3"``),
centres o (Eq. 48, read row-wise with all signs as printed: the lost minus signs are not
recoverable, docs/equations.md#s000-rbf-centres) and widths h = [1, 2, 5, 8, 1, 3, 6, 2].  W_hat(0) = 0 (not given).

Readings of the garbled Eqs. (44)-(48) and Table 2, as structural options (defaults = the reading
above; every other value is not from the paper):

* ``centres``: :data:`CENTRES` (row-wise) or :data:`CENTRES_COLUMNWISE` (the 16 printed numbers
  taken as eight consecutive [o_1i, o_2i] pairs), or any 2 x 8 array (e.g. a sign pattern);
* ``widths``: :data:`WIDTHS`, or e.g. ``WIDTHS**2`` (the printed h read as h^2);
* ``bspline_norm``: ``"h2"`` (printed 4 h^2) or ``"h3"`` (standard 4 h^3);
* ``adaptation``: ``"eta_abs_s"`` (varsigma eta H |s|, the form the proof (53) uses),
  ``"abs_s_over_eta"`` (varsigma H |s| / eta) or ``"eta_s"`` (varsigma eta H s);
* ``W0``: the initial value of every weight (default 0);
* ``input_scale``: ``(X_e, X_edot)``; the network sees ``x = [e / X_e, edot / X_edot]``
  (default ``(1, 1)``: the unscaled x of Eq. 46).
``switching="sat"`` is the Case I saturation variant (docs/equations.md#s000-sat, confidence low).
``discretisation="implicit"`` (not from paper, docs/implicit.md) takes the backward-Euler sign of the one-step
model ``s_(k+1) = s_k - Ts (kappa + eta g0_hat) sw`` (the closed loop below with G_tilde = 0; g0_hat its value at k,
the adaptation explicit): ``sw = clip(s_k / (Ts (kappa + eta g0_hat)), -1, 1)``; it needs ``switching="sign"``
and a non-negative weight law (``g0_hat >= 0``, so the gain is at least kappa > 0).

Closed loop with perfect knowledge of the TDE error: ds/dt = -eta G_tilde - (kappa + eta g0_hat) sign(s).
Stability (Eqs. 50-55): V = s^2/2 + W_tilde^T W_tilde / (2 varsigma) gives
dV/dt <= (eta sigma_a - kappa)|s|, i.e. the condition sigma_a,max < kappa / eta
(see :mod:`smcgen.laws.gtestd.analysis`).
"""
from __future__ import annotations

import numpy as np

from smcgen.core.law import Option
from smcgen.core.params import Param, ParamSet, ParameterError, positive
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.adaptive import RATE_FORMS, bspline_rbf_gain
from smcgen.laws.blocks.memory import AntiWindup, windup_freeze
from smcgen.laws.blocks.switching import check_discretisation, switching_function
from smcgen.laws.gtestd.common import ALPHA, ERROR, GTESTDTDELaw, G_HAT, errors, limit, tde
from smcgen.laws.gtestd.tde_gfoftsmc_mfipidc import (PQ, SAT_PARAMS, SURFACE_OPTION_DOCS, SURFACE_PARAMS, surface, surface_options, switch,
                                                     validate_surface_options)
from smcgen.laws.gtestd.analysis import ASSUMPTIONS, ProposedAnalysis
import sympy as sp
from smcgen.laws.gtestd import equations as m

__all__ = ["TDEANNGFOFTSMCMFIPIDC"]

CENTRES = np.array(
    [
        [1.0, 1.0, 0.0, 0.0153, 0.0214, 0.0153, 0.0, 0.0153],
        [3.0, 2.0, 0.023, 0.1016, 0.0, 0.016, 0.023, 0.016],
    ]
)
CENTRES_COLUMNWISE = CENTRES.reshape(-1).reshape(8, 2).T.copy()
WIDTHS = np.array([1.0, 2.0, 5.0, 8.0, 1.0, 3.0, 6.0, 2.0])


class TDEANNGFOFTSMCMFIPIDC(GTESTDTDELaw):
    """TDE-ANNGFOFTSMC-MFIPIDC: the TDE-GFOFTSMC-MFIPIDC with the B-spline RBF network's adaptive switching gain, Eqs. (30), (42)-(49), Table 2."""

    name = "gtestd_tde_anngfoftsmc_mfipidc"
    title = "TDE-ANNGFOFTSMC-MFIPIDC"
    source = "seed 000, Eqs. (30), (42)-(49), Table 2"
    outputs = (
        ALPHA,
        ERROR,
        Signal("s", "K", "sliding variable (Eq. 30)"),
        G_HAT,
        Signal("g0_hat", "K/s", "adaptive switching gain W_hat^T H(x) (Eq. 44)"),
    )
    params = ParamSet(
        SURFACE_PARAMS
        + [Param("varsigma", 0.6, unit="-", doc="adaptation rate", symbol="varsigma", eq="Eq. 44, Table 2", conditions=(positive(),))]
        + SAT_PARAMS,
        [PQ],
    )

    option_docs = SURFACE_OPTION_DOCS + (
        Option("bspline_norm", "B-spline normaliser: h2 = 4 h^2 as printed, h3 = 4 h^3 (Eq. 45, docs/equations.md#s000-bspline-norm)"),
        Option("centres", "RBF centres o, rows e and edot (Eq. 48, docs/equations.md#s000-rbf-centres)"),
        Option("widths", "RBF widths h (Eq. 47)"),
        Option("adaptation", "weight law: eta_abs_s = varsigma eta H |s| (Eq. 44), abs_s_over_eta, eta_s"),
        Option("W0", "initial value of every RBF weight (Eq. 44)"),
        Option("input_scale", "(X_e, X_edot): the network sees [e / X_e, edot / X_edot] (Eq. 46)"),
        Option("discretisation", "explicit sign(s_k) or implicit (backward-Euler sign, docs/equations.md#sall-implicit)",
               applies=lambda o: o["discretisation"] != "explicit"),
    )

    @property
    def assumptions(self):
        return ASSUMPTIONS

    @classmethod
    def default_options(cls):
        return {**surface_options(), "bspline_norm": "h2", "centres": CENTRES, "widths": WIDTHS,
                "adaptation": "eta_abs_s", "W0": 0.0, "input_scale": (1.0, 1.0), "discretisation": "explicit"}

    def validate_options(self):
        validate_surface_options(self)
        if self.options["bspline_norm"] not in ("h2", "h3"):
            raise ParameterError(
                f"{self.title}: option bspline_norm = {self.options['bspline_norm']!r} violates bspline_norm in ('h2', 'h3') (Eq. 45)"
            )
        o = self.options
        if o["adaptation"] not in RATE_FORMS:
            raise ParameterError(f"{self.title}: option adaptation = {o['adaptation']!r} violates adaptation in {RATE_FORMS} (Eq. 44)")
        if not (isinstance(o["W0"], (int, float)) and np.isfinite(o["W0"])):
            raise ParameterError(f"{self.title}: option W0 = {o['W0']!r} violates W0 finite (initial RBF weight, Eq. 44)")
        sc = o["input_scale"]
        try:
            sc = tuple(float(v) for v in sc)
        except (TypeError, ValueError):
            sc = ()
        if len(sc) != 2 or not all(np.isfinite(v) and v > 0 for v in sc):
            raise ParameterError(f"{self.title}: option input_scale = {o['input_scale']!r} violates (X_e, X_edot) both > 0 and finite (Eq. 46)")
        o["input_scale"] = sc
        if check_discretisation(self.title, o["discretisation"]) == "implicit":
            if o["switching"] != "sign":
                raise ParameterError(f"{self.title}: option switching = {o['switching']!r} violates switching = 'sign' with "
                                     "discretisation = 'implicit'")
            if o["adaptation"] == "eta_s" or o["W0"] < 0:
                raise ParameterError(f"{self.title}: option adaptation = {o['adaptation']!r}, W0 = {o['W0']!r} violates "
                                     "g0_hat >= 0 (adaptation in ('eta_abs_s', 'abs_s_over_eta'), W0 >= 0) with discretisation = 'implicit'")

    def define(self, b):
        e, edot = errors(b)
        est = tde(b, self)
        p = b.p
        o = self.options
        aw = AntiWindup(b, o["alpha_limits"])
        # the surface integral moves alpha through (kappa/eta + g0_hat) sw(s) / chi: push sign of 1/chi
        s, bracket = surface(self, b, e, aw=aw, push_gain=1.0 / p.chi)
        x = [e, edot] if o["input_scale"] == (1.0, 1.0) else [e / o["input_scale"][0], edot / o["input_scale"][1]]
        gain = bspline_rbf_gain(b, "W_hat", x, s, p.varsigma, p.eta, o["centres"], o["widths"], o["bspline_norm"],
                                rate_form=o["adaptation"], w0=o["W0"])
        g0_hat = gain.g0
        if o["discretisation"] == "implicit":
            sw = switching_function(b, "sign", s, discretisation="implicit", gain=p.kappa + p.eta * g0_hat)
        else:
            sw = switch(self, b, s)
        alpha = (-est.estimate + b.inp.T1_ref_dot + (p.kappa / p.eta + g0_hat) * sw + bracket / p.eta) / p.chi
        b.tag("alpha", alpha, eq="Eq. 49", doc="firing angle before the actuator limits", role="control")
        # conditional adaptation: H >= 0, so the update raises g0_hat and moves alpha by sw/chi per unit
        gain.commit(windup_freeze(alpha, o["alpha_limits"], sw / p.chi))
        aw.commit(alpha)
        alpha = limit(alpha, o["alpha_limits"])
        est.commit(alpha)
        b.output("alpha", alpha)
        b.output("e", e)
        b.output("s", s)
        b.output("G_hat", est.estimate)
        b.output("g0_hat", g0_hat)

    def math(self):
        kappa, varsigma = sp.symbols("kappa varsigma", positive=True)
        g0h, What, H, Wdot = sp.symbols("ghat_0 What H(x) Whatdot", real=True)
        eta, bracket, surface = m.gfoftsm_surface()
        der = self.analysis().derived
        if self.options["discretisation"] == "implicit":  # backward-Euler sign (docs/equations.md#sall-implicit)
            sw_row = m.switching("switching law (implicit)", kappa / eta + g0h,
                                 sp.Function("sat")(m.s / (sp.Symbol("T_s", positive=True) * (kappa + eta * g0h))),
                                 "docs/equations.md#sall-implicit")
        else:
            sw_row = m.switching("switching law", kappa / eta + g0h, m.sw_function(self), "Eq. 49")
        rows = [
            m.error(), m.tde_estimate(), *surface,
            ("adaptive gain", sp.Eq(g0h, What * H), "Eq. 44 (W_hat^T H(x))"),
            ("adaptation law", sp.Eq(Wdot, varsigma * eta * H * sp.Abs(m.s)), "Eq. 46"),
            ("equivalent law", sp.Eq(m.alpha_eq, (-m.Ghat + m.T1dot_ref + sp.Symbol("B") / eta) / m.chi), "Eq. 49"),
            sw_row, m.control(),
            ("Lyapunov function", sp.Eq(m.V, m.s**2 / 2 + sp.Abs(sp.Symbol("Wtilde")) ** 2 / (2 * varsigma)), "Eq. 50"),
            ("Lyapunov derivative (derived)", sp.Eq(m.Vdot, der["Vdot_abs"]), "Eq. 51-53, from the law graph"),
        ]
        eta_V = der["eta_V"]
        if eta_V is not None and not sp.sympify(eta_V).has(sp.nan):  # the explicit sign's margin; not derived for the implicit layer
            rows.append(("Lyapunov bound (derived)", sp.Le(m.Vdot, -eta_V * sp.Abs(m.s)), "Eq. 55, from the law graph"))
        else:
            rows.append(("Lyapunov bound (derived)", r"\text{no bound: the derived } \dot V \text{ is not bounded by } -\eta|s| "
                         r"\text{ (smcgen inspect: negative\_definite)}", "Eq. 55, from the law graph"))
        return rows

    def analysis(self):
        return ProposedAnalysis(self, self.plant)
