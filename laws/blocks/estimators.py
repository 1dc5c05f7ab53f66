"""Multi-layer (recurrent) fuzzy neural network disturbance estimator, seed 002 Eqs. (37)-(48).

Two inputs (the tracking errors e1, e2), five Gaussian membership functions per input, 25 rules,
one output per channel (docs/equations.md#s002-mfnn, reconstruction confidence medium/low)::

    eps_l(N)  = e_l(N) + varpi5 y_l(N-1)                                         (42) outer feedback
    kappa_1i  = exp[ -c (eps_1 + varpi3_i kappa_1i(N-1) - a_1i)^2 / b_1i^2 ]      (46) inner feedback
    kappa_2j  = exp[ -c (eps_2 + varpi4_j kappa_2j(N-1) - a_2j)^2 / b_2j^2 ]      (47)
    theta_k   = kappa_1i kappa_2j,  k = 5(i-1) + j                                (45)
    Pi_1 = 1, Pi_2 = 2 theta, Pi_n = 2 theta Pi_(n-1) - 2(n-1) Pi_(n-2)           (44) (printed 2(n-1))
    r_k(N)    = (1 - psi) exp(-theta_k^2 / 2) Pi_j(theta_k) + psi r_k(N-1)        (43)
    G_hat_l   = y_l = sum_k w_kl r_k                                               (37), (48)

Rule basis (option ``basis``, not from paper):

* ``"printed"`` (default) -- ``exp(-theta^2/2) Pi_j(theta)`` with the recursion (44) as printed.  It is
  not normalised: Pi_5(0) = 32, so a rule that does not fire still outputs (1 - psi) 32, and
  ||r||^2 = 5205 at e = 0;
* ``"hermite_functions"`` -- the orthonormal Hermite functions
  ``psi_m(theta) = H_m(theta) exp(-theta^2/2) / (2^m m! sqrt(pi))^(1/2)`` with ``m = j - 1``.  Pi_1 = 1,
  Pi_2 = 2 theta is the physicists' Hermite recursion H_m = 2 theta H_(m-1) - 2(m-1) H_(m-2) with
  m = n - 1; the printed coefficient 2(n-1) is that recursion's 2(m-1) off by one (docs/equations.md#s002-mfnn notes
  the textbook 2(n-2)).  The normalised functions are bounded, |psi_m| <= pi^(-1/4) = 0.751 for all m
  and theta, so ||r||^2 <= 25/sqrt(pi) = 14.1 whatever the memberships do (5.29 at e = 0 with the
  centres and widths of seed 002's case study).  Evaluated by the stable three-term recursion
  psi_0 = pi^(-1/4) exp(-theta^2/2), psi_1 = sqrt(2) theta psi_0,
  psi_m = sqrt(2/m) theta psi_(m-1) - sqrt((m-1)/m) psi_(m-2).

Membership cutoff (option ``mf_cutoff`` = A, not from paper): ``kappa = (exp(-x) - exp(-A)) / (1 - exp(-A))``
when ``x < A`` and exactly 0 otherwise, x = c (...)^2 / b^2 of (46)-(47): the Gaussian shifted down by
exp(-A) and rescaled so that it is 1 at x = 0 and reaches 0 continuously at x = A (it differs from
exp(-x) by less than exp(-A) = 2.1e-9 for A = 20).  A membership far out in the tail is then "does
not fire" in both precisions instead of a number that its products with other small factors (rule
activations theta, the gradients dr/dvarpi, w_hat zeta) push into the subnormal range, where x86-64 SSE
arithmetic takes microcode assists (the float step of ``fomr_fst_smc`` took 2.5x its double step, 3x its
own time with flush-to-zero set) and ``float`` loses all relative precision.  Continuity matters: the
first form, ``exp(-x)`` cut to 0 at A, jumped by exp(-A) there, and a float rounding that moved x across
A changed the learning by that jump (the float build's per-step error reached 5x the error of
float32-rounded inputs).  ``None`` (no cutoff) is the plain (46)-(47).

varpi1 = centres a, varpi2 = widths b (the paper's text contradicts itself; (46)-(47) decide),
varpi3, varpi4 inner-feedback gains, varpi5 outer-feedback gain.  Learning laws (Theorem 2),
explicit Euler at Ts with zeta = Xi^T s::

    dw_hat/dt      = tau_w r_hat zeta^T
    dvarpi_i/dt    = tau_i (dr/dvarpi_i)^T w_hat zeta,   i = 1..5

The gradients dr/dvarpi_i are derivatives of this sample's r with the recurrent quantities
(kappa(N-1), r(N-1), y(N-1)) held constant -- a one-step truncated gradient (not from paper).  The
products (dr/dvarpi)^T w_hat zeta are formed by one reverse-mode sweep (CasADi ``jtimes``, a
vector-Jacobian product) over all learned quantities at once, never as Jacobian matrices: 2752
instead of 5465 operations per step of ``fomr_fst_smc``.  The
widths are kept above 10 % of their initial values (a projection the paper does not state, so
the 1/b^2 of (46)-(47) can never divide by zero).

Projection box (argument ``box``, not from paper, docs/equations.md#s002-mfnn): each learned quantity
is clamped into a box after its update -- |w_hat| <= box["w"], |a| <= box["centre"],
b <= box["width"], |varpi3|, |varpi4|, |varpi5| <= box["varpi"] -- the projection modification of
robust adaptive control (an update leaving the box is put back on its boundary).  Inside the box the
learning law is the one above; each clamp is tagged ``proj_<slot>`` (role ``projection``, nonzero
while it acts) and the analysis reads it as 0, as the proof of Theorem 2 assumes bounded learned
quantities.  What it prevents: without it a burst of extreme in-range errors teaches varpi5 ~ 1e12,
and (eps - a)^2 / b^2 of (46)-(47) then overflows float.  ``None`` is the printed, unbounded law.

Every weight and parameter is an explicit state slot: ``<name>_w`` (25 x 2, column-major by
channel), ``<name>_a1_<i>`` / ``<name>_a2_<j>`` (centres, one slot each because their initial values
differ), ``<name>_b1``, ``<name>_b2``, ``<name>_v3``, ``<name>_v4``, ``<name>_v5``, and the recurrent
memories ``<name>_k1``, ``<name>_k2``, ``<name>_r``, ``<name>_y``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from smcgen.core.params import ParameterError

__all__ = ["check_box", "project", "hermite_type", "hermite_function", "rule_basis", "membership", "mfnn_forward",
           "mfnn_estimator"]

N_MF = 5
BASES = ("printed", "hermite_functions")
BOX_KEYS = ("w", "centre", "width", "varpi")


def check_box(box, widths, where: str = "mfnn_estimator"):
    """``box`` validated (None, or a mapping of :data:`BOX_KEYS` to finite positive bounds, the width
    bound above the widths' floor 0.1 max(widths)); a :class:`~smcgen.core.params.ParameterError`
    naming the bound otherwise.

    Parameters
    ----------
    box : None or mapping
        The projection box of :func:`mfnn_estimator`.
    widths : array_like
        The initial widths b (their floor is 10 % of the initial value).
    where : str, optional
        Who asks (the start of the error message).

    Returns
    -------
    None or dict
        The box as a plain dict of floats.
    """
    if box is None:
        return None
    if not hasattr(box, "keys") or set(box.keys()) != set(BOX_KEYS):
        raise ParameterError(f"{where}: option mfnn_box = {box!r} violates mfnn_box = None or keys {BOX_KEYS} (docs/equations.md#s002-mfnn)")
    out = {}
    for k in BOX_KEYS:
        v = box[k]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"{where}: option mfnn_box[{k!r}] = {v!r} violates 0 < bound < inf (docs/equations.md#s002-mfnn)")
        out[k] = float(v)
    floor = 0.1 * float(np.max(widths))
    if not out["width"] > floor:
        raise ParameterError(f"{where}: option mfnn_box['width'] = {out['width']!r} violates width bound > 0.1 max(widths) = "
                             f"{floor!r} (docs/equations.md#s002-mfnn)")
    return out


def project(b, slot: str, nxt, lo: float, hi: float):
    """``nxt`` clamped into ``[lo, hi]`` (element-wise); the clamp tagged ``proj_<slot>`` (role
    ``projection``: nonzero while it acts, read as 0 by the analysis).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    slot : str
        The learned slot the update is for (names the tag).
    nxt : casadi.SX
        The update.
    lo, hi : float
        The box.

    Returns
    -------
    casadi.SX
        The projected update.

    Examples
    --------
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.estimators import project
    >>> class Boxed(Law):
    ...     inputs, outputs = (Signal("g"),), (Signal("w"),)
    ...     def define(self, b):
    ...         w = b.state("w", doc="a learned weight")
    ...         b.update("w", project(b, "w", w + b.Ts * b.inp.g, -1.0, 1.0))
    ...         b.output("w", w)
    >>> ref = Boxed(Ts=0.5).instance()
    >>> [ref.step(g=2.0)["w"] for _ in range(4)]
    [0.0, 1.0, 1.0, 1.0]
    """
    out = b.tag(f"proj_{slot}", ca.logic_or(nxt > hi, nxt < lo), eq="docs/equations.md#s002-mfnn",
                doc=f"{slot} projected into [{lo:g}, {hi:g}]", role="projection", box=(nxt, float(lo), float(hi)))
    return ca.if_else(out, ca.fmin(ca.fmax(nxt, lo), hi), nxt)


def hermite_type(theta, n: int):
    """Pi_n(theta) of Eq. (44) as printed: Pi_1 = 1, Pi_2 = 2 theta, Pi_n = 2 theta Pi_(n-1) - 2(n-1) Pi_(n-2).

    Parameters
    ----------
    theta : casadi.SX or float
        The argument.
    n : int
        Order, >= 1.
    """
    if n < 1:
        raise ParameterError(f"hermite_type: order n = {n} violates n >= 1 (Eq. 44)")
    p_prev, p = None, 1.0 + 0.0 * theta
    if n == 1:
        return p
    p_prev, p = p, 2.0 * theta
    for m in range(3, n + 1):
        p_prev, p = p, 2.0 * theta * p - 2.0 * (m - 1) * p_prev
    return p


def hermite_function(theta, m: int):
    """Orthonormal Hermite function psi_m(theta) = H_m(theta) exp(-theta^2/2) / (2^m m! sqrt(pi))^(1/2).

    Parameters
    ----------
    theta : casadi.SX or casadi.DM or float
        Argument (the rule activation theta_k of Eq. 45).
    m : int
        Order, m >= 0 (the rule basis ``"hermite_functions"`` uses m = j - 1 for the printed Pi_j of Eq. 44).

    Returns
    -------
    Same type as ``theta``: psi_m(theta), by the three-term recursion
    psi_m = sqrt(2/m) theta psi_(m-1) - sqrt((m-1)/m) psi_(m-2), psi_0 = pi^(-1/4) exp(-theta^2/2).
    """
    if m < 0:
        raise ParameterError(f"hermite_function: order m = {m} violates m >= 0 (Hermite functions, basis of Eq. 43)")
    p_prev, p = None, math.pi ** -0.25 * ca.exp(-0.5 * theta * theta)
    for k in range(1, m + 1):
        nxt = math.sqrt(2.0 / k) * theta * p if k == 1 else math.sqrt(2.0 / k) * theta * p - math.sqrt((k - 1) / k) * p_prev
        p_prev, p = p, nxt
    return p


def rule_basis(theta, j: int, basis: str = "printed"):
    """The rule-layer function of Eq. (43) for the second-input index ``j`` (1..5).

    Parameters
    ----------
    theta : casadi.SX or casadi.DM or float
        Rule activation theta_k (Eq. 45).
    j : int
        Polynomial index of Eq. (43), j >= 1.
    basis : {"printed", "hermite_functions"}
        ``"printed"``: exp(-theta^2/2) Pi_j(theta) with Eq. (44) as printed; ``"hermite_functions"``:
        the orthonormal Hermite function psi_(j-1)(theta) (module docstring).

    Returns
    -------
    Same type as ``theta``.
    """
    if basis == "printed":
        return ca.exp(-0.5 * theta * theta) * hermite_type(theta, j)
    if basis == "hermite_functions":
        return hermite_function(theta, j - 1)
    raise ParameterError(f"rule_basis: basis = {basis!r} violates basis in {BASES} (Eqs. 43-44)")


def membership(x, cutoff=None):
    """Gaussian membership exp(-x) of Eqs. (46)-(47), x = c (...)^2 / b^2 >= 0; with a cutoff A the shifted
    exponential (exp(-x) - exp(-A)) / (1 - exp(-A)) below A and exactly 0 from A on (continuous at A).

    Parameters
    ----------
    x : casadi.SX
        The exponent, >= 0.
    cutoff : float, optional
        The membership cutoff A (module docstring); None: the plain exponential.
    """
    if cutoff is None:
        return ca.exp(-x)
    fires = x < cutoff  # 1 or 0; a comparison has a zero derivative, so the Jacobians stay as small as exp's
    tail = math.exp(-float(cutoff))
    # (exp(-x) - exp(-A)) / (1 - exp(-A)): 1 at x = 0, 0 at x = A, continuous; beyond A, fires = 0: exp(-0)
    # is evaluated (exp never underflows) and the product is 0
    return fires * ((ca.exp(-(fires * x)) - tail) / (1.0 - tail))


def mfnn_forward(eps1, eps2, a1, a2, b1, b2, v3, v4, k1p, k2p, rp, c, psi, basis: str = "printed", mf_cutoff=None):
    """Layers (43)-(47) for one sample: returns ``(kappa1, kappa2, theta, r)`` as lists of SX.

    Parameters
    ----------
    eps1, eps2 : casadi.SX
        Network inputs with the outer feedback (Eq. 42).
    a1, a2 : sequence of casadi.SX
        Membership centres (5 each).
    b1, b2 : sequence of casadi.SX
        Membership widths (5 each).
    v3, v4 : sequence of casadi.SX
        Inner-feedback gains (5 each).
    k1p, k2p : sequence of casadi.SX
        Memberships of the previous sample (5 each).
    rp : sequence of casadi.SX
        Rule outputs of the previous sample (25).
    c : casadi.SX
        Membership sharpness.
    psi : casadi.SX
        Rule recurrence.
    basis : {"printed", "hermite_functions"}, optional
        Rule basis of Eq. (43) (:func:`rule_basis`).
    mf_cutoff : float, optional
        Membership cutoff A (:func:`membership`; None = plain exponential).
    """
    k1 = [membership(c * (eps1 + v3[i] * k1p[i] - a1[i]) ** 2 / (b1[i] * b1[i]), mf_cutoff) for i in range(N_MF)]
    k2 = [membership(c * (eps2 + v4[j] * k2p[j] - a2[j]) ** 2 / (b2[j] * b2[j]), mf_cutoff) for j in range(N_MF)]
    theta, r = [], []
    for i in range(N_MF):
        for j in range(N_MF):
            th = k1[i] * k2[j]
            kidx = N_MF * i + j
            theta.append(th)
            r.append((1.0 - psi) * rule_basis(th, j + 1, basis) + psi * rp[kidx])
    return k1, k2, theta, r


def mfnn_estimator(b, name, e, zeta, tau_w, tau, w0, c, psi, centres, widths, varpi0, basis: str = "printed",
                   mf_cutoff=None, aw=None, box=None):
    """``G_hat`` (2 values) from the errors ``e``, learning with ``zeta = Xi^T s`` (Eqs. 37-48, Theorem 2).

    Tags ``<name>_eps`` (Eq. 42), ``<name>_theta`` (Eq. 45), ``<name>_r`` (Eq. 43) and ``G_hat`` (Eq. 48).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Prefix of the slots (see the module docstring).
    e : sequence of casadi.SX
        The two tracking errors.
    zeta : sequence of casadi.SX
        ``Xi^T s``, the two learning signals.
    tau_w : casadi.SX
        Output-weight learning rate.
    tau : sequence of casadi.SX
        The five learning rates tau_1 .. tau_5.
    w0 : str
        Name of the parameter holding the initial output weight.
    c, psi : casadi.SX
        Membership sharpness and rule recurrence.
    centres, widths : numpy.ndarray
        2 x 5 initial centres and widths (widths equal within one input).
    varpi0 : (float, float, float)
        Initial inner (varpi3, varpi4) and outer (varpi5) feedback gains.
    basis : {"printed", "hermite_functions"}, optional
        Rule basis of Eq. (43).
    mf_cutoff : float, optional
        Membership cutoff A, or None (module docstring).
    aw : AntiWindup, optional
        The law's :class:`~.memory.AntiWindup`; the learned quantities (w_hat, varpi1 .. varpi5)
        then stop learning while the controls are limited (the recurrent memories keep running).
    box : mapping, optional
        The projection box of the learned quantities (module docstring), or None (unbounded).

    Returns
    -------
    (list of casadi.SX, casadi.SX)
        ``G_hat`` (2 values) and the rule outputs ``r`` (25 x 1).

    Examples
    --------
    The two-input network: its learned quantities and memories are 118 reals of the law's state (50 output
    weights, 10 centres, 10 widths, 11 feedback gains, 10 memberships, 25 rule outputs, 2 outputs), its
    estimate ``G_hat`` an estimate-role tag, 0 while the output weights are 0 and learning from then on:

    >>> import numpy as np
    >>> from smcgen.core import Law, Param, ParamSet, Signal
    >>> from smcgen.laws.blocks.estimators import mfnn_estimator
    >>> class Net(Law):
    ...     inputs = (Signal("e1"), Signal("e2"), Signal("z1"), Signal("z2"))
    ...     outputs = (Signal("G1"), Signal("G2"))
    ...     params = ParamSet([Param("w0", 0.0)])
    ...     def define(self, b):
    ...         i = b.inp
    ...         centres = np.tile(np.linspace(-1.0, 1.0, 5), (2, 1))
    ...         G, r = mfnn_estimator(b, "nn", [i.e1, i.e2], [i.z1, i.z2], 1.0, [0.1] * 5, "w0", 1.0, 0.5,
    ...                               centres, np.ones((2, 5)), (0.0, 0.0, 0.0))
    ...         b.output("G1", G[0])
    ...         b.output("G2", G[1])
    >>> law = Net(Ts=0.01)
    >>> law.nz, [t.name for t in law.tags if t.role == "estimate"]
    (118, ['G_hat'])
    >>> ref = law.instance()
    >>> ref.step(e1=0.1, e2=0.2, z1=1.0, z2=1.0)
    {'G1': 0.0, 'G2': 0.0}
    >>> ref.step(e1=0.1, e2=0.2, z1=1.0, z2=1.0)["G1"] > 0
    True
    """
    centres, widths = _checked_network(basis, mf_cutoff, centres, widths)
    box = check_box(box, widths)
    nr = N_MF * N_MF
    m = _network_memory(b, name, w0, centres, widths, varpi0)
    eps1 = e[0] + m.V5 * m.Yp[0]
    eps2 = e[1] + m.V5 * m.Yp[1]
    b.tag(f"{name}_eps", ca.vertcat(eps1, eps2), eq="Eq. 42", doc="network inputs e + varpi5 y(N-1)", role="intermediate")
    k1, k2, theta, r = mfnn_forward(eps1, eps2, m.a1, m.a2, [m.B1[i] for i in range(N_MF)], [m.B2[i] for i in range(N_MF)],
                                    [m.V3[i] for i in range(N_MF)], [m.V4[i] for i in range(N_MF)],
                                    [m.K1p[i] for i in range(N_MF)], [m.K2p[i] for i in range(N_MF)],
                                    [m.Rp[k] for k in range(nr)], c, psi, basis, mf_cutoff)
    rv = ca.vertcat(*r)
    b.tag(f"{name}_theta", ca.vertcat(*theta), eq="Eq. 45", doc="rule firing kappa_1i kappa_2j", role="intermediate")
    b.tag(f"{name}_r", rv, eq="Eq. 43", doc="recurrent rule outputs", role="intermediate")
    Wm = ca.reshape(m.W, nr, 2)
    G = [ca.dot(Wm[:, 0], rv), ca.dot(Wm[:, 1], rv)]
    b.tag("G_hat", ca.vertcat(*G), eq="Eq. 48", doc="MFNN estimate of the disturbance G", role="estimate")
    _learn(b, name, m, rv, zeta, tau_w, tau, widths, aw, box)
    b.update(f"{name}_k1", ca.vertcat(*k1))
    b.update(f"{name}_k2", ca.vertcat(*k2))
    b.update(f"{name}_r", rv)
    b.update(f"{name}_y", ca.vertcat(*G))
    return G, rv


def _checked_network(basis, mf_cutoff, centres, widths) -> tuple[np.ndarray, np.ndarray]:
    """The options of :func:`mfnn_estimator` checked (one-line error naming the one that fails);
    the centres and widths as 2 x 5 arrays."""
    if basis not in BASES:
        raise ParameterError(f"mfnn_estimator: basis = {basis!r} violates basis in {BASES} (Eqs. 43-44)")
    if mf_cutoff is not None and not (isinstance(mf_cutoff, (int, float)) and math.isfinite(mf_cutoff) and mf_cutoff > 0):
        raise ParameterError(f"mfnn_estimator: mf_cutoff = {mf_cutoff!r} violates mf_cutoff > 0, finite, or None (Eqs. 46-47)")
    centres = np.asarray(centres, dtype=float)
    widths = np.asarray(widths, dtype=float)
    if centres.shape != (2, N_MF) or widths.shape != (2, N_MF):
        raise ParameterError(f"mfnn_estimator: centres {centres.shape} / widths {widths.shape} violate shape (2, 5) (Eqs. 46-47)")
    if np.any(widths <= 0) or not np.all(np.isfinite(widths)):
        raise ParameterError(f"mfnn_estimator: widths = {widths.tolist()} violate b > 0 (Eqs. 46-47)")
    if np.ptp(widths[0]) != 0 or np.ptp(widths[1]) != 0:
        raise ParameterError("mfnn_estimator: widths must be equal within one input (one slot per input, Eqs. 46-47)")
    return centres, widths


@dataclass
class _NetworkMemory:
    """The state slots of one network (their symbols at this sample): learned quantities and recurrent memories."""

    W: ca.SX  # output weights, channel 1 then channel 2
    a1: list  # centres of input 1 (one slot each)
    a2: list  # centres of input 2
    B1: ca.SX  # widths of input 1
    B2: ca.SX  # widths of input 2
    V3: ca.SX  # inner-feedback gains of input 1
    V4: ca.SX  # inner-feedback gains of input 2
    V5: ca.SX  # outer-feedback gain
    K1p: ca.SX  # memberships of the previous sample, input 1
    K2p: ca.SX  # memberships of the previous sample, input 2
    Rp: ca.SX  # rule outputs of the previous sample
    Yp: ca.SX  # network outputs of the previous sample


def _network_memory(b, name, w0, centres, widths, varpi0) -> _NetworkMemory:
    """Allocate the network's slots (in the order of the generated state struct)."""
    nr = N_MF * N_MF
    W = b.state(f"{name}_w", 2 * nr, w0, doc="MFNN output weights w_hat (Eq. 48), channel 1 then channel 2")
    a1 = [b.state(f"{name}_a1_{i + 1}", 1, float(centres[0, i]), doc=f"MFNN centre a_1{i + 1} (varpi1)") for i in range(N_MF)]
    a2 = [b.state(f"{name}_a2_{j + 1}", 1, float(centres[1, j]), doc=f"MFNN centre a_2{j + 1} (varpi1)") for j in range(N_MF)]
    B1 = b.state(f"{name}_b1", N_MF, float(widths[0, 0]), doc="MFNN widths b_1i (varpi2)")
    B2 = b.state(f"{name}_b2", N_MF, float(widths[1, 0]), doc="MFNN widths b_2j (varpi2)")
    V3 = b.state(f"{name}_v3", N_MF, float(varpi0[0]), doc="MFNN inner-feedback gains varpi3")
    V4 = b.state(f"{name}_v4", N_MF, float(varpi0[1]), doc="MFNN inner-feedback gains varpi4")
    V5 = b.state(f"{name}_v5", 1, float(varpi0[2]), doc="MFNN outer-feedback gain varpi5")
    K1p = b.state(f"{name}_k1", N_MF, 0.0, doc="MFNN kappa_1i(N-1)")
    K2p = b.state(f"{name}_k2", N_MF, 0.0, doc="MFNN kappa_2j(N-1)")
    Rp = b.state(f"{name}_r", nr, 0.0, doc="MFNN rule outputs r_k(N-1)")
    Yp = b.state(f"{name}_y", 2, 0.0, doc="MFNN outputs y_l(N-1)")
    return _NetworkMemory(W, a1, a2, B1, B2, V3, V4, V5, K1p, K2p, Rp, Yp)


def _learn(b, name, m: _NetworkMemory, rv, zeta, tau_w, tau, widths, aw, box) -> None:
    """The learning laws of Theorem 2 (Eqs. 56): ``w_hat += Ts tau_w r zeta^T``,
    ``varpi_i += Ts tau_i (dr/dvarpi_i)^T w_hat zeta``, each projected into ``box`` and held by ``aw``."""
    nr = N_MF * N_MF
    Wm = ca.reshape(m.W, nr, 2)
    z = ca.vertcat(zeta[0], zeta[1])

    def learn(slot, prev, nxt, key=None):
        if box is not None and key is not None:  # the box's bound of this quantity, symmetric
            nxt = project(b, slot, nxt, -box[key], box[key])
        if aw is None:
            b.update(slot, nxt)
        else:
            aw.update(slot, prev, nxt)

    learn(f"{name}_w", m.W, m.W + b.Ts * tau_w * ca.vertcat(rv * zeta[0], rv * zeta[1]), "w")
    wz = ca.mtimes(Wm, z)  # (25 x 1) = w_hat zeta
    groups = [
        (ca.vertcat(*m.a1, *m.a2), tau[0]), (ca.vertcat(m.B1, m.B2), tau[1]), (m.V3, tau[2]), (m.V4, tau[3]), (m.V5, tau[4]),
    ]
    # one reverse-mode sweep: (dr/dvarpi)^T (w_hat zeta) for every learned quantity at once
    allv = ca.vertcat(*[v for v, _ in groups])
    g_all = ca.jtimes(rv, allv, wz, True)
    steps, o = [], 0
    for var, rate in groups:
        n = var.numel()
        steps.append(var + b.Ts * rate * g_all[o:o + n])
        o += n
    sa, sb, s3, s4, s5 = steps
    for i in range(N_MF):
        learn(f"{name}_a1_{i + 1}", m.a1[i], sa[i], "centre")
        learn(f"{name}_a2_{i + 1}", m.a2[i], sa[N_MF + i], "centre")
    learn(f"{name}_b1", m.B1, ca.fmax(sb[0:N_MF], 0.1 * float(widths[0, 0])), "width")
    learn(f"{name}_b2", m.B2, ca.fmax(sb[N_MF:], 0.1 * float(widths[1, 0])), "width")
    learn(f"{name}_v3", m.V3, s3, "varpi")
    learn(f"{name}_v4", m.V4, s4, "varpi")
    learn(f"{name}_v5", m.V5, s5, "varpi")
