"""Memories: the sample counter, delay lines, backward differences, integrals, held first values
and the anti-windup of integral and adaptive states.

The discrete forms are the shared conventions of docs/equations.md#sall-discretisation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from smcgen.core.params import ParameterError
from smcgen.core.util import warn_deprecated

__all__ = ["COUNTER_CAP", "sample_index", "DelayLine", "delay_line", "backward_difference", "freeze_tag", "Integral",
           "integral", "integrate", "windup_freeze", "check_limits", "beyond_limits", "AntiWindup", "integrate_aw",
           "hold_first"]

COUNTER_CAP = float(2**32 - 1)  # the counter saturates at UINT32_MAX (a uint32_t in C; 23.8 h at 20 us, 497 days at 10 ms)
DISCRETISATION = "docs/equations.md#sall-discretisation"


def _counter(b):
    k = b.state("k", 1, 0.0, doc="sample counter (saturates at 2^32 - 1)")
    b.update("k", ca.fmin(k + 1.0, COUNTER_CAP))
    return b.tag("k", k, eq=DISCRETISATION, doc="sample counter, 0 at the first step", role="intermediate")


def sample_index(b):
    """The sample counter ``k`` (0 at the first step), one per law however many blocks use it.

    Parameters
    ----------
    b : StepBuilder
        The law's builder; the counter is its shared memory ``"k"`` (:meth:`StepBuilder.shared`).

    Returns
    -------
    casadi.SX
        ``k`` at this sample; the slot ``k`` is advanced to ``min(k + 1, 2^32 - 1)``
        (the generated C stores it as a ``uint32_t`` with the same saturation).

    Examples
    --------
    The counter, shared by every block that asks for it, counts the steps from 0:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import sample_index
    >>> class Count(Law):
    ...     inputs, outputs = (Signal("x"),), (Signal("k"),)
    ...     def define(self, b):
    ...         assert sample_index(b) is sample_index(b)  # one counter per law
    ...         b.output("k", sample_index(b))
    >>> ref = Count(Ts=0.1).instance()
    >>> [ref.step(x=0.0)["k"] for _ in range(3)]
    [0.0, 1.0, 2.0]
    """
    return b.shared("k", _counter)


@dataclass
class DelayLine:
    """Past values of a signal (returned by :func:`delay_line`).

    Attributes
    ----------
    b : StepBuilder
        The law's builder (the update goes through it).
    name : str
        The slot: ``name(k-1) ... name(k-length)``.
    length : int
        Values kept.
    hist : casadi.SX
        The slot's symbols, newest first.
    current : casadi.SX or None
        This sample's value (``read(0)``), when given.
    """

    b: object
    name: str
    length: int
    hist: ca.SX
    current: object = None

    def read(self, j: int):
        """The value ``j`` samples ago (``j = 0`` is :attr:`current`).

        Parameters
        ----------
        j : int
            ``0 <= j <= length``.
        """
        if j == 0:
            if self.current is None:
                raise ValueError(f"delay line {self.name}: read(0) needs the current value")
            return self.current
        if not 1 <= j <= self.length:
            raise ValueError(f"delay line {self.name}: read({j}) outside 1..{self.length}")
        return self.hist[j - 1]

    def commit(self, value=None) -> None:
        """Push this sample's value (default :attr:`current`); call once per step.

        Parameters
        ----------
        value : casadi.SX, optional
            The value to remember, e.g. the applied (limited) control.
        """
        v = self.current if value is None else value
        nxt = ca.vertcat(v, self.hist[0 : self.length - 1]) if self.length > 1 else v
        self.b.update(self.name, nxt)


def delay_line(b, name: str, length: int, current=None, init: float = 0.0) -> DelayLine:
    """``length`` past values of a signal in the slot ``name``; the law commits each sample's value.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot name.
    length : int
        Values kept (>= 1).
    current : casadi.SX, optional
        This sample's value: ``read(0)`` and the default of :meth:`DelayLine.commit`.
    init : float, optional
        Initial history.

    Returns
    -------
    DelayLine
        ``read(j)`` is the value ``j`` samples ago; :meth:`DelayLine.commit` once per step.

    Examples
    --------
    A two-sample delay ``y_k = x_(k-2)``:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import delay_line
    >>> class Delay2(Law):
    ...     inputs, outputs = (Signal("x"),), (Signal("y"),)
    ...     def define(self, b):
    ...         line = delay_line(b, "x_past", 2, current=b.inp.x)
    ...         b.output("y", line.read(2))
    ...         line.commit()
    >>> ref = Delay2(Ts=0.1).instance()
    >>> [ref.step(x=v)["y"] for v in (1.0, 2.0, 3.0, 4.0)]
    [0.0, 0.0, 1.0, 2.0]
    """
    if int(length) < 1:
        raise ValueError(f"delay line {name}: length {length} < 1")
    span = f"{name}(k-1)" if int(length) == 1 else f"{name}(k-1) ... {name}(k-{int(length)})"
    hist = b.state(name, int(length), init, doc=f"delay line: {span}")
    return DelayLine(b, name, int(length), hist, current)


def backward_difference(b, name: str, y):
    """``(y_k - y_(k-1)) / Ts``, 0 at the first sample (no previous value); tag ``<name>_dot``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slot ``<name>_prev``.
    y : casadi.SX
        The sampled signal.

    Returns
    -------
    casadi.SX
        The difference quotient.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import backward_difference
    >>> class Rate(Law):
    ...     inputs, outputs = (Signal("y"),), (Signal("ydot"),)
    ...     def define(self, b):
    ...         b.output("ydot", backward_difference(b, "y", b.inp.y))
    >>> ref = Rate(Ts=0.5).instance()
    >>> [ref.step(y=v)["ydot"] for v in (1.0, 2.0, 4.0)]
    [0.0, 2.0, 4.0]
    """
    k = sample_index(b)
    prev = b.state(f"{name}_prev", 1, 0.0, doc=f"previous sample of {name}")
    b.update(f"{name}_prev", y)
    d = ca.if_else(k >= 1, (y - prev) / b.Ts, 0.0)
    return b.tag(f"{name}_dot", d, eq=DISCRETISATION, doc=f"backward difference ({name}_k - {name}_(k-1))/Ts, 0 at k = 0",
                 role="intermediate")


def freeze_tag(b, name: str, freeze):
    """Tag ``aw_<name>`` (role ``anti_windup``) on the hold condition of the state ``name``; returns it.

    The stability analysis reads the law where the control is within its limits: it sets every
    ``anti_windup`` tag to 0 (docs/equations.md#sall-actuator-limits).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        The held slot.
    freeze : casadi.SX
        The hold condition (nonzero: the slot keeps its value).

    Examples
    --------
    >>> import casadi as ca
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import freeze_tag
    >>> class Held(Law):
    ...     inputs, outputs = (Signal("x"), Signal("u")), (Signal("m"),)
    ...     def define(self, b):
    ...         m = b.state("m", doc="x while u is within 1")
    ...         b.update("m", ca.if_else(freeze_tag(b, "m", ca.fabs(b.inp.u) > 1), m, b.inp.x))
    ...         b.output("m", m)
    >>> law = Held(Ts=0.1)
    >>> [(t.name, t.role) for t in law.tags]
    [('aw_m', 'anti_windup')]
    """
    return b.tag(f"aw_{name}", freeze, eq="docs/equations.md#sall-actuator-limits",
                 doc=f"{name} held while the control is limited", role="anti_windup")


@dataclass
class Integral:
    """A running integral whose update the law commits (returned by :func:`integral`).

    Attributes
    ----------
    b : StepBuilder
        The law's builder (the update goes through it).
    name : str
        The slot holding ``I_(k-1)``.
    prev : casadi.SX
        ``I_(k-1)``.
    value : casadi.SX
        ``I_k = I_(k-1) + Ts g_k`` (clamped when asked): the value this sample uses.
    """

    b: object
    name: str
    prev: ca.SX
    value: object

    def commit(self, freeze=None):
        """Store ``I_k`` as the next state, or keep ``I_(k-1)`` while ``freeze`` is nonzero.

        Parameters
        ----------
        freeze : casadi.SX, optional
            Conditional integration (anti-windup): nonzero keeps the integral, e.g. while the
            actuator is saturated and the integrand drives it further out (:func:`windup_freeze`).

        Returns
        -------
        casadi.SX
            The next state.
        """
        nxt = self.value if freeze is None else ca.if_else(freeze_tag(self.b, self.name, freeze), self.prev, self.value)
        self.b.update(self.name, nxt)
        return nxt


def integral(b, name: str, g, init: float = 0.0, clamp=None) -> Integral:
    """Running integral ``I_k = I_(k-1) + Ts g_k`` (backward rectangle) whose update the law commits.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot and tag name.
    g : casadi.SX
        The integrand at this sample.
    init : float, optional
        ``I_(-1)``.
    clamp : (float, float), optional
        ``(lo, hi)``: the integral is clipped to ``[lo, hi]`` (a bounded integrator state).

    Returns
    -------
    Integral
        ``value`` is ``I_k``; :meth:`Integral.commit` once (optionally with a freeze condition).

    Examples
    --------
    An integral held while a freeze condition holds (conditional integration):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import integral
    >>> class Hold(Law):
    ...     inputs, outputs = (Signal("g"), Signal("hold")), (Signal("I"),)
    ...     def define(self, b):
    ...         i = integral(b, "I", b.inp.g)
    ...         b.output("I", i.value)
    ...         i.commit(freeze=b.inp.hold)
    >>> ref = Hold(Ts=0.5).instance()
    >>> [ref.step(g=2.0, hold=h)["I"] for h in (0.0, 0.0, 1.0, 0.0)]
    [1.0, 2.0, 3.0, 3.0]
    """
    prev = b.state(name, 1, init, doc=f"integral of {name}")
    nxt = prev + b.Ts * g
    if clamp is not None:
        lo, hi = clamp
        nxt = ca.fmin(ca.fmax(nxt, lo), hi)
    b.tag(name, nxt, eq=DISCRETISATION, doc="running integral I_k = I_(k-1) + Ts g_k", role="intermediate")
    return Integral(b, name, prev, nxt)


def integrate(b, name: str, g, init: float = 0.0, clamp=None):
    """Running integral ``I_k = I_(k-1) + Ts g_k`` (backward rectangle) committed at once; returns ``I_k``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot and tag name.
    g : casadi.SX
        The integrand at this sample.
    init : float, optional
        ``I_(-1)``.
    clamp : (float, float), optional
        Bounds of the integral (anti-windup by clamping); default unbounded.  For conditional
        integration use :func:`integral` and commit with a freeze condition.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import integrate
    >>> class Sum(Law):
    ...     inputs, outputs = (Signal("g"),), (Signal("I"),)
    ...     def define(self, b):
    ...         b.output("I", integrate(b, "I", b.inp.g, init=1.0))
    >>> ref = Sum(Ts=0.5).instance()
    >>> [ref.step(g=v)["I"] for v in (2.0, 2.0, -4.0)]
    [2.0, 3.0, 1.0]
    """
    it = integral(b, name, g, init, clamp)
    it.commit()
    return it.value


def windup_freeze(u_unlimited, limits, push):
    """Conditional-integration rule: nonzero when ``u_unlimited`` is beyond a limit and ``push`` drives it further out.

    Parameters
    ----------
    u_unlimited : casadi.SX
        The control before its limits.
    limits : (float, float) or None
        Actuator limits; ``None`` gives ``None`` (no freezing).
    push : casadi.SX
        The sign of the integral's effect on ``u`` this sample.
    """
    if limits is None:
        return None
    lo, hi = limits
    return ca.logic_or(ca.logic_and(u_unlimited > hi, push > 0), ca.logic_and(u_unlimited < lo, push < 0))


def check_limits(owner: str, option: str, limits, channels: int = 1):
    """Actuator limits of an option: ``None``, ``(lo, hi)`` (one control) or one ``(lo, hi)`` per control.

    Each pair finite with ``lo < hi``; a one-line error otherwise.

    Parameters
    ----------
    owner : str
        Who asks (the law's title), for the error.
    option : str
        The option's name, for the error.
    limits : None, (float, float) or sequence of (float, float)
        The option's value.
    channels : int, optional
        Number of controls (> 1: one pair per control).
    """
    if limits is None:
        return None
    pairs = [limits] if channels == 1 else list(limits)
    if len(pairs) != channels:
        raise ParameterError(f"{owner}: option {option} = {limits!r} violates one (lo, hi) per control ({channels} controls)")
    out = []
    for pair in pairs:
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"{owner}: option {option} = {limits!r} violates (lo, hi) numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError(f"{owner}: option {option} = {limits!r} violates lo < hi, both finite (actuator limits)")
        out.append((lo, hi))
    return out[0] if channels == 1 else tuple(out)


def beyond_limits(u, limits):
    """Nonzero while the control ``u`` (or any of the controls ``u[i]`` with ``limits[i]``) is beyond a limit.

    Parameters
    ----------
    u : casadi.SX or sequence of casadi.SX
        The control(s) before the limits.
    limits : (float, float) or sequence of (float, float)
        One pair, or one pair per control.
    """
    if isinstance(limits[0], (tuple, list)):
        out = None
        for ui, lim in zip(u, limits):
            c = beyond_limits(ui, lim)
            out = c if out is None else ca.logic_or(out, c)
        return out
    lo, hi = limits
    return ca.logic_or(u > hi, u < lo)


class AntiWindup:
    """Conditional integration for every integral, super-twisting and adaptive state of a law with
    actuator limits (docs/equations.md#sall-actuator-limits).

    A block given ``aw`` registers its state with :meth:`update` (its value ``prev`` this sample
    and its update ``nxt``) instead of committing it; the law commits them all with :meth:`commit`
    once the unlimited control is known:

    * with ``push`` (an expression with the sign of the update's effect on the control, e.g.
      ``-(omega_(k+1) - omega_k)`` when ``u`` contains ``-Mbar omega``) the state keeps ``prev``
      while ``u`` is beyond a limit and the update drives it further out (:func:`windup_freeze`);
    * without ``push`` (an adaptive gain, or a law with several coupled controls) it keeps ``prev``
      while any control is beyond its limit.

    With ``limits=None`` every update is committed as given: the law is exactly the unlimited one.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    limits : None, (float, float) or sequence of (float, float)
        ``(lo, hi)`` for one control or one pair per control.
    """

    def __init__(self, b, limits):
        self.b, self.limits, self.items = b, limits, []

    def update(self, name: str, prev, nxt, push=None) -> None:
        """Register the update of slot ``name`` (committed by :meth:`commit`).

        Parameters
        ----------
        name : str
            The slot.
        prev : casadi.SX
            Its value this sample (kept while frozen).
        nxt : casadi.SX
            Its update.
        push : casadi.SX, optional
            The sign of the update's effect on the control (single-control laws).
        """
        self.items.append((name, prev, nxt, push))

    def commit(self, u_unlimited) -> None:
        """Commit every registered update given the control(s) before the limits.

        Parameters
        ----------
        u_unlimited : casadi.SX or sequence of casadi.SX
            The control(s) before the limits.
        """
        for name, prev, nxt, push in self.items:
            if self.limits is None:
                self.b.update(name, nxt)
                continue
            if push is not None and not isinstance(self.limits[0], (tuple, list)):
                freeze = windup_freeze(u_unlimited, self.limits, push)
            else:
                freeze = beyond_limits(u_unlimited, self.limits)
            self.b.update(name, ca.if_else(freeze_tag(self.b, name, freeze), prev, nxt))
        self.items = []


def integrate_aw(b, name: str, g, aw: AntiWindup | None = None, push_gain=None, init: float = 0.0):
    """:func:`integrate` whose update goes through ``aw`` (push = ``push_gain * g``) when given; returns ``I_k``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot and tag name.
    g : casadi.SX
        The integrand at this sample.
    aw : AntiWindup, optional
        The law's anti-windup; without it the integral is committed at once.
    push_gain : casadi.SX, optional
        The sign of the integral's effect on the control (e.g. ``1/chi``).
    init : float, optional
        ``I_(-1)``.

    Examples
    --------
    An integral frozen while the control it drives is beyond its limits and the integral pushes it further:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import AntiWindup, integrate_aw
    >>> class PIlimited(Law):
    ...     inputs, outputs = (Signal("e"),), (Signal("u"),)
    ...     def define(self, b):
    ...         aw = AntiWindup(b, (-1.0, 1.0))
    ...         i = integrate_aw(b, "I", b.inp.e, aw, push_gain=1.0)
    ...         u = 2.0 * i
    ...         aw.commit(u)
    ...         b.output("u", u)
    >>> ref = PIlimited(Ts=0.5).instance()
    >>> [ref.step(e=1.0)["u"] for _ in range(4)]
    [1.0, 2.0, 2.0, 2.0]
    """
    it = integral(b, name, g, init)
    if aw is None:
        it.commit()
    else:
        aw.update(name, it.prev, it.value, None if push_gain is None else push_gain * g)
    return it.value


def hold_first(b, name: str, v):
    """The value ``v`` had at the first sample (e.g. e(0) in the global sliding surfaces); tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot and tag name.
    v : casadi.SX
        The signal.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import hold_first
    >>> class FromStart(Law):
    ...     inputs, outputs = (Signal("e"),), (Signal("de"),)
    ...     def define(self, b):
    ...         b.output("de", b.inp.e - hold_first(b, "e0", b.inp.e))
    >>> ref = FromStart(Ts=0.1).instance()
    >>> [ref.step(e=v)["de"] for v in (5.0, 4.0, 2.0)]
    [0.0, -1.0, -3.0]
    """
    k = sample_index(b)
    slot = b.state(name, 1, 0.0, doc=f"{name}: value at the first sample")
    first = ca.if_else(k < 1, v, slot)
    b.update(name, first)
    return b.tag(name, first, eq=DISCRETISATION, doc="value at the first sample, held", role="intermediate")


def _deprecated_integrator(b, name: str, g, init: float = 0.0, clamp=None) -> Integral:
    """The previous release's ``Integrator(b, name, g, init, clamp)``: now :func:`integral` (same arguments)."""
    return integral(b, name, g, init, clamp)


def __getattr__(name: str):
    """Deprecated names of this module (kept for one release, with a :class:`DeprecationWarning`)."""
    if name == "Integrator":
        warn_deprecated("smcgen.laws.blocks.memory.Integrator", "smcgen.laws.blocks.memory.integral (same arguments; "
                        "its .value and .commit(freeze) as before)")
        return _deprecated_integrator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
