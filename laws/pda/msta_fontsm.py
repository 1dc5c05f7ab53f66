"""Baseline MSTA-FONTSM (ref. [38]), seed 001 Eq. (16)::

    u = Mbar ( xd'' + alpha1 D^{l1+1}[sig(e)^s1] + alpha2 D^{l2}[sig(e)^s2]
               + k1 sig(s)^(1/2) + k2 s + k3 int sign(s) dt + k4 int s dt ) + u(t - Dt) - Mbar x''(t - Dt)

i.e. the MSTA2 reaching law of Table 1 with ``omega = -int (k3 sign(s) + k4 s) dt`` (forward Euler).
Section 4.1: k1 = 190, k2 = 0.1, k3 = 0.15, k4 = 5.
"""
from __future__ import annotations

from smcgen.core.params import Param, ParamSet, positive
from smcgen.core.symbolic import Signal

from smcgen.laws.blocks.reaching import reaching_law, twisting_state
from smcgen.laws.pda.common import COMMON_PARAMS, PDALaw
from smcgen.laws.pda.analysis import MSTAAnalysis
from smcgen.laws.pda.common import common_math

__all__ = ["MSTAFONTSM"]


class MSTAFONTSM(PDALaw):
    """MSTA-FONTSM: the FONTSM surface with the modified super-twisting reaching law, Eqs. (7), (16)."""

    name = "pda_msta_fontsm"
    analysis_class = MSTAAnalysis  # paper_form: the law's reaching law
    title = "MSTA-FONTSM"
    source = "seed 001, Eqs. (7), (16), Section 4.1"
    extra_outputs = (Signal("omega", "mm/s^2", "super-twisting state omega = -int(k3 sign s + k4 s)"),)
    params = ParamSet(
        COMMON_PARAMS
        + [
            Param("k1", 190.0, unit="(mm/s)^(1/2)/s", doc="gain of sig(s)^(1/2)", symbol="k1", eq="Eq. 16, Sec. 4.1", conditions=(positive(),)),
            Param("k2", 0.1, unit="1/s", doc="gain of s", symbol="k2", eq="Eq. 16, Sec. 4.1", conditions=(positive(),)),
            Param("k3", 0.15, unit="mm/s^3", doc="gain of int sign(s)", symbol="k3", eq="Eq. 16, Sec. 4.1", conditions=(positive(),)),
            Param("k4", 5.0, unit="1/s^2", doc="gain of int s", symbol="k4", eq="Eq. 16, Sec. 4.1", conditions=(positive(),)),
        ]
    )

    def reaching(self, b, s, aw):
        p = b.p
        st = twisting_state(b, "omega")
        sdot, wdot = reaching_law(b, "msta2", s, st.omega, p.k1, p.k2, p.k3, p.k4)
        st.commit(wdot, aw, -1.0)  # R = -ds/dt contains -omega
        return -sdot, {"omega": st.omega}

    def math(self):
        return common_math(r"R = k_1 \mathrm{sig}(s)^{1/2} + k_2 s + k_3 \int_0^t \mathrm{sign}(s)\,d\tau + k_4 \int_0^t s\,d\tau", "Eq. 16")
