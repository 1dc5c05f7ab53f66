"""Symbolic stability analysis of the proposed TDE-ANNGFOFTSMC-MFIPIDC (seed 000, Eqs. 50-62).

The Lyapunov function of Eq. (50) is differentiated along the closed loop in SymPy and reduced to
the paper's condition; the settling-time bound (59) and the reaching-time bound (62) are
evaluated for the chosen gains.  Quantities the paper leaves open (the approximation-error bound
sigma_a,max, the ideal-weight norm ||W*||, theta0, s(0)) are *assumptions* with stated defaults
that ``smcgen inspect --set`` overrides.
"""
from __future__ import annotations

import math
from functools import lru_cache

import sympy as sp

from ..law import CheckResult
from ..params import Param, ParamSet, in_range, nonnegative, positive

ASSUMPTIONS = ParamSet(
    [
        Param("sigma_a_max", 100.0, "K/s", "bound on the RBF approximation error sigma_a (assumed)", "sigma_a,max",
              "Eq. 44, 55", (nonnegative(),), "not from paper"),
        Param("W_star_norm", 100.0, "-", "norm of the ideal RBF weights ||W*|| (assumed)", "||W*||", "Eq. 56-59",
              (nonnegative(),), "not from paper"),
        Param("theta0", 0.5, "-", "Lemma 2 constant", "theta0", "Eq. 12, 59", (in_range(0.0, 1.0),), "not from paper"),
        Param("s0", 0.0, "K", "initial sliding variable (0 by construction of Eq. 30)", "s(0)", "Eq. 30, 62", (), "not from paper"),
    ]
)

M_NEURONS = 3  # the derivation is done for a generic network with this many neurons


@lru_cache(maxsize=1)
def lyapunov_derivation() -> dict:
    """V, dV/dt along the closed loop, and the reduced condition, as SymPy expressions.

    Closed loop (Eq. 49 in Eq. 31): ds/dt = -eta G_t - (kappa + eta W_hat^T H) sign(s);
    adaptation dW_hat/dt = varsigma eta H |s| (Eq. 44).  With s = sg * a (a = |s|, sg = sign s):
    """
    eta, kappa, varsigma, a = sp.symbols("eta kappa varsigma a", positive=True)
    Gt, sigma_a = sp.symbols("G_t sigma_a", real=True)
    sg = sp.Symbol("sg", real=True)  # sign(s), sg**2 = 1
    Wh = sp.Matrix(sp.symbols(f"What1:{M_NEURONS + 1}", real=True))
    Ws = sp.Matrix(sp.symbols(f"Wstar1:{M_NEURONS + 1}", real=True))
    H = sp.Matrix(sp.symbols(f"H1:{M_NEURONS + 1}", nonnegative=True))
    s = sg * a
    Wt = Ws - Wh
    V = s**2 / 2 + (Wt.T * Wt)[0] / (2 * varsigma)  # Eq. (50)
    sdot = -eta * Gt - (kappa + eta * (Wh.T * H)[0]) * sg
    Whdot = varsigma * eta * H * a
    Vdot = sp.expand(s * sdot - (Wt.T * Whdot)[0] / varsigma)  # Eq. (51)
    Vdot = sp.expand(Vdot.subs(sg**2, 1))
    paper_53 = -eta * Gt * s - kappa * a - eta * (Ws.T * H)[0] * a  # Eq. (53)
    residual_53 = sp.simplify(Vdot - sp.expand(paper_53))
    # Eq. (54): -eta G_t s <= eta |G_t| |s| <= eta g0 |s| with g0 = W*^T H + sigma_a (Eq. 44)
    bound = sp.expand(eta * ((Ws.T * H)[0] + sigma_a) * a - kappa * a - eta * (Ws.T * H)[0] * a)
    reduced = sp.factor(bound)  # Eq. (55): (eta sigma_a - kappa) |s|
    cond = sp.solve_univariate_inequality(eta * sigma_a - kappa < 0, sigma_a, relational=True)
    return {
        "V": V, "Vdot": Vdot, "residual_vs_eq53": residual_53, "bound_eq55": reduced, "condition": cond,
        "symbols": {"eta": eta, "kappa": kappa, "sigma_a": sigma_a},
    }


def proposed_conditions(values: dict, assumptions: dict | None = None) -> list[CheckResult]:
    a = ASSUMPTIONS.resolve("TDE-ANNGFOFTSMC-MFIPIDC assumptions", assumptions)
    der = lyapunov_derivation()
    eta, kappa, varsigma = values["eta"], values["kappa"], values["varsigma"]
    sa = a["sigma_a_max"]
    out = [
        CheckResult(
            "lyapunov_derivative", "dV/dt = -eta G_t s - kappa |s| - eta W*^T H |s|  (derived = Eq. 53)", "Eq. 50-53",
            der["residual_vs_eq53"] == 0, detail=f"dV/dt - Eq.(53) simplifies to {der['residual_vs_eq53']}",
            latex=r"\dot V = -\eta\tilde G s-\kappa|s|-\eta W^{*T}H(x)|s|",
        ),
        CheckResult(
            "negative_definite", "sigma_a,max < kappa / eta", "Eq. 55", sa < kappa / eta, value=sa, bound=kappa / eta,
            detail=f"reduced bound dV/dt <= {sp.sstr(der['bound_eq55'])}, i.e. {sp.sstr(der['condition'])}",
            latex=r"\sigma_{a,\max} < \kappa/\eta",
        ),
    ]
    margin = kappa - eta * sa
    V0 = a["s0"] ** 2 / 2 + a["W_star_norm"] ** 2 / (2 * varsigma)
    ts = math.sqrt(2.0) * math.sqrt(V0) / (margin * a["theta0"]) if margin > 0 else math.inf
    out.append(
        CheckResult(
            "settling_time_bound", "t_s <= sqrt(2) V0^(1/2) / ((kappa - eta sigma_a,max) theta0)", "Eq. 59",
            margin > 0, value=ts, detail=f"V0 = s0^2/2 + ||W*||^2/(2 varsigma) = {V0:.6g}; t_s <= {ts:.6g} s",
            latex=r"t_s \le \frac{\sqrt2 V_0^{1/2}}{(\kappa-\eta\sigma_a)\theta_0}",
        )
    )
    tr = abs(a["s0"]) / kappa
    out.append(
        CheckResult(
            "reaching_time_bound", "t_r <= |s(0)| / kappa", "Eq. 62", True, value=tr,
            detail=f"t_r <= {tr:.6g} s (s(0) = {a['s0']!r}: the global surface starts on s = 0)",
            latex=r"t_r \le |s(0)|/\kappa",
        )
    )
    p, q = values["p"], values["q"]
    odd = int(p) % 2 == 1 and int(q) % 2 == 1
    out.append(
        CheckResult(
            "p_q_odd", "p, q positive odd integers (paper's wording)", "Eq. 30", odd,
            detail=(f"p = {p:g}, q = {q:g}: the paper's own Table 2 has even p; smcgen uses sig(e)^(p/q), "
                    "real and sign-preserving for any p > q > 0, so this is reported, not enforced"),
            required=False,
        )
    )
    return out
