"""How the generated C spells its identifiers: the one owner of every name the emitter writes.

A law's C API is ``<prefix>_step``, ``<prefix>_prepare``, ``<prefix>_params_t``, ... and macros
``<PREFIX>_STATUS_OK``, ``<PREFIX>_TS``, ... (:class:`LawNames`); a plant's is ``<prefix>_step`` and
``<prefix>_output`` (:class:`PlantNames`).  Inside a step the generator adds identifiers of its own
(the guard's ``finite_bits_`` / ``finite_res_`` / ``held_outputs_``, the ring-buffer locals
``<slot>_h`` / ``<slot>_r`` / ``<slot>_w``, the temporaries ``t<n>`` and the loop names): they are
spelled here too, and :data:`STEP_IDENTIFIERS` with :func:`is_generator_name` say which names a
local the printer names after a tag must never take (:data:`smcgen.codegen.c_printer.RESERVED`).

The printer (:mod:`smcgen.codegen.c_printer`), the spec builders (:mod:`smcgen.codegen.spec`) and
the templates (the ``names`` global of :func:`smcgen.codegen.generate.environment`, and the
``names`` of each spec object) read every identifier from this module, so no template and no
spec object builds one by string concatenation of its own.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from smcgen.core.util import C_KEYWORDS, c_identifier

__all__ = ["ExampleNames", "FINITE_BITS", "INPUTS", "OUTPUTS", "PARAMS", "STATE", "FINITE_RESULT", "FLOAT_SUFFIX", "HELD_OUTPUTS", "HELD_FIELD", "LawNames", "NO_PREPARED",
           "PREPARED_FIELD", "PREPARED_PARAM", "PlantNames", "STATUSES", "STEP_IDENTIFIERS", "TEMPORARY_PREFIX",
           "Names", "finite_group", "finite_tree", "is_generator_name", "is_temporary", "law_prefix", "loop_accumulator",
           "loop_names", "loop_pointer", "member", "plant_prefix", "prepared_field", "ring_head", "ring_locals", "temporary"]

FLOAT_SUFFIX = "_f32"
"""Appended to the prefix of a single-precision build, so it links beside the double one."""

FINITE_BITS = "finite_bits_"
"""The step's static function: 1 when a real is finite, read on its bit pattern."""

FINITE_RESULT = "finite_res_"
"""The step's local: 1 when every output and every stored value of the next state is finite."""

HELD_OUTPUTS = "held_outputs_"
"""The step's static function returning the outputs of the last OK step."""

HELD_FIELD = "held"
"""The state struct's array of the outputs of the last OK step."""

PREPARED_FIELD = "pre"
"""The state struct's prepared parameters (``st->pre``)."""

PREPARED_PARAM = "pp"
"""The prepare function's output parameter (``pp->field``)."""

NO_PREPARED = "none_"
"""The one field of an empty prepared-parameter struct (C99 has no empty struct)."""

TEMPORARY_PREFIX = "t"
"""Default prefix of the printer's temporaries (``t0``, ``t1``, ...)."""

STATUSES = ("OK", "NONFINITE_INPUT", "NONFINITE_RESULT", "INPUT_OUT_OF_RANGE")
"""The step's status codes, in their enum order (``<PREFIX>_STATUS_<code>``)."""

STATE, PARAMS, INPUTS, OUTPUTS = "st", "p", "in", "out"
"""The pointer parameters of the law's functions: state, parameters, inputs, outputs."""

STEP_IDENTIFIERS = frozenset({
    # the parameters of the law's functions and of the finite test
    STATE, PARAMS, INPUTS, OUTPUTS, PREPARED_PARAM, "i", "b",
    # the parameters of the plant's functions
    "x", "u", "d", "theta", "x_next", "y",
    # the guard
    FINITE_BITS, FINITE_RESULT, HELD_OUTPUTS,
})
"""Identifiers the generated functions declare around the printed statements (never a named local)."""


def _checked(prefix: str, what: str) -> str:
    if not isinstance(prefix, str) or c_identifier(prefix) != prefix or prefix in C_KEYWORDS:
        raise ValueError(f"{what} = {prefix!r} violates {what} is a C identifier that is no keyword "
                         f"(e.g. {c_identifier(prefix)!r})")
    return prefix


def law_prefix(name: str, precision: str = "double") -> str:
    """The C prefix of a law named ``name``: ``<name>`` or, for ``"float"``, ``<name>_f32``.

    Parameters
    ----------
    name : str
        The law's name (made a C identifier).
    precision : {"double", "float"}
        Real type of the build.
    """
    base = c_identifier(name)
    return base if precision == "double" else base + FLOAT_SUFFIX


def plant_prefix(name: str, precision: str = "double") -> str:
    """The C prefix of a plant named ``name``: ``<name>_plant`` or ``<name>_plant_f32``.

    Parameters
    ----------
    name : str
        The plant's name (made a C identifier).
    precision : {"double", "float"}
        Real type of the build.
    """
    base = c_identifier(name) + "_plant"
    return base if precision == "double" else base + FLOAT_SUFFIX


@dataclass(frozen=True)
class _PrefixNames:
    """What a law's and a plant's C share: macros, include guard and file names, from the prefix."""

    prefix: str

    def _file_base(self) -> str:
        return self.prefix

    @property
    def macro(self) -> str:
        """Upper-case prefix of the macros (``<MACRO>_TS``, ``<MACRO>_NX``)."""
        return self.prefix.upper()

    def macro_name(self, what: str) -> str:
        """``<MACRO>_<what>``: a macro.

        Parameters
        ----------
        what : str
            The part after the prefix (``"TS"``, ``"NX"``).
        """
        return f"{self.macro}_{_checked(what, 'what')}"

    @property
    def include_guard(self) -> str:
        """The header's include guard."""
        return f"SMCGEN_{self.macro}_H"

    @property
    def header(self) -> str:
        """The header file's name."""
        return f"{self._file_base()}.h"

    @property
    def source(self) -> str:
        """The source file's name."""
        return f"{self._file_base()}.c"


@dataclass(frozen=True)
class LawNames(_PrefixNames):
    """Every identifier of one law's C API, from its prefix.

    Parameters
    ----------
    prefix : str
        The prefix (:func:`law_prefix`); a C identifier that is no keyword, else ``ValueError``.
    """

    def __post_init__(self) -> None:
        _checked(self.prefix, "prefix")

    def symbol(self, what: str) -> str:
        """``<prefix>_<what>``: a function or type of the law.

        Parameters
        ----------
        what : str
            The part after the prefix (``"step"``, ``"params_t"``).
        """
        return f"{self.prefix}_{_checked(what, 'what')}"

    def status(self, code: str) -> str:
        """``<MACRO>_STATUS_<code>`` for a code of :data:`STATUSES`.

        Parameters
        ----------
        code : str
            ``"OK"``, ``"NONFINITE_INPUT"``, ``"NONFINITE_RESULT"`` or ``"INPUT_OUT_OF_RANGE"``.
        """
        if code not in STATUSES:
            raise ValueError(f"code = {code!r} violates code in {STATUSES}")
        return f"{self.macro}_STATUS_{code}"

    step = property(lambda self: self.symbol("step"), doc="The step function.")
    prepare = property(lambda self: self.symbol("prepare"), doc="The function computing the prepared parameters.")
    init = property(lambda self: self.symbol("init"), doc="The function resetting the law memory.")
    params_default = property(lambda self: self.symbol("params_default"), doc="The function filling the defaults.")
    params_t = property(lambda self: self.symbol("params_t"), doc="The parameter struct.")
    state_t = property(lambda self: self.symbol("state_t"), doc="The law-memory struct.")
    inputs_t = property(lambda self: self.symbol("inputs_t"), doc="The inputs struct.")
    outputs_t = property(lambda self: self.symbol("outputs_t"), doc="The outputs struct.")
    prepared_t = property(lambda self: self.symbol("prepared_t"), doc="The prepared-parameter struct.")
    status_t = property(lambda self: self.symbol("status_t"), doc="The status enum.")
    inputs_layout_check = property(lambda self: self.symbol("inputs_layout_check"),
                                   doc="The typedef checking that the inputs struct has no padding.")
    status_ok = property(lambda self: self.status("OK"), doc="The status of a step that updated the state.")
    status_nonfinite_input = property(lambda self: self.status("NONFINITE_INPUT"), doc="An input was NaN or Inf.")
    status_nonfinite_result = property(lambda self: self.status("NONFINITE_RESULT"), doc="A result was NaN or Inf.")
    status_input_out_of_range = property(lambda self: self.status("INPUT_OUT_OF_RANGE"),
                                         doc="An input was outside its accepted range.")


@dataclass(frozen=True)
class PlantNames(_PrefixNames):
    """Every identifier of one plant's C, from its prefix.

    Parameters
    ----------
    prefix : str
        The prefix of its functions and macros (:func:`plant_prefix`); a C identifier, else ``ValueError``.
    file_prefix : str, optional
        The base name of its files (default ``prefix``), e.g. ``example_plant`` for a stand-alone example.
    """

    file_prefix: str = ""

    def __post_init__(self) -> None:
        _checked(self.prefix, "prefix")
        if self.file_prefix:
            _checked(self.file_prefix, "file_prefix")

    def _file_base(self) -> str:
        return self.file_prefix or self.prefix

    step = property(lambda self: f"{self.prefix}_step", doc="One sample of the discretised plant.")
    output = property(lambda self: f"{self.prefix}_output", doc="The measured outputs.")


@dataclass(frozen=True)
class ExampleNames:
    """The identifiers a stand-alone example gives one law's run and reference figures.

    Parameters
    ----------
    prefix : str
        The law's C prefix; a C identifier, else ``ValueError``.
    """

    prefix: str

    def __post_init__(self) -> None:
        _checked(self.prefix, "prefix")

    run = property(lambda self: f"run_{self.prefix}", doc="The function running the law's closed loop.")
    ref = property(lambda self: f"ex_ref_{self.prefix}", doc="The reference figures per output.")
    tol = property(lambda self: f"ex_tol_{self.prefix}", doc="Their relative tolerances.")
    ref_x_final = property(lambda self: f"ex_ref_{self.prefix}_x_final", doc="The reference's final plant state.")
    tol_x_final = property(lambda self: f"ex_tol_{self.prefix}_x_final", doc="Its relative tolerances.")
    samples_ok = property(lambda self: f"EX_REF_{self.prefix.upper()}_SAMPLES_OK",
                          doc="The reference's samples before the first non-OK step.")


def member(pointer: str, field: str, index: int | None = None) -> str:
    """``pointer->field`` or ``pointer->field[index]``: how a step reads a struct field.

    Parameters
    ----------
    pointer : str
        The pointer parameter (:data:`STATE`, :data:`PARAMS`, :data:`INPUTS`, :data:`OUTPUTS`).
    field : str
        The field (a C identifier, else ``ValueError``).
    index : int, optional
        The element of an array field.
    """
    _checked(field, "field")
    return f"{pointer}->{field}" + ("" if index is None else f"[{int(index)}]")


def ring_locals(slot: str) -> tuple[str, str, str]:
    """The step's locals of a ring-buffer slot: its head at entry, its window pointer, its write index.

    Parameters
    ----------
    slot : str
        The slot's name.
    """
    _checked(slot, "slot")
    return f"{slot}_h", f"{slot}_r", f"{slot}_w"


def ring_head(slot: str) -> str:
    """The state struct's field holding a ring-buffer slot's head index.

    Parameters
    ----------
    slot : str
        The slot's name.
    """
    return f"{_checked(slot, 'slot')}_head"


def finite_group(level: int, index: int) -> str:
    """The local of one group of the finite test's tree (``finite_<level>_<index>_``).

    Parameters
    ----------
    level, index : int
        Level of the tree (0: the groups of values) and the group's place in it.
    """
    return f"finite_{int(level)}_{int(index)}_"


def finite_tree(values, width: int = 4) -> list[tuple[str, tuple[str, ...]]]:
    """``[(local, terms)]``: the finite test of ``values`` as a tree of ``width``-term groups, root last.

    The leaves are ``finite_bits_(value)`` (``1`` without values); each group is the ``&`` of at most
    ``width`` terms, so no dependency chain is longer than ``width``; the root is :data:`FINITE_RESULT`.

    Parameters
    ----------
    values : sequence of str
        The C values tested, each once.
    width : int, optional
        Terms per group.
    """
    if width < 2:
        raise ValueError(f"width = {width!r} violates width >= 2")
    terms = [f"{FINITE_BITS}({x})" for x in values] or ["1"]
    out: list[tuple[str, tuple[str, ...]]] = []
    level = 0
    while len(terms) > width:
        groups = [terms[i:i + width] for i in range(0, len(terms), width)]
        terms = []
        for j, g in enumerate(groups):
            name = finite_group(level, j)
            out.append((name, tuple(g)))
            terms.append(name)
        level += 1
    out.append((FINITE_RESULT, tuple(terms)))
    return out


def temporary(prefix: str, n: int) -> str:
    """The printer's ``n``-th temporary (``t<n>``).

    Parameters
    ----------
    prefix : str
        The temporaries' prefix (:attr:`~smcgen.codegen.c_printer.CConfig.prefix`).
    n : int
        Its number.
    """
    return f"{prefix}{int(n)}"


def loop_names(prefix: str, n: int) -> tuple[str, str]:
    """The index and the constant table of the printer's ``n``-th loop (``ti<n>``, ``tw<n>``).

    Parameters
    ----------
    prefix : str
        The temporaries' prefix.
    n : int
        The loop's number.
    """
    return f"{prefix}i{int(n)}", f"{prefix}w{int(n)}"


def loop_pointer(prefix: str, n: int, q: int | None = None) -> str:
    """The window pointer of the ``q``-th fused group of loop ``n`` (``tx<n>`` or ``tx<n>_<q>``).

    Parameters
    ----------
    prefix : str
        The temporaries' prefix.
    n : int
        The loop's number.
    q : int, optional
        The group within a fused loop (None: the loop has one group).
    """
    return f"{prefix}x{int(n)}" + ("" if q is None else f"_{int(q)}")


def loop_accumulator(prefix: str, n: int, q: int) -> str:
    """The accumulator of the ``q``-th chain of loop ``n`` (``ta<n>_<q>``).

    Parameters
    ----------
    prefix : str
        The temporaries' prefix.
    n, q : int
        The loop's number and the chain's.
    """
    return f"{prefix}a{int(n)}_{int(q)}"


def is_temporary(prefix: str, name: str) -> bool:
    """Whether ``name`` has the pattern of a temporary or a loop name of :func:`temporary` / :func:`loop_names`.

    Parameters
    ----------
    prefix : str
        The temporaries' prefix.
    name : str
        A candidate identifier.
    """
    return re.fullmatch(rf"{re.escape(prefix)}[a-z]?\d+(_\d+)?", name) is not None


def prepared_field(i: int) -> str:
    """The field of the ``i``-th prepared value that has no tag's name (``c<i>``).

    Parameters
    ----------
    i : int
        Its place among the prepared values.
    """
    return f"c{int(i)}"


def is_generator_name(name: str) -> bool:
    """Whether ``name`` is one the generator declares in a step: :data:`STEP_IDENTIFIERS`, or ends in ``_``.

    Every identifier the generator adds of its own (:data:`FINITE_RESULT`, :func:`finite_group`,
    :data:`HELD_OUTPUTS`, ...) ends in an underscore, a form no local named after a tag takes.

    Parameters
    ----------
    name : str
        A candidate identifier.
    """
    return name in STEP_IDENTIFIERS or name.endswith("_")


class Names:
    """The ``names`` global of the C templates: this module's spellings, callable from Jinja.

    ``names.law(prefix).step``, ``names.plant(prefix).output``, ``names.finite_tree(values)``,
    ``names.FINITE_BITS``, ...
    """

    FINITE_BITS = FINITE_BITS
    FINITE_RESULT = FINITE_RESULT
    HELD_OUTPUTS = HELD_OUTPUTS
    HELD_FIELD = HELD_FIELD
    PREPARED_FIELD = PREPARED_FIELD
    NO_PREPARED = NO_PREPARED

    @staticmethod
    def law(prefix: str) -> LawNames:
        """The :class:`LawNames` of ``prefix``.

        Parameters
        ----------
        prefix : str
            A law's C prefix.
        """
        return LawNames(prefix)

    @staticmethod
    def plant(prefix: str, file_prefix: str = "") -> PlantNames:
        """The :class:`PlantNames` of ``prefix``.

        Parameters
        ----------
        prefix : str
            A plant's C prefix.
        file_prefix : str, optional
            The base name of its files.
        """
        return PlantNames(prefix, file_prefix)

    @staticmethod
    def example(prefix: str) -> ExampleNames:
        """The :class:`ExampleNames` of a law's ``prefix``.

        Parameters
        ----------
        prefix : str
            A law's C prefix.
        """
        return ExampleNames(prefix)

    ring_locals = staticmethod(ring_locals)
    ring_head = staticmethod(ring_head)
    finite_tree = staticmethod(finite_tree)
