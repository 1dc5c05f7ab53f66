"""Conditions of the implicit (backward-Euler) reaching laws of Section 3, checked on the law's own step.

The step function (the CasADi graph the C is printed from) is evaluated at ``POINTS`` random states
(``s_k``, ``omega_k``, ``s_(k-1)``, ``u_(k-1)``) of both branches of the inclusion; at each point
``s_(k+1) = s_k + Ts (u_k + xi_hat_k)`` (``xi_hat`` the time-delay estimate of ``one_step="tde"``, 0 for
``"nominal"``) and ``v = -(omega_(k+1) - omega_k) / (Ts kw) - k4 s_(k+1) / kw`` must satisfy the
backward-Euler inclusion of the law's right-hand side (docs/equations.md#sall-implicit)::

    a s_(k+1) + c sig(s_(k+1))^(1/2) + d v = z,   v in Sgn(s_(k+1)),   |z| <= d  =>  s_(k+1) = 0

From that form: one-step reaching of the model's ``s = 0`` wherever ``|z| <= d = Ts^2 kw`` (the
dead zone read off the graph as the largest ``|z|`` the step maps to 0), and the residual band of the
plant ``ds/dt = u + xi``: ``|s_(k+1)| <= Ts max|xi - xi_hat|``, i.e. ``Ts^2 xi_rate_max`` with the
time-delay estimate, ``Ts xi_max`` without (assumptions).
"""
from __future__ import annotations

import numpy as np

from smcgen.core.law import CheckResult, Evidence
from smcgen.core.params import Param, ParamSet, nonnegative
from smcgen.laws.blocks.reaching import implicit_coefficients

__all__ = ["solve_inclusion", "one_step_form", "conditions"]

POINTS = 1000
TOL = 1e-12

ASSUMPTIONS = ParamSet([
    Param("xi_max", 3.0, unit="1/s", doc="bound on |xi| (Section 3: xi = 3 sin t)", symbol="xi_max", eq="Sec. 3",
          conditions=(nonnegative(),), source="paper"),
    Param("xi_rate_max", 3.0, unit="1/s^2", doc="bound on |dxi/dt| (Section 3: xi = 3 sin t)", symbol="xi_rate_max", eq="Sec. 3",
          conditions=(nonnegative(),), source="paper"),
])


def _coefficients(law, values):
    k1, ks, kw, k4, _ = implicit_coefficients(law.kind, 0.0, [values[g] for g in law.gains])
    h = law.Ts
    return float(k1), float(ks), float(kw), float(k4), 1.0 + h * ks + h * h * k4, h * k1, h * h * kw


def _sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def solve_inclusion(a: float, c: float, d: float, z: float) -> float:
    """The ``s`` with ``z in a s + c sig(s)^(1/2) + d Sgn(s)``, by bisection of that monotone map (independent of the graph).

    Parameters
    ----------
    a, c, d : float
        Positive coefficients.
    z : float
        Right-hand side.
    """
    if -d <= z <= d:
        return 0.0
    lo, hi = (0.0, abs(z) / a) if z > 0 else (-abs(z) / a, 0.0)
    for _ in range(400):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if a * mid + c * _sig(mid, 0.5) + d * np.sign(mid) < z:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def one_step_form(law, values, points: int = POINTS, seed: int = 0) -> tuple[Evidence, float]:
    """The sampled proof that the law's step is the backward-Euler step (module docstring) and the dead zone read off it."""
    k1, ks, kw, k4, a, c, d = _coefficients(law, values)
    h = law.Ts
    f = law.step_function
    names = [s.name for s in law.slots]
    tde = law.options.get("one_step") == "tde"
    rng = np.random.default_rng(seed)
    p = law.pvec(values)
    worst, zone = 0.0, 0.0
    for j in range(points):
        z0 = law.initial_state(values).copy()
        scale = 10.0 ** rng.uniform(-9, 1)
        s = rng.normal() * scale
        w = rng.normal() * 10.0 ** rng.uniform(-6, 1)
        s_prev = s - h * rng.normal() * 10.0 ** rng.uniform(-3, 1)
        u_prev = rng.normal() * 10.0 ** rng.uniform(-3, 1)
        z0[names.index("omega")] = w
        if tde:
            z0[names.index("s_prev")] = s_prev
            z0[names.index("u_prev")] = u_prev
            z0[names.index("k")] = 5.0
        out, znext = f(z0, [s, 0.0], p)
        out, znext = np.asarray(out).ravel(), np.asarray(znext).ravel()
        u, w1 = out[0], znext[names.index("omega")]
        xi_hat = ((s - s_prev) / h - u_prev) if tde else 0.0
        s1 = s + h * (u + xi_hat)
        fx = -float(values["k2"]) * _sig(s, float(values["p"])) if law.kind == "fsta" else 0.0
        zz = s + h * (w + fx + xi_hat)
        v = (w - w1) / (h * kw) - k4 * s1 / kw
        scale = max(abs(s), abs(h * (w + fx + xi_hat)), d, 1e-300)  # rounding of the sums the step forms
        res = abs(s1 - solve_inclusion(a, c, d, zz)) / scale  # s+ against the inclusion's solution
        bad_v = abs(v - min(max(zz / d, -1.0), 1.0)) > 1e-6  # the selected sign: Sgn(s+) as the inclusion fixes it
        worst = max(worst, res, 1.0 if bad_v else 0.0)
        if s1 == 0.0:
            zone = max(zone, abs(zz))
    ok = worst <= TOL
    ev = Evidence("u_k: the backward-Euler step a s+ + c sig(s+)^(1/2) + d Sgn(s+) contains z, s+ = s_k + Ts (u_k + xi_hat)", ok,
                  "sampled", points=points, max_deviation=worst,
                  differs="" if ok else f"largest residual {worst:.3g} of the inclusion at the sampled points")
    return ev, zone


def conditions(law, values, assumptions=None) -> list[CheckResult]:
    """The derived conditions of an implicit reaching law (module docstring)."""
    a = ASSUMPTIONS.resolve(f"{law.title} assumptions", assumptions)
    ev, zone = one_step_form(law, values)
    _, _, kw, _, _, _, d = _coefficients(law, values)
    h = law.Ts
    tde = law.options.get("one_step") == "tde"
    out = [CheckResult("one_step_reaching", "s_(k+1) = 0 of the one-step model wherever |z| <= Ts^2 kw (dead zone read off the step)",
                       "docs/equations.md#sall-implicit", ev.applies and zone <= d * (1 + 1e-9), value=zone, bound=d, relation="<=",
                       detail=f"largest |z| the step maps to s_(k+1) = 0 at the sampled points: {zone:.6g}; Ts^2 kw = {d:.6g}",
                       required=False, origin="derived", origin_detail="the law's step function at sampled states", evidence=[ev])]
    band = h * h * a["xi_rate_max"] if tde else h * a["xi_max"]
    out.append(CheckResult("residual_band", ("|s| <= Ts^2 xi_rate_max (time-delay estimate of xi in the one-step model)" if tde
                                             else "|s| <= Ts xi_max (xi = 0 in the one-step model)"),
                           "docs/equations.md#sall-implicit", ev.applies, value=band,
                           detail=f"Ts = {h:g} s: band {band:.6g} once |z| <= Ts^2 kw",
                           required=False, origin="derived", origin_detail="the one-step form proved on the step",
                           assumed={"xi_rate_max": a["xi_rate_max"]} if tde else {"xi_max": a["xi_max"]}, evidence=[ev]))
    return out
