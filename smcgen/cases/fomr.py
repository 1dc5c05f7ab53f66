"""Case study of seed 002: four-wheel omnidirectional mobile robot (FOMR), decoupled FST-SMC + MFNN.

Truth: the four-wheel yaw-plane model :class:`smcgen.models.fomr.FOMR` (nonlinear tyres, oil and
bump disturbance inputs); the laws are designed on the single-track model Eq. (8).  Law sample
time 1 ms, RK4 with 2 sub-steps per sample (not from paper; the paper's loop ran at tens of ms on
hardware, Table 3).

Scenes (not from paper where the paper gives no numbers, EQUATIONS.md P2.8):

* ``case1`` -- Case 1, "Ackermann mode": a front-steer profile delta_A(t) (0 -> 0.1 rad over 1-2 s,
  back to 0 over 6-7 s) defines the kinematic (Ackermann) references
  ``gamma_r = v_x tan(delta_A)/L``, ``beta_r = atan(l_r tan(delta_A)/L)``; uneven ground: three
  half-sine lateral bump pulses (0.1 s) under single wheels; 10 s.
* ``case2`` -- Case 2, harsh terrain: ``gamma_r = 0.2 sin(0.4 pi t)`` rad/s,
  ``beta_r = 0.01 sin(0.4 pi t)`` rad; oiled ground under the right wheels (kappa = 0.5 on wheels 2
  and 4 for 3-6 s, 0.1 s ramps) plus bumps; 10 s.

Metrics (Tables 2 and 4): Max = max |e|, Average = mean |e|, ISD = standard deviation of |e|
(the paper does not define ISD, "integral standard deviation"; EQUATIONS.md P2.7), in 1e-4 units.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from smcgen.laws.dtsmc import DTSMC
from smcgen.laws.fst_smc import FSTSMC
from smcgen.laws.tsmc import TSMC
from smcgen.models.fomr import FOMR, terrain
from smcgen.models.fomr_single_track import FOMRSingleTrack

from ..report import Table
from ..simulate import ClosedLoop
from .base import CaseStudy, LawEntry, Scenario

TS = 1e-3
N_SUB = 2
HORIZON = 10.0

PAPER_T2 = {  # Table 2 (x1e-4): (yaw Max, Avg, ISD), (sideslip Max, Avg, ISD)
    "fomr_tsmc": ((177.74, 40.67, 28.69), (74.12, 12.00, 11.75)),
    "fomr_dtsmc": ((128.82, 28.32, 20.54), (43.57, 9.22, 7.19)),
    "fomr_fst_smc": ((53.13, 10.36, 7.78), (29.45, 5.33, 3.83)),
}
PAPER_T4 = {
    "fomr_tsmc": ((560.27, 63.01, 95.83), (56.05, 6.37, 9.64)),
    "fomr_dtsmc": ((350.69, 45.27, 46.66), (35.10, 4.52, 4.72)),
    "fomr_fst_smc": ((157.58, 15.32, 23.01), (15.85, 1.50, 2.36)),
}
PAPER_T3 = {"fomr_dtsmc": (43, 21.1961, 2.8509), "fomr_tsmc": (41, 21.1070, 2.8311), "fomr_fst_smc": (44, 23.1379, 3.0750)}

# Re-tuned baseline gains: grid K1 in GRID_K1, K2 in GRID_K2 (both channels equal), the same grid for
# TSMC and DTSMC; the rule ("same effort"): the largest K1 (then K2) whose Case-1 peak |M_z| does not
# exceed the proposed law's Case-1 peak |M_z|.  ``retune_table`` re-runs the grid and checks this choice.
GRID_K1 = (5.0, 20.0, 50.0, 100.0, 200.0)
GRID_K2 = (0.3, 1.0)
RETUNED = {"K1_1": 200.0, "K1_2": 200.0, "K2_1": 1.0, "K2_2": 1.0}

# The paper's MFNN learning setting (tau_w = 3e5, w_hat(0) = 0.1176, varpi5(0) = 0.1) makes the sampled
# learning loop unstable (see the FSTSMC docstring); the proposed law runs with this re-tuned set,
# and the paper's set is run beside it, labelled.
MFNN_RETUNED = {"tau_w": 1.0, "w0": 0.0}
MFNN_RETUNED_OPTIONS = {"varpi0": (0.1, 0.1, 0.0)}


def smooth_step(t, t0, t1):
    """0 before t0, 1 after t1, cosine blend between; and its derivative."""
    x = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    y = 0.5 - 0.5 * np.cos(np.pi * x)
    dy = np.where((t > t0) & (t < t1), 0.5 * np.pi * np.sin(np.pi * x) / (t1 - t0), 0.0)
    return y, dy


def case1_refs(t, values=None):
    v = FOMR.params.defaults() | dict(values or {})
    L = v["l_f"] + v["l_r"]
    a, da = smooth_step(t, 1.0, 2.0)
    c, dc = smooth_step(t, 6.0, 7.0)
    dA = 0.1 * (a - c)
    ddA = 0.1 * (da - dc)
    T = np.tan(dA)
    dT = ddA / np.cos(dA) ** 2
    gam = v["v_x"] * T / L
    gam_d = v["v_x"] * dT / L
    bet = np.arctan(v["l_r"] * T / L)
    bet_d = (v["l_r"] / L) * dT / (1.0 + (v["l_r"] * T / L) ** 2)
    return {"beta_r": bet, "gamma_r": gam, "beta_r_dot": bet_d, "gamma_r_dot": gam_d}


def case2_refs(t):
    w = 0.4 * math.pi
    return {"beta_r": 0.01 * np.sin(w * t), "gamma_r": 0.2 * np.sin(w * t),
            "beta_r_dot": 0.01 * w * np.cos(w * t), "gamma_r_dot": 0.2 * w * np.cos(w * t)}


CASE1_BUMPS = [(3.0, 0.1, 1, 400.0), (4.5, 0.1, 4, -300.0), (8.0, 0.1, 2, 300.0)]
CASE2_BUMPS = [(2.0, 0.1, 1, 400.0), (7.0, 0.1, 4, -300.0), (8.5, 0.1, 2, 300.0)]
CASE2_OIL = [(3.0, 6.0, (2, 4), 0.5)]


def make_case(which: str, horizon: float = HORIZON):
    def make(law):
        N = int(round(horizon / law.Ts))
        t = law.Ts * np.arange(N)
        if which == "case1":
            refs, dist = case1_refs(t), terrain(t, bumps=CASE1_BUMPS)
        else:
            refs, dist = case2_refs(t), terrain(t, oil=CASE2_OIL, bumps=CASE2_BUMPS)
        return ClosedLoop(law, FOMR(), N, refs, dist=dist, n_sub=N_SUB)

    return make


def _factory(cls, name=None, title=None, **fixed):
    def make(Ts=TS, **options):
        law = cls(Ts, **{**fixed, **options})
        if name:
            law.name, law.title = name, title
        return law

    return make


class FOMRCase(CaseStudy):
    key = "fomr"
    title = "Four-wheel omnidirectional mobile robot, lateral control (seed 002)"
    paper = "seed 002: decoupled fractional super-twisting SMC with MFNN disturbance estimator for a FOMR"

    def plants(self):
        return [FOMR(), FOMRSingleTrack()]

    def law_entries(self):
        return [
            LawEntry("fomr_tsmc", "TSMC (P2.6 gains)", _factory(TSMC)),
            LawEntry("fomr_dtsmc", "DTSMC (P2.6 gains)", _factory(DTSMC)),
            LawEntry("fomr_tsmc_retuned", "TSMC (re-tuned)", _factory(TSMC, "fomr_tsmc_retuned", "TSMC (re-tuned)"), generate=False),
            LawEntry("fomr_dtsmc_retuned", "DTSMC (re-tuned)", _factory(DTSMC, "fomr_dtsmc_retuned", "DTSMC (re-tuned)"), generate=False),
            LawEntry("fomr_fst_smc", "FST-SMC + MFNN (proposed, re-tuned MFNN)", _factory(FSTSMC, **MFNN_RETUNED_OPTIONS),
                     proposed=True),
            LawEntry("fomr_fst_smc_paper", "FST-SMC + MFNN (paper MFNN rates)",
                     _factory(FSTSMC, "fomr_fst_smc_paper", "FST-SMC + MFNN (paper MFNN rates)"), generate=False),
            LawEntry("fomr_fst_smc_nomfnn", "FST-SMC without MFNN (ablation)",
                     _factory(FSTSMC, "fomr_fst_smc_nomfnn", "FST-SMC without MFNN", mfnn=False), generate=False),
        ]

    LAWS = ["fomr_tsmc", "fomr_dtsmc", "fomr_tsmc_retuned", "fomr_dtsmc_retuned", "fomr_fst_smc", "fomr_fst_smc_paper",
            "fomr_fst_smc_nomfnn"]

    def scenarios(self):
        lp = {"fomr_tsmc_retuned": RETUNED, "fomr_dtsmc_retuned": RETUNED, "fomr_fst_smc": MFNN_RETUNED}
        return [
            Scenario("case1", "Case 1: Ackermann-mode references, uneven ground", list(self.LAWS), make_case("case1"), law_params=lp),
            Scenario("case2", "Case 2: sinusoidal references, oiled + uneven ground", list(self.LAWS), make_case("case2"), law_params=lp),
        ]


CASE = FOMRCase()
