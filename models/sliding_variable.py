"""Sliding-variable dynamics of the reaching-law study, seed 001 Section 3 (Table 1)::

    ds/dt = u + xi(t)

``u`` is the reaching law's right-hand side without the disturbance (for FSTA,
``u = -k1 sig(s)^(1/2) - k2 sig(s)^p + omega``) and ``xi`` the disturbance, an exogenous
disturbance input.  Section 3 uses ``xi = 3 sin t`` (docs/equations.md#s001-reaching-disturbance: entering ds/dt as xi is the
same as phi = dxi/dt = 3 cos t in the omega channel when omega(0) = 0).

With the input and xi held over a sample, RK4 integrates ``ds/dt = const`` exactly, so the sampled
loop is the forward-Euler simulation the paper's 0.1 ms step suggests.
"""
from __future__ import annotations

from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

__all__ = ["S_RANGE", "SlidingVariable"]


# Declared range of s (not from paper; a reaching law rejects a value outside it).
S_RANGE = (-1e4, 1e4)
S_RANGE_REASON = "50 x the largest initial value of Section 3 (s(0) = 200)"


class SlidingVariable(Plant):
    """The sliding-variable dynamics ds/dt = u + xi the reaching laws of Table 1 are compared on (Section 3)."""

    name = "sliding_variable"
    title = "Sliding-variable dynamics ds/dt = u + xi"
    source = "seed 001, Section 3, Table 1"
    states = (Signal("s", "-", "sliding variable"),)
    x0 = (10.0,)
    inputs = (Signal("u", "1/s", "reaching-law right-hand side"),)
    disturbances = (Signal("xi", "1/s", "matched disturbance in ds/dt"),)
    d_nominal = (0.0,)
    outputs = (Signal("s", "-", "sliding variable", range=S_RANGE, range_reason=S_RANGE_REASON),)

    def dynamics(self, x, u, d, th):
        return u.u + d.xi
