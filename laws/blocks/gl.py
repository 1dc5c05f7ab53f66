"""Grunwald-Letnikov (GL) fractional operators with a finite (short) memory.

For zero initial history the Grunwald-Letnikov (GL) operator equals the Riemann-Liouville operator
of seed 000 Eqs. (4)-(5) (and the Caputo one of seed 001 for zero initial conditions)::

    D^a f(t_k) ~= Ts^(-a) * sum_{j=0}^{L-1} w_j f(t_{k-j}),   w_0 = 1,  w_j = w_{j-1} (1 - (a+1)/j)

``a > 0`` is a derivative, ``a < 0`` an integral, ``a = 0`` the identity.  ``L`` (memory length in
samples) truncates the history ("short-memory principle").  The weights are computed once in
double precision; they are structural constants of the generated code.

Summation order.  The dot product is split into ``parts`` interleaved partial sums
(``j = m, m + parts, m + 2 parts, ...``), each accumulated in increasing ``j``, then combined
pairwise.  The order is part of the symbolic definition, so the Python reference (CasADi's
evaluator) and the generated C perform the same floating-point operations.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from smcgen.core.analysis import combine, gl_weights_exact, linear_form, window_shift
from smcgen.core.params import ParameterError
from smcgen.core.translate import rewrite

__all__ = ["gl_weights", "split_dot", "gl_derivative", "gl_evidence"]

GL_EQ = "docs/equations.md#sall-gl"


def gl_weights(a: float, L: int) -> np.ndarray:
    """The first ``L`` Grunwald-Letnikov weights ``w_j = (-1)^j binom(a, j)`` by recurrence.

    Parameters
    ----------
    a : float
        Order (finite).
    L : int
        Number of weights (memory length, >= 1).
    """
    if not math.isfinite(a):
        raise ParameterError(f"gl_weights: parameter a = {a!r} violates a finite (GL weights)")
    if int(L) != L or L < 1:
        raise ParameterError(f"gl_weights: parameter L = {L!r} violates L positive integer (GL memory length)")
    w = np.empty(int(L))
    w[0] = 1.0
    for j in range(1, int(L)):
        w[j] = w[j - 1] * (1.0 - (a + 1.0) / j)
    return w


def split_dot(weights, values, parts: int = 4):
    """``sum_j weights[j] * values[j]`` with the interleaved partial-sum order described above.

    Parameters
    ----------
    weights : sequence of float
        Constants ``w_j``.
    values : sequence of casadi.SX
        ``f(t_(k-j))``, newest first.
    parts : int, optional
        Number of interleaved partial sums (combined pairwise).
    """
    n = len(weights)
    partial = []
    for m in range(min(parts, n)):
        acc = None
        for j in range(m, n, parts):
            term = float(weights[j]) * values[j]
            acc = term if acc is None else acc + term
        partial.append(acc)
    while len(partial) > 1:  # pairwise combination: ((s0 + s1) + (s2 + s3))
        partial = [partial[i] + partial[i + 1] if i + 1 < len(partial) else partial[i] for i in range(0, len(partial), 2)]
    return partial[0]


def gl_derivative(b, name: str, f, order: float, L: int, parts: int = 4):
    """``D^order f`` at the current sample (docs/equations.md#sall-gl); slot ``<name>_hist``, tag ``name``.

    The history holds ``f(t_{k-1}), ..., f(t_{k-L+1})`` (zero before the first sample).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the history slot and the tag.
    f : casadi.SX
        The signal at this sample.
    order : float
        Fractional order (> 0 derivative, < 0 integral, 0 identity).
    L : int
        Memory length [samples]; ``L = 1`` keeps no history.
    parts : int, optional
        Interleaved partial sums of the dot product (:func:`split_dot`).

    Examples
    --------
    The Grunwald-Letnikov derivative of order 1 is the backward difference:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.gl import gl_derivative
    >>> class D1(Law):
    ...     inputs, outputs = (Signal("f"),), (Signal("Df"),)
    ...     def define(self, b):
    ...         b.output("Df", gl_derivative(b, "Df", b.inp.f, 1.0, L=8))
    >>> ref = D1(Ts=0.5).instance()
    >>> [ref.step(f=v)["Df"] for v in (1.0, 2.0, 4.0)]
    [2.0, 2.0, 4.0]
    """
    L = int(L)
    w = gl_weights(order, L)
    doc = f"fractional operator D^{order:g} by Grunwald-Letnikov, memory L = {L}"
    if L == 1:
        return b.tag(name, f * (b.Ts ** (-order)), eq=GL_EQ, doc=doc, role="fractional")
    hist = b.state(f"{name}_hist", L - 1, 0.0, doc=f"GL history of {name}: f(t_(k-1)) ... f(t_(k-{L - 1}))")
    values = [f] + [hist[j] for j in range(L - 1)]
    acc = split_dot(w, values, parts)
    b.update(f"{name}_hist", ca.vertcat(f, hist[0 : L - 2]) if L > 2 else f)
    return b.tag(name, acc * float(b.Ts ** (-order)), eq=GL_EQ, doc=doc, role="fractional")


def gl_evidence(graph, tag: str, f, hist_slot: str, order: float, L: int, what: str = ""):
    """That tag ``tag`` of a law is the Grunwald-Letnikov ``D^order f`` over ``f`` and its window.

    Linear in (f, window ``hist_slot``) with the weights ``(-1)^j binom(order, j) Ts^-order``
    computed independently (:func:`smcgen.core.analysis.gl_weights_exact`), and the window the
    shifted past of ``f``.

    Parameters
    ----------
    graph : smcgen.core.analysis.StepGraph
        The law's step graph.
    tag : str
        The tag holding the operator's value.
    f : casadi.SX
        The operand at this sample.
    hist_slot : str
        The slot of the operand's past values.
    order : float
        Fractional order.
    L : int
        Memory length [samples].
    what : str, optional
        The form's words.

    Returns
    -------
    smcgen.core.law.Evidence
    """
    cur = ca.SX.sym("f_now")
    ex = rewrite(graph.tag(tag), [(f, cur)])
    hist = graph.slots[hist_slot].sym if L > 1 else ca.SX(0, 1)
    v = ca.vertcat(cur, hist)
    w = gl_weights_exact(order, L) * float(graph.Ts ** (-order))
    what = what or f"{tag} = D^{order:g} by Grunwald-Letnikov, memory {L}"
    parts = [linear_form(graph, what, ex, v, w)]
    if L > 1:
        parts.append(window_shift(graph, hist_slot, f))
    return combine(what, parts)
