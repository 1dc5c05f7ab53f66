"""Fractional-order nonsingular terminal sliding manifold (FONTSM), seed 001 Eq. (7)::

    s    = e' + alpha1 D^{lambda1}[sig(e)^sigma1] + alpha2 D^{lambda2 - 1}[sig(e)^sigma2]        (7)
    s'   = e'' + alpha1 D^{lambda1 + 1}[sig(e)^sigma1] + alpha2 D^{lambda2}[sig(e)^sigma2]

``0 < lambda1, lambda2 < 1`` so ``D^{lambda2 - 1}`` is a fractional *integral* of order 1 - lambda2.
The paper does not define its fractional operator; smcgen uses Grunwald-Letnikov with zero
history before t = 0 and memory ``L`` samples (the spine's :mod:`.fractional`; equal to Caputo for
zero initial conditions, docs/equations.md#s001-fontsm).

Each of the two signals ``sig(e)^sigma1``, ``sig(e)^sigma2`` has *one* history slot shared by the
two orders applied to it (lambda1 and lambda1 + 1, resp. lambda2 - 1 and lambda2): the memory is
``2 (L - 1)`` values, not ``4 (L - 1)``.

``fractional="soe"`` (or an :class:`.soe.SOE`) computes the four operators by the SOE-GL operator
(:mod:`.soe`): each signal keeps one delay line (``L`` samples for the window, ``J0`` for infinite
memory) shared by its two orders, and each order has its own ``M`` accumulators.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from smcgen.core.params import ParameterError
from smcgen.core.symbolic import sig
from smcgen.laws.blocks.gl import gl_weights, split_dot
from smcgen.laws.blocks.powers import check_powers, sig_powers
from smcgen.laws.blocks.soe import SOE, soe_apply, soe_history_length, soe_spec

__all__ = ["FONTSM", "fontsm_surface"]


@dataclass
class FONTSM:
    """The manifold (7) and the fractional terms of its derivative (returned by :func:`fontsm_surface`).

    Attributes
    ----------
    s : casadi.SX
        The sliding variable of Eq. (7).
    terms_s : casadi.SX
        ``alpha1 D^{l1}[.] + alpha2 D^{l2-1}[.]``.
    terms_sdot : casadi.SX
        ``alpha1 D^{l1+1}[.] + alpha2 D^{l2}[.]`` (the feed-forward of Eqs. 15-19).
    D_l1, D_l1p1, D_l2m1, D_l2 : casadi.SX
        The four fractional operators at this sample.
    """

    s: object
    terms_s: object
    terms_sdot: object
    D_l1: object
    D_l1p1: object
    D_l2m1: object
    D_l2: object


def fontsm_surface(b, name, e, edot, alpha1, alpha2, sigma1, sigma2, lambda1: float, lambda2: float, L: int,
                   fractional="gl", chains: int = 4, powers: str = "pow") -> FONTSM:
    """The FONTSM manifold of seed 001 Eq. (7) and the fractional terms of its derivative; tags ``s`` and the operators.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the history slots ``<name>_f1_hist``, ``<name>_f2_hist`` and of the operator tags
        ``<name>_f1_l1``, ``<name>_f1_l1p1``, ``<name>_f2_l2m1``, ``<name>_f2_l2``.
    e, edot : casadi.SX
        The error and its derivative.
    alpha1, alpha2 : casadi.SX
        Manifold gains.
    sigma1, sigma2 : casadi.SX
        Powers of ``sig(e)``.
    lambda1, lambda2 : float
        Fractional orders, ``0 < lambda < 1`` (structural).
    L : int
        Grunwald-Letnikov memory [samples], >= 2 (the window of ``"soe"``).
    fractional : {"gl", "soe"} or SOE, optional
        Method of the four operators (module docstring).
    chains : int, optional
        Interleaved partial sums of each Grunwald-Letnikov dot product (:func:`.gl.split_dot`, combined
        pairwise): the summation order, part of the symbolic step, so reference and C agree bit for bit.
        More chains shorten the step's latency-bound dependency chain; the sums differ in the last bits.
    powers : {"pow", "exp_log", "fixed"}, optional
        Reading of ``sig(e)^sigma1``, ``sig(e)^sigma2`` (:mod:`.powers`): ``"exp_log"`` computes both from one
        ``log|e|``; ``"fixed"`` reads literal exponents k/2 as products of ``|e|`` and ``sqrt|e|``.

    Examples
    --------
    The manifold and its four fractional operators, tagged; at rest it is 0:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.fontsm import fontsm_surface
    >>> class Surface(Law):
    ...     inputs, outputs = (Signal("e"), Signal("edot")), (Signal("s"),)
    ...     def define(self, b):
    ...         m = fontsm_surface(b, "fo", b.inp.e, b.inp.edot, 1.0, 1.0, 1.5, 1.5, 0.5, 0.5, L=100)
    ...         b.output("s", m.s)
    >>> law = Surface(Ts=0.01)
    >>> [t.name for t in law.tags]
    ['fo_f1_l1', 'fo_f1_l1p1', 'fo_f2_l2m1', 'fo_f2_l2', 'fo_sdot_terms', 's']
    >>> law.instance().step(e=0.0, edot=0.0)
    {'s': 0.0}
    """
    for nm, v in (("lambda1", lambda1), ("lambda2", lambda2)):
        if not (0.0 < float(v) < 1.0):
            raise ParameterError(f"fontsm_surface: option {nm} = {v!r} violates 0 < {nm} < 1 (Eq. 7)")
    if int(L) != L or L < 2:
        raise ParameterError(f"fontsm_surface: option L = {L!r} violates L integer >= 2 (GL memory length)")
    if not (fractional == "gl" or fractional == "soe" or isinstance(fractional, SOE)):
        raise ParameterError(f"fontsm_surface: option fractional = {fractional!r} violates fractional in ('gl', 'soe') or SOE(...) (Eq. 7)")
    if isinstance(chains, bool) or not isinstance(chains, int) or not 1 <= chains <= 64:
        raise ParameterError(f"fontsm_surface: option chains = {chains!r} violates chains integer in [1, 64] (GL summation order)")
    L = int(L)
    Ts = b.Ts
    if check_powers("fontsm_surface", powers) == "pow":
        f1, f2 = sig(e, sigma1), sig(e, sigma2)
    else:
        f1, f2 = sig_powers(e, (sigma1, sigma2), powers)
    spec = None if fractional == "gl" else soe_spec(fractional)
    n = L - 1 if spec is None else soe_history_length(spec, L)
    h1 = b.state(f"{name}_f1_hist", n, 0.0, doc=f"history of sig(e)^sigma1, {n} samples (Eq. 7)")
    h2 = b.state(f"{name}_f2_hist", n, 0.0, doc=f"history of sig(e)^sigma2, {n} samples (Eq. 7)")
    v1 = [f1] + [h1[j] for j in range(n)]
    v2 = [f2] + [h2[j] for j in range(n)]

    def D(order, values, tag, what):
        if spec is not None:
            return soe_apply(b, f"{name}_{tag}", values, order, L, spec)  # tags <name>_<tag> itself
        d = split_dot(gl_weights(order, L), values, chains) * float(Ts ** (-order))
        return b.tag(f"{name}_{tag}", d, eq="Eq. 7", doc=f"D^{order:g}[{what}] by Grunwald-Letnikov, memory L = {L}",
                     role="fractional")

    D_l1 = D(lambda1, v1, "f1_l1", "sig(e)^sigma1")
    D_l1p1 = D(lambda1 + 1.0, v1, "f1_l1p1", "sig(e)^sigma1")
    D_l2m1 = D(lambda2 - 1.0, v2, "f2_l2m1", "sig(e)^sigma2")
    D_l2 = D(lambda2, v2, "f2_l2", "sig(e)^sigma2")
    b.update(f"{name}_f1_hist", ca.vertcat(f1, h1[0 : n - 1]) if n > 1 else f1)
    b.update(f"{name}_f2_hist", ca.vertcat(f2, h2[0 : n - 1]) if n > 1 else f2)
    terms_s = alpha1 * D_l1 + alpha2 * D_l2m1
    terms_sdot = b.tag(f"{name}_sdot_terms", alpha1 * D_l1p1 + alpha2 * D_l2, eq="Eq. 7",
                       doc="alpha1 D^(lambda1+1)[sig(e)^sigma1] + alpha2 D^lambda2[sig(e)^sigma2] (feed-forward of Eqs. 14-19)",
                       role="surface_term")
    s = b.tag("s", edot + terms_s, eq="Eq. 7", doc="FONTSM sliding variable e' + alpha1 D^lambda1[.] + alpha2 D^(lambda2-1)[.]",
              role="sliding_variable")
    return FONTSM(s, terms_s, terms_sdot, D_l1, D_l1p1, D_l2m1, D_l2)
