"""The four reaching laws of seed 001 Table 1 as laws of the Section 3 simulation.

Each law measures ``s`` and outputs the disturbance-free right-hand side ``u = ds/dt`` of its
reaching law (:mod:`.blocks.reaching`), which drives
:class:`smcgen.models.sliding_variable.SlidingVariable` (``ds/dt = u + xi``)::

    STA    u = -k1 sig(s)^(1/2) + omega,                domega/dt = -k2 sign(s)
    MSTA1  u = -k1 sig(s)^(1/2) - k2 s + omega,         domega/dt = -k3 sign(s)
    MSTA2  u = -k1 sig(s)^(1/2) - k2 s + omega,         domega/dt = -k3 sign(s) - k4 s
    FSTA   u = -k1 sig(s)^(1/2) - k2 sig(s)^p + omega,  domega/dt = -(k3/2) sign(s)

Gains (Section 3 gives FSTA k1 = k2 = k3 = 10, p = 1.5, k4 = 1, and says "the gains of the
corresponding positions are consistent"; docs/equations.md#s001-reaching-gains, confidence high): the sign gain of the
omega channel is 5 (= k3/2 of FSTA) in all four laws -- STA k1 = 10, k2 = 5; MSTA1 k1 = 10,
k2 = 10, k3 = 5; MSTA2 the same and k4 = 1.  omega(0) = 0 (Section 3).

Option ``u_limits`` (default None, as in Section 3): limits on u; while u is limited omega is
frozen when its update would drive u further out (docs/equations.md#sall-actuator-limits).

Option ``discretisation`` (default ``"explicit"``, the paper's): ``"implicit"`` takes the backward-Euler
step of the reaching law (:func:`.blocks.reaching.implicit_reaching`, Brogliato, Polyakov and Efimov 2020):
``u = ds/dt`` at ``(s_(k+1), omega_(k+1))`` of the one-step model ``s_(k+1) = s_k + Ts u`` (the plant's
``ds/dt = u + xi`` with ``xi = 0``), in closed form; FSTA's ``-k2 sig(s)^p`` stays explicit
(docs/equations.md#sall-implicit).  Option ``one_step`` (implicit only): ``"tde"`` (default): the one-step model adds the time-delay estimate
``xi_hat = (s_k - s_(k-1)) / Ts - u_(k-1)`` of the disturbance (0 at the first sample), so the step also
cancels the ``xi`` of the last sample (residual ``|s| ~ Ts^2 |dxi/dt|``); ``"nominal"``: ``xi = 0`` (residual
``|s| ~ Ts |xi|``, docs/implicit.md).

The laws act on ``s - s_ref`` with an exogenous ``s_ref`` (0 in Section 3, where ``s - 0.0`` is ``s``
bit for bit).  ``s_ref`` exists because the spine's closed-loop C template does not compile a law
without any exogenous input (``exo`` is an unused parameter under ``-Werror``).
"""
from __future__ import annotations

import dataclasses

import casadi as ca

from smcgen.core.law import Law, Option
from smcgen.core.params import Condition, Param, ParamSet, ParameterError, positive
from smcgen.core.symbolic import Signal
from smcgen.models.sliding_variable import S_RANGE, SlidingVariable

from smcgen.laws.blocks.memory import AntiWindup, backward_difference, check_limits, sample_index
from smcgen.laws.blocks.reaching import implicit_reaching, reaching_law, twisting_state
from smcgen.laws.blocks.switching import check_discretisation
from smcgen.laws.pda.analysis import ReachingLawAnalysis
from smcgen.laws.pda.implicit_analysis import ASSUMPTIONS as IMPLICIT_ASSUMPTIONS
from smcgen.laws.pda.implicit_analysis import conditions as implicit_conditions

__all__ = ["STAReaching", "MSTA1Reaching", "MSTA2Reaching", "FSTAReaching"]

INPUTS = (dataclasses.replace(SlidingVariable.outputs[0]),
          Signal("s_ref", "-", "target of the sliding variable (0 in Section 3)", range=S_RANGE,
                 range_reason="a target within the range of s"))
OUTPUTS = (Signal("u", "1/s", "reaching-law right-hand side ds/dt without the disturbance"),
           Signal("omega", "1/s", "super-twisting state omega"))


ONE_STEP = ("nominal", "tde")


def _k(name, default, eq, doc, source="paper"):
    return Param(name, default, unit="-", doc=doc, symbol=name, eq=eq, conditions=(positive(),), source=source)


class _Reaching(Law):
    case = "pda"
    inputs = INPUTS
    outputs = OUTPUTS
    kind = ""  # the reaching law of Table 1 (smcgen.laws.blocks.reaching.REACHING_LAWS)
    gains: tuple = ()
    option_docs = (Option("u_limits", "limits of u; none: not limited (docs/equations.md#sall-actuator-limits)"),
                   Option("discretisation", "explicit (forward Euler, the paper's) or implicit (backward-Euler reaching step, "
                          "docs/equations.md#sall-implicit)", applies=lambda o: o["discretisation"] != "explicit"),
                   Option("one_step", "one-step model of the implicit step: nominal (xi = 0) or tde (xi by time-delay estimation)",
                          applies=lambda o: o["discretisation"] == "implicit"))

    @classmethod
    def default_options(cls):
        return {"u_limits": None, "discretisation": "explicit", "one_step": "tde"}

    @property
    def assumptions(self):
        return IMPLICIT_ASSUMPTIONS if self.options["discretisation"] == "implicit" else ParamSet([])

    def analysis(self):
        """The sampled map of the explicit step (:class:`smcgen.laws.pda.analysis.ReachingLawAnalysis`); None for the implicit one."""
        if self.options["discretisation"] == "implicit":
            return None
        return ReachingLawAnalysis(self, self.plant or SlidingVariable())

    def conditions(self, values, assumptions=None):
        if self.options["discretisation"] != "implicit":
            return super().conditions(values, assumptions)
        return implicit_conditions(self, values, assumptions)  # derived on the step (laws/pda/implicit_analysis.py)

    def validate_options(self):
        self.options["u_limits"] = check_limits(self.title, "u_limits", self.options["u_limits"])
        check_discretisation(self.title, self.options["discretisation"])
        if self.options["one_step"] not in ONE_STEP:
            raise ParameterError(f"{self.title}: option one_step = {self.options['one_step']!r} violates one_step in {ONE_STEP}")

    def define(self, b):
        lim = self.options["u_limits"]
        aw = AntiWindup(b, lim)
        st = twisting_state(b, "omega")
        sigma = b.inp.s - b.inp.s_ref  # = s exactly when s_ref = 0
        gains = [b.p[g] for g in self.gains]
        u_prev = None
        if self.options["discretisation"] != "implicit":
            sdot, wdot = reaching_law(b, self.kind, sigma, st.omega, *gains)
        elif self.options["one_step"] == "tde":
            u_prev = b.state("u_prev", 1, 0.0, doc="applied u of the previous sample (time-delay estimate)")
            xi_hat = b.tag("xi_hat", ca.if_else(sample_index(b) >= 1, backward_difference(b, "s", sigma) - u_prev, 0.0),
                           eq="docs/equations.md#sall-implicit", doc="time-delay estimate of xi: (s_k - s_(k-1))/Ts - u_(k-1)",
                           role="estimate")
            sdot, wdot = implicit_reaching(b, self.kind, sigma, st.omega, *gains, drift=xi_hat)
        else:
            sdot, wdot = implicit_reaching(b, self.kind, sigma, st.omega, *gains)
        st.commit(wdot, aw, 1.0)  # u = ds/dt contains +omega
        aw.commit(sdot)
        if lim is not None:
            sdot = ca.fmin(ca.fmax(sdot, lim[0]), lim[1])
        if u_prev is not None:
            b.update("u_prev", sdot)
        b.output("u", sdot)
        b.output("omega", st.omega)


class STAReaching(_Reaching):
    """The STA reaching law of Table 1 on the sliding variable ds/dt = u + xi (Section 3)."""

    name = "pda_sta_reaching"
    title = "STA reaching law"
    source = "seed 001, Table 1 (ref. [41]), Section 3"
    kind = "sta"
    gains = ("k1", "k2")
    params = ParamSet([_k("k1", 10.0, "Table 1, Sec. 3", "gain of sig(s)^(1/2)"),
                       _k("k2", 5.0, "Table 1, Sec. 3 (docs/equations.md#s001-reaching-gains)", "omega sign gain (= k3/2 of FSTA)", "not from paper")])


class MSTA1Reaching(_Reaching):
    """The MSTA1 reaching law of Table 1 on the sliding variable ds/dt = u + xi (Section 3)."""

    name = "pda_msta1_reaching"
    title = "MSTA1 reaching law"
    source = "seed 001, Table 1 (ref. [40]), Section 3"
    kind = "msta1"
    gains = ("k1", "k2", "k3")
    params = ParamSet([_k("k1", 10.0, "Table 1, Sec. 3", "gain of sig(s)^(1/2)"),
                       _k("k2", 10.0, "Table 1, Sec. 3", "gain of s"),
                       _k("k3", 5.0, "Table 1, Sec. 3 (docs/equations.md#s001-reaching-gains)", "omega sign gain (= k3/2 of FSTA)", "not from paper")])


class MSTA2Reaching(_Reaching):
    """The MSTA2 reaching law of Table 1 on the sliding variable ds/dt = u + xi (Section 3)."""

    name = "pda_msta2_reaching"
    title = "MSTA2 reaching law"
    source = "seed 001, Table 1 (ref. [38]), Section 3"
    kind = "msta2"
    gains = ("k1", "k2", "k3", "k4")
    params = ParamSet([_k("k1", 10.0, "Table 1, Sec. 3", "gain of sig(s)^(1/2)"),
                       _k("k2", 10.0, "Table 1, Sec. 3", "gain of s"),
                       _k("k3", 5.0, "Table 1, Sec. 3 (docs/equations.md#s001-reaching-gains)", "omega sign gain (= k3/2 of FSTA)", "not from paper"),
                       _k("k4", 1.0, "Table 1, Sec. 3", "gain of s in domega/dt")])


class FSTAReaching(_Reaching):
    """The FSTA reaching law, Eq. (8) and Table 1, on the sliding variable ds/dt = u + xi (Section 3)."""

    name = "pda_fsta_reaching"
    title = "FSTA reaching law"
    source = "seed 001, Eq. (8), Table 1 (refs. [33, 34]), Section 3"
    kind = "fsta"
    gains = ("k1", "k2", "k3", "p")
    params = ParamSet([_k("k1", 10.0, "Eq. 8, Sec. 3", "gain of sig(s)^(1/2)"),
                       _k("k2", 10.0, "Eq. 8, Sec. 3", "gain of sig(s)^p"),
                       _k("k3", 10.0, "Eq. 8, Sec. 3", "omega sign gain is k3/2"),
                       Param("p", 1.5, unit="-", doc="power p > 1", symbol="p", eq="Eq. 8, Sec. 3", conditions=(Condition("> 1", lambda v: v > 1),))])


REACHING_CLASSES = {"sta": STAReaching, "msta1": MSTA1Reaching, "msta2": MSTA2Reaching, "fsta": FSTAReaching}
