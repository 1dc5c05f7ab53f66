"""Discrete-time symbolic control laws.

A law is one symbolic step at sample time ``Ts``::

    (z_k, inputs_k, params) -> (outputs_k, z_{k+1})

``inputs`` are the measurements and references (named :class:`~smcgen.core.symbolic.Signal`), the
first ``n_control`` outputs are the control signals and the rest are diagnostics (sliding
variable, estimates, adaptive gains).  Every memory (TDE delays, integrators, fractional history,
adaptive gains, network weights) is an explicit named slot of ``z``, allocated by the reusable
blocks of :mod:`smcgen.laws.blocks` through a :class:`StepBuilder`.

Parameters are of two kinds:

* *tunable* parameters (gains) are scalars in a :class:`~smcgen.core.params.ParamSet`; they are inputs of
  the CasADi step function and fields of the generated C parameter struct;
* *structural* options (``Ts``, fractional orders, memory lengths, delays in samples, network sizes,
  variants) change the shape of the expression graph and are fixed when the law is constructed.

The CasADi function :attr:`Law.step_function` is the single definition: the Python reference
evaluates it, and the C generator prints exactly its operations.

Around that definition sits the step's guard, the same in the reference (:class:`LawInstance`)
and in the generated C: a NaN/Inf input (status 1) or an input outside its declared range
(status 3, :attr:`Law.input_ranges`) is rejected before anything is computed, and a step whose
outputs or next state are not all finite (status 2) commits nothing.  On any non-zero status the
state is unchanged and the outputs are the last ones a status-0 step produced.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Callable, Mapping, Sequence

import casadi as ca
import numpy as np

from smcgen.core.params import ParamSet, ParameterError, SmcgenError, UnknownNameError
from smcgen.core.symbolic import Signal, Vars, check_range, param_symbols, symbols
from smcgen.core.util import c_identifier
from smcgen.core.util import did_you_mean
from smcgen.core.mathview import derived_math
from smcgen.core import display

__all__ = ["Slot", "TAG_ROLES", "Tag", "option_text", "Option", "Evidence", "CheckResult", "StepBuilder",
           "BuiltStep", "Law", "LawInstance"]


@dataclass
class Slot:
    """One named memory slot of the controller state ``z``."""

    name: str
    size: int
    init: float | str | Sequence[float]  # number, array, or the name of a tunable parameter
    doc: str
    sym: ca.SX
    next: ca.SX | None = None


TAG_ROLES = (
    "error",  # a tracking error e, its derivative or integral
    "sliding_variable",  # s (a sliding surface evaluated at this sample)
    "surface_term",  # a part of the surface's dynamics (e.g. the bracket of a global surface)
    "estimate",  # an estimate of unknown dynamics (TDE, network output)
    "equivalent_control",  # the part of the control that cancels the known dynamics
    "switching",  # the switching / reaching part of the control
    "switching_function",  # sign(s), sat(s / Delta), ...
    "switching_gain",  # the gain multiplying the switching function
    "adaptive_gain",  # an adapted gain (its value this sample)
    "adaptation",  # the rate of an adapted quantity (its update / Ts)
    "control",  # the control before limits
    "fractional",  # the output of a fractional operator
    "integral",  # a running integral (its rate is the integrand)
    "anti_windup",  # nonzero while a state update is held because the control is limited (0 in the analysed region)
    "projection",  # nonzero while a learned quantity is clamped into its box (0 in the analysed region)
    "intermediate",  # any other named quantity
)


@dataclass(frozen=True)
class Tag:
    """A named intermediate quantity of a law's step (see :meth:`StepBuilder.tag`).

    Attributes
    ----------
    name : str
        Identifier (a C identifier), e.g. ``"s"``.
    expr : casadi.SX
        The quantity as an expression of the step's inputs ``(z, w, p)``.
    eq : str
        The equation it implements, e.g. ``"Eq. 30"`` or ``"docs/equations.md#s000-gfoftsm-surface"``.
    doc : str
        What it is, in words (``"sliding variable"``).
    role : str
        One of :data:`TAG_ROLES`: how the analysis of the law uses it.
    box : tuple or None
        For a ``projection`` tag: ``(quantity, lo, hi)``, the learned quantity (SX, before the
        clamp) and its declared box; the analysis proves the tag 0 whenever the quantity is inside
        (:func:`smcgen.core.analysis.role_evidence`).  None for every other tag.
    """

    name: str
    expr: ca.SX
    eq: str = ""
    doc: str = ""
    role: str = "intermediate"
    box: tuple | None = None


RELATIONS = ("<", "<=", ">", ">=")


def option_text(value: Any, none: str = "none") -> str:
    """A structural option's value in plain words: ``none``, ``yes``/``no``, numbers exact and short.

    Parameters
    ----------
    value : object
        The value: None, bool, number, string, tuple/list, numpy array (any shape) or mapping.
    none : str, optional
        How ``None`` reads (e.g. ``"off"``, ``"not limited"``).

    Returns
    -------
    str
        Arrays and sequences as ``[a, b, ...]`` (nested for 2-D), each number the shortest text that
        reads back to it (``1.0`` is ``1``); a mapping as ``key = value, ...``.
    """
    if value is None:
        return none
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return str(int(v)) if v.is_integer() and abs(v) < 1e16 else repr(v)
    if isinstance(value, np.ndarray):
        return option_text(value.tolist(), none)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(option_text(v, none) for v in value) + "]"
    if isinstance(value, dict):
        return ", ".join(f"{k} = {option_text(v, none)}" for k, v in value.items())
    return str(value)


@dataclass(frozen=True)
class Option:
    """Description of one structural option of a law: its words, when it applies, how it reads.

    A law lists them in :attr:`Law.option_docs`; the generated C header shows every option that
    applies (:meth:`Law.option_descriptions`).

    Parameters
    ----------
    name : str
        The option's key in :attr:`Law.options`.
    doc : str, optional
        What it is, with its unit and equation (``"Grunwald-Letnikov memory [samples]"``).
    applies : callable, optional
        ``applies(options) -> bool``: whether the option affects the law for these options (e.g.
        ``lambda o: o["fractional"] == "gl"``); default: always.
    none : str, optional
        How the value ``None`` reads (``"off"``, ``"not limited"``).
    render : callable, optional
        ``render(value) -> str``; default :func:`option_text`.
    """

    name: str
    doc: str = ""
    applies: Callable[[Mapping[str, Any]], bool] | None = None
    none: str = "none"
    render: Callable[[Any], str] | None = None

    def text(self, value: Any) -> str:
        """The value in words (:attr:`render` or :func:`option_text`).

        Parameters
        ----------
        value : object
            The option's value.
        """
        return self.render(value) if self.render is not None else option_text(value, self.none)


@dataclass
class Evidence:
    """Whether an assumed form holds for the implemented law (:mod:`smcgen.core.analysis` proves it).

    Attributes
    ----------
    what : str
        The assumed form, e.g. ``"alpha = (1/chi)(-G_hat + T1_ref_dot + (kappa/eta + g0_hat) sign(s) + B/eta)"``.
    applies : bool
        True when the implemented law has that form.
    how : str
        ``"symbolic"`` (the difference simplifies to 0 in SymPy), ``"sampled"`` (equal at ``points``
        random points of (state, inputs, parameters) within ``max_deviation`` relative) or
        ``"structural"`` (a property of the graph, e.g. linear with these constant coefficients).
    points : int
        Number of sampled points (0 when not sampled).
    max_deviation : float or None
        Largest relative deviation found (sampled and structural checks).
    differs : str
        When it does not apply: the term that differs.
    detail : str
        Anything else worth saying (the derived expression, where it holds).
    """

    what: str
    applies: bool
    how: str = "symbolic"
    points: int = 0
    max_deviation: float | None = None
    differs: str = ""
    detail: str = ""

    def text(self) -> str:
        """``yes (symbolic)``, ``yes (sampled: N points, max deviation x)`` or ``NO (which term differs)``."""
        if not self.applies:
            return f"NO ({self.differs or self.detail or 'the form differs'})"
        if self.how == "sampled":
            return f"yes (sampled: {self.points} points, max deviation {self.max_deviation:.3g})"
        if self.how == "structural" and self.max_deviation is not None:
            return f"yes (structural, max deviation {self.max_deviation:.3g})"
        return f"yes ({self.how})"

    def as_dict(self) -> dict:
        return {"what": self.what, "applies": bool(self.applies), "how": self.how, "points": self.points,
                "max_deviation": self.max_deviation, "differs": self.differs, "detail": self.detail}


ORIGINS = ("derived", "assumption", "paper")


@dataclass
class CheckResult:
    """Outcome of one stability / gain condition for the chosen parameters.

    :meth:`Law.conditions` returns a list of these; ``smcgen inspect``, ``smcgen generate`` (which
    refuses a failed required condition), the report and the pytest plugin read them.

    Parameters
    ----------
    name : str
        Identifier of the condition (unique within the law), e.g. ``"reaching"``.
    statement : str
        The condition as readable text, e.g. ``"G_tilde_max < kappa"``.
    eq : str
        The equation (or section) it comes from, e.g. ``"Eq. 55"``.
    passed : bool
        Whether it holds for the parameters and assumptions given.
    value, bound : float, optional
        The two sides of a numerical condition ``value <relation> bound`` (with ``lower``:
        ``lower < value < bound``).  ``value`` alone is an evaluated quantity (a time bound, say).
    detail, latex : str, optional
        Explanation shown under the condition; LaTeX of the statement (the report renders it).
    required : bool, default True
        ``False``: reported for information, does not block generation.
    relation : {"<", "<=", ">", ">="}, default "<"
        How ``value`` compares with ``bound`` when the condition holds.
    lower : float, optional
        The lower end of a two-sided condition ``lower < value < bound`` (``relation`` is then
        ``"<"`` or ``"<="`` and applies to both ends).
    origin : {"derived", "assumption", "paper"}, optional
        Where the condition comes from (:data:`ORIGINS`): derived from the law's step graph and the
        plant model, a stated assumption, or as printed in the paper (``eq``).
    origin_detail : str, optional
        What it is derived from, or which assumption / printed equation it is.
    assumed : dict, optional
        The assumed quantities the condition uses, by name, with their values.
    checked_along : str, optional
        Where the simulation measures those assumptions (e.g. a table of ``smcgen run``).
    evidence : list of Evidence, optional
        The forms of the implemented law the condition relies on; :attr:`applies` is True only
        when every one holds.
    paper : str, optional
        The paper's printed condition beside a derived one.
    paper_relation : str, optional
        How the derived condition relates to the printed one (``"equal"``, or the difference).

    Notes
    -----
    Margin convention (one for every relation): :attr:`margin` is the signed distance of ``value``
    from the nearest boundary of the condition, **positive when the condition holds**, negative
    when it fails, zero on the boundary: ``bound - value`` for ``<`` and ``<=``, ``value - bound``
    for ``>`` and ``>=``, ``min(value - lower, bound - value)`` for a two-sided condition.  So
    ``[PASS] G_tilde_max < kappa  value = 50, bound = 200, margin = 150`` and
    ``[PASS] kappa > G_tilde_max  value = 200, bound = 50, margin = 150`` say the same thing.

    The analysis fields are all optional, so a law may return the plain form.
    """

    name: str
    statement: str  # readable condition, e.g. "sigma_a,max < kappa/eta"
    eq: str
    passed: bool
    value: float | None = None  # left-hand side or the evaluated quantity
    bound: float | None = None  # right-hand side
    detail: str = ""
    latex: str = ""
    required: bool = True  # False: reported for information, does not block generation
    relation: str = "<"  # value <relation> bound when the condition holds
    lower: float | None = None  # two-sided: lower < value < bound
    origin: str = ""
    origin_detail: str = ""
    assumed: dict = field(default_factory=dict)
    checked_along: str = ""
    evidence: list = field(default_factory=list)
    paper: str = ""
    paper_relation: str = ""

    def __post_init__(self) -> None:
        if self.relation not in RELATIONS:
            raise SmcgenError(f"condition {self.name}: relation {self.relation!r} is not one of {', '.join(RELATIONS)}")
        if self.lower is not None and self.relation not in ("<", "<="):
            raise SmcgenError(f"condition {self.name}: a two-sided condition (lower given) needs relation '<' or '<='")

    @property
    def margin(self) -> float | None:
        """Signed distance to the condition's boundary, positive on a pass (see the class notes)."""
        if self.value is None or self.bound is None:
            return None
        v, b = float(self.value), float(self.bound)
        m = b - v if self.relation in ("<", "<=") else v - b
        if self.lower is not None:
            m = min(m, v - float(self.lower))
        return float(m)

    @property
    def applies(self) -> bool | None:
        """True when every form the condition relies on holds for the implemented law (None: not stated)."""
        if not self.evidence:
            return None
        return all(e.applies for e in self.evidence)

    def _repr_html_(self) -> str:
        """Notebook display: one table row (status, statement, equation, value, bound, margin, origin, applies)."""
        return display.condition_html(self)

    def _repr_markdown_(self) -> str:
        """Notebook display as Markdown."""
        return display.condition_markdown(self)

    def _repr_latex_(self) -> str | None:
        """The condition's LaTeX (None when it has none)."""
        return f"${self.latex}$" if self.latex else None

    def as_dict(self) -> dict:
        """The result as plain JSON-able data (with :attr:`margin`)."""
        return {
            "name": self.name,
            "statement": self.statement,
            "eq": self.eq,
            "passed": bool(self.passed),
            "value": self.value,
            "bound": self.bound,
            "lower": self.lower,
            "relation": self.relation,
            "margin": self.margin,
            "detail": self.detail,
            "latex": self.latex,
            "required": self.required,
            "origin": self.origin or None,
            "origin_detail": self.origin_detail,
            "assumed": dict(self.assumed),
            "checked_along": self.checked_along,
            "applies": self.applies,
            "evidence": [e.as_dict() for e in self.evidence],
            "paper": self.paper,
            "paper_relation": self.paper_relation,
        }


def _same_nodes(a: ca.SX, b: ca.SX) -> bool:
    """``a`` and ``b`` are the same symbolic elements (not merely equal values)."""
    if a.shape != b.shape:
        return False
    return all(a.nz[i].element_hash() == b.nz[i].element_hash() for i in range(a.nnz())) if a.sparsity() == b.sparsity() else False


class StepBuilder:
    """Collects the state slots, outputs, updates and tags while a law writes its step (:meth:`Law.define`).

    Parameters
    ----------
    law : Law
        The law being built.

    Attributes
    ----------
    Ts : float
        The law's sample time.
    inp : Vars
        The input signals by name (``b.inp.T1``).
    p : Vars
        The tunable parameters by name (``b.p.kappa``).
    slots : list of Slot
        The state slots allocated so far, in order.
    outputs : dict
        The outputs set so far.
    tags : list of Tag
        The tagged intermediates so far.

    Examples
    --------
    A law writes its step on the builder it is handed: a one-sample delay ``y_k = x_(k-1)``.

    >>> from smcgen.core import Law, Signal
    >>> class Delay(Law):
    ...     inputs, outputs = (Signal("x"),), (Signal("y"),)
    ...     def define(self, b):
    ...         prev = b.state("prev", doc="x of the previous sample")
    ...         b.update("prev", b.inp.x)
    ...         b.output("y", prev)
    >>> ref = Delay(Ts=0.1).instance()
    >>> [ref.step(x=v)["y"] for v in (3.0, 5.0, 7.0)]
    [0.0, 3.0, 5.0]
    """

    def __init__(self, law: "Law"):
        self.law = law
        self.Ts = law.Ts
        self.w_vec, self.inp = symbols("w", law.inputs)
        self.p_vec, self.p = param_symbols("p", law.params.names)
        self.slots: list[Slot] = []
        self.outputs: dict[str, ca.SX] = {}
        self.tags: list[Tag] = []
        self._shared: dict[str, object] = {}

    # state ---------------------------------------------------------------------------------
    def state(self, name: str, size: int = 1, init: float | str | Sequence[float] = 0.0, doc: str = "") -> ca.SX:
        """Allocate a state slot of ``z`` and return its symbols (the value at this sample).

        Every slot must get its next value through :meth:`update` exactly once.

        Parameters
        ----------
        name : str
            Slot name (a C identifier, unique in the law): a field of the generated C state struct.
        size : int, optional
            Number of reals.
        init : float, str or sequence of float, optional
            Initial value: a number, the name of a tunable parameter, or one value per element.
        doc : str, optional
            What the slot holds (comment of the C struct field).

        Returns
        -------
        casadi.SX
            ``size x 1`` symbols.

        Examples
        --------
        >>> from smcgen.core import Law, Signal, StepBuilder
        >>> class Filter(Law):
        ...     inputs, outputs = (Signal("x"),), (Signal("y"),)
        >>> b = StepBuilder(Filter(Ts=0.1))
        >>> hist = b.state("hist", size=3, init=[1.0, 2.0, 3.0], doc="the last three samples")
        >>> hist.shape, b.slots[0].init
        ((3, 1), [1.0, 2.0, 3.0])
        >>> b.state("hist")
        Traceback (most recent call last):
        ...
        smcgen.core.params.SmcgenError: law law: state slot 'hist' allocated twice
        """
        if c_identifier(name) != name:
            raise SmcgenError(f"law {self.law.name}: state slot name {name!r} is not a C identifier")
        if any(s.name == name for s in self.slots):
            raise SmcgenError(f"law {self.law.name}: state slot {name!r} allocated twice")
        if isinstance(init, str) and init not in self.law.params.names:
            raise SmcgenError(f"law {self.law.name}: slot {name!r} init names unknown parameter {init!r}")
        sym = ca.SX.sym(name, int(size))
        self.slots.append(Slot(name, int(size), init, doc, sym))
        return sym

    def update(self, name: str, value) -> None:
        """Set the next value ``z_(k+1)`` of the slot ``name`` (once per slot).

        Parameters
        ----------
        name : str
            A slot allocated by :meth:`state`.
        value : casadi.SX or float
            The next value, of the slot's size.

        Examples
        --------
        >>> from smcgen.core import Law, Signal, StepBuilder
        >>> class Count(Law):
        ...     inputs, outputs = (Signal("x"),), (Signal("n"),)
        >>> b = StepBuilder(Count(Ts=0.1))
        >>> n = b.state("n", doc="samples so far")
        >>> b.update("n", n + 1)
        >>> b.update("n", n + 2)
        Traceback (most recent call last):
        ...
        smcgen.core.params.SmcgenError: law law: state slot 'n' updated twice
        """
        for s in self.slots:
            if s.name == name:
                if s.next is not None:
                    raise SmcgenError(f"law {self.law.name}: state slot {name!r} updated twice")
                v = ca.SX(value) if not isinstance(value, ca.SX) else value
                v = ca.vertcat(v) if v.shape != (s.size, 1) else v
                if v.shape != (s.size, 1):
                    raise SmcgenError(f"law {self.law.name}: update of {name!r} has shape {v.shape}, slot is ({s.size}, 1)")
                s.next = v
                return
        raise SmcgenError(f"law {self.law.name}: update of unknown state slot {name!r}")

    def tag(self, name: str, value, eq: str = "", doc: str = "", role: str = "intermediate", box=None):
        """Name an intermediate quantity of the step and return it unchanged.

        The generated C shows ``/* name: doc (eq) */`` where the quantity is computed, and the
        law's analysis finds it by name and role (:attr:`Law.tags`).  Tagging changes no
        arithmetic.  Tagging the same quantity again under the same name refines the tag (the
        later non-empty words win; a law may so re-word a block's tag); the same name for another
        quantity is an error.

        Parameters
        ----------
        name : str
            A C identifier, unique within the law.
        value : casadi.SX or float
            The quantity (a scalar or a column).
        eq : str, optional
            The equation it implements.
        doc : str, optional
            What it is, in words.
        role : str, optional
            One of :data:`TAG_ROLES`.
        box : tuple, optional
            ``(quantity, lo, hi)`` of a ``projection`` tag: the learned quantity before the clamp
            (SX) and the box it is declared to stay in (:attr:`Tag.box`).

        Returns
        -------
        casadi.SX
            ``value`` itself.

        Examples
        --------
        >>> from smcgen.core import Law, Signal, StepBuilder
        >>> class Track(Law):
        ...     inputs, outputs = (Signal("y"), Signal("r")), (Signal("u"),)
        >>> b = StepBuilder(Track(Ts=0.1))
        >>> e = b.tag("e", b.inp.r - b.inp.y, eq="Eq. 1", doc="tracking error", role="error")
        >>> [(t.name, t.role, t.eq) for t in b.tags]
        [('e', 'error', 'Eq. 1')]
        >>> b.tag("e", 2 * e)
        Traceback (most recent call last):
        ...
        smcgen.core.params.SmcgenError: law law: tag 'e' defined twice (for two different quantities)
        """
        if c_identifier(name) != name:
            raise SmcgenError(f"law {self.law.name}: tag name {name!r} is not a C identifier")
        if role not in TAG_ROLES:
            raise SmcgenError(f"law {self.law.name}: tag {name!r} has role {role!r}; known roles: {', '.join(TAG_ROLES)}")
        v = value if isinstance(value, ca.SX) else ca.SX(value)
        for i, t in enumerate(self.tags):
            if t.name != name:
                continue
            if not _same_nodes(t.expr, v):
                raise SmcgenError(f"law {self.law.name}: tag {name!r} defined twice (for two different quantities)")
            # the same quantity tagged again (a law refining a block's tag): the later words win
            self.tags[i] = Tag(name, t.expr, eq or t.eq, doc or t.doc, role if role != "intermediate" else t.role,
                               box if box is not None else t.box)
            return value
        self.tags.append(Tag(name, v, eq, doc, role, box))
        return value

    def shared(self, key: str, factory):
        """Memory shared by the blocks of one law, created once: ``factory(b)`` at the first call.

        Blocks that need the same quantity (the sample counter of
        :func:`smcgen.laws.blocks.memory.sample_index`) ask for it by ``key``; the first call
        allocates its slots, later calls return the same value.

        Parameters
        ----------
        key : str
            Name of the shared quantity.
        factory : callable
            ``factory(b) -> value``, called once per law.

        Returns
        -------
        object
            What ``factory`` returned.
        """
        if key not in self._shared:
            self._shared[key] = factory(self)
        return self._shared[key]

    def output(self, name: str, value) -> None:
        """Set the output ``name`` (declared in :attr:`Law.outputs`) of this sample.

        Parameters
        ----------
        name : str
            An output signal's name.
        value : casadi.SX or float
            Its value (scalar).

        Examples
        --------
        >>> from smcgen.core import Law, Signal, StepBuilder
        >>> class Gain(Law):
        ...     inputs, outputs = (Signal("x"),), (Signal("u", "V", "control"),)
        >>> b = StepBuilder(Gain(Ts=0.1))
        >>> b.output("u", 3.0 * b.inp.x)
        >>> b.output("v", b.inp.x)
        Traceback (most recent call last):
        ...
        smcgen.core.params.SmcgenError: law law: output 'v' is not declared; declared outputs: u
        """
        if name in self.outputs:
            raise SmcgenError(f"law {self.law.name}: output {name!r} set twice")
        try:
            v = ca.SX(value) if not isinstance(value, ca.SX) else value
        except (TypeError, NotImplementedError, RuntimeError):
            raise SmcgenError(f"law {self.law.name}: output {name!r} = {value!r} is not a CasADi expression or a number") from None
        declared = [s.name for s in self.law.outputs]
        if name not in declared:
            raise SmcgenError(f"law {self.law.name}: output {name!r} is not declared{did_you_mean(name, declared)}; "
                              f"declared outputs: {', '.join(declared) or 'none'}")
        if v.shape != (1, 1):
            raise SmcgenError(f"law {self.law.name}: output {name!r} is declared of size 1 (a scalar Signal) but is set to an "
                              f"expression of size {v.shape[0]}x{v.shape[1]}; set it to one scalar (b.output({name!r}, value[0]))")
        self.outputs[name] = v


@dataclass(frozen=True, eq=False)
class BuiltStep:
    """A law's step as its :meth:`Law.define` wrote it: what :meth:`Law.built` returns.

    The analysis (:class:`smcgen.core.analysis.StepGraph`) and anything else that reads the step's
    graph take its symbols from here, so a function of ``(z, w, p)`` it builds has the same inputs
    as :attr:`function`.

    Attributes
    ----------
    slots : tuple of Slot
        The state slots, in order, each with its symbols ``sym`` and next value ``next``.
    tags : tuple of Tag
        The tagged intermediates, in order.
    outputs : dict
        Every output's expression (``casadi.SX``) by name.
    inp, p : Vars
        The input signals and the tunable parameters by name (the symbols the law wrote with).
    z, w_vec, p_vec : casadi.SX
        The stacked state, input and parameter vectors: the three inputs of :attr:`function`.
    function : casadi.Function
        ``(out, z_next) = step(z, w, p)`` (:attr:`Law.step_function`).
    """

    slots: tuple[Slot, ...]
    tags: tuple[Tag, ...]
    outputs: dict[str, ca.SX]
    inp: Vars
    p: Vars
    z: ca.SX
    w_vec: ca.SX
    p_vec: ca.SX
    function: ca.Function

    def function_of(self, exprs: Sequence, name: str = "f", out_names: Sequence[str] | None = None) -> ca.Function:
        """A CasADi function of ``(z, w, p)`` returning ``exprs`` stacked (each densified, as a column).

        Parameters
        ----------
        exprs : sequence of casadi.SX or float
            Expressions of the step's symbols (tags, outputs, slot updates).
        name : str, optional
            The function's name.
        out_names : sequence of str, optional
            Name of the one output (``["tags"]``); default CasADi's.

        Returns
        -------
        casadi.Function
            ``f(z, w, p) -> vertcat(exprs)`` (an empty column when ``exprs`` is empty).
        """
        cols = [ca.densify(ca.vec(e if isinstance(e, ca.SX) else ca.SX(e))) for e in exprs]
        out = ca.vertcat(*cols) if cols else ca.SX(0, 1)
        if out_names is None:
            return ca.Function(name, [self.z, self.w_vec, self.p_vec], [out])
        return ca.Function(name, [self.z, self.w_vec, self.p_vec], [out], ["z", "w", "p"], list(out_names))


class Law:
    """Base class of every control law (a file in ``laws/``).

    A law sets the class attributes below and writes :meth:`define`; optionally
    :meth:`default_options`, :meth:`validate_options`, :meth:`conditions` and :meth:`math`.

    The constructor's parameters are documented on ``__init__``.

    Attributes
    ----------
    name : str
        C identifier, also the generated file name.
    title : str
        The paper's name of the law.
    case : str
        Key of the case study the law belongs to.
    source : str
        Paper and equations.
    inputs, outputs : sequence of Signal
        Measurements/references and outputs; the first ``n_control`` outputs are control signals.
    params : ParamSet
        Tunable parameters (fields of the C parameter struct).
    assumptions : ParamSet
        Quantities only the stability conditions use.
    option_docs : sequence of Option
        Words and applies-when of the structural options (the generated C header).

    Examples
    --------
    A discrete PI law: one state slot (the integral), two tagged quantities, two outputs.

    >>> from smcgen.core import Law, Param, ParamSet, Signal, positive
    >>> class PI(Law):
    ...     name = "pi"
    ...     inputs = (Signal("y", "m", "measured position"), Signal("r", "m", "reference"))
    ...     outputs = (Signal("u", "N", "push"), Signal("e", "m", "tracking error"))
    ...     params = ParamSet([Param("kp", 2.0, conditions=(positive(),)), Param("ki", 10.0, conditions=(positive(),))])
    ...     def define(self, b):
    ...         e = b.tag("e", b.inp.r - b.inp.y, doc="tracking error", role="error")
    ...         i = b.state("i", doc="integral of e")
    ...         b.update("i", i + b.Ts * e)
    ...         b.output("u", b.tag("u", b.p.kp * e + b.p.ki * i, doc="control", role="control"))
    ...         b.output("e", e)
    >>> law = PI(Ts=0.01)
    >>> [s.name for s in law.slots], [t.name for t in law.tags]
    (['i'], ['e', 'u'])
    >>> ref = law.instance()
    >>> ref.step(y=0.0, r=1.0)
    {'u': 2.0, 'e': 1.0}
    >>> ref.step(y=0.0, r=1.0)
    {'u': 2.1, 'e': 1.0}

    A parameter value that breaks its condition is refused, naming the parameter:

    >>> law.instance({"kp": -1.0})
    Traceback (most recent call last):
    ...
    smcgen.core.params.ParameterError: law: parameter kp = -1.0 violates kp > 0 (definition)
    """

    name: str = "law"  # C identifier, also the generated file name
    title: str = "law"  # the paper's name
    case: str = ""  # key of the case study the law belongs to
    source: str = ""  # paper and equations
    inputs: Sequence[Signal] = ()
    outputs: Sequence[Signal] = ()  # the first n_control are control signals
    n_control: int = 1
    tracking_errors: Sequence[str] = ()  # outputs that are tracking errors (metrics, tuning); default "e" if present
    params: ParamSet = ParamSet()
    assumptions: ParamSet = ParamSet()  # quantities only the stability conditions use (bounds, constants)
    _range_overrides: dict = {}  # the option input_ranges (set by __init__)
    option_docs: Sequence[Option] = ()  # words and applies-when of the structural options (header of the C)
    plant = None  # the plant model the analysis reasons about (a Plant; a case study sets it when the law does not)

    def __init__(self, Ts: float, name: str | None = None, title: str | None = None, **options):
        """Build the law at sample time ``Ts`` with structural ``options``.

        Parameters
        ----------
        Ts : float
            Sample time in seconds (> 0).
        name : str, optional
            The law's name; the generated files and symbols are named after it, so anything that is
            not a C identifier character becomes ``_``.  Default: the class's :attr:`name`.  Lets several instances of one class live side by
            side (e.g. two gain sets) without a subclass each.
        title : str, optional
            Readable name for listings, reports and C comments; default: the class's :attr:`title`.
        **options
            Structural options (:meth:`default_options`); unknown names are refused.
        """
        if name is not None:
            self.name = c_identifier(str(name))
        if title is not None:
            self.title = str(title)
        if not (isinstance(Ts, (int, float)) and np.isfinite(Ts) and Ts > 0):
            raise ParameterError(f"{self.title}: Ts = {Ts!r} violates Ts > 0 (sample time)")
        self.Ts = float(Ts)
        self._range_overrides = self._check_range_overrides(options.pop("input_ranges", None))
        known = self.default_options()
        for k in options:
            if k not in known:
                raise UnknownNameError(
                    f"{self.title}: unknown option {k!r}{did_you_mean(k, known)}; known: {', '.join(known) or 'none'}"
                )
        self.options = {**known, **options}
        self.validate_options()

    def _check_range_overrides(self, ranges) -> dict[str, tuple[float, float]]:
        if ranges is None:
            return {}
        if not isinstance(ranges, Mapping):
            raise ParameterError(f"{self.title}: option input_ranges = {ranges!r} violates input_ranges = {{input: (lo, hi)}}")
        out = {}
        for k, v in ranges.items():
            try:
                out[str(k)] = check_range(f"{self.title}: option input_ranges[{k!r}]", v)
            except SmcgenError as exc:
                raise ParameterError(str(exc)) from None
        return out

    # to be written by a law ----------------------------------------------------------------
    @classmethod
    def default_options(cls) -> dict:
        """Structural options (fixed at construction) and their defaults."""
        return {}

    def validate_options(self) -> None:
        """Raise :class:`ParameterError` for a structural option that breaks a condition."""

    def option_descriptions(self) -> list[tuple[str, str, str]]:
        """``(name, value in words, description)`` of every structural option that applies.

        Options follow :meth:`default_options` order; an option without an :class:`Option` entry in
        :attr:`option_docs` is shown with its value only.
        """
        docs = {o.name: o for o in self.option_docs}
        rows = []
        for k, v in self.options.items():
            o = docs.get(k, Option(k))
            if o.applies is not None and not o.applies(self.options):
                continue
            rows.append((k, o.text(v), o.doc))
        return rows

    def define(self, b: StepBuilder) -> None:  # pragma: no cover
        """Write the step: allocate state with ``b.state``, set ``b.update`` and ``b.output``, tag with ``b.tag``.

        Parameters
        ----------
        b : StepBuilder
            The builder of this law's step.
        """
        raise NotImplementedError

    def conditions(self, values: Mapping[str, float], assumptions: Mapping[str, float] | None = None) -> list[CheckResult]:
        """Stability / gain conditions evaluated for ``values`` and the stated assumptions (default: none).

        Parameters
        ----------
        values : mapping
            Every parameter of the law (:meth:`resolve` gives the defaults).
        assumptions : mapping, optional
            Overrides of :attr:`assumptions` (``smcgen inspect --set``, parameter files).

        Returns
        -------
        list of CheckResult
            One per condition; a failed ``required`` one makes ``smcgen generate`` refuse the law.
            ``value`` and ``bound`` are the two sides of ``value <relation> bound`` and the margin
            is positive on a pass for every relation (see :class:`CheckResult`).
        """
        analysis = self.analysis()
        return analysis.conditions(values, assumptions) if analysis is not None else []

    def analysis(self):
        """The law's derived stability analysis (a :class:`smcgen.core.analysis.Analysis`), or None.

        A law with an analysis returns it here; :meth:`conditions` then evaluates it.  The analysis
        reads the law's step graph (:attr:`tags`, state updates, outputs) and :attr:`plant`.
        """
        return None

    def math(self) -> list:
        """Readable equations for ``smcgen inspect`` and the report (optional).

        A list of ``(name, expression, reference)``: ``expression`` is a SymPy expression or relation
        (e.g. ``sympy.Eq(u_eq, ...)``) or a LaTeX string; ``reference`` the paper's equation.  A law
        lists its equivalent and switching parts, its surface and its Lyapunov function.  Default: the
        step's outputs read off the CasADi graph (:func:`smcgen.core.mathview.derived_math`), when small.
        """
        return derived_math(self)

    # derived -------------------------------------------------------------------------------
    def built(self) -> "BuiltStep":
        """The law's step as :meth:`define` wrote it (built once, on the first call).

        Returns
        -------
        BuiltStep
            The state slots, tags, outputs, the symbols of ``(z, w, p)`` and the step function.

        Raises
        ------
        SmcgenError
            A slot that :meth:`define` never updated, or declared outputs it did not set.

        Examples
        --------
        >>> from smcgen.core import Law, Param, ParamSet, Signal
        >>> class Leaky(Law):
        ...     inputs, outputs = (Signal("x"),), (Signal("y"),)
        ...     params = ParamSet([Param("a", 0.5)])
        ...     def define(self, b):
        ...         m = b.state("m", doc="filtered x")
        ...         y = b.tag("y", b.p.a * m + (1 - b.p.a) * b.inp.x, doc="filtered x")
        ...         b.update("m", y)
        ...         b.output("y", y)
        >>> law = Leaky(Ts=0.1)
        >>> step = law.built()
        >>> step is law.built(), step.function is law.step_function
        (True, True)
        >>> [s.name for s in step.slots], list(step.outputs), step.z.shape, step.w_vec.shape, step.p_vec.shape
        (['m'], ['y'], (1, 1), (1, 1), (1, 1))
        >>> f = step.function_of([law.tag("y").expr], "y_of")
        >>> print(f(2.0, 4.0, 0.5))
        3
        """
        return self._built_step

    @cached_property
    def _built_step(self) -> "BuiltStep":
        b = StepBuilder(self)
        self.define(b)
        missing = [s.name for s in b.slots if s.next is None]
        if missing:
            raise SmcgenError(f"law {self.name}: state slots never updated: {missing}")
        names = [s.name for s in self.outputs]
        if sorted(names) != sorted(b.outputs):
            raise SmcgenError(f"law {self.name}: outputs declared {names} but defined {list(b.outputs)}")
        z = ca.vertcat(*[s.sym for s in b.slots]) if b.slots else ca.SX(0, 1)
        zn = ca.vertcat(*[s.next for s in b.slots]) if b.slots else ca.SX(0, 1)
        y = ca.densify(ca.vertcat(*[b.outputs[n] for n in names]))
        zn = ca.densify(zn)
        f = ca.Function(self.name + "_step", [z, b.w_vec, b.p_vec], [y, zn], ["z", "w", "p"], ["out", "z_next"])
        return BuiltStep(tuple(b.slots), tuple(b.tags), dict(b.outputs), b.inp, b.p, z, b.w_vec, b.p_vec, f)

    @property
    def step_function(self) -> ca.Function:
        """``(out, z_next) = step(z, w, p)``: the single definition of the law."""
        return self.built().function

    @property
    def slots(self) -> list[Slot]:
        """The state slots of ``z`` in order (name, size, initial value, documentation)."""
        return list(self.built().slots)

    @property
    def tags(self) -> list[Tag]:
        """The named intermediate quantities of the step (:meth:`StepBuilder.tag`), in order."""
        return list(self.built().tags)

    def tag(self, name: str) -> Tag:
        """The tag called ``name``; a clear error naming the known tags otherwise.

        Parameters
        ----------
        name : str
            A tag name (:attr:`tags`).
        """
        for t in self.tags:
            if t.name == name:
                return t
        raise SmcgenError(f"law {self.name}: no tag {name!r}{did_you_mean(name, [t.name for t in self.tags])}; "
                          f"tags: {', '.join(t.name for t in self.tags) or 'none'}")

    @cached_property
    def tag_function(self) -> ca.Function:
        """``tags = f(z, w, p)``: every tagged quantity (densified, stacked in tag order)."""
        return self.built().function_of([t.expr for t in self.built().tags], self.name + "_tags", ["tags"])

    @property
    def error_signals(self) -> tuple[str, ...]:
        """The outputs that are tracking errors: :attr:`tracking_errors`, else the output ``e`` if any."""
        names = [s.name for s in self.outputs]
        if self.tracking_errors:
            for n in self.tracking_errors:
                if n not in names:
                    raise SmcgenError(f"law {self.name}: tracking error {n!r} is not an output ({', '.join(names)})")
            return tuple(self.tracking_errors)
        return ("e",) if "e" in names else ()

    @property
    def input_ranges(self) -> dict[str, tuple[float, float]]:
        """The accepted range ``(lo, hi)`` of every input, by name.

        The law's option ``input_ranges={name: (lo, hi)}`` (accepted by every law) overrides the
        input signal's declared :attr:`~smcgen.core.symbolic.Signal.range`; an input with neither
        accepts every finite value.  The generated C carries them as the defaults of the parameter
        struct fields ``in_min`` / ``in_max`` (settable per instance), the reference as
        :class:`LawInstance` ``input_ranges``.
        """
        names = [s.name for s in self.inputs]
        for k in self._range_overrides:
            if k not in names:
                raise UnknownNameError(f"{self.title}: option input_ranges names unknown input {k!r}"
                                       f"{did_you_mean(k, names)}; inputs: {', '.join(names)}")
        return {s.name: self._range_overrides.get(s.name, s.range if s.range is not None else (-np.inf, np.inf))
                for s in self.inputs}

    def input_range_reason(self, name: str) -> str:
        """Where the range of input ``name`` comes from (for the generated header).

        Parameters
        ----------
        name : str
            An input's name.
        """
        if name in self._range_overrides:
            return "set by the law's option input_ranges"
        sig = next(s for s in self.inputs if s.name == name)
        if sig.range is None:
            return "no declared range: every finite value is accepted"
        return sig.range_reason

    def input_bounds(self, ranges: Mapping[str, tuple[float, float]] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` over the flat input vector (declaration order), from :attr:`input_ranges`
        updated with ``ranges``.

        Parameters
        ----------
        ranges : mapping, optional
            ``{input: (lo, hi)}`` overriding the accepted ranges.
        """
        rng = dict(self.input_ranges)
        for k, v in (ranges or {}).items():
            if k not in rng:
                raise UnknownNameError(f"{self.title}: input range for unknown input {k!r}{did_you_mean(k, list(rng))}; "
                                     f"inputs: {', '.join(rng)}")
            rng[k] = check_range(f"{self.title}: input range of {k!r}", v)
        lo = np.concatenate([np.full(s.size, rng[s.name][0]) for s in self.inputs]) if self.inputs else np.zeros(0)
        hi = np.concatenate([np.full(s.size, rng[s.name][1]) for s in self.inputs]) if self.inputs else np.zeros(0)
        return lo, hi

    @property
    def nz(self) -> int:
        """Reals in the state ``z``."""
        return sum(s.size for s in self.slots)

    @property
    def nw(self) -> int:
        """Reals in the input vector ``w``."""
        return sum(s.size for s in self.inputs)

    @property
    def nout(self) -> int:
        """Number of outputs."""
        return sum(s.size for s in self.outputs)

    def resolve(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Parameter values: the defaults with ``overrides``, every value checked (one-line error otherwise).

        Parameters
        ----------
        overrides : mapping, optional
            ``{name: value}``.
        """
        return self.params.resolve(self.title, overrides)

    def pvec(self, values: Mapping[str, float]) -> np.ndarray:
        """The parameter vector ``p`` of the step function for ``values``.

        Parameters
        ----------
        values : mapping
            ``{name: value}`` of every tunable parameter.
        """
        return np.array(self.params.vector(values), dtype=float)

    def initial_state(self, values: Mapping[str, float]) -> np.ndarray:
        """The initial ``z`` (slot inits; a slot initialised by a parameter takes its value).

        Parameters
        ----------
        values : mapping
            ``{name: value}`` of every tunable parameter.
        """
        z = []
        for s in self.slots:
            if isinstance(s.init, str):
                z.extend([float(values[s.init])] * s.size)
            elif np.ndim(s.init) == 0:
                z.extend([float(s.init)] * s.size)
            else:
                arr = np.asarray(s.init, dtype=float).ravel()
                if arr.size != s.size:
                    raise SmcgenError(f"law {self.name}: init of {s.name!r} has {arr.size} values, slot has {s.size}")
                z.extend(arr.tolist())
        return np.array(z, dtype=float)

    def instance(self, overrides: Mapping[str, float] | None = None,
                 input_ranges: Mapping[str, tuple[float, float]] | None = None) -> "LawInstance":
        """A :class:`LawInstance` (the Python reference with its own state) with resolved parameters.

        Parameters
        ----------
        overrides : mapping, optional
            Parameter values overriding the defaults.
        input_ranges : mapping, optional
            Per-instance accepted input ranges ``{name: (lo, hi)}``.
        """
        return LawInstance(self, self.resolve(overrides), input_ranges)

    def _repr_html_(self) -> str:
        """Notebook display: options, signals, parameters with provenance, equations, conditions (origin, applies)."""
        return display.law_html(self)

    def _repr_markdown_(self) -> str:
        """Notebook display as Markdown (equations in LaTeX)."""
        return display.law_markdown(self)

    def describe(self) -> dict:
        """The law's identity, options, signals and state slots as plain data."""
        return {
            "name": self.name,
            "title": self.title,
            "case": self.case,
            "source": self.source,
            "Ts": self.Ts,
            "options": {k: v for k, v in self.options.items()},
            "inputs": [s.__dict__ for s in self.inputs],
            "input_ranges": {k: [b if np.isfinite(b) else None for b in v] for k, v in self.input_ranges.items()},
            "outputs": [s.__dict__ for s in self.outputs],
            "state_slots": [{"name": s.name, "size": s.size, "doc": s.doc} for s in self.slots],
            "n_instructions": self.step_function.n_instructions(),
        }


class LawInstance:
    """A law with resolved parameters and its own state: the Python reference, one step at a time.

    :meth:`step` mirrors the generated C ``<law>_step`` exactly, including its guard: a NaN/Inf
    input (status 1), an input outside its range (status 3, ``input_ranges`` updates the law's
    :attr:`Law.input_ranges` for this instance) or a NaN/Inf output or next state (status 2) leaves
    the state unchanged and returns the last outputs of a status-0 step (zero before the first);
    :attr:`status` holds the code of the last step.
    """

    STATUS_OK = 0
    STATUS_NONFINITE_INPUT = 1
    STATUS_NONFINITE_RESULT = 2
    STATUS_INPUT_OUT_OF_RANGE = 3

    def __init__(self, law: Law, values: Mapping[str, float],
                 input_ranges: Mapping[str, tuple[float, float]] | None = None):
        self.law = law
        self.values = dict(values)
        self.p = law.pvec(values)
        self.in_min, self.in_max = law.input_bounds(input_ranges)
        self.reset()

    def reset(self) -> None:
        self.z = self.law.initial_state(self.values)
        self.held = np.zeros(self.law.nout)
        self.status = self.STATUS_OK

    def _outputs(self, out) -> dict[str, float]:
        return {s.name: float(v) for s, v in zip(self.law.outputs, out)}

    def step(self, **inputs: float) -> dict[str, float]:
        names = [s.name for s in self.law.inputs]
        unknown = set(inputs) - set(names)
        if unknown or set(names) - set(inputs):
            raise SmcgenError(f"{self.law.title}: step needs inputs {names}, got {sorted(inputs)}")
        w = np.concatenate([np.ravel(inputs[n]) for n in names]).astype(float)
        return self.step_vector(w)

    def step_vector(self, w) -> dict[str, float]:
        """One step on the input vector ``w`` (inputs in declaration order)."""
        w = np.asarray(w, dtype=float).ravel()
        if not np.all(np.isfinite(w)):
            self.status = self.STATUS_NONFINITE_INPUT
            return self._outputs(self.held)
        if np.any(w < self.in_min) or np.any(w > self.in_max):
            self.status = self.STATUS_INPUT_OUT_OF_RANGE
            return self._outputs(self.held)
        out, zn = self.law.step_function(self.z, w, self.p)
        out = np.array(out, dtype=float).ravel()
        zn = np.array(zn, dtype=float).ravel()
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(zn))):
            self.status = self.STATUS_NONFINITE_RESULT
            return self._outputs(self.held)
        self.z = zn
        self.held = out.copy()
        self.status = self.STATUS_OK
        return self._outputs(out)
