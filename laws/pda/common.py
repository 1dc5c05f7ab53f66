"""Signals, options, TDE and the FONTSM front end shared by the four PDA laws of seed 001.

Every law has the form (Eqs. 14-19)::

    u = Mbar ( xd'' + alpha1 D^{lambda1+1}[sig(e)^sigma1] + alpha2 D^{lambda2}[sig(e)^sigma2] + R ) + H_hat

where ``R = -ds/dt`` of the law's reaching law (:mod:`.blocks.reaching`) and the TDE (Eqs. 4-6)::

    H_hat = u(t - Dt) - Mbar x''(t - Dt),   x''(t - Dt) = [x(t) - 2 x(t - Dt) + x(t - 2 Dt)] / Dt^2

Units (docs/equations.md#s001-units): x, e in mm, s in mm/s, u in V, Mbar in V s^2/mm.

Discretisation decisions (not from paper):

* ``e = xd - x`` and ``e' = xd' - (x_k - x_(k-1))/Ts`` (backward difference of the measurement,
  0 at the first sample; the reference rate xd' is exogenous, so a step reference injects no impulse);
* ``x''(t - Dt)`` is the spine's TDE block, order 2, ``"central"`` scheme with d = nu/Ts = 1 (Eq. 6);
  it is used as soon as the three samples exist (k >= 2, i.e. t >= 2 Dt; Eq. 6 says t > 2 Dt),
  before that ``x'' = 0`` and ``H_hat = u(t - Dt)``;
* the optional first-order low-pass filter on ``x''(t - Dt)`` that the paper recommends without
  specifying it: option ``lpf_hz`` (None = off, the default; no measurement noise is simulated),
  ``xf_k = xf_(k-1) + a (x''_k - xf_(k-1))``, ``a = 1 - exp(-2 pi f_c Ts)``;
* fractional operators: Grunwald-Letnikov with memory ``L = 200`` samples (20 ms at 10 kHz).  The
  orders 0.01 / -0.01 make D^{lambda1} and D^{lambda2-1} almost the identity; truncating the memory
  changes them by a few per cent (e.g. the weight sum of D^{-0.01} grows like L^{0.01}); L is an option;
* the command is limited to ``u_limits = (-20, 150) V`` (typical PEA amplifier); the TDE memory holds
  the limited (applied) value, and while u is limited the super-twisting state omega is frozen when
  its update would drive u further out and the adaptive gains are frozen altogether (conditional
  integration, :class:`.blocks.memory.AntiWindup`, docs/equations.md#sall-actuator-limits);
* the super-twisting integral states advance by forward Euler (:func:`.blocks.reaching.twisting_state`).
"""
from __future__ import annotations

import dataclasses
import math

import casadi as ca

from smcgen.core.law import Law, Option
from smcgen.core.params import Param, ParamSet, ParameterError, in_range, positive
from smcgen.core.symbolic import Signal
from smcgen.models.pda import PDA, X_RANGE

from smcgen.laws.blocks.fontsm import fontsm_surface
from smcgen.laws.blocks.memory import AntiWindup, backward_difference, check_limits
from smcgen.laws.blocks.powers import check_powers
from smcgen.laws.blocks.tde import delay_samples, tde_estimate
from smcgen.laws.pda.analysis import FONTSMAnalysis

__all__ = ["INPUTS", "PDALaw", "common_math"]

# Input ranges (not from paper): the measurement's is the plant output's; a step outside them is rejected.
INPUTS = (
    dataclasses.replace(PDA.outputs[0], doc="measured displacement"),
    Signal("xd", "mm", "desired displacement x_d", range=X_RANGE, range_reason="a target the output can reach: the range of x"),
    Signal("xd_dot", "mm/s", "desired velocity dx_d/dt", range=(-1e3, 1e3),
           range_reason="the range of x at 100 Hz (the highest resonance of the case study's PDA plants, "
                        "40-100 Hz): 2 pi 100 Hz x 1 mm = 628 mm/s, rounded up"),
    Signal("xd_ddot", "mm/s^2", "desired acceleration d2x_d/dt2", range=(-1e6, 1e6),
           range_reason="the range of x at 100 Hz: (2 pi 100 Hz)^2 x 1 mm = 3.9e5 mm/s^2, rounded up"),
)

COMMON_OUTPUTS = (
    Signal("u", "V", "command voltage (after the voltage limits)"),
    Signal("e", "mm", "tracking error x_d - x"),
    Signal("s", "mm/s", "FONTSM sliding variable (Eq. 7)"),
    Signal("H_hat", "V", "TDE estimate of the lumped term H (Eq. 5)"),
)

COMMON_PARAMS = [
    Param("Mbar", 0.004, unit="V s^2/mm", doc="TDE gain Mbar = m / T_em_hat (x in mm: docs/equations.md#s001-units)", symbol="Mbar",
          eq="Eq. 3-5, Sec. 4.1", conditions=(positive(),)),
    Param("alpha1", 1.0, unit="-", doc="FONTSM gain alpha1", symbol="alpha1", eq="Eq. 7, Sec. 4.1", conditions=(positive(),)),
    Param("alpha2", 1.0, unit="-", doc="FONTSM gain alpha2", symbol="alpha2", eq="Eq. 7, Sec. 4.1", conditions=(positive(),)),
    Param("sigma1", 0.95, unit="-", doc="FONTSM power sigma1", symbol="sigma1", eq="Eq. 7, Sec. 4.1", conditions=(in_range(0.0, 1.0),)),
    Param("sigma2", 0.95, unit="-", doc="FONTSM power sigma2", symbol="sigma2", eq="Eq. 7, Sec. 4.1", conditions=(in_range(0.0, 1.0),)),
]

COMMON_OPTIONS = {"lambda1": 0.01, "lambda2": 0.99, "L": 200, "nu": 1e-4, "lpf_hz": None, "u_limits": (-20.0, 150.0),
                  "fractional": "gl", "chains": 4, "powers": "pow"}
COMMON_OPTION_DOCS = (
    Option("lambda1", "fractional order lambda1 (Eq. 7)"),
    Option("lambda2", "fractional order lambda2 (Eq. 7)"),
    Option("L", "Grunwald-Letnikov memory [samples] (docs/equations.md#sall-gl)"),
    Option("fractional", "method of the four fractional operators: gl (Grunwald-Letnikov, the paper's) or soe "
                         "(GL with a sum-of-exponentials tail, window L or infinite memory)"),
    Option("chains", "interleaved partial sums of each Grunwald-Letnikov dot product (summation order, docs/performance.md)",
           applies=lambda o: o["fractional"] == "gl"),
    Option("powers", "reading of the powers sig(e)^sigma_i (and FSTA's sig(s)^p): pow (the paper's), exp_log "
                     "(exp(c log|x|), one log per base) or fixed (the exponents fixed at generation to their defaults, "
                     "c = k/2 as products of |x| and sqrt|x|, others exp_log; docs/equations.md#sall-powers)",
           applies=lambda o: o["powers"] != "pow"),
    Option("nu", "TDE delay Dt [s] (Eqs. 4-6)"),
    Option("lpf_hz", "first-order low-pass filter of x''(t - Dt) [Hz]", none="off"),
    Option("u_limits", "command limits [V]; none: not limited (docs/equations.md#sall-actuator-limits)"),
)


class PDALaw(Law):
    """Base of the four FONTSM controllers; a subclass writes :meth:`reaching`."""

    case = "pda"
    inputs = INPUTS
    n_control = 1
    extra_outputs: tuple = ()
    option_docs = COMMON_OPTION_DOCS
    assumptions = ParamSet([])
    exponents: tuple = ("sigma1", "sigma2")  # the exponent parameters that option powers = "fixed" fixes
    fixed_params: dict = {}  # {name: value} fixed at generation (powers = "fixed"); empty otherwise

    @classmethod
    def default_options(cls):
        return dict(COMMON_OPTIONS)

    def validate_options(self):
        o = self.options
        for nm in ("lambda1", "lambda2"):
            v = o[nm]
            if not (isinstance(v, (int, float)) and 0.0 < v < 1.0):
                raise ParameterError(f"{self.title}: option {nm} = {v!r} violates 0 < {nm} < 1 (Eq. 7)")
        if not (isinstance(o["L"], int) and o["L"] >= 2):
            raise ParameterError(f"{self.title}: option L = {o['L']!r} violates L integer >= 2 (GL memory length)")
        c = o["chains"]
        if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 64:
            raise ParameterError(f"{self.title}: option chains = {c!r} violates chains integer in [1, 64] (GL summation order)")
        if check_powers(self.title, o["powers"]) == "fixed":
            self._fix_exponents()
        self.d = delay_samples(o["nu"], self.Ts, self.title, "Eq. 4-6")
        if o["lpf_hz"] is not None and not (isinstance(o["lpf_hz"], (int, float)) and o["lpf_hz"] > 0 and math.isfinite(o["lpf_hz"])):
            raise ParameterError(f"{self.title}: option lpf_hz = {o['lpf_hz']!r} violates lpf_hz > 0 or None (Sec. 2, low-pass filter)")
        o["u_limits"] = check_limits(self.title, "u_limits", o["u_limits"])

    def _fix_exponents(self) -> None:
        """Fix the exponent parameters to their defaults (option powers = "fixed"): the step reads the numbers,
        and the parameter check refuses any other value (their fields stay in the parameter struct, unread)."""
        base = type(self).params
        fixed = {n: float(base[n].default) for n in self.exponents}

        def fix(p):  # the closed range [v, v]: the text every checker of a condition reads (an FMU's too)
            v = fixed[p.name]
            return dataclasses.replace(
                p, doc=f"{p.doc} (fixed at generation, not read by the step)", eq=f"{p.eq}; fixed at generation: option powers = fixed",
                conditions=tuple(p.conditions) + (in_range(v, v, lo_open=False, hi_open=False),), tunable=False)

        self.params = ParamSet([fix(p) if p.name in fixed else p for p in base], list(base.relations))
        self.fixed_params = fixed

    def exponent(self, p, name: str):
        """The exponent parameter ``name`` in the step: its fixed value under ``powers = "fixed"``, its symbol otherwise.

        Parameters
        ----------
        p : Vars
            The builder's parameter symbols (``b.p``).
        name : str
            The parameter (one of :attr:`exponents`).
        """
        return self.fixed_params[name] if name in self.fixed_params else p[name]

    @property
    def outputs(self):
        return COMMON_OUTPUTS + tuple(self.extra_outputs)

    # --- to be written by a law ------------------------------------------------------------
    def reaching(self, b, s, aw):
        """``(R, diagnostics)``: the reaching term of u/Mbar and the extra outputs {name: expr}.

        The law's integral and adaptive states go through ``aw`` (:class:`.blocks.memory.AntiWindup`):
        u contains ``+Mbar R``, so a state whose update raises R pushes u up."""
        raise NotImplementedError

    def define(self, b):
        p, o, w = b.p, self.options, b.inp
        e = b.tag("e", w.xd - w.x, eq="Eq. 7", doc="tracking error x_d - x", role="error")
        edot = b.tag("edot", w.xd_dot - backward_difference(b, "x", w.x), eq="Eq. 7",
                     doc="error rate dx_d/dt - (x(k) - x(k-1))/Ts", role="error")
        # fractional: "gl" (the paper's), "soe" or SOE(...) (blocks.fontsm)
        fo = fontsm_surface(b, "fontsm", e, edot, p.alpha1, p.alpha2, self.exponent(p, "sigma1"), self.exponent(p, "sigma2"),
                            o["lambda1"], o["lambda2"], o["L"],
                            o["fractional"], o["chains"], o["powers"])
        s = fo.s
        est = tde_estimate(b, "tde", w.x, 1.0 / p.Mbar, self.d, order=2, scheme="central")
        xdd = ca.if_else(est.valid, est.derivative, 0.0)  # Eq. (6)
        if o["lpf_hz"] is not None:
            a = 1.0 - math.exp(-2.0 * math.pi * float(o["lpf_hz"]) * self.Ts)
            xf = b.state("xdd_lpf", 1, 0.0, doc="low-pass filtered x''(t - Dt)")
            xdd = xf + a * (xdd - xf)
            b.update("xdd_lpf", xdd)
        H_hat = b.tag("H_hat", est.u_line.read(self.d) - p.Mbar * xdd, eq="Eq. 5",
                      doc="TDE estimate u(t - Dt) - Mbar x''(t - Dt)", role="estimate")  # Eq. (5)
        lim = o["u_limits"]
        aw = AntiWindup(b, lim)
        R, diag = self.reaching(b, s, aw)
        b.tag("R", R, eq="Eqs. 15-19", doc="reaching term (-ds/dt of the reaching law)", role="switching")
        u = b.tag("u", p.Mbar * (w.xd_ddot + fo.terms_sdot + R) + H_hat, eq="Eqs. 14-19",
                  doc="command voltage before the voltage limits", role="control")  # Eqs. (14)-(19)
        aw.commit(u)
        if lim is not None:
            u = ca.fmin(ca.fmax(u, float(lim[0])), float(lim[1]))
        est.commit(u)
        b.output("u", u)
        b.output("e", e)
        b.output("s", s)
        b.output("H_hat", H_hat)
        for k, v in diag.items():
            b.output(k, v)

    analysis_class = FONTSMAnalysis  # the analysis whose paper_form is this law's reaching law (a subclass inherits it)

    def analysis(self):
        return self.analysis_class(self, self.plant)


def common_math(reaching_latex: str, eq: str) -> list:
    """Readable equations shared by the four FONTSM laws (LaTeX), for ``smcgen inspect`` and the report."""
    return [
        ("error", r"e = x_d - x,\quad \dot e = \dot x_d - (x_k - x_{k-1})/T_s", "Eq. 7"),
        ("FONTSM manifold", r"s = \dot e + \alpha_1 D^{\lambda_1}[\mathrm{sig}(e)^{\sigma_1}] + \alpha_2 D^{\lambda_2-1}[\mathrm{sig}(e)^{\sigma_2}]", "Eq. 7"),
        ("TDE", r"\hat H = u(t-\Delta t) - \bar M \ddot x(t-\Delta t),\quad \ddot x(t-\Delta t) = \frac{x(t) - 2x(t-\Delta t) + x(t-2\Delta t)}{\Delta t^2}", "Eqs. 5-6"),
        ("control", r"u = \bar M\left(\ddot x_d + \alpha_1 D^{\lambda_1+1}[\mathrm{sig}(e)^{\sigma_1}] + \alpha_2 D^{\lambda_2}[\mathrm{sig}(e)^{\sigma_2}] + R\right) + \hat H", "Eq. 14"),
        ("reaching term", reaching_latex, eq),
    ]
