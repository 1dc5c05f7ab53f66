"""Adaptive gains and approximating networks, seed 000 Eqs. (42)-(48).

* :func:`bspline_activation`, :func:`bspline_rbf` -- radial-basis activations with a cubic B-spline (Eq. 45);
* :func:`bspline_rbf_gain` -- the adaptive switching gain ``g0_hat = W_hat^T H(x)`` with the weight
  law ``dW_hat/dt = varsigma eta H(x) |s|`` (Eq. 44), committed by the law.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from smcgen.core.params import ParameterError
from smcgen.laws.blocks.memory import freeze_tag

__all__ = ["bspline_activation", "bspline_rbf", "RBFGain", "bspline_rbf_gain"]


def bspline_activation(r, h, norm: str = "h2"):
    """Cubic B-spline of seed 000 Eq. (45) at distance ``r`` with width ``h``::

        H = [h^3 + 3h^2(h-r) + 3h(h-r)^2 - 3(h-r)^3] / N,   0 <= r <= h
          = (2h - r)^3 / N,                                 h < r <= 2h
          = 0,                                              r > 2h

    Parameters
    ----------
    r : casadi.SX
        Distance to the centre.
    h : float
        Width.
    norm : {"h2", "h3"}, optional
        ``N = 4 h^2`` as printed (``"h2"``, H(0) = h) or the standard ``4 h^3`` (``"h3"``, H(0) = 1).
    """
    if norm not in ("h2", "h3"):
        raise ParameterError(f"bspline_activation: norm = {norm!r} violates norm in ('h2', 'h3') (Eq. 45)")
    N = 4.0 * h * h if norm == "h2" else 4.0 * h * h * h
    dlt = h - r
    inner = (h**3 + 3.0 * h * h * dlt + 3.0 * h * dlt * dlt - 3.0 * dlt**3) / N
    outer = (2.0 * h - r) ** 3 / N
    return ca.if_else(r <= h, inner, ca.if_else(r <= 2.0 * h, outer, 0.0))


def bspline_rbf(x, centres: np.ndarray, widths: np.ndarray, norm: str = "h2"):
    """Activation vector ``H(x)`` (m x 1) for centres ``o`` (n x m) and widths ``h`` (m), Euclidean distance.

    Parameters
    ----------
    x : sequence of casadi.SX
        The network input (n values).
    centres : numpy.ndarray
        ``n x m`` centres (Eq. 48).
    widths : numpy.ndarray
        ``m`` widths, all > 0 (Eq. 47).
    norm : {"h2", "h3"}, optional
        Normaliser of :func:`bspline_activation`.
    """
    centres = np.asarray(centres, dtype=float)
    widths = np.asarray(widths, dtype=float).ravel()
    if centres.ndim != 2 or centres.shape[1] != widths.size:
        raise ParameterError(f"bspline_rbf: centres shape {centres.shape} and widths {widths.size} disagree (Eq. 48)")
    if np.any(~np.isfinite(widths)) or np.any(widths <= 0):
        raise ParameterError(f"bspline_rbf: widths h = {widths.tolist()} violate h_i > 0 (Eq. 47)")
    H = []
    for i in range(widths.size):
        sq = None
        for j in range(centres.shape[0]):
            dj = x[j] - float(centres[j, i])
            sq = dj * dj if sq is None else sq + dj * dj
        H.append(bspline_activation(ca.sqrt(sq), float(widths[i]), norm))
    return ca.vertcat(*H)


RATE_FORMS = ("eta_abs_s", "abs_s_over_eta", "eta_s")


@dataclass
class RBFGain:
    """The adaptive switching gain of Eq. (44) (returned by :func:`bspline_rbf_gain`).

    Attributes
    ----------
    b : StepBuilder
        The law's builder (the update goes through it).
    name : str
        The weights' slot.
    H : casadi.SX
        Activations ``H(x)`` (m x 1).
    W : casadi.SX
        Weights ``W_hat`` at this sample.
    g0 : casadi.SX
        ``g0_hat = W_hat^T H(x)``.
    next : casadi.SX
        The weights after this sample's Euler step (bounded when ``w_max`` was given).
    """

    b: object
    name: str
    H: ca.SX
    W: ca.SX
    g0: object
    next: object

    def commit(self, freeze=None):
        """Store the updated weights, or keep them while ``freeze`` is nonzero (conditional adaptation).

        Parameters
        ----------
        freeze : casadi.SX, optional
            Nonzero keeps the weights, e.g. while the actuator is saturated and a larger gain would
            drive it further out (:func:`smcgen.laws.blocks.memory.windup_freeze`).

        Returns
        -------
        casadi.SX
            The next weights.
        """
        nxt = self.next if freeze is None else ca.if_else(freeze_tag(self.b, self.name, freeze), self.W, self.next)
        self.b.update(self.name, nxt)
        return nxt


def bspline_rbf_gain(b, name: str, x, s, varsigma, eta, centres, widths, norm: str = "h2", w_max=None,
                     rate_form: str = "eta_abs_s", w0: float = 0.0) -> RBFGain:
    """Adaptive switching gain ``g0_hat = W_hat^T H(x)``, ``dW_hat/dt = varsigma eta H(x) |s|`` (Eq. 44).

    Weights start at ``w0`` (default 0; the paper gives no W_hat(0)) and are integrated by explicit
    Euler at Ts.  ``rate_form`` selects the adaptation law read from the garbled Eq. (44):

    * ``"eta_abs_s"`` (default): dW/dt = varsigma eta H |s| -- the form the proof (53) needs;
    * ``"abs_s_over_eta"``: dW/dt = varsigma H |s| / eta (not from paper, an alternative reading);
    * ``"eta_s"``: dW/dt = varsigma eta H s, the printed symbols without the absolute value (not
      from paper; W_hat can decrease and g0_hat can become negative).

    Tags ``H`` (Eq. 45), ``g0_hat`` and ``<name>_step`` (Eq. 44).

    Parameters
    ----------
    b : StepBuilder
        The law's builder.
    name : str
        Slot of the weights ``W_hat``.
    x : sequence of casadi.SX
        The network input (e.g. ``[e, edot]``, Eq. 46).
    s : casadi.SX
        The sliding variable driving the adaptation.
    varsigma, eta : casadi.SX
        Adaptation rate and surface gain of Eq. (44).
    centres, widths : numpy.ndarray
        Centres ``o`` (n x m, Eq. 48) and widths ``h`` (m, Eq. 47).
    norm : {"h2", "h3"}, optional
        Normaliser of :func:`bspline_activation`.
    w_max : float, optional
        Each weight is clipped to ``[0, w_max]`` (projection onto a bounded set); default unbounded.
    rate_form : {"eta_abs_s", "abs_s_over_eta", "eta_s"}, optional
        The adaptation law (above).
    w0 : float, optional
        Initial value of every weight.

    Returns
    -------
    RBFGain
        :meth:`RBFGain.commit` once, optionally with a freeze condition (conditional adaptation).

    Examples
    --------
    The gain ``W^T H(x)`` grows while ``|s|`` is nonzero and stays once ``s = 0``:

    >>> import numpy as np
    >>> from smcgen.core import Law, Signal
    >>> from smcgen.laws.blocks.adaptive import bspline_rbf_gain
    >>> class Gain(Law):
    ...     inputs, outputs = (Signal("e"), Signal("s")), (Signal("g0"),)
    ...     def define(self, b):
    ...         g = bspline_rbf_gain(b, "W", [b.inp.e], b.inp.s, 1.0, 1.0, np.array([[-1.0, 0.0, 1.0]]), np.array([1.0, 1.0, 1.0]))
    ...         b.output("g0", g.g0)
    ...         g.commit()
    >>> ref = Gain(Ts=0.5).instance()
    >>> [round(ref.step(e=0.0, s=v)["g0"], 6) for v in (1.0, 1.0, 0.0, 0.0)]
    [0.0, 0.5625, 1.125, 1.125]
    """
    if rate_form not in RATE_FORMS:
        raise ParameterError(f"bspline_rbf_gain {name}: rate_form = {rate_form!r} violates rate_form in {RATE_FORMS} (Eq. 44)")
    H = bspline_rbf(x, centres, widths, norm)
    b.tag("H", H, eq="Eq. 45", doc="cubic B-spline activation of the RBF network", role="intermediate")
    m = H.shape[0]
    W = b.state(name, m, float(w0), doc="RBF weights W_hat (Eq. 44)")
    g0 = None
    for i in range(m):
        g0 = W[i] * H[i] if g0 is None else g0 + W[i] * H[i]
    b.tag("g0_hat", g0, eq="Eq. 44", doc="adaptive switching gain W_hat^T H(x)", role="adaptive_gain")
    if rate_form == "eta_abs_s":
        step, words = b.Ts * varsigma * eta * H * ca.fabs(s), "Ts varsigma eta H(x) |s|"
    elif rate_form == "abs_s_over_eta":
        step, words = b.Ts * varsigma / eta * H * ca.fabs(s), "Ts varsigma H(x) |s| / eta"
    else:
        step, words = b.Ts * varsigma * eta * H * s, "Ts varsigma eta H(x) s"
    b.tag(f"{name}_step", step, eq="Eq. 44", doc=f"explicit Euler step {words} of the weights", role="intermediate")
    nxt = W + step
    if w_max is not None:
        nxt = ca.fmin(ca.fmax(nxt, 0.0), w_max)
    return RBFGain(b, name, H, W, g0, nxt)
