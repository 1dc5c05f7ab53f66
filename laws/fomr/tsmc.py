"""Baseline terminal sliding-mode controllers of seed 002 (the paper only names them).

NOT FROM PAPER -- written out here (docs/equations.md#s002-baselines).  Both use the proposed law's terminal part
(same lambda, eta1, eta2), no fractional term, no estimator, and the same chattering-free treatment
(a continuous reaching law; the proposed law is continuous through its super-twisting integral)::

    s = e + lambda sig(e)^(eta1/eta2),      Xi = I + lambda (eta1/eta2) diag(|e|^(eta1/eta2 - 1))
    U = B0^-1 [ -A X + dX_r/dt - Xi^-1 ( K1 s + K2 tanh(s / phi_b) ) ]

* **TSMC** (traditional, coupled): B0 = diag(b11, b22) -- each input is assigned to "its" state and
  the input coupling b21 (steer -> yaw acceleration) is left to the robustness of the law;
* **DTSMC** (decoupled): B0 = B, the exact inverse system of Eq. (15).

Gains: K1 = diag(5, 5), K2 = diag(0.3, 0.3), phi_b = 0.005 (docs/equations.md#s002-baselines) are the
defaults; the case study also runs a re-tuned set (K1 = 200, K2 = 1: the largest point of one grid,
the same for both baselines, whose Case-1 peak |M_z| stays within the proposed law's, see
``smcgen.cases.fomr.RETUNED``) and reports both.
"""
from __future__ import annotations

import casadi as ca

from smcgen.models.fomr_single_track import INVERTIBLE
from smcgen.core.params import Param, positive

from smcgen.laws.blocks.memory import sample_index
from smcgen.laws.fomr.analysis import TSMCAnalysis
from smcgen.laws.fomr.common import CONTROLS, DIAG, ETA_RATIO, SURFACE_PARAMS, FOMRLaw, check_inverse, model, signals, terminal_surface

__all__ = ["TSMC"]

BASE_PARAMS = [
    Param("K1_1", 5.0, unit="1/s", doc="linear reaching gain (channel 1)", symbol="K1", eq="docs/equations.md#s002-baselines", conditions=(positive(),), source="not from paper"),
    Param("K1_2", 5.0, unit="1/s", doc="linear reaching gain (channel 2)", symbol="K1", eq="docs/equations.md#s002-baselines", conditions=(positive(),), source="not from paper"),
    Param("K2_1", 0.3, unit="rad/s", doc="boundary-layer switching gain (channel 1)", symbol="K2", eq="docs/equations.md#s002-baselines", conditions=(positive(),), source="not from paper"),
    Param("K2_2", 0.3, unit="rad/s^2", doc="boundary-layer switching gain (channel 2)", symbol="K2", eq="docs/equations.md#s002-baselines", conditions=(positive(),), source="not from paper"),
    Param("phi_b", 0.005, unit="-", doc="tanh boundary-layer width", symbol="phi_b", eq="docs/equations.md#s002-baselines", conditions=(positive(),), source="not from paper"),
]


class TSMC(FOMRLaw):
    """The terminal sliding-mode baseline of Sec. V.C (its definition: docs/equations.md#s002-baselines)."""

    name = "fomr_tsmc"
    title = "TSMC"
    source = "seed 002 Sec. V.C (named only); definition docs/equations.md#s002-baselines, not from paper"
    outputs = CONTROLS + DIAG
    own_params = SURFACE_PARAMS + BASE_PARAMS
    relations = [INVERTIBLE, ETA_RATIO]
    inverse_default = "diagonal"

    @classmethod
    def default_options(cls):
        return {"inverse": cls.inverse_default}

    def validate_options(self):
        check_inverse(self)

    def analysis(self):
        return TSMCAnalysis(self, self.plant)

    def define(self, b):
        p = b.p
        # the law is memoryless; the sample counter gives the generated C a non-empty state struct
        # (the closed-loop C driver does not compile for a law with zero state slots)
        sample_index(b)
        X, Xr, Xrd, e = signals(b)
        b.tag("e", e, eq="docs/equations.md#s002-baselines", doc="tracking error X - X_r", role="error")
        bX, Dinv = model(b, self, self.options["inverse"])
        term, xi = terminal_surface(b, e)
        b.tag("Xi", ca.vertcat(*xi), eq="Eq. 19", doc="diagonal of Xi", role="intermediate")
        s = [e[i] + term[i] for i in range(2)]
        b.tag("s", ca.vertcat(*s), eq="Eq. 17", doc="sliding variables", role="sliding_variable")
        K1, K2 = [p.K1_1, p.K1_2], [p.K2_1, p.K2_2]
        reach = ca.vertcat(*[(K1[i] * s[i] + K2[i] * ca.tanh(s[i] / p.phi_b)) / xi[i] for i in range(2)])
        b.tag("reach", reach, eq="docs/equations.md#s002-baselines", doc="Xi^-1 (K1 s + K2 tanh(s / phi_b))", role="switching")
        U = b.tag("U", ca.mtimes(Dinv, -bX + Xrd - reach), eq="docs/equations.md#s002-baselines", doc="control", role="control")
        b.output("delta_f", U[0])
        b.output("M_z", U[1])
        b.output("e_beta", e[0])
        b.output("e_gamma", e[1])
        b.output("s1", s[0])
        b.output("s2", s[1])
