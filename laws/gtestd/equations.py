"""Readable (SymPy) equations of the seed-000 GTESTD laws, for ``smcgen inspect`` and the report.

Each law's ``math()`` returns ``(name, SymPy relation, equation)`` entries built from the pieces
here: the tracking error, the TDE estimate (Eq. 18), the sliding surfaces (Eqs. 30, 65), the
equivalent and switching parts of the control, and the Lyapunov function.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.pretty.stringpict import prettyForm

__all__ = ["FracD", "error", "tde_estimate", "integral", "gfoftsm_surface", "lyapunov_s", "switching", "control",
           "sw_function"]


class FracD(sp.Function):
    """Grunwald-Letnikov derivative ``D^phi e`` (printing only)."""

    nargs = 2

    def _latex(self, printer, exp=None):
        return r"D^{%s} %s" % (printer._print(self.args[0]), printer._print(self.args[1]))

    def _pretty(self, printer):
        return prettyForm("D^%s %s" % (sp.pretty(self.args[0]), sp.pretty(self.args[1])))

    def _sympystr(self, printer):
        return "D^%s %s" % (self.args[0], self.args[1])


t, tau, nu = sp.symbols("t tau nu", nonnegative=True)
e, edot, e0, s, alpha, Ghat, Gtilde, V, Vdot = sp.symbols("e edot e_0 s alpha Ghat Gtilde V Vdot", real=True)
T1, T1_ref, T1dot_ref = sp.symbols("T_1 T_ref Tdot_ref", real=True)
alpha_eq, alpha_sw, delta = sp.symbols("alpha_eq alpha_sw delta", real=True)
chi = sp.Symbol("chi", negative=True)
sig = sp.Function("sig")
sw = sp.Function("sw")


def error():
    """The tracking error ``e = T_ref - T_1`` (Eq. 20)."""
    return ("tracking error", sp.Eq(e, T1_ref - T1), "Eq. 20")


def tde_estimate():
    """The time-delay estimate ``Ghat`` of the lumped dynamics (Eq. 18)."""
    T = sp.Function("T_1")
    a = sp.Function("alpha")
    return ("time-delay estimate", sp.Eq(Ghat, sp.Derivative(T(t - nu), t) - chi * a(t - nu)), "Eq. 18")


def integral(expr):
    """``int_0^t expr d tau`` with ``e`` read as ``e(tau)``."""
    return sp.Integral(expr.subs(e, sp.Function("e")(tau)), (tau, 0, t))


def gfoftsm_surface():
    """The global fractional-order terminal sliding surface and its bracket (Eq. 30): ``(eta, bracket, entries)``."""
    eta, Ups, iota, p, q, phi = sp.symbols("eta Upsilon iota p q phi", positive=True)
    bracket = Ups * (FracD(phi, e) + sig(e) ** (p / q) / iota)
    surf = sp.Eq(s, eta * e + sp.Integral(sp.Function("B")(tau), (tau, 0, t)) - eta * e0)
    return eta, bracket, [
        ("sliding surface", surf, "Eq. 30"),
        ("surface bracket", sp.Eq(sp.Symbol("B"), bracket), "Eq. 30"),
    ]


def lyapunov_s():
    """The Lyapunov function ``V = s^2 / 2``."""
    return ("Lyapunov function", sp.Eq(V, s**2 / 2), "V = s^2/2")


def switching(name, gain, fn, eq):
    """The switching law ``alpha_sw = gain fn / chi`` of equation ``eq``."""
    return ("switching law", sp.Eq(alpha_sw, gain * fn / chi), eq)


def control():
    """The control ``alpha = alpha_eq + alpha_sw``."""
    return ("control", sp.Eq(alpha, alpha_eq + alpha_sw), "alpha = alpha_eq + alpha_sw")


def sw_function(law):
    """sign(s) or the Case I saturation of the law's ``switching`` option."""
    kind = law.options.get("switching", "sign")
    if kind == "sign":
        return sp.sign(s)
    if kind == "sat":
        return sp.Function("sat")(s)
    return sp.Function("sat")(s / sp.Symbol("Delta", positive=True))
