"""Named parameters with units, defaults, documented conditions and equation references.

Every law and plant declares its parameters as :class:`Param` objects collected in a
:class:`ParamSet`.  Checking a set of values either returns the validated values or raises
:class:`ParameterError` with one line that names the parameter, its value, the condition it
breaks and the equation the condition comes from, e.g.::

    TDE-ANNGFOFTSMC-MFIPIDC: parameter eta = -0.02 violates eta > 0 (Eq. 30)
"""
from __future__ import annotations

import functools
import math
from dataclasses import KW_ONLY, dataclass, field, replace
from typing import Callable, Mapping
from smcgen.core.util import c_identifier
from smcgen.core.util import did_you_mean, warn_deprecated

__all__ = ["SmcgenError", "ParameterError", "UnknownNameError", "Condition", "positive", "nonnegative", "negative",
           "nonzero", "in_range", "positive_integer", "odd_positive_integer", "Param", "Relation", "ParamSet"]


class SmcgenError(Exception):
    """Base class of every error smcgen reports to a user (one clear line)."""

    exit_code = 2


class ParameterError(SmcgenError, ValueError):
    """A parameter value breaks a documented condition."""

    exit_code = 3


class UnknownNameError(ParameterError):
    """A name that is not one of the known ones (a parameter, assumption, option or input of a law).

    Every unknown name is a usage/input error, exit code 2, wherever it is given (``--set``,
    ``--params``, a model file's ``gains=``, a law's options); a known name with a value that breaks
    its condition is a :class:`ParameterError` (exit code 3).  A subclass of
    :class:`ParameterError`, so code that catches that keeps catching unknown names.
    """

    exit_code = 2


@dataclass(frozen=True)
class Condition:
    """A predicate on one value with a readable form, e.g. ``"> 0"``.

    Parameters
    ----------
    text : str
        The condition as it follows the parameter's name in an error (``"> 0"``).
    test : callable
        ``test(value) -> bool``.
    """

    text: str
    test: Callable[[float], bool]

    def __call__(self, v: float) -> bool:
        return bool(self.test(v))


def positive() -> Condition:
    """``value > 0``."""
    return Condition("> 0", lambda v: v > 0)


def nonnegative() -> Condition:
    """``value >= 0``."""
    return Condition(">= 0", lambda v: v >= 0)


def negative() -> Condition:
    """``value < 0``."""
    return Condition("< 0", lambda v: v < 0)


def nonzero() -> Condition:
    """``value != 0``."""
    return Condition("!= 0", lambda v: v != 0)


def in_range(lo: float, hi: float, lo_open: bool = True, hi_open: bool = True) -> Condition:
    """``lo < value < hi`` (each end open or closed).

    Parameters
    ----------
    lo, hi : float
        The ends.
    lo_open, hi_open : bool, optional
        Exclude the end (default) or include it.
    """
    a = "<" if lo_open else "<="
    b = "<" if hi_open else "<="
    return Condition(
        f"in {lo} {a} . {b} {hi}".replace(" . ", " x "),
        lambda v: (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi),
    )


def positive_integer() -> Condition:
    """A positive integer value (stored as a float)."""
    return Condition("positive integer", lambda v: v > 0 and float(v).is_integer())


def odd_positive_integer() -> Condition:
    """A positive odd integer value (stored as a float)."""
    return Condition("positive odd integer", lambda v: v > 0 and float(v).is_integer() and int(v) % 2 == 1)


@dataclass(frozen=True)
class Param:
    """One scalar parameter: ``Param(name, default, unit=..., doc=..., symbol=..., eq=..., conditions=...)``.

    Every field after ``default`` is keyword-only.

    Parameters
    ----------
    name : str
        Identifier in code and field of the generated C parameter struct (a C identifier).
    default : float
        Default value (the paper's, unless ``source`` says otherwise).
    unit : str, optional
        Unit, e.g. ``"K/s"``.
    doc : str, optional
        What it is, in words.
    symbol : str, optional
        The paper's symbol.
    eq : str, optional
        The equation (or table) the parameter and its conditions come from.
    conditions : tuple of Condition, optional
        Conditions every value must satisfy (e.g. ``(positive(),)``).
    source : str, optional
        ``"paper"``, ``"not from paper"`` (a value smcgen supplies), ``"user"``, ...
    tunable : bool, optional
        False for a value that describes the plant rather than a design choice (e.g. a nominal
        model's mass in a model-based law): ``smcgen tune`` leaves it out unless ``--tune`` names it.
    """

    name: str
    default: float
    _: KW_ONLY
    unit: str = "-"
    doc: str = ""
    symbol: str = ""
    eq: str = ""
    conditions: tuple[Condition, ...] = ()
    source: str = "paper"  # "paper" or "not from paper" (a value smcgen supplies)
    tunable: bool = True  # False: a plant description (nominal model), not a gain

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or c_identifier(self.name) != self.name:
            raise ParameterError(
                f"parameter name {self.name!r} is not a C identifier (it names a field of the generated C struct); "
                f"rename it, e.g. {c_identifier(str(self.name))!r}"
            )

    def check(self, value: float, owner: str) -> float:
        """``value`` as a float, or a one-line error naming parameter, value, condition and equation.

        Parameters
        ----------
        value : float
            The value to check (finite, every condition).
        owner : str
            Who asks (a law's title), the start of the error.
        """
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{owner}: parameter {self.name} = {value!r} is not a number ({self.eq or 'definition'})"
            ) from None
        if not math.isfinite(v):
            raise ParameterError(
                f"{owner}: parameter {self.name} = {v!r} violates {self.name} finite ({self.eq or 'definition'})"
            )
        for c in self.conditions:
            if not c(v):
                raise ParameterError(
                    f"{owner}: parameter {self.name} = {v!r} violates {self.name} {c.text} ({self.eq or 'definition'})"
                )
        return v


_PARAM_INIT = Param.__init__
_PARAM_POSITIONAL = ("unit", "doc", "symbol", "eq", "conditions", "source", "tunable")  # the previous release's order


def _param_init(self, name, default, *args, **kwargs):
    """``Param(name, default, unit=..., ...)``; the previous release's positional fields still work, with a warning."""
    if args:
        if len(args) > len(_PARAM_POSITIONAL):
            raise TypeError(f"Param() takes at most {2 + len(_PARAM_POSITIONAL)} arguments ({2 + len(args)} given)")
        names = _PARAM_POSITIONAL[:len(args)]
        warn_deprecated(f"Param({name!r}, {default!r}, {', '.join(repr(a) for a in args)}) with fields after the default "
                        "given by position", f"Param({name!r}, {default!r}, {', '.join(f'{n}=...' for n in names)}) (keywords)")
        for n, v in zip(names, args):
            if n in kwargs:
                raise TypeError(f"Param() got multiple values for argument {n!r}")
            kwargs[n] = v
    _PARAM_INIT(self, name, default, **kwargs)


Param.__init__ = functools.update_wrapper(_param_init, _PARAM_INIT)  # the signature shown stays the keyword one


@dataclass(frozen=True)
class Relation:
    """A condition that ties several parameters, e.g. ``p > q > 0`` (Eq. 30).

    Parameters
    ----------
    text : str
        The condition in words.
    names : tuple of str
        The parameters it ties, in the order ``test`` takes them.
    test : callable
        ``test(*values) -> bool``.
    eq : str, optional
        The equation it comes from.
    """

    text: str
    names: tuple[str, ...]
    test: Callable[..., bool]
    eq: str = ""


@dataclass
class ParamSet:
    """An ordered set of parameters with cross-parameter relations.

    Parameters
    ----------
    params : list of Param
        The parameters, in the order of the step function's parameter vector.
    relations : list of Relation, optional
        Conditions tying several parameters.
    """

    params: list[Param] = field(default_factory=list)
    relations: list[Relation] = field(default_factory=list)

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"duplicate parameter names {sorted(dup)}")

    @property
    def names(self) -> list[str]:
        """The parameter names in order."""
        return [p.name for p in self.params]

    def __iter__(self):
        return iter(self.params)

    def __len__(self) -> int:
        return len(self.params)

    def __getitem__(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def defaults(self) -> dict[str, float]:
        """``{name: default}``."""
        return {p.name: float(p.default) for p in self.params}

    def resolve(self, owner: str, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Defaults updated by ``overrides``, every value checked; unknown names are refused.

        Parameters
        ----------
        owner : str
            Who asks (a law's title), the start of an error.
        overrides : mapping, optional
            ``{name: value}``.
        """
        values = self.defaults()
        for k, v in (overrides or {}).items():
            if k not in values:
                raise UnknownNameError(
                    f"{owner}: unknown parameter {k!r}{did_you_mean(k, values)}; known: {', '.join(values)}"
                )
            values[k] = v
        out = {p.name: p.check(values[p.name], owner) for p in self.params}
        for r in self.relations:
            args = [out[n] for n in r.names]
            if not r.test(*args):
                shown = ", ".join(f"{n} = {out[n]!r}" for n in r.names)
                raise ParameterError(f"{owner}: parameters {shown} violate {r.text} ({r.eq or 'definition'})")
        return out

    def with_defaults(self, values: Mapping[str, float] | None, owner: str, what: str = "parameter") -> "ParamSet":
        """A copy whose defaults are ``values`` (the others kept), every default checked.

        This is how a law takes its gains at construction (``MyLaw(Ts, gains={"kappa": 200.0})``)::

            self.params = GAINS.with_defaults(gains, self.title, "gain")

        Parameters
        ----------
        values : mapping or None
            ``{name: value}``; None or empty keeps every default.
        owner : str
            Who asks (the law's title), the start of an error.
        what : str, optional
            What the names are, in errors (``"gain"``, ``"assumption"``).

        Returns
        -------
        ParamSet
            The same parameters and relations with the new defaults.

        Raises
        ------
        UnknownNameError
            A name that is not in the set (exit code 2), with a "did you mean".
        ParameterError
            A value that is not finite or breaks its parameter's conditions or a relation (exit code 3).
        """
        values = dict(values or {})
        unknown = sorted(set(values) - set(self.names), key=str)
        if unknown:
            k = str(unknown[0])
            raise UnknownNameError(f"{owner}: unknown {what} {k!r}{did_you_mean(k, self.names)}; known: {', '.join(self.names)}")
        out = ParamSet([replace(p, default=p.check(values[p.name], owner)) if p.name in values else p for p in self.params],
                       list(self.relations))
        out.resolve(owner, None)  # every default checked (finite, conditions, relations)
        return out

    def vector(self, values: Mapping[str, float]) -> list[float]:
        """The values in parameter order.

        Parameters
        ----------
        values : mapping
            ``{name: value}`` of every parameter.
        """
        return [float(values[p.name]) for p in self.params]
