"""Print the operations of a CasADi SX function as C99 statements.

The printer walks the function's instruction list (``Function.instruction_*``) in CasADi's own
evaluation order and emits one single-assignment statement per operation, so the compiled C
performs exactly the floating-point operations of CasADi's evaluator (with ``-ffp-contract=off``
no multiply-add is fused).  Long multiply-accumulate chains over a contiguous array (the GL dot
products) become loops that perform the same operations in the same order per accumulator.  Reads of inputs and writes of outputs go through caller-given C
expressions (struct fields); all output stores are emitted after the last operation, so an output
may alias an input (the state update is done in place).

Precision is a printer setting (:class:`CConfig`): ``"float"`` declares every temporary ``float``,
prints literals with an ``f`` suffix and calls the float functions of C99 ``<math.h>``
(``sinf``, ``powf``, ``fabsf``, ...), so a float build contains no double arithmetic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np


class UnsupportedOperation(Exception):
    pass


@dataclass(frozen=True)
class CConfig:
    precision: str = "double"

    def __post_init__(self) -> None:
        if self.precision not in ("double", "float"):
            raise ValueError(f"precision = {self.precision!r} violates precision in ('double', 'float')")

    @property
    def real(self) -> str:
        return self.precision

    @property
    def fsuffix(self) -> str:
        return "f" if self.precision == "float" else ""

    def fn(self, name: str) -> str:
        return name + self.fsuffix

    def literal(self, x: float) -> str:
        x = float(x)
        if math.isnan(x):
            return "NAN"
        if math.isinf(x):
            return "INFINITY" if x > 0 else "(-INFINITY)"
        if self.precision == "float":
            with np.errstate(over="ignore"):
                v = np.float32(x)
            if not np.isfinite(v):
                return "INFINITY" if x > 0 else "(-INFINITY)"
            s = np.format_float_scientific(v, unique=True, trim="0") if v != 0 else "0.0"
            s = _with_point(s)
            return f"({s}f)" if s.startswith("-") else s + "f"
        s = repr(x)
        s = _with_point(s)
        return f"({s})" if s.startswith("-") else s


def _with_point(s: str) -> str:
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            mant += ".0"
        elif mant.endswith("."):
            mant += "0"
        return f"{mant}e{int(exp)}"
    if "." not in s and "inf" not in s and "nan" not in s:
        s += ".0"
    return s


_BIN = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
_CMP = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
_UNARY_FN = {
    ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_SQRT: "sqrt", ca.OP_SIN: "sin", ca.OP_COS: "cos",
    ca.OP_TAN: "tan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_FABS: "fabs",
    ca.OP_FLOOR: "floor", ca.OP_CEIL: "ceil", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh", ca.OP_TANH: "tanh",
    ca.OP_ASINH: "asinh", ca.OP_ACOSH: "acosh", ca.OP_ATANH: "atanh", ca.OP_ERF: "erf",
    ca.OP_LOG1P: "log1p", ca.OP_EXPM1: "expm1",
}
_BINARY_FN = {
    ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax", ca.OP_ATAN2: "atan2",
    ca.OP_FMOD: "fmod", ca.OP_COPYSIGN: "copysign", ca.OP_HYPOT: "hypot",
}


class Kept(str):
    """An output ref meaning "computed, stored by the caller" (see :attr:`PrintedFunction.unstored`)."""


KEEP = Kept("")


@dataclass
class PrintedFunction:
    lines: list[str]  # one single-assignment statement per operation, in CasADi's order
    stores: dict[int, list[tuple[str, str]]]  # output index -> [(C lvalue, local)], emitted last
    n_operations: int  # arithmetic operations (inputs, outputs and constants excluded)
    op_counts: dict[str, int]
    n_loads: int = 0  # input reads that feed an operation or a store
    # output index -> {nonzero: local}: every output nonzero whose ref was KEEP (the caller stores it)
    unstored: dict[int, dict[int, str]] | None = None

    def store_lines(self, outputs=None) -> list[str]:
        keys = sorted(self.stores) if outputs is None else outputs
        return [f"{ref} = {loc};" for o in keys for ref, loc in self.stores.get(o, [])]

    def locals_of(self, o: int) -> list[str]:
        return [loc for _, loc in self.stores.get(o, [])]


@dataclass(frozen=True)
class ArrayView:
    """Input nonzeros ``first .. first + length - 1`` of one input are the C array ``pointer[0 .. length-1]``."""

    input: int
    first: int
    length: int
    pointer: str


@dataclass
class _Chain:
    steps: list[int]  # ADD instructions acc_k = acc_(k-1) + c_k * x[e_k], in order
    view: ArrayView
    elems: list[int]  # e_k (input nonzeros)
    consts: list[float]
    terms: list[int]  # the MUL instructions

    @property
    def stride(self) -> int:
        return self.elems[1] - self.elems[0]


MIN_LOOP = 8  # shorter multiply-accumulate chains stay straight-line code


def print_function(f: ca.Function, input_refs: list[list[str]], output_refs: list[list[str | None]], cfg: CConfig,
                   prefix: str = "t", arrays: list[ArrayView] = (), loops: bool = True,
                   hoist_calls: bool = True) -> PrintedFunction:
    """C statements computing ``f``; ``input_refs[i][nz]`` / ``output_refs[o][nz]`` are C expressions.

    An output ref :data:`KEEP` means "computed, stored by the caller": the nonzero's local is
    returned in :attr:`PrintedFunction.unstored`.  An output ref ``None`` means "not written at all"
    (e.g. a shift-register element that a ring buffer does not move).  Statements whose value reaches no
    store are dropped (an input read only by an unwritten output is never loaded), so every
    remaining operation is one of CasADi's, in CasADi's order.

    Multiply-accumulate chains ``acc = acc + c_k * x[e0 + k s]`` over an input that ``arrays``
    declares contiguous in memory (e.g. a ring-buffer window) are printed as loops when
    ``loops``: chains with the same stride ``s`` and consecutive starts (the interleaved partial
    sums of :func:`smcgen.laws.blocks.fractional.split_dot`) share one loop with one accumulator
    each, reading ``x`` from memory and the constants ``c_k`` from a ``static const`` table.  Each
    accumulator still performs its chain's multiplications and additions one by one in CasADi's
    order, so the result is the same, bit for bit.
    """
    if not f.is_a("SXFunction"):
        raise UnsupportedOperation(f"{f.name()}: only SX functions can be printed")
    for i in range(f.n_in()):
        if len(input_refs[i]) != f.nnz_in(i):
            raise ValueError(f"{f.name()}: input {i} has {f.nnz_in(i)} nonzeros, {len(input_refs[i])} refs given")
    for o in range(f.n_out()):
        if len(output_refs[o]) != f.nnz_out(o):
            raise ValueError(f"{f.name()}: output {o} has {f.nnz_out(o)} nonzeros, {len(output_refs[o])} refs given")
    real = cfg.real
    cur: dict[int, int] = {}  # work-vector slot -> the instruction whose value it holds
    # (name, expression, dependencies (instruction indices), kind) per instruction, None for outputs
    rec: list[tuple[str, str, tuple[int, ...], int] | None] = []
    where: dict[int, tuple[int, int]] = {}  # INPUT instruction -> (input, nonzero)
    const: dict[int, float] = {}
    store_src: list[tuple[int, int, int]] = []  # (output, nonzero, instruction)
    n = f.n_instructions()
    for k in range(n):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        outs = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            store_src.append((outs[0], outs[1], cur[ins[0]]))
            rec.append(None)
            continue
        name = f"{prefix}{k}"
        deps: tuple[int, ...] = ()
        if op == ca.OP_INPUT:
            expr = input_refs[ins[0]][ins[1]]
            where[k] = (ins[0], ins[1])
        elif op == ca.OP_CONST:
            const[k] = f.instruction_constant(k)
            expr = cfg.literal(const[k])
        else:
            a = cur[ins[0]] if len(ins) > 0 and ins[0] >= 0 else None
            b = cur[ins[1]] if len(ins) > 1 and ins[1] >= 0 else None
            deps = tuple(d for d in (a, b) if d is not None)
            expr = _expr(op, f"{prefix}{a}" if a is not None else None, f"{prefix}{b}" if b is not None else None, cfg)
        rec.append((name, expr, deps, op))
        cur[outs[0]] = k
    groups = _loop_groups(rec, where, const, store_src, arrays) if loops and arrays else []
    looped: dict[int, int] = {}  # instruction -> group index (chain steps and terms inside a loop)
    anchor: dict[int, list[int]] = {}  # instruction index where a loop is printed -> its groups
    provided: dict[int, int] = {}  # the chains' loop results (last looped step) -> group
    for g, (P, chains, m) in enumerate(groups):
        for c in chains:
            for k in c.steps[:m] + c.terms[:m]:
                looped[k] = g
            provided[c.steps[m - 1]] = g
    fused = _fuse(groups, rec, provided)  # groups sharing one loop
    for members in fused:
        anchor[max(groups[g][0] for g in members)] = members
    live = [False] * n
    glive = [False] * len(groups)
    stack = [src for o, nz, src in store_src if output_refs[o][nz] is not None]
    while stack:
        k = stack.pop()
        if live[k]:
            continue
        live[k] = True
        if k in looped:  # only a chain's loop result is ever needed from outside its loop
            g = provided.get(k, looped[k])
            if not glive[g]:
                glive[g] = True
                stack.extend(rec[c.steps[0]][2][0] for c in groups[g][1])  # the seeds
            continue
        stack.extend(rec[k][2])
    lines: list[str] = []
    counts: dict[str, int] = {}
    n_ops = n_loads = 0

    def count(op, times=1):
        key = _OPNAME.get(op, str(op))
        counts[key] = counts.get(key, 0) + times

    # Emission in CasADi's order, except that a statement needing a loop's result waits for the
    # loop (printed where its last chain starts): a topological order of the same operations.
    done = [False] * n
    pending: list[tuple] = []

    leaf = [r is not None and r[3] in (ca.OP_INPUT, ca.OP_CONST) for r in rec]

    def ready(item) -> bool:
        return all(done[d] or leaf[d] for d in item[2])

    def emit(item) -> None:
        nonlocal n_ops, n_loads
        kind, key, _deps = item
        if kind == "loop":
            lines.extend(_loop_lines(key, groups, rec, cfg, prefix, live))
            for g in key:
                P, chains, m = groups[g]
                n_ops += 2 * m * len(chains)
                count(ca.OP_ADD, m * len(chains))
                count(ca.OP_MUL, m * len(chains))
                n_loads += m * len(chains)
                for c in chains:
                    done[c.steps[m - 1]] = True
            return
        for d in _deps:  # an input read or a constant is printed where it is first needed
            if leaf[d] and not done[d]:
                emit(("op", d, ()))
        name, expr, _, op = rec[key]
        lines.append(f"const {real} {name} = {expr};")
        done[key] = True
        if op == ca.OP_INPUT:
            n_loads += 1
        elif op != ca.OP_CONST:
            n_ops += 1
            count(op)

    # Library calls (pow, fmin, exp, ...) whose operands need no loop result go first, with the
    # operations they depend on, in CasADi's relative order: fewer values live across the calls.
    early = _call_cones(rec, looped, live) if hoist_calls else set()
    order = sorted(early) + [k for k in range(n) if k not in early]
    for k in order:
        if leaf[k] and done[k]:
            continue
        items = []
        members = [g for g in anchor.get(k, ()) if glive[g]] if k not in early else []
        if members:
            items.append(("loop", tuple(members), tuple(rec[c.steps[0]][2][0] for g in members for c in groups[g][1])))
        r = rec[k]
        if r is not None and live[k] and k not in looped:
            items.append(("op", k, r[2]))
        for item in items:
            if not ready(item):
                pending.append(item)
                continue
            emit(item)
            progress = bool(pending)
            while progress:
                progress = False
                for it in list(pending):
                    if ready(it):
                        pending.remove(it)
                        emit(it)
                        progress = True
    if pending:  # pragma: no cover - a dependency cycle would be a printer bug
        raise UnsupportedOperation(f"{f.name()}: {len(pending)} statements could not be ordered")
    stores: dict[int, list[tuple[str, str]]] = {}
    unstored: dict[int, dict[int, str]] = {}
    for o, nz, src in store_src:
        ref = output_refs[o][nz]
        if ref is None:
            continue
        if isinstance(ref, Kept):
            unstored.setdefault(o, {})[nz] = f"{prefix}{src}"
            continue
        stores.setdefault(o, []).append((ref, f"{prefix}{src}"))
    return PrintedFunction(lines, stores, n_ops, dict(sorted(counts.items())), n_loads, unstored)


_INLINE_FN = {ca.OP_FABS, ca.OP_SQRT, ca.OP_COPYSIGN}  # compiled to instructions, not calls


def _call_cones(rec, looped, live) -> set[int]:
    """Library calls and their operation ancestors, unless they depend on a loop's result."""
    n = len(rec)
    tainted = [False] * n
    for k, r in enumerate(rec):
        if r is not None:
            tainted[k] = k in looped or any(tainted[d] for d in r[2])
    out: set[int] = set()
    for k, r in enumerate(rec):
        if r is None or not live[k] or tainted[k] or k in looped:
            continue
        op = r[3]
        if (op in _UNARY_FN or op in _BINARY_FN) and op not in _INLINE_FN:
            stack = [k]
            while stack:
                j = stack.pop()
                if j in out or rec[j][3] in (ca.OP_INPUT, ca.OP_CONST):
                    continue
                out.add(j)
                stack.extend(rec[j][2])
    return out


def _loop_groups(rec, where, const, store_src, arrays):
    """Multiply-accumulate chains over contiguous arrays, grouped into loops: [(anchor, chains, trip count)]."""
    n = len(rec)
    users: list[list[int]] = [[] for _ in range(n)]
    for k, r in enumerate(rec):
        if r is not None:
            for d in r[2]:
                users[d].append(k)
    for _, _, src in store_src:
        users[src].append(-1)  # an output

    def view_of(k):
        if k not in where:
            return None
        i, nz = where[k]
        for v in arrays:
            if v.input == i and v.first <= nz < v.first + v.length:
                return v
        return None

    def term(k):
        """(view, element, constant) of c * x[e] used once, else None."""
        r = rec[k]
        if r is None or r[3] != ca.OP_MUL or len(users[k]) != 1 or len(r[2]) != 2:
            return None
        a, b = r[2]
        if a in const and view_of(b) is not None:
            return view_of(b), where[b][1], const[a]
        if b in const and view_of(a) is not None:
            return view_of(a), where[a][1], const[b]
        return None

    step: dict[int, tuple] = {}  # ADD k = prev + term -> (prev, term k, view, element, constant)
    for k, r in enumerate(rec):
        if r is None or r[3] != ca.OP_ADD or len(r[2]) != 2:
            continue
        t = term(r[2][1])
        if t is not None:
            step[k] = (r[2][0], r[2][1]) + t
    nxt: dict[int, int] = {}
    for k, (prev, *_rest) in step.items():
        if prev in step and users[prev] == [k]:
            nxt[prev] = k
    heads = [k for k in step if not (step[k][0] in nxt and nxt[step[k][0]] == k)]
    chains: list[_Chain] = []
    for h in sorted(heads):
        run = [h]
        while run[-1] in nxt:
            run.append(nxt[run[-1]])
        # split where the array or the stride changes
        cur: list[int] = []
        for k in run:
            if cur:
                v0, e0 = step[cur[0]][2], step[cur[0]][3]
                ok = step[k][2] == v0
                if ok and len(cur) >= 2:
                    ok = step[k][3] - step[cur[-1]][3] == step[cur[1]][3] - e0
                if ok and len(cur) == 1:
                    ok = step[k][3] > step[cur[-1]][3]
                if not ok:
                    chains.append(_chain(cur, step))
                    cur = []
            cur.append(k)
        if cur:
            chains.append(_chain(cur, step))
    chains = [c for c in chains if len(c.steps) >= MIN_LOOP]
    by_key: dict[tuple, list[_Chain]] = {}
    for c in chains:
        by_key.setdefault((c.view, c.stride), []).append(c)
    groups = []
    for (view, stride), cs in by_key.items():
        cs.sort(key=lambda c: c.steps[0])
        used: set[int] = set()
        for c in cs:
            if id(c) in used:
                continue
            members = [c]
            used.add(id(c))
            while len(members) < stride:
                e = c.elems[0] + len(members)
                cands = [d for d in cs if id(d) not in used and d.elems[0] == e]
                if not cands:
                    break
                d = min(cands, key=lambda d: abs(d.steps[0] - members[-1].steps[0]))
                members.append(d)
                used.add(id(d))
            m = min(len(x.steps) for x in members)
            P = max(x.steps[0] for x in members)
            groups.append((P, members, m))
    groups.sort(key=lambda g: g[0])
    return groups


def _chain(steps, step) -> _Chain:
    return _Chain(list(steps), step[steps[0]][2], [step[k][3] for k in steps], [step[k][4] for k in steps],
                  [step[k][1] for k in steps])


MAX_ACCUMULATORS = 4  # accumulators of one fused loop (wider fusions measured slower: not vectorised)


def _fusable(a, b) -> bool:
    """Groups over the same elements (two dot products of one history): one loop, one interleaved table,
    each element loaded once.  (GCC -O2 vectorises such a loop; wider fusions it leaves scalar.)"""
    (_, ca_, ma), (_, cb, mb) = a, b
    return (ma == mb and len(ca_) == len(cb) and ca_[0].view == cb[0].view and ca_[0].stride == cb[0].stride
            and [c.elems[0] for c in ca_] == [c.elems[0] for c in cb])


def _fuse(groups, rec, provided) -> list[list[int]]:
    """Loops: groups with the same trip count whose seeds need no loop result share one loop."""
    n = len(rec)
    tainted = [False] * n  # the value depends on some loop's result
    for k, r in enumerate(rec):
        if r is not None:
            tainted[k] = k in provided or any(tainted[d] for d in r[2])
    loops: list[list[int]] = []
    for g in sorted(range(len(groups)), key=lambda g: groups[g][0]):
        P, chains, m = groups[g]
        root = not any(tainted[rec[c.steps[0]][2][0]] for c in chains)
        home = None
        if root:
            for lp in loops:
                if (lp[0] >= 0 and _fusable(groups[lp[0]], groups[g])
                        and sum(len(groups[h][1]) for h in lp) + len(chains) <= MAX_ACCUMULATORS):
                    home = lp
                    break
        if home is None:
            loops.append([g] if root else [-1, g])  # -1 marks a loop that takes no partner
        else:
            home.append(g)
    return [[g for g in lp if g >= 0] for lp in loops]


def _loop_lines(members, groups, rec, cfg: CConfig, prefix: str, live) -> list[str]:
    """One loop for fused groups: one interleaved constant table, one accumulator per chain."""
    real = cfg.real
    g0 = members[0]
    m = groups[g0][2]
    stride = groups[g0][1][0].stride
    chains = [(g, j, c) for g in members for j, c in enumerate(groups[g][1])]
    total = len(chains)
    ii = f"{prefix}i{g0}"
    w = [cfg.literal(c.consts[i]) for i in range(m) for _, _, c in chains]
    views = sorted({groups[g][1][0].view.pointer for g in members})
    lines = [f"/* {total} multiply-accumulate chain(s) of {m} terms over {', '.join(views)}, stride {stride}: "
             "one loop, each chain in CasADi's order */"]
    lines.append(f"static const {real} {prefix}w{g0}[{len(w)}] = {{")
    for i in range(0, len(w), 4):
        lines.append("    " + ", ".join(w[i : i + 4]) + ("," if i + 4 < len(w) else ""))
    lines.append("};")
    body = []
    for g in members:
        c0 = groups[g][1][0]
        lines.append(f"const {real} *const {prefix}x{g} = {c0.view.pointer} + {c0.elems[0] - c0.view.first};")
    for q, (g, j, c) in enumerate(chains):
        off = c.elems[0] - groups[g][1][0].elems[0]
        lines.append(f"{real} {prefix}a{g}_{j} = {prefix}{rec[c.steps[0]][2][0]};")
        wi = f"{total} * {ii} + {q}" if total > 1 else ii
        xi = (f"{stride} * {ii}" if stride > 1 else ii) + (f" + {off}" if off else "")
        body.append(f"    {prefix}a{g}_{j} = {prefix}a{g}_{j} + {prefix}w{g0}[{wi}] * {prefix}x{g}[{xi}];")
    lines.append(f"for (int {ii} = 0; {ii} < {m}; ++{ii}) {{")
    lines += body
    lines.append("}")
    for g, j, c in chains:
        if live[c.steps[m - 1]]:
            lines.append(f"const {real} {prefix}{c.steps[m - 1]} = {prefix}a{g}_{j};")
        else:
            lines.append(f"(void){prefix}a{g}_{j};")
    return lines


_OPNAME = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}


def _expr(op: int, a: str | None, b: str | None, cfg: CConfig) -> str:
    one = cfg.literal(1.0)
    zero = cfg.literal(0.0)
    if op in _BIN:
        return f"{a} {_BIN[op]} {b}"
    if op == ca.OP_NEG:
        return f"-{a}"
    if op == ca.OP_ASSIGN:
        return a
    if op == ca.OP_SQ:
        return f"{a} * {a}"
    if op == ca.OP_TWICE:
        return f"{cfg.literal(2.0)} * {a}"
    if op == ca.OP_INV:
        return f"{one} / {a}"
    if op == ca.OP_SIGN:
        # CasADi: sign(x) = x < 0 ? -1 : (x > 0 ? 1 : x)   (sign(0) = 0, sign(NaN) = NaN)
        return f"({a} < {zero} ? {cfg.literal(-1.0)} : ({a} > {zero} ? {one} : {a}))"
    if op == ca.OP_IF_ELSE_ZERO:
        return f"({a} != {zero} ? {b} : {zero})"
    if op in _CMP:
        return f"(({cfg.real})({a} {_CMP[op]} {b}))"
    if op == ca.OP_NOT:
        return f"(({cfg.real})(!({a} != {zero})))"
    if op == ca.OP_AND:
        return f"(({cfg.real})(({a} != {zero}) && ({b} != {zero})))"
    if op == ca.OP_OR:
        return f"(({cfg.real})(({a} != {zero}) || ({b} != {zero})))"
    if op in _UNARY_FN:
        return f"{cfg.fn(_UNARY_FN[op])}({a})"
    if op in _BINARY_FN:
        return f"{cfg.fn(_BINARY_FN[op])}({a}, {b})"
    raise UnsupportedOperation(f"CasADi operation {_OPNAME.get(op, op)} has no C translation in smcgen")
