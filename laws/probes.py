"""Single-operator laws: one block alone between an input and an output, to measure and test it.

:class:`FractionalProbe` is ``y = D^order u`` (Grunwald-Letnikov with memory ``L``, or the
Oustaloup filter of order ``N``): the operator the fractional surfaces use, without the rest of a
control law, for scaling benchmarks (``smcgen bench``) and accuracy tests.
"""
from __future__ import annotations

from smcgen.core.law import Law, Option
from smcgen.core.symbolic import Signal

from .blocks.fractional import fractional_derivative

__all__ = ["FractionalProbe"]


class FractionalProbe(Law):
    """``y = D^order u`` alone (GL with memory L, or Oustaloup of order N): the scaling probe.

    Structural options: ``order`` (fractional order, > 0 derivative, < 0 integral), ``L`` (GL
    memory in samples), ``fractional`` (``"gl"``, ``"oustaloup"``, ``"soe"`` or an
    :class:`~smcgen.laws.blocks.soe.SOE`), ``N`` and ``band``
    (Oustaloup order and band in rad/s).
    """

    name = "fractional_probe"
    title = "fractional-operator probe"
    case = "probe"
    source = "docs/equations.md (Grunwald-Letnikov / Oustaloup operators)"
    inputs = (Signal("u", "-", "input signal"),)
    outputs = (Signal("y", "-", "D^order u"),)

    option_docs = (
        Option("order", "fractional order (> 0 derivative, < 0 integral)"),
        Option("L", "Grunwald-Letnikov memory (window) [samples] (docs/equations.md#sall-gl)",
               applies=lambda o: o["fractional"] != "oustaloup" and getattr(o["fractional"], "memory", "window") == "window"),
        Option("fractional", "method: gl (Grunwald-Letnikov), oustaloup or soe (GL with a sum-of-exponentials tail)"),
        Option("N", "Oustaloup zero/pole pairs (docs/equations.md#sall-oustaloup)", applies=lambda o: o["fractional"] == "oustaloup"),
        Option("band", "Oustaloup band [rad/s] (docs/equations.md#sall-oustaloup)", applies=lambda o: o["fractional"] == "oustaloup"),
    )

    @classmethod
    def default_options(cls):
        return {"order": 0.5, "L": 1000, "fractional": "gl", "N": 4, "band": (1e-2, 1e3)}

    def define(self, b):
        o = self.options
        y = fractional_derivative(b, "probe", b.inp.u, o["order"], o["L"], method=o["fractional"], N=o["N"], band=o["band"])
        b.output("y", y)
