"""Signals, options and checks shared by the GTESTD laws of seed 000."""
from __future__ import annotations

import dataclasses
import math

import casadi as ca

from smcgen.core.law import Law, Option
from smcgen.core.params import Param, ParameterError, negative
from smcgen.core.symbolic import Signal
from smcgen.models.gtestd import GTESTD, T1_RANGE

from smcgen.laws.blocks.memory import backward_difference
from smcgen.laws.blocks.tde import delay_samples, tde_estimate

__all__ = ["INPUTS", "check_alpha_limits", "limit", "errors", "tde", "GTESTDTDELaw"]

# Input ranges (not from paper): the measurement's is the plant output's; a step outside them is rejected.
INPUTS = (
    dataclasses.replace(GTESTD.outputs[0], doc="measured lamp temperature"),
    Signal("T1_ref", "K", "target temperature T1*", range=T1_RANGE, range_reason="a target the filament can have: the range of T1"),
    Signal("T1_ref_dot", "K/s", "target rate dT1*/dt", range=(-1e4, 1e4),
           range_reason="40 x the fastest rate of the paper's target (243 K/s)"),
)

CHI = Param(
    "chi", -2000.0, unit="K/(s rad)", doc="ultra-local input gain (Tables 2-4 print 2000; lost minus restored)",
    symbol="chi", eq="Eq. 16, Tables 2-4", conditions=(negative(),),
)

TDE_OPTIONS = {"nu": 0.01, "tde_scheme": "forward", "alpha_limits": None}
ALPHA_LIMITS = Option("alpha_limits", "firing-angle limits [rad]; none: not limited (docs/equations.md#sall-actuator-limits)")
TDE_OPTION_DOCS = (
    Option("nu", "TDE delay nu [s] (Eq. 18)"),
    Option("tde_scheme", "difference giving dT1/dt(t - nu) (docs/equations.md#sall-tde)"),
    ALPHA_LIMITS,
)


def check_alpha_limits(title, limits):
    """The option ``alpha_limits`` checked: None, or ``(lo, hi)`` finite with ``lo < hi``."""
    if limits is None:
        return None
    lo, hi = (float(v) for v in limits)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"{title}: option alpha_limits = {limits!r} violates lo < hi, both finite (Sec. 2: 0 < alpha < pi)")
    return lo, hi


def limit(alpha, limits):
    """Actuator limits on the firing angle; the TDE memory stores the applied (limited) value.

    Anti-windup when limits are set: the PID / IPID integrals (laws pid, tde_mfipidc), the integrals
    of the sliding surfaces (Eqs. 30, 65: tde_gtsmc_mfipidc, tde_gfoftsmc_mfipidc,
    tde_anngfoftsmc_mfipidc) and the RBF weights (tde_anngfoftsmc_mfipidc) are frozen while alpha is
    beyond a limit and their update would drive it further out (conditional integration,
    :func:`smcgen.laws.blocks.memory.windup_freeze`, docs/equations.md#sall-actuator-limits).  Without
    limits the laws are exactly the paper's.
    """
    if limits is None:
        return alpha
    return ca.fmin(ca.fmax(alpha, limits[0]), limits[1])


def errors(b):
    """e = T1* - T1 (Eq. 20) and edot = dT1*/dt - backward difference of T1 (Eq. 21); tags ``e``, ``edot``."""
    e = b.tag("e", b.inp.T1_ref - b.inp.T1, eq="Eq. 20", doc="tracking error T1* - T1", role="error")
    edot = b.tag("edot", b.inp.T1_ref_dot - backward_difference(b, "T1", b.inp.T1), eq="Eq. 21",
                 doc="error rate dT1*/dt - (T1(k) - T1(k-1))/Ts", role="error")
    return e, edot


def tde(b, law):
    """G_hat of Eq. (18) with the law's delay nu and derivative scheme; tag ``G_hat``."""
    d = delay_samples(law.options["nu"], law.Ts, law.title, "Eq. 18")
    est = tde_estimate(b, "tde", b.inp.T1, b.p.chi, d, order=1, scheme=law.options["tde_scheme"])
    b.tag("G_hat", est.estimate, eq="Eq. 18", doc="TDE estimate of G, dT1/dt(t - nu) - chi alpha(t - nu)", role="estimate")
    return est


ALPHA = Signal("alpha", "rad", "firing angle")
ERROR = Signal("e", "K", "tracking error")
G_HAT = Signal("G_hat", "K/s", "TDE estimate of G")


class GTESTDTDELaw(Law):
    """Frame shared by the seed-000 TDE laws: their inputs, case, TDE options and option checks."""

    case = "gtestd"
    inputs = INPUTS
    option_docs = TDE_OPTION_DOCS

    @classmethod
    def default_options(cls):
        return dict(TDE_OPTIONS)

    def validate_options(self):
        self.options["alpha_limits"] = check_alpha_limits(self.title, self.options["alpha_limits"])
