"""Proposed decoupled FST-SMC with the MFNN disturbance estimator, seed 002 Eqs. (15)-(22), (36)-(48).

On the inverse-system-decoupled model Xdot = A X + B U + G (Eq. 16), e = X - X_r::

    s      = e + lambda sig(e)^(eta1/eta2) + tau D^(rho-1) e                                   (17)
    Xi     = I + lambda (eta1/eta2) diag(|e|^(eta1/eta2 - 1))                                  (19)
    U_eq   = -B^-1 [ A X - dX_r/dt + Xi^-1 tau D^rho e ]                                        (19)
    U_sw   = B^-1 Xi^-1 ( -sigma1 Omega1(s) - sigma2 int_0^t Omega2(s) dt )                     (20)-(22)
    sigma1: +mu1 if sigma1 <= sigma_min or |s| >= omega1, else -mu1 (Sec. IV.B.1), sigma1(0) = sigma_min
    sigma2 = P + Q^2 + sigma1 Q                                                                 (30)
    U      = U_eq + U_sw + U_MFNN,   U_MFNN = -B^-1 G_hat                                       (36)

so that ds/dt = -sigma1 Omega1 - sigma2 int Omega2 + Xi (G - G_hat) (Eq. 25).  G_hat is the MFNN of
:mod:`smcgen.laws.blocks.estimators` (Eqs. 37-48) fed with e and learning with Xi^T s.

Option ``u_limits`` (default None: the paper has no actuator limits): ``((lo, hi) of delta_f,
(lo, hi) of M_z)``; the controls are clipped and, while either is limited, sigma1, int Omega2 and
the MFNN's learned weights are frozen (the two controls are coupled through B^-1, so the freeze does
not look at the direction; docs/equations.md#sall-actuator-limits).

Discretisation (not from paper): Ts = 1 ms; D^(rho-1), D^rho Grunwald-Letnikov with the paper's
"n = 5" terms (``L = 5``, option); int Omega2 by the backward rectangle rule; sigma1 and the MFNN
learning laws by explicit Euler.  P = 1, Q = 0.05 (satisfy Eq. 31 for sigma1 >= sigma_min, not from
paper).  Section V.A values: eta1 = 5, eta2 = 3, rho = alpha = 0.9, zeta1 = zeta2 = 1,
lambda = diag{2, 1}, sigma_min = (0.18, 0.3), omega1 = (0.0017, 0.002), tau = (1, 1),
mu1 = (0.01, 0.01), tau_w = 3e5, tau_i = 1e4, w = 0.1176 (initial output weights).

Option ``discretisation`` (not from paper, docs/implicit.md): ``"implicit"`` takes the backward-Euler step of each
channel's switching term (:func:`.blocks.super_twisting.implicit_switching`): the super-twisting core
``zeta1 sig(s)^0.5`` and ``0.5 zeta1^2 sign(s)`` of Omega2 implicit in closed form on the one-step model
``s_(k+1) = s_k + Ts (-sigma1 Omega1 - sigma2 int Omega2)`` (Eq. 25 without the estimation error), the powers
``sig(s)^alpha``, ``sig(s)^(alpha - 0.5)``, ``sig(s)^(2 alpha - 1)`` and the gains explicit.

MFNN options (not from paper, :mod:`smcgen.laws.blocks.estimators`): ``basis`` -- ``"printed"`` (default,
Eq. 44 as printed) or ``"hermite_functions"`` (orthonormal Hermite functions, ||r||^2 = 5.29 instead of
5205 at e = 0); ``mf_cutoff`` -- memberships are exactly 0 from c (...)^2 / b^2 = A on, reached continuously (default A = 20, see MF_CUTOFF).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from smcgen.core.law import Option
from smcgen.core.params import Param, ParameterError, in_range, nonnegative, positive

from smcgen.laws.blocks.estimators import BASES, check_box, mfnn_estimator
from smcgen.laws.blocks.gl import gl_derivative
from smcgen.laws.blocks.memory import AntiWindup, check_limits, integrate_aw
from smcgen.laws.blocks.super_twisting import adaptive_sigma1, implicit_switching, omega1, omega2
from smcgen.laws.blocks.switching import check_discretisation
from smcgen.laws.fomr.common import (CONTROLS, DIAG, ETA_RATIO, INVERSE, SURFACE_PARAMS, FOMRLaw, check_inverse, model, signals,
                                     terminal_surface)
from smcgen.models.fomr_single_track import INVERTIBLE
from smcgen.core.symbolic import Signal
from smcgen.laws.fomr.analysis import ASSUMPTIONS, FSTSMCAnalysis

__all__ = ["CENTRES", "MF_CUTOFF", "MFNN_BOX", "FSTSMC", "FSTSMCRetuned"]

# MFNN layout (docs/equations.md#s002-mfnn-layout, not from paper): error ranges of Tables 2 and 4
CENTRES = np.array([[-0.01, -0.005, 0.0, 0.005, 0.01], [-0.04, -0.02, 0.0, 0.02, 0.04]])
WIDTHS = np.array([[0.005] * 5, [0.02] * 5])
VARPI0 = (0.1, 0.1, 0.1)
# Membership cutoff A (option mf_cutoff, not from paper): kappa = 0 where c (...)^2 / b^2 >= A (the Gaussian
# shifted down by exp(-A) below it, so kappa is continuous), see
# smcgen.laws.blocks.estimators.  Why a default: with the case study's widths and varpi3 = varpi4 = 0.1 the
# inner recurrence kappa(N) = exp(-c (eps + varpi kappa(N-1) - a)^2 / b^2) of (46)-(47) has no stable fixed
# point for the inner memberships (|d kappa / d kappa(N-1)| reaches 0.86 varpi / b = 17 for b = 0.005); at
# e = 0 it alternates between 1 and exp(-400) (a = 0, b = 0.005), exp(-25) (a = 0, b = 0.02) or exp(-40)
# (|a| = b = 0.005).  Products of such memberships in theta and in the gradients dr/dvarpi fall below the
# smallest normal float (1.2e-38): the float step then ran on subnormal operands in 2966 of 4000 Case-1
# samples and took 2.5x the double step on x86-64.  A = 20 (exp(-20) = 2.1e-9) removes the subnormals;
# Case 1 metrics change by < 1e-5 relative.  It does not make Case 2 insensitive to the last bit: with and
# without it some one- to four-ulp nudges of psi_r move the sideslip Max by 1-95 % (glibc's libm code paths
# differ likewise), so this loop's figures are compared within measured tolerances (docs/reproducibility.md).
MF_CUTOFF = 20.0
# Projection box of the learned MFNN quantities (option mfnn_box, not from paper, docs/equations.md#s002-mfnn):
# |w_hat| <= 1, |a| <= 1, b <= 1, |varpi3,4,5| <= 1.  Along the case study's scenes (default and tuned
# gains) the learned values stay below 0.01 (w_hat), 0.19 (a), 0.07 (b) and 0.11 (varpi), so the box never
# acts there; it keeps every learned quantity bounded after bursts of extreme in-range errors, where the
# unbounded law learned varpi5 ~ 1e12 and the float step overflowed.  The paper-rate variants keep the
# printed, unbounded learning law (None).
MFNN_BOX = {"w": 1.0, "centre": 1.0, "width": 1.0, "varpi": 1.0}

FST_PARAMS = [
    Param("tau1", 1.0, unit="-", doc="fractional surface weight tau (channel 1)", symbol="tau", eq="Eq. 17, Sec. V.A", conditions=(positive(),)),
    Param("tau2", 1.0, unit="-", doc="fractional surface weight tau (channel 2)", symbol="tau", eq="Eq. 17, Sec. V.A", conditions=(positive(),)),
    Param("zeta1", 1.0, unit="-", doc="Omega1 gain zeta1", symbol="zeta1", eq="Eq. 21, Sec. V.A", conditions=(positive(),)),
    Param("zeta2", 1.0, unit="-", doc="Omega1 gain zeta2", symbol="zeta2", eq="Eq. 21, Sec. V.A", conditions=(positive(),)),
    Param("alpha", 0.9, unit="-", doc="fractional power of Omega1", symbol="alpha", eq="Eqs. 21-22, Sec. V.A", conditions=(in_range(0.5, 1.0, False, True),)),
    Param("sigma_min_1", 0.18, unit="-", doc="floor of sigma1 (channel 1)", symbol="sigma_min", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("sigma_min_2", 0.3, unit="-", doc="floor of sigma1 (channel 2)", symbol="sigma_min", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("omega1_1", 0.0017, unit="rad", doc="|s| threshold of the sigma1 rule (channel 1)", symbol="omega1", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("omega1_2", 0.002, unit="rad/s", doc="|s| threshold of the sigma1 rule (channel 2)", symbol="omega1", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("mu1_1", 0.01, unit="1/s", doc="sigma1 adaptation rate (channel 1)", symbol="mu1", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("mu1_2", 0.01, unit="1/s", doc="sigma1 adaptation rate (channel 2)", symbol="mu1", eq="Sec. IV.B.1, V.A", conditions=(positive(),)),
    Param("P", 1.0, unit="-", doc="Lyapunov-matrix constant P", symbol="P", eq="Eqs. 27-31", conditions=(positive(),), source="not from paper"),
    Param("Q", 0.05, unit="-", doc="Lyapunov-matrix constant Q", symbol="Q", eq="Eqs. 27-31", conditions=(positive(),), source="not from paper"),
]
MFNN_PARAMS = [
    Param("tau_w", 3e5, unit="-", doc="MFNN output-weight learning rate", symbol="tau_w", eq="Theorem 2, Sec. V.A", conditions=(positive(),)),
    *[Param(f"tau_v{i}", 1e4, unit="-", doc=f"MFNN learning rate of varpi{i}", symbol=f"tau_{i}", eq="Theorem 2, Sec. V.A", conditions=(nonnegative(),)) for i in range(1, 6)],
    Param("w0", 0.1176, unit="-", doc="initial MFNN output weights", symbol="w", eq="Sec. V.A (read as w_hat(0))", conditions=()),
    Param("c_mf", 1.0, unit="-", doc="membership sharpness c", symbol="c", eq="Eqs. 46-47", conditions=(positive(),), source="not from paper"),
    Param("psi_r", 0.5, unit="-", doc="rule recurrence psi_k", symbol="psi_k", eq="Eq. 43", conditions=(in_range(0.0, 1.0, False, True),), source="not from paper"),
]


class FSTSMC(FOMRLaw):
    """The law with every value as printed in Section V.A (registered as ``fomr_fst_smc_paper``)."""

    name = "fomr_fst_smc_paper"
    title = "FST-SMC + MFNN (paper MFNN rates)"
    source = "seed 002, Eqs. (15)-(22), (30), (36)-(48), Sec. IV.B, V.A"
    outputs = CONTROLS + DIAG + (
        Signal("sigma1_1", "-", "adaptive gain sigma1, channel 1"),
        Signal("sigma1_2", "-", "adaptive gain sigma1, channel 2"),
        Signal("G1_hat", "rad/s", "estimated disturbance G1 (MFNN)"),
        Signal("G2_hat", "rad/s^2", "estimated disturbance G2 (MFNN)"),
    )
    own_params = SURFACE_PARAMS + FST_PARAMS + MFNN_PARAMS
    relations = [INVERTIBLE, ETA_RATIO]

    option_docs = (
        Option("rho", "fractional order rho of D^(rho-1) e and D^rho e (Eq. 17)"),
        Option("L", "Grunwald-Letnikov memory [samples] (docs/equations.md#sall-gl)"),
        INVERSE,
        Option("mfnn", "MFNN disturbance estimator in the control (Eq. 36)"),
        Option("centres", "MFNN membership centres a, one row per error (Eqs. 46-47, docs/equations.md#s002-mfnn-layout)",
               applies=lambda o: bool(o["mfnn"])),
        Option("widths", "MFNN membership widths b (Eqs. 46-47)", applies=lambda o: bool(o["mfnn"])),
        Option("varpi0", "initial feedback gains varpi3, varpi4, varpi5 (Eqs. 42, 46-47)", applies=lambda o: bool(o["mfnn"])),
        Option("basis", "MFNN rule basis: printed (Eqs. 43-44) or hermite_functions (orthonormal)", applies=lambda o: bool(o["mfnn"])),
        Option("mf_cutoff", "MFNN membership cutoff A: exp(-x) is 0 for x >= A (Eqs. 46-47)", none="none (plain exponential)",
               applies=lambda o: bool(o["mfnn"])),
        Option("mfnn_box", "projection box of the learned MFNN quantities: bounds of |w_hat|, |a|, b, |varpi3,4,5| "
               "(docs/equations.md#s002-mfnn)", none="none (the printed, unbounded learning law)",
               applies=lambda o: bool(o["mfnn"])),
        Option("u_limits", "limits of (delta_f, M_z); none: not limited (docs/equations.md#sall-actuator-limits)"),
        Option("discretisation", "explicit (the paper's) or implicit (backward-Euler super-twisting core, "
               "docs/equations.md#sall-implicit)", applies=lambda o: o["discretisation"] != "explicit"),
    )

    @property
    def assumptions(self):
        return ASSUMPTIONS

    @classmethod
    def default_options(cls):
        return {"rho": 0.9, "L": 5, "inverse": "exact", "mfnn": True, "centres": CENTRES, "widths": WIDTHS, "varpi0": VARPI0,
                "basis": "printed", "mf_cutoff": MF_CUTOFF, "mfnn_box": None, "u_limits": None,
                "discretisation": "explicit"}

    def validate_options(self):
        o = self.options
        if not (0.0 < float(o["rho"]) < 1.0):
            raise ParameterError(f"{self.title}: option rho = {o['rho']!r} violates 0 < rho < 1 (Eq. 17)")
        if int(o["L"]) != o["L"] or o["L"] < 1:
            raise ParameterError(f"{self.title}: option L = {o['L']!r} violates L positive integer (GL memory, Eq. 17)")
        check_inverse(self)
        if o["basis"] not in BASES:
            raise ParameterError(f"{self.title}: option basis = {o['basis']!r} violates basis in {BASES} (Eqs. 43-44)")
        A = o["mf_cutoff"]
        if A is not None and not (isinstance(A, (int, float)) and math.isfinite(A) and A > 0):
            raise ParameterError(f"{self.title}: option mf_cutoff = {A!r} violates mf_cutoff > 0, finite, or None (Eqs. 46-47)")
        o["mfnn_box"] = check_box(o["mfnn_box"], o["widths"], self.title)
        o["u_limits"] = check_limits(self.title, "u_limits", o["u_limits"], channels=2)
        check_discretisation(self.title, o["discretisation"])

    def analysis(self):
        return FSTSMCAnalysis(self, self.plant)

    def define(self, b):
        p, o = b.p, self.options
        aw = AntiWindup(b, o["u_limits"])
        X, Xr, Xrd, e = signals(b)
        b.tag("e", e, eq="Eq. 17", doc="tracking error X - X_r", role="error")
        bX, Dinv = model(b, self, o["inverse"])
        term, xi = terminal_surface(b, e)
        b.tag("Xi", ca.vertcat(*xi), eq="Eq. 19", doc="diagonal of Xi = I + lambda (eta1/eta2) |e|^(eta1/eta2 - 1)",
              role="intermediate")
        tau = [p.tau1, p.tau2]
        Dint = [gl_derivative(b, f"De_int{i + 1}", e[i], o["rho"] - 1.0, o["L"]) for i in range(2)]
        Dfr = [gl_derivative(b, f"De_frac{i + 1}", e[i], o["rho"], o["L"]) for i in range(2)]
        b.tag("D_int", ca.vertcat(*Dint), eq="Eq. 17", doc="D^(rho-1) e", role="fractional")
        b.tag("D_frac", ca.vertcat(*Dfr), eq="Eq. 19", doc="D^rho e", role="fractional")
        s = [e[i] + term[i] + tau[i] * Dint[i] for i in range(2)]
        b.tag("s", ca.vertcat(*s), eq="Eq. 17", doc="sliding variables", role="sliding_variable")
        # U_eq (19)
        inner = ca.vertcat(*[tau[i] * Dfr[i] / xi[i] for i in range(2)])
        U_eq = -ca.mtimes(Dinv, bX - Xrd + inner)
        b.tag("U_eq", U_eq, eq="Eq. 19", doc="equivalent control", role="equivalent_control")
        # U_sw (20)-(22) with the adaptive sigma1 and sigma2 = P + Q^2 + sigma1 Q (30)
        sig1 = [adaptive_sigma1(b, f"sigma1_{i + 1}", s[i], f"sigma_min_{i + 1}", [p.omega1_1, p.omega1_2][i],
                                [p.mu1_1, p.mu1_2][i], aw) for i in range(2)]
        b.tag("sigma1", ca.vertcat(*sig1), eq="Sec. IV.B.1", doc="adaptive gains sigma1", role="adaptive_gain")
        sw, sig2s, om1, om2, I2s = [], [], [], [], []
        for i in range(2):
            sig2 = p.P + p.Q * p.Q + sig1[i] * p.Q
            if o["discretisation"] == "implicit":  # backward-Euler super-twisting core (docs/equations.md#sall-implicit)
                nm = f"int_Omega2_{i + 1}"
                I_prev = b.state(nm, 1, 0.0, doc=f"integral of {nm}")
                sw_i, o1, o2, I2 = implicit_switching(b, f"sw{i + 1}", s[i], I_prev, p.zeta1, p.zeta2, p.alpha, sig1[i], sig2)
                b.tag(nm, I2, eq="docs/equations.md#sall-implicit", doc="running integral of the implicit Omega2",
                      role="intermediate")
                aw.update(nm, I_prev, I2, None)
                o1 = b.tag(f"Omega1_{i + 1}", o1, eq="Eq. 21", doc="Omega1 with its square-root term at k+1 (implicit)",
                           role="switching")
                o2 = b.tag(f"Omega2_{i + 1}", o2, eq="Eq. 22", doc="Omega2 with the implicit sign (implicit)", role="switching")
                sw.append(sw_i / xi[i])
            else:
                o2 = omega2(b, f"Omega2_{i + 1}", s[i], p.zeta1, p.zeta2, p.alpha)
                I2 = integrate_aw(b, f"int_Omega2_{i + 1}", o2, aw)
                o1 = omega1(b, f"Omega1_{i + 1}", s[i], p.zeta1, p.zeta2, p.alpha)
                sw.append((-sig1[i] * o1 - sig2 * I2) / xi[i])
            sig2s.append(sig2)
            om1.append(o1)
            om2.append(o2)
            I2s.append(I2)
        b.tag("sigma2", ca.vertcat(*sig2s), eq="Eq. 30", doc="sigma2 = P + Q^2 + sigma1 Q", role="adaptive_gain")
        b.tag("Omega1", ca.vertcat(*om1), eq="Eq. 21", doc="Omega1(s)", role="switching_function")
        b.tag("Omega2", ca.vertcat(*om2), eq="Eq. 22", doc="Omega2(s)", role="switching_function")
        b.tag("I_Omega2", ca.vertcat(*I2s), eq="Eq. 20", doc="int Omega2(s) dt", role="integral")
        U_sw = ca.mtimes(Dinv, ca.vertcat(*sw))
        b.tag("U_sw", U_sw, eq="Eq. 20", doc="switching control", role="switching")
        if o["mfnn"]:
            G, _ = mfnn_estimator(b, "mfnn", [e[0], e[1]], [xi[0] * s[0], xi[1] * s[1]], p.tau_w,
                                  [p.tau_v1, p.tau_v2, p.tau_v3, p.tau_v4, p.tau_v5], "w0", p.c_mf, p.psi_r,
                                  o["centres"], o["widths"], o["varpi0"], o["basis"], o["mf_cutoff"], aw, o["mfnn_box"])
        else:
            G = [0.0 * e[0], 0.0 * e[1]]
        b.tag("G_hat", ca.vertcat(*G), eq="Eq. 37, 48", doc="estimated disturbance (MFNN)", role="estimate")
        U = U_eq + U_sw - ca.mtimes(Dinv, ca.vertcat(*G))  # (36)
        b.tag("U", U, eq="Eq. 36", doc="control (delta_f, M_z) before the limits", role="control")
        aw.commit([U[0], U[1]])
        lim = o["u_limits"]
        if lim is not None:
            U = ca.vertcat(*[ca.fmin(ca.fmax(U[i], lim[i][0]), lim[i][1]) for i in range(2)])
        b.output("delta_f", U[0])
        b.output("M_z", U[1])
        b.output("e_beta", e[0])
        b.output("e_gamma", e[1])
        b.output("s1", s[0])
        b.output("s2", s[1])
        b.output("sigma1_1", sig1[0])
        b.output("sigma1_2", sig1[1])
        b.output("G1_hat", G[0])
        b.output("G2_hat", G[1])


class FSTSMCRetuned(FSTSMC):
    """The proposed law with a re-tuned MFNN learning setting (the registered ``fomr_fst_smc``).

    Why: with the printed Hermite-type basis (44) even a rule that does not fire outputs
    (1 - psi) Pi_j(0) (Pi_5(0) = 32), so ||r||^2 = 5205 at e = 0.  The output-weight law then acts as
    an integrator of gain tau_w ||r||^2 ~ 1.6e9 s^-2 at the paper's tau_w = 3e5; explicit Euler at
    Ts = 1 ms (and any sampling slower than ~25 us) cannot resolve it and the estimate diverges
    (see ``smcgen.laws.fomr.analysis``, check ``sampled_learning_loop``, and the ``fomr_fst_smc_paper``
    rows of the tables).  The initial weights 0.1176 on all 50 weights give an initial bias
    G_hat(0) ~ 8.5 per channel, and the outer feedback varpi5 y(N-1) then pushes eps far outside the
    membership functions.  Re-tuning runs on Case 1 (reference simulations): with varpi5(0) = 0.1 and
    w_hat(0) = 0.1176, tau_w in {1e2, 1e3, 1e4, 3e5} all give |G_hat| > 1e5 and errors of 0.01-0.3;
    with varpi5(0) = 0, tau_w in {1, 10, 100} x w_hat(0) in {0, 0.1176}: tau_w = 10 and 100 blow up
    the same way, tau_w = 1 stays bounded, and w_hat(0) = 0 gives 30x smaller errors than 0.1176.
    Chosen: tau_w = 1, w_hat(0) = 0, varpi5(0) = 0; tau_i = 1e4 as printed.
    """

    name = "fomr_fst_smc"
    title = "FST-SMC + MFNN (decoupled, re-tuned MFNN)"
    retuned = {"tau_w": 1.0, "w0": 0.0}

    @classmethod
    def default_options(cls):
        return {**FSTSMC.default_options(), "varpi0": (0.1, 0.1, 0.0), "mfnn_box": dict(MFNN_BOX)}
