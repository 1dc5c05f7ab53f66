"""Time-delay estimation (TDE) of the lumped unknown dynamics (docs/equations.md#sall-tde).

Ultra-local / TDC model ``y^(v) = G + chi u`` (seed 000 Eq. 16, v = 1; seed 001 Eq. 4, v = 2 with
``chi = 1/Mbar``-type gain).  TDE (seed 000 Eq. 18, seed 001 Eq. 5)::

    G_hat(t) = G(t - nu) = y^(v)(t - nu) - chi u(t - nu)

The papers do not say how ``y^(v)(t - nu)`` is obtained from samples; it is a structural option:

* ``"forward"`` (default for v = 1): ``(y_(k-d+1) - y_(k-d)) / Ts``, the slope that the input
  ``u_(k-d)`` actually produced (docs/equations.md#sall-tde);
* ``"backward"``: ``(y_(k-d) - y_(k-d-1)) / Ts``, one sample late;
* ``"central"`` (v = 2, seed 001 Eq. 6): ``(y_(k-d+1) - 2 y_(k-d) + y_(k-d-1)) / Ts^2``;
* ``"backward"`` (v = 2): ``(y_(k-d) - 2 y_(k-d-1) + y_(k-d-2)) / Ts^2``.

``d = nu / Ts`` must be a positive integer.  Until enough history exists the estimate is 0
(seed 000 does not specify the start-up; docs/equations.md#sall-tde).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from smcgen.core.params import ParameterError
from smcgen.core.translate import sympy_const
from smcgen.laws.blocks.memory import DelayLine, delay_line, sample_index

__all__ = ["delay_samples", "TDE", "tde_estimate", "tde_terms"]

SCHEMES = {1: ("forward", "backward"), 2: ("central", "backward")}
TDE_EQ = "docs/equations.md#sall-tde"


def delay_samples(nu: float, Ts: float, owner: str, eq: str) -> int:
    """``nu / Ts`` as a positive integer, or a one-line error naming ``nu``, ``Ts`` and ``eq``.

    Parameters
    ----------
    nu : float
        The delay [s].
    Ts : float
        The sample time [s].
    owner : str
        Who asks (the law's title), for the error.
    eq : str
        The equation the delay comes from, for the error.
    """
    d = nu / Ts
    if not (math.isfinite(d) and d >= 1 - 1e-9 and abs(d - round(d)) <= 1e-9 * max(1.0, d)):
        raise ParameterError(
            f"{owner}: parameter nu = {nu!r} violates nu = d*Ts with d a positive integer (Ts = {Ts!r}, {eq})"
        )
    return int(round(d))


@dataclass
class TDE:
    """The time-delay estimate of ``G`` (returned by :func:`tde_estimate`).

    Attributes
    ----------
    d : int
        Delay in samples.
    order : int
        Relative degree ``v``.
    scheme : str
        Difference scheme of ``y^(v)(t - nu)``.
    y_line, u_line : DelayLine
        Histories of the output and of the applied input.
    derivative : casadi.SX
        ``y^(v)(t - nu)`` by the scheme.
    valid : casadi.SX
        Nonzero once the history the scheme needs exists.
    estimate : casadi.SX
        ``G_hat``, 0 while not :attr:`valid`.
    gain : casadi.SX
        ``chi``.
    """

    d: int
    order: int
    scheme: str
    y_line: DelayLine
    u_line: DelayLine
    derivative: object
    valid: object
    estimate: object
    gain: object

    def commit(self, u_applied) -> None:
        """Remember this sample's output and the *applied* input; call once per step.

        Parameters
        ----------
        u_applied : casadi.SX
            The input the actuator receives this sample (after any limits).
        """
        self.y_line.commit()
        self.u_line.commit(u_applied)


def tde_estimate(b, name: str, y, gain, d: int, order: int = 1, scheme: str | None = None) -> TDE:
    """Time-delay estimate ``G_hat = y^(v)(t - nu) - chi u(t - nu)`` (seed 000 Eq. 18 / seed 001 Eqs. 5-6).

    Tags ``G_hat`` (the estimate) and ``<name>_derivative`` (the delayed derivative).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slots ``<name>_y`` and ``<name>_u``.
    y : casadi.SX
        The measured output this sample.
    gain : casadi.SX
        The input gain ``chi`` of the ultra-local model.
    d : int
        Delay ``nu / Ts`` in samples (:func:`delay_samples`).
    order : {1, 2}, optional
        Relative degree ``v`` of ``y``.
    scheme : str, optional
        Difference scheme (:data:`SCHEMES`); default the first of the order.

    Returns
    -------
    TDE
        :meth:`TDE.commit` once per step with the applied input.

    Examples
    --------
    For ``y' = G + chi u`` with G = 3 and chi = 2 under u = 1, the estimate ``dy/dt - chi u`` from the
    previous sample is exact from the second sample on (0 at the first, with no history yet):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.tde import tde_estimate
    >>> class Tde(Law):
    ...     inputs, outputs = (Signal("y"), Signal("u")), (Signal("G_hat"),)
    ...     def define(self, b):
    ...         t = tde_estimate(b, "tde", b.inp.y, 2.0, d=1)
    ...         b.output("G_hat", t.estimate)
    ...         t.commit(b.inp.u)
    >>> ref = Tde(Ts=0.5).instance()
    >>> [ref.step(y=0.5 * k * (3.0 + 2.0 * 1.0), u=1.0)["G_hat"] for k in range(4)]
    [0.0, 3.0, 3.0, 3.0]
    """
    if order not in SCHEMES:
        raise ParameterError(f"TDE {name}: order = {order!r} violates order in (1, 2)")
    scheme = scheme or SCHEMES[order][0]
    if scheme not in SCHEMES[order]:
        raise ParameterError(f"TDE {name}: scheme = {scheme!r} violates scheme in {SCHEMES[order]} for order {order}")
    d = int(d)
    depth = d + order + (1 if scheme == "backward" else 0) - 1
    y_line = delay_line(b, f"{name}_y", max(depth, 1), current=y)
    u_line = delay_line(b, f"{name}_u", d)
    k = sample_index(b)
    Y = y_line.read
    if order == 1:
        j = d - 1 if scheme == "forward" else d
        deriv = (Y(j) - Y(j + 1)) / b.Ts
    else:
        j = d - 1 if scheme == "central" else d
        deriv = (Y(j) - 2.0 * Y(j + 1) + Y(j + 2)) / (b.Ts * b.Ts)
    b.tag(f"{name}_derivative", deriv, eq=TDE_EQ, doc=f"y^({order})(t - nu), {scheme} difference, nu = {d} Ts",
          role="intermediate")
    raw = deriv - gain * u_line.read(d)
    valid = k >= depth
    estimate = b.tag("G_hat", ca.if_else(valid, raw, 0.0), eq=TDE_EQ,
                     doc="TDE estimate y^(v)(t - nu) - chi u(t - nu), 0 until the history exists", role="estimate")
    return TDE(d, order, scheme, y_line, u_line, deriv, valid, estimate, gain)


def tde_terms(graph, name: str, y, d: int, order: int = 1, scheme: str | None = None):
    """The TDE's ``y^(v)(t - nu)`` and ``u(t - nu)`` in the SymPy symbols of a law's step graph.

    The forms of seed 000 Eq. 18 and seed 001 Eqs. 5-6 (see :func:`tde_estimate`), after start-up,
    for :func:`smcgen.core.analysis.prove_form`.

    Parameters
    ----------
    graph : smcgen.core.analysis.StepGraph
        The law's step graph (delay slots ``<name>_y``, ``<name>_u``).
    name : str
        The TDE's prefix.
    y : sympy.Expr
        The current measurement's symbol.
    d : int
        Delay in samples.
    order : {1, 2}, optional
        Relative degree.
    scheme : str, optional
        Difference scheme (:data:`SCHEMES`).

    Returns
    -------
    (sympy.Expr, sympy.Expr)
        ``y^(v)(t - nu)`` and ``u(t - nu)``.
    """
    scheme = scheme or SCHEMES[order][0]
    ys = graph.slot_symbols[f"{name}_y"]
    ys = ys if isinstance(ys, list) else [ys]
    us = graph.slot_symbols[f"{name}_u"]
    us = us if isinstance(us, list) else [us]

    def Y(j):
        return y if j == 0 else ys[j - 1]

    Ts = sympy_const(graph.Ts)
    if order == 1:
        j = d - 1 if scheme == "forward" else d
        deriv = (Y(j) - Y(j + 1)) / Ts
    else:
        j = d - 1 if scheme == "central" else d
        deriv = (Y(j) - 2 * Y(j + 1) + Y(j + 2)) / Ts**2
    return deriv, us[d - 1]
