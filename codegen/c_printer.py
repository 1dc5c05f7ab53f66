"""Print the operations of a CasADi SX function as C99 statements.

The printer reads the function into the typed IR of :mod:`smcgen.codegen.ir`, runs its passes
(common-subexpression elimination, multiply-accumulate loop detection, liveness, call scheduling)
and emits one single-assignment statement per remaining operation by ``_print_<Op>`` dispatch
(:class:`CPrinter`), so the compiled C performs exactly the floating-point operations of CasADi's
evaluator (with ``-ffp-contract=off`` no multiply-add is fused).  An operation repeated on the same
operands is printed once (equal operation on equal operands gives equal bits).  Literals and input
reads appear inline in the statements that use them; an input copied straight to an output is read
into a local first, and all output stores come after the last operation, so an output may alias an
input (the state update is done in place).

Long multiply-accumulate chains over a contiguous array (the Grunwald-Letnikov dot products)
become loops that perform the same operations in the same order per accumulator.

Precision is table data (:data:`PRECISIONS`, :data:`MATH_FUNCTIONS`, as in SymPy's C printer):
``"float"`` declares every temporary ``float``, prints literals with an ``f`` suffix and calls the
float functions of C99 ``<math.h>`` (``sinf``, ``powf``, ``fabsf``, ...), so a float build contains
no double arithmetic.  Every printer option lives in :class:`CConfig`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from smcgen.core.util import C_KEYWORDS

from smcgen.codegen import ir, naming
from smcgen.codegen.ir import MAX_ACCUMULATORS, MIN_LOOP, ArrayView  # noqa: F401  (re-exported)

__all__ = ["ArrayView", "CConfig", "COMPARISONS", "CPrinter", "C_KEYWORDS", "Comment", "FLAG_OPS", "INFIX", "KEEP", "Kept",
           "MATH_FUNCTIONS", "MAX_ACCUMULATORS", "MIN_LOOP", "PRECISIONS", "Precision", "PrintedFunction", "RESERVED",
           "UnsupportedOperation", "C_LIBRARY", "comment_safe", "local_name", "print_function"]


class UnsupportedOperation(Exception):
    """A CasADi function or operation the C printer cannot translate."""


@dataclass(frozen=True)
class Precision:
    """How one floating-point type is written in C99.

    Attributes
    ----------
    name : str
        ``"double"`` or ``"float"``.
    c_type : str
        The C type of every temporary.
    literal_suffix : str
        Appended to a literal (``"f"``: ``0.5f``).
    function_suffix : str
        Appended to a ``<math.h>`` function name (``"f"``: ``powf``).
    bits_type : str
        The unsigned integer type of the same width (the bit pattern the finite test reads).
    exp_mask : str
        The C literal of the exponent field in that pattern.
    """

    name: str
    c_type: str
    literal_suffix: str
    function_suffix: str
    bits_type: str
    exp_mask: str


PRECISIONS = {
    "double": Precision("double", "double", "", "", "uint64_t", "UINT64_C(0x7ff0000000000000)"),
    "float": Precision("float", "float", "f", "f", "uint32_t", "UINT32_C(0x7f800000)"),
}
"""The precisions the printer supports, by name."""

MATH_FUNCTIONS = {
    ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_SQRT: "sqrt", ca.OP_SIN: "sin", ca.OP_COS: "cos",
    ca.OP_TAN: "tan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_FABS: "fabs",
    ca.OP_FLOOR: "floor", ca.OP_CEIL: "ceil", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh", ca.OP_TANH: "tanh",
    ca.OP_ASINH: "asinh", ca.OP_ACOSH: "acosh", ca.OP_ATANH: "atanh", ca.OP_ERF: "erf",
    ca.OP_LOG1P: "log1p", ca.OP_EXPM1: "expm1",
    ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax", ca.OP_ATAN2: "atan2",
    ca.OP_FMOD: "fmod", ca.OP_COPYSIGN: "copysign", ca.OP_HYPOT: "hypot",
}
"""CasADi operation -> the double function of C99 ``<math.h>``; the precision's suffix gives the others."""

INFIX = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
COMPARISONS = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}
FLAG_OPS = frozenset(COMPARISONS) | {ca.OP_NOT, ca.OP_AND, ca.OP_OR}
"""Operations whose value is a truth value: printed as an ``int`` flag (0 or 1), converted to the real
type only where a real is needed (arithmetic, a store), the same value CasADi's 0.0 / 1.0."""


def comment_safe(text: str) -> str:
    """Text placed inside a C block comment: no comment terminators, no line breaks, ASCII only.

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        The text with ``*/``, ``/*``, line breaks, backslashes, trigraphs and non-ASCII characters defused.
    """
    t = str(text).replace("*/", "* /").replace("/*", "/ *").replace("\n", " ").replace("\r", " ")
    t = t.replace("\\", "/")  # no line splicing
    t = t.encode("ascii", "replace").decode("ascii")
    while "??" in t:  # no trigraphs (??/ is a line splice, -Wtrigraphs is in -Wall)
        t = t.replace("??", "? ?")
    return t


@dataclass(frozen=True)
class CConfig:
    """Every option of the C printer, in one place.

    Parameters
    ----------
    precision : {"double", "float"}
        Real type of the temporaries, literals and math functions (:data:`PRECISIONS`).
    loops : bool
        Print long multiply-accumulate chains over declared arrays as loops.
    hoist_calls : bool
        Print library calls (and the operations they need) first.
    cse : bool
        Print an operation repeated on the same operands once.
    prefix : str
        Prefix of the temporaries (``t0``, ``t1``, ...).
    comments : bool
        Print the comments given to :func:`print_function` (equation tags).
    named_locals : bool
        Name the local of a commented quantity after it (``s``) and the local of a copied input
        after its read (``in_T1``), when the name is free; else ``t<n>``.
    reserved : tuple of str
        Further identifiers the caller uses around the statements (never taken by a local).
    """

    precision: str = "double"
    loops: bool = True
    hoist_calls: bool = True
    cse: bool = True
    prefix: str = naming.TEMPORARY_PREFIX
    comments: bool = True
    named_locals: bool = True
    reserved: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision = {self.precision!r} violates precision in {tuple(PRECISIONS)}")

    @property
    def types(self) -> Precision:
        """The :class:`Precision` row of :attr:`precision`."""
        return PRECISIONS[self.precision]

    @property
    def real(self) -> str:
        """The C type name (``double`` / ``float``)."""
        return self.types.c_type

    def fn(self, name: str) -> str:
        """The ``<math.h>`` function ``name`` (double name) in this precision, e.g. ``powf``.

        Parameters
        ----------
        name : str
            The double function's name.
        """
        return name + self.types.function_suffix

    def literal(self, x: float) -> str:
        """``x`` as a C literal of this precision that reads back to the same value.

        Parameters
        ----------
        x : float
            The number (NaN and infinities become ``NAN`` / ``INFINITY``).
        """
        x = float(x)
        if math.isnan(x):
            return "NAN"
        if math.isinf(x):
            return "INFINITY" if x > 0 else "(-INFINITY)"
        suffix = self.types.literal_suffix
        if self.precision == "float":
            with np.errstate(over="ignore"):
                v = np.float32(x)
            if not np.isfinite(v):
                return "INFINITY" if x > 0 else "(-INFINITY)"
            s = np.format_float_scientific(v, unique=True, trim="0") if v != 0 else "0.0"
        else:
            s = repr(x)
        s = _with_point(s) + suffix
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


class Kept(str):
    """An output ref meaning "computed, stored by the caller" (see :attr:`PrintedFunction.unstored`)."""


KEEP = Kept("")


@dataclass
class PrintedFunction:
    """The C of one function, in sections (inputs, intermediate terms, outputs), and its figures.

    Attributes
    ----------
    loads : list of str
        Input section: reads of inputs that are stored unchanged (so an output may alias them) and
        comments on tagged quantities that are inputs.
    body : list of str
        Intermediate terms: one single-assignment statement per operation (and loops), with comments.
    stores : dict
        Output index -> ``[(C lvalue, value)]``, emitted after the body.
    n_operations : int
        Arithmetic operations (inputs, outputs and constants excluded).
    op_counts : dict
        Operations by name.
    n_loads : int
        Input reads that feed an operation or a store.
    unstored : dict
        Output index -> ``{nonzero: value}`` for every output ref :data:`KEEP` (stored by the caller).
    n_statements : int
        Statements in :attr:`body` (loops count their accumulators).
    comment_sites : list of (str, str)
        ``(comment, where)`` for every comment given: ``"statement"``, ``"loop"``, ``"input"``,
        ``"constant"``, ``"prepared"`` (a parameter-only value, computed by the prepare function) or
        ``"unused"`` (its value reaches no output).
    prepared : list of (int, str)
        With ``prepare``: the hoisted parameter-only values the statements read, as (instruction,
        field name), in CasADi's order.
    prepared_exprs : list of casadi.SX
        Their expressions (in the function's own input symbols), for the prepare function.
    emitted : list of int
        The instructions printed as statements (loop bodies excluded: they read state arrays).
    """

    loads: list[str]
    body: list[str]
    stores: dict[int, list[tuple[str, str]]]
    n_operations: int
    op_counts: dict[str, int]
    n_loads: int = 0
    unstored: dict[int, dict[int, str]] | None = None
    n_statements: int = 0
    comment_sites: list[tuple[str, str]] | None = None
    prepared: list[tuple[int, str]] | None = None
    prepared_exprs: list | None = None
    emitted: list[int] | None = None

    @property
    def lines(self) -> list[str]:
        """:attr:`loads` then :attr:`body`: every statement before the stores."""
        return self.loads + self.body

    def store_lines(self, outputs=None) -> list[str]:
        """``lvalue = value;`` of the given outputs (default all, in order).

        Parameters
        ----------
        outputs : sequence of int, optional
            Output indices.
        """
        keys = sorted(self.stores) if outputs is None else outputs
        return [f"{ref} = {loc};" for o in keys for ref, loc in self.stores.get(o, [])]

    def locals_of(self, o: int) -> list[str]:
        """The values stored into output ``o``, in nonzero order.

        Parameters
        ----------
        o : int
            Output index.
        """
        return [loc for _, loc in self.stores.get(o, [])]


class CPrinter:
    """C99 text of the IR's operations: ``_print_<Op>(a, b)`` per CasADi operation, precision from :class:`CConfig`.

    Parameters
    ----------
    cfg : CConfig
        Precision and options.
    """

    def __init__(self, cfg: CConfig):
        self.cfg = cfg
        self.zero = cfg.literal(0.0)
        self.one = cfg.literal(1.0)

    def expression(self, op: int, a: str | None, b: str | None = None) -> str:
        """The C expression of operation ``op`` on operand texts ``a``, ``b``.

        Parameters
        ----------
        op : int
            CasADi operation code.
        a, b : str or None
            Operand texts (C postfix expressions or names).
        """
        if op in INFIX:
            return f"{a} {INFIX[op]} {b}"
        if op in COMPARISONS:
            return f"(({self.cfg.real})({a} {COMPARISONS[op]} {b}))"
        if op in MATH_FUNCTIONS:
            args = a if b is None else f"{a}, {b}"
            return f"{self.cfg.fn(MATH_FUNCTIONS[op])}({args})"
        method = getattr(self, _method(op), None)
        if method is None:
            raise UnsupportedOperation(f"CasADi operation {ir.OP_NAMES.get(op, op)} has no C translation in smcgen")
        return method(a, b)

    def comment(self, text: str) -> str:
        """``/* text */`` with the text made safe for a C comment (the comment hook).

        Parameters
        ----------
        text : str
            Any text.
        """
        return f"/* {comment_safe(text)} */"

    def _print_Neg(self, a, b):
        return f"-{a}"

    def _print_Assign(self, a, b):
        return a

    def _print_Sq(self, a, b):
        return f"{a} * {a}"

    def _print_Twice(self, a, b):
        return f"{self.cfg.literal(2.0)} * {a}"

    def _print_Inv(self, a, b):
        return f"{self.one} / {a}"

    def _print_Sign(self, a, b):
        # CasADi: sign(x) = x < 0 ? -1 : (x > 0 ? 1 : x)   (sign(0) = 0, sign(NaN) = NaN)
        return f"({a} < {self.zero} ? {self.cfg.literal(-1.0)} : ({a} > {self.zero} ? {self.one} : {a}))"

    def _print_IfElseZero(self, a, b):
        return f"({a} != {self.zero} ? {b} : {self.zero})"

    def _print_Not(self, a, b):
        return f"(({self.cfg.real})(!({a} != {self.zero})))"

    def _print_And(self, a, b):
        return f"(({self.cfg.real})(({a} != {self.zero}) && ({b} != {self.zero})))"

    def _print_Or(self, a, b):
        return f"(({self.cfg.real})(({a} != {self.zero}) || ({b} != {self.zero})))"

    def flag_expression(self, op: int, a: str, b: str | None = None) -> str:
        """The C ``int`` expression (0 or 1) of a truth-valued operation (:data:`FLAG_OPS`).

        Parameters
        ----------
        op : int
            CasADi operation code.
        a, b : str
            For a comparison the real operand texts; for ``not``, ``and``, ``or`` the condition texts
            (:meth:`condition`).
        """
        if op in COMPARISONS:
            return f"({a} {COMPARISONS[op]} {b})"
        if op == ca.OP_NOT:
            return f"(!{a})"
        if op == ca.OP_AND:
            return f"({a} && {b})"
        if op == ca.OP_OR:
            return f"({a} || {b})"
        raise UnsupportedOperation(f"CasADi operation {ir.OP_NAMES.get(op, op)} is not truth-valued")

    def condition(self, text: str, flag: bool) -> str:
        """``text`` as a C condition: a flag as it is, a real as ``(x != 0)`` (CasADi's truth).

        Parameters
        ----------
        text : str
            An operand text.
        flag : bool
            Whether it is an ``int`` flag.
        """
        return text if flag else f"({text} != {self.zero})"


def _method(op: int) -> str:
    """``_print_<Op>``: the CPrinter method of a CasADi operation (``OP_IF_ELSE_ZERO`` -> ``_print_IfElseZero``)."""
    return "_print_" + "".join(w.title() for w in ir.OP_NAMES.get(op, "unknown").split("_"))


@dataclass(frozen=True)
class Comment:
    """A comment printed where a scalar quantity of the function is computed.

    Attributes
    ----------
    expr : casadi.SX
        A scalar element of the function's expression graph (e.g. a tagged intermediate).
    text : str
        The comment, e.g. ``"s: sliding variable (Eq. 30)"``.
    name : str, optional
        A C identifier for the local holding the quantity (used when free, see :data:`RESERVED`).
    """

    expr: ca.SX
    text: str
    name: str = ""


C_LIBRARY = frozenset(
    "NAN INFINITY HUGE_VAL fpclassify isnan isinf isfinite signbit memcpy uint32_t uint64_t int32_t int64_t UINT32_C UINT64_C "
    "main exit abort errno log2 log10 exp2 cbrt round trunc j0 j1 jn y0 y1 yn gamma lgamma tgamma remainder nan".split())
"""Names of the C library (``<math.h>``, ``<stdint.h>``, ``<string.h>``, ...) a local must not shadow."""

RESERVED = (C_KEYWORDS | frozenset(MATH_FUNCTIONS.values()) | frozenset(n + "f" for n in MATH_FUNCTIONS.values())
            | C_LIBRARY | naming.STEP_IDENTIFIERS)
"""Names a named local never takes: C keywords, ``<math.h>`` and C library names and the step's own identifiers
(:data:`smcgen.codegen.naming.STEP_IDENTIFIERS`; every other name the generator adds ends in ``_``, which
:func:`local_name` never gives)."""


def local_name(text: str) -> str:
    """A C identifier from a C postfix expression or a tag name (``st->W_hat[0]`` -> ``st_W_hat_0``).

    Parameters
    ----------
    text : str
        The expression or name.
    """
    out = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in text.replace("->", "_").replace("]", ""))
    while "__" in out:
        out = out.replace("__", "_")
    out = out.strip("_")
    return out if out and not out[0].isdigit() else "v_" + out


def _comment_targets(f: ca.Function, comments: Sequence[Comment]):
    """``[(comment, kind, key)]``: kind "op" (key instruction), "input" (key (input, nz)) or "constant" (key value)."""
    if not comments:
        return []
    sx = f.instructions_sx()
    by_hash = {}
    for k in range(f.n_instructions()):
        if f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_CONST, ca.OP_OUTPUT):
            by_hash[sx[k].element_hash()] = k
    inputs = {}
    for i in range(f.n_in()):
        x = f.sx_in(i)
        for nz in range(x.nnz()):
            inputs[x.nz[nz].element_hash()] = (i, nz)
    out = []
    for c in comments:
        e = c.expr
        if e.is_constant():
            out.append((c, "constant", float(ca.evalf(e))))
            continue
        h = e.element_hash()
        if e.is_symbolic():
            out.append((c, "input", inputs.get(h)))
        else:
            out.append((c, "op", by_hash.get(h)))
    return out


def print_function(f: ca.Function, input_refs: list[list[str]], output_refs: list[list[str | None]], cfg: CConfig,
                   arrays: Sequence[ArrayView] = (), comments: Sequence[Comment] = (), prepare: int | None = None,
                   prepared_ref: str = "st->pre.") -> PrintedFunction:
    """C statements computing ``f``; ``input_refs[i][nz]`` / ``output_refs[o][nz]`` are C expressions.

    Parameters
    ----------
    f : casadi.Function
        An SX function.
    input_refs : list of list of str
        Per input, per nonzero: a C postfix expression reading it (``in->T1``, ``x[0]``).
    output_refs : list of list
        Per output, per nonzero: a C lvalue, :data:`KEEP` ("computed, stored by the caller": the value
        is returned in :attr:`PrintedFunction.unstored`) or ``None`` ("not written at all", e.g. a
        shift-register element that a ring buffer does not move).
    cfg : CConfig
        Precision and printer options.
    arrays : sequence of ArrayView, optional
        Input ranges contiguous in memory (e.g. a ring-buffer window).  With ``cfg.loops``,
        multiply-accumulate chains ``acc = acc + c_k * x[e0 + k s]`` over them are printed as
        loops: chains with the same stride ``s`` and consecutive starts (the interleaved partial
        sums of :func:`smcgen.laws.blocks.gl.split_dot`) share one loop with one accumulator each,
        reading ``x`` from memory and the constants ``c_k`` from a ``static const`` table.  Each
        accumulator still performs its chain's multiplications and additions one by one in CasADi's
        order, so the result is the same, bit for bit.
    comments : sequence of Comment, optional
        Printed before the statement computing each quantity (see :attr:`PrintedFunction.comment_sites`).
    prepare : int, optional
        An input (the parameters) whose parameter-only operations are hoisted out
        (:func:`smcgen.codegen.ir.parameter_only`): every such value a remaining statement or a store
        needs is read as ``prepared_ref + field`` (:attr:`PrintedFunction.prepared`), and the
        operations only those values need are not printed.
    prepared_ref : str, optional
        C text before the field name of a prepared value.

    Returns
    -------
    PrintedFunction
        Statements whose value reaches no store are dropped (an input read only by an unwritten
        output is never loaded), so every remaining operation is one of CasADi's, in CasADi's order
        up to the scheduling of calls and loops (a topological order of the same operations).
    """
    if not f.is_a("SXFunction"):
        raise UnsupportedOperation(f"{f.name()}: only SX functions can be printed")
    for i in range(f.n_in()):
        if len(input_refs[i]) != f.nnz_in(i):
            raise ValueError(f"{f.name()}: input {i} has {f.nnz_in(i)} nonzeros, {len(input_refs[i])} refs given")
    for o in range(f.n_out()):
        if len(output_refs[o]) != f.nnz_out(o):
            raise ValueError(f"{f.name()}: output {o} has {f.nnz_out(o)} nonzeros, {len(output_refs[o])} refs given")
    for ins_k in range(f.n_instructions()):
        op = f.instruction_id(ins_k)
        if op not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, *INFIX, *COMPARISONS, *MATH_FUNCTIONS) \
                and not hasattr(CPrinter, _method(op)):
            raise UnsupportedOperation(f"CasADi operation {ir.OP_NAMES.get(op, op)} has no C translation in smcgen")
    prog = ir.from_casadi(f)
    if cfg.cse:
        prog = ir.eliminate_common_subexpressions(prog)
    em = _Emitter(prog, input_refs, output_refs, cfg, arrays, _comment_targets(f, comments if cfg.comments else ()))
    if prepare is not None:
        em.pure = ir.parameter_only(prog, prepare)
        em.prepared_ref = prepared_ref
    out = em.run()
    if prepare is not None:
        sx = f.instructions_sx()
        out.prepared_exprs = [sx[k] for k, _ in out.prepared]
    return out


class _Emitter:
    """One printing run: schedule the live operations and loops, name the values, write the lines."""

    def __init__(self, prog: ir.Program, input_refs, output_refs, cfg: CConfig, arrays, comments):
        self.prog, self.input_refs, self.output_refs, self.cfg = prog, input_refs, output_refs, cfg
        self.printer = CPrinter(cfg)
        self.groups = ir.find_loops(prog, arrays) if cfg.loops and arrays else []
        self.comments = comments
        self.names: dict[int, str] = {}
        self.counts: dict[str, int] = {}
        self.n_ops = 0
        self.n_statements = 0
        self.next_name = 0
        self.n_loops = 0
        self.taken: set[str] = set(RESERVED) | set(cfg.reserved)
        self.preferred: dict[int, str] = {}
        self.flags: set[int] = set()  # instructions printed as int flags (FLAG_OPS)
        self.pure: list[bool] | None = None  # parameter-only instructions (hoisted), when preparing
        self.prepared_ref = ""
        self.emitted: list[int] = []

    # values ----------------------------------------------------------------------------------
    def ref(self, k: int) -> str:
        """The C text of instruction ``k``'s value: its local, a literal, or an inline input read."""
        if k in self.names:
            return self.names[k]
        ins = self.prog[k]
        if ins.op == ca.OP_CONST:
            return self.cfg.literal(ins.value)
        if ins.op == ca.OP_INPUT:
            i, nz = ins.input
            return self.input_refs[i][nz]
        raise UnsupportedOperation(f"{self.prog.name}: value of instruction {k} used before it is computed")

    def real_ref(self, k: int) -> str:
        """:meth:`ref` as a real: an ``int`` flag converted (exactly) to the real type."""
        if k in self.flags:
            return f"(({self.cfg.real}){self.names[k]})"
        return self.ref(k)

    def cond_ref(self, k: int) -> str:
        """:meth:`ref` as a C condition (nonzero is true)."""
        return self.printer.condition(self.ref(k), k in self.flags)

    def new_name(self, preferred: str = "") -> str:
        """``preferred`` when it is a free C identifier (and not a temporary's pattern), else the next ``t<n>``."""
        pre = self.cfg.prefix
        if (preferred and self.cfg.named_locals and preferred not in self.taken and local_name(preferred) == preferred
                and not naming.is_temporary(pre, preferred) and not naming.is_generator_name(preferred)):
            self.taken.add(preferred)
            return preferred
        while True:
            n = naming.temporary(pre, self.next_name)
            self.next_name += 1
            if n not in self.taken:
                self.taken.add(n)
                return n

    def count(self, op: int, times: int = 1) -> None:
        key = ir.OP_NAMES.get(op, str(op))
        self.counts[key] = self.counts.get(key, 0) + times

    # the run ---------------------------------------------------------------------------------
    def run(self) -> PrintedFunction:
        """Print the function: liveness, hoisting, the inputs section, the comments, the statements, the stores."""
        self._index_loops()
        alive, glive = self._liveness(set())
        leaf = [ins.is_leaf for ins in self.prog.instructions]
        prepared: list[tuple[int, str]] = []
        if self.pure is not None:
            prepared, alive, glive = self._hoist(alive, leaf)
        n_loads = sum(1 for k, ins in enumerate(self.prog.instructions)
                      if alive[k] and ins.op == ca.OP_INPUT and k not in self.looped)
        n_loads += len(prepared)
        loads = self._copied_inputs()
        body: list[str] = []
        notes, loop_notes, sites = self._place_comments(loads, body, alive, glive)
        self._schedule(body, notes, loop_notes, alive, glive, leaf)
        stores, unstored = self._stores()
        return PrintedFunction(loads, body, stores, self.n_ops, dict(sorted(self.counts.items())), n_loads, unstored,
                               self.n_statements, sites, prepared if self.pure is not None else None, None, self.emitted)

    def _index_loops(self) -> None:
        """Which instructions the loops take over, which loop results they provide, where each fused loop goes."""
        prog, groups = self.prog, self.groups
        self.looped: dict[int, int] = {}  # instruction -> group (chain steps and terms inside a loop)
        self.provided: dict[int, int] = {}  # loop results (last looped step of a chain) -> group
        for g, grp in enumerate(groups):
            for c in grp.chains:
                for k in c.steps[: grp.trips] + c.terms[: grp.trips]:
                    self.looped[k] = g
            for r in grp.results():
                self.provided[r] = g
        self.anchor: dict[int, list[int]] = {}
        for members in ir.fuse_loops(prog, groups):
            self.anchor[max(groups[g].anchor for g in members)] = members
        self.written = [s for s in prog.stores if self.output_refs[s.output][s.nonzero] is not None]

    def _liveness(self, stop) -> tuple[list[bool], list[bool]]:
        """Live instructions and live loop groups: liveness on the graph with each loop condensed to its results,
        not followed past the instructions of ``stop``."""
        prog, groups = self.prog, self.groups
        alive = [False] * len(prog)
        glive = [False] * len(groups)
        stack = [s.source for s in self.written]
        while stack:
            k = stack.pop()
            if alive[k]:
                continue
            alive[k] = True
            if k in stop:
                continue
            if k in self.looped:
                g = self.provided.get(k, self.looped[k])
                if not glive[g]:
                    glive[g] = True
                    stack.extend(groups[g].seeds(prog))
                continue
            stack.extend(prog[k].args)
        return alive, glive

    def _hoist(self, alive, leaf) -> tuple[list[tuple[int, str]], list[bool], list[bool]]:
        """The parameter-only values a remaining operation or a store reads, as ``(instruction, field)``; they become
        leaves read as ``prepared_ref + field`` (a tagged value keeps its tag's name)."""
        prog, pure, users = self.prog, self.pure, self.prog.users()
        frontier = [k for k in range(len(prog)) if alive[k] and pure[k]
                    and any(u == -1 or (not pure[u] and (alive[u] or u in self.looped)) for u in users[k])]
        alive, glive = self._liveness(set(frontier))
        names = {}
        for c, kind, key in self.comments:
            if kind == "op" and key is not None and c.name:
                names.setdefault(prog.same.get(key, key), c.name)
        taken = set(RESERVED)
        prepared = []
        for i, k in enumerate(frontier):
            name = names.get(k, "")
            if not name or name in taken or local_name(name) != name:
                name = naming.prepared_field(i)
            taken.add(name)
            prepared.append((k, name))
            self.names[k] = self.prepared_ref + name
            leaf[k] = True
        return prepared, alive, glive

    def _copied_inputs(self) -> list[str]:
        """The inputs section: inputs copied into an output are read into locals first (outputs may alias inputs)."""
        prog, loads = self.prog, []
        for k in sorted({s.source for s in self.written if prog[s.source].op == ca.OP_INPUT}):
            i, nz = prog[k].input
            name = self.new_name(local_name(self.input_refs[i][nz]))
            loads.append(f"const {self.cfg.real} {name} = {self.ref(k)};")
            self.names[k] = name
        return loads

    def _place_comments(self, loads, body, alive, glive):
        """Where each comment goes: before its statement or loop, in the inputs section, or nowhere (unused);
        ``(notes by instruction, notes by loop group, comment sites)``."""
        prog = self.prog
        notes: dict[int, list[str]] = {}
        loop_notes: dict[int, list[str]] = {}
        sites = []
        for c, kind, key in self.comments:
            text = self.printer.comment(c.text)
            if kind == "op" and key is not None:
                rep = prog.same.get(key, key)
                if self.pure is not None and self.pure[rep]:
                    sites.append((c.text, "prepared"))
                elif rep in self.looped and glive[self.looped[rep]]:
                    loop_notes.setdefault(self.looped[rep], []).append(text)
                    sites.append((c.text, "loop"))
                elif alive[rep]:
                    notes.setdefault(rep, []).append(text)
                    if c.name and rep not in self.preferred:
                        self.preferred[rep] = c.name
                    sites.append((c.text, "statement"))
                else:
                    sites.append((c.text, "unused"))
            elif kind == "input" and key is not None:
                loads.append(self.printer.comment(f"{c.text}: {self.input_refs[key[0]][key[1]]}"))
                sites.append((c.text, "input"))
            elif kind == "constant":
                body.append(self.printer.comment(f"{c.text}: the constant {self.cfg.literal(key)}"))
                sites.append((c.text, "constant"))
            else:
                sites.append((c.text, "unused"))
        return notes, loop_notes, sites

    def _emit_loop(self, body, members, loop_notes, alive, done) -> None:
        """The lines of one fused loop, its figures, its results done."""
        for g in members:
            body.extend(loop_notes.get(g, []))
        body.extend(self.loop_lines(members, alive))
        for g in members:
            grp = self.groups[g]
            m, nc = grp.trips, len(grp.chains)
            self.n_ops += 2 * m * nc
            self.count(ca.OP_ADD, m * nc)
            self.count(ca.OP_MUL, m * nc)
            for r in grp.results():
                done[r] = True

    def _emit_operation(self, body, key, notes, done) -> None:
        """One single-assignment statement (an ``int`` flag for a truth-valued operation), its comments first."""
        ins = self.prog[key]
        body.extend(notes.get(key, []))
        name = self.new_name(self.preferred.get(key, ""))
        if ins.op in FLAG_OPS:
            get = self.real_ref if ins.op in COMPARISONS else self.cond_ref
            ops = [get(j) for j in ins.args]
            body.append(f"const int {name} = {self.printer.flag_expression(ins.op, *ops)};")
            self.flags.add(key)
        else:
            a = self.real_ref(ins.args[0]) if len(ins.args) > 0 else None
            b = self.real_ref(ins.args[1]) if len(ins.args) > 1 else None
            if ins.op == ca.OP_IF_ELSE_ZERO:
                text = f"({self.cond_ref(ins.args[0])} ? {b} : {self.printer.zero})"
            else:
                text = self.printer.expression(ins.op, a, b)
            body.append(f"const {self.cfg.real} {name} = {text};")
        self.names[key] = name
        self.emitted.append(key)
        done[key] = True
        self.n_ops += 1
        self.n_statements += 1
        self.count(ins.op)

    def _schedule(self, body, notes, loop_notes, alive, glive, leaf) -> None:
        """The statements and loops in a topological order: library calls (pow, fmin, exp, ...) whose operands need
        no loop result first, with the operations they depend on, in CasADi's relative order (fewer values live
        across the calls); every other item in CasADi's order once its operands are done."""
        prog, groups = self.prog, self.groups
        done = [False] * len(prog)
        pending: list[tuple] = []

        def ready(item) -> bool:
            return all(done[d] or leaf[d] for d in item[2])

        def emit(item) -> None:
            if item[0] == "loop":
                self._emit_loop(body, item[1], loop_notes, alive, done)
            else:
                self._emit_operation(body, item[1], notes, done)

        early = ir.call_cones(prog, alive, self.looped, MATH_FUNCTIONS) if self.cfg.hoist_calls else set()
        order = sorted(early) + [k for k in range(len(prog)) if k not in early]
        for k in order:
            if leaf[k]:
                continue
            items = []
            members = [g for g in self.anchor.get(k, ()) if glive[g]] if k not in early else []
            if members:
                items.append(("loop", tuple(members), tuple(s for g in members for s in groups[g].seeds(prog))))
            ins = prog[k]
            if ins.op != ca.OP_OUTPUT and alive[k] and k not in self.looped:
                items.append(("op", k, ins.args))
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
            raise UnsupportedOperation(f"{prog.name}: {len(pending)} statements could not be ordered")

    def _stores(self):
        """``(stores, unstored)``: per output, ``[(lvalue, value)]``, and the values of the outputs kept for the caller."""
        stores: dict[int, list[tuple[str, str]]] = {}
        unstored: dict[int, dict[int, str]] = {}
        for s in self.prog.stores:
            ref = self.output_refs[s.output][s.nonzero]
            if ref is None:
                continue
            if isinstance(ref, Kept):
                unstored.setdefault(s.output, {})[s.nonzero] = self.real_ref(s.source)
                continue
            stores.setdefault(s.output, []).append((ref, self.real_ref(s.source)))
        return stores, unstored

    def loop_lines(self, members, alive) -> list[str]:
        """One loop for fused groups: one interleaved constant table, one accumulator per chain."""
        groups, prog, cfg, real, pre = self.groups, self.prog, self.cfg, self.cfg.real, self.cfg.prefix
        n = self.n_loops
        self.n_loops += 1
        m = groups[members[0]].trips
        stride = groups[members[0]].chains[0].stride
        chains = [(g, j, c) for g in members for j, c in enumerate(groups[g].chains)]
        total = len(chains)
        ii, ww = naming.loop_names(pre, n)
        w = [cfg.literal(c.consts[i]) for i in range(m) for _, _, c in chains]
        views = sorted({groups[g].chains[0].view.pointer for g in members})
        lines = [self.printer.comment(f"{total} multiply-accumulate chain(s) of {m} terms over {', '.join(views)}, "
                                      f"stride {stride}: one loop, each chain in CasADi's order")]
        lines.append(f"static const {real} {ww}[{len(w)}] = {{")
        for i in range(0, len(w), 4):
            lines.append("    " + ", ".join(w[i : i + 4]) + ("," if i + 4 < len(w) else ""))
        lines.append("};")
        body = []
        xs = {}
        for q, g in enumerate(members):
            c0 = groups[g].chains[0]
            xs[g] = naming.loop_pointer(pre, n, q if len(members) > 1 else None)
            lines.append(f"const {real} *const {xs[g]} = {c0.view.pointer} + {c0.elems[0] - c0.view.first};")
        accs = []
        for q, (g, j, c) in enumerate(chains):
            off = c.elems[0] - groups[g].chains[0].elems[0]
            acc = naming.loop_accumulator(pre, n, q)
            accs.append(acc)
            lines.append(f"{real} {acc} = {self.real_ref(prog[c.steps[0]].args[0])};")
            wi = f"{total} * {ii} + {q}" if total > 1 else ii
            xi = (f"{stride} * {ii}" if stride > 1 else ii) + (f" + {off}" if off else "")
            body.append(f"    {acc} = {acc} + {ww}[{wi}] * {xs[g]}[{xi}];")
        lines.append(f"for (int {ii} = 0; {ii} < {m}; ++{ii}) {{")
        lines += body
        lines.append("}")
        for acc, (g, j, c) in zip(accs, chains):
            r = c.steps[groups[g].trips - 1]
            if alive[r]:
                self.names[r] = acc
            else:
                lines.append(f"(void){acc};")
        self.n_statements += total
        return lines
