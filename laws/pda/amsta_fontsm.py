"""Baseline AMSTA-FONTSM (ref. [40]), seed 001 Eqs. (17)-(18).

Printed (17): ``u = Mbar(xd'' + FO terms + k1 sig(s)^(1/2) + rho_hat sign(s)) + TDE`` with the
adaptive gain (18)::

    drho_hat/dt = theta |s| - theta phi v rho_hat,     rho_hat = rho_max sat(rho_hat / rho_max)

Section 4.1 lists k2 = 0.1 although (17) has no k2.  AMSTA is the adaptive form of MSTA1 of Table 1
(``ds/dt = -k1 sig(s)^(1/2) - k2 s + omega, domega/dt = -k3 sign(s)``), so the default
(``variant="msta1"``, docs/equations.md#s001-amsta, confidence medium) is::

    u = Mbar ( xd'' + FO terms + k1 sig(s)^(1/2) + k2 s + int rho_hat sign(s) dt ) + TDE

``variant="literal"`` is the printed (17).  rho_hat(0) = 0 (not given), explicit Euler, clipped to
[-rho_max, rho_max] after each step.  With the paper's numbers (18) is the low-pass filter
drho/dt = 100 |s| - 200 rho (time constant 5 ms, DC gain 0.5).
Section 4.1: k1 = 190, k2 = 0.1, theta = 100, phi = 0.1, v = 20, rho_max = 200.
"""
from __future__ import annotations

import casadi as ca

from smcgen.core.law import Option
from smcgen.core.params import Param, ParamSet, ParameterError, positive
from smcgen.core.symbolic import Signal, sig

from smcgen.laws.blocks.reaching import reaching_law, twisting_state
from smcgen.laws.blocks.switching import sign
from smcgen.laws.pda.common import COMMON_OPTION_DOCS, COMMON_OPTIONS, COMMON_PARAMS, PDALaw
from smcgen.laws.pda.analysis import AMSTAAnalysis
from smcgen.laws.pda.common import common_math

__all__ = ["AMSTAFONTSM"]


class AMSTAFONTSM(PDALaw):
    """AMSTA-FONTSM: the FONTSM surface with the adaptive modified super-twisting reaching law, Eqs. (7), (17), (18)."""

    name = "pda_amsta_fontsm"
    analysis_class = AMSTAAnalysis  # paper_form: the law's reaching law
    title = "AMSTA-FONTSM"
    source = "seed 001, Eqs. (7), (17), (18), Section 4.1"
    extra_outputs = (
        Signal("rho_hat", "mm/s^3", "adaptive gain rho_hat (Eq. 18)"),
        Signal("omega", "mm/s^2", "super-twisting state omega = -int rho_hat sign(s)"),
    )
    params = ParamSet(
        COMMON_PARAMS
        + [
            Param("k1", 190.0, unit="(mm/s)^(1/2)/s", doc="gain of sig(s)^(1/2)", symbol="k1", eq="Eq. 17, Sec. 4.1", conditions=(positive(),)),
            Param("k2", 0.1, unit="1/s", doc="gain of s (listed in Sec. 4.1, absent from the printed Eq. 17)", symbol="k2", eq="Sec. 4.1", conditions=(positive(),)),
            Param("theta", 100.0, unit="1/s", doc="adaptation rate", symbol="theta", eq="Eq. 18, Sec. 4.1", conditions=(positive(),)),
            Param("phi", 0.1, unit="-", doc="leakage factor phi", symbol="phi", eq="Eq. 18, Sec. 4.1", conditions=(positive(),)),
            Param("v", 20.0, unit="-", doc="leakage factor v", symbol="v", eq="Eq. 18, Sec. 4.1", conditions=(positive(),)),
            Param("rho_max", 200.0, unit="mm/s^3", doc="upper bound of rho_hat", symbol="rho_max", eq="Eq. 18, Sec. 4.1", conditions=(positive(),)),
        ]
    )

    option_docs = COMMON_OPTION_DOCS + (
        Option("variant", "msta1 (the adaptive MSTA1 of Table 1) or literal (the printed Eq. 17), docs/equations.md#s001-amsta"),
    )

    @classmethod
    def default_options(cls):
        return {**COMMON_OPTIONS, "variant": "msta1"}

    def validate_options(self):
        super().validate_options()
        if self.options["variant"] not in ("msta1", "literal"):
            raise ParameterError(f"{self.title}: option variant = {self.options['variant']!r} violates variant in ('msta1', 'literal') (Eq. 17)")

    def reaching(self, b, s, aw):
        p = b.p
        rho = b.state("rho_hat", 1, 0.0, doc="adaptive gain rho_hat (Eq. 18)")
        b.tag("rho_hat", rho, eq="Eq. 18", doc="adaptive gain rho_hat", role="adaptive_gain")
        nxt = rho + b.Ts * (p.theta * ca.fabs(s) - p.theta * p.phi * p.v * rho)
        # rho_max sat(rho/rho_max); an adaptive gain: frozen while u is limited
        aw.update("rho_hat", rho, ca.fmin(ca.fmax(nxt, -p.rho_max), p.rho_max))
        if self.options["variant"] == "msta1":
            st = twisting_state(b, "omega")
            sdot, wdot = reaching_law(b, "msta1", s, st.omega, p.k1, p.k2, rho)
            st.commit(wdot, aw, -1.0)  # R = -ds/dt contains -omega
            return -sdot, {"rho_hat": rho, "omega": st.omega}
        R = p.k1 * sig(s, 0.5) + rho * sign(s)
        return R, {"rho_hat": rho, "omega": ca.SX(0.0)}

    def math(self):
        R = (r"R = k_1 \mathrm{sig}(s)^{1/2} + k_2 s + \int_0^t \hat\rho\,\mathrm{sign}(s)\,d\tau" if self.options["variant"] == "msta1"
             else r"R = k_1 \mathrm{sig}(s)^{1/2} + \hat\rho\,\mathrm{sign}(s)")
        return common_math(R, "Eq. 17") + [
            ("adaptive gain", r"\dot{\hat\rho} = \theta|s| - \theta\varphi v\hat\rho,\quad \hat\rho = \rho_{max}\,\mathrm{sat}(\hat\rho/\rho_{max})", "Eq. 18"),
        ]
