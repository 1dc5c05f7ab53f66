"""The typed objects the C templates receive: one :class:`LawSpec`, :class:`PlantSpec` or :class:`LoopSpec`.

Each spec is built by a function (:func:`law_spec`, :func:`plant_spec`, :func:`loop_spec`) from the
symbolic definition and can be inspected by a test before anything is rendered.  A template reads
one object, namespaced like the C it writes (``law.params``, ``law.step.terms``, ``law.macro``);
the generated step body comes in sections as SymForce prints it: inputs, intermediate terms,
outputs (:class:`StepCode`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from smcgen import __version__
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.plant import Plant
from smcgen.core.simulate import input_sources
from smcgen.core.util import c_identifier

from smcgen.codegen import naming
from smcgen.codegen.c_printer import KEEP, ArrayView, CConfig, Comment, comment_safe, print_function
from smcgen.codegen.naming import LawNames, PlantNames

__all__ = ["COUNTER_MAX", "DriverPlant", "DriverSlot", "DriverSpec", "FileHeader", "InputRange", "LawSpec", "LoopSlot",
           "LoopSpec", "PAPER_DEFAULTS_DOC", "ParamField", "PlantFunction", "PlantSpec", "PreparedCode", "PreparedField",
           "RING_MIN", "RingBuffer", "SignalField", "SlotField", "StepCode", "StepGuard", "counter_slots", "driver_spec",
           "is_counter", "is_shift_register", "law_comments", "law_prefix", "law_spec", "longest_memory", "loop_spec",
           "option_notes", "plant_spec", "precision_notes", "prepared_code", "ring_slots", "step_guard"]

RING_MIN = 4  # shift registers shorter than this are copied (a ring push costs a head update and 2 writes)


def law_prefix(law: Law, precision: str = "double") -> str:
    """The C prefix of a law's files and symbols (``<name>`` or ``<name>_f32``).

    Parameters
    ----------
    law : Law
        The law.
    precision : {"double", "float"}
        Real type of the generated C.
    """
    return naming.law_prefix(law.name, precision)


def is_shift_register(slot) -> bool:
    """``slot.next == [new value; slot[0 : n-1]]``, structurally (the same symbolic elements).

    Parameters
    ----------
    slot : Slot
        A state slot of a built law.
    """
    n = slot.size
    if n < 2 or slot.next is None:
        return False
    return all(bool(ca.is_equal(slot.next[i], slot.sym[i - 1])) for i in range(1, n))


def ring_slots(law: Law, ring_min: int = RING_MIN) -> list[str]:
    """Names of the law's shift-register slots of at least ``ring_min`` elements (ring buffers in C).

    Parameters
    ----------
    law : Law
        The law.
    ring_min : int, optional
        Shorter shift registers are copied.
    """
    return [s.name for s in law.slots if s.size >= ring_min and is_shift_register(s)]


COUNTER_MAX = 2**32 - 1  # UINT32_MAX: a slot advanced to fmin(k + 1, COUNTER_MAX) is a uint32_t in C


def is_counter(slot) -> bool:
    """``slot.next == fmin(slot + 1, 2^32 - 1)`` from 0, structurally: a saturating sample counter.

    The C stores it as a ``uint32_t`` advanced by ``k < UINT32_MAX ? k + 1 : k``, the same values as
    the reference's (integers below 2^32 are exact in double).

    Parameters
    ----------
    slot : Slot
        A state slot of a built law.
    """
    if slot.size != 1 or slot.next is None or isinstance(slot.init, str) or np.ndim(slot.init) != 0 \
            or float(slot.init) != 0.0:
        return False
    z, cap = slot.sym[0], float(COUNTER_MAX)
    return any(bool(ca.is_equal(slot.next[0], e, 3)) for e in (ca.fmin(z + 1.0, cap), ca.fmin(cap, z + 1.0),
                                                                 ca.fmin(1.0 + z, cap), ca.fmin(cap, 1.0 + z)))


def counter_slots(law: Law) -> list[str]:
    """Names of the law's sample-counter slots (:func:`is_counter`), ``uint32_t`` in the C state struct.

    Parameters
    ----------
    law : Law
        The law.
    """
    return [s.name for s in law.slots if is_counter(s)]


def _head_type(n: int) -> str:
    return "int" if 2 * n <= 32767 else "long"


@dataclass(frozen=True)
class FileHeader:
    """The comment block at the top of every generated file (``preamble.jinja``).

    Attributes
    ----------
    kind : str
        ``"law"``, ``"plant"``, ``"closed loop"``, ...
    title, source : str
        What the file was generated from.
    precision : str
        ``"double"`` or ``"float"``.
    notes : tuple of str
        One line each (already comment-safe).
    file_name : str
        Set per file when rendering.
    version : str
        smcgen's version.
    """

    kind: str
    title: str
    source: str
    precision: str
    notes: tuple[str, ...] = ()
    file_name: str = ""
    version: str = __version__


@dataclass(frozen=True)
class ParamField:
    """One field of the C parameter struct.

    Attributes
    ----------
    name, doc, unit, eq : str
        Identifier, words, unit and equation (comment-safe).
    default : str
        The default as Python prints it (exact).
    literal : str
        The default as a C literal.
    conditions : str
        ``"eta > 0 and ..."``, empty when none.
    origin : str
        Empty for the paper's (or the user's) values, else e.g. ``"not from paper"``.
    """

    name: str
    doc: str
    unit: str
    eq: str
    default: str
    literal: str
    conditions: str
    origin: str


@dataclass(frozen=True)
class SignalField:
    """One field of the C inputs or outputs struct.

    Attributes
    ----------
    name, doc, unit : str
        Identifier, words and unit (comment-safe).
    """

    name: str
    doc: str
    unit: str


@dataclass(frozen=True)
class SlotField:
    """One field of the C state struct (a memory slot of the law).

    Attributes
    ----------
    name : str
        Slot name.
    size : int
        Values of the slot.
    doc : str
        Words (comment-safe).
    init : str
        C literal of the initial value (empty when :attr:`init_param` is set).
    ring : bool
        Laid out as a mirrored ring buffer of ``2 size`` reals and a head.
    alloc : int
        Reals allocated.
    head_type : str
        C type of the ring head.
    ctype : str
        C type of the field: the real type, or ``uint32_t`` for a sample counter (:func:`is_counter`).
    init_param : str
        The parameter the slot starts from (``p-><init_param>``), else empty.
    """

    name: str
    size: int
    doc: str
    init: str
    ring: bool
    alloc: int
    head_type: str
    ctype: str = "double"
    init_param: str = ""


@dataclass(frozen=True)
class RingBuffer:
    """A shift-register slot stored as a mirrored ring buffer.

    Attributes
    ----------
    slot : str
        Slot name (``st-><slot>``).
    size : int
        Values kept.
    head_type : str
        C type of the head index.
    value : str
        The value pushed this step (a local or an input read).
    read : bool
        The step reads the history (else the window pointer is marked unused).
    """

    slot: str
    size: int
    head_type: str
    value: str
    read: bool = True

    @property
    def head(self) -> str:
        """Local holding the head at step entry."""
        return naming.ring_locals(self.slot)[0]

    @property
    def window(self) -> str:
        """Local pointer to the newest value: ``window[j]`` is the value ``j`` samples older."""
        return naming.ring_locals(self.slot)[1]

    @property
    def write(self) -> str:
        """Local index where the new value goes."""
        return naming.ring_locals(self.slot)[2]

    @property
    def head_field(self) -> str:
        """The state struct's field holding the head between steps."""
        return naming.ring_head(self.slot)


@dataclass(frozen=True)
class InputRange:
    """The accepted range of one input (the step guard's ``p->in_min`` / ``p->in_max`` defaults).

    Attributes
    ----------
    name : str
        The input.
    lo, hi : str
        C literals of the defaults.
    text : str
        ``accepted lo .. hi unit: reason`` for the inputs struct.
    """

    name: str
    lo: str
    hi: str
    text: str


@dataclass(frozen=True)
class StepGuard:
    """What the step's guard needs (the ``smcgen guard`` parts of law.h.jinja / law.c.jinja).

    Attributes
    ----------
    ranges : tuple of InputRange
        Per input, its accepted range (:attr:`~smcgen.core.law.Law.input_ranges`); the step refuses an
        input that is not finite or out of its range.
    result_values : tuple of str
        Every output and every stored value of the next state, each once: the step commits nothing
        unless all are finite (the tree of :func:`smcgen.codegen.naming.finite_tree`).
    bits_type, exp_mask : str
        The unsigned integer type of the real's bit pattern and the C literal of its exponent field
        (:class:`~smcgen.codegen.c_printer.Precision`).
    """

    ranges: tuple[InputRange, ...]
    result_values: tuple[str, ...]
    bits_type: str = "uint64_t"
    exp_mask: str = "UINT64_C(0x7ff0000000000000)"


def _range_text(lo: float, hi: float, unit: str) -> str:
    def num(v):
        return "-inf" if v == -np.inf else "inf" if v == np.inf else f"{v:.10g}"
    return f"{num(lo)} .. {num(hi)} {unit if unit not in ('-', '') else ''}".rstrip()


def step_guard(law: Law, cfg: CConfig, result_values: list[str]) -> StepGuard:
    """The :class:`StepGuard` of ``law``: input ranges and the finite test of ``result_values``.

    Parameters
    ----------
    law : Law
        The law (its :attr:`~smcgen.core.law.Law.input_ranges`).
    cfg : CConfig
        The precision (literals, type).
    result_values : list of str
        The values of every output and every stored value of the next state (repeats are tested once).
    """
    ranges = []
    for s in law.inputs:
        if s.size != 1:
            raise SmcgenError(f"law {law.name}: input {s.name!r} has size {s.size}; generated C needs scalar inputs")
        lo, hi = law.input_ranges[s.name]
        ranges.append(InputRange(s.name, cfg.literal(lo), cfg.literal(hi),
                                 comment_safe(f"accepted {_range_text(lo, hi, s.unit)}: {law.input_range_reason(s.name)}")))
    return StepGuard(tuple(ranges), tuple(dict.fromkeys(result_values)), cfg.types.bits_type, cfg.types.exp_mask)


@dataclass(frozen=True)
class StepCode:
    """The body of ``<law>_step`` in sections (inputs, intermediate terms, outputs).

    Attributes
    ----------
    loads : tuple of str
        Inputs section: reads of values that are stored unchanged, comments on tagged inputs.
    terms : tuple of str
        Intermediate terms: the operations, with the equation tags as comments.
    n_terms : int
        Statements among :attr:`terms`.
    outputs : tuple of str
        ``out->name = value;``.
    output_values : tuple of str
        The value of each output in order (the non-finite test and the held outputs).
    state_update : tuple of str
        The stores into the state (the sample counters and the ring-buffer pushes follow).
    counters : tuple of str
        The sample-counter slots (:func:`is_counter`), advanced in integers after the stores.
    n_operations : int
        Arithmetic operations per step.
    comment_sites : tuple
        ``(comment, where)`` of every equation tag (see :attr:`PrintedFunction.comment_sites`).
    """

    loads: tuple[str, ...]
    terms: tuple[str, ...]
    n_terms: int
    outputs: tuple[str, ...]
    output_values: tuple[str, ...]
    state_update: tuple[str, ...]
    n_operations: int
    comment_sites: tuple[tuple[str, str], ...] = ()
    counters: tuple[str, ...] = ()


@dataclass(frozen=True)
class PreparedField:
    """One field of the prepared-parameter struct: a parameter-only value of the step.

    Attributes
    ----------
    name : str
        Field name (the tag's name when the value is tagged, else ``c<n>``).
    doc : str
        Its expression in the parameters (comment-safe, shortened).
    """

    name: str
    doc: str


@dataclass(frozen=True)
class PreparedCode:
    """``<law>_prepare``: the step's parameter-only values, computed once per parameter set.

    Attributes
    ----------
    fields : tuple of PreparedField
        The struct ``<law>_prepared_t`` (empty: the step has no parameter-only operation).
    lines : tuple of str
        The body: statements then the stores ``pp->field = value;``.
    n_operations : int
        Arithmetic operations of the body (taken out of the step).
    reads_params : bool
        The body reads ``p`` (else it is marked unused).
    """

    fields: tuple[PreparedField, ...]
    lines: tuple[str, ...]
    n_operations: int
    reads_params: bool


def _short(text: str, n: int = 110) -> str:
    t = comment_safe(text)
    return t if len(t) <= n else t[: n - 4] + " ..."


def prepared_code(law: Law, printed, cfg: CConfig) -> PreparedCode:
    """The :class:`PreparedCode` of a step printed with ``prepare`` (its hoisted values).

    The values are printed from their own CasADi expressions, operation for operation, so the step
    reads the bits it would have computed itself.

    Parameters
    ----------
    law : Law
        The law (its parameters and tags).
    printed : PrintedFunction
        The step printed with ``prepare=2`` (the parameter input).
    cfg : CConfig
        The precision.
    """
    if not printed.prepared:
        return PreparedCode((), (), 0, False)
    f = law.step_function
    g = ca.Function(f"{law.name}_prepare", [f.sx_in(2)], list(printed.prepared_exprs))
    p_refs = [naming.member(naming.PARAMS, n) for n in law.params.names]
    pre = print_function(g, [p_refs], [[naming.member(naming.PREPARED_PARAM, name)] for _, name in printed.prepared], cfg,
                         comments=law_comments(law))
    lines = tuple(pre.lines + pre.store_lines())
    named = ca.vertcat(*[ca.SX.sym(n) for n in law.params.names])  # the expressions in the parameters' names
    shown = ca.substitute(list(printed.prepared_exprs), [f.sx_in(2)], [named])
    fields = tuple(PreparedField(name, _short(str(e))) for (_, name), e in zip(printed.prepared, shown))
    return PreparedCode(fields, lines, pre.n_operations, any(f"{naming.PARAMS}->" in ln for ln in lines))


@dataclass(frozen=True)
class LawSpec:
    """Everything ``law.h.jinja`` and ``law.c.jinja`` print, for one law in one precision.

    Attributes
    ----------
    header : FileHeader
        The file comment.
    prefix : str
        C prefix of every symbol (``<prefix>_step``); :attr:`names` spells them.
    real : str
        ``double`` or ``float``.
    zero : str
        The literal 0 of that type.
    ts : str
        The sample time as a C literal.
    n_state, n_control : int
        Reals of the law memory, control outputs.
    params, inputs, outputs, slots : tuple
        Struct fields.
    rings : tuple of RingBuffer
        Slots laid out as ring buffers.
    index_type : str
        Type of the loop index of ``<prefix>_init``.
    defaults_are : str
        What ``<prefix>_params_default`` fills in (the paper's values or the law's defaults).
    step : StepCode
        The step body.
    guard : StepGuard
        The step's guard (input ranges, finite results).
    prepared : PreparedCode
        ``<prefix>_prepare`` and the struct ``<prefix>_prepared_t`` it fills.
    """

    header: FileHeader
    prefix: str
    real: str
    zero: str
    ts: str
    n_state: int
    n_control: int
    params: tuple[ParamField, ...]
    inputs: tuple[SignalField, ...]
    outputs: tuple[SignalField, ...]
    slots: tuple[SlotField, ...]
    rings: tuple[RingBuffer, ...]
    index_type: str
    defaults_are: str
    step: StepCode
    guard: StepGuard
    prepared: PreparedCode = PreparedCode((), (), 0, False)

    @property
    def names(self) -> LawNames:
        """Every identifier of the law's C API (:class:`~smcgen.codegen.naming.LawNames`)."""
        return LawNames(self.prefix)

    @property
    def macro(self) -> str:
        """Upper-case prefix of the macros (``<MACRO>_STATUS_OK``)."""
        return self.names.macro

    @property
    def include_guard(self) -> str:
        """The header's include guard."""
        return self.names.include_guard


@dataclass(frozen=True)
class PlantFunction:
    """One printed plant function (``step`` or ``output``) in sections.

    Attributes
    ----------
    loads, terms, stores : tuple of str
        Inputs, intermediate terms and output stores.
    n_operations : int
        Arithmetic operations.
    op_counts : dict
        Operations by name.
    """

    loads: tuple[str, ...]
    terms: tuple[str, ...]
    stores: tuple[str, ...]
    n_operations: int
    op_counts: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PlantSpec:
    """Everything ``plant.h.jinja`` and ``plant.c.jinja`` print.

    Attributes
    ----------
    header : FileHeader
        The file comment.
    prefix, real : str
        As in :class:`LawSpec`.
    nx, nu, nd, ny, ntheta : int
        Dimensions.
    ts : str
        Sample time (exact Python repr).
    n_sub : int
        RK4 sub-steps per sample.
    step, output : PlantFunction
        ``x_next = F(x, u, d, theta)`` and ``y = h(x, theta)``.
    file_prefix : str
        Base name of the files when it differs from :attr:`prefix` (``example_plant``), else empty.
    """

    header: FileHeader
    prefix: str
    real: str
    nx: int
    nu: int
    nd: int
    ny: int
    ntheta: int
    ts: str
    n_sub: int
    step: PlantFunction
    output: PlantFunction
    file_prefix: str = ""

    @property
    def names(self) -> PlantNames:
        """Every identifier and file name of the plant's C (:class:`~smcgen.codegen.naming.PlantNames`)."""
        return PlantNames(self.prefix, self.file_prefix)

    @property
    def macro(self) -> str:
        """Upper-case prefix of the macros (``<MACRO>_NX``)."""
        return self.names.macro

    @property
    def include_guard(self) -> str:
        """The header's include guard."""
        return self.names.include_guard


@dataclass(frozen=True)
class LoopSlot:
    """A law slot as the closed-loop driver copies it to and from the flat ``z`` of the reference.

    Attributes
    ----------
    name : str
        Slot name.
    size, offset : int
        Values and position in ``z``.
    ring : bool
        Stored as a ring buffer.
    counter : bool
        A ``uint32_t`` sample counter (:func:`is_counter`).
    """

    name: str
    size: int
    offset: int
    ring: bool
    counter: bool = False


@dataclass(frozen=True)
class LoopSpec:
    """Everything ``closed_loop.c.jinja`` prints: the law and the plant in one sampled-data loop.

    Attributes
    ----------
    header : FileHeader
        The file comment.
    law, plant : str
        C prefixes of the law and of the plant.
    nx, nu, ny, nd_stride : int
        Plant dimensions (``nd_stride`` >= 1: row length of the disturbance array).
    assign : tuple of (str, (str, int))
        ``(law input, (kind, index))``: where each law input comes from, exogenous column ``index``
        (``"exo"``) or plant output ``index`` (``"y"``).
    law_inputs, outputs, controls : tuple of str
        Law input and output names; the controls are the first ``n_control`` outputs.
    params : tuple of str
        The law's parameters in declaration order (the flat parameter array of the driver).
    slots : tuple of LoopSlot
        The law memory.
    n_state, n_out : int
        Reals of ``z`` and outputs of the law.
    noise : bool
        The exogenous rows carry ``ny`` measurement-noise columns after the law's exogenous inputs,
        added to ``y`` before the law reads it.
    exo_stride, noise_offset : int
        Row length of the exogenous array and first noise column.
    """

    header: FileHeader
    law: str
    plant: str
    nx: int
    nu: int
    ny: int
    nd_stride: int
    assign: tuple[tuple[str, tuple[str, int]], ...]
    law_inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    controls: tuple[str, ...]
    params: tuple[str, ...]
    slots: tuple[LoopSlot, ...]
    n_state: int
    n_out: int
    noise: bool = False
    exo_stride: int = 1
    noise_offset: int = 0

    @property
    def law_names(self) -> LawNames:
        """The identifiers of the law's C API."""
        return LawNames(self.law)

    @property
    def plant_names(self) -> PlantNames:
        """The identifiers of the plant's C."""
        return PlantNames(self.plant)


# --- option notes -------------------------------------------------------------------------------

def option_notes(law: Law) -> list[str]:
    """Header lines: the sample time and every structural option that applies, in C words.

    Parameters
    ----------
    law : Law
        The law (its :meth:`~smcgen.core.law.Law.option_descriptions`).

    Returns
    -------
    list of str
        Comment-safe lines.
    """
    lines = [f"Sample time Ts = {law.Ts!r} s."]
    rows = law.option_descriptions()
    if rows:
        lines.append("Structural options (fixed in this code):")
        lhs = [f"{name} = {value}" for name, value, _ in rows]
        w = max([len(x) for x in lhs if len(x) <= 28] + [0])
        lines += [comment_safe(f"  {x:<{w}}  {words}".rstrip()) for x, (_, _, words) in zip(lhs, rows)]
    return lines


PAPER_DEFAULTS_DOC = "the paper's parameter values"  # what law.h.jinja says <law>_params_default fills in


def _defaults_are(law: Law) -> str:
    paper = any(p.source == "paper" for p in law.params) and "not from paper" not in law.source.lower()
    return PAPER_DEFAULTS_DOC if paper else "the defaults: the law's parameter values"


def precision_notes(law: Law, precision: str) -> list[str]:
    """Header notes naming the files and symbols of a build (``--precision float`` adds ``_f32``).

    Parameters
    ----------
    law : Law
        The law.
    precision : {"double", "float"}
        Real type of the build.
    """
    if precision == "double":
        return []
    base, prefix = law_prefix(law, "double"), law_prefix(law, precision)
    return [f"Single-precision build (smcgen generate --precision float): files {prefix}.h / {prefix}.c, "
            f"every type, function and macro prefixed {prefix}_ / {prefix.upper()}_, so it links beside the double "
            f"build ({base}.h / {base}.c, prefix {base}_)."]


# --- builders -----------------------------------------------------------------------------------

def law_comments(law: Law) -> list[Comment]:
    """One :class:`~smcgen.codegen.c_printer.Comment` per scalar element of every tag of the law.

    A scalar tag ``s`` reads ``s: words (eq)`` and names its local ``s``; element ``i`` of a vector
    tag ``H`` reads ``H[i]: words (eq)`` (the words only at ``i = 0``) and names its local ``H_i``.

    Parameters
    ----------
    law : Law
        The law (its :attr:`~smcgen.core.law.Law.tags`).
    """
    out = []
    for t in law.tags:
        e = ca.densify(ca.vec(t.expr))
        n = e.numel()
        eq = f" ({t.eq})" if t.eq else ""
        for i in range(n):
            if n == 1:
                out.append(Comment(e[i], f"{t.name}: {t.doc}{eq}" if t.doc or eq else t.name, t.name))
            else:
                words = f": {t.doc}{eq}" if i == 0 and (t.doc or eq) else eq
                out.append(Comment(e[i], f"{t.name}[{i}]{words}", f"{t.name}_{i}"))
    return out


def _check_names(law: Law) -> None:
    """Refuse a parameter, slot or signal name that is no C identifier, and an output that is not scalar."""
    for n in list(law.params.names) + [s.name for s in law.slots] + [s.name for s in law.inputs] + [s.name for s in law.outputs]:
        if c_identifier(n) != n:  # defence in depth: Param, Signal and slots refuse such names already
            raise SmcgenError(f"law {law.name}: name {n!r} is not a C identifier; rename it, e.g. {c_identifier(n)!r}")
    for s in law.outputs:
        if s.size != 1:
            raise SmcgenError(f"law {law.name}: output {s.name!r} has size {s.size}; generated C needs scalar outputs")


def _state_refs(law: Law, ring_names: set[str], counters: set[str], cfg: CConfig):
    """How the step reads and writes the law memory: ``(z_refs, zn_refs, ring_at, arrays)``.

    ``z_refs`` / ``zn_refs``: per value of ``z`` / ``z_next``, its C read / lvalue (:data:`KEEP` for a
    ring push, None for a value a ring buffer or a counter does not store); ``ring_at``: ``(slot, size,
    offset in z)`` of each ring buffer; ``arrays``: the contiguous history windows the printer may loop over.
    """
    z_refs: list[str] = []
    zn_refs: list = []
    ring_at: list[tuple[str, int, int]] = []
    arrays: list[ArrayView] = []
    for s in law.slots:
        off = len(z_refs)
        window = naming.ring_locals(s.name)[1] if s.name in ring_names else None
        if s.size > 1:
            arrays.append(ArrayView(0, off, s.size, window or naming.member(naming.STATE, s.name)))
        if window:
            z_refs += [f"{window}[{i}]" for i in range(s.size)]
            zn_refs += [KEEP] + [None] * (s.size - 1)
            ring_at.append((s.name, s.size, off))
        elif s.name in counters:  # read as a real (exact below 2^24 in float), advanced in integers
            z_refs.append(f"(({cfg.real}){naming.member(naming.STATE, s.name)})")
            zn_refs.append(None)
        else:
            refs = ([naming.member(naming.STATE, s.name)] if s.size == 1
                    else [naming.member(naming.STATE, s.name, i) for i in range(s.size)])
            z_refs += refs
            zn_refs += refs
    return z_refs, zn_refs, ring_at, arrays


def _slot_fields(law: Law, ring_names: set[str], counters: set[str], cfg: CConfig) -> tuple[SlotField, ...]:
    """The fields of the C state struct, one per slot."""
    slots = []
    for s in law.slots:
        if isinstance(s.init, str):
            init = ""
        elif np.ndim(s.init) == 0:
            init = cfg.literal(float(s.init))
        else:
            raise SmcgenError(f"law {law.name}: array initial values are not supported by the C generator ({s.name})")
        ring = s.name in ring_names
        if s.name in counters:
            slots.append(SlotField(s.name, 1, comment_safe(f"{s.doc}: uint32_t, advanced by 1 per OK step up to "
                                                           f"UINT32_MAX = {COUNTER_MAX}, then held there ({COUNTER_MAX * law.Ts / 3600:.4g} h "
                                                           "at Ts); no wrap"), "0u", False, 1, _head_type(1), "uint32_t"))
            continue
        slots.append(SlotField(s.name, s.size, comment_safe(s.doc), init, ring, 2 * s.size if ring else s.size,
                               _head_type(s.size), cfg.real, s.init if isinstance(s.init, str) else ""))
    return tuple(slots)


def _law_header(law: Law, precision: str, notes, printed, prep: PreparedCode, ring_names: set[str]) -> FileHeader:
    """The file comment of a law's C: policy and precision notes, options, operation counts, ring buffers."""
    prepare = LawNames(law_prefix(law, precision)).prepare
    return FileHeader(
        "law", comment_safe(law.title), comment_safe(law.source), precision,
        tuple([comment_safe(n) for n in (notes or []) + precision_notes(law, precision)] + option_notes(law)
              + [f"{printed.n_operations} arithmetic operations per step"
                 + (f" ({prep.n_operations} more, on the parameters only, in {prepare})." if prep.fields else ".")]
              + ([f"Ring buffers (mirrored, no copying of the history): {', '.join(sorted(ring_names))}."] if ring_names else [])),
    )


def _param_fields(law: Law, values: Mapping[str, float], cfg: CConfig) -> tuple[ParamField, ...]:
    """The fields of the C parameter struct, with their defaults, conditions and origin."""
    return tuple(
        ParamField(p.name, comment_safe(p.doc), comment_safe(p.unit), comment_safe(p.eq), repr(values[p.name]),
                   cfg.literal(values[p.name]), comment_safe(" and ".join(f"{p.name} {c.text}" for c in p.conditions)),
                   "" if p.source in ("paper", "user") else comment_safe(p.source))
        for p in law.params
    )


def law_spec(law: Law, precision: str = "double", notes: list[str] | None = None,
             defaults: Mapping[str, float] | None = None, ring_buffers: bool = True, loops: bool = True,
             cse: bool = True, defaults_doc: str | None = None, prepare: bool = True):
    """The :class:`LawSpec` of ``law`` and the printer's result (for its figures).

    Parameters
    ----------
    law : Law
        The law.
    precision : {"double", "float"}
        Real type of the C.
    notes : list of str, optional
        Extra header lines (policy notes such as overridden defaults).
    defaults : mapping, optional
        Parameter defaults overriding the law's.
    ring_buffers : bool, optional
        Lay out shift-register slots as mirrored ring buffers (:func:`ring_slots`).
    loops : bool, optional
        Print multiply-accumulate chains over history slots as loops.
    cse : bool, optional
        Print repeated operations once.
    defaults_doc : str, optional
        What ``<prefix>_params_default`` fills in; default "the paper's parameter values" for a
        paper's law, "the defaults: the law's parameter values" otherwise.
    prepare : bool, optional
        Hoist the parameter-only operations of the step into ``<prefix>_prepare`` (prepared
        parameters in ``st->pre``, :func:`prepared_code`).

    Returns
    -------
    (LawSpec, PrintedFunction)
    """
    _check_names(law)
    prefix = law_prefix(law, precision)
    values = law.resolve(defaults)
    f = law.step_function
    ring_names = set(ring_slots(law)) if ring_buffers else set()
    counters = set(counter_slots(law))
    cfg = CConfig(precision, loops=loops, cse=cse, reserved=tuple(x for n in sorted(ring_names) for x in naming.ring_locals(n)))
    z_refs, zn_refs, ring_at, arrays = _state_refs(law, ring_names, counters, cfg)
    w_refs: list[str] = []
    for s in law.inputs:
        w_refs += ([naming.member(naming.INPUTS, s.name)] if s.size == 1
                   else [naming.member(naming.INPUTS, s.name, i) for i in range(s.size)])
    p_refs = [naming.member(naming.PARAMS, n) for n in law.params.names]
    out_refs = [naming.member(naming.OUTPUTS, s.name) for s in law.outputs]
    printed = print_function(f, [z_refs, w_refs, p_refs], [out_refs, zn_refs], cfg, arrays=arrays,
                             comments=law_comments(law), prepare=2 if prepare else None,
                             prepared_ref=naming.member(naming.STATE, naming.PREPARED_FIELD) + ".")
    prep = prepared_code(law, printed, cfg)
    text = "\n".join(printed.lines)
    rings = tuple(RingBuffer(name, n, _head_type(n), printed.unstored[1][off],
                             re.search(rf"\b{naming.ring_locals(name)[1]}\b", text) is not None)
                  for name, n, off in ring_at)
    slots = _slot_fields(law, ring_names, counters, cfg)
    step = StepCode(
        loads=tuple(printed.loads), terms=tuple(printed.body), n_terms=printed.n_statements,
        outputs=tuple(printed.store_lines([0])), output_values=tuple(printed.locals_of(0)),
        state_update=tuple(printed.store_lines([1])), n_operations=printed.n_operations,
        comment_sites=tuple(printed.comment_sites or ()), counters=tuple(sorted(counters)),
    )
    spec = LawSpec(
        header=_law_header(law, precision, notes, printed, prep, ring_names), prefix=prefix,
        real=cfg.real, zero=cfg.literal(0.0), ts=cfg.literal(law.Ts), n_state=law.nz, n_control=law.n_control,
        params=_param_fields(law, values, cfg),
        inputs=tuple(SignalField(s.name, comment_safe(s.doc), comment_safe(s.unit)) for s in law.inputs),
        outputs=tuple(SignalField(s.name, comment_safe(s.doc), comment_safe(s.unit)) for s in law.outputs),
        slots=slots, rings=rings,
        index_type="int" if max([sl.alloc for sl in slots] + [1]) <= 32767 else "long",
        defaults_are=comment_safe(defaults_doc) if defaults_doc is not None else _defaults_are(law), step=step,
        guard=step_guard(law, cfg, printed.locals_of(0) + printed.locals_of(1) + [r.value for r in rings]),
        prepared=prep,
    )
    return spec, printed


def plant_spec(plant: Plant, Ts: float, n_sub: int, precision: str = "double", file_prefix: str = "") -> PlantSpec:
    """The :class:`PlantSpec` of ``plant`` discretised at ``Ts`` with ``n_sub`` RK4 sub-steps.

    Parameters
    ----------
    plant : Plant
        The plant.
    Ts : float
        Sample time [s].
    n_sub : int
        RK4 sub-steps per sample.
    precision : {"double", "float"}
        Real type of the C.
    file_prefix : str, optional
        Base name of the files (default: the plant's C prefix, :func:`smcgen.codegen.naming.plant_prefix`).
    """
    cfg = CConfig(precision)
    prefix = naming.plant_prefix(plant.name, precision)
    PlantNames(prefix, file_prefix)  # refuses a file prefix that is no C identifier

    def refs(name, n):
        return [f"{name}[{i}]" for i in range(n)]

    ntheta = len(plant.params)
    step = print_function(plant.discretize(Ts, n_sub),
                          [refs("x", plant.nx), refs("u", plant.nu), refs("d", plant.nd), refs("theta", ntheta)],
                          [refs("x_next", plant.nx)], cfg)
    out = print_function(plant.h, [refs("x", plant.nx), refs("theta", ntheta)], [refs("y", plant.ny)], cfg)
    return PlantSpec(
        header=FileHeader("plant", comment_safe(plant.title), comment_safe(plant.source), precision,
                          (f"Ts = {Ts!r} s, {n_sub} RK4 sub-steps per sample.", f"{step.n_operations} arithmetic operations per sample.")),
        prefix=prefix, real=cfg.real,
        nx=plant.nx, nu=plant.nu, nd=plant.nd, ny=plant.ny, ntheta=ntheta, ts=repr(Ts), n_sub=n_sub,
        step=PlantFunction(tuple(step.loads), tuple(step.body), tuple(step.store_lines()), step.n_operations, step.op_counts),
        output=PlantFunction(tuple(out.loads), tuple(out.body), tuple(out.store_lines()), out.n_operations, out.op_counts),
        file_prefix=file_prefix if file_prefix != prefix else "",
    )


def loop_spec(law: Law, plant: Plant, exo_names: list[str], ring_buffers: bool = True, noise: bool = False) -> LoopSpec:
    """The :class:`LoopSpec` of the C driver running ``law`` on ``plant`` (law inputs from their sources).

    Parameters
    ----------
    law : Law
        The law.
    plant : Plant
        The plant.
    exo_names : list of str
        Law inputs fed from the exogenous signal array, in column order.
    ring_buffers : bool, optional
        Must match the :func:`law_spec` the driver is compiled with.
    noise : bool, optional
        The exogenous rows carry ``plant.ny`` measurement-noise columns after ``exo_names``.
    """
    rings = set(ring_slots(law)) if ring_buffers else set()
    slots, off = [], 0
    for s in law.slots:
        slots.append(LoopSlot(s.name, s.size, off, s.name in rings, is_counter(s)))
        off += s.size
    stride = max(len(exo_names) + (plant.ny if noise else 0), 1)
    assign = tuple((s.name, (kind, i)) for s, (kind, i) in zip(law.inputs, input_sources(law, plant, exo_names)))
    outs = tuple(s.name for s in law.outputs)
    return LoopSpec(
        header=FileHeader("closed loop", comment_safe(f"{law.title} + {plant.title}"), "simulation driver", "double"),
        law=law_prefix(law), plant=naming.plant_prefix(plant.name), nx=plant.nx, nu=plant.nu, ny=plant.ny,
        nd_stride=max(plant.nd, 1), assign=assign, law_inputs=tuple(s.name for s in law.inputs), outputs=outs,
        controls=outs[: law.n_control], params=tuple(law.params.names), slots=tuple(slots), n_state=law.nz,
        n_out=len(law.outputs),
        noise=noise, exo_stride=stride, noise_offset=len(exo_names),
    )


@dataclass(frozen=True)
class DriverPlant:
    """The double plant a test driver closes the loop with.

    Attributes
    ----------
    prefix : str
        C prefix of the plant.
    nx, nu, ny, nd_stride : int
        Dimensions (``nd_stride`` >= 1: row length of the disturbance array).
    assign : tuple of (str, int)
        Per law input, its source: ``("exo", column)`` or ``("y", plant output)``.
    exo_stride : int
        Row length of the exogenous array.
    """

    prefix: str
    nx: int
    nu: int
    ny: int
    nd_stride: int
    assign: tuple[tuple[str, int], ...]
    exo_stride: int = 1

    @property
    def names(self) -> PlantNames:
        """The identifiers of the plant's C."""
        return PlantNames(self.prefix)


@dataclass(frozen=True)
class DriverSlot:
    """A state slot as the fuzz harness fills it.

    Attributes
    ----------
    name : str
        Slot name.
    alloc : int
        Values allocated (a ring buffer twice its size).
    counter : bool
        A ``uint32_t`` sample counter (:func:`is_counter`), not a real.
    """

    name: str
    alloc: int
    counter: bool = False


@dataclass(frozen=True)
class DriverSpec:
    """Everything ``replay.c.jinja`` and ``fuzz.c.jinja`` print: a test driver around a law's C.

    Attributes
    ----------
    header : FileHeader
        The file comment.
    law : str
        C prefix of the law (:attr:`names` spells its identifiers).
    real : str
        Real type of the law's C.
    params, inputs, outputs : tuple of str
        Names of the law's parameters, inputs and outputs.
    n_control : int
        Control outputs (the first ones).
    plant : DriverPlant or None
        The closed loop's plant, when the driver runs one.
    n_calls : int
        Steps of one fuzz run.
    slots : tuple of DriverSlot
        The state struct's slots and the reals each allocates.
    memory : int
        The longest history of the law in samples (1 without one).
    burst_max : int
        Longest input burst of the fuzz run (``memory + 10``).
    """

    header: FileHeader
    law: str
    real: str
    params: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    n_control: int
    plant: DriverPlant | None = None
    n_calls: int = 0
    slots: tuple[DriverSlot, ...] = ()
    memory: int = 1
    burst_max: int = 11

    @property
    def names(self) -> LawNames:
        """Every identifier of the law's C API."""
        return LawNames(self.law)

    @property
    def macro(self) -> str:
        """Upper-case prefix of the law's macros."""
        return self.names.macro


def driver_spec(law: Law, precision: str, kind: str, title: str, plant: Plant | None = None,
                exo_names: list[str] | None = None, n_calls: int = 0) -> DriverSpec:
    """The :class:`DriverSpec` of a test driver (replay, two instances, closed loop, fuzz) of ``law``.

    Parameters
    ----------
    law : Law
        The law.
    precision : {"double", "float"}
        Real type of the law's C.
    kind : str
        What the file is (``"test driver"``).
    title : str
        Its title.
    plant : Plant, optional
        The closed loop's plant (double).
    exo_names : list of str, optional
        Law inputs fed from the exogenous signal array (with ``plant``).
    n_calls : int, optional
        Steps of one fuzz run.
    """
    prefix = law_prefix(law, precision)
    rings = set(ring_slots(law))
    memory = longest_memory(law)
    link = None
    if plant is not None:
        exo_names = list(exo_names or [])
        stride = max(len(exo_names), 1)
        assign = tuple(input_sources(law, plant, exo_names))
        link = DriverPlant(naming.plant_prefix(plant.name), plant.nx, plant.nu, plant.ny, max(plant.nd, 1), assign, stride)
    return DriverSpec(
        header=FileHeader(kind, comment_safe(title), "smcgen.cbuild.firmware", precision), law=prefix,
        real=precision, params=tuple(law.params.names), inputs=tuple(s.name for s in law.inputs),
        outputs=tuple(s.name for s in law.outputs), n_control=law.n_control, plant=link, n_calls=int(n_calls),
        slots=tuple(DriverSlot(s.name, 2 * s.size if s.name in rings else s.size, is_counter(s)) for s in law.slots),
        memory=memory,
        burst_max=memory + 10,
    )


def longest_memory(law: Law) -> int:
    """The longest history of ``law`` in samples (delay line, fractional window; 1 without one).

    Parameters
    ----------
    law : Law
        The law.
    """
    return max([s.size for s in law.slots if is_shift_register(s)] + [1])
