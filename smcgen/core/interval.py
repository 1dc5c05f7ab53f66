"""Interval arithmetic over a CasADi SX graph, and a branch-and-bound proof that a quantity keeps its sign on a box.

:func:`evaluate` runs the instruction list of an SX :class:`casadi.Function` (the operations the
generated C executes) on interval operands, many boxes at once (numpy arrays of lower and upper
ends).  Every operation returns an enclosure of the true range on its operand intervals, rounded
outward by one ulp on each end, so a computed interval that excludes 0 proves the sign of the
quantity on the whole box (up to the usual caveat that ``sin``, ``exp``, ... of the C library are
within an ulp; the outward step covers that).  Operations without an enclosure rule here give
``(-inf, inf)`` (nothing is proved, nothing is wrongly claimed).

:func:`prove_sign` bisects the box (along the widest side relative to the initial box) until every
sub-box is proved positive or negative, or a budget of boxes is spent; sub-boxes left over are
reported with the value at their centre, so a true zero of the quantity shows as a sign change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["evaluate", "SignProof", "prove_sign"]

_INF = np.inf


def _out(lo, hi):
    with np.errstate(invalid="ignore"):
        lo = np.nextafter(lo, -_INF)
        hi = np.nextafter(hi, _INF)
    bad = np.isnan(lo) | np.isnan(hi)
    lo = np.where(bad, -_INF, lo)
    hi = np.where(bad, _INF, hi)
    return lo, hi


def _mul(a, b):
    with np.errstate(invalid="ignore"):
        p = np.stack([a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]])
    p = np.where(np.isnan(p), 0.0, p)  # 0 * inf: the exact product of the ends is 0
    return np.min(p, axis=0), np.max(p, axis=0)


def _inv(a):
    lo, hi = a
    has0 = (lo <= 0) & (hi >= 0)
    with np.errstate(divide="ignore"):
        nlo, nhi = 1.0 / hi, 1.0 / lo
    return np.where(has0, -_INF, nlo), np.where(has0, _INF, nhi)


def _mono(fn, a):
    with np.errstate(invalid="ignore", over="ignore"):
        return fn(a[0]), fn(a[1])


def _cos(a):
    lo, hi = a
    wide = (hi - lo) >= 2 * math.pi
    c1, c2 = np.cos(lo), np.cos(hi)
    mn, mx = np.minimum(c1, c2), np.maximum(c1, c2)
    has_max = np.ceil(lo / (2 * math.pi)) <= np.floor(hi / (2 * math.pi))
    has_min = np.ceil((lo - math.pi) / (2 * math.pi)) <= np.floor((hi - math.pi) / (2 * math.pi))
    mx = np.where(has_max | wide, 1.0, mx)
    mn = np.where(has_min | wide, -1.0, mn)
    return mn, mx


def _sq(a):
    lo, hi = a
    has0 = (lo <= 0) & (hi >= 0)
    m = np.maximum(lo * lo, hi * hi)
    return np.where(has0, 0.0, np.minimum(lo * lo, hi * hi)), m


def _pow_const(a, c: np.ndarray):
    """a^c for a constant exponent (per box)."""
    lo, hi = a
    out_lo = np.full(lo.shape, -_INF)
    out_hi = np.full(lo.shape, _INF)
    isint = np.isfinite(c) & (c == np.round(c))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # integer exponents
        even = isint & (np.mod(c, 2) == 0)
        odd = isint & ~even
        pl, ph = np.power(lo, c), np.power(hi, c)
        has0 = (lo <= 0) & (hi >= 0)
        pos_c = c > 0
        # even, c > 0: like sq; odd, c > 0: monotone
        e_lo = np.where(has0, 0.0, np.minimum(pl, ph))
        e_hi = np.maximum(pl, ph)
        sel = even & pos_c
        out_lo, out_hi = np.where(sel, e_lo, out_lo), np.where(sel, e_hi, out_hi)
        sel = odd & pos_c
        out_lo, out_hi = np.where(sel, pl, out_lo), np.where(sel, ph, out_hi)
        # negative integer exponents away from 0
        sel = isint & ~pos_c & ~has0
        out_lo = np.where(sel, np.minimum(pl, ph), out_lo)
        out_hi = np.where(sel, np.maximum(pl, ph), out_hi)
        # non-integer exponent: needs a >= 0
        sel = ~isint & (lo >= 0)
        out_lo = np.where(sel & (c >= 0), pl, np.where(sel, ph, out_lo))
        out_hi = np.where(sel & (c >= 0), ph, np.where(sel, pl, out_hi))
    return out_lo, out_hi


def _flag(true, false):
    """Interval of a 0/1 flag: [1, 1] where surely true, [0, 0] where surely false, else [0, 1]."""
    lo = np.where(true, 1.0, 0.0)
    hi = np.where(false, 0.0, 1.0)
    return lo, hi


def _op(op, a, b, const_b=None):
    if op == ca.OP_ADD:
        return a[0] + b[0], a[1] + b[1]
    if op == ca.OP_SUB:
        return a[0] - b[1], a[1] - b[0]
    if op == ca.OP_MUL:
        return _mul(a, b)
    if op == ca.OP_DIV:
        return _mul(a, _inv(b))
    if op == ca.OP_NEG:
        return -a[1], -a[0]
    if op == ca.OP_ASSIGN:
        return a
    if op == ca.OP_TWICE:
        return 2 * a[0], 2 * a[1]
    if op == ca.OP_INV:
        return _inv(a)
    if op == ca.OP_SQ:
        return _sq(a)
    if op in (ca.OP_EXP, ca.OP_TANH, ca.OP_ATAN, ca.OP_ASINH, ca.OP_SINH, ca.OP_ERF):
        fn = {ca.OP_EXP: np.exp, ca.OP_TANH: np.tanh, ca.OP_ATAN: np.arctan, ca.OP_ASINH: np.arcsinh,
              ca.OP_SINH: np.sinh, ca.OP_ERF: np.vectorize(math.erf)}[op]
        return _mono(fn, a)
    if op in (ca.OP_LOG, ca.OP_SQRT):
        fn = np.log if op == ca.OP_LOG else np.sqrt
        lo, hi = _mono(fn, (np.maximum(a[0], 0.0), a[1]))
        neg = a[0] < 0
        return np.where(neg, -_INF if op == ca.OP_LOG else lo, lo), np.where(a[1] < 0, _INF, hi)
    if op == ca.OP_COS:
        return _cos(a)
    if op == ca.OP_SIN:
        return _cos((a[0] - math.pi / 2, a[1] - math.pi / 2))
    if op == ca.OP_COSH:
        lo, hi = a
        has0 = (lo <= 0) & (hi >= 0)
        m = np.maximum(np.cosh(lo), np.cosh(hi))
        return np.where(has0, 1.0, np.minimum(np.cosh(lo), np.cosh(hi))), m
    if op == ca.OP_FABS:
        lo, hi = a
        has0 = (lo <= 0) & (hi >= 0)
        return np.where(has0, 0.0, np.minimum(np.abs(lo), np.abs(hi))), np.maximum(np.abs(lo), np.abs(hi))
    if op == ca.OP_SIGN:
        return np.sign(a[0]), np.sign(a[1])
    if op == ca.OP_FMIN:
        return np.minimum(a[0], b[0]), np.minimum(a[1], b[1])
    if op == ca.OP_FMAX:
        return np.maximum(a[0], b[0]), np.maximum(a[1], b[1])
    if op == ca.OP_CONSTPOW or op == ca.OP_POW:
        if const_b is not None:
            return _pow_const(a, const_b)
        pos = a[0] > 0
        lg = _mono(np.log, (np.where(pos, a[0], 1.0), np.where(pos, a[1], 1.0)))
        lo, hi = _mono(np.exp, _mul(b, lg))
        return np.where(pos, lo, -_INF), np.where(pos, hi, _INF)
    if op == ca.OP_ATAN2:
        y, x = a, b
        pos = x[0] > 0
        lo, hi = _mono(np.arctan, _mul(y, _inv(x)))
        return np.where(pos, lo, -math.pi), np.where(pos, hi, math.pi)
    if op == ca.OP_LT:
        return _flag(a[1] < b[0], a[0] >= b[1])
    if op == ca.OP_LE:
        return _flag(a[1] <= b[0], a[0] > b[1])
    if op == ca.OP_EQ:
        same = (a[0] == a[1]) & (b[0] == b[1]) & (a[0] == b[0])
        return _flag(same, (a[1] < b[0]) | (a[0] > b[1]))
    if op == ca.OP_NE:
        same = (a[0] == a[1]) & (b[0] == b[1]) & (a[0] == b[0])
        return _flag((a[1] < b[0]) | (a[0] > b[1]), same)
    if op == ca.OP_NOT:
        return 1.0 - a[1], 1.0 - a[0]
    if op == ca.OP_AND:
        return np.minimum(a[0], b[0]), np.minimum(a[1], b[1])
    if op == ca.OP_OR:
        return np.maximum(a[0], b[0]), np.maximum(a[1], b[1])
    if op == ca.OP_IF_ELSE_ZERO:
        surely = (a[0] > 0) | (a[1] < 0)
        never = (a[0] == 0) & (a[1] == 0)
        lo = np.where(surely, b[0], np.where(never, 0.0, np.minimum(b[0], 0.0)))
        hi = np.where(surely, b[1], np.where(never, 0.0, np.maximum(b[1], 0.0)))
        return lo, hi
    shape = a[0].shape
    return np.full(shape, -_INF), np.full(shape, _INF)


def evaluate(f: ca.Function, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Enclosures of every output nonzero of the one-input SX function ``f`` for ``m`` boxes.

    ``lo``, ``hi``: (m, n_in) ends of the boxes.  Returns (m, nnz_out) lower and upper ends.
    """
    if not f.is_a("SXFunction"):
        f = f.expand()
    lo = np.atleast_2d(np.asarray(lo, dtype=float))
    hi = np.atleast_2d(np.asarray(hi, dtype=float))
    m = lo.shape[0]
    work: dict[int, tuple] = {}
    const: dict[int, float] = {}
    out_lo = np.zeros((m, f.nnz_out(0)))
    out_hi = np.zeros((m, f.nnz_out(0)))
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            if o[0] == 0:
                out_lo[:, o[1]], out_hi[:, o[1]] = work[ins[0]]
            continue
        if op == ca.OP_INPUT:
            work[o[0]] = (lo[:, ins[1]].copy(), hi[:, ins[1]].copy())
            continue
        if op == ca.OP_CONST:
            v = float(f.instruction_constant(k))
            work[o[0]] = (np.full(m, v), np.full(m, v))
            const[o[0]] = v
            continue
        a = work.get(ins[0]) if len(ins) > 0 and ins[0] >= 0 else None
        b = work.get(ins[1]) if len(ins) > 1 and ins[1] >= 0 else None
        cb = None
        if op in (ca.OP_CONSTPOW, ca.OP_POW) and len(ins) > 1 and ins[1] in const:
            cb = np.full(m, const[ins[1]])
        r = _op(op, a, b, cb)
        if op in (ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR):
            work[o[0]] = (np.asarray(r[0], dtype=float), np.asarray(r[1], dtype=float))
        else:
            work[o[0]] = _out(np.asarray(r[0], dtype=float), np.asarray(r[1], dtype=float))
        const.pop(o[0], None)
    return out_lo, out_hi


@dataclass
class SignProof:
    """Outcome of :func:`prove_sign` on a box.

    Attributes
    ----------
    proved : bool
        Every sub-box has the sign ``sign`` (the quantity never vanishes on the box).
    sign : int
        +1 or -1 (0 when sub-boxes of both signs or unresolved ones remain).
    boxes : int
        Sub-boxes evaluated.
    unresolved : list
        ``(lo, hi, value at the centre)`` of the sub-boxes left when the budget ran out.
    sign_change : bool
        Centres (or proved sub-boxes) of both signs were found: the quantity has a zero in the box.
    min_abs : float
        The smallest lower bound of |quantity| over the proved sub-boxes.
    """

    proved: bool
    sign: int
    boxes: int
    unresolved: list = field(default_factory=list)
    sign_change: bool = False
    min_abs: float = math.nan


def prove_sign(f: ca.Function, lo, hi, max_boxes: int = 200000, batch: int = 4096) -> SignProof:
    """That the scalar SX function ``f`` of one vector input keeps one sign on the box ``[lo, hi]``."""
    lo = np.asarray(lo, dtype=float).ravel()
    hi = np.asarray(hi, dtype=float).ravel()
    width0 = np.where(hi > lo, hi - lo, 1.0)
    queue_lo, queue_hi = [lo], [hi]
    seen, pos, neg = 0, 0, 0
    min_abs = math.inf
    unresolved = []
    fn = ca.Function("c", [f.sx_in(0)], [f(f.sx_in(0))]) if f.n_in() == 1 else f
    while queue_lo:
        L = np.array(queue_lo[:batch])
        H = np.array(queue_hi[:batch])
        del queue_lo[:batch], queue_hi[:batch]
        seen += L.shape[0]
        ylo, yhi = evaluate(fn, L, H)
        ylo, yhi = ylo[:, 0], yhi[:, 0]
        p, n = ylo > 0, yhi < 0
        pos += int(np.count_nonzero(p))
        neg += int(np.count_nonzero(n))
        if p.any():
            min_abs = min(min_abs, float(np.min(ylo[p])))
        if n.any():
            min_abs = min(min_abs, float(np.min(-yhi[n])))
        open_ = ~(p | n)
        if not open_.any():
            continue
        Lo, Ho = L[open_], H[open_]
        if seen + len(queue_lo) + 2 * Lo.shape[0] > max_boxes:
            centres = 0.5 * (Lo + Ho)
            vals = np.array(fn.map(centres.shape[0])(centres.T)).ravel()
            unresolved += [(a, b, float(v)) for a, b, v in zip(Lo, Ho, vals)]
            continue
        d = np.argmax((Ho - Lo) / width0, axis=1)
        mid = 0.5 * (Lo[np.arange(len(d)), d] + Ho[np.arange(len(d)), d])
        H1 = Ho.copy()
        H1[np.arange(len(d)), d] = mid
        L2 = Lo.copy()
        L2[np.arange(len(d)), d] = mid
        queue_lo += list(Lo) + list(L2)
        queue_hi += list(H1) + list(Ho)
    vals = [v for *_, v in unresolved]
    has_pos = pos > 0 or any(v > 0 for v in vals)
    has_neg = neg > 0 or any(v < 0 for v in vals)
    proved = not unresolved and (pos == 0 or neg == 0)
    sign = 1 if proved and pos else (-1 if proved and neg else 0)
    return SignProof(proved, sign, seen, unresolved, bool(has_pos and has_neg) or any(v == 0 for v in vals),
                     min_abs if math.isfinite(min_abs) else math.nan)
