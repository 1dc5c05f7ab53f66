"""Print the operations of a CasADi SX function as C99 statements.

The printer walks the function's instruction list (``Function.instruction_*``) in CasADi's own
evaluation order and emits one single-assignment statement per operation, so the compiled C
performs exactly the floating-point operations of CasADi's evaluator (with ``-ffp-contract=off``
no multiply-add is fused).  Reads of inputs and writes of outputs go through caller-given C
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


def print_function(f: ca.Function, input_refs: list[list[str]], output_refs: list[list[str | None]], cfg: CConfig,
                   prefix: str = "t") -> PrintedFunction:
    """C statements computing ``f``; ``input_refs[i][nz]`` / ``output_refs[o][nz]`` are C expressions.

    An output ref :data:`KEEP` means "computed, stored by the caller": the nonzero's local is
    returned in :attr:`PrintedFunction.unstored`.  An output ref ``None`` means "not written at all"
    (e.g. a shift-register element that a ring buffer does not move).  Statements whose value reaches no
    store are dropped (an input read only by an unwritten output is never loaded), so every
    remaining operation is one of CasADi's, in CasADi's order.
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
        elif op == ca.OP_CONST:
            expr = cfg.literal(f.instruction_constant(k))
        else:
            a = cur[ins[0]] if len(ins) > 0 and ins[0] >= 0 else None
            b = cur[ins[1]] if len(ins) > 1 and ins[1] >= 0 else None
            deps = tuple(d for d in (a, b) if d is not None)
            expr = _expr(op, f"{prefix}{a}" if a is not None else None, f"{prefix}{b}" if b is not None else None, cfg)
        rec.append((name, expr, deps, op))
        cur[outs[0]] = k
    live = [False] * n
    stack = []
    for o, nz, src in store_src:
        if output_refs[o][nz] is not None:
            stack.append(src)
    while stack:
        k = stack.pop()
        if live[k]:
            continue
        live[k] = True
        stack.extend(rec[k][2])
    lines: list[str] = []
    counts: dict[str, int] = {}
    n_ops = n_loads = 0
    for k in range(n):
        r = rec[k]
        if r is None or not live[k]:
            continue
        name, expr, _, op = r
        lines.append(f"const {real} {name} = {expr};")
        if op == ca.OP_INPUT:
            n_loads += 1
        elif op != ca.OP_CONST:
            n_ops += 1
            key = _OPNAME.get(op, str(op))
            counts[key] = counts.get(key, 0) + 1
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
