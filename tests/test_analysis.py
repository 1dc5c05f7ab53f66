"""The core of the derived analysis: CasADi -> SymPy translation, form proofs, readings, reaching margins."""
import casadi as ca
import numpy as np
import pytest
import sympy as sp

from smcgen.core.analysis import (Bounded, StepGraph, gl_weights_exact, is_zero, linear_form, nonzero_witness,
                                  prove_form, reaching, reaching_fraction, routh_hurwitz, trajectory_table)
from smcgen.core.law import Law
from smcgen.core.params import Param, ParamSet, positive
from smcgen.core.symbolic import Signal
from smcgen.core.translate import TranslationError, casadi_to_sympy, rewrite, sympy_const, to_sympy


# --- translation --------------------------------------------------------------------------------------

def test_constants_become_the_rational_with_the_same_double():
    assert sympy_const(2e-5) == sp.Rational(1, 50000) and sympy_const(3.0) == 3
    third = 1.0 / 3.0
    assert float(sympy_const(third)) == third  # never a different double
    assert sympy_const(float("inf")) == sp.oo


def test_function_and_graph_walks_agree():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    e = ca.if_else(x > y, ca.sin(x) * y, ca.fabs(y) ** 1.5) + ca.atan2(y, x)
    X, Y = sp.symbols("X Y", real=True)
    a = casadi_to_sympy(ca.Function("f", [x, y], [e]), [[X], [Y]])[0][0]
    b = to_sympy(e, [(x, X), (y, Y)])
    for xv, yv in [(0.3, -1.2), (2.0, 0.5), (-1.0, 3.0)]:
        want = float(ca.Function("f", [x, y], [e])(xv, yv))
        assert float(a.subs({X: xv, Y: yv})) == pytest.approx(want, rel=1e-14)
        assert float(b.subs({X: xv, Y: yv})) == pytest.approx(want, rel=1e-14)


def test_subexpression_kept_as_a_symbol_and_rewritten():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    inner = x * y + ca.exp(x)
    e = 2.0 * ca.sign(inner) + inner
    S = sp.Symbol("S", real=True)
    assert to_sympy(e, [(inner, S)]) == 2 * sp.sign(S) + S  # the walk stops at the kept node
    z = ca.SX.sym("z")
    r = rewrite(e, [(inner, z)])
    assert float(ca.Function("r", [z], [r])(-0.5)) == -2.5
    with pytest.raises(TranslationError, match="free SX symbol 'y'"):
        to_sympy(e, [(x, sp.Symbol("X"))])


def test_rewrite_keeps_the_nodes_it_does_not_change():
    x, y, z = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("z")
    a = ca.exp(x) * 3.0
    r = rewrite(a + y, [(y, z)])
    assert r.dep(0).element_hash() == a.element_hash() and r.dep(1).element_hash() == z.element_hash()
    assert rewrite(a, [(y, z)]).element_hash() == a.element_hash()


# --- a small law to prove things about ---------------------------------------------------------------

class Tiny(Law):
    """s = e + lam int e, u = (r_dot + lam e)/b + k sign(s)/b: ds/dt = -k sign(s) - d for y' = b u + d."""

    name = "tiny"
    inputs = (Signal("y"), Signal("r"), Signal("r_dot"))
    outputs = (Signal("u"), Signal("s"))
    params = ParamSet([Param("lam", 2.0, conditions=(positive(),)), Param("k", 3.0, conditions=(positive(),)),
                       Param("bgain", 0.5, conditions=(positive(),))])
    gain = 1.0  # a factor the mutated copy changes inside the graph

    def define(self, b):
        p, w = b.p, b.inp
        e = b.tag("e", w.r - w.y, role="error")
        integral = b.state("I")
        nxt = integral + b.Ts * e
        b.update("I", nxt)
        s = b.tag("s", e + p.lam * nxt, role="sliding_variable")
        u = b.tag("u", (w.r_dot + p.lam * e) / p.bgain + self.gain * p.k * ca.sign(s) / p.bgain, role="control")
        b.output("u", u)
        b.output("s", s)


def test_prove_form_symbolic_sampled_and_failing():
    law = Tiny(1e-3)
    g = StepGraph(law)
    lam, k, bg = g.sym("lam"), g.sym("k"), g.sym("bgain")
    s = g.tag_symbol("s")
    e = g.sym("r") - g.sym("y")
    ok = prove_form(g, "u form", "u", (g.sym("r_dot") + lam * e + k * sp.sign(s)) / bg, keep=["s"])
    assert ok.applies and ok.how == "symbolic"
    bad = prove_form(g, "u form", "u", (g.sym("r_dot") + lam * e + k * sp.tanh(s)) / bg, keep=["s"])
    assert not bad.applies and "sign(s)" in bad.differs and "tanh(s)" in bad.differs
    # a form SymPy cannot simplify is sampled: equal at 1000 random points
    tricky = prove_form(g, "e form", "e", (sp.sin(e) ** 2 + sp.cos(e) ** 2) * e, sample=True)
    assert tricky.applies


def test_nonzero_witness_proves_only_what_is_not_zero():
    x, y = sp.symbols("x y", positive=True)
    r = sp.Symbol("r", real=True)
    # not identically 0: a point shows it (a clip against its argument, a power against its neighbour)
    assert nonzero_witness(sp.Min(3, sp.Max(-3, x)) - x / 2)
    assert nonzero_witness(x ** sp.Rational(7, 10) * y - x * y)
    assert nonzero_witness(sp.sin(r) - r)
    # identically 0, written so that SymPy does not see it at once: never a witness, whatever the seed
    zeros = [(x + 1) ** 2 - x ** 2 - 2 * x - 1, sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1,
             10 ** 40 * (sp.sin(x * y) ** 2 + sp.cos(x * y) ** 2) - 10 ** 40, sp.Abs(-x * y) - x * y]
    for seed in range(5):
        assert not any(nonzero_witness(z, seed=seed) for z in zeros), seed
    # a symbol no value in (1/2, 3/2) can stand for (an integer, a negative number): no point is tried
    assert not nonzero_witness(sp.Symbol("n", integer=True) - 1) and not nonzero_witness(sp.Symbol("m", negative=True))
    # is_zero: the witness answers "undecided" at once; an identity is still shown by SymPy
    assert is_zero(x ** sp.Rational(7, 10) * y - x * y) is None and is_zero((x + 1) ** 2 - x ** 2 - 2 * x - 1) is True


def test_linear_form_catches_one_changed_coefficient():
    x = ca.SX.sym("x", 4)
    w = np.array([1.0, -0.5, -0.125, -0.0625])
    law = Tiny(1e-3)
    g = StepGraph(law)
    assert linear_form(g, "window", ca.dot(ca.DM(w), x), x, w).applies
    w2 = w.copy()
    w2[2] *= 1.0 + 1e-9
    ev = linear_form(g, "window", ca.dot(ca.DM(w2), x), x, w)
    assert not ev.applies and "coefficient 2" in ev.differs
    assert not linear_form(g, "window", ca.dot(ca.DM(w), x) + x[0] ** 2, x, w).applies


def test_gl_weights_exact_against_the_binomial():
    w = gl_weights_exact(0.5, 6)
    want = [float((-1) ** j * sp.binomial(sp.Rational(1, 2), j)) for j in range(6)]
    assert np.array_equal(w, np.array(want))


def test_continuous_reading_and_reaching_of_a_tiny_law():
    from smcgen.core.analysis import ContinuousModel

    for gain, applies in ((1.0, True), (2.0, True)):
        law = Tiny(1e-3)
        law.gain = gain
        g = StepGraph(law)
        cm = ContinuousModel(g, keep=["s"])
        y, r, rd = g.sym("y"), g.sym("r"), g.sym("r_dot")
        ydot, d = sp.symbols("y_dot d", real=True)
        cm.rate(r, rd)
        cm.rate(y, ydot)
        Ival = cm.integrator("I", r - y)
        assert all(ev.applies for ev in cm.evidence)
        sdot, missing = cm.derivative(cm.sympy("s"))
        assert missing == [] and Ival in cm.rates
        sdot = sp.expand(sdot.subs(ydot, g.sym("bgain") * cm.sympy("u") + d))
        dmax = sp.Symbol("d_max", nonnegative=True)
        red = reaching(sdot, g.tag_symbol("s"), [Bounded(d, dmax)], allowed=[g.sym("k"), dmax])
        assert red.evidence.applies == applies
        assert sp.simplify(red.eta - (gain * g.sym("k") - dmax)) == 0  # the switching gain read off the graph


def test_reaching_reports_unbounded_terms():
    s, x, k = sp.Symbol("s", real=True), sp.Symbol("x", real=True), sp.Symbol("k", positive=True)
    red = reaching(-k * sp.sign(s) + x, s, [], allowed=[k])
    assert red.eta is None and "unbounded terms in x" in red.evidence.differs


def test_routh_hurwitz_third_order():
    a = sp.symbols("a0:4", positive=True)
    col = routh_hurwitz(list(a))
    assert sp.simplify(col[2] - (a[1] * a[2] - a[0] * a[3]) / a[1]) == 0


def test_reaching_fraction_and_the_table():
    Ts = 0.01
    s = np.array([1.0, 0.9, 0.8, 0.85, 0.0005])  # one sample moves away from 0
    n, frac = reaching_fraction(s, Ts, eta=1.0, layer=1e-3)
    assert n == 4 and frac == pytest.approx(3 / 4)
    t = trajectory_table("x_trajectory", "t", [])
    assert t.columns[5].startswith("fraction") and t.rows == []
