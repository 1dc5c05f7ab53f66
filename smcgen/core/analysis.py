"""Derived stability analysis: from a law's step graph and a plant model to its conditions.

A sliding-mode law's proof reasons about a few parts of the law -- the sliding variable, the
equivalent control, the switching term, the adaptive laws -- and about the plant's input-output
relation.  This module reads those parts off the law's own CasADi step graph (named with
:meth:`smcgen.core.law.StepBuilder.tag`), forms the closed-loop sliding dynamics in SymPy and
derives the reaching condition or the Lyapunov derivative from them.  Nothing here names a paper;
a paper's assumptions, its printed conditions and the comparison with them live in
``laws/<paper>/analysis.py``.

Pieces:

* :class:`StepGraph` -- a law's step as SX (tags, outputs, state updates) with SymPy symbols for
  its parameters, inputs, state slots and tags; :meth:`StepGraph.sympy` translates an SX
  quantity with chosen named sub-expressions kept as symbols (:mod:`smcgen.core.translate`).
* :func:`prove_form` -- that a quantity of the implemented law has an assumed form: symbolic
  (translate, simplify the difference) or, where SymPy cannot decide, equality at >= 1000 random
  points of (state, inputs, parameters) to 1e-12 relative; the result is an
  :class:`~smcgen.core.law.Evidence` that says which term differs when it does not hold.  A
  difference that :func:`nonzero_witness` shows nonzero at one exact point is not expanded.
* :func:`linear_form` -- a quantity linear in a memory window with given constant coefficients
  (e.g. a Grunwald-Letnikov operator against independently computed weights, :func:`gl_weights_exact`).
* :class:`ContinuousModel` -- the continuous-time reading of the sampled step: running integrals
  (rate = integrand), held values (rate 0), backward differences (a derivative), declared rates of
  inputs and measured outputs; :meth:`ContinuousModel.derivative` is d/dt by the chain rule.
* :func:`worst_case`, :func:`reaching` -- ``s ds/dt`` bounded for each sign of ``s`` over named
  lumped terms with stated bounds: the margin ``eta`` of ``s ds/dt <= -eta |s|`` (outside a
  boundary layer), or the term that stops the bound (an unbounded quantity, a switching
  function the argument cannot use).
* :func:`routh_hurwitz`, :func:`sampled_property` -- a characteristic polynomial's conditions; a
  property of an update map checked at random points (e.g. an adaptive gain never drops below its
  floor).
* :class:`Analysis` -- the base of a law's analysis: derived once per law definition (cached),
  evaluated for parameter values and assumptions; :class:`Reaching` and :class:`Bound` describe
  what :func:`trajectory_table` measures along simulated closed loops.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
from fractions import Fraction
from pathlib import Path
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core.diskcache import cached, key_digest
from smcgen.core.interval import evaluate as interval_evaluate
from smcgen.core.law import CheckResult, Evidence, Law
from smcgen.core.params import ParameterError, SmcgenError
from smcgen.core.tables import Table
from smcgen.core.translate import node_map, rewrite, scalars, sympy_const, to_sympy

__all__ = ["SAMPLES", "RTOL", "STEADY_K", "SIMPLIFY_OPS", "REGION_ROLES", "AnalysisError", "StepGraph", "expr_text",
           "is_zero", "nonzero_witness", "difference_text", "cancel_by_value", "lumped_split", "remainder_assumption", "prove_form", "linear_form", "gl_weights_exact", "window_shift", "implicit_layer",
           "sampled_property", "combine", "control_box", "output_evidence", "role_evidence", "ContinuousModel",
           "Bounded", "worst_case", "ReachingResult", "reaching", "threshold_relation", "routh_hurwitz", "Reaching",
           "Bound", "law_key", "Analysis", "numeric", "checked_conditions", "SAMPLED_GRID", "SampledLaw",
           "sampled_sign_law", "sampled_twisting_law", "measured_band", "reaching_fraction", "trajectory_table"]

SAMPLES = 1000  # random points of a sampled form proof
RTOL = 1e-12  # relative tolerance of a sampled form proof
STEADY_K = 1.0e6  # the sample counter after start-up (every delay line full)
SIMPLIFY_OPS = 600  # sympy.simplify only below this operation count
# tag roles that bound the analysed region: 0 there (the control within its limits, learned quantities inside their box)
REGION_ROLES = ("anti_windup", "projection")


class AnalysisError(SmcgenError):
    """A law's analysis that cannot be formed (a missing tag, an unknown rate)."""


def _lower_bound(text: str) -> tuple[float, bool] | None:
    """``(lower bound, strict)`` a condition text states (``"> 1"``, ``">= 0"``, ``"in 0 < x < 1"``), or None."""
    t = text.strip().split()
    try:
        if t and t[0] in (">", ">="):
            return float(t[1]), t[0] == ">"
        if len(t) >= 3 and t[0] == "in":
            return float(t[1]), t[2] == "<"
    except (ValueError, IndexError):
        return None
    return None


def _param_symbol(p) -> sp.Symbol:
    texts = {c.text for c in p.conditions}
    lows = [lb for lb in map(_lower_bound, texts) if lb is not None]
    if texts & {"positive integer", "positive odd integer"} or any(lo > 0 or (lo == 0 and strict) for lo, strict in lows):
        return sp.Symbol(p.name, positive=True)
    if any(lo >= 0 for lo, _ in lows):
        return sp.Symbol(p.name, nonnegative=True)
    if "< 0" in texts:
        return sp.Symbol(p.name, negative=True)
    if "!= 0" in texts:
        return sp.Symbol(p.name, nonzero=True, real=True)
    return sp.Symbol(p.name, real=True)


def _names(name: str, size: int) -> list[str]:
    return [name] if size == 1 else [f"{name}_{i}" for i in range(size)]


class StepGraph:
    """A law's step graph with SymPy names (see the module docstring).

    Attributes
    ----------
    law : Law
    step : BuiltStep
        The law's step as built (:meth:`~smcgen.core.law.Law.built`): its symbols of ``(z, w, p)``.
    tags, outputs : dict
        The tagged quantities (:class:`~smcgen.core.law.Tag`) and the outputs (SX) by name.
    slots : dict
        The state slots (:class:`~smcgen.core.law.Slot`, ``sym`` and ``next``) by name.
    symbols : dict
        SymPy symbol (or list for a vector) of every parameter, input and slot by name (a slot named
        like a parameter or an input is only in ``slot_symbols``, as ``z_<name>``).
    slot_symbols : dict
        SymPy symbol (or list) of every state slot by slot name.
    held : list of str
        The law's ``anti_windup`` and ``projection`` tags (hold conditions of states while the
        control is limited, clamps of learned quantities into their box).  ``tags``, ``outputs``
        and the slots' ``next`` are read with every one of them 0: the analysis is of the law while
        its control is within its limits and its learned quantities inside their box, as the
        proofs assume.
    """

    def __init__(self, law: Law):
        b = self.step = law.built()
        self.law, self.Ts, self.function = law, law.Ts, b.function
        # the analysed region: the control within its limits, every anti-windup hold condition 0
        self.held = [t.name for t in b.tags if t.role in REGION_ROLES]
        within = [(x, ca.SX(0.0)) for t in b.tags if t.role in REGION_ROLES for x in scalars(t.expr)]
        region = (lambda x: rewrite(x, within)) if within else (lambda x: x)
        self.tags = {t.name: dataclasses.replace(t, expr=region(t.expr)) for t in b.tags if t.role not in REGION_ROLES}
        self.outputs = {k: region(v) for k, v in b.outputs.items()}
        self.slots = {s.name: dataclasses.replace(s, next=region(s.next) if s.next is not None else None) for s in b.slots}
        self.symbols: dict[str, object] = {}
        self.sources: dict[sp.Symbol, ca.SX] = {}  # SymPy symbol -> the SX it stands for (for sampling)
        pairs = []
        for name in law.params.names:
            sym = _param_symbol(law.params[name])
            self.symbols[name] = sym
            pairs.append((b.p[name], sym))
            self.sources[sym] = b.p[name]
        for s in law.inputs:
            syms = [sp.Symbol(n, real=True) for n in _names(s.name, s.size)]
            self.symbols[s.name] = syms[0] if s.size == 1 else syms
            pairs.append((b.inp[s.name], syms[0] if s.size == 1 else syms))
            for sym, el in zip(syms, scalars(b.inp[s.name])):
                self.sources[sym] = el
        self.slot_symbols: dict[str, object] = {}
        for sl in b.slots:
            base = sl.name if sl.name not in self.symbols else f"z_{sl.name}"  # a slot named like a parameter
            syms = [sp.Symbol(n, real=True) for n in _names(base, sl.size)]
            self.slot_symbols[sl.name] = syms[0] if sl.size == 1 else syms
            if sl.name not in self.symbols:
                self.symbols[sl.name] = self.slot_symbols[sl.name]
            pairs.append((sl.sym, syms[0] if sl.size == 1 else syms))
            for sym, el in zip(syms, scalars(sl.sym)):
                self.sources[sym] = el
        self.base = node_map(pairs)
        self._tag_syms: dict[str, object] = {}

    # names ------------------------------------------------------------------------------------
    def tag(self, name: str) -> ca.SX:
        """The SX of tag ``name`` (a clear error naming the tags otherwise)."""
        if name not in self.tags:
            self.law.tag(name)  # the error naming the known tags
            raise AnalysisError(f"law {self.law.name}: tag {name!r} is a region condition (anti-windup or projection), not analysed")
        return self.tags[name].expr

    def has_tag(self, name: str) -> bool:
        return name in self.tags

    def tag_symbol(self, name: str, real: bool = True):
        """SymPy symbol of tag ``name`` (a list for a vector tag)."""
        if name not in self._tag_syms:
            ex = self.tag(name)
            taken = set(self.symbols) | {str(x) for v in self.slot_symbols.values() for x in (v if isinstance(v, list) else [v])}
            names = _names(name, ex.numel())
            if ex.numel() > 1 and taken & set(names):
                names = _names(f"tag_{name}", ex.numel())
            syms = [sp.Symbol(n, real=True) for n in names]
            self._tag_syms[name] = syms[0] if ex.numel() == 1 else syms
            for sym, el in zip(syms, scalars(ex)):
                self.sources[sym] = el
        return self._tag_syms[name]

    def sym(self, name: str):
        """SymPy symbol of a parameter, input, slot or tag."""
        if name in self.symbols:
            return self.symbols[name]
        return self.tag_symbol(name)

    def next(self, slot: str) -> ca.SX:
        return self.slots[slot].next

    # translation ------------------------------------------------------------------------------
    def replacements(self, keep: Iterable[str] = (), extra: Sequence = ()) -> dict[int, object]:
        known = dict(self.base)
        for name in keep:
            known.update(node_map([(self.tag(name), self.tag_symbol(name))]))
        for sx, val in extra:
            if isinstance(val, sp.Symbol) and val not in self.sources and len(scalars(sx)) == 1:
                self.sources[val] = scalars(sx)[0]
            known.update(node_map([(sx, val)]))
        return known

    def sympy(self, expr, keep: Iterable[str] = (), extra: Sequence = ()):
        """SymPy value of the SX ``expr`` (a tag name is accepted), with tags ``keep`` as symbols."""
        if isinstance(expr, str):
            expr = self.tag(expr)
        return to_sympy(expr, self.replacements(keep, extra))

    # sampling ---------------------------------------------------------------------------------
    def random_point_values(self, n: int, seed: int = 0, steady: bool = True):
        """``(Z, W, P)`` arrays of ``n`` random points: parameters around their defaults (x U(0.5, 1.5),
        integers kept), inputs N(0, 1), state slots N(0, 1) scaled by their initial value, the sample
        counter after start-up."""
        rng = np.random.default_rng(seed)
        law = self.law
        defaults = law.resolve()
        P = []
        for name in law.params.names:
            v = float(defaults[name])
            texts = {c.text for c in law.params[name].conditions}
            if texts & {"positive integer", "positive odd integer"}:
                P.append(np.full(n, v))
            elif v == 0.0:
                P.append(rng.uniform(0.0, 1.0, n))
            else:
                P.append(v * rng.uniform(0.5, 1.5, n))
        W = rng.standard_normal((n, law.nw))
        Z = []
        for sl in law.slots:
            if sl.name == "k":
                Z.append(np.full((n, 1), STEADY_K if steady else 0.0))
                continue
            scale = 1.0
            if isinstance(sl.init, str):
                scale = max(1.0, abs(float(defaults[sl.init])))
            elif np.ndim(sl.init) == 0:
                scale = max(1.0, abs(float(sl.init)))
            Z.append(scale * rng.standard_normal((n, sl.size)))
        Zm = np.hstack(Z) if Z else np.zeros((n, 0))
        Pm = np.column_stack(P) if P else np.zeros((n, 0))
        return Zm, W, Pm

    def evaluate(self, exprs: Sequence[ca.SX], Z, W, P) -> list[np.ndarray]:
        """Values of the SX ``exprs`` (functions of (z, w, p)) at the rows of ``Z, W, P``."""
        b = self.step
        outs = [ca.densify(ca.vec(e if isinstance(e, ca.SX) else ca.SX(e))) for e in exprs]
        f = ca.Function("probe", [b.z, b.w_vec, b.p_vec], outs)
        n = Z.shape[0]
        res = f.map(n)(Z.T, W.T, P.T)
        res = res if isinstance(res, (list, tuple)) else [res]
        return [np.array(r, dtype=float).T for r in res]


# --- form proofs -----------------------------------------------------------------------------------

def _short(e, n: int = 160) -> str:
    t = sp.sstr(e)
    return t if len(t) <= n else t[: n - 3] + "..."


def expr_text(e) -> str:
    """``sp.sstr`` with the positive terms of a sum first: ``kappa - G_tilde_max``, not ``-G_tilde_max + kappa``."""
    e = sp.sympify(e)
    if not e.is_Add:
        return sp.sstr(e)
    pos = [t for t in e.args if not t.could_extract_minus_sign()]
    neg = [-t for t in e.args if t.could_extract_minus_sign()]
    if not pos:
        return sp.sstr(e)
    return " - ".join([" + ".join(sp.sstr(t) for t in pos)] + [f"({sp.sstr(t)})" if t.is_Add else sp.sstr(t) for t in neg])


def is_zero(d) -> bool | None:
    """True when SymPy shows ``d == 0``; None when it cannot decide (at once when :func:`nonzero_witness` finds a
    point where ``d`` is not 0: no expansion could then show ``d == 0``)."""
    if nonzero_witness(d):
        return None
    d = sp.piecewise_fold(sp.expand(d))
    if d == 0:
        return True
    if sp.count_ops(d) <= SIMPLIFY_OPS:
        try:
            if sp.simplify(d) == 0:
                return True
        except (TypeError, ValueError, NotImplementedError, RecursionError):
            return None
    return None


_WITNESS = sp.Dummy("witness", positive=True).assumptions0  # what a point with every coordinate in (1/2, 3/2) satisfies


def nonzero_witness(expr, seed: int = 0, digits: int = 30) -> bool:
    """Whether ``expr`` is shown not identically 0 by its value at one point.

    Every symbol takes the rational ``(2 n + 1) / 2000`` in (1/2, 3/2) (positive, not an integer);
    a symbol whose assumptions such a value could break (an integer, an irrational, a negative one)
    makes the answer False.  The expression is evaluated there in floating point with ``digits`` and
    with ``2 digits`` significant digits: both values must be finite reals, nonzero and equal to
    ``digits - 10`` digits (a sum that cancels to 0 leaves rounding residue that changes with the
    precision; an exact 0 is no witness).  True is a proof (a point where the expression is not 0);
    False says nothing.  A cheap test before an expensive symbolic expansion that would only fail.

    Parameters
    ----------
    expr : sympy.Expr
        The expression (e.g. the difference of two forms).
    seed : int
        Seed of the point.
    digits : int
        Significant digits of the first evaluation.

    Returns
    -------
    bool
        True when the point shows ``expr != 0``.
    """
    try:
        expr = sp.sympify(expr)
        syms = sorted(expr.free_symbols, key=sp.default_sort_key)
        for x in syms:
            for k, v in x.assumptions0.items():
                ref = _WITNESS.get(k)
                if (ref is not None and ref != v) or (ref is None and (v or k in ("rational", "algebraic"))):
                    return False
        rng = np.random.default_rng(seed)
        point = [sp.Rational(2 * int(rng.integers(500, 1500)) + 1, 2000) for _ in syms]
        vals = []
        for dps in (digits, 2 * digits):
            v = expr.xreplace({x: sp.Float(q, dps) for x, q in zip(syms, point)})
            if not (v.is_Float or v.is_Rational) or v == 0 or not math.isfinite(float(v)):
                return False
            vals.append(sp.Float(v, 2 * digits))
        return bool(abs(vals[0] - vals[1]) <= abs(vals[1]) * sp.Float(10, 2 * digits) ** (10 - digits))
    except (TypeError, ValueError, ZeroDivisionError, ArithmeticError, RecursionError, AttributeError):
        return False


def difference_text(actual, expected) -> str:
    """Which term differs: functions only one side uses, else the leading terms of the difference."""
    fa = {f for f in actual.atoms(sp.Function)}
    fe = {f for f in expected.atoms(sp.Function)}
    only_a = sorted((sp.sstr(f) for f in fa - fe), key=len)
    only_e = sorted((sp.sstr(f) for f in fe - fa), key=len)
    if only_a and only_e:
        return f"the law uses {', '.join(only_a[:2])} where the form has {', '.join(only_e[:2])}"
    if only_a:
        return f"the law has {', '.join(only_a[:2])}, absent from the form"
    terms = sp.Add.make_args(sp.expand(actual - expected))
    terms = sorted(terms, key=lambda t: len(sp.sstr(t)))
    return "law - form = " + _short(sp.Add(*terms[:4]))


def prove_form(graph: StepGraph, what: str, actual, expected, keep: Iterable[str] = (), extra: Sequence = (),
               subs: Mapping | None = None, sample: bool = True, n: int = SAMPLES, seed: int = 0) -> Evidence:
    """That the SX ``actual`` (or tag name) of the law equals the SymPy ``expected``.

    ``expected`` is written in the symbols of :class:`StepGraph` (parameters, inputs, slots, the
    tags ``keep``) and of ``extra`` (``[(sx node, symbol)]``: a quantity of the graph kept under a
    name).  ``subs`` is applied to both sides first (e.g. the sample counter after start-up).
    Symbolic when SymPy simplifies the difference to 0; otherwise sampled at ``n`` random points
    of (state, inputs, parameters): equal to :data:`RTOL` relative, or the term that differs.
    """
    keep = tuple(k for k in keep if not (isinstance(actual, str) and k == actual))
    sx = graph.tag(actual) if isinstance(actual, str) else actual
    act = graph.sympy(sx, keep, extra)
    act = list(act) if isinstance(act, list) else [act]
    exp = [sp.sympify(x) for x in (expected if isinstance(expected, (list, tuple, sp.MatrixBase)) else [expected])]
    if len(exp) != len(act):
        return Evidence(what, False, "symbolic", differs=f"{len(act)} elements where the form has {len(exp)}")
    if subs:
        act, exp = [a.subs(subs) for a in act], [e.subs(subs) for e in exp]
    # the first element SymPy cannot show equal decides: the sampled comparison below covers every element
    undecided = next(([i] for i, (a, e) in enumerate(zip(act, exp)) if not is_zero(a - e)), [])
    if not undecided:
        return Evidence(what, True, "symbolic")
    i0 = undecided[0]
    if not sample:
        return Evidence(what, False, "symbolic", differs=difference_text(act[i0], exp[i0]))
    free = sorted(set().union(*[e.free_symbols for e in exp]) - set((subs or {}).keys()), key=lambda x: x.name)
    missing = [x for x in free if x not in graph.sources]
    if missing:
        return Evidence(what, False, "symbolic", differs=difference_text(act[i0], exp[i0]),
                        detail=f"not sampled: {', '.join(map(str, missing))} are not quantities of the law")
    Z, W, P = graph.random_point_values(n, seed)
    vals = graph.evaluate([sx] + [graph.sources[x] for x in free], Z, W, P)
    a = vals[0].reshape(n, -1)
    args = [v.reshape(n) for v in vals[1:]]
    with np.errstate(all="ignore"):
        cols = []
        for e in exp:
            fe = sp.lambdify(free, e, "numpy")
            cols.append(np.broadcast_to(np.asarray(fe(*args) if free else float(e), dtype=float), (n,)))
        ev = np.column_stack(cols)
        scale = np.maximum(np.maximum(np.abs(a), np.abs(ev)), 1e-300)
        rel = np.where(a == ev, 0.0, np.abs(a - ev) / scale)
    rel = np.where(np.isfinite(a) & np.isfinite(ev), rel, np.where(np.isnan(a) & np.isnan(ev), 0.0, np.inf))
    dev = float(np.max(rel)) if rel.size else 0.0
    if dev <= RTOL:
        return Evidence(what, True, "sampled", points=n, max_deviation=dev)
    j = int(np.argmax(np.max(rel, axis=0)))
    return Evidence(what, False, "sampled", points=n, max_deviation=dev, differs=difference_text(act[j], exp[j]))


def linear_form(graph: StepGraph, what: str, expr, variables: ca.SX, coefficients: np.ndarray,
                rtol: float = RTOL) -> Evidence:
    """That ``expr`` (SX or tag name) is ``coefficients . variables`` exactly: linear in the SX
    ``variables`` (constant Jacobian, nothing else), coefficients equal to ``rtol`` relative."""
    ex = graph.tag(expr) if isinstance(expr, str) else expr
    J = ca.jacobian(ex, variables)
    if not all(J[i].is_constant() for i in range(J.numel())) and J.nnz() > 0:
        return Evidence(what, False, "structural", differs="not linear in the window (the Jacobian is not constant)")
    rest = ca.simplify(ex - ca.mtimes(J, variables))
    zero = ca.substitute(rest, variables, ca.DM.zeros(variables.shape))
    if not (zero.is_zero() or (zero.is_constant() and float(zero) == 0.0)) or ca.depends_on(rest, variables):
        extra = ca.Function("r", [variables], [rest])(np.zeros(variables.numel()))
        if float(np.max(np.abs(np.array(extra)))) != 0.0 or ca.depends_on(rest, variables):
            return Evidence(what, False, "structural", differs="has terms besides the weighted window")
    got = np.array(ca.DM(ca.densify(J)), dtype=float).ravel()
    want = np.asarray(coefficients, dtype=float).ravel()
    if got.size != want.size:
        return Evidence(what, False, "structural", differs=f"{got.size} terms where the form has {want.size}")
    scale = np.maximum(np.maximum(np.abs(got), np.abs(want)), 1e-300)
    rel = np.where(got == want, 0.0, np.abs(got - want) / scale)
    j = int(np.argmax(rel))
    dev = float(rel[j])
    if dev <= rtol:
        return Evidence(what, True, "structural", max_deviation=dev,
                        detail=f"linear in {got.size} window values, coefficients equal to {dev:.2g} relative")
    return Evidence(what, False, "structural", max_deviation=dev,
                    differs=f"coefficient {j} is {got[j]:.17g}, the form has {want[j]:.17g}")


def gl_weights_exact(order: float, L: int) -> np.ndarray:
    """Grunwald-Letnikov weights ``w_j = (-1)^j binom(order, j)``, j < L, in exact rational arithmetic
    (``order`` read as the decimal it prints as), rounded to double once: independent of the
    double-precision recurrence a law uses."""
    a = Fraction(repr(float(order)))
    w, out = Fraction(1), [1.0]
    for j in range(1, int(L)):
        w = w * (j - 1 - a) / j
        out.append(float(w))
    return np.array(out[: int(L)])


def window_shift(graph: StepGraph, slot: str, current) -> Evidence:
    """That slot ``slot`` is a window of past values of ``current``: next = [current; slot[0:n-1]]."""
    sl = graph.slots[slot]
    cur = scalars(current)[0].element_hash()
    nxt = scalars(sl.next)
    old = scalars(sl.sym)
    ok = nxt[0].element_hash() == cur and all(nxt[i].element_hash() == old[i - 1].element_hash() for i in range(1, len(nxt)))
    return Evidence(f"{slot} holds the past values of its signal", ok, "structural",
                    differs="" if ok else f"the update of {slot} is not the shift [v; {slot}[0:{sl.size - 1}]]")


def implicit_layer(sw_val, s, nominal):
    """Width of the implicit layer of a switching value ``sw = clip(s / w, -1, 1)`` read off the graph.

    Parameters
    ----------
    sw_val : sympy.Expr
        The SymPy value of the law's ``sw`` tag (``Min``/``Max`` of its inner branch).
    s : sympy.Symbol
        The sliding variable.
    nominal : sympy.Expr
        The width returned when the inner branch's slope is not a constant in ``s`` (then the proof
        that ``sw = sign(s)`` outside the layer fails on the graph, as it should).

    Returns
    -------
    sympy.Expr
        ``1 / (d sw/ds)`` of the inner branch (docs/equations.md#sall-implicit), or ``nominal``.
    """
    def inner(*args):
        var = [a for a in args if a.free_symbols]
        return var[0] if len(var) == 1 else sp.Min(*args)

    lin = sw_val.replace(sp.Min, inner)
    lin = lin.replace(sp.Max, lambda *args: next((a for a in args if a.free_symbols), sp.Max(*args)))
    slope = sp.simplify(sp.diff(lin, s))
    if slope == 0 or slope.has(s) or slope.has(sp.Min, sp.Max):
        return nominal
    return sp.simplify(1 / slope)


def sampled_property(what: str, predicate: Callable[[int], np.ndarray], n: int = SAMPLES) -> Evidence:
    """``predicate(n) -> bool array``: a property checked at ``n`` random points."""
    ok = np.asarray(predicate(n), dtype=bool)
    bad = int(np.count_nonzero(~ok))
    if bad == 0:
        return Evidence(what, True, "sampled", points=ok.size, max_deviation=0.0)
    return Evidence(what, False, "sampled", points=ok.size, differs=f"fails at {bad} of {ok.size} random points")


def combine(what: str, parts: Sequence[Evidence]) -> Evidence:
    """One evidence for a conjunction of forms (the first that fails says why)."""
    for p in parts:
        if not p.applies:
            return Evidence(what, False, p.how, p.points, p.max_deviation, f"{p.what}: {p.differs}", p.detail)
    hows = {p.how for p in parts}
    how = "sampled" if "sampled" in hows else ("structural" if hows == {"structural"} else "symbolic")
    pts = max((p.points for p in parts), default=0)
    devs = [p.max_deviation for p in parts if p.max_deviation is not None]
    return Evidence(what, True, how, pts, max(devs) if devs else None, "", "; ".join(p.what for p in parts))


# --- what the plant receives ------------------------------------------------------------------------

def control_box(law: Law, size: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` per control channel from the law's ``*_limits`` options (a pair, or one pair per channel); +-inf otherwise."""
    lo, hi = np.full(size, -np.inf), np.full(size, np.inf)
    for name, val in sorted(law.options.items()):
        if not name.endswith("limits") or val is None:
            continue
        try:
            arr = np.array(val, dtype=float)
        except (TypeError, ValueError):
            continue
        if arr.shape == (2,):
            lo, hi = np.full(size, arr[0]), np.full(size, arr[1])
        elif arr.shape == (size, 2):
            lo, hi = arr[:, 0].copy(), arr[:, 1].copy()
    return lo, hi


def output_evidence(graph: StepGraph, n: int = SAMPLES, seed: int = 0) -> Evidence:
    """That the outputs the plant receives equal the analysed control inside the analysed region.

    The analysis reasons about the tag with role ``control``; the plant receives the law's first
    ``n_control`` outputs.  The control tag is replaced by a free symbol ``v`` in those outputs
    (with the region roles 0, :attr:`StepGraph.held`); the outputs must then be ``v`` itself
    (the same SX node: symbolic), or equal ``v`` at ``n`` random points of (state, inputs,
    parameters) with ``v`` inside the law's declared control limits (``*_limits`` options) to
    1e-12 relative.  Otherwise the evidence names the output and the deviation
    (docs/equations.md#sall-analysis-round-two).
    """
    law, b = graph.law, graph.step
    what = "the outputs the plant receives equal the analysed control (inside its limits)"
    ctags = [t for t in b.tags if t.role == "control"]
    outs = [s.name for s in list(law.outputs)[: law.n_control]]
    if len(ctags) != 1:
        return Evidence(what, False, "structural", differs=f"{len(ctags)} tags with role control (one is analysed)")
    tag = ctags[0]
    missing = [o for o in outs if o not in b.outputs]
    if missing:
        return Evidence(what, False, "structural", differs=f"output {missing[0]} is not written")
    out_sx = ca.vertcat(*[ca.densify(ca.vec(b.outputs[o])) for o in outs])
    k = tag.expr.numel()
    if out_sx.numel() != k:
        return Evidence(what, False, "structural", differs=f"outputs {', '.join(outs)} have {out_sx.numel()} elements, "
                                                          f"the control tag {tag.name} {k}")
    v = ca.SX.sym("v_control", k)
    within = [(x, ca.SX(0.0)) for t in b.tags if t.role in REGION_ROLES for x in scalars(t.expr)]
    r = rewrite(out_sx, list(zip(scalars(tag.expr), scalars(v))) + within)
    names = [f"{o}[{i}]" if b.outputs[o].numel() > 1 else o for o in outs for i in range(b.outputs[o].numel())]
    if all(ca.is_equal(ri, vi, 4) for ri, vi in zip(scalars(r), scalars(v))):
        return Evidence(what, True, "symbolic", detail=f"{', '.join(outs)} = {tag.name} (the same graph node)")
    Z, W, P = graph.random_point_values(n, seed)
    V = _inside(law, k, n, np.random.default_rng(seed + 1))
    z = ca.vertcat(*[s.sym for s in b.slots]) if b.slots else ca.SX(0, 1)
    if not all(ca.depends_on(ri, vi) for ri, vi in zip(scalars(r), scalars(v))):
        # CasADi rebuilt the output around the tag's node (e.g. (u + 1) - 1 folded into u's own sum), so the tag
        # is not a sub-expression to replace: compare output and tag as functions of (state, inputs, parameters)
        return _output_by_value(graph, tag, outs, names, rewrite(out_sx, within), rewrite(tag.expr, within), z, Z, W, P, what)
    f = ca.Function("outputs", [z, b.w_vec, b.p_vec, v], [r])
    R = np.array(f.map(n)(Z.T, W.T, P.T, V.T), dtype=float).T.reshape(n, k)
    dev = np.abs(R - V) / np.maximum(np.abs(V), 1.0)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    worst = float(np.max(dev)) if dev.size else 0.0
    if worst <= RTOL:
        return Evidence(what, True, "sampled", n, worst, detail=f"{', '.join(outs)} = {tag.name} within the limits")
    j, i = np.unravel_index(int(np.argmax(dev)), dev.shape)
    return Evidence(what, False, "sampled", n, worst,
                    differs=(f"output {names[i]} = {R[j, i]:.6g} where the analysed control {tag.name} = {V[j, i]:.6g} "
                             f"(relative deviation {worst:.3g} > {RTOL:g}): the plant does not receive the analysed control"))


def _output_by_value(graph: StepGraph, tag, outs, names, out_sx, tag_sx, z, Z, W, P, what) -> Evidence:
    """Outputs against the control tag, both evaluated at the random points where the tag lies inside the limits."""
    b = graph.step
    k = tag.expr.numel()
    f = ca.Function("outputs_tag", [z, b.w_vec, b.p_vec], [ca.densify(ca.vec(out_sx)), ca.densify(ca.vec(tag_sx))])
    n = Z.shape[0]
    R, T = (np.array(x, dtype=float).T.reshape(n, k) for x in f.map(n)(Z.T, W.T, P.T))
    lo, hi = control_box(graph.law, k)
    inside = np.all((T > lo) & (T < hi) & np.isfinite(T), axis=1)
    if int(inside.sum()) < n // 10:
        return Evidence(what, False, "sampled", int(inside.sum()),
                        differs=f"the control tag {tag.name} is not a sub-expression of the outputs and only {int(inside.sum())} "
                                f"of {n} random points put it inside its limits: the outputs cannot be compared with it")
    R, T = R[inside], T[inside]
    dev = np.abs(R - T) / np.maximum(np.abs(T), 1.0)
    dev = np.where(np.isfinite(dev), dev, np.inf)
    worst = float(np.max(dev))
    m = R.shape[0]
    if worst <= RTOL:
        return Evidence(what, True, "sampled", m, worst,
                        detail=f"{', '.join(outs)} = {tag.name} within the limits (compared by value at {m} points)")
    j, i = np.unravel_index(int(np.argmax(dev)), dev.shape)
    return Evidence(what, False, "sampled", m, worst,
                    differs=(f"output {names[i]} = {R[j, i]:.6g} where the analysed control {tag.name} = {T[j, i]:.6g} "
                             f"(relative deviation {worst:.3g} > {RTOL:g}): the plant does not receive the analysed control"))


def _inside(law: Law, k: int, n: int, rng) -> np.ndarray:
    """``n`` random control values strictly inside the law's declared limits (:func:`control_box`)."""
    lo, hi = control_box(law, k)
    V = np.empty((n, k))
    for i in range(k):
        if np.isfinite(lo[i]) and np.isfinite(hi[i]):
            V[:, i] = lo[i] + (hi[i] - lo[i]) * rng.uniform(0.01, 0.99, n)
        else:
            V[:, i] = np.clip(10.0 * rng.standard_normal(n), lo[i] + 1e-9 if np.isfinite(lo[i]) else -np.inf,
                              hi[i] - 1e-9 if np.isfinite(hi[i]) else np.inf)
    return V


def _projection_evidence(graph: StepGraph, t, z, points, n: int, rng) -> Evidence:
    """That the ``projection`` tag ``t`` is 0 whenever its learned quantity is inside its declared box.

    The quantity's nodes (``t.box[0]``) are replaced in the tag by free values inside ``[lo, hi]``:
    interval arithmetic over the whole box when the tag then depends on nothing else, and ``n``
    random points of (state, inputs, parameters) with the quantity uniform in the box plus ``n // 5``
    on its faces and corners (each element at ``lo`` or ``hi``).
    """
    b = graph.step
    what = f"{t.name} (projection) is 0 while the learned quantity is inside its declared box"
    if t.box is None:
        return Evidence(what, False, "structural", differs=f"{t.name} declares no box (tag it with box=(quantity, lo, hi))")
    q, lo, hi = t.box
    lo, hi = float(lo), float(hi)
    els = scalars(q)
    m = len(els)
    y = ca.SX.sym("y_box", m)
    expr = rewrite(ca.densify(ca.vec(t.expr)), list(zip(els, scalars(y))))
    if not ca.depends_on(expr, y):
        return Evidence(what, False, "structural", differs=f"{t.name} does not read its declared quantity: it cannot tell "
                                                          "whether the quantity is inside the box")
    Z, W, P = points
    nf = max(n // 5, 1)
    Y = np.vstack([lo + (hi - lo) * rng.uniform(size=(n, m)), np.where(rng.uniform(size=(nf, m)) < 0.5, lo, hi)])
    k = Y.shape[0]
    idx = rng.integers(0, n, k)
    f = ca.Function("proj", [z, b.w_vec, b.p_vec, y], [expr])
    A = np.array(f.map(k)(Z[idx].T, W[idx].T, P[idx].T, Y.T), dtype=float).T.reshape(k, -1)
    active = np.flatnonzero(np.any(A != 0.0, axis=1))
    box = f"[{lo:g}, {hi:g}]"
    if active.size:
        j = int(active[0])
        e = int(np.flatnonzero(A[j] != 0.0)[0])
        return Evidence(what, False, "sampled", k, 1.0,
                        differs=(f"{t.name} is active at {active.size} of {k} points with the learned quantity inside its "
                                 f"box {box} (e.g. element {e} = {Y[j, e]:.6g}): it clamps inside the box the analysis "
                                 "reads as unclamped"))
    if not (ca.depends_on(expr, z) or ca.depends_on(expr, b.w_vec) or ca.depends_on(expr, b.p_vec)):
        flo, fhi = interval_evaluate(ca.Function("proj_box", [y], [expr]), np.full((1, m), lo), np.full((1, m), hi))
        if np.all(flo == 0.0) and np.all(fhi == 0.0):
            return Evidence(what, True, "interval", k, 0.0, detail=f"{t.name} = 0 on the whole box {box} (interval arithmetic)")
    return Evidence(what, True, "sampled", k, 0.0, detail=f"{t.name} = 0 at {k} points with the quantity in {box}")


def role_evidence(graph: StepGraph, n: int = SAMPLES, seed: int = 0) -> list[Evidence]:
    """That the region roles do what the analysis reads them as (docs/equations.md#sall-analysis-round-two).

    The analysis sets every ``anti_windup`` and ``projection`` tag to 0.  That is sound only when
    (1) an ``anti_windup`` tag is 0 whenever the control (the tag with role ``control``, replaced by
    a free value inside the declared limits) is inside its limits, at ``n`` random points of
    (state, inputs, parameters); and (2) no tag of either role changes an output: every output
    is the same with the tag forced to 0 and to 1 at those points (the roles may only hold or clamp
    states); (3) a ``projection`` tag is 0 whenever its learned quantity is inside its declared box
    (:attr:`~smcgen.core.law.Tag.box`; interval arithmetic over the box, or ``n`` sampled points).
    """
    law, b = graph.law, graph.step
    region = [t for t in b.tags if t.role in REGION_ROLES]
    if not region:
        return []
    ctags = [t for t in b.tags if t.role == "control"]
    out_sx = ca.vertcat(*[ca.densify(ca.vec(v)) for v in b.outputs.values()])
    z = ca.vertcat(*[s.sym for s in b.slots]) if b.slots else ca.SX(0, 1)
    Z, W, P = graph.random_point_values(n, seed)
    rng = np.random.default_rng(seed + 2)
    pairs, V, v = [], np.zeros((n, 0)), ca.SX.sym("v_control", 0)
    if len(ctags) == 1:
        k = ctags[0].expr.numel()
        v = ca.SX.sym("v_control", k)
        pairs = list(zip(scalars(ctags[0].expr), scalars(v)))
        V = _inside(law, k, n, rng)
    out = []
    aw = [t for t in region if t.role == "anti_windup"]
    if aw and len(ctags) != 1:
        out += [Evidence(f"{t.name} (anti_windup) is 0 while the control is inside its limits", False, "structural",
                         differs="no single control tag to test it against") for t in aw]
    elif aw:
        els = [x for t in aw for x in scalars(t.expr)]
        f = ca.Function("aw", [z, b.w_vec, b.p_vec, v], [rewrite(ca.vertcat(*els), pairs)])
        A = np.array(f.map(n)(Z.T, W.T, P.T, V.T), dtype=float).T.reshape(n, len(els))
        i0 = 0
        for t in aw:
            m = t.expr.numel()
            active = np.flatnonzero(np.any(A[:, i0:i0 + m] != 0.0, axis=1))
            i0 += m
            ok = active.size == 0
            out.append(Evidence(f"{t.name} (anti_windup) is 0 while the control is inside its limits", ok, "sampled", n,
                                0.0 if ok else 1.0,
                                differs="" if ok else (f"{t.name} is active at {active.size} of {n} points with the control inside "
                                                       f"its limits (e.g. control = {V[active[0]].tolist()}): it acts on more "
                                                       "than a limited control")))
    out += [_projection_evidence(graph, t, z, (Z, W, P), n, rng) for t in region if t.role == "projection"]
    # no region tag changes an output: all 0, all 1 and random 0/1 patterns give the same outputs
    els = [x for t in region for x in scalars(t.expr)]
    sizes = [t.expr.numel() for t in region]
    a = ca.SX.sym("a_role", len(els))
    r = rewrite(out_sx, pairs + list(zip(els, scalars(a))))
    f = ca.Function("outs", [z, b.w_vec, b.p_vec, v, a], [r]).map(n)
    base = np.array(f(Z.T, W.T, P.T, V.T, np.zeros((len(els), n))), dtype=float)
    bits = (rng.uniform(size=(len(els), n)) < 0.5).astype(float)
    changed = np.zeros(len(region), dtype=bool)
    for pattern in (np.ones((len(els), n)), bits):
        Op = np.array(f(Z.T, W.T, P.T, V.T, pattern), dtype=float)
        if np.all((Op == base) | (np.isnan(Op) & np.isnan(base))):
            continue
        i0 = 0
        for j, m in enumerate(sizes):  # which tag: that tag alone set to 1
            one = np.zeros((len(els), n))
            one[i0:i0 + m] = 1.0
            i0 += m
            Oj = np.array(f(Z.T, W.T, P.T, V.T, one), dtype=float)
            changed[j] |= not np.all((Oj == base) | (np.isnan(Oj) & np.isnan(base)))
        if not changed.any():
            changed[:] = True  # only a combination changes an output: none of them is proved
    for t, c in zip(region, changed):
        out.append(Evidence(f"{t.name} ({t.role}) changes no output (it only holds or clamps states)", not c, "sampled", n,
                            1.0 if c else 0.0,
                            differs=(f"an output differs with {t.name} = 0 and = 1: the tag changes what the plant receives, "
                                     "not only a state") if c else ""))
    return out


# --- continuous-time reading ------------------------------------------------------------------------

class ContinuousModel:
    """The continuous-time reading of a sampled law (see the module docstring).

    Each reading replaces a quantity of the step by a SymPy symbol with a known time derivative
    and records the evidence that the step has the form the reading presumes.
    """

    def __init__(self, graph: StepGraph, keep: Iterable[str] = ()):
        self.g = graph
        self.keep = list(keep)
        self.extra: list[tuple[ca.SX, object]] = []
        self.values: dict[sp.Symbol, sp.Expr] = {}  # symbol -> what it stands for
        self.rates: dict[sp.Symbol, sp.Expr] = {}
        self.evidence: list[Evidence] = []
        self.steady = {graph.slot_symbols["k"]: STEADY_K} if "k" in graph.slot_symbols else {}

    def keep_tags(self, *names: str) -> None:
        self.keep += [n for n in names if n not in self.keep]

    def sympy(self, expr, exclude: Iterable[str] = ()):
        """SymPy value of ``expr`` (SX or tag name) under the readings; tags ``exclude`` are expanded."""
        ex = set(exclude) | ({expr} if isinstance(expr, str) else set())
        e = self.g.sympy(expr, [k for k in self.keep if k not in ex], self.extra)
        e = e.subs(self.steady) if self.steady else e
        return e.subs(self.values) if self.values else e

    def rate(self, symbol, expr) -> None:
        """Declare d(symbol)/dt = expr (an input's rate, a measured output's derivative)."""
        self.rates[symbol] = sp.sympify(expr)

    def integrator(self, slot: str, integrand, what: str = "") -> sp.Symbol:
        """Slot ``slot`` is a running integral of ``integrand`` (SymPy in graph symbols, or a tag name):
        its updated value is read as a symbol with that rate.  Returns the symbol."""
        g = self.g
        sl = g.slots[slot]
        z = g.slot_symbols[slot]
        rate = g.tag_symbol(integrand) if isinstance(integrand, str) else sp.sympify(integrand)
        if isinstance(integrand, str):
            self.keep_tags(integrand)
        ev = prove_form(g, what or f"{slot}(k) = {slot}(k-1) + Ts {_short(rate, 60)} (running integral)", sl.next,
                        z + sympy_const(g.Ts) * rate, keep=self.keep, extra=self.extra, subs=self.steady)
        self.evidence.append(ev)
        sym = sp.Symbol(f"I_{slot}", real=True)
        self.extra.append((sl.next, sym))
        self.rates[sym] = rate
        return sym

    def hold(self, slot: str, what: str = "") -> sp.Symbol:
        """Slot ``slot`` keeps its value after the first sample (rate 0)."""
        g = self.g
        sl = g.slots[slot]
        z = g.slot_symbols[slot]
        ev = prove_form(g, what or f"{slot} is held after the first sample", sl.next, z, keep=self.keep,
                        extra=self.extra, subs=self.steady)
        self.evidence.append(ev)
        sym = sp.Symbol(slot, real=True)
        self.extra.append((sl.next, sym))
        self.rates[sym] = sp.Integer(0)
        return sym

    def backward_difference(self, tag: str, signal: str, prev_slot: str, reference=None, derivative=None,
                            what: str = "") -> None:
        """Tag ``tag`` is ``reference - (signal_k - signal_(k-1))/Ts`` (``prev_slot`` holds the previous
        sample): read as ``reference - derivative`` (``derivative`` the symbol of d signal/dt)."""
        g = self.g
        y = g.symbols[signal]
        prev = g.slot_symbols[prev_slot]
        ref = sp.Integer(0) if reference is None else sp.sympify(reference)
        ev1 = prove_form(g, f"{prev_slot} holds the previous sample of {signal}", g.next(prev_slot), y)
        ev2 = prove_form(g, what or f"{tag} = {_short(ref, 40)} - ({signal}(k) - {signal}(k-1))/Ts", tag,
                         ref - (y - prev) / sympy_const(g.Ts), keep=self.keep, extra=self.extra, subs=self.steady)
        self.evidence += [ev1, ev2]
        self.keep_tags(tag)
        self.values[g.tag_symbol(tag)] = ref - derivative

    def reading(self, symbol, value=None, rate=None) -> None:
        """A quantity read as ``value`` (default itself) with time derivative ``rate`` (None: unknown)."""
        if value is not None:
            self.values[symbol] = sp.sympify(value)
        if rate is not None:
            self.rates[symbol] = sp.sympify(rate)

    def derivative(self, expr) -> tuple[sp.Expr, list[sp.Symbol]]:
        """d/dt by the chain rule: ``(derivative, symbols without a rate that it depends on)``.

        Parameters are constant.  A symbol without a declared rate is returned in the second list
        (the derivative is then incomplete and the caller reports it).
        """
        params = {s for s in self.g.symbols.values() if isinstance(s, sp.Symbol)
                  and s.name in self.g.law.params.names}
        out = sp.Integer(0)
        missing = []
        for s in sorted(expr.free_symbols, key=lambda x: x.name):
            if s in params:
                continue
            d = sp.diff(expr, s)
            if d == 0:
                continue
            if s not in self.rates:
                missing.append(s)
                continue
            out += d * self.rates[s]
        return out, missing


def cancel_by_value(cm: "ContinuousModel", expr, names: Iterable[str]):
    """``expr`` with the kept tags ``names`` expanded where the law uses them in an equal, rebuilt form.

    A quantity kept as a symbol (e.g. an estimate ``G_hat``) that the law also uses in a form CasADi
    rebuilt (``0.5 (G_hat + G_hat)`` folded into its own sum) appears in ``expr`` as the symbol and
    as its expansion, which cancel by value but not by name.  Expanding the tag through the model's
    readings (:meth:`ContinuousModel.sympy`) is kept only when it removes symbols and introduces
    none, i.e. when the two forms cancel; otherwise ``expr`` is returned unchanged, the tag named.
    """
    out = sp.sympify(expr)
    for name in names:
        sym = cm.g.tag_symbol(name)
        for x in (sym if isinstance(sym, list) else [sym]):
            if not out.has(x):
                continue
            val = cm.sympy(name)
            val = val[sym.index(x)] if isinstance(sym, list) else val
            new = sp.expand(out.subs(x, val))
            if new.free_symbols < out.free_symbols:
                out = new
    return out


_SX_FUNCS = {"Abs": ca.fabs, "sign": ca.sign, "sqrt": ca.sqrt, "exp": ca.exp, "log": ca.log, "tanh": ca.tanh, "sin": ca.sin,
             "cos": ca.cos, "Min": ca.fmin, "Max": ca.fmax}


def _interval_bound(expr, ranges) -> tuple[float, float] | None:
    """``(lo, hi)`` of the SymPy ``expr`` over the box ``ranges`` by :func:`smcgen.core.interval.evaluate`, or None."""
    syms = sorted(expr.free_symbols, key=lambda x: x.name)
    xs = ca.SX.sym("x", len(syms))
    try:
        f = ca.Function("remainder", [xs], [sp.lambdify(syms, expr, modules=[_SX_FUNCS])(*[xs[i] for i in range(len(syms))])])
        lo, hi = interval_evaluate(f, np.array([ranges[x][0] for x in syms], dtype=float), np.array([ranges[x][1] for x in syms], dtype=float))
    except (TypeError, ValueError, NotImplementedError, RuntimeError, KeyError, NameError):
        return None
    lo, hi = float(np.min(lo)), float(np.max(hi))
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None


def lumped_split(sdot, s: sp.Symbol, cancelled: Mapping[str, sp.Expr], assumed: Sequence["Bounded"],
                 allowed: Iterable[sp.Symbol] = (), ranges: Mapping[sp.Symbol, tuple[float, float]] | None = None,
                 stated: Mapping[sp.Symbol, str] | None = None) -> dict:
    """What the law cancels of the lumped term and what remains in ``ds/dt`` (docs/equations.md#sall-analysis-round-two).

    ``cancelled`` names each part of the plant's lumped term the law is meant to cancel (e.g.
    ``{"G_hat": G_hat}``); its coefficient in ``sdot`` must be 0.  ``assumed`` are the remaining
    parts with a stated bound (the user's assumption).  Every other term of ``sdot`` that is not a
    function of ``s`` and of the ``allowed`` symbols (parameters, bounds) is a remainder: bounded by
    interval arithmetic over ``ranges`` (:mod:`smcgen.core.interval`) when every symbol it contains
    has a declared range, else an assumption the user must supply.  ``stated`` gives the text of an
    assumed part's assumption where it is not ``|part| <= bound`` (e.g. a bound on its rate).  Returns ``cancelled`` and
    ``uncancelled`` (names), ``remainder`` (SymPy), ``remainder_bound`` (``(lo, hi)`` or None) and
    ``text`` (one sentence for a condition's detail).
    """
    e = sp.expand(sp.sympify(sdot))
    allowed = (set(allowed) | {s} | {b.bound for b in assumed if b.bound is not None}) - {b.symbol for b in assumed}
    done, left = [], []
    for name, x in cancelled.items():
        (left if e.has(x) and sp.expand(sp.diff(e, x)) != 0 else done).append(name)
    own = [t for t in sp.Add.make_args(e) if t.free_symbols <= allowed]
    rest = sp.expand(e - sp.Add(*own) - sum((sp.diff(e, b.symbol) * b.symbol for b in assumed), sp.Integer(0)))
    rest_bound = None
    if rest != 0 and ranges and rest.free_symbols <= set(ranges):
        rest_bound = _interval_bound(rest, ranges)
    parts = []
    if done:
        parts.append(f"the law cancels {', '.join(done)}")
    if assumed:
        stated = stated or {}
        parts.append("what remains of the lumped term, " + ", ".join(
            stated[b.symbol] if b.symbol in stated else f"|{b.symbol}| <= {_short(b.bound, 80)}" if b.bound is not None
            else f"{b.lo} <= {b.symbol} <= {b.hi}" for b in assumed)
            + ", is the assumption the user supplies")
    if rest != 0:
        names = ", ".join(sorted(map(str, rest.free_symbols - allowed)))
        parts.append(f"the law leaves {_short(rest)} uncancelled" + (f" ({', '.join(left)} not cancelled)" if left else "")
                     + (f", bounded in [{rest_bound[0]:.6g}, {rest_bound[1]:.6g}] over the declared ranges ("
                        + ", ".join(f"{x} in [{ranges[x][0]:.4g}, {ranges[x][1]:.4g}]" for x in sorted(rest.free_symbols, key=str))
                        + ", interval arithmetic)"
                        if rest_bound is not None else
                        f": a state-dependent term in {names}; the condition rests on a bound on it over the operating range, "
                        "an assumption the user must supply (no range is declared for it)"))
    return {"cancelled": done, "uncancelled": left, "remainder": rest, "remainder_bound": rest_bound,
            "text": "; ".join(parts)}


def remainder_assumption(split: dict) -> dict:
    """The assumption an uncancelled remainder of :func:`lumped_split` needs, for a condition's ``assumed``.

    ``{}`` when nothing remains or the remainder is bounded over declared ranges; else one entry
    naming the bound the user must supply, valued ``inf`` (no bound is known).
    """
    rem = split["remainder"]
    if rem == 0 or split["remainder_bound"] is not None:
        return {}
    return {f"bound on |{sp.sstr(rem)}| (uncancelled, the user must supply)": math.inf}


# --- reaching conditions -------------------------------------------------------------------------------

@dataclass
class Bounded:
    """A lumped quantity with a stated bound: ``|symbol| <= bound`` (``symmetric``) or ``lo <= symbol <= hi``."""

    symbol: sp.Symbol
    bound: sp.Expr | None = None
    lo: sp.Expr | None = None
    hi: sp.Expr | None = None


def worst_case(expr, bounded: Sequence[Bounded]) -> tuple[sp.Expr, list[str]]:
    """Upper bound of ``expr`` over the bounded quantities (``expr`` affine in each).

    Returns ``(bound, problems)``; a problem is a quantity ``expr`` is not affine in.
    """
    e = sp.expand(expr)
    problems = []
    for bq in bounded:
        x = bq.symbol
        if not e.has(x):
            continue
        c = sp.expand(sp.diff(e, x))
        if c.has(x):
            problems.append(f"not affine in {x}")
            continue
        rest = sp.expand(e - c * x)
        if bq.bound is not None:
            e = rest + sp.Abs(c) * bq.bound
        else:
            if c.is_nonpositive:
                e = rest + c * bq.lo
            elif c.is_nonnegative:
                e = rest + c * bq.hi
            else:
                e = rest + sp.Max(c * bq.lo, c * bq.hi)
        e = sp.expand(e)
    return e, problems


@dataclass
class ReachingResult:
    """``s ds/dt <= -eta |s|`` for ``|s| > layer`` (each side), or why the argument does not apply."""

    eta: sp.Expr | None  # the margin (SymPy, in parameters and assumption symbols); None when it does not apply
    sides: dict  # {+1: margin, -1: margin}
    evidence: Evidence
    sdot: sp.Expr
    layer: sp.Expr


def reaching(sdot, s: sp.Symbol, bounded: Sequence[Bounded], layer=0, allowed: Iterable[sp.Symbol] = (),
             what: str = "s ds/dt <= -eta |s|") -> ReachingResult:
    """The margin ``eta`` of ``s ds/dt <= -eta |s|`` outside ``|s| <= layer``.

    For each side ``s = +-(layer + t)``, ``t > 0``, ``d|s|/dt = sign(s) ds/dt`` is bounded over the
    ``bounded`` quantities; what remains must depend only on ``allowed`` symbols (parameters,
    assumption bounds) and on ``t``, and not increase with ``t`` (then the worst case is at the
    layer).  ``eta`` is the smaller of the two sides' margins.
    """
    t = sp.Symbol("t_s", positive=True)
    layer = sp.sympify(layer)
    allowed = set(allowed) | {t}
    margins = {}
    for side in (1, -1):
        a = layer + t
        rate = sp.expand(side * sp.sympify(sdot).subs(s, side * a))
        rate = sp.piecewise_fold(rate)
        bound, problems = worst_case(rate, bounded)
        if bound.free_symbols - allowed and sp.count_ops(bound) <= SIMPLIFY_OPS and not bound.has(sp.tanh, sp.Piecewise):
            bound = sp.cancel(bound)
        if problems:
            return ReachingResult(None, {}, Evidence(what, False, "symbolic", differs="; ".join(problems)), sdot, layer)
        stray = sorted(bound.free_symbols - allowed, key=lambda x: x.name)
        if stray or bound.has(sp.Piecewise):
            why = (f"unbounded terms in {', '.join(map(str, stray))}" if stray
                   else "the switching term is piecewise outside the boundary layer")
            return ReachingResult(None, {}, Evidence(what, False, "symbolic", differs=f"{why}: d|s|/dt <= {_short(bound)}"),
                                  sdot, layer)
        if bound.has(t):
            slope = sp.diff(bound, t)
            if not slope.is_nonpositive:
                slope = sp.simplify(slope)
            if not slope.is_nonpositive:
                return ReachingResult(None, {}, Evidence(what, False, "symbolic",
                                                         differs=f"d|s|/dt <= {_short(bound)} may grow with |s|"), sdot, layer)
            bound = sp.limit(bound, t, 0, "+")
        margins[side] = sp.expand(-bound)
    eta = margins[1] if sp.expand(margins[1] - margins[-1]) == 0 else sp.Min(margins[1], margins[-1])
    return ReachingResult(eta, margins, Evidence(what, True, "symbolic",
                                                 detail=f"s ds/dt <= -({_short(eta, 80)}) |s| for |s| > {layer}"), sdot, layer)


def threshold_relation(derived, printed, values: Mapping[str, float] | None = None, side: str = "upper") -> str:
    """How a printed threshold relates to the derived one, computed (docs/equations.md#sall-analysis-round-two).

    Both are thresholds on the same quantity ``x``: ``x < threshold`` (``side="upper"``) or
    ``x > threshold`` (``side="lower"``).  Returns ``"same"`` when SymPy shows them equal,
    ``"stronger"`` when the printed condition excludes every ``x`` the derived one excludes and
    more (it is sufficient for the derived one), ``"weaker"`` when it admits an ``x`` the derived
    condition rejects, decided symbolically from the parameters' signs or, failing that, at
    ``values``; ``"differs"`` when neither decides.
    """
    d = sp.sympify(derived) if derived is not None else None
    p = sp.sympify(printed) if printed is not None else None
    if d is None or p is None or d.has(sp.nan) or p.has(sp.nan):
        return "differs (no derived threshold)" if d is None or d.has(sp.nan) else "differs"
    diff = sp.simplify(d - p)
    if diff == 0:
        return "same"
    gap = diff if side == "upper" else -diff  # > 0: the printed threshold is the tighter one
    sign = gap.is_positive
    if sign is None and gap.is_negative:
        sign = False
    if sign is None and values is not None:
        try:
            v = numeric(gap, values)
        except (AnalysisError, TypeError, ValueError):
            v = math.nan
        sign = None if not math.isfinite(v) or v == 0 else v > 0
    if sign is None:
        return "differs"
    return "stronger" if sign else "weaker"


def routh_hurwitz(coeffs: Sequence[sp.Expr]) -> list[sp.Expr]:
    """First column of the Routh array of ``c0 s^n + ... + cn`` (all of one sign <=> Hurwitz)."""
    c = [sp.sympify(x) for x in coeffs]
    n = len(c) - 1
    rows = [c[0::2], c[1::2] + [sp.Integer(0)] * (len(c[0::2]) - len(c[1::2]))]
    while len(rows) < n + 1:
        a, b = rows[-2], rows[-1]
        if b[0] == 0:
            break
        new = [sp.simplify((b[0] * a[i + 1] - a[0] * b[i + 1]) / b[0]) for i in range(len(a) - 1)] + [sp.Integer(0)]
        rows.append(new)
    return [r[0] for r in rows[: n + 1]]


# --- the analysis object ---------------------------------------------------------------------------------

@dataclass
class Reaching:
    """What the trajectory check needs: the sliding variables (law outputs), ``eta`` and the layer."""

    signals: Sequence[str]
    eta: Sequence[float]
    layer: Sequence[float]
    statement: str = "s ds/dt <= -eta |s|"


@dataclass
class Bound:
    """An assumed bound and how to measure the quantity along a simulated loop.

    ``measure(run, law, values) -> array`` (the quantity per sample); the table reports its max |.|
    (``kind="max"``) or its min (``kind="min"``) against ``value``.
    """

    name: str
    value: float
    unit: str
    measure: Callable
    kind: str = "max"
    used_by: str = ""


_CACHE: dict[str, dict] = {}
_SOURCES: dict[str, bytes] = {}


def _source(module_name: str) -> bytes:
    if module_name not in _SOURCES:
        mod = sys.modules.get(module_name)
        path = getattr(mod, "__file__", None)
        _SOURCES[module_name] = Path(path).read_bytes() if path and Path(path).exists() else module_name.encode()
    return _SOURCES[module_name]


def _graph_hash(h, f: ca.Function) -> None:
    """Feed the instruction list of the SX function ``f`` (operations, operands, constants) to ``h``."""
    if not f.is_a("SXFunction"):
        f = f.expand()
    parts = []
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        parts.append(f"{op}:{f.instruction_input(k)}:{f.instruction_output(k)}"
                     + (f"={f.instruction_constant(k)!r}" if op == ca.OP_CONST else ""))
    h.update(";".join(parts).encode())


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return sorted((str(k), _plain(x)) for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def law_key(law: Law, plant=None, analysis_modules: Sequence[str] = ()) -> str:
    """A hash of everything a derived verdict depends on (docs/equations.md#sall-analysis-round-two).

    The law's definition (its step and tag graphs, slot, input, parameter and tag names and roles),
    its class (the classes of its MRO and the source of their modules: a law or analysis picks
    forms by its class, e.g. ``analysis_class``), its structural options and parameter defaults
    (an analysis may sample the law's update at its defaults), the plant model's equations,
    parameters and declared signal ranges, the declared boxes of projection tags, and the source
    of the analysis code (so a changed derivation is never read from the cache).  The title is not
    part of it.
    """
    h = hashlib.sha256()
    law_mods = [c.__module__ for c in type(law).__mro__ if c.__module__ not in ("builtins",)]
    for m in (__name__, "smcgen.core.translate", *analysis_modules, *law_mods):
        h.update(_source(m))
    h.update(repr([f"{c.__module__}.{c.__qualname__}" for c in type(law).__mro__]).encode())
    h.update(repr(_plain(dict(law.options))).encode())
    h.update(repr(sorted((k, repr(v)) for k, v in law.resolve().items())).encode())
    _graph_hash(h, law.step_function)
    _graph_hash(h, law.tag_function)
    h.update(repr([(s.name, s.size) for s in law.slots]).encode())
    h.update(repr([(s.name, s.size) for s in law.inputs] + list(law.params.names)).encode())
    h.update(repr([(t.name, t.expr.numel(), t.role) for t in law.tags]).encode())  # roles decide the analysed region
    h.update(repr([(t.name, t.box[1:]) for t in law.tags if t.box is not None]).encode())  # the declared boxes
    h.update(repr(law.Ts).encode())
    if plant is not None:
        x, u, d, th = (ca.SX.sym(n, k) for n, k in (("x", plant.nx), ("u", plant.nu), ("d", plant.nd), ("th", len(plant.params))))
        h.update(type(plant).__qualname__.encode())
        h.update(repr([p.name for p in plant.params] + [p.default for p in plant.params] + list(plant.x0)
                      + list(plant.d_nominal)).encode())
        h.update(repr([(sg.name, getattr(sg, "range", None)) for sigs in (plant.states, plant.inputs, plant.disturbances, plant.outputs)
                       for sg in sigs]).encode())  # the declared ranges a plant quantity is bounded over
        _graph_hash(h, ca.Function("f", [x, u, d, th], [plant.f(x, u, d, th), plant.h(x, th)]))
    return h.hexdigest()


class Analysis:
    """Base of a law's derived analysis (subclassed in ``laws/<paper>/analysis.py``).

    :meth:`derive` forms the symbolic part once per law definition and plant (cached by
    :func:`law_key`); :meth:`conditions` evaluates it for parameter values and assumptions;
    :meth:`reaching` and :meth:`bounds` feed :func:`trajectory_table`.
    """

    def __init__(self, law: Law, plant=None):
        self.law = law
        self.plant = plant

    @property
    def derived(self) -> dict:
        """The symbolic part, from the in-process cache, the disk cache (:func:`smcgen.core.diskcache.cached`,
        keyed by :func:`law_key`) or :meth:`derive`."""
        mods = sorted({c.__module__ for c in type(self).__mro__ if c.__module__ not in ("builtins", __name__)})
        key = key_digest(law_key(self.law, self.plant, mods), type(self).__qualname__)
        if key not in _CACHE:
            _CACHE[key] = cached("analysis", key, self._derive_all)
        return _CACHE[key]

    def _derive_all(self) -> dict:
        """:meth:`derive` and the output evidence (:func:`output_evidence`), which joins the closed-loop evidence."""
        g = StepGraph(self.law)
        d = self.derive(g)
        ev = output_evidence(g)
        roles = role_evidence(g)
        d["outputs"], d["roles"] = ev, roles
        if isinstance(d.get("evidence"), list):
            d["evidence"] = d["evidence"] + [ev] + roles
        return d

    def derive(self, graph: StepGraph) -> dict:  # pragma: no cover - written by a law's analysis
        raise NotImplementedError

    def conditions(self, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None) -> list[CheckResult]:
        raise NotImplementedError  # pragma: no cover

    def reaching(self, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None) -> Reaching | None:
        return None

    def bounds(self, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None) -> list[Bound]:
        return []

    def sampled(self, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None) -> list:
        """The sampled law of each sliding variable (:class:`SampledLaw`); empty when the analysis derives none."""
        return []


def numeric(expr, values: Mapping) -> float:
    """A SymPy expression evaluated with ``{name: value}`` for its symbols.

    A value that is not a real number (NaN, complex infinity, a complex value) is returned as NaN,
    so a comparison with it fails instead of raising (docs/equations.md#sall-analysis-round-two).
    """
    e = sp.sympify(expr)
    sub = {s: values[s.name] for s in e.free_symbols if s.name in values}
    missing = [s.name for s in e.free_symbols if s.name not in values]
    if missing:
        raise AnalysisError(f"no value for {', '.join(sorted(missing))} in {_short(e)}")
    v = e.subs(sub).evalf(30)
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _not_finite(x) -> bool:
    return x is not None and isinstance(x, (float, int, np.floating)) and math.isnan(float(x))


def checked_conditions(law: Law, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None,
                       on_error=None) -> list[CheckResult]:
    """The law's conditions (``law.conditions``) as ``smcgen inspect``, ``generate``, ``tune`` and the pytest plugin read them.

    The one path to the conditions (docs/equations.md#sall-analysis-round-two): the caller attaches
    the plant first (:meth:`smcgen.core.case.CaseStudy.with_plant`).  A condition whose value or
    bound is NaN fails, saying so; an analysis that cannot be formed or evaluated on a law that
    builds (a missing tag, a term SymPy cannot compare, an unbounded quantity) gives one failing
    condition ``analysis`` naming the error, with evidence that does not apply -- never an
    internal error.  A parameter or assumption error (:class:`~smcgen.core.params.ParameterError`)
    is the user's and propagates.  ``on_error(exc)``, if given, sees any other error first and may
    raise its own (the model-file loader turns an error in a user's own ``conditions()`` into one
    line naming the file and line).
    """
    try:
        checks = list(law.conditions(values, assumptions))
    except ParameterError:
        raise
    except (SmcgenError, ArithmeticError, TypeError, ValueError, KeyError, IndexError, NotImplementedError,
            RecursionError, AttributeError) as exc:
        if on_error is not None:
            on_error(exc)
        why = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
        return [CheckResult("analysis", "the law's stability analysis can be formed and evaluated", "analysis", False,
                            detail=f"the analysis of {law.name} could not be evaluated: {why}", origin="derived",
                            origin_detail="the law graph and its analysis",
                            evidence=[Evidence("analysis formed on the law graph", False, "structural", differs=why)])]
    for c in checks:
        bad = [n for n in ("value", "bound", "lower") if _not_finite(getattr(c, n))]
        if bad and c.passed and c.required:
            c.passed = False
            c.detail = (c.detail + "; " if c.detail else "") + f"fails: {' and '.join(bad)} not a number (NaN)"
    return checks



# --- the sampled law ---------------------------------------------------------------------------------

SAMPLED_GRID = 4001  # points of |s| per side in the one-step map's checks


@dataclass
class SampledLaw:
    """What the zero-order hold does to a reaching law (docs/equations.md#sall-sampled-law).

    Attributes
    ----------
    signal : str
        The sliding variable (a law output).
    discretisation : str
        The one-step map used (which plant discretisation).
    band : float
        The predicted quasi-sliding band: |s_k| stays <= band once inside it.
    Ts : float
        The law's sample time.
    Ts_max : float
        The largest Ts for which |s_(k+1)| < |s_k| holds outside the band over the operating range
        (``inf``: every Ts, the band growing with Ts).
    holds : bool
        The decrease holds outside the band at the law's Ts.
    order : str
        How the band scales with Ts (``"Ts"`` for a sign law, ``"Ts^2"`` for the super-twisting family).
    detail : str
        The map and the numbers it rests on.
    """

    signal: str
    discretisation: str
    band: float
    Ts: float
    Ts_max: float
    holds: bool
    order: str
    detail: str = ""

    def as_dict(self) -> dict:
        """Plain data for ``smcgen inspect --json`` (origin: derived, sampled law)."""
        return {"signal": self.signal, "discretisation": self.discretisation, "band": self.band, "Ts": self.Ts,
                "Ts_max": self.Ts_max if math.isfinite(self.Ts_max) else None, "holds": self.holds, "order": self.order,
                "detail": self.detail, "origin": "derived, sampled law"}

    def check(self, name: str = "sampled_reaching") -> CheckResult:
        """The informational condition ``Ts < Ts_max`` with the predicted band (origin derived, sampled law)."""
        return CheckResult(name, f"Ts < Ts_max: |{self.signal}_(k+1)| < |{self.signal}_k| outside the band "
                           f"{self.band:.4g} (sampled law, band of order {self.order})", "sampled law (ZOH)",
                           self.holds, value=self.Ts, bound=self.Ts_max if math.isfinite(self.Ts_max) else None,
                           detail=f"informational (not required): {self.detail}", required=False, origin="derived",
                           origin_detail=f"sampled law: {self.discretisation}")


def _envelopes(sdot, s: sp.Symbol, bounded: Sequence[Bounded], values: Mapping[str, float]):
    """(lower, upper) numeric envelopes of ds/dt as functions of s over the bounded quantities, or a reason."""
    hi, p1 = worst_case(sdot, bounded)
    lo, p2 = worst_case(-sdot, bounded)
    if p1 or p2:
        return None, "; ".join(p1 + p2)
    fs = []
    for e in (-lo, hi):
        e = sp.sympify(e)
        sub = {x: values[x.name] for x in e.free_symbols if x.name in values}
        e = e.subs(sub)
        stray = sorted(str(x) for x in e.free_symbols - {s})
        if stray:
            return None, f"no value for {', '.join(stray)}"
        fs.append(sp.lambdify(s, e, "numpy"))
    return fs, ""


def sampled_sign_law(signal: str, sdot, s: sp.Symbol, bounded: Sequence[Bounded], values: Mapping[str, float], Ts: float,
                     s_max: float, discretisation: str, band_limit: float | None = None) -> SampledLaw | None:
    """The one-step map ``s_(k+1) = s_k + Ts ds/dt(s_k)`` of a first-order sliding law under the zero-order hold.

    ``ds/dt`` is the derived closed loop (the lumped terms within their bounds, the control held
    over the sample: explicit Euler of the model the continuous-time analysis used).  The band is
    the smallest ``b`` with ``|s_k| <= b => |s_(k+1)| <= b`` over the worst case of the lumped terms
    (Gao, Wang and Homaifa 1995; Bartoszewicz 1998: of order Ts (switching gain + bound) for a sign
    law); the decrease ``|s_(k+1)| < |s_k|`` outside it (Sarpturk, Istefanopulos and Kaynak 1987) is
    checked on a grid of ``|s|`` up to ``s_max``; ``Ts_max`` is the largest Ts (bisection) for which
    it holds with the band below ``band_limit`` (the boundary layer of a saturated law, whose linear
    part the continuous-time analysis uses; default ``s_max``: the band as large as the operating
    range).  A ``SampledLaw`` saying why when ds/dt has a quantity without a value.
    """
    band_limit = s_max if band_limit is None else float(band_limit)
    key = _sampled_key(signal, sdot, s, bounded, values, Ts, s_max, discretisation, band_limit)
    if key is not None and key in _SAMPLED_MEMO:
        return dataclasses.replace(_SAMPLED_MEMO[key])
    out = _sign_law_map(signal, sdot, s, bounded, values, Ts, s_max, discretisation, band_limit)
    if key is not None:
        if len(_SAMPLED_MEMO) >= 256:
            _SAMPLED_MEMO.clear()
        _SAMPLED_MEMO[key] = dataclasses.replace(out)
    return out


# sampled_sign_law by content: the map, its bounds and the values it reads (a law's conditions and its report, or a
# derivation read back from the disk cache, ask for the same map again; the band's fixed point can take seconds)
_SAMPLED_MEMO: dict = {}


def _sampled_key(signal, sdot, s, bounded, values, Ts, s_max, discretisation, band_limit):
    """The content :func:`sampled_sign_law` depends on, or None (a value it reads that is not a number)."""
    sdot = sp.sympify(sdot)
    bounds = tuple((b.symbol, b.bound, b.lo, b.hi) for b in bounded)
    free = set(sdot.free_symbols)
    for b in bounds:
        for e in b:
            if e is not None:
                free |= sp.sympify(e).free_symbols
    names = sorted({x.name for x in free} & set(values))
    if not all(isinstance(values[n], (int, float)) for n in names):
        return None
    return (signal, sdot, s, bounds, tuple((n, type(values[n]).__name__, repr(float(values[n]))) for n in names), repr(float(Ts)),
            repr(float(s_max)), discretisation, repr(float(band_limit)))


def _sign_law_map(signal, sdot, s, bounded, values, Ts, s_max, discretisation, band_limit) -> SampledLaw:
    """:func:`sampled_sign_law` computed."""
    env, why = _envelopes(sdot, s, bounded, values)
    if env is None:
        return SampledLaw(signal, discretisation, math.nan, Ts, math.nan, False, "Ts", f"not evaluated: {why}")
    f_lo, f_hi = env
    mags = np.concatenate([np.geomspace(1e-12 * s_max, s_max, SAMPLED_GRID)])
    grid = np.concatenate([-mags[::-1], mags])

    def F(T, x):
        with np.errstate(all="ignore"):
            a = x + T * np.broadcast_to(np.asarray(f_lo(x), dtype=float), x.shape)
            c = x + T * np.broadcast_to(np.asarray(f_hi(x), dtype=float), x.shape)
        return np.maximum(np.abs(a), np.abs(c))

    tiny = 1e-12 * s_max

    def band(T):
        b = float(np.max(F(T, np.array([-tiny, tiny]))))  # the jump at s = 0
        for _ in range(2000):
            if not math.isfinite(b) or b > s_max:
                return math.inf
            x = np.linspace(-b, b, 2001)
            x = x[x != 0.0]
            nb = max(b, float(np.max(F(T, x))))
            if nb <= b * (1 + 1e-9):
                return nb
            b = nb
        return b

    def decreases(T):
        b = band(T)
        if not math.isfinite(b) or b >= band_limit:
            return False, b
        out = grid[np.abs(grid) > b * (1 + 1e-6)]
        return bool(np.all(F(T, out) < np.abs(out))), b

    ok, b = decreases(Ts)
    lo, hi = Ts * 1e-6, Ts
    if ok:
        hi = Ts
        while hi < Ts * 1e6 and decreases(hi * 2.0)[0]:
            hi *= 2.0
        if hi >= Ts * 1e6:
            Tmax = math.inf
        else:
            lo, hi = hi, hi * 2.0
    else:
        while hi > Ts * 1e-6 and not decreases(hi)[0]:
            hi /= 2.0
        lo, hi = hi, hi * 2.0
    if not (ok and hi >= Ts * 1e6):
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if decreases(mid)[0]:
                lo = mid
            else:
                hi = mid
        Tmax = lo
    detail = (f"s_(k+1) = s_k + Ts ds/dt(s_k), ds/dt = {_short(sdot, 120)}; band {b:.6g} at Ts = {Ts:g} s "
              f"(|s| up to {s_max:g} checked); Ts_max = {Tmax:.6g} s (the decrease fails, or the band reaches "
              f"{band_limit:g}, beyond it)" if math.isfinite(Tmax) else
              f"s_(k+1) = s_k + Ts ds/dt(s_k), ds/dt = {_short(sdot, 120)}; band {b:.6g} at Ts = {Ts:g} s "
              f"(|s| up to {s_max:g} checked); the decrease holds outside the band for every Ts (the band grows with Ts)")
    return SampledLaw(signal, discretisation, b, Ts, Tmax, ok, "Ts", detail)


def sampled_twisting_law(signal: str, sdot, wdot, s: sp.Symbol, w: sp.Symbol, values: Mapping[str, float], Ts: float,
                         s0: float, L: float, discretisation: str, steps: int = 20000) -> SampledLaw:
    """The super-twisting family's sampled map: ``s_(k+1) = s_k + Ts (f(s_k) + z_k)``, ``z_(k+1) = z_k + Ts (g(s_k) + phi_k)``.

    ``z`` is the twisting state plus the perturbation (``omega + xi``), ``|phi| <= L`` its rate
    bound, taken at its worst (``phi = L sign(z)``, pushing ``z`` away from 0).  The map is iterated
    from ``s = s0`` for ``steps`` samples; the band is the largest ``|s|`` over the last half
    (Levant: of order Ts^2 for the homogeneous second-order laws); ``Ts_max`` is the largest Ts
    (bisection) for which the iteration converges into a band smaller than ``|s0|``.
    """
    key = (signal, sp.srepr(sdot), sp.srepr(wdot), str(s), str(w), Ts, s0, L, steps, discretisation,
           repr(sorted((k, repr(v)) for k, v in values.items())))
    if key not in _SAMPLED:
        _SAMPLED[key] = _twisting(signal, sdot, wdot, s, w, values, Ts, s0, L, discretisation, steps)
    return _SAMPLED[key]


_SAMPLED: dict = {}  # the iterated maps of this process (a trajectory table asks once per scene)


def _twisting(signal, sdot, wdot, s, w, values, Ts, s0, L, discretisation, steps) -> SampledLaw:
    fs = []
    for e in (sdot, wdot):
        e = sp.sympify(e)
        e = e.subs({x: values[x.name] for x in e.free_symbols if x.name in values})
        stray = sorted(str(x) for x in e.free_symbols - {s, w})
        if stray:
            return SampledLaw(signal, discretisation, math.nan, Ts, math.nan, False, "Ts^2", f"not evaluated: no value for {', '.join(stray)}")
        fs.append(sp.lambdify((s, w), e, "math"))
    f, g = fs

    def iterate(T):
        sk, zk = float(s0), 0.0
        tail = 0.0
        for k in range(steps):
            try:
                ds, dz = f(sk, zk), g(sk, zk) + L * (1.0 if zk >= 0 else -1.0)
            except (OverflowError, ValueError, ZeroDivisionError):
                return math.inf
            sk, zk = sk + T * ds, zk + T * dz
            if not (math.isfinite(sk) and abs(sk) < 1e6 * max(abs(s0), 1.0)):
                return math.inf
            if k >= steps // 2:
                tail = max(tail, abs(sk))
        return tail

    b = iterate(Ts)
    ok = math.isfinite(b) and b < abs(s0)
    lo, hi = (Ts, Ts * 2.0) if ok else (Ts * 1e-4, Ts)
    if ok:
        while hi < Ts * 1e4 and (lambda v: math.isfinite(v) and v < abs(s0))(iterate(hi)):
            lo, hi = hi, hi * 2.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        v = iterate(mid)
        if math.isfinite(v) and v < abs(s0):
            lo = mid
        else:
            hi = mid
    Tmax = lo if (ok or lo > Ts * 1e-4) else 0.0
    detail = (f"s_(k+1) = s_k + Ts (ds/dt), z_(k+1) = z_k + Ts (dz/dt + L sign z), ds/dt = {_short(sdot, 100)}, "
              f"domega/dt = {_short(wdot, 60)}; iterated {steps} samples from s = {s0:g} with L = {L:g}: band {b:.6g} "
              f"= {b / Ts**2:.4g} Ts^2 at Ts = {Ts:g} s; Ts_max = {Tmax:.6g} s")
    return SampledLaw(signal, discretisation, b, Ts, Tmax, ok, "Ts^2", detail)


def measured_band(s: np.ndarray, layer: float = 0.0) -> float:
    """max |s| after reaching: from the first sample where s changes sign (or enters |s| <= layer) to the end; NaN if never."""
    s = np.asarray(s, dtype=float)
    s = s[np.isfinite(s)]
    if s.size < 2:
        return math.nan
    cross = np.flatnonzero((np.sign(s[1:]) != np.sign(s[:-1])) | (np.abs(s[1:]) <= layer))
    if not cross.size:
        return math.nan
    return float(np.max(np.abs(s[cross[0] + 1:])))


# --- along the trajectory ----------------------------------------------------------------------------------

def reaching_fraction(s: np.ndarray, Ts: float, eta: float, layer: float) -> tuple[int, float]:
    """Samples with ``|s_k| > layer`` and the fraction of them with ``s_k (s_(k+1) - s_k)/Ts <= -eta |s_k|``."""
    s = np.asarray(s, dtype=float)
    if s.size < 2:
        return 0, float("nan")
    sk, sdot = s[:-1], np.diff(s) / Ts
    out = np.abs(sk) > layer
    n = int(np.count_nonzero(out))
    if n == 0:
        return 0, float("nan")
    ok = sk[out] * sdot[out] <= -eta * np.abs(sk[out])
    return n, float(np.mean(ok))


TRAJECTORY_COLUMNS = ["scene", "law", "condition", "eta", "samples |s| > layer", "fraction s ds/dt <= -eta |s|",
                      "assumed quantity", "value used", "measured", "holds", "predicted band (sampled law)",
                      "measured band (max |s| after reaching)"]


def trajectory_table(key: str, title: str, entries: Iterable[tuple]) -> Table:
    """Along simulated closed loops: the reaching condition and the measured assumed bounds.

    ``entries``: ``(scene, law label, law, SimResult)`` or ``(..., parameter values)`` (default: the
    law's defaults).  For every law with an analysis, one row
    per sliding variable (the fraction of samples outside the boundary layer with
    ``s ds/dt <= -eta |s|``, ``ds/dt`` the forward difference) and one row per assumed bound
    (its measured max |.| or min against the value the condition uses).
    """
    tab = Table(key, title, list(TRAJECTORY_COLUMNS))
    for entry in entries:
        scene, label, law, run = entry[:4]
        an = law.analysis()
        if an is None or run is None:
            continue
        values = entry[4] if len(entry) > 4 and entry[4] is not None else law.resolve()
        if run.diverged():
            tab.rows.append([scene, label, "diverged", None, None, None, None, None, None, None, None, None])
            continue
        try:
            r = an.reaching(values)
            bounds = an.bounds(values)
            sampled = an.sampled(values)
            bands = {sl.signal: sl.band for sl in sampled}
        except SmcgenError as exc:
            tab.rows.append([scene, label, f"not evaluated: {exc}", None, None, None, None, None, None, None, None, None])
            continue
        if r is not None:
            for sig, eta, layer in zip(r.signals, r.eta, r.layer):
                n, frac = reaching_fraction(run[sig], law.Ts, eta, layer)
                band = bands.get(sig)
                tab.rows.append([scene, label, f"{r.statement} ({sig}, |{sig}| > {layer:.4g})", eta, n, frac,
                                 None, None, None, None, band if band is not None and math.isfinite(band) else None,
                                 measured_band(run[sig], layer)])
        for sl in sampled:  # a sampled law without a reaching condition: its band beside the measured one
            if r is None or sl.signal not in r.signals:
                tab.rows.append([scene, label, f"sampled law ({sl.signal}, Ts = {sl.Ts:g} s, Ts_max = {sl.Ts_max:.4g} s)",
                                 None, None, None, None, None, None, None,
                                 sl.band if math.isfinite(sl.band) else None, measured_band(run[sl.signal])])
        for bd in bounds:
            q = np.asarray(bd.measure(run, law, values), dtype=float)
            q = q[np.isfinite(q)]
            if not q.size:
                tab.rows.append([scene, label, bd.used_by, None, None, None, f"{bd.name} [{bd.unit}]", bd.value, None,
                                 "no samples", None, None])
                continue
            m = float(np.max(np.abs(q))) if bd.kind == "max" else float(np.min(q))
            holds = m <= bd.value if bd.kind == "max" else m >= bd.value
            tab.rows.append([scene, label, bd.used_by, None, None, None, f"{bd.name} [{bd.unit}]"
                             + (" (max |.|)" if bd.kind == "max" else " (min)"), bd.value, m, bool(holds), None, None])
    tab.notes.append("eta: the margin the analysis derives for the stated assumptions (smcgen inspect LAW); ds/dt is the "
                     "forward difference (s(k+1) - s(k))/Ts of the sampled loop. A fraction below 1 means the sampled loop "
                     "leaves the continuous-time reaching condition on those samples; 'holds' compares the measured "
                     "quantity with the value the condition uses. Predicted band: the quasi-sliding band of the derived "
                     "one-step map of s under the zero-order hold (smcgen inspect LAW: sampled); measured band: max |s| "
                     "from the first sign change of s (or its entry into the boundary layer) to the end of the run.")
    return tab
