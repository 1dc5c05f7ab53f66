"""DTSMC baseline of seed 002: the TSMC of :mod:`smcgen.laws.fomr.tsmc` on the exact inverse system (Eq. 15).

NOT FROM PAPER (the paper only names it, "decoupling TSMC without fuzzy disturbance estimator")::

    U = B^-1 [ -A X + dX_r/dt - Xi^-1 ( K1 s + K2 tanh(s / phi_b) ) ],   s = e + lambda sig(e)^(eta1/eta2)
"""
from __future__ import annotations

from smcgen.laws.fomr.tsmc import TSMC

__all__ = ["DTSMC"]


class DTSMC(TSMC):
    """The discrete-time terminal sliding-mode baseline of Sec. V.C (its definition: docs/equations.md#s002-baselines)."""

    name = "fomr_dtsmc"
    title = "DTSMC"
    source = "seed 002 Sec. V.C (named only); definition docs/equations.md#s002-baselines, not from paper"
    inverse_default = "exact"
