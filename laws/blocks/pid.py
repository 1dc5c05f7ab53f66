"""(Intelligent) PID terms and the filtered derivative of a PID block."""
from __future__ import annotations

from smcgen.core.params import ParameterError

__all__ = ["ipid_term", "filtered_derivative"]


def ipid_term(b, name: str, e, int_e, edot, Kp, Ki, Kd):
    """``delta(e) = K_p e + K_i int e + K_d edot`` (seed 000 Eq. 22); tag ``name``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Tag name (the paper writes ``delta``).
    e, int_e, edot : casadi.SX
        The error, its integral and its derivative.
    Kp, Ki, Kd : casadi.SX
        Gains.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.pid import ipid_term
    >>> class Pid(Law):
    ...     inputs, outputs = (Signal("e"), Signal("ie"), Signal("de")), (Signal("u"),)
    ...     def define(self, b):
    ...         i = b.inp
    ...         b.output("u", ipid_term(b, "delta", i.e, i.ie, i.de, 2.0, 0.5, 0.1))
    >>> Pid(Ts=0.1).instance().step(e=1.0, ie=4.0, de=10.0)
    {'u': 5.0}
    """
    return b.tag(name, Kp * e + Ki * int_e + Kd * edot, eq="Eq. 22", doc="IPID feedback K_p e + K_i int e + K_d edot",
                 role="intermediate")


FILTER_METHODS = ("backward_euler", "forward_euler", "tustin")


def filtered_derivative(b, name: str, e, N: float, method: str = "backward_euler"):
    """First-order filtered derivative ``D(s) = N s / (s + N)`` of ``e``, discretised at Ts.

    The structure of a PID block's derivative (filter coefficient N, 1/s): ``D = N (e - x)`` with the
    filter state ``x`` a low-pass of ``e`` (x(0) = 0).  With ``c = N Ts`` and ``r = e - x``:

    * ``"backward_euler"``: ``x_k = (x_(k-1) + c e_k) / (1 + c)``, i.e.
      ``r_k = (r_(k-1) + e_k - e_(k-1)) / (1 + c)``; pole 1/(1 + c), stable for every c > 0; as
      N -> infinity, D_k -> (e_k - e_(k-1)) / Ts, the unfiltered backward difference;
    * ``"forward_euler"``: ``x_(k+1) = x_k + Ts D_k``, i.e. ``r_k = e_k - e_(k-1) + (1 - c) r_(k-1)``;
      pole 1 - c (needs c < 2);
    * ``"tustin"``: ``x_k = x_(k-1) + Ts (D_k + D_(k-1)) / 2``, i.e.
      ``r_k = (e_k - e_(k-1) + (1 - c/2) r_(k-1)) / (1 + c/2)``; pole (2 - c) / (2 + c).

    The state kept is ``r`` and ``e_(k-1)`` (both 0 before the first sample, the same as x(0) = 0):
    ``r`` is of the size of D/N, so the rounding of a slow filter state of the size of ``e`` is not
    multiplied by N.  Returns ``D_k = N r_k``, tagged ``name``.  The filter pole and the loop it
    closes with a plant are derived in :class:`smcgen.laws.gtestd.analysis.PIDAnalysis` (from a law's own graph).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slots ``<name>_r`` and ``<name>_prev``, and the tag.
    e : casadi.SX
        The signal.
    N : float
        Filter coefficient [1/s].
    method : {"backward_euler", "forward_euler", "tustin"}, optional
        Discretisation (above).

    Examples
    --------
    The derivative of a ramp of slope 1, through the filter ``N s / (s + N)`` (N = 50 rad/s): it rises to 1.

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.pid import filtered_derivative
    >>> class Deriv(Law):
    ...     inputs, outputs = (Signal("e"),), (Signal("de"),)
    ...     def define(self, b):
    ...         b.output("de", filtered_derivative(b, "de", b.inp.e, 50.0))
    >>> ref = Deriv(Ts=0.01).instance()
    >>> out = [ref.step(e=0.01 * k)["de"] for k in range(200)]
    >>> round(out[-1], 6)
    1.0
    """
    if method not in FILTER_METHODS:
        raise ParameterError(f"filtered_derivative {name}: method = {method!r} violates method in {FILTER_METHODS}")
    c = N * b.Ts
    r = b.state(f"{name}_r", 1, 0.0, doc=f"filtered derivative of {name} divided by N (e - filter state)")
    e_prev = b.state(f"{name}_prev", 1, 0.0, doc=f"previous sample of {name}")
    de = e - e_prev
    if method == "backward_euler":
        rk = (r + de) / (1.0 + c)
    elif method == "forward_euler":
        rk = de + (1.0 - c) * r
    else:
        rk = (de + (1.0 - 0.5 * c) * r) / (1.0 + 0.5 * c)
    b.update(f"{name}_r", rk)
    b.update(f"{name}_prev", e)
    return b.tag(name, N * rk, eq="docs/equations.md#s000-pid", doc=f"filtered derivative N s/(s + N), {method}",
                 role="error")
