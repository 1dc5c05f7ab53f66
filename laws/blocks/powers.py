"""Powers ``|x|^c`` and ``sig(x)^c = sign(x) |x|^c`` of a law, in one of two readings (docs/equations.md#sall-powers).

* ``"pow"``: each power is ``pow(|x|, c)``, one library call per power (the papers' reading and every
  law's default);
* ``"exp_log"``: the powers of one base are ``exp(c_i log|x|)`` with *one* ``log|x|`` shared by them
  (not from paper).  On a single-precision FPU with a libm whose ``powf`` works in double (newlib on a
  Cortex-M4F: about 250 instructions per ``powf``, 60-80 per ``expf`` or ``logf``) this is the cheaper
  reading; it is part of the symbolic step, so the reference and the C evaluate the same operations
  and stay bit-identical.

A constant exponent 1/2 stays ``sqrt(|x|)`` in both readings (correctly rounded, no log).

Accuracy of ``"exp_log"`` against ``pow`` (first order in the unit roundoff ``u``, 2^-53 in double,
2^-24 in float, with ``log``, ``exp`` and ``pow`` each within one ulp, i.e. ``2u`` relative): the
product ``c log|x|`` carries an absolute error of at most ``3u |c log|x||``, which ``exp`` turns into
a relative one, so::

    |exp(c log|x|) - pow(|x|, c)| / pow(|x|, c)  <=  (3 |c ln|x|| + 4) u          (EXP_LOG_BOUND)

e.g. over ``|x|`` in [1e-9, 1e3] and ``c`` in (0, 3] (the PDA laws: ``|e|`` in mm, ``|s|`` in mm/s, sigma_i < 1,
p = 1.5 by default): ``|c ln|x|| <= 62.2``, at most 190.5 u (2.1e-14 in double, 1.1e-5 in float).  At ``x = 0`` both readings give 0 (``log 0 = -inf``, ``exp(-inf) = 0``,
``c > 0``); :func:`exp_log_bound` gives the bound, ``tests/test_powers.py`` measures it.
"""
from __future__ import annotations

import math
from numbers import Real

import casadi as ca

from smcgen.core.params import ParameterError

__all__ = ["POWERS", "check_powers", "abs_powers", "sig_powers", "exp_log_bound"]

POWERS = ("pow", "exp_log")  # the readings of a power: one pow call each, or exp(c log|x|) with one log per base


def check_powers(owner: str, powers) -> str:
    """``powers`` if it is a reading of :data:`POWERS`; a one-line :class:`ParameterError` otherwise.

    Parameters
    ----------
    owner : str
        The law or block named in the error.
    powers : str
        The reading.
    """
    if not isinstance(powers, str) or powers not in POWERS:
        raise ParameterError(f"{owner}: option powers = {powers!r} violates powers in {POWERS}")
    return powers


def _is_half(c) -> bool:
    return isinstance(c, Real) and float(c) == 0.5


def abs_powers(x, exponents, powers: str = "pow") -> list:
    """``[|x|^c for c in exponents]`` in the reading ``powers`` (module docstring).

    Parameters
    ----------
    x : casadi.SX or float
        The base (its magnitude is taken).
    exponents : sequence
        The powers ``c_i > 0`` (expressions or numbers).
    powers : {"pow", "exp_log"}
        ``"exp_log"`` shares one ``log|x|`` among the exponents that are not the constant 1/2.

    Examples
    --------
    >>> import casadi as ca
    >>> from smcgen.laws.blocks.powers import abs_powers
    >>> x = ca.SX.sym("x")
    >>> [str(v) for v in abs_powers(x, [0.5, 1.5], "exp_log")]
    ['sqrt(fabs(x))', 'exp((1.5*log(fabs(x))))']
    """
    check_powers("abs_powers", powers)
    a = ca.fabs(x)
    log_a = None
    out = []
    for c in exponents:
        if powers == "pow":
            out.append(a ** c)  # CasADi prints a constant power 1/2 as sqrt
        elif _is_half(c):
            out.append(ca.sqrt(a))
        else:
            if log_a is None:
                log_a = ca.log(a)
            out.append(ca.exp(c * log_a))
    return out


def sig_powers(x, exponents, powers: str = "pow") -> list:
    """``[sig(x)^c = sign(x) |x|^c for c in exponents]`` in the reading ``powers`` (:func:`abs_powers`).

    Parameters
    ----------
    x : casadi.SX or float
        The argument.
    exponents : sequence
        The powers ``c_i > 0``.
    powers : {"pow", "exp_log"}
        The reading; ``"pow"`` is :func:`smcgen.core.symbolic.sig` term for term.

    Examples
    --------
    >>> import casadi as ca
    >>> from smcgen.laws.blocks.powers import sig_powers
    >>> x = ca.SX.sym("x")
    >>> f = ca.Function("f", [x], sig_powers(x, [0.95, 1.5], "exp_log"))
    >>> [round(float(v), 12) for v in f(-4.0)]
    [-3.732131966147, -8.0]
    """
    return [ca.sign(x) * v for v in abs_powers(x, exponents, powers)]


def exp_log_bound(x, c, u: float) -> float:
    """The first-order relative error bound ``(3 |c ln|x|| + 4) u`` of ``exp(c log|x|)`` against ``pow(|x|, c)``.

    Parameters
    ----------
    x : float
        The base, ``x != 0``.
    c : float
        The exponent.
    u : float
        The unit roundoff of the precision (``2**-53`` double, ``2**-24`` float).
    """
    return (3.0 * abs(c * math.log(abs(x))) + 4.0) * u
