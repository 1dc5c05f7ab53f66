"""Fractional super-twisting switching pieces, seed 002 Eqs. (20)-(22) (element-wise per channel)::

    Omega1(s) = zeta1 sig(s)^0.5 + zeta2 sig(s)^alpha                                         (21)
    Omega2(s) = Omega1'(s) Omega1(s)
              = 0.5 zeta1^2 sign(s) + (0.5 + alpha) zeta1 zeta2 sig(s)^(alpha - 0.5)
                + alpha zeta2^2 sig(s)^(2 alpha - 1)                                           (22)

Omega2 is bounded at s = 0 only for alpha >= 0.5 (the paper uses alpha = 0.9).

:func:`implicit_switching` is the backward-Euler step of one channel's switching term
``-sigma1 Omega1(s) - sigma2 int Omega2(s) dt`` (docs/equations.md#sall-implicit): the super-twisting core
``zeta1 sig(s)^0.5`` and Omega2's ``0.5 zeta1^2 sign(s)`` implicit in closed form
(:func:`.reaching.sta_inclusion`), the fractional powers ``sig(s)^alpha``, ``sig(s)^(alpha - 0.5)``,
``sig(s)^(2 alpha - 1)`` (no closed form) and the gains explicit, at k.
"""
from __future__ import annotations

import casadi as ca

from smcgen.core.symbolic import sig
from smcgen.laws.blocks.reaching import sta_inclusion

__all__ = ["omega1", "omega2", "adaptive_sigma1", "implicit_switching"]


def omega1(b, name: str, s, zeta1, zeta2, alpha):
    """``Omega1(s) = zeta1 sig(s)^0.5 + zeta2 sig(s)^alpha`` (seed 002 Eq. 21); tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Tag name (one per channel, e.g. ``"Omega1_1"``).
    s : casadi.SX
        The channel's sliding variable.
    zeta1, zeta2, alpha : casadi.SX
        Gains and fractional power of Eq. (21).

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.super_twisting import omega1
    >>> class Om(Law):
    ...     inputs, outputs = (Signal("s"),), (Signal("Omega1"),)
    ...     def define(self, b):
    ...         b.output("Omega1", omega1(b, "Omega1", b.inp.s, 2.0, 1.0, 1.5))
    >>> ref = Om(Ts=0.1).instance()
    >>> [ref.step(s=v)["Omega1"] for v in (4.0, -4.0)]
    [12.0, -12.0]
    """
    return b.tag(name, zeta1 * sig(s, 0.5) + zeta2 * sig(s, alpha), eq="Eq. 21",
                 doc="super-twisting term zeta1 sig(s)^0.5 + zeta2 sig(s)^alpha", role="switching")


def omega2(b, name: str, s, zeta1, zeta2, alpha):
    """``Omega2(s) = Omega1'(s) Omega1(s)`` written out (seed 002 Eq. 22); tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Tag name (one per channel, e.g. ``"Omega2_1"``).
    s : casadi.SX
        The channel's sliding variable.
    zeta1, zeta2, alpha : casadi.SX
        Gains and fractional power of Eq. (21).

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.super_twisting import omega2
    >>> class Om2(Law):
    ...     inputs, outputs = (Signal("s"),), (Signal("Omega2"),)
    ...     def define(self, b):
    ...         b.output("Omega2", omega2(b, "Omega2", b.inp.s, 2.0, 1.0, 1.5))
    >>> Om2(Ts=0.1).instance().step(s=4.0)
    {'Omega2': 42.0}
    """
    return b.tag(name, 0.5 * zeta1 * zeta1 * ca.sign(s) + (0.5 + alpha) * zeta1 * zeta2 * sig(s, alpha - 0.5)
                 + alpha * zeta2 * zeta2 * sig(s, 2.0 * alpha - 1.0), eq="Eq. 22",
                 doc="integrated super-twisting term Omega1'(s) Omega1(s)", role="switching")


def adaptive_sigma1(b, name, s, sigma_min, omega_thr, mu1, aw=None):
    """Section IV.B.1 rule: ``dsigma1/dt = +mu1`` if ``sigma1 <= sigma_min`` or ``|s| >= omega1``, else ``-mu1``.

    Explicit Euler at Ts; ``sigma1(0) = sigma_min`` (not given by the paper).  Tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot and tag name.
    s : casadi.SX
        The channel's sliding variable.
    sigma_min : str or float
        The floor: the name of a tunable parameter (also the initial value) or a number.
    omega_thr : casadi.SX
        The ``|s|`` threshold omega1.
    mu1 : casadi.SX
        Adaptation rate.
    aw : AntiWindup, optional
        The law's :class:`~.memory.AntiWindup`: an adaptive gain, frozen while the control is limited.

    Returns
    -------
    casadi.SX
        The gain used at this sample (the stored one); its update is scheduled.

    Examples
    --------
    The gain grows at ``mu1`` while ``|s|`` is at or above the threshold, and falls back towards its floor below it:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.super_twisting import adaptive_sigma1
    >>> class Adapt(Law):
    ...     inputs, outputs = (Signal("s"),), (Signal("sigma1"),)
    ...     def define(self, b):
    ...         b.output("sigma1", adaptive_sigma1(b, "sigma1", b.inp.s, 1.0, 0.5, 2.0))
    >>> ref = Adapt(Ts=0.5).instance()
    >>> [ref.step(s=v)["sigma1"] for v in (1.0, 1.0, 1.0, 0.1, 0.1, 0.1)]
    [1.0, 2.0, 3.0, 4.0, 3.0, 2.0]
    """
    sg = b.state(name, 1, sigma_min if isinstance(sigma_min, str) else float(sigma_min),
                 doc="adaptive super-twisting gain sigma1 (Sec. IV.B.1)")
    smin = b.p[sigma_min] if isinstance(sigma_min, str) else sigma_min
    grow = ca.logic_or(sg <= smin, ca.fabs(s) >= omega_thr)
    nxt = sg + b.Ts * ca.if_else(grow, mu1, -mu1)
    if aw is None:
        b.update(name, nxt)
    else:
        aw.update(name, sg, nxt)
    return b.tag(name, sg, eq="Sec. IV.B.1", doc="adaptive super-twisting gain sigma1", role="adaptive_gain")


def implicit_switching(b, name: str, s, I_prev, zeta1, zeta2, alpha, sigma1, sigma2):
    """Backward-Euler step of ``sw = -sigma1 Omega1(s) - sigma2 I``, ``dI/dt = Omega2(s)`` for one channel.

    With the one-step model ``s_(k+1) = s_k + Ts sw`` (Eq. 25 without the estimation error) and
    ``rest = (0.5 + alpha) zeta1 zeta2 sig(s_k)^(alpha - 0.5) + alpha zeta2^2 sig(s_k)^(2 alpha - 1)``,
    ``f = -sigma1 zeta2 sig(s_k)^alpha`` explicit::

        s_(k+1) + Ts sigma1 zeta1 sig(s_(k+1))^0.5 + Ts^2 sigma2 (zeta1^2 / 2) Sgn(s_(k+1))
            contains  z = s_k + Ts (-sigma2 I_(k-1) + f - Ts sigma2 rest)

    solved by :func:`.reaching.sta_inclusion` (``v`` the selected sign); then
    ``Omega2 = (zeta1^2 / 2) v + rest``, ``I_k = I_(k-1) + Ts Omega2`` and
    ``sw = -sigma1 zeta1 sig(s_(k+1))^0.5 + f - sigma2 I_k`` (so ``s_k + Ts sw = s_(k+1)``).  Tags
    ``<name>_z``, ``<name>_v``, ``<name>_s_next``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Tag prefix (one per channel).
    s : casadi.SX
        ``s_k`` of the channel.
    I_prev : casadi.SX
        ``I_(k-1)``, the stored integral of Omega2.
    zeta1, zeta2, alpha : casadi.SX
        Gains and fractional power of Eq. (21).
    sigma1, sigma2 : casadi.SX
        The switching gains at k (> 0).

    Returns
    -------
    tuple
        ``(sw, Omega1, Omega2, I_k)``: the switching term, Omega1 with its square-root term at k+1,
        the Omega2 the integral advances by, and the integral.

    Examples
    --------
    On the surface with no integral there is nothing to switch:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.super_twisting import implicit_switching
    >>> class Sw(Law):
    ...     inputs, outputs = (Signal("s"), Signal("I")), (Signal("sw"), Signal("I_k"))
    ...     def define(self, b):
    ...         sw, _, _, I_k = implicit_switching(b, "sw", b.inp.s, b.inp.I, 1.0, 0.5, 1.5, 2.0, 1.0)
    ...         b.output("sw", sw)
    ...         b.output("I_k", I_k)
    >>> Sw(Ts=0.01).instance().step(s=0.0, I=0.0)
    {'sw': -0.0, 'I_k': 0.0}
    """
    h = b.Ts
    rest = (0.5 + alpha) * zeta1 * zeta2 * sig(s, alpha - 0.5) + alpha * zeta2 * zeta2 * sig(s, 2.0 * alpha - 1.0)
    sa = zeta2 * sig(s, alpha)
    z = b.tag(f"{name}_z", s + h * (-sigma2 * I_prev - sigma1 * sa - h * sigma2 * rest), eq="docs/equations.md#sall-implicit",
              doc="implicit step: right-hand side z of the inclusion", role="intermediate")
    s1, sq1, v = sta_inclusion(z, 1.0, h * sigma1 * zeta1, h * h * sigma2 * (0.5 * zeta1 * zeta1))
    v = b.tag(f"{name}_v", v, eq="docs/equations.md#sall-implicit", doc="implicit step: selected sign v = clip(z / d, -1, 1)",
              role="intermediate")
    b.tag(f"{name}_s_next", s1, eq="docs/equations.md#sall-implicit", doc="implicit step: predicted s_(k+1) of the one-step model",
          role="intermediate")
    o1 = zeta1 * sq1 + sa
    o2 = 0.5 * zeta1 * zeta1 * v + rest
    I_k = I_prev + h * o2
    return -sigma1 * o1 - sigma2 * I_k, o1, o2, I_k
