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


@dataclass
class PrintedFunction:
    lines: list[str]  # one single-assignment statement per operation, in CasADi's order
    stores: dict[int, list[tuple[str, str]]]  # output index -> [(C lvalue, local)], emitted last
    n_operations: int  # arithmetic operations (inputs, outputs and constants excluded)
    op_counts: dict[str, int]

    def store_lines(self, outputs=None) -> list[str]:
        keys = sorted(self.stores) if outputs is None else outputs
        return [f"{ref} = {loc};" for o in keys for ref, loc in self.stores.get(o, [])]

    def locals_of(self, o: int) -> list[str]:
        return [loc for _, loc in self.stores.get(o, [])]


def print_function(f: ca.Function, input_refs: list[list[str]], output_refs: list[list[str]], cfg: CConfig,
                   prefix: str = "t") -> PrintedFunction:
    """C statements computing ``f``; ``input_refs[i][nz]`` / ``output_refs[o][nz]`` are C expressions."""
    if not f.is_a("SXFunction"):
        raise UnsupportedOperation(f"{f.name()}: only SX functions can be printed")
    for i in range(f.n_in()):
        if len(input_refs[i]) != f.nnz_in(i):
            raise ValueError(f"{f.name()}: input {i} has {f.nnz_in(i)} nonzeros, {len(input_refs[i])} refs given")
    for o in range(f.n_out()):
        if len(output_refs[o]) != f.nnz_out(o):
            raise ValueError(f"{f.name()}: output {o} has {f.nnz_out(o)} nonzeros, {len(output_refs[o])} refs given")
    real = cfg.real
    cur: dict[int, str] = {}  # work-vector slot -> the local holding its current value
    lines: list[str] = []
    stores: dict[int, list[tuple[str, str]]] = {}
    counts: dict[str, int] = {}
    n_ops = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        ins = f.instruction_input(k)
        outs = f.instruction_output(k)
        if op == ca.OP_OUTPUT:
            stores.setdefault(outs[0], []).append((output_refs[outs[0]][outs[1]], cur[ins[0]]))
            continue
        name = f"{prefix}{k}"
        if op == ca.OP_INPUT:
            expr = input_refs[ins[0]][ins[1]]
        elif op == ca.OP_CONST:
            expr = cfg.literal(f.instruction_constant(k))
        else:
            a = cur[ins[0]] if len(ins) > 0 and ins[0] >= 0 else None
            b = cur[ins[1]] if len(ins) > 1 and ins[1] >= 0 else None
            expr = _expr(op, a, b, cfg)
            n_ops += 1
            key = _OPNAME.get(op, str(op))
            counts[key] = counts.get(key, 0) + 1
        lines.append(f"const {real} {name} = {expr};")
        cur[outs[0]] = name
    return PrintedFunction(lines, stores, n_ops, dict(sorted(counts.items())))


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
