"""TDE-GTSMC-MFIPIDC baseline, seed 000 Eqs. (65)-(67)::

    s     = e + int_0^t mu sig(e)^(n/m) dtau - e(0)                     (65)
    alpha = (1/chi) [ -G_hat + dT1*/dt + kappa sign(s) + mu sig(e)^(n/m) ]  (67)

With perfect TDE, ds/dt = -G_tilde - kappa sign(s) (66).  ``sig`` keeps the sign of e for the even
n = 4 of Table 3 (docs/equations.md#s000-gtsmc).  The IPID term delta(e) of the "MFIPIDC" name cancels
exactly in this family (Eq. 27 + Eq. 33), so K_p, K_i, K_d are not parameters of this law.
"""
from __future__ import annotations


from smcgen.core.params import Param, ParamSet, positive, positive_integer
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.memory import AntiWindup
from smcgen.laws.blocks.surfaces import gtsm_surface
from smcgen.laws.blocks.switching import switching_function
from smcgen.laws.gtestd.common import ALPHA, CHI, ERROR, GTESTDTDELaw, G_HAT, errors, limit, tde
import sympy as sp
from smcgen.laws.gtestd import equations as m
from smcgen.laws.gtestd.analysis import BOUND_ASSUMPTIONS, GTSMCAnalysis

__all__ = ["TDEGTSMCMFIPIDC"]


class TDEGTSMCMFIPIDC(GTESTDTDELaw):
    """TDE-GTSMC-MFIPIDC: the integer-order global terminal sliding-mode comparison law, Eqs. (18), (65)-(67), Table 3."""

    name = "gtestd_tde_gtsmc_mfipidc"
    title = "TDE-GTSMC-MFIPIDC"
    source = "seed 000, Eqs. (18), (65)-(67), Table 3"
    outputs = (
        ALPHA,
        ERROR,
        Signal("s", "K", "sliding variable (Eq. 65)"),
        G_HAT,
    )
    params = ParamSet(
        [
            CHI,
            Param("kappa", 5000.0, unit="K/s", doc="switching gain", symbol="kappa", eq="Eq. 66, Table 3", conditions=(positive(),)),
            Param("mu", 5e-5, unit="-", doc="terminal gain", symbol="mu", eq="Eq. 65, Table 3", conditions=(positive(),)),
            Param("n", 4.0, unit="-", doc="terminal exponent numerator", symbol="n", eq="Eq. 65, Table 3", conditions=(positive_integer(),)),
            Param("m", 3.0, unit="-", doc="terminal exponent denominator", symbol="m", eq="Eq. 65, Table 3", conditions=(positive_integer(),)),
        ]
    )

    def define(self, b):
        e, _ = errors(b)
        est = tde(b, self)
        p = b.p
        aw = AntiWindup(b, self.options["alpha_limits"])
        # the surface integral moves alpha through kappa sign(s) / chi: its push has the sign of 1/chi
        s, term = gtsm_surface(b, "gtsm", e, p.mu, p.n / p.m, aw, 1.0 / p.chi)
        alpha = (-est.estimate + b.inp.T1_ref_dot + p.kappa * switching_function(b, "sign", s) + term) / p.chi
        b.tag("alpha", alpha, eq="Eq. 67", doc="firing angle before the actuator limits", role="control")
        aw.commit(alpha)
        alpha = limit(alpha, self.options["alpha_limits"])
        est.commit(alpha)
        b.output("alpha", alpha)
        b.output("e", e)
        b.output("s", s)
        b.output("G_hat", est.estimate)

    def math(self):
        mu, kappa, n, mm = sp.symbols("mu kappa n m", positive=True)
        term = mu * m.sig(m.e) ** (n / mm)
        return [
            m.error(), m.tde_estimate(),
            ("sliding surface", sp.Eq(m.s, m.e + m.integral(term) - m.e0), "Eq. 65"),
            ("equivalent law", sp.Eq(m.alpha_eq, (-m.Ghat + m.T1dot_ref + term) / m.chi), "Eq. 67"),
            m.switching("switching law", kappa, sp.sign(m.s), "Eq. 67"), m.control(), m.lyapunov_s(),
            ("Lyapunov derivative", sp.Eq(m.Vdot, sp.expand(m.s * (-m.Gtilde - kappa * sp.sign(m.s))).subs(m.s * sp.sign(m.s), sp.Abs(m.s))),
             "Eq. 66"),
        ]

    @property
    def assumptions(self):
        return BOUND_ASSUMPTIONS

    def analysis(self):
        return GTSMCAnalysis(self, self.plant)
