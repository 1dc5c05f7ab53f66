"""TDE-MFIPIDC baseline: model-free intelligent PID with time-delay estimation, seed 000 Eq. (22)/(64)::

    alpha = (1/chi) [ -G_hat + dT1*/dt + delta(e) ],   delta(e) = K_p e + K_i int e + K_d edot
    G_hat = dT1/dt(t - nu) - chi alpha(t - nu)          (Eq. 18)
"""
from __future__ import annotations

from smcgen.core.params import Param, ParamSet, positive

from smcgen.laws.blocks.memory import integral, windup_freeze
from smcgen.laws.blocks.pid import ipid_term
from smcgen.laws.gtestd.common import ALPHA, CHI, ERROR, GTESTDTDELaw, G_HAT, errors, limit, tde
import sympy as sp
from smcgen.laws.gtestd import equations as m
from smcgen.laws.gtestd.analysis import MFIPIDCAnalysis, PLANT_ASSUMPTIONS

__all__ = ["TDEMFIPIDC"]


class TDEMFIPIDC(GTESTDTDELaw):
    """TDE-MFIPIDC: time-delay estimation with the model-free iPID only, Eqs. (18), (22), (64), Table 4."""

    name = "gtestd_tde_mfipidc"
    title = "TDE-MFIPIDC"
    source = "seed 000, Eqs. (18), (22), (64), Table 4"
    outputs = (
        ALPHA,
        ERROR,
        G_HAT,
    )
    params = ParamSet(
        [
            CHI,
            Param("K_p", 20000.0, unit="1/s", doc="IPID proportional gain", symbol="K_p", eq="Eq. 22, Table 4", conditions=(positive(),)),
            Param("K_i", 80000.0, unit="1/s^2", doc="IPID integral gain", symbol="K_i", eq="Eq. 22, Table 4", conditions=(positive(),)),
            Param("K_d", 0.7, unit="-", doc="IPID derivative gain", symbol="K_d", eq="Eq. 22, Table 4", conditions=(positive(),)),
        ]
    )

    def define(self, b):
        e, edot = errors(b)
        est = tde(b, self)
        p = b.p
        lim = self.options["alpha_limits"]
        int_e = integral(b, "int_e", e)
        delta = ipid_term(b, "delta", e, int_e.value, edot, p.K_p, p.K_i, p.K_d)
        alpha_u = b.tag("alpha", (-est.estimate + b.inp.T1_ref_dot + delta) / p.chi, eq="Eq. 22",
                        doc="firing angle before the actuator limits", role="control")
        int_e.commit(windup_freeze(alpha_u, lim, p.K_i * e / p.chi))  # anti-windup when alpha is limited
        alpha = limit(alpha_u, lim)
        est.commit(alpha)
        b.output("alpha", alpha)
        b.output("e", e)
        b.output("G_hat", est.estimate)

    def math(self):
        Kp, Ki, Kd = sp.symbols("K_p K_i K_d", positive=True)
        return [
            m.error(), m.tde_estimate(),
            ("IPID feedback", sp.Eq(m.delta, Kp * m.e + Ki * m.integral(m.e) + Kd * m.edot), "Eq. 22"),
            ("equivalent law", sp.Eq(m.alpha_eq, (-m.Ghat + m.T1dot_ref) / m.chi), "Eq. 22"),
            ("control (no switching part)", sp.Eq(m.alpha, m.alpha_eq + m.delta / m.chi), "Eq. 22, 64"),
        ]

    @property
    def assumptions(self):
        return PLANT_ASSUMPTIONS

    def analysis(self):
        return MFIPIDCAnalysis(self, self.plant)
