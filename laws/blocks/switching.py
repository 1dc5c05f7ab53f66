"""Switching functions: sign and boundary-layer saturations (seed 000, Case I).

:func:`sign`, :func:`sat_paper` and :func:`sat_linear` are helpers of expressions; the block
:func:`switching_function` picks one for a law (a structural option) and tags it ``sw``.

``discretisation="implicit"`` replaces the explicit ``sign(s_k)`` by the backward-Euler value of the
set-valued sign (Acary and Brogliato 2010, docs/equations.md#sall-implicit): with the one-step model
``s_(k+1) = s_free - Ts g v`` (``s_free`` the predicted s without the switching term, ``g > 0`` the
gain of ``-sw`` in ds/dt) the inclusion ``v in Sgn(s_(k+1))`` has the one solution
``v = clip(s_free / (Ts g), -1, 1)`` (:func:`implicit_sign`).
"""
from __future__ import annotations

import casadi as ca

from smcgen.core.params import ParameterError

__all__ = ["check_discretisation", "implicit_sign", "sign", "sat_paper", "sat_linear", "switching_function"]

SWITCHING_FUNCTIONS = ("sign", "sat", "sat_linear")
DISCRETISATIONS = ("explicit", "implicit")
IMPLICIT_EQ = "docs/equations.md#sall-implicit"


def check_discretisation(owner: str, value) -> str:
    """``value`` if it is one of :data:`DISCRETISATIONS`, else a :class:`ParameterError` naming it.

    Parameters
    ----------
    owner : str
        The law's title (first word of the message).
    value : object
        The option's value.
    """
    if value not in DISCRETISATIONS:
        raise ParameterError(f"{owner}: option discretisation = {value!r} violates discretisation in {DISCRETISATIONS}")
    return value


def implicit_sign(s_free, gain_Ts, Delta=None):
    """Backward-Euler sign: the ``v in Sgn(s_free - gain_Ts v)`` of the one-step model, ``clip(s_free / gain_Ts, -1, 1)``.

    With a boundary layer ``Delta`` (the switching function ``sat_linear``) the backward-Euler value of
    ``v = clip(s_(k+1) / Delta, -1, 1)`` is ``clip(s_free / (Delta + gain_Ts), -1, 1)``.

    ``s_(k+1) = s_free - gain_Ts v`` with ``v in Sgn(s_(k+1))`` (``Sgn(0) = [-1, 1]``) is solved by
    ``v = sign(s_free)`` where ``|s_free| > gain_Ts`` (then ``s_(k+1) = s_free - gain_Ts sign(s_free)``
    keeps the sign of ``s_free``) and by ``v = s_free / gain_Ts`` otherwise (``s_(k+1) = 0``): the
    projection of ``s_free / gain_Ts`` onto ``[-1, 1]`` (docs/equations.md#sall-implicit).

    Parameters
    ----------
    s_free : casadi.SX or float
        The predicted sliding variable at k+1 without the switching term.
    gain_Ts : casadi.SX or float
        ``Ts g`` with ``g > 0`` the gain of ``-v`` in ds/dt.
    Delta : casadi.SX or float, optional
        Boundary-layer width of ``sat_linear`` (none: the sign).
    """
    den = gain_Ts if Delta is None else Delta + gain_Ts
    return ca.fmin(ca.fmax(s_free / den, -1.0), 1.0)
SWITCHING_EQ = {"sign": "docs/equations.md#sall-conventions", "sat": "docs/equations.md#s000-sat",
                "sat_linear": "docs/equations.md#s000-sat"}


def sign(s):
    """``sign(s)`` with ``sign(0) = 0`` (docs/equations.md#sall-conventions).

    Parameters
    ----------
    s : casadi.SX or float
        The argument.
    """
    return ca.sign(s)


def sat_paper(s, varpi, Delta):
    """Seed 000 Case I saturation (reconstruction, docs/equations.md#s000-sat, confidence low)::

        sat(s) = sign(s)                    |s| >  Delta
               = varpi s / (varpi |s| + Delta)   |s| <= Delta

    Parameters
    ----------
    s : casadi.SX
        The argument.
    varpi : casadi.SX
        Design parameter of the inner branch.
    Delta : casadi.SX
        Boundary-layer thickness.
    """
    return ca.if_else(ca.fabs(s) > Delta, ca.sign(s), varpi * s / (varpi * ca.fabs(s) + Delta))


def sat_linear(s, Delta):
    """Continuous boundary layer ``sat(s) = clip(s / Delta, -1, 1)``.

    Parameters
    ----------
    s : casadi.SX
        The argument.
    Delta : casadi.SX
        Boundary-layer width.
    """
    return ca.fmin(ca.fmax(s / Delta, -1.0), 1.0)


def switching_function(b, kind: str, s, varpi=None, Delta=None, discretisation: str = "explicit", s_free=None, gain=None):
    """The switching function ``kind`` of ``s`` (``"sign"``, ``"sat"`` of Case I, ``"sat_linear"``); tag ``sw``.

    With ``discretisation="implicit"`` (``kind`` ``"sign"`` or ``"sat_linear"``) the tag ``sw`` is the
    backward-Euler value :func:`implicit_sign` of the one-step model ``s_(k+1) = s_free - Ts gain sw``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    kind : {"sign", "sat", "sat_linear"}
        Which function (a structural option of the law).
    s : casadi.SX
        The sliding variable.
    varpi : casadi.SX, optional
        Design parameter of ``"sat"``.
    Delta : casadi.SX, optional
        Boundary layer of ``"sat"`` and ``"sat_linear"``.
    discretisation : {"explicit", "implicit"}, optional
        Explicit ``sign(s_k)`` or the backward-Euler sign of the one-step model.
    s_free : casadi.SX, optional
        Implicit only: the predicted s at k+1 without the switching term (default ``s``: the law's
        equivalent control cancels the nominal drift).
    gain : casadi.SX, optional
        Implicit only: the gain ``g > 0`` of ``-sw`` in the law's ds/dt.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.switching import switching_function
    >>> class Sat(Law):
    ...     inputs, outputs = (Signal("s"),), (Signal("sw"),)
    ...     def define(self, b):
    ...         b.output("sw", switching_function(b, "sat_linear", b.inp.s, Delta=0.5))
    >>> ref = Sat(Ts=0.1).instance()
    >>> [ref.step(s=v)["sw"] for v in (-2.0, 0.25, 3.0)]
    [-1.0, 0.5, 1.0]
    """
    check_discretisation("switching_function", discretisation)
    if discretisation == "implicit":
        if kind not in ("sign", "sat_linear"):
            raise ParameterError(f"switching_function: kind = {kind!r} violates kind in ('sign', 'sat_linear') with discretisation = 'implicit'")
        if gain is None:
            raise ParameterError("switching_function: gain = None violates gain given with discretisation = 'implicit'")
        layer = Delta if kind == "sat_linear" else None
        sw = implicit_sign(s if s_free is None else s_free, b.Ts * gain, layer)
        what = "clip(s_free / (Ts g), -1, 1)" if layer is None else "clip(s_free / (Delta + Ts g), -1, 1)"
        return b.tag("sw", sw, eq=IMPLICIT_EQ, doc=f"implicit (backward-Euler) {kind}: {what}", role="switching_function")
    if kind == "sign":
        sw = sign(s)
    elif kind == "sat":
        sw = sat_paper(s, varpi, Delta)
    elif kind == "sat_linear":
        sw = sat_linear(s, Delta)
    else:
        raise ParameterError(f"switching_function: kind = {kind!r} violates kind in {SWITCHING_FUNCTIONS}")
    return b.tag("sw", sw, eq=SWITCHING_EQ[kind], doc=f"switching function {kind}(s)", role="switching_function")
