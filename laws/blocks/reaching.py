"""Super-twisting-type reaching laws of seed 001 Table 1 and their discrete integrator.

Each law is written once as its right-hand side ``(ds/dt, domega/dt)`` without the disturbance::

    STA   [41]     ds/dt = -k1 sig(s)^(1/2)                   + omega,  domega/dt = -k2 sign(s)
    MSTA1 [40]     ds/dt = -k1 sig(s)^(1/2) - k2 s            + omega,  domega/dt = -k3 sign(s)
    MSTA2 [38]     ds/dt = -k1 sig(s)^(1/2) - k2 s            + omega,  domega/dt = -k3 sign(s) - k4 s
    FSTA  [33,34]  ds/dt = -k1 sig(s)^(1/2) - k2 sig(s)^p     + omega,  domega/dt = -(k3/2) sign(s)   (Eq. 8)

(``sig(s)^a = |s|^a sign(s)``, ``sign(0) = 0``).  The reaching-law study of Section 3 applies the
``ds/dt`` part as the input of :class:`smcgen.models.sliding_variable.SlidingVariable`; the
controllers of Eqs. (15)-(19) put ``-ds/dt`` (the reaching term) into ``u / Mbar``.  The gains may be
time-varying expressions (adaptive k1_hat, k3_hat, rho_hat, k2_hat).

The right-hand sides :func:`sta`, :func:`msta1`, :func:`msta2`, :func:`fsta` are helpers of
expressions or numbers; the block :func:`reaching_law` evaluates one of them in a law and tags its
result.  :func:`twisting_state` holds ``omega`` as a state slot and advances it by forward Euler,
``omega_(k+1) = omega_k + Ts domega/dt_k``; the step uses ``omega_k``.

:func:`implicit_reaching` is the backward-Euler (implicit) step of the same right-hand sides
(Brogliato, Polyakov and Efimov, IEEE TAC 2020; docs/equations.md#sall-implicit).  With the one-step
model ``s_(k+1) = s_k + Ts ds/dt`` the implicit Euler step of ``ds/dt = -k1 sig(s)^(1/2) - ks s + omega + f``,
``domega/dt = -kw v - k4 s``, ``v in Sgn(s)``, evaluated at ``(s_(k+1), omega_(k+1))``, is the scalar inclusion::

    a s_(k+1) + c sig(s_(k+1))^(1/2) + d Sgn(s_(k+1))  contains  z,
    a = 1 + Ts ks + Ts^2 k4,  c = Ts k1,  d = Ts^2 kw,  z = s_k + Ts (omega_k + f_k)

whose one solution is :func:`sta_inclusion`: ``s_(k+1) = 0`` and ``v = z / d`` where ``|z| <= d``, else
``sig(s_(k+1))^(1/2) = sign(z) r`` with ``a r^2 + c r = |z| - d`` (r >= 0) and ``v = sign(z)``.  Terms with no
closed form are explicit (evaluated at k, inside ``f``): FSTA's ``-k2 sig(s)^p``; adaptive gains are
their values at k.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from smcgen.core.params import ParameterError
from smcgen.core.symbolic import sig
from smcgen.laws.blocks.powers import check_powers, sig_powers

__all__ = ["sta", "msta1", "msta2", "fsta", "reaching_law", "TwistingState", "twisting_state", "sta_inclusion",
           "implicit_coefficients", "implicit_reaching"]


def sta(s, omega, k1, k2):
    """STA of Table 1 (ref. [41]): ``(ds/dt, domega/dt)``.

    Parameters
    ----------
    s, omega : casadi.SX or float
        Sliding variable and super-twisting state.
    k1, k2 : casadi.SX or float
        Gains.
    """
    return -k1 * sig(s, 0.5) + omega, -k2 * ca.sign(s)


def msta1(s, omega, k1, k2, k3):
    """MSTA1 of Table 1 (ref. [40]): ``(ds/dt, domega/dt)``.

    Parameters
    ----------
    s, omega : casadi.SX or float
        Sliding variable and super-twisting state.
    k1, k2, k3 : casadi.SX or float
        Gains.
    """
    return -k1 * sig(s, 0.5) - k2 * s + omega, -k3 * ca.sign(s)


def msta2(s, omega, k1, k2, k3, k4):
    """MSTA2 of Table 1 (ref. [38]): ``(ds/dt, domega/dt)``.

    Parameters
    ----------
    s, omega : casadi.SX or float
        Sliding variable and super-twisting state.
    k1, k2, k3, k4 : casadi.SX or float
        Gains.
    """
    return -k1 * sig(s, 0.5) - k2 * s + omega, -k3 * ca.sign(s) - k4 * s


def fsta(s, omega, k1, k2, k3, p, powers: str = "pow"):
    """FSTA of Table 1 / Eq. (8): ``(ds/dt, domega/dt)``.

    Parameters
    ----------
    s, omega : casadi.SX or float
        Sliding variable and super-twisting state.
    k1, k2, k3 : casadi.SX or float
        Gains (the omega channel's sign gain is k3/2).
    p : casadi.SX or float
        Power of the fixed-time term, p > 1.
    powers : {"pow", "exp_log", "fixed"}, optional
        Reading of ``sig(s)^p`` (:mod:`.powers`); ``sig(s)^(1/2)`` is ``sqrt`` in every reading.
    """
    if powers == "pow":
        return -k1 * sig(s, 0.5) - k2 * sig(s, p) + omega, -(k3 / 2.0) * ca.sign(s)
    half, sp_ = sig_powers(s, (0.5, p), powers)
    return -k1 * half - k2 * sp_ + omega, -(k3 / 2.0) * ca.sign(s)


REACHING_LAWS = {"sta": sta, "msta1": msta1, "msta2": msta2, "fsta": fsta}
REACHING_EQ = {"sta": "Table 1 (ref. [41])", "msta1": "Table 1 (ref. [40])", "msta2": "Table 1 (ref. [38])", "fsta": "Eq. 8"}


def reaching_law(b, kind: str, s, omega, *gains, powers: str = "pow"):
    """The reaching law ``kind`` of Table 1 at ``(s, omega)``: ``(ds/dt, domega/dt)``; tags ``sdot``, ``omega_dot``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    kind : {"sta", "msta1", "msta2", "fsta"}
        Which law (:data:`REACHING_LAWS`).
    s, omega : casadi.SX
        Sliding variable and super-twisting state.
    *gains : casadi.SX
        The law's gains in the order of its right-hand side (e.g. ``k1, k2, k3, p`` for FSTA).
    powers : {"pow", "exp_log", "fixed"}, optional
        Reading of FSTA's ``sig(s)^p`` (:mod:`.powers`); the other laws have no such power.

    Examples
    --------
    The super-twisting law ``ds/dt = -k1 |s|^(1/2) sign(s) + omega``, ``domega/dt = -k2 sign(s)``:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.reaching import reaching_law
    >>> class Sta(Law):
    ...     inputs, outputs = (Signal("s"), Signal("omega")), (Signal("sdot"), Signal("wdot"))
    ...     def define(self, b):
    ...         sdot, wdot = reaching_law(b, "sta", b.inp.s, b.inp.omega, 2.0, 3.0)
    ...         b.output("sdot", sdot)
    ...         b.output("wdot", wdot)
    >>> Sta(Ts=0.1).instance().step(s=4.0, omega=1.0)
    {'sdot': -3.0, 'wdot': -3.0}
    """
    if kind not in REACHING_LAWS:
        raise ParameterError(f"reaching_law: kind = {kind!r} violates kind in {tuple(REACHING_LAWS)} (Table 1)")
    check_powers("reaching_law", powers)
    # the reading of the power is passed only when it is not the default, so a right-hand side registered in
    # REACHING_LAWS with the Table-1 signature alone keeps working
    sdot, wdot = REACHING_LAWS[kind](s, omega, *gains, **({"powers": powers} if kind == "fsta" and powers != "pow" else {}))
    eq = REACHING_EQ[kind]
    b.tag("sdot", sdot, eq=eq, doc=f"{kind.upper()} reaching law ds/dt without the disturbance", role="switching")
    b.tag("omega_dot", wdot, eq=eq, doc=f"{kind.upper()} rate of the super-twisting state", role="adaptation")
    return sdot, wdot


@dataclass
class TwistingState:
    """The super-twisting state ``omega`` (returned by :func:`twisting_state`).

    Attributes
    ----------
    b : StepBuilder
        The law's builder (the update goes through it).
    name : str
        The slot.
    omega : casadi.SX
        ``omega_k``, the value this sample uses.
    """

    b: object
    name: str
    omega: ca.SX

    def commit(self, omega_dot, aw=None, push_gain=None) -> None:
        """Advance ``omega`` by forward Euler, ``omega_(k+1) = omega_k + Ts omega_dot``; call once.

        Parameters
        ----------
        omega_dot : casadi.SX
            ``domega/dt`` at this sample.
        aw : AntiWindup, optional
            The law's :class:`~.memory.AntiWindup`: the update goes through it (frozen while it
            winds up).
        push_gain : casadi.SX, optional
            With ``aw``: the push is ``push_gain * domega/dt`` (the sign of omega's effect on the control).
        """
        nxt = self.omega + self.b.Ts * omega_dot
        if aw is None:
            self.b.update(self.name, nxt)
        else:
            aw.update(self.name, self.omega, nxt, None if push_gain is None else push_gain * omega_dot)


def twisting_state(b, name: str = "omega", init: float | str = 0.0) -> TwistingState:
    """The super-twisting integral state ``omega`` in the slot ``name``; the law commits its rate.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str, optional
        Slot and tag name.
    init : float or str, optional
        ``omega(0)``: a number or the name of a tunable parameter.

    Examples
    --------
    >>> import casadi as ca
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.reaching import twisting_state
    >>> class Twist(Law):
    ...     inputs, outputs = (Signal("s"),), (Signal("omega"),)
    ...     def define(self, b):
    ...         w = twisting_state(b, "omega")
    ...         b.output("omega", w.omega)
    ...         w.commit(-2.0 * ca.sign(b.inp.s))
    >>> ref = Twist(Ts=0.5).instance()
    >>> [ref.step(s=v)["omega"] for v in (1.0, 1.0, -1.0, -1.0)]
    [0.0, -1.0, -2.0, -1.0]
    """
    omega = b.state(name, 1, init, doc="super-twisting integral state omega (forward Euler)")
    b.tag(name, omega, eq="docs/equations.md#sall-discretisation", doc="super-twisting state (forward Euler)",
          role="intermediate")
    return TwistingState(b, name, omega)


def sta_inclusion(z, a, c, d):
    """The one solution ``(s, r, v)`` of ``a s + c sig(s)^(1/2) + d v = z``, ``v in Sgn(s)`` (a, c, d > 0).

    ``v = clip(z / d, -1, 1)``; ``r = 2 m / (c + sqrt(c^2 + 4 a m))`` with ``m = max(|z| - d, 0)`` is the
    non-negative root of ``a r^2 + c r = m`` written without cancellation; ``sig(s)^(1/2) = sign(z) r`` and
    ``s = sign(z) r^2`` (docs/equations.md#sall-implicit).

    Parameters
    ----------
    z : casadi.SX or float
        The right-hand side (the explicit part of the step).
    a, c, d : casadi.SX or float
        Coefficients of ``s``, ``sig(s)^(1/2)`` and ``Sgn(s)``; ``a > 0``, ``c > 0``, ``d > 0``.

    Returns
    -------
    tuple
        ``(s, sig(s)^(1/2), v)``.
    """
    m = ca.fmax(ca.fabs(z) - d, 0.0)
    r = 2.0 * m / (c + ca.sqrt(c * c + 4.0 * a * m))
    sz = ca.sign(z)
    return sz * r * r, sz * r, ca.fmin(ca.fmax(z / d, -1.0), 1.0)


def implicit_coefficients(kind, s, gains, powers: str = "pow"):
    """``(k1, ks, kw, k4, f)`` of the implicit step of the Table-1 law ``kind`` (module docstring).

    ``k1`` multiplies ``sig(s)^(1/2)`` and ``ks`` s in ds/dt, ``kw`` the sign and ``k4`` s in domega/dt;
    ``f`` is the explicit term of ds/dt at ``s`` (FSTA's ``-k2 sig(s)^p``, else 0).

    Parameters
    ----------
    kind : {"sta", "msta1", "msta2", "fsta"}
        Which law.
    s : casadi.SX or float
        ``s_k`` (for ``f``).
    gains : sequence
        The law's gains in the order of its right-hand side.
    powers : {"pow", "exp_log", "fixed"}, optional
        Reading of FSTA's ``sig(s)^p`` (:mod:`.powers`).
    """
    if kind == "sta":
        k1, k2 = gains
        return k1, 0.0, k2, 0.0, 0.0
    if kind == "msta1":
        k1, k2, k3 = gains
        return k1, k2, k3, 0.0, 0.0
    if kind == "msta2":
        k1, k2, k3, k4 = gains
        return k1, k2, k3, k4, 0.0
    k1, k2, k3, p = gains  # fsta: the fixed-time term -k2 sig(s)^p has no closed form: explicit at k
    return k1, 0.0, k3 / 2.0, 0.0, -k2 * (sig(s, p) if check_powers("implicit_coefficients", powers) == "pow"
                                          else sig_powers(s, (p,), powers)[0])


def implicit_reaching(b, kind: str, s, omega, *gains, drift=0.0, powers: str = "pow"):
    """Backward-Euler step of the reaching law ``kind``: ``(ds/dt, domega/dt)``; tags ``z_step``, ``v_step``, ``s_next``, ``sdot``, ``omega_dot``.

    ``ds/dt`` is the right-hand side at ``(s_(k+1), omega_(k+1))`` of the inclusion solved by
    :func:`sta_inclusion` (module docstring), so ``s_k + Ts ds/dt = s_(k+1)`` for the one-step model
    ``s_(k+1) = s_k + Ts (ds/dt + drift)``; ``domega/dt = (omega_(k+1) - omega_k) / Ts`` is what
    :meth:`TwistingState.commit` integrates.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    kind : {"sta", "msta1", "msta2", "fsta"}
        Which law (:data:`REACHING_LAWS`).
    s, omega : casadi.SX
        ``s_k`` and ``omega_k``.
    *gains : casadi.SX
        The law's gains in the order of its right-hand side (as :func:`reaching_law`).
    drift : casadi.SX or float, optional
        The rest of the one-step model's ds/dt at k (0 when the law's equivalent control cancels it).
    powers : {"pow", "exp_log", "fixed"}, optional
        Reading of FSTA's explicit ``sig(s)^p`` (:mod:`.powers`).

    Returns
    -------
    tuple
        ``(ds/dt, domega/dt)``: the reaching term and the rate that advances omega to ``omega_(k+1)``.

    Examples
    --------
    The backward-Euler super-twisting step lands on ``s = 0`` exactly once the sliding variable is small
    enough (no chattering), and only moves towards it from farther away:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.reaching import implicit_reaching
    >>> class Sta(Law):
    ...     inputs, outputs = (Signal("s"), Signal("omega")), (Signal("s_next"),)
    ...     def define(self, b):
    ...         implicit_reaching(b, "sta", b.inp.s, b.inp.omega, 2.0, 3.0)
    ...         b.output("s_next", next(t.expr for t in b.tags if t.name == "s_next"))
    >>> ref = Sta(Ts=0.01).instance()
    >>> ref.step(s=1e-4, omega=0.0)["s_next"], ref.step(s=1.0, omega=0.0)["s_next"] > 0
    (0.0, True)
    """
    if kind not in REACHING_LAWS:
        raise ParameterError(f"implicit_reaching: kind = {kind!r} violates kind in {tuple(REACHING_LAWS)} (Table 1)")
    h = b.Ts
    k1, ks, kw, k4, f = implicit_coefficients(kind, s, gains, powers)
    z = b.tag("z_step", s + h * (omega + f + drift), eq="docs/equations.md#sall-implicit",
              doc="implicit step: right-hand side z = s_k + Ts (omega_k + f_k + drift) of the inclusion", role="intermediate")
    s1, sq1, v = sta_inclusion(z, 1.0 + h * ks + h * h * k4, h * k1, h * h * kw)
    v = b.tag("v_step", v, eq="docs/equations.md#sall-implicit", doc="implicit step: selected sign v = clip(z / d, -1, 1)",
              role="intermediate")
    b.tag("s_next", s1, eq="docs/equations.md#sall-implicit", doc="implicit step: predicted s_(k+1) of the one-step model",
          role="intermediate")
    wdot = -kw * v - k4 * s1
    w1 = omega + h * wdot
    sdot = -k1 * sq1 - ks * s1 + w1 + f
    eq = REACHING_EQ[kind] + ", implicit"
    b.tag("sdot", sdot, eq=eq, doc=f"{kind.upper()} reaching law ds/dt at (s_(k+1), omega_(k+1)) (backward Euler)", role="switching")
    b.tag("omega_dot", wdot, eq=eq, doc=f"{kind.upper()} rate of the super-twisting state at k+1 (backward Euler)", role="adaptation")
    return sdot, wdot
