"""TDE-GFOFTSMC-MFIPIDC with a known disturbance bound g0 (intermediate design), seed 000 Eq. (41)::

    s     = eta e + int_0^t Upsilon [ D^phi e + (1/iota) sig(e)^(p/q) ] dtau - eta e(0)      (30)
    alpha = (1/chi) [ -G_hat + dT1*/dt ] + 1/(chi eta) Upsilon [ D^phi e + (1/iota) sig(e)^(p/q) ]
            + (1/chi) (kappa/eta + g0) sign(s)                                                  (41)

The paper derives this law but does not simulate it; g0 is not given (NOT FROM PAPER default 100 K/s, the
same bound that ``smcgen inspect`` assumes for |G_tilde|; the measured |G_tilde| is reported by
``smcgen run`` and is far larger, see the case study's stability-assumption table).
delta(e) cancels between Eq. (27) and Eq. (33).  Fractional order ``phi`` and GL memory ``L`` are
structural options.  p, q: the paper asks for odd integers but its own Table 2 has p = 4;
``sig`` keeps e^(p/q) real and sign-preserving for any p > q > 0, so only integrality is enforced.
"""
from __future__ import annotations

from smcgen.core.law import Option
from smcgen.core.params import Param, ParamSet, ParameterError, Relation, positive, positive_integer
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.memory import AntiWindup
from smcgen.laws.blocks.soe import SOE
from smcgen.laws.blocks.surfaces import gfoftsm_surface
from smcgen.laws.blocks.switching import switching_function
from smcgen.laws.gtestd.common import ALPHA, CHI, ERROR, GTESTDTDELaw, G_HAT, TDE_OPTION_DOCS, TDE_OPTIONS, check_alpha_limits, errors, limit, tde
import sympy as sp
from smcgen.laws.gtestd import equations as m
from smcgen.laws.gtestd.analysis import BOUND_ASSUMPTIONS, GFOFTSMCAnalysis

__all__ = ["surface_options", "validate_surface_options", "switch", "surface", "TDEGFOFTSMCMFIPIDC"]

SURFACE_PARAMS = [
    CHI,
    Param("kappa", 50.0, unit="K/s", doc="reaching gain", symbol="kappa", eq="Eq. 34, Table 2", conditions=(positive(),)),
    Param("eta", 0.02, unit="-", doc="surface gain on e", symbol="eta", eq="Eq. 30, Table 2", conditions=(positive(),)),
    Param("Upsilon", 1.2, unit="-", doc="surface gain on the fractional bracket", symbol="Upsilon", eq="Eq. 30, Table 2", conditions=(positive(),)),
    Param("iota", 0.0007, unit="-", doc="terminal divisor", symbol="iota", eq="Eq. 30, Table 2", conditions=(positive(),)),
    Param("p", 4.0, unit="-", doc="terminal exponent numerator", symbol="p", eq="Eq. 30, Table 2", conditions=(positive_integer(),)),
    Param("q", 3.0, unit="-", doc="terminal exponent denominator", symbol="q", eq="Eq. 30, Table 2", conditions=(positive_integer(),)),
]
PQ = Relation("p > q > 0", ("p", "q"), lambda p, q: p > q > 0, "Eq. 30")
SAT_PARAMS = [
    Param("varpi", 0.6, unit="-", doc="saturation design parameter", symbol="varpi", eq="Case I", conditions=(positive(),)),
    Param("Delta", 0.001, unit="K", doc="boundary-layer thickness", symbol="Delta", eq="Case I", conditions=(positive(),)),
]


def surface_options():
    # fractional: "gl" (Grunwald-Letnikov, memory L), "oustaloup" (order oustaloup_N on oustaloup_band rad/s),
    # or "soe" / SOE(J0=..., tol=..., memory="window" | "infinite") (GL with a sum-of-exponentials tail)
    """Default structural options of the laws with the global fractional-order surface (Eq. 30)."""
    return {**TDE_OPTIONS, "phi": 0.5, "L": 1000, "switching": "sign", "fractional": "gl", "oustaloup_N": 4,
            "oustaloup_band": (1e-2, 1e3)}


def _gl(o):
    """The memory L applies: GL, or the SOE operator over an L-sample window."""
    f = o["fractional"]
    return f in ("gl", "soe") or (isinstance(f, SOE) and f.memory == "window")


def _oustaloup(o):
    return o["fractional"] == "oustaloup"


SURFACE_OPTION_DOCS = TDE_OPTION_DOCS + (
    Option("phi", "fractional order of D^phi e (Eq. 30)"),
    Option("L", "Grunwald-Letnikov memory (window) of D^phi [samples] (docs/equations.md#sall-gl)", applies=_gl),
    Option("switching", "switching function: sign, sat (Case I) or sat_linear (Eq. 49, docs/equations.md#s000-sat)"),
    Option("fractional", "method of D^phi: gl (Grunwald-Letnikov), oustaloup or soe (GL with a sum-of-exponentials tail)"),
    Option("oustaloup_N", "Oustaloup zero/pole pairs (docs/equations.md#sall-oustaloup)", applies=_oustaloup),
    Option("oustaloup_band", "Oustaloup band [rad/s] (docs/equations.md#sall-oustaloup)", applies=_oustaloup),
)


def validate_surface_options(law):
    """Check the surface's structural options of ``law`` (one-line error naming the one that fails)."""
    o = law.options
    o["alpha_limits"] = check_alpha_limits(law.title, o["alpha_limits"])
    if not (isinstance(o["phi"], (int, float)) and 0 < o["phi"] < 1):
        raise ParameterError(f"{law.title}: option phi = {o['phi']!r} violates 0 < phi < 1 (Eq. 30, Table 2)")
    if not (isinstance(o["L"], int) and o["L"] >= 1):
        raise ParameterError(f"{law.title}: option L = {o['L']!r} violates L positive integer (GL memory length)")
    if not (isinstance(o["fractional"], SOE) or o["fractional"] in ("gl", "oustaloup", "soe")):
        raise ParameterError(
            f"{law.title}: option fractional = {o['fractional']!r} violates fractional in ('gl', 'oustaloup', 'soe') or SOE(...) (Eq. 30)"
        )
    if o["switching"] not in ("sign", "sat", "sat_linear"):
        raise ParameterError(
            f"{law.title}: option switching = {o['switching']!r} violates switching in ('sign', 'sat', 'sat_linear') (Eq. 49, Case I)"
        )


def switch(law, b, s):
    """The switching function the law's option ``switching`` names (Eq. 49, Case I)."""
    return switching_function(b, law.options["switching"], s, b.p.varpi, b.p.Delta)


def surface(law, b, e, aw=None, push_gain=None):
    """The GFOFTSMS of Eq. (30) with the law's gains and structural options: ``(s, bracket)``."""
    p, o = b.p, law.options
    return gfoftsm_surface(b, "gfoftsm", e, p.eta, p.Upsilon, p.iota, p.p / p.q, o["phi"], o["L"], fractional=o["fractional"],
                           N=o["oustaloup_N"], band=o["oustaloup_band"], aw=aw, push_gain=push_gain)


class TDEGFOFTSMCMFIPIDC(GTESTDTDELaw):
    """TDE-GFOFTSMC-MFIPIDC: time-delay estimation, global fractional-order terminal sliding surface and model-free iPID, Eqs. (27)-(41)."""

    name = "gtestd_tde_gfoftsmc_mfipidc"
    title = "TDE-GFOFTSMC-MFIPIDC"
    source = "seed 000, Eqs. (27)-(41)"
    outputs = (
        ALPHA,
        ERROR,
        Signal("s", "K", "sliding variable (Eq. 30)"),
        G_HAT,
    )
    params = ParamSet(
        SURFACE_PARAMS
        + [Param("g0", 100.0, unit="K/s", doc="bound on |G_tilde| (Assumption 5)", symbol="g0", eq="Eq. 38", conditions=(positive(),), source="not from paper")]
        + SAT_PARAMS,
        [PQ],
    )

    option_docs = SURFACE_OPTION_DOCS

    @classmethod
    def default_options(cls):
        return surface_options()

    def validate_options(self):
        validate_surface_options(self)

    def define(self, b):
        e, _ = errors(b)
        est = tde(b, self)
        p = b.p
        aw = AntiWindup(b, self.options["alpha_limits"])
        # the surface integral moves alpha through (kappa/eta + g0) sw(s) / chi: push sign of 1/chi
        s, bracket = surface(self, b, e, aw=aw, push_gain=1.0 / p.chi)
        alpha = (-est.estimate + b.inp.T1_ref_dot) / p.chi + bracket / (p.chi * p.eta) + (p.kappa / p.eta + p.g0) * switch(self, b, s) / p.chi
        b.tag("alpha", alpha, eq="Eq. 41", doc="firing angle before the actuator limits", role="control")
        aw.commit(alpha)
        alpha = limit(alpha, self.options["alpha_limits"])
        est.commit(alpha)
        b.output("alpha", alpha)
        b.output("e", e)
        b.output("s", s)
        b.output("G_hat", est.estimate)

    def math(self):
        kappa, g0 = sp.symbols("kappa g_0", positive=True)
        eta, bracket, surface = m.gfoftsm_surface()
        return [
            m.error(), m.tde_estimate(), *surface,
            ("equivalent law", sp.Eq(m.alpha_eq, (-m.Ghat + m.T1dot_ref) / m.chi + sp.Symbol("B") / (m.chi * eta)), "Eq. 41"),
            m.switching("switching law", kappa / eta + g0, m.sw_function(self), "Eq. 41"), m.control(), m.lyapunov_s(),
        ]

    @property
    def assumptions(self):
        return BOUND_ASSUMPTIONS

    def analysis(self):
        return GFOFTSMCAnalysis(self, self.plant)
