"""CasADi SX expression graphs in SymPy, and SX graphs rewritten.

Three walkers over the same operations:

* :func:`casadi_to_sympy` -- every output of an SX :class:`casadi.Function`, instruction by
  instruction (the instruction list is exactly what the generated C executes);
* :func:`to_sympy` -- an SX expression walked as a graph from its nodes, where chosen nodes (the
  SX symbols, and any sub-expression such as a tagged quantity of a law's step) are replaced by
  given SymPy expressions; the walk stops at a replaced node, so a large sub-graph behind a named
  quantity (a fractional window, a network) is never visited;
* :func:`rewrite` -- the same walk building SX: sub-expressions replaced by other SX (e.g. fresh
  symbols, so that a relation between named quantities can be sampled numerically).

Nodes are identified by ``element_hash()`` (the identity of CasADi's shared expression node), so
a sub-expression that appears in several places is translated once.  Floating-point constants
become exact rationals when the rational is the same double (``2e-05 -> 1/50000``), otherwise a
17-digit float.  Comparisons become ``Piecewise((1, relation), (0, True))`` and CasADi's
``if_else_zero(c, x)`` becomes ``Piecewise((x, relation), (0, True))``.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Mapping, Sequence

import casadi as ca
import sympy as sp

from smcgen.core.params import SmcgenError

__all__ = ["TranslationError", "sympy_const", "sympy_op", "casadi_to_sympy", "scalars", "node_map", "to_sympy",
           "rewrite"]

_SP_UNARY = {
    ca.OP_EXP: sp.exp, ca.OP_LOG: sp.log, ca.OP_SQRT: sp.sqrt, ca.OP_SIN: sp.sin, ca.OP_COS: sp.cos,
    ca.OP_TAN: sp.tan, ca.OP_ASIN: sp.asin, ca.OP_ACOS: sp.acos, ca.OP_ATAN: sp.atan, ca.OP_FABS: sp.Abs,
    ca.OP_SINH: sp.sinh, ca.OP_COSH: sp.cosh, ca.OP_TANH: sp.tanh, ca.OP_ASINH: sp.asinh,
    ca.OP_ACOSH: sp.acosh, ca.OP_ATANH: sp.atanh, ca.OP_SIGN: sp.sign, ca.OP_FLOOR: sp.floor,
    ca.OP_CEIL: sp.ceiling, ca.OP_ERF: sp.erf,
}

_UNARY_OPS = set(_SP_UNARY) | {ca.OP_NEG, ca.OP_ASSIGN, ca.OP_SQ, ca.OP_TWICE, ca.OP_INV, ca.OP_NOT}


class TranslationError(SmcgenError):
    """An SX graph that cannot be translated (a free symbol without a SymPy value, an unknown operation)."""


def sympy_const(v: float):
    """A double as SymPy: an integer, the exact rational that is the same double, or a 17-digit float."""
    v = float(v)
    if v.is_integer():
        return sp.Integer(int(v))
    if v != v or v in (float("inf"), float("-inf")):
        return sp.nan if v != v else (sp.oo if v > 0 else -sp.oo)
    fr = Fraction(repr(v))  # the shortest decimal that reads back as this double
    if float(fr) == v and fr.denominator <= 10**12:
        return sp.Rational(fr.numerator, fr.denominator)
    return sp.Float(v, 17)


def _flag(rel):
    return sp.Piecewise((1, rel), (0, True))


def _as_relation(c):
    """The relation behind a 0/1 flag (a translated comparison), or ``c != 0``."""
    if isinstance(c, sp.Piecewise) and len(c.args) == 2 and c.args[0].expr == 1 and c.args[1].expr == 0 \
            and c.args[1].cond == sp.true:
        return c.args[0].cond
    if c in (sp.S.One, sp.true):
        return sp.true
    if c in (sp.S.Zero, sp.false):
        return sp.false
    return sp.Ne(c, 0)


def _exp(a):
    """``exp(a)``; ``exp(c log|x|)`` is read as the power ``|x|^c`` it equals (for ``x != 0``, and at 0 when c > 0)."""
    terms = sp.Mul.make_args(a)
    logs = [t for t in terms if isinstance(t, sp.log) and isinstance(t.args[0], sp.Abs)]
    if len(logs) == 1:
        return logs[0].args[0] ** sp.Mul(*[t for t in terms if t is not logs[0]])
    return sp.exp(a)


def sympy_op(op: int, a, b=None):
    """SymPy value of one CasADi operation on translated operands."""
    if op == ca.OP_ADD:
        return a + b
    if op == ca.OP_SUB:
        return a - b
    if op == ca.OP_MUL:
        return a * b
    if op == ca.OP_DIV:
        return a / b
    if op == ca.OP_NEG:
        return -a
    if op == ca.OP_ASSIGN:
        return a
    if op == ca.OP_SQ:
        return a**2
    if op == ca.OP_TWICE:
        return 2 * a
    if op == ca.OP_INV:
        return 1 / a
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        return a**b
    if op == ca.OP_ATAN2:
        return sp.atan2(a, b)
    if op == ca.OP_FMIN:
        return sp.Min(a, b)
    if op == ca.OP_FMAX:
        return sp.Max(a, b)
    if op == ca.OP_EXP:
        return _exp(a)
    if op in _SP_UNARY:
        return _SP_UNARY[op](a)
    if op == ca.OP_IF_ELSE_ZERO:
        return sp.Piecewise((b, _as_relation(a)), (0, True))
    if op == ca.OP_LT:
        return _flag(sp.StrictLessThan(a, b))
    if op == ca.OP_LE:
        return _flag(sp.LessThan(a, b))
    if op == ca.OP_EQ:
        return _flag(sp.Eq(a, b))
    if op == ca.OP_NE:
        return _flag(sp.Ne(a, b))
    if op == ca.OP_NOT:
        return _flag(sp.Not(_as_relation(a)))
    if op == ca.OP_AND:
        return _flag(sp.And(_as_relation(a), _as_relation(b)))
    if op == ca.OP_OR:
        return _flag(sp.Or(_as_relation(a), _as_relation(b)))
    if op == ca.OP_COPYSIGN:
        return sp.Abs(a) * sp.Piecewise((-1, b < 0), (1, True))
    if op == ca.OP_FMOD:
        return sp.Mod(a, b)
    if op == ca.OP_HYPOT:
        return sp.sqrt(a**2 + b**2)
    raise TranslationError(f"CasADi operation {op} has no SymPy translation")


def casadi_to_sympy(f: ca.Function, inputs: Sequence[Sequence]) -> list[list]:
    """SymPy expressions of every output of the SX function ``f`` (dense, column-major).

    ``inputs[i][j]`` is the SymPy atom (or expression) of nonzero ``j`` of input ``i``.
    """
    if not f.is_a("SXFunction"):
        f = f.expand()
    work: dict[int, object] = {}
    outs = [[sp.Integer(0)] * f.nnz_out(o) for o in range(f.n_out())]
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[ins[0]]
            continue
        if op == ca.OP_INPUT:
            val = inputs[ins[0]][ins[1]]
        elif op == ca.OP_CONST:
            val = sympy_const(f.instruction_constant(k))
        else:
            a = work.get(ins[0]) if len(ins) > 0 and ins[0] >= 0 else None
            b = work.get(ins[1]) if len(ins) > 1 and ins[1] >= 0 else None
            val = sympy_op(op, a, b)
        work[o[0]] = val
    dense = []
    for oi in range(f.n_out()):
        sps = f.sparsity_out(oi)
        n = sps.size1() * sps.size2()
        col = [sp.Integer(0)] * n
        rows, cols = sps.get_triplet()
        for nz, (r, c) in enumerate(zip(rows, cols)):
            col[r + c * sps.size1()] = outs[oi][nz]
        dense.append(col)
    return dense


# --- graph walks ----------------------------------------------------------------------------------

def scalars(x) -> list[ca.SX]:
    """The scalar elements of an SX (column-major); a structural zero is the constant 0."""
    x = x if isinstance(x, ca.SX) else ca.SX(x)
    x = ca.densify(x)
    return [x[i] for i in range(x.numel())]


def node_map(pairs) -> dict[int, object]:
    """``{element_hash: value}`` for ``[(sx, value), ...]``; a vector ``sx`` pairs element by element
    with a sequence of the same length."""
    out: dict[int, object] = {}
    for sx, val in pairs:
        els = scalars(sx)
        if len(els) == 1 and not isinstance(val, (list, tuple, sp.MatrixBase)):
            out[els[0].element_hash()] = val
            continue
        vals = list(val) if not isinstance(val, sp.MatrixBase) else list(val)
        if len(vals) != len(els):
            raise TranslationError(f"node map: {len(els)} elements paired with {len(vals)} values")
        for e, v in zip(els, vals):
            out[e.element_hash()] = v
    return out


def _walk(roots: list[ca.SX], known: dict[int, object], leaf, unary, binary, keep_unchanged: bool = False):
    """Post-order walk of the graph below ``roots``; ``known`` holds the values of replaced nodes
    (extended with every visited node).  Returns the values of the roots.  ``keep_unchanged`` (SX
    values): a node whose operands are all unchanged is kept as it is (same node, same hash)."""
    memo = dict(known)
    for root in roots:
        stack = [(root, False)]
        while stack:
            node, done = stack.pop()
            h = node.element_hash()
            if h in memo:
                continue
            if node.is_constant() or node.is_symbolic() or node.n_dep() == 0:
                memo[h] = leaf(node)
                continue
            deps = [node.dep(i) for i in range(node.n_dep())]
            if not done:
                stack.append((node, True))
                for d in deps:
                    if d.element_hash() not in memo:
                        stack.append((d, False))
                continue
            op = node.op()
            vals = [memo[d.element_hash()] for d in deps]
            if keep_unchanged and all(v.element_hash() == d.element_hash() for v, d in zip(vals, deps)):
                memo[h] = node
                continue
            memo[h] = unary(op, vals[0]) if len(vals) == 1 else binary(op, vals[0], vals[1])
    return [memo[r.element_hash()] for r in roots]


def to_sympy(expr, replace: Mapping[int, object] | Sequence | None = None):
    """SymPy value of the SX ``expr`` (scalar, or a list column-major for a vector/matrix).

    ``replace``: ``{element_hash: SymPy}`` (see :func:`node_map`) or ``[(sx, SymPy), ...]``; every
    SX symbol reached must be replaced, other replaced nodes stop the walk.
    """
    known = replace if isinstance(replace, Mapping) else node_map(replace or [])
    roots = scalars(expr)

    def leaf(node):
        if node.is_constant():
            return sympy_const(float(node))
        raise TranslationError(f"free SX symbol {node.name()!r} has no SymPy value")

    vals = _walk(roots, known, leaf, lambda op, a: sympy_op(op, a), lambda op, a, b: sympy_op(op, a, b))
    return vals[0] if len(roots) == 1 and (not isinstance(expr, ca.SX) or expr.numel() == 1) else vals


def rewrite(expr, replace: Mapping[int, ca.SX] | Sequence) -> ca.SX:
    """``expr`` with the given nodes replaced by other SX (``{element_hash: SX}`` or ``[(sx, sx), ...]``).

    Nodes that reach no replaced node are kept as they are (the same SX nodes as in ``expr``).
    """
    known = replace if isinstance(replace, Mapping) else {h: v for h, v in node_map(replace).items()}
    x = expr if isinstance(expr, ca.SX) else ca.SX(expr)
    roots = scalars(x)

    def leaf(node):
        return node

    vals = _walk(roots, known, leaf, lambda op, a: ca.SX.unary(op, a), lambda op, a, b: ca.SX.binary(op, a, b),
                 keep_unchanged=True)
    out = ca.vertcat(*vals) if vals else ca.SX(0, 1)
    return ca.reshape(out, x.shape[0], x.shape[1]) if vals else out
