"""Oustaloup recursive approximation of the fractional operator ``s^a`` (``-1 < a < 1``), discretised.

Continuous approximation on the band ``[wb, wh]`` rad/s with ``N`` zero/pole pairs::

    s^a ~= K prod_{k=1}^{N} (s + z_k) / (s + p_k),        K = wh^a,
    z_k = wb (wh/wb)^((2k - 1 - a) / (2N)),   p_k = wb (wh/wb)^((2k - 1 + a) / (2N))

(the zeros and poles interleave geometrically; inside the band the gain follows ``|w|^a`` with a
ripple and the phase ``a 90 deg``; outside the band the filter flattens).  Each first-order section is
discretised by the bilinear (Tustin) map ``s = (2/Ts)(1 - q^-1)/(1 + q^-1)`` and run in transposed
direct form II, one state per section::

    y_i = b0_i u_i + x_i,     x_i <- b1_i u_i - a1_i y_i,     u_(i+1) = y_i,     D^a u ~= K y_N

so a step costs ``4 N + 1`` multiplications/additions and ``N`` states, against ``2 L`` operations and
``L - 1`` states for Grunwald-Letnikov with memory ``L``.  The order of operations is the symbolic
definition below, so the Python reference and the generated C agree bit for bit.

Accuracy (:func:`oustaloup_accuracy`, tabulated by ``smcgen bench``): the discrete frequency response
against the exact ``(j w)^a`` over the band, and the time response against GL.  Unlike GL with a
short memory, the approximation has no truncation of the past, but it is only valid inside the band:
below ``wb`` it is a constant gain (no integral action for ``a < 0``), above ``wh`` it flattens.
``wh`` must lie below the Nyquist frequency ``pi / Ts``.
"""
from __future__ import annotations

import math

import numpy as np

from smcgen.core.params import ParameterError
import casadi as ca
from smcgen.laws.blocks.gl import gl_weights

__all__ = ["oustaloup_zpk", "oustaloup_sections", "oustaloup_derivative", "oustaloup_filter", "frequency_response",
           "oustaloup_accuracy"]


def _check(a: float, N: int, band, Ts: float) -> tuple[float, float]:
    if not (math.isfinite(a) and -1.0 < a < 1.0):
        raise ParameterError(f"oustaloup: order a = {a!r} violates -1 < a < 1 (Oustaloup band approximation)")
    if int(N) != N or N < 1:
        raise ParameterError(f"oustaloup: option N = {N!r} violates N positive integer (zero/pole pairs)")
    wb, wh = (float(v) for v in band)
    if not (math.isfinite(wb) and math.isfinite(wh) and 0.0 < wb < wh):
        raise ParameterError(f"oustaloup: band = {band!r} violates 0 < wb < wh (rad/s)")
    if not wh < math.pi / Ts:
        raise ParameterError(f"oustaloup: band = {band!r} violates wh < pi/Ts = {math.pi / Ts:.6g} rad/s (Nyquist)")
    return wb, wh


def oustaloup_zpk(a: float, N: int, band) -> tuple[np.ndarray, np.ndarray, float]:
    """Continuous zeros ``z_k``, poles ``p_k`` (as positive corner frequencies) and gain ``K``.

    Parameters
    ----------
    a : float
        Order, ``-1 < a < 1``.
    N : int
        Zero/pole pairs.
    band : (float, float)
        ``(wb, wh)`` [rad/s].
    """
    wb, wh = (float(v) for v in band)
    k = np.arange(1, int(N) + 1)
    r = wh / wb
    z = wb * r ** ((2 * k - 1 - a) / (2 * N))
    p = wb * r ** ((2 * k - 1 + a) / (2 * N))
    return z, p, float(wh**a)


def oustaloup_sections(a: float, N: int, band, Ts: float) -> tuple[np.ndarray, float]:
    """Tustin-discretised sections: rows ``(b0, b1, a1)`` of ``(b0 + b1 q^-1) / (1 + a1 q^-1)``, and ``K``.

    Parameters
    ----------
    a : float
        Order, ``-1 < a < 1``.
    N : int
        Zero/pole pairs.
    band : (float, float)
        ``(wb, wh)`` [rad/s], ``wh < pi / Ts``.
    Ts : float
        Sample time [s].
    """
    _check(a, N, band, Ts)
    z, p, K = oustaloup_zpk(a, N, band)
    c = 2.0 / Ts
    rows = []
    for zk, pk in zip(z, p):
        a0 = c + pk
        rows.append(((c + zk) / a0, (zk - c) / a0, (pk - c) / a0))
    return np.array(rows), K


def oustaloup_derivative(b, name: str, f, a: float, N: int = 4, band=(1e-2, 1e3)):
    """``D^a f`` at the current sample by the discretised Oustaloup filter (docs/equations.md#sall-oustaloup).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slot ``<name>_oust`` (N section states) and the tag.
    f : casadi.SX
        The signal at this sample.
    a : float
        Order, ``-1 < a < 1``.
    N : int, optional
        Zero/pole pairs.
    band : (float, float), optional
        ``(wb, wh)`` [rad/s].

    Examples
    --------
    Inside its band the filter's gain is ``w^a``: the half derivative of ``sin(10 t)`` has amplitude ``10^0.5 = 3.16`` (3.17 with the
    approximation's ripple).

    >>> import math
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.oustaloup import oustaloup_derivative
    >>> class Half(Law):
    ...     inputs, outputs = (Signal("f"),), (Signal("Df"),)
    ...     def define(self, b):
    ...         b.output("Df", oustaloup_derivative(b, "Dhalf", b.inp.f, 0.5, N=4, band=(0.1, 100.0)))
    >>> ref = Half(Ts=2e-3).instance()
    >>> out = [ref.step(f=math.sin(10.0 * 2e-3 * k))["Df"] for k in range(2000)]
    >>> round(max(out[-350:]), 2)  # the last period, after the filter's transient
    3.17
    """
    rows, K = oustaloup_sections(float(a), int(N), band, b.Ts)
    x = b.state(f"{name}_oust", int(N), 0.0, doc=f"Oustaloup section states of {name} (N = {int(N)})")
    u = f
    nxt = []
    for i, (b0, b1, a1) in enumerate(rows):
        y = float(b0) * u + x[i]
        nxt.append(float(b1) * u - float(a1) * y)
        u = y
    b.update(f"{name}_oust", ca.vertcat(*nxt))
    return b.tag(name, float(K) * u, eq="docs/equations.md#sall-oustaloup",
                 doc=f"fractional operator D^{float(a):g} by the Oustaloup filter, N = {int(N)}", role="fractional")


def oustaloup_filter(u: np.ndarray, a: float, N: int, band, Ts: float) -> np.ndarray:
    """The same filter in numpy (same operation order), for checks and accuracy tables.

    Parameters
    ----------
    u : numpy.ndarray
        Input samples.
    a : float
        Order.
    N : int
        Zero/pole pairs.
    band : (float, float)
        ``(wb, wh)`` [rad/s].
    Ts : float
        Sample time [s].
    """
    rows, K = oustaloup_sections(a, N, band, Ts)
    x = np.zeros(len(rows))
    out = np.empty(len(u))
    for k, uk in enumerate(np.asarray(u, dtype=float)):
        v = uk
        for i, (b0, b1, a1) in enumerate(rows):
            y = b0 * v + x[i]
            x[i] = b1 * v - a1 * y
            v = y
        out[k] = K * v
    return out


def frequency_response(a: float, N: int, band, Ts: float, w: np.ndarray) -> np.ndarray:
    """Discrete frequency response ``H(e^{j w Ts})`` of the discretised filter.

    Parameters
    ----------
    a : float
        Order.
    N : int
        Zero/pole pairs.
    band : (float, float)
        ``(wb, wh)`` [rad/s].
    Ts : float
        Sample time [s].
    w : numpy.ndarray
        Frequencies [rad/s].
    """
    rows, K = oustaloup_sections(a, N, band, Ts)
    q1 = np.exp(-1j * np.asarray(w) * Ts)
    H = np.full(q1.shape, K, dtype=complex)
    for b0, b1, a1 in rows:
        H *= (b0 + b1 * q1) / (1.0 + a1 * q1)
    return H


def oustaloup_accuracy(a: float, N: int, band, Ts: float, n_freq: int = 400, gl_L: int = 10000,
                       signal_hz: float = 5.0) -> dict:
    """Errors of the discretised approximation.

    * ``max_gain_err_db`` / ``max_phase_err_deg``: against the exact ``(j w)^a`` on ``n_freq``
      log-spaced frequencies over ``[wb, wh]``; ``..._inner`` the same over the inner decades
      ``[10 wb, wh / 10]``;
    * ``rel_rms_vs_gl``: time domain, RMS of (Oustaloup - GL with memory ``gl_L``) over the last
      half of ``2 gl_L`` samples of ``sin(2 pi signal_hz t)``, relative to the RMS of the GL output.

    Parameters
    ----------
    a : float
        Order.
    N : int
        Zero/pole pairs.
    band : (float, float)
        ``(wb, wh)`` [rad/s].
    Ts : float
        Sample time [s].
    n_freq : int, optional
        Frequencies of the frequency-domain errors.
    gl_L : int, optional
        Memory of the GL reference.
    signal_hz : float, optional
        Frequency of the time-domain test signal.
    """
    wb, wh = _check(a, N, band, Ts)
    res = {}
    for tag, lo, hi in (("", wb, wh), ("_inner", 10 * wb, wh / 10)):
        if not lo < hi:
            continue
        w = np.logspace(math.log10(lo), math.log10(hi), n_freq)
        H = frequency_response(a, N, band, Ts, w)
        exact = (1j * w) ** a
        res[f"max_gain_err_db{tag}"] = float(np.max(np.abs(20 * np.log10(np.abs(H) / np.abs(exact)))))
        res[f"max_phase_err_deg{tag}"] = float(np.max(np.abs(np.degrees(np.angle(H / exact)))))
    n = 2 * gl_L
    t = Ts * np.arange(n)
    u = np.sin(2 * math.pi * signal_hz * t)
    gl = np.convolve(u, gl_weights(a, gl_L))[:n] * Ts ** (-a)
    ou = oustaloup_filter(u, a, N, band, Ts)
    tail = slice(n // 2, n)
    res["rel_rms_vs_gl"] = float(np.sqrt(np.mean((ou[tail] - gl[tail]) ** 2)) / np.sqrt(np.mean(gl[tail] ** 2)))
    return res
