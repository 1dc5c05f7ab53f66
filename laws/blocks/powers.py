"""Powers ``|x|^c`` and ``sig(x)^c = sign(x) |x|^c`` of a law, in one of three readings (docs/equations.md#sall-powers).

* ``"pow"``: each power is ``pow(|x|, c)``, one library call per power (the papers' reading and every
  law's default);
* ``"exp_log"``: the powers of one base are ``exp(c_i log|x|)`` with *one* ``log|x|`` shared by them
  (not from paper).  On a single-precision FPU with a libm whose ``powf`` works in double (newlib on a
  Cortex-M4F: about 250 instructions per ``powf``, 60-80 per ``expf`` or ``logf``) this is the cheaper
  reading; it is part of the symbolic step, so the reference and the C evaluate the same operations
  and stay bit-identical;
* ``"fixed"``: the exponents are numbers fixed at generation (a law taking this reading fixes its
  exponent parameters to their values and no longer accepts others, e.g. the PDA laws' sigma1, sigma2
  and p: :mod:`smcgen.laws.pda.common`).  A literal exponent ``c = k/2`` (k = 1, 2, 3, ...) is the product
  ``|x|^(k // 2) * sqrt|x|`` (the ``sqrt`` only for odd k), computed from one ``sqrt|x|`` and repeated
  products of ``|x|`` (``c = 3/2``: ``|x| * sqrt|x|``, two correctly rounded operations, no library
  call but the ``sqrt``, cheap on a core with a hardware square root such as the Cortex-M4F); any other exponent falls
  back to ``exp(c log|x|)`` with one ``log|x|`` per base, and equal literal exponents of one base are
  computed once.

A constant exponent 1/2 is ``sqrt(|x|)`` in every reading (under ``"pow"`` CasADi prints it so; correctly rounded, no log).

Accuracy of ``"exp_log"`` against ``pow`` (first order in the unit roundoff ``u``, 2^-53 in double,
2^-24 in float, with ``log``, ``exp`` and ``pow`` each within one ulp, i.e. ``2u`` relative): the
product ``c log|x|`` carries an absolute error of at most ``3u |c log|x||``, which ``exp`` turns into
a relative one, so::

    |exp(c log|x|) - pow(|x|, c)| / pow(|x|, c)  <=  (3 |c ln|x|| + 4) u          (EXP_LOG_BOUND)

e.g. over ``|x|`` in [1e-9, 1e3] and ``c`` in (0, 3] (the PDA laws: ``|e|`` in mm, ``|s|`` in mm/s, sigma_i < 1,
p = 1.5 by default): ``|c ln|x|| <= 62.2``, at most 190.5 u (2.1e-14 in double, 1.1e-5 in float).  At ``x = 0`` both readings give 0 (``log 0 = -inf``, ``exp(-inf) = 0``,
``c > 0``); :func:`exp_log_bound` gives the bound, ``tests/test_powers.py`` measures it.

Accuracy of ``"fixed"`` for ``c = k/2`` (exact to rounding): ``sqrt`` and every product are correctly
rounded (relative error at most ``u`` each), and ``|x|^(k // 2) * sqrt|x|`` takes ``k // 2 - 1`` products
for the integer power, one ``sqrt`` and (for odd k >= 3) one product more, so against the exact
``|x|^c`` (first order in ``u``)::

    |prod - |x|^c| / |x|^c  <=  (ceil(k/2) + (k mod 2) - 1) u          (HALF_POWER_BOUND)

``c = 1/2``: ``u`` (``sqrt`` alone), ``c = 1``: 0 (``|x|`` itself), ``c = 3/2``: ``2u`` (2.2e-16 in double,
1.2e-7 in float), ``c = 2``: ``u``.  Against ``pow`` within one ulp (``2u``) add ``2u``.  At ``x = 0`` it
gives 0 like ``pow``.  :func:`half_power_bound` gives the bound; ``tests/test_powers.py`` measures it.
"""
from __future__ import annotations

import math
from numbers import Real

import casadi as ca

from smcgen.core.params import ParameterError

__all__ = ["POWERS", "check_powers", "abs_powers", "sig_powers", "exp_log_bound", "half_power_bound"]

# the readings of a power: one pow call each; exp(c log|x|) with one log per base; exponents fixed at
# generation, k/2 as products of |x| and sqrt|x|, others exp(c log|x|)
POWERS = ("pow", "exp_log", "fixed")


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


def _half_steps(c) -> int | None:
    """``k`` when ``c`` is the literal ``k/2`` with ``k >= 1`` an integer, None otherwise."""
    if isinstance(c, bool) or not isinstance(c, Real):
        return None
    k = 2.0 * float(c)
    return int(k) if k >= 1.0 and k.is_integer() else None


def _half_power(a, k: int, root):
    """``a^(k/2)`` as ``a * a * ... * root()`` (module docstring; ``root()`` gives the shared ``sqrt(a)``)."""
    out = a if k >= 2 else None
    for _ in range(k // 2 - 1):
        out = out * a
    if k % 2:
        out = root() if out is None else out * root()
    return out


def abs_powers(x, exponents, powers: str = "pow") -> list:
    """``[|x|^c for c in exponents]`` in the reading ``powers`` (module docstring).

    Parameters
    ----------
    x : casadi.SX or float
        The base (its magnitude is taken).
    exponents : sequence
        The powers ``c_i > 0`` (expressions or numbers).
    powers : {"pow", "exp_log", "fixed"}
        ``"exp_log"`` shares one ``log|x|`` among the exponents that are not the constant 1/2;
        ``"fixed"`` reads a literal ``k/2`` as products of ``|x|`` and one shared ``sqrt|x|`` and any
        other exponent as ``"exp_log"`` does, computing equal literal exponents once.

    Examples
    --------
    >>> import casadi as ca
    >>> from smcgen.laws.blocks.powers import abs_powers
    >>> x = ca.SX.sym("x")
    >>> [str(v) for v in abs_powers(x, [0.5, 1.5], "exp_log")]
    ['sqrt(fabs(x))', 'exp((1.5*log(fabs(x))))']
    >>> [str(v) for v in abs_powers(x, [0.5, 1.5, 0.95], "fixed")]
    ['sqrt(fabs(x))', '@1=fabs(x), (@1*sqrt(@1))', 'exp((0.95*log(fabs(x))))']
    """
    check_powers("abs_powers", powers)
    a = ca.fabs(x)
    cache: dict = {}  # the shared sqrt|x| and log|x|, and each literal exponent's power ("fixed")

    def shared(key, make):
        if key not in cache:
            cache[key] = make()
        return cache[key]

    out = []
    for c in exponents:
        if powers == "pow":
            out.append(a ** c)  # CasADi prints a constant power 1/2 as sqrt
        elif powers == "fixed" and _half_steps(c) is not None:
            k = _half_steps(c)
            out.append(shared(("power", float(c)), lambda: _half_power(a, k, lambda: shared("sqrt", lambda: ca.sqrt(a)))))
        elif _is_half(c):
            out.append(ca.sqrt(a))
        elif powers == "fixed" and isinstance(c, Real):
            out.append(shared(("power", float(c)), lambda: ca.exp(c * shared("log", lambda: ca.log(a)))))
        else:
            out.append(ca.exp(c * shared("log", lambda: ca.log(a))))
    return out


def sig_powers(x, exponents, powers: str = "pow") -> list:
    """``[sig(x)^c = sign(x) |x|^c for c in exponents]`` in the reading ``powers`` (:func:`abs_powers`).

    Parameters
    ----------
    x : casadi.SX or float
        The argument.
    exponents : sequence
        The powers ``c_i > 0``.
    powers : {"pow", "exp_log", "fixed"}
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


def half_power_bound(k: int, u: float) -> float:
    """The relative error bound ``(ceil(k/2) + (k mod 2) - 1) u`` of the ``"fixed"`` product for ``|x|^(k/2)`` against the exact power.

    Parameters
    ----------
    k : int
        Twice the exponent, ``k >= 1``.
    u : float
        The unit roundoff of the precision (``2**-53`` double, ``2**-24`` float).
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ParameterError(f"half_power_bound: k = {k!r} violates k integer >= 1")
    return (-(-k // 2) + (k % 2) - 1) * u
