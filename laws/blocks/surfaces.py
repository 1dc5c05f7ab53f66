"""Sliding surfaces of seed 000.

* :func:`gtsm_surface` -- global terminal sliding surface, seed 000 Eq. (65)
* :func:`gfoftsm_surface` -- global fractional-order fast terminal sliding surface, seed 000 Eq. (30)

Each tags its value ``s`` (role ``sliding_variable``) and its integrand.
"""
from __future__ import annotations

from smcgen.core.symbolic import sig
from smcgen.laws.blocks.fractional import fractional_derivative
from smcgen.laws.blocks.memory import hold_first, integrate_aw

__all__ = ["gtsm_surface", "gfoftsm_surface"]


def gtsm_surface(b, name: str, e, mu, n_over_m, aw=None, push_gain=None):
    """``s = e + int_0^t mu sig(e)^(n/m) dtau - e(0)`` (seed 000 Eq. 65; ``sig`` keeps the sign for even n).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slots ``<name>_e0`` (e(0)) and ``<name>_int`` (the integral).
    e : casadi.SX
        The tracking error.
    mu : casadi.SX
        Terminal gain.
    n_over_m : casadi.SX
        Terminal exponent n/m.
    aw : AntiWindup, optional
        The law's :class:`~.memory.AntiWindup`: the surface integral is frozen while it winds up.
    push_gain : casadi.SX, optional
        The sign of the integral's effect on the control (e.g. ``1/chi``).

    Returns
    -------
    (casadi.SX, casadi.SX)
        ``s`` and the integrand ``mu sig(e)^(n/m)``.

    Examples
    --------
    With a constant error e = 1 (mu = 2, n/m = 1) the surface is the integral alone, growing by
    ``Ts mu sig(e)^(n/m) = 1`` each sample (the backward rectangle includes the current sample):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.surfaces import gtsm_surface
    >>> class Surface(Law):
    ...     inputs, outputs = (Signal("e"),), (Signal("s"),)
    ...     def define(self, b):
    ...         s, _ = gtsm_surface(b, "gtsm", b.inp.e, 2.0, 1.0)
    ...         b.output("s", s)
    >>> ref = Surface(Ts=0.5).instance()
    >>> [ref.step(e=1.0)["s"] for _ in range(3)]
    [1.0, 2.0, 3.0]
    """
    e0 = hold_first(b, f"{name}_e0", e)
    term = b.tag(f"{name}_term", mu * sig(e, n_over_m), eq="Eq. 65", doc="integrand mu sig(e)^(n/m)", role="surface_term")
    s = e + integrate_aw(b, f"{name}_int", term, aw, push_gain) - e0
    return b.tag("s", s, eq="Eq. 65", doc="sliding variable e + int mu sig(e)^(n/m) - e(0)", role="sliding_variable"), term


def gfoftsm_surface(b, name: str, e, eta, Upsilon, iota, p_over_q, phi: float, L: int, fractional: str = "gl",
                    N: int = 4, band: tuple[float, float] = (1e-2, 1e3), aw=None, push_gain=None):
    """GFOFTSMS, seed 000 Eq. (30)::

        s = eta e + int_0^t Upsilon [ D^phi e + (1/iota) sig(e)^(p/q) ] dtau - eta e(0)

    The integral is the backward rectangle rule at Ts; ``D^phi`` is Grunwald-Letnikov with memory
    ``L`` (default), with ``fractional="oustaloup"`` the Oustaloup approximation of order ``N`` on
    ``band`` rad/s (:mod:`.oustaloup`), with ``fractional="soe"`` or an :class:`.soe.SOE` the GL
    operator with a sum-of-exponentials tail (:mod:`.soe`).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slots ``<name>_e0``, ``<name>_De_*`` and ``<name>_int``.
    e : casadi.SX
        The tracking error.
    eta, Upsilon, iota : casadi.SX
        Surface gains of Eq. (30).
    p_over_q : casadi.SX
        Terminal exponent p/q.
    phi : float
        Fractional order (structural).
    L : int
        Grunwald-Letnikov memory [samples] (``fractional="gl"``; the window of ``"soe"``).
    fractional : {"gl", "oustaloup", "soe"} or SOE, optional
        Method of ``D^phi`` (:func:`smcgen.laws.blocks.fractional.fractional_derivative`).
    N : int, optional
        Oustaloup zero/pole pairs (``fractional="oustaloup"``).
    band : (float, float), optional
        Oustaloup band [rad/s] (``fractional="oustaloup"``).
    aw : AntiWindup, optional
        The law's :class:`~.memory.AntiWindup`: the surface integral is frozen while it winds up.
    push_gain : casadi.SX, optional
        The sign of the integral's effect on the control (e.g. ``1/chi``).

    Returns
    -------
    (casadi.SX, casadi.SX)
        ``s`` and the bracket ``Upsilon [D^phi e + (1/iota) sig(e)^(p/q)]``.

    Examples
    --------
    With a constant error e = 1 (eta = Upsilon = iota = p/q = 1, phi = 1/2) the surface is the integral of the
    bracket, ``Ts (D^phi e + sig(e)^(p/q) / iota)`` per sample; the Grunwald-Letnikov ``D^(1/2)`` of 1 at
    Ts = 0.01 is 10, 5, 3.75 on the first three samples, so s = 0.11, 0.17, 0.2175:

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.surfaces import gfoftsm_surface
    >>> class Surface(Law):
    ...     inputs, outputs = (Signal("e"),), (Signal("s"),)
    ...     def define(self, b):
    ...         s, _ = gfoftsm_surface(b, "gfo", b.inp.e, 1.0, 1.0, 1.0, 1.0, 0.5, L=100)
    ...         b.output("s", s)
    >>> law = Surface(Ts=0.01)
    >>> [sl.name for sl in law.slots]
    ['k', 'gfo_e0', 'gfo_De_hist', 'gfo_int']
    >>> ref = law.instance()
    >>> [round(ref.step(e=1.0)["s"], 6) for _ in range(3)]
    [0.11, 0.17, 0.2175]
    """
    e0 = hold_first(b, f"{name}_e0", e)
    frac = fractional_derivative(b, f"{name}_De", e, phi, L, method=fractional, N=N, band=band)
    bracket = b.tag(f"{name}_bracket", Upsilon * (frac + sig(e, p_over_q) / iota), eq="Eq. 30",
                    doc="bracket Upsilon [D^phi e + sig(e)^(p/q) / iota]", role="surface_term")
    s = eta * e + integrate_aw(b, f"{name}_int", bracket, aw, push_gain) - eta * e0
    return b.tag("s", s, eq="Eq. 30", doc="sliding variable eta e + int bracket - eta e(0)", role="sliding_variable"), bracket
