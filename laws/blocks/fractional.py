"""Fractional operators ``D^a f`` by a method a law chooses (a structural option).

* ``"gl"`` -- Grunwald-Letnikov with memory ``L`` (:mod:`.gl`), O(L) per step, the default;
* ``"oustaloup"`` -- the recursive Oustaloup approximation of order ``N`` on a band (:mod:`.oustaloup`),
  O(N) per step, valid inside its band only;
* ``"soe"`` or an :class:`~smcgen.laws.blocks.soe.SOE` -- Grunwald-Letnikov with ``J0`` exact weights
  and the tail as a fitted sum of ``M`` exponentials (:mod:`.soe`), O(J0 + M) per step, over an
  ``L`` window or the whole past.
"""
from __future__ import annotations

from smcgen.core.params import ParameterError

from smcgen.laws.blocks.gl import gl_derivative
from smcgen.laws.blocks.oustaloup import oustaloup_derivative
from smcgen.laws.blocks.soe import SOE, soe_derivative, soe_spec

__all__ = ["fractional_derivative"]

FRACTIONAL_METHODS = ("gl", "oustaloup", "soe")


def fractional_derivative(b, name: str, f, order: float, L: int = 1000, method="gl", N: int = 4,
                          band: tuple[float, float] = (1e-2, 1e3), parts: int = 4):
    """``D^order f`` by the chosen method; tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the method's slot (``<name>_hist`` or ``<name>_oust``) and the tag.
    f : casadi.SX
        The signal at this sample.
    order : float
        Fractional order (> 0 derivative, < 0 integral).
    L : int, optional
        Grunwald-Letnikov memory [samples] (``method="gl"``,
        :func:`smcgen.laws.blocks.gl.gl_derivative`, O(L) per step; the window of ``"soe"``).
    method : {"gl", "oustaloup", "soe"} or SOE, optional
        ``"oustaloup"``: :func:`smcgen.laws.blocks.oustaloup.oustaloup_derivative`, the recursive
        approximation of order ``N`` on ``band``, discretised (O(N) per step); ``"soe"`` or an
        :class:`~smcgen.laws.blocks.soe.SOE` instance (settings ``J0``, ``tol``, ``memory``,
        ``horizon``): :func:`smcgen.laws.blocks.soe.soe_derivative`, GL with ``J0`` exact weights and a
        sum-of-exponentials tail (O(J0 + M) per step; ``L`` window or infinite memory).
    N : int, optional
        Oustaloup zero/pole pairs.
    band : (float, float), optional
        Oustaloup band ``[wb, wh]`` [rad/s].
    parts : int, optional
        Interleaved partial sums of the GL dot product.

    Examples
    --------
    The half derivative of a constant 1 by Grunwald-Letnikov, against ``t^(-1/2) / Gamma(1/2)`` (0.567 at the
    100th sample, t = 0.99 s; the operator gives 0.566 at Ts = 0.01 s):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.fractional import fractional_derivative
    >>> class Half(Law):
    ...     inputs, outputs = (Signal("f"),), (Signal("Df"),)
    ...     def define(self, b):
    ...         b.output("Df", fractional_derivative(b, "Dhalf", b.inp.f, 0.5, L=200, method="gl"))
    >>> ref = Half(Ts=0.01).instance()
    >>> out = [ref.step(f=1.0)["Df"] for _ in range(100)]
    >>> round(out[-1], 3)
    0.566
    """
    if isinstance(method, SOE) or method == "soe":
        return soe_derivative(b, name, f, order, L, soe_spec(method), parts)
    if method == "gl":
        return gl_derivative(b, name, f, order, L, parts)
    if method == "oustaloup":
        return oustaloup_derivative(b, name, f, order, N, band)
    raise ParameterError(f"fractional_derivative: option method = {method!r} violates method in {FRACTIONAL_METHODS} "
                         f"or an SOE(...) instance")
