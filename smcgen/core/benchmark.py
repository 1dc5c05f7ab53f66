"""What a case study brings to ``smcgen bench``: its paper's figures and its performance goals.

A case study declares one :class:`CaseBenchmark` as its ``benchmark`` attribute; ``smcgen bench``
reads the declarations of the registered case studies and names no law or paper of its own.  Every
law is named by its key (``LawEntry.key``) or, with ``None``, is the case's proposed law.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from smcgen.core.params import SmcgenError

__all__ = ["CaseBenchmark", "LawEdit", "OperatorGoal", "RatioGoal", "SOELaw", "StepTimeFigure"]


def _text(owner: str, name: str, value) -> None:
    if not isinstance(value, str):
        raise SmcgenError(f"{owner}: {name} = {value!r} violates {name} a string")


def _positive(owner: str, name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise SmcgenError(f"{owner}: {name} = {value!r} violates {name} > 0")


def _law(owner: str, name: str, value) -> None:
    if value is not None and (not isinstance(value, str) or not value):
        raise SmcgenError(f"{owner}: {name} = {value!r} violates {name} a law key or None (the proposed law)")


def _laws(owner: str, name: str, value) -> None:
    if isinstance(value, str) or not isinstance(value, tuple) or not all(isinstance(k, str) and k for k in value):
        raise SmcgenError(f"{owner}: {name} = {value!r} violates {name} a tuple of law keys")


@dataclass(frozen=True)
class StepTimeFigure:
    """A computation time per control step that the case's paper reports for one of its laws.

    The bench sets the generated step of that law against it, in the sentence
    ``"<where> reports <quantity> of <ms> ms per control step <conditions>; ..."``.

    Attributes
    ----------
    seconds : float
        The reported time per control step [s].
    where : str
        Where the paper reports it, e.g. ``"Ref. 4, p. 12"``.
    quantity : str
        What the paper calls it, e.g. ``"an average computation time"``.
    conditions : str
        On what and how it was measured, as the paper says.
    law : str or None
        The law it is reported for (None: the case's proposed law).

    Examples
    --------
    >>> StepTimeFigure(2e-3, "Ref. 4, p. 12", "a mean time", "on a 1 GHz PC").seconds
    0.002
    """

    seconds: float
    where: str
    quantity: str = "a computation time"
    conditions: str = ""
    law: str | None = None

    def __post_init__(self) -> None:
        _positive("StepTimeFigure", "seconds", self.seconds)
        for name in ("where", "quantity", "conditions"):
            _text("StepTimeFigure", name, getattr(self, name))
        _law("StepTimeFigure", "law", self.law)


@dataclass(frozen=True)
class RatioGoal:
    """A goal: the generated double step of every law of ``laws`` takes at most ``ratio`` times the
    step of CasADi's own C of the same symbolic function.

    Attributes
    ----------
    title : str
        How the goal names the laws, e.g. ``"PID laws"``.
    laws : tuple of str
        The law keys.
    ratio : float
        The largest smcgen / CasADi time ratio that meets the goal.

    Examples
    --------
    >>> RatioGoal("PI laws", ("motor_pi",), 1.0).ratio
    1.0
    """

    title: str
    laws: tuple[str, ...]
    ratio: float

    def __post_init__(self) -> None:
        _text("RatioGoal", "title", self.title)
        _laws("RatioGoal", "laws", self.laws)
        _positive("RatioGoal", "ratio", self.ratio)


@dataclass(frozen=True)
class OperatorGoal:
    """A goal on a law run with the SOE-GL operator of infinite memory instead of its default GL:
    at most ``max_ns`` per step with at most ``max_state_bytes`` of fractional-operator state.

    Attributes
    ----------
    title : str
        How the goal names the law, e.g. ``"the proposed law"``.
    max_ns : float
        The largest double step time [ns] that meets the goal.
    max_state_bytes : int
        The largest operator state [bytes] that meets the goal.
    law : str or None
        The law (None: the case's proposed law); it must be one of the case's :class:`SOELaw`.

    Examples
    --------
    >>> OperatorGoal("the proposed law", 60.0, 1024).max_state_bytes
    1024
    """

    title: str
    max_ns: float
    max_state_bytes: int
    law: str | None = None

    def __post_init__(self) -> None:
        _text("OperatorGoal", "title", self.title)
        _positive("OperatorGoal", "max_ns", self.max_ns)
        _positive("OperatorGoal", "max_state_bytes", self.max_state_bytes)
        _law("OperatorGoal", "law", self.law)


@dataclass(frozen=True)
class SOELaw:
    """A law the bench also times with the SOE-GL operator instead of its default GL.

    Attributes
    ----------
    orders : callable
        ``orders(law) -> tuple of float``: the orders of the law's fractional operators, from its
        options (the SOE fits are made for them); with one order the operator's own state is
        measured too.
    law : str or None
        The law key (None: the case's proposed law).

    Examples
    --------
    >>> SOELaw(lambda law: (0.5,)).law is None
    True
    """

    orders: Callable[..., tuple[float, ...]]
    law: str | None = None

    def __post_init__(self) -> None:
        if not callable(self.orders):
            raise SmcgenError(f"SOELaw: orders = {self.orders!r} violates orders a function law -> tuple of orders")
        _law("SOELaw", "law", self.law)


@dataclass(frozen=True)
class LawEdit:
    """The edit of ``smcgen bench --sections run``'s third run: one parameter default of one law
    changed in its source file (in a fresh clone), so that only that law's sections are computed again.

    The text ``Param("<param>", <before>, `` must occur exactly once in ``path``; it becomes
    ``Param("<param>", <after>, ``.

    Attributes
    ----------
    law : str
        The law key.
    path : str
        The law's source file, relative to the repository root.
    param : str
        The parameter.
    before, after : str
        Its default value as written in the file, before and after the edit.

    Examples
    --------
    >>> LawEdit("motor_pi", "laws/motor/pi.py", "K_p", "1.0", "1.1").old
    'Param("K_p", 1.0, '
    """

    law: str
    path: str
    param: str
    before: str
    after: str

    def __post_init__(self) -> None:
        for name in ("law", "path", "param", "before", "after"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v:
                raise SmcgenError(f"LawEdit: {name} = {v!r} violates {name} a non-empty string")
        if self.before == self.after:
            raise SmcgenError(f"LawEdit: after = {self.after!r} violates after != before (an edit changes the value)")

    @property
    def old(self) -> str:
        """The text replaced in ``path``."""
        return f'Param("{self.param}", {self.before}, '

    @property
    def new(self) -> str:
        """The text it is replaced by."""
        return f'Param("{self.param}", {self.after}, '


@dataclass(frozen=True)
class CaseBenchmark:
    """Everything a case study brings to ``smcgen bench`` beside its laws.

    Attributes
    ----------
    paper : str
        How the results name the case's paper in a sentence, e.g. ``"Ref. 4"`` (empty: not named).
    step_time : StepTimeFigure or None
        The computation time per step the paper reports (None: it reports none).
    soe_laws : tuple of SOELaw
        Laws also timed with the SOE-GL operator.
    ratio_goals : tuple of RatioGoal
        Goals on the ratio to CasADi's C.
    operator_goals : tuple of OperatorGoal
        Goals on a law with the SOE-GL operator.
    float_goals : tuple of str
        Laws whose float step should take no longer than their double step.
    law_edit : LawEdit or None
        The edit of the bench's ``smcgen run`` timing with one law changed (the first case that
        declares one is used).

    Examples
    --------
    >>> CaseBenchmark(paper="Ref. 4", float_goals=("motor_pi",)).step_time is None
    True
    """

    paper: str = ""
    step_time: StepTimeFigure | None = None
    soe_laws: tuple[SOELaw, ...] = ()
    ratio_goals: tuple[RatioGoal, ...] = ()
    operator_goals: tuple[OperatorGoal, ...] = ()
    float_goals: tuple[str, ...] = ()
    law_edit: LawEdit | None = None

    def __post_init__(self) -> None:
        _text("CaseBenchmark", "paper", self.paper)
        for name, cls in (("step_time", StepTimeFigure), ("law_edit", LawEdit)):
            v = getattr(self, name)
            if v is not None and not isinstance(v, cls):
                raise SmcgenError(f"CaseBenchmark: {name} = {v!r} violates {name} a {cls.__name__} or None")
        for name, cls in (("soe_laws", SOELaw), ("ratio_goals", RatioGoal), ("operator_goals", OperatorGoal)):
            v = getattr(self, name)
            if not isinstance(v, tuple) or not all(isinstance(x, cls) for x in v):
                raise SmcgenError(f"CaseBenchmark: {name} = {v!r} violates {name} a tuple of {cls.__name__}")
        _laws("CaseBenchmark", "float_goals", self.float_goals)
