"""Proposed AFSTA-FONTSM, seed 001 Eqs. (7), (9), (10), (15)::

    u = Mbar ( xd'' + alpha1 D^{l1+1}[sig(e)^s1] + alpha2 D^{l2}[sig(e)^s2]
               + k1_hat sig(s)^(1/2) + k2 sig(s)^p - omega ) + u(t - Dt) - Mbar x''(t - Dt)      (15)
    domega/dt = -(k3_hat / 2) sign(s)                       (FSTA of Eq. 8 with the adaptive gains)
    dk1_hat/dt = (eta1/sqrt 2) sign(|s| - mu)  if k1_hat > k_m or |s| > mu,   0 otherwise       (9)
    k3_hat = 2 eps k1_hat + 2 eps k2 eps1^(p - 1/2)                                             (10)

(Eq. 10 prints "2ek2": ``e`` is a typo for epsilon, confirmed by Eq. 35.)  The time-varying gain
k3_hat sits *inside* the integral (``omega_(k+1) = omega_k - Ts (k3_hat_k/2) sign(s_k)``), as the
analysis of Eqs. (8), (23) uses it (docs/equations.md#s001-afsta-k3, confidence medium); option ``k3_placement="outside"`` is the
literal (15), ``(k3_hat/2) int sign(s) dt``.  k1_hat starts at k_m (not given in the paper) and is
integrated by explicit Euler, so it may dip below k_m by at most Ts eta1/sqrt 2 = 2.1e-3 once.

``discretisation="implicit"`` (not from paper, docs/implicit.md) takes the backward-Euler FSTA step of
:func:`.blocks.reaching.implicit_reaching` with the one-step model ``s_(k+1) = s_k + Ts ds/dt`` (the TDE and
the equivalent part of Eq. 15 cancel the rest): ``k1_hat``, ``k3_hat`` at k and ``k2 sig(s)^p`` explicit;
it needs ``k3_placement="inside"``.

Section 4.1: k_m = 190, k2 = 0.1, p = 1.5, mu = 0.00025, eps1 = 0.1, eps = 0.006, eta1 = 30.
Stability conditions (P of Eq. 32, Q of Eq. 34 under Eq. 35, gain condition Eq. 11, T_f of
Eq. 12, t0 of Eq. 13): :mod:`smcgen.laws.pda.analysis`.
"""
from __future__ import annotations

import math

import casadi as ca

from smcgen.core.law import Option
from smcgen.core.params import Condition, Param, ParamSet, ParameterError, Relation, positive
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.reaching import implicit_reaching, reaching_law, twisting_state
from smcgen.laws.blocks.switching import check_discretisation, sign
from smcgen.laws.pda.common import COMMON_OPTION_DOCS, COMMON_OPTIONS, COMMON_PARAMS, PDALaw
from smcgen.laws.pda.analysis import AFSTA_ASSUMPTIONS, AFSTAAnalysis
from smcgen.laws.pda.common import common_math

__all__ = ["AFSTAFONTSM"]

PARAMS = [
    Param("k_m", 190.0, unit="(mm/s)^(1/2)/s", doc="lower bound of k1_hat (and its initial value)", symbol="k_m", eq="Eq. 9, Sec. 4.1", conditions=(positive(),)),
    Param("k2", 0.1, unit="(mm/s)^(1-p)/s", doc="gain of sig(s)^p", symbol="k2", eq="Eq. 15, Sec. 4.1", conditions=(positive(),)),
    Param("p", 1.5, unit="-", doc="power of the fixed-time term", symbol="p", eq="Eq. 8, Sec. 4.1", conditions=(Condition("> 1", lambda v: v > 1),)),
    Param("mu", 0.00025, unit="mm/s", doc="adaptation threshold on |s|", symbol="mu", eq="Eq. 9, Sec. 4.1", conditions=(positive(),)),
    Param("eps1", 0.1, unit="mm/s", doc="Step-1 boundary |s| = eps1", symbol="epsilon1", eq="Eq. 10, 12, Sec. 4.1", conditions=(positive(),)),
    Param("eps", 0.006, unit="-", doc="k3_hat coupling epsilon", symbol="epsilon", eq="Eq. 10, Sec. 4.1", conditions=(positive(),)),
    Param("eta1", 30.0, unit="(mm/s)^(1/2)/s^2", doc="adaptation rate (dk1_hat/dt = eta1/sqrt 2)", symbol="eta1", eq="Eq. 9, Sec. 4.1", conditions=(positive(),)),
]




class AFSTAFONTSM(PDALaw):
    """AFSTA-FONTSM: the fractional-order nonsingular terminal sliding mode with the adaptive fast super-twisting reaching law, Eqs. (7)-(10), (15)."""

    name = "pda_afsta_fontsm"
    title = "AFSTA-FONTSM"
    source = "seed 001, Eqs. (7)-(10), (15), Section 4.1"
    extra_outputs = (
        Signal("k1_hat", "(mm/s)^(1/2)/s", "adaptive gain k1_hat (Eq. 9, Fig. 8c)"),
        Signal("k3_hat", "1/s^2", "adaptive gain k3_hat (Eq. 10, Fig. 8d)"),
        Signal("omega", "mm/s^2", "super-twisting state omega"),
    )
    params = ParamSet(COMMON_PARAMS + PARAMS, [Relation("eps1 >= mu", ("eps1", "mu"), lambda e1, m: e1 >= m, "Eq. 9-12")])
    exponents = ("sigma1", "sigma2", "p")

    option_docs = COMMON_OPTION_DOCS + (
        Option("k3_placement", "k3_hat inside the integral (Eqs. 8, 23) or outside (literal Eq. 15), docs/equations.md#s001-afsta-k3"),
        Option("discretisation", "explicit (forward Euler, the paper's) or implicit (backward-Euler FSTA step, "
               "docs/equations.md#sall-implicit)", applies=lambda o: o["discretisation"] != "explicit"),
    )

    @property
    def assumptions(self):
        return AFSTA_ASSUMPTIONS

    @classmethod
    def default_options(cls):
        return {**COMMON_OPTIONS, "k3_placement": "inside", "discretisation": "explicit"}

    def validate_options(self):
        super().validate_options()
        if self.options["k3_placement"] not in ("inside", "outside"):
            raise ParameterError(
                f"{self.title}: option k3_placement = {self.options['k3_placement']!r} violates k3_placement in ('inside', 'outside') (Eq. 15)"
            )
        if check_discretisation(self.title, self.options["discretisation"]) == "implicit" and self.options["k3_placement"] != "inside":
            raise ParameterError(f"{self.title}: option k3_placement = {self.options['k3_placement']!r} violates "
                                 "k3_placement = 'inside' with discretisation = 'implicit'")

    def reaching(self, b, s, aw):
        p = b.p
        k1 = b.state("k1_hat", 1, "k_m", doc="adaptive gain k1_hat (Eq. 9), starts at k_m")
        b.tag("k1_hat", k1, eq="Eq. 9", doc="adaptive gain k1_hat", role="adaptive_gain")
        active = ca.logic_or(k1 > p.k_m, ca.fabs(s) > p.mu)
        rate = ca.if_else(active, (p.eta1 / math.sqrt(2.0)) * sign(ca.fabs(s) - p.mu), 0.0)  # Eq. (9)
        aw.update("k1_hat", k1, k1 + b.Ts * rate)  # adaptive gain: frozen while u is limited
        pp = self.exponent(p, "p")
        k3 = b.tag("k3_hat", 2.0 * p.eps * k1 + 2.0 * p.eps * p.k2 * p.eps1 ** (pp - 0.5), eq="Eq. 10",
                   doc="adaptive gain k3_hat", role="adaptive_gain")  # Eq. (10)
        if self.options["k3_placement"] == "inside":
            st = twisting_state(b, "omega")
            step = implicit_reaching if self.options["discretisation"] == "implicit" else reaching_law
            sdot, wdot = step(b, "fsta", s, st.omega, k1, p.k2, k3, pp, powers=self.options["powers"])
            st.commit(wdot, aw, -1.0)  # R = -ds/dt contains -omega
            omega = st.omega
        else:
            int_sign = b.state("int_sign_s", 1, 0.0, doc="int sign(s) dt (literal Eq. 15)")
            # omega = -(k3/2) int_sign: R contains +(k3/2) int_sign, k3 > 0
            aw.update("int_sign_s", int_sign, int_sign + b.Ts * sign(s), sign(s))
            omega = -(k3 / 2.0) * int_sign
            sdot, _ = reaching_law(b, "fsta", s, omega, k1, p.k2, k3, pp, powers=self.options["powers"])
        b.tag("omega", omega, eq="Eq. 8, 15", doc="super-twisting state omega", role="intermediate")
        return -sdot, {"k1_hat": k1, "k3_hat": k3, "omega": omega}

    def math(self):
        if self.options["k3_placement"] == "inside":
            R, eq = r"R = \hat k_1 \mathrm{sig}(s)^{1/2} + k_2 \mathrm{sig}(s)^p + \int_0^t \tfrac{\hat k_3}{2}\,\mathrm{sign}(s)\,d\tau", "Eq. 15 (k3_hat inside)"
        else:
            R, eq = r"R = \hat k_1 \mathrm{sig}(s)^{1/2} + k_2 \mathrm{sig}(s)^p + \tfrac{\hat k_3}{2}\int_0^t \mathrm{sign}(s)\,d\tau", "Eq. 15 (literal)"
        return common_math(R, eq) + [
            ("adaptive gain k1", r"\dot{\hat k}_1 = \tfrac{\eta_1}{\sqrt 2}\,\mathrm{sign}(|s|-\mu)\ \text{if}\ \hat k_1 > k_m \lor |s| > \mu,\ 0\ \text{otherwise}", "Eq. 9"),
            ("adaptive gain k3", r"\hat k_3 = 2\varepsilon \hat k_1 + 2\varepsilon k_2 \varepsilon_1^{p-1/2}", "Eq. 10"),
            ("Lyapunov function", r"V_0 = z^T P z,\ z = [\mathrm{sig}(s)^{1/2}, \omega]^T,\ P = \begin{bmatrix}\lambda+4\varepsilon^2 & -2\varepsilon\\ -2\varepsilon & 1\end{bmatrix}", "Eq. 32"),
        ]

    def analysis(self):
        return AFSTAAnalysis(self, self.plant)
