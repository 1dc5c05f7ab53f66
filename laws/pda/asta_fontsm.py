"""Baseline ASTA-FONTSM (ref. [41]), seed 001 Eqs. (19)-(21)::

    dk1_hat/dt = -theta1  if k1_hat >= k1_max
               = -theta2  if k1_min < k1_hat < k1_max and |s| < Delta                 (20)
               = +theta1  if k1_hat <= k1_min, or k1_min < k1_hat < k1_max and |s| >= Delta
    k2_hat = theta3 k1_hat                                                             (21)

(the dot of (20) is lost in the print: its right-hand sides are rates.)  The printed (19) has
``k2_hat sign(s)``; ASTA is the adaptive STA of Table 1 (``domega/dt = -k2 sign(s)``), so the default
(``variant="sta"``, docs/equations.md#s001-asta, confidence medium) is::

    u = Mbar ( xd'' + FO terms + k1_hat sig(s)^(1/2) + int k2_hat sign(s) dt ) + TDE

``variant="literal"`` is the printed (19).  k1_hat(0) = k1_min (not given), explicit Euler.
Section 4.1: k1_min = 190, k1_max = 220, Delta = 0.00025, theta1 = 25, theta2 = 50, theta3 = 0.012.
"""
from __future__ import annotations

import casadi as ca

from smcgen.core.law import Option
from smcgen.core.params import Param, ParamSet, ParameterError, Relation, positive
from smcgen.core.symbolic import Signal, sig

from smcgen.laws.blocks.reaching import reaching_law, twisting_state
from smcgen.laws.blocks.switching import sign
from smcgen.laws.pda.common import COMMON_OPTION_DOCS, COMMON_OPTIONS, COMMON_PARAMS, PDALaw
from smcgen.laws.pda.analysis import ASTAAnalysis
from smcgen.laws.pda.common import common_math

__all__ = ["ASTAFONTSM"]


class ASTAFONTSM(PDALaw):
    """ASTA-FONTSM: the FONTSM surface with the adaptive super-twisting reaching law, Eqs. (7), (19)-(21)."""

    name = "pda_asta_fontsm"
    analysis_class = ASTAAnalysis  # paper_form: the law's reaching law
    title = "ASTA-FONTSM"
    source = "seed 001, Eqs. (7), (19)-(21), Section 4.1"
    extra_outputs = (
        Signal("k1_hat", "(mm/s)^(1/2)/s", "adaptive gain k1_hat (Eq. 20)"),
        Signal("k2_hat", "mm/s^3", "adaptive gain k2_hat = theta3 k1_hat (Eq. 21)"),
        Signal("omega", "mm/s^2", "super-twisting state omega = -int k2_hat sign(s)"),
    )
    params = ParamSet(
        COMMON_PARAMS
        + [
            Param("k1_min", 190.0, unit="(mm/s)^(1/2)/s", doc="lower bound of k1_hat", symbol="k1min", eq="Eq. 20, Sec. 4.1", conditions=(positive(),)),
            Param("k1_max", 220.0, unit="(mm/s)^(1/2)/s", doc="upper bound of k1_hat", symbol="k1max", eq="Eq. 20, Sec. 4.1", conditions=(positive(),)),
            Param("Delta", 0.00025, unit="mm/s", doc="adaptation threshold on |s|", symbol="Delta", eq="Eq. 20, Sec. 4.1", conditions=(positive(),)),
            Param("theta1", 25.0, unit="(mm/s)^(1/2)/s^2", doc="increase / upper-bound decrease rate", symbol="theta1", eq="Eq. 20, Sec. 4.1", conditions=(positive(),)),
            Param("theta2", 50.0, unit="(mm/s)^(1/2)/s^2", doc="decrease rate inside |s| < Delta", symbol="theta2", eq="Eq. 20, Sec. 4.1", conditions=(positive(),)),
            Param("theta3", 0.012, unit="(mm/s)^(1/2)/s", doc="ratio k2_hat / k1_hat", symbol="theta3", eq="Eq. 21, Sec. 4.1", conditions=(positive(),)),
        ],
        [Relation("k1_min < k1_max", ("k1_min", "k1_max"), lambda a, c: a < c, "Eq. 20")],
    )

    option_docs = COMMON_OPTION_DOCS + (
        Option("variant", "sta (the adaptive STA of Table 1) or literal (the printed Eq. 19), docs/equations.md#s001-asta"),
    )

    @classmethod
    def default_options(cls):
        return {**COMMON_OPTIONS, "variant": "sta"}

    def validate_options(self):
        super().validate_options()
        if self.options["variant"] not in ("sta", "literal"):
            raise ParameterError(f"{self.title}: option variant = {self.options['variant']!r} violates variant in ('sta', 'literal') (Eq. 19)")

    def reaching(self, b, s, aw):
        p = b.p
        k1 = b.state("k1_hat", 1, "k1_min", doc="adaptive gain k1_hat (Eq. 20), starts at k1_min")
        b.tag("k1_hat", k1, eq="Eq. 20", doc="adaptive gain k1_hat", role="adaptive_gain")
        inside = ca.logic_and(k1 > p.k1_min, k1 < p.k1_max)
        rate = ca.if_else(k1 >= p.k1_max, -p.theta1,
                          ca.if_else(ca.logic_and(inside, ca.fabs(s) < p.Delta), -p.theta2, p.theta1))  # Eq. (20)
        aw.update("k1_hat", k1, k1 + b.Ts * rate)  # adaptive gain: frozen while u is limited
        k2 = b.tag("k2_hat", p.theta3 * k1, eq="Eq. 21", doc="adaptive gain k2_hat", role="adaptive_gain")  # Eq. (21)
        if self.options["variant"] == "sta":
            st = twisting_state(b, "omega")
            sdot, wdot = reaching_law(b, "sta", s, st.omega, k1, k2)
            st.commit(wdot, aw, -1.0)  # R = -ds/dt contains -omega
            return -sdot, {"k1_hat": k1, "k2_hat": k2, "omega": st.omega}
        return k1 * sig(s, 0.5) + k2 * sign(s), {"k1_hat": k1, "k2_hat": k2, "omega": ca.SX(0.0)}

    def math(self):
        R = (r"R = \hat k_1 \mathrm{sig}(s)^{1/2} + \int_0^t \hat k_2\,\mathrm{sign}(s)\,d\tau" if self.options["variant"] == "sta"
             else r"R = \hat k_1 \mathrm{sig}(s)^{1/2} + \hat k_2\,\mathrm{sign}(s)")
        return common_math(R, "Eq. 19") + [
            ("adaptive gain k1", r"\dot{\hat k}_1 = -\theta_1\ (\hat k_1 \ge k_{1max});\ -\theta_2\ (k_{1min} < \hat k_1 < k_{1max},\ |s| < \Delta);\ +\theta_1\ \text{otherwise}", "Eq. 20"),
            ("adaptive gain k2", r"\hat k_2 = \theta_3 \hat k_1", "Eq. 21"),
        ]
