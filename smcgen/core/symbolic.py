"""Named symbolic signals shared by plants and laws.

A :class:`Signal` describes one named scalar or vector quantity (a state, an input, an output),
optionally with its declared physical range (the values a healthy sensor or reference can take;
a law's generated step rejects an input outside it, see :attr:`smcgen.core.law.Law.input_ranges`).
:class:`Vars` is a read-only name -> CasADi expression mapping with attribute access, used to
hand named symbols to the code that writes dynamics and control laws.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

import math

import casadi as ca

from smcgen.core.params import SmcgenError
from smcgen.core.util import c_identifier
from smcgen.core.util import did_you_mean

__all__ = ["Signal", "check_range", "Vars", "symbols", "param_symbols", "sig"]


@dataclass(frozen=True)
class Signal:
    """One named quantity of a plant or a law.

    Attributes
    ----------
    name : str
        A C identifier.
    unit, doc : str
        Unit and description.
    size : int
        Number of scalars.
    range : tuple of float, optional
        Declared physical range ``(lo, hi)``, ``lo < hi`` (``-inf`` / ``inf`` allowed): the values a
        healthy measurement or reference of this signal can take.  ``None``: not declared.
    range_reason : str
        Why the range is what it is (shown in the generated header).
    """

    name: str
    unit: str = "-"
    doc: str = ""
    size: int = 1
    range: tuple[float, float] | None = None
    range_reason: str = ""

    def __post_init__(self) -> None:
        if c_identifier(self.name) != self.name:
            raise SmcgenError(
                f"signal name {self.name!r} is not a C identifier; use {c_identifier(self.name)!r}"
            )
        if int(self.size) < 1:
            raise SmcgenError(f"signal {self.name!r}: size = {self.size} violates size >= 1")
        if self.range is not None:
            object.__setattr__(self, "range", check_range(f"signal {self.name!r}", self.range))


def check_range(owner: str, rng) -> tuple[float, float]:
    """``rng`` as ``(lo, hi)`` floats with ``lo < hi`` (no NaN), or a one-line error naming ``owner``."""
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError):
        raise SmcgenError(f"{owner}: range = {rng!r} violates range = (lo, hi), two numbers") from None
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise SmcgenError(f"{owner}: range = {rng!r} violates lo < hi (declared physical range)")
    return lo, hi


class Vars(Mapping):
    """Named symbols; ``v.T1`` and ``v["T1"]`` are the same CasADi expression."""

    def __init__(self, items: Mapping[str, ca.SX]):
        object.__setattr__(self, "_d", dict(items))

    def __getitem__(self, k):
        try:
            return self._d[k]
        except KeyError:
            raise KeyError(f"{k!r}{did_you_mean(k, self._d)}; known: {', '.join(self._d)}") from None

    def __getattr__(self, k):
        if k.startswith("_"):
            raise AttributeError(k)
        try:
            return self[k]
        except KeyError as exc:
            raise AttributeError(str(exc)) from None

    def __iter__(self):
        return iter(self._d)

    def __len__(self):
        return len(self._d)


def symbols(prefix: str, signals: Iterable[Signal]) -> tuple[ca.SX, Vars]:
    """A stacked SX vector for ``signals`` and the named views into it."""
    signals = list(signals)
    n = sum(s.size for s in signals)
    vec = ca.SX.sym(prefix, n)
    out, i = {}, 0
    for s in signals:
        out[s.name] = vec[i] if s.size == 1 else vec[i : i + s.size]
        i += s.size
    return vec, Vars(out)


def param_symbols(prefix: str, names: Iterable[str]) -> tuple[ca.SX, Vars]:
    """A stacked SX vector of one symbol per name and the named views into it (the tunable parameters ``p``)."""
    names = list(names)
    vec = ca.SX.sym(prefix, len(names))
    return vec, Vars({n: vec[i] for i, n in enumerate(names)})


def sig(x, a):
    """``sig(x)^a = |x|^a sign(x)`` (docs/equations.md#sall-conventions).

    Parameters
    ----------
    x : casadi.SX or float
        The argument.
    a : casadi.SX or float
        The power.
    """
    return ca.sign(x) * ca.fabs(x) ** a
