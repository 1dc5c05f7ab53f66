"""Sum-of-exponentials (SOE) Grunwald-Letnikov operator: per-step cost and state independent of the memory.

The GL operator (:mod:`smcgen.laws.blocks.gl`) is ``D^a f(t_k) ~= Ts^(-a) sum_j w_j f_(k-j)`` with
``w_j = (-1)^j binom(a, j)``.  Here the first ``J0`` weights stay exact (a dot product over the
last ``J0`` samples, :func:`~smcgen.laws.blocks.gl.split_dot` order) and the tail ``j >= J0`` is replaced by
a sum of ``M`` exponentials::

    w_j ~= sum_m c_m r_m^(j - J0),   0 < r_m < 1,        j = J0 ... N - 1                   (S1)
    sum_(j >= J0) w_j f_(k-j) ~= sum_m c_m A_m(k)                                            (S2)

with one recursive accumulator per exponential (the sample leaving the exact window enters)::

    infinite memory:  A_m(k) = r_m A_m(k-1) + f_(k-J0)                                       (S3)
    window L:         A_m(k) = r_m A_m(k-1) + f_(k-J0) - r_m^(L-J0) f_(k-L)                 (S4)

(S4) removes the sample leaving the L-window, so the tail is exactly the truncated GL tail
``sum_(j=J0)^(L-1)``: (S1) is fitted on ``N = L``.  (S3) is the true GL sum over the whole past
(no short-memory truncation); (S1) is fitted on ``N = horizon`` lags, beyond which the SOE
weights decay exponentially instead of like ``j^(-a-1)`` -- for a run of at most ``horizon``
samples the operator is the full-memory GL operator to the fitted tolerance.

Cost per step: ``J0`` multiply-adds (exact window) + ``M`` (S3) or ``2 M`` (S4) for the
accumulators + ``M`` for (S2); state ``M`` accumulators plus a delay line.  The delay line holds
``f_(k-1) ... f_(k-J0)`` for (S3), and ``f_(k-1) ... f_(k-L)`` for (S4): the outgoing sample
``f_(k-L)`` of (S4) can only come from storing the window, so the windowed operator keeps O(L)
memory (read in O(1) time per step: the C generator lays the delay line out as a ring buffer), only
the infinite-memory operator has O(J0 + M) state.  In the generated C (double) the delay line of
``n`` samples is a mirrored ring of ``2 n`` reals plus a head index, so the operator's state is
``16 L + 8 M`` bytes (+ head) for the window and ``16 J0 + 8 M`` bytes (+ head) for infinite memory
(GL with memory ``L``: ``16 (L - 1)``).  ``smcgen.bench.scaling_soe`` tabulates M, errors, ns per step.

Fitting (offline, deterministic).  For ``a > -1`` and ``j > a`` the weights are moments of a
one-signed density on ``(0, 1)`` (the Beta integral of ``binom``)::

    w_j = -(sin(pi a) / pi) int_0^1 t^(j - a - 1) (1 - t)^a dt                               (S5)

so the tail is completely monotone in ``j`` and is approximated well by positive-coefficient
exponential sums, with poles ``r = t`` spread log-uniformly in ``-ln r`` (the quadrature view of
the fast-convolution SOE methods: Jiang, Zhang, Zhang & Zhang, "Fast evaluation of the Caputo
fractional derivative and its applications to fractional diffusion equations", Commun. Comput.
Phys. 21 (2017) 650-678; Beylkin & Monzon, "Approximation by exponential sums revisited", Appl.
Comput. Harmon. Anal. 28 (2010) 131-149).  :func:`soe_fit` builds such a node set and minimises
the *relative* error of (S1) on a log-spaced grid of lags by variable projection
(Golub & Pereyra, SIAM J. Numer. Anal. 10 (1973) 413-432; Kaufman's Jacobian): the log-rates
``s_m = ln(-ln r_m)`` are the nonlinear unknowns (bounded trust-region least squares), the
``c_m`` a linear least-squares solve.  ``M`` grows one term at a time (each fit starts from the
previous optimum plus the best inserted rate) until the fitted constants, rounded to double,
satisfy::

    max_(J0 <= j < N) |w_hat_j - w_j| / |w_j| <= tol                                          (S6)

checked on *every* lag ``j`` (``w_j`` by the GL recurrence in double, relative error below
``N * 1.1e-16``).  The operator error is then bounded by
``|error_k| <= tol * sum_(j >= J0) |w_j| * max |f|`` (plus rounding).

The fitted ``(c_m, r_m)`` are structural constants of the generated code, like the GL weights;
fits are cached per process (:func:`functools.lru_cache`) and on disk (:func:`smcgen.core.diskcache.cached`).  The symbolic operator, with its order
of operations, is :func:`soe_derivative` (:func:`soe_apply` on a delay line the caller owns).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np
import scipy

from smcgen.core.diskcache import cached, key_digest, source_digest
from smcgen.core.params import ParameterError
from smcgen.laws.blocks.gl import gl_weights, split_dot

__all__ = ["SOE_M_MAX", "SOE_HORIZON", "SOE", "SOEFit", "soe_fit", "soe_window", "soe_spec", "soe_history_length",
           "soe_apply", "soe_derivative"]

SOE_M_MAX = 32  # most exponentials a fit may use
SOE_HORIZON = 2**20  # lags covered by the infinite-memory fit (21 s at 50 kHz, 105 s at 10 kHz)
MEMORIES = ("window", "infinite")
_GRID = 250  # log-spaced lags of the least-squares fit (small enough for single-threaded BLAS calls)
_TOL_RANGE = (1e-10, 1e-2)


def _fail(parameter: str, value, condition: str) -> ParameterError:
    return ParameterError(f"soe: parameter {parameter} = {value!r} violates {condition} (Eq. S1-S6)")


@dataclass(frozen=True)
class SOE:
    """Settings of the SOE operator: a value of the ``fractional`` option (``"soe"`` = the defaults).

    Parameters
    ----------
    J0 : int
        Exact GL weights kept (``w_0 ... w_(J0-1)``), ``J0 >= 1`` and ``J0 > a``.
    tol : float
        Bound (S6) on the relative error of every approximated weight, ``1e-10 <= tol <= 1e-2``.
    memory : {"window", "infinite"}
        ``"window"``: the GL sum over the last ``L`` samples (S4); ``"infinite"``: over the whole
        past (S3), fitted on ``horizon`` lags.
    horizon : int
        Lags covered by the infinite-memory fit (ignored for ``"window"``), ``horizon > J0``.
    M_max : int
        Most exponentials allowed, ``1 <= M_max <= 32``.
    """

    J0: int = 16
    tol: float = 1e-7
    memory: str = "window"
    horizon: int = SOE_HORIZON
    M_max: int = SOE_M_MAX

    def __post_init__(self):
        if not (isinstance(self.J0, (int, np.integer)) and not isinstance(self.J0, bool) and self.J0 >= 1):
            raise _fail("J0", self.J0, "J0 integer >= 1")
        if not (isinstance(self.tol, (int, float)) and math.isfinite(self.tol) and _TOL_RANGE[0] <= self.tol <= _TOL_RANGE[1]):
            raise _fail("tol", self.tol, f"{_TOL_RANGE[0]:g} <= tol <= {_TOL_RANGE[1]:g}")
        if self.memory not in MEMORIES:
            raise _fail("memory", self.memory, f"memory in {MEMORIES}")
        if not (isinstance(self.horizon, (int, np.integer)) and not isinstance(self.horizon, bool) and self.horizon > self.J0):
            raise _fail("horizon", self.horizon, f"horizon integer > J0 = {self.J0}")
        if not (isinstance(self.M_max, (int, np.integer)) and not isinstance(self.M_max, bool) and 1 <= self.M_max <= SOE_M_MAX):
            raise _fail("M_max", self.M_max, f"1 <= M_max <= {SOE_M_MAX}")


@dataclass(frozen=True)
class SOEFit:
    """A fitted tail (S1): ``w_j ~= sum_m c[m] r[m]^(j - J0)`` for ``J0 <= j < N`` (returned by :func:`soe_fit`).

    Attributes
    ----------
    a : float
        Order.
    J0 : int
        Exact weights kept.
    N : int
        Lags covered: ``L`` for a window, ``horizon`` for infinite memory.
    L : int or None
        Window length; ``None`` for the infinite-memory fit.
    tol : float
        The tolerance (S6) asked for.
    c, r : tuple of float
        Coefficients and ratios of the exponentials.
    max_rel_err : float
        (S6) measured on every lag with the double constants.
    """

    a: float
    J0: int
    N: int
    L: int | None
    tol: float
    c: tuple = field(repr=False)
    r: tuple = field(repr=False)
    max_rel_err: float = 0.0

    @property
    def cancellation(self) -> float:
        """``sum |c_m| / |sum c_m|`` (1 when every coefficient has the sign of the weights)."""
        return float(sum(abs(v) for v in self.c) / abs(sum(self.c)))

    @property
    def M(self) -> int:
        """Number of exponentials."""
        return len(self.c)

    def weights(self, n: int | None = None) -> np.ndarray:
        """The SOE tail weights ``w_hat_j``, ``j = J0 ... J0 + n - 1``.

        Parameters
        ----------
        n : int, optional
            Number of weights (default ``N - J0``).
        """
        n = self.N - self.J0 if n is None else int(n)
        return _soe_eval(np.array(self.c), np.array(self.r), np.arange(n, dtype=float))


def _soe_eval(c: np.ndarray, r: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``sum_m c_m r_m^n`` with ``r^n = exp(n ln r)`` (``ln`` of the double ``r``)."""
    out = np.zeros(len(n))
    for cm, rm in zip(c, r):
        out += cm * np.exp(n * math.log(rm))
    return out


class _VarPro:
    """Relative residuals ``(Phi(s) c(s)) / w - 1`` with ``c`` eliminated (variable projection)."""

    def __init__(self, n: np.ndarray, w: np.ndarray):
        self.n, self.w = n, w
        self._s = None

    def _parts(self, s):
        if self._s is None or not np.array_equal(s, self._s):
            x = np.exp(s)
            A = np.exp(-np.outer(self.n, x)) / self.w[:, None]
            Q, R = np.linalg.qr(A)
            d = np.abs(np.diag(R))
            if d.min() > 1e-14 * d.max():
                c = np.linalg.solve(R, Q.T @ np.ones(len(self.w)))
            else:
                c = np.linalg.lstsq(A, np.ones(len(self.w)), rcond=None)[0]
            self._s, self._p = np.array(s), (x, A, Q, c)
        return self._p

    def res(self, s):
        _, A, _, c = self._parts(s)
        return A @ c - 1.0

    def jac(self, s):  # Kaufman: the projection of dA/ds_m c_m onto the complement of range(A)
        x, A, Q, c = self._parts(s)
        dA = A * (-self.n[:, None] * x[None, :]) * c[None, :]
        return dA - Q @ (Q.T @ dA)

    def coef(self, s):
        return self._parts(s)[3]


def _optimise(vp: _VarPro, s: np.ndarray, lo_b: float, hi_b: float) -> np.ndarray:
    """Bounded trust-region least squares on the log-rates (the heavy dependency is only needed to fit)."""
    from scipy.optimize import least_squares

    sol = least_squares(vp.res, np.clip(s, lo_b, hi_b), jac=vp.jac, bounds=(lo_b, hi_b), method="trf", xtol=1e-12,
                        ftol=1e-13, gtol=1e-13, max_nfev=200)
    return np.sort(sol.x)


def _grow(vp: _VarPro, s: np.ndarray, lo_b: float, hi_b: float) -> np.ndarray:
    """The ``M + 1`` starting rates: ``s`` plus the candidate (each gap's midpoint, one step beyond
    either end) that lowers the least-squares residual most."""
    step = float(np.mean(np.diff(s))) if len(s) > 1 else 1.0
    cands = [s[0] - step, s[-1] + step] + list((s[:-1] + s[1:]) / 2)
    best = None
    for v in cands:
        t = np.sort(np.append(s, min(max(v, lo_b), hi_b)))
        f = float(np.sum(vp.res(t) ** 2))
        if best is None or f < best[0]:
            best = (f, t)
    return best[1]


def _max_rel_err(c, r, w_tail: np.ndarray) -> float:
    approx = _soe_eval(c, r, np.arange(len(w_tail), dtype=float))
    return float(np.max(np.abs(approx - w_tail) / np.abs(w_tail)))


def _exact_weights(a: float, N: int) -> np.ndarray:
    """``w_0 ... w_(N-1)`` by the GL recurrence (vectorised: a cumulative product)."""
    j = np.arange(1, N, dtype=float)
    return np.concatenate(([1.0], np.cumprod(1.0 - (a + 1.0) / j)))


@lru_cache(maxsize=None)
def soe_fit(a: float, J0: int = 16, L: int | None = None, tol: float = 1e-7, horizon: int = SOE_HORIZON,
            M_max: int = SOE_M_MAX) -> SOEFit:
    """Fit the tail (S1) of the GL weights of order ``a`` to the relative tolerance (S6).

    Parameters
    ----------
    a : float
        Order, ``a > -1``, not an integer (for integer ``a >= 0`` the tail vanishes).
    J0 : int
        Exact weights kept, ``J0 >= 1``, ``J0 > a``.
    L : int or None
        Window length (S4), ``L > J0``; ``None``: infinite memory (S3), fitted on ``horizon`` lags.
    tol : float
        Relative weight tolerance (S6).
    horizon : int
        Lags of the infinite-memory fit.
    M_max : int
        Most exponentials; a :class:`~smcgen.params.ParameterError` names the tolerance when
        ``M_max`` terms do not reach it.

    Returns
    -------
    SOEFit
        The first ``M`` that meets (S6) on every lag; ``M`` grows one term at a time, each fit
        started from the previous optimum plus the best inserted rate (continuation).  Cached per
        process and on disk (:func:`smcgen.core.diskcache.cached`, keyed by the arguments, this
        module's source and the NumPy and SciPy versions).
    """
    a = float(a)
    key = key_digest("soe_fit", a, J0, L, tol, horizon, M_max,
                     source_digest(sys.modules[__name__]), np.__version__, scipy.__version__)
    return cached("soe", key, lambda: _soe_fit(a, J0, L, tol, horizon, M_max))


def _soe_fit(a: float, J0: int, L: int | None, tol: float, horizon: int, M_max: int) -> SOEFit:
    spec = SOE(J0=J0, tol=tol, memory="window" if L is not None else "infinite", horizon=horizon, M_max=M_max)
    if not (math.isfinite(a) and a > -1.0):
        raise _fail("a", a, "a > -1 (Beta integral S5)")
    if a == round(a):
        raise _fail("a", a, "a not an integer (the GL tail of an integer order vanishes: use method 'gl')")
    if not J0 > a:
        raise _fail("J0", J0, f"J0 > a = {a:g} (S5 needs j > a)")
    N = int(spec.horizon) if L is None else soe_window(spec, L)
    w_all = _exact_weights(a, N)
    w_tail = w_all[J0:]
    n_tail = len(w_tail)
    if n_tail <= _GRID:
        idx = np.arange(n_tail)
    else:
        idx = np.unique(np.round(np.logspace(0.0, math.log10(n_tail), _GRID)).astype(np.int64) - 1)
    n, w = idx.astype(float), w_tail[idx]
    M_top = min(int(M_max), len(idx))
    edge = max(J0 - a, 0.05)
    lo_b, hi_b = math.log(1e-3 / N), math.log(min(60.0 / edge, 600.0))
    vp = _VarPro(n, w)
    s = np.array([-0.5 * math.log(N)])
    reached = math.inf
    for M in range(1, M_top + 1):  # continuation: the M-term optimum seeds the M+1-term fit
        if M > 1:
            s = _grow(vp, s, lo_b, hi_b)
        s = _optimise(vp, s, lo_b, hi_b)
        c, r = vp.coef(s), np.exp(-np.exp(s))
        reached = float(np.max(np.abs(_soe_eval(c, r, n) / w - 1.0)))
        if not reached <= tol:  # the grid error bounds (S6) from below
            continue
        err = reached = _max_rel_err(c, r, w_tail)
        if err <= tol:
            break
    else:
        raise _fail("tol", tol, f"tol >= {reached:.3g}, the error reached with M = {M_top} exponentials "
                                f"(a = {a:g}, J0 = {J0}, N = {N}; raise tol, J0 or M_max)")
    return SOEFit(a, int(J0), N, None if L is None else int(L), float(tol), tuple(float(v) for v in c),
                  tuple(float(v) for v in r), err)


def soe_window(spec: SOE, L) -> int | None:
    """The validated window length ``L`` (``L`` integer > ``J0``) for ``memory="window"``, ``None`` otherwise.

    Parameters
    ----------
    spec : SOE
        The operator's settings.
    L : int
        The window length asked for.
    """
    if spec.memory != "window":
        return None
    if not (isinstance(L, (int, np.integer)) and not isinstance(L, bool) and L > spec.J0):
        raise _fail("L", L, f"L integer > J0 = {spec.J0} (window longer than the exact part)")
    return int(L)


def soe_spec(method) -> SOE:
    """The :class:`SOE` settings named by a ``fractional`` option value (``"soe"`` or an :class:`SOE`).

    Parameters
    ----------
    method : str or SOE
        ``"soe"`` (the default settings) or the settings themselves.
    """
    if isinstance(method, SOE):
        return method
    if method == "soe":
        return SOE()
    raise ParameterError(f"soe: option fractional = {method!r} violates fractional = 'soe' or an SOE(...) instance")


def soe_history_length(spec: SOE, L: int) -> int:
    """Samples ``f(t_(k-1)) ...`` the SOE operator reads: ``L`` (window, Eq. S4) or ``J0`` (infinite, Eq. S3).

    Parameters
    ----------
    spec : SOE
        The operator's settings.
    L : int
        Window length (``memory="window"``).
    """
    window = soe_window(spec, L)
    return int(spec.J0) if window is None else window


def soe_apply(b, name: str, values, a: float, L: int, spec: SOE, parts: int = 4):
    """``D^a f`` from ``values = [f_k, f_(k-1), ..., f_(k-n)]`` (``n = soe_history_length``) by
    Eqs. (S2)-(S4); allocates and updates the accumulator slot ``<name>_soe``.

    Tags ``name`` (the operator's value).  Order of operations: exact part
    ``split_dot(w_0..w_(J0-1), [f_k ... f_(k-J0+1)])``;
    accumulators ``(r_m A_m + f_(k-J0)) - rho_m f_(k-L)`` with ``rho_m = r_m^(L-J0)`` (window
    only); tail ``split_dot(c, A(k))``; output ``(exact + tail) Ts^(-a)``.

    Parameters
    ----------
    b : StepBuilder
        The law's builder (state slots, ``Ts``).
    name : str
        Slot prefix and tag name.
    values : sequence of casadi.SX
        The current sample and the delay line the caller owns and shifts (shared by several orders).
    a : float
        Order (> 0 derivative, < 0 integral).
    L : int
        Window length (``memory="window"``); unused for infinite memory.
    spec : SOE
        Settings (``J0``, ``tol``, ``memory``, ``horizon``, ``M_max``).
    parts : int
        Interleaved partial sums of the two dot products.

    Returns
    -------
    casadi.SX
        ``D^a f`` at the current sample.

    Examples
    --------
    The operator on a history the law keeps itself (here a delay line of the length it needs):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.memory import delay_line
    >>> from smcgen.laws.blocks.soe import soe_apply, soe_history_length, soe_spec
    >>> class Half(Law):
    ...     inputs, outputs = (Signal("f"),), (Signal("Df"),)
    ...     def define(self, b):
    ...         spec = soe_spec("soe")
    ...         n = soe_history_length(spec, 200)
    ...         line = delay_line(b, "f_hist", n, current=b.inp.f)
    ...         b.output("Df", soe_apply(b, "Dhalf", [line.read(j) for j in range(n + 1)], 0.5, 200, spec))
    ...         line.commit()
    >>> ref = Half(Ts=0.01).instance()
    >>> out = [ref.step(f=1.0)["Df"] for _ in range(100)]
    >>> round(out[-1], 3)
    0.566
    """
    window = spec.memory == "window"
    fit = soe_fit(float(a), spec.J0, L if window else None, spec.tol, spec.horizon, spec.M_max)
    J0, M = fit.J0, fit.M
    n = soe_history_length(spec, L)
    if len(values) != n + 1:
        raise ValueError(f"soe_apply {name}: {len(values)} values, the operator reads {n + 1}")
    desc = f"L = {int(L)} window" if window else f"infinite memory, fitted on {fit.N} lags"
    acc = b.state(f"{name}_soe", M, 0.0,
                  doc=f"SOE-GL accumulators A_m of D^{float(a):g} (M = {M}, J0 = {J0}, {desc}, Eq. S3-S4)")
    head = split_dot(gl_weights(float(a), J0), values[:J0], parts)
    enter = values[J0]
    nxt = []
    for m in range(M):
        am = float(fit.r[m]) * acc[m] + enter
        if window:
            am = am - float(fit.r[m] ** (int(L) - J0)) * values[n]
        nxt.append(am)
    b.update(f"{name}_soe", ca.vertcat(*nxt))
    return b.tag(name, (head + split_dot(fit.c, nxt, parts)) * float(b.Ts ** (-float(a))), eq="Eqs. S2-S4",
                 doc=f"fractional operator D^{float(a):g} by SOE-GL (J0 = {J0}, M = {M}, {desc})", role="fractional")


def soe_derivative(b, name: str, f, a: float, L: int, spec: SOE | None = None, parts: int = 4):
    """``D^a f`` at the current sample by the SOE-GL operator (:func:`soe_apply`).

    Slots: ``<name>_hist``, the delay line ``f(t_(k-1)) ... f(t_(k-n))`` (``n = J0`` for
    ``memory="infinite"``, ``L`` for ``"window"``), and ``<name>_soe``, the ``M`` accumulators.

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot prefix.
    f : casadi.SX
        The signal at the current sample.
    a : float
        Order (> -1, not an integer).
    L : int
        Window length for ``memory="window"`` (``L > J0``).
    spec : SOE, optional
        Settings; default ``SOE()`` (window, ``J0 = 16``, ``tol = 1e-7``).
    parts : int
        Interleaved partial sums of the dot products.

    Returns
    -------
    casadi.SX
        ``D^a f`` at the current sample.

    Examples
    --------
    The half derivative of a constant 1: the value of the Grunwald-Letnikov operator (0.566 at the 100th
    sample at Ts = 0.01 s; ``t^(-1/2) / Gamma(1/2)`` = 0.567 at t = 0.99 s):

    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.soe import soe_derivative
    >>> class Half(Law):
    ...     inputs, outputs = (Signal("f"),), (Signal("Df"),)
    ...     def define(self, b):
    ...         b.output("Df", soe_derivative(b, "Dhalf", b.inp.f, 0.5, L=200))
    >>> ref = Half(Ts=0.01).instance()
    >>> out = [ref.step(f=1.0)["Df"] for _ in range(100)]
    >>> round(out[-1], 3)
    0.566
    """
    spec = SOE() if spec is None else spec
    n = soe_history_length(spec, L)
    hist = b.state(f"{name}_hist", n, 0.0, doc=f"SOE-GL delay line of {name}: f(t_(k-1)) ... f(t_(k-{n}))")
    y = soe_apply(b, name, [f] + [hist[j] for j in range(n)], a, L, spec, parts)
    b.update(f"{name}_hist", ca.vertcat(f, hist[0 : n - 1]) if n > 1 else f)
    return y
