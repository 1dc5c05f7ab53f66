"""Case study of seed 002: four-wheel omnidirectional mobile robot (FOMR), decoupled FST-SMC + MFNN.

Truth: the four-wheel yaw-plane model :class:`smcgen.models.fomr.FOMR` (nonlinear tyres, oil and
bump disturbance inputs); the laws are designed on the single-track model Eq. (8).  Law sample
time 1 ms, RK4 with 2 sub-steps per sample (not from paper; the paper's loop ran at tens of ms on
hardware, Table 3).

Scenes (not from paper where the paper gives no numbers, docs/equations.md#s002-scenes):

* ``case1`` -- Case 1, "Ackermann mode": a front-steer profile delta_A(t) (0 -> 0.1 rad over 1-2 s,
  back to 0 over 6-7 s) defines the kinematic (Ackermann) references
  ``gamma_r = v_x tan(delta_A)/L``, ``beta_r = atan(l_r tan(delta_A)/L)``; uneven ground: three
  half-sine lateral bump pulses (0.1 s) under single wheels; 10 s.
* ``case2`` -- Case 2, harsh terrain: ``gamma_r = 0.2 sin(0.4 pi t)`` rad/s,
  ``beta_r = 0.01 sin(0.4 pi t)`` rad; oiled ground under the right wheels (kappa = 0.5 on wheels 2
  and 4 for 3-6 s, 0.1 s ramps) plus bumps; 10 s.

Metrics (Tables 2 and 4): Max = max |e|, Average = mean |e|, ISD = standard deviation of |e|
(the paper does not define ISD, "integral standard deviation"; docs/equations.md#s002-metrics), in 1e-4 units.
The paper's own rows (e.g. Average 40.67, ISD 28.69, Max 177.74) fit a standard deviation of |e|;
Ts sum e^2 (``smcgen.metrics.isd``) would be two orders of magnitude smaller at these error levels.

Laws run in both scenes (labels in the tables):

* ``fomr_fst_smc`` -- the proposed law with the re-tuned MFNN learning set
  (:class:`~smcgen.laws.fomr.fst_smc.FSTSMCRetuned`, reasons there); ``fomr_fst_smc_paper`` -- every value
  as printed (its sampled learning loop diverges); ``fomr_fst_smc_paper_hermite`` -- every value as
  printed with the rule basis normalised (orthonormal Hermite functions instead of the printed Eq. 44:
  ||r||^2 = 5.29 instead of 5205 at e = 0, sampled learning-loop check 1.26 instead of 39.5; at the
  printed tau_w = 3e5 its estimate still blows up, |G2_hat| ~ 1e6-1e7; with the other printed values kept,
  Case 1 and Case 2 stay bounded for tau_w = 4e3 and blow up from 5e3 on, check 0.145 / 0.163: the
  check's bound 1 is not the sampled loop's limit); ``fomr_fst_smc_nomfnn`` -- the ablation without the estimator;
* ``fomr_tsmc`` / ``fomr_dtsmc`` -- the baselines with the default gains of docs/equations.md#s002-baselines (K1 = 5, K2 = 0.3),
  and ``*_retuned`` -- the same laws re-tuned on one grid by one rule (RETUNED below), so that
  neither baseline is held back.
"""
from __future__ import annotations

import functools

import math
from pathlib import Path

import numpy as np

from smcgen.laws.fomr.dtsmc import DTSMC
from smcgen.laws.fomr.fst_smc import FSTSMC, FSTSMCRetuned
from smcgen.laws.fomr.tsmc import TSMC
from smcgen.models.fomr import FOMR, terrain
from smcgen.models.fomr_single_track import FOMRSingleTrack

from smcgen.core.tables import Table
from smcgen.core.simulate import ClosedLoop
from smcgen.core.case import CaseStudy, LawEntry, Scenario, TuningSetup, law_factory
from .bench import BENCHMARK
from smcgen.laws.fomr.common import InverseSystemDemo
import ctypes
import time
from smcgen.cbuild.compiler import compile_shared
from smcgen.cbuild.compiled import run_c
from smcgen.codegen.generate import environment, law_prefix, law_sources
from smcgen.pipeline.plots import time_panels, tuning_convergence
from smcgen.pipeline.runstore import scene_files, summarize
from smcgen.pipeline.trajectory import trajectory_check
from smcgen.core.decoupling import analyse_decoupling, prove_nonsingular
import sympy as sp

__all__ = ["PAPER_T2", "GRID_K1", "MFNN_RETUNED", "TUNING", "smooth_step", "case1_refs", "case2_refs", "make_case",
           "FOMRCase", "CASE", "criteria", "pulse", "decoupling_demo", "retune_table", "HERMITE_TAU_W",
           "hermite_learning_rate_table", "timing", "tuned_table", "TRUTH_BOX", "det_box_table", "sp_short"]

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
# learning loop unstable (see FSTSMCRetuned); the proposed law runs with the re-tuned set below
# (defaults of FSTSMCRetuned), and the paper's set is run beside it, labelled.
MFNN_RETUNED = {"tau_w": 1.0, "w0": 0.0, "varpi5(0)": 0.0}  # documentation only (FSTSMCRetuned defaults)

# Fair comparison (`smcgen tune --comparison fomr`, results committed in tuned/): TSMC, DTSMC and FST-SMC tuned
# alike -- CMA-ES, the paper's Average criterion (mean |e|) averaged over yaw rate and sideslip and over Case 1
# and Case 2, the same budget and the same hard peak limits.  Peak rule ("same effort", as RETUNED): the
# proposed law's peaks with its own values over both cases (|delta_f| 0.1186 rad in Case 1, |M_z| 1332 N m in
# Case 2), rounded up to two significant digits.  The nominal-model parameters are not tuned (Param.tunable).
TUNING = TuningSetup(
    laws=("fomr_tsmc", "fomr_dtsmc", "fomr_fst_smc"), scenes=("case1", "case2"), cost="mae", budget=200, seed=0,
    peak=(("delta_f", 0.12), ("M_z", 1400.0)), evaluate=("case1", "case2"),
    note="Tuned on Case 1 and Case 2 (cost: mean |e| over yaw rate and sideslip and over both cases), budget 200 "
         "admissible sets per law, peak |delta_f| <= 0.12 rad and |M_z| <= 1400 N m (the proposed law's peaks, rounded up).")


def smooth_step(t, t0, t1):
    """0 before t0, 1 after t1, cosine blend between; and its derivative."""
    x = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    y = 0.5 - 0.5 * np.cos(np.pi * x)
    dy = np.where((t > t0) & (t < t1), 0.5 * np.pi * np.sin(np.pi * x) / (t1 - t0), 0.0)
    return y, dy


def case1_refs(t, values=None):
    """Case 1 references at times ``t``: a smooth lane change (steer 0.1 rad from 1-2 s, back from 6-7 s)
    through the single-track kinematics; ``{beta_r, gamma_r, beta_r_dot, gamma_r_dot}``.
    """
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
    """Case 2 references at times ``t``: sines of 0.2 Hz (sideslip 0.01 rad, yaw rate 0.2 rad/s) and their rates."""
    w = 0.4 * math.pi
    return {"beta_r": 0.01 * np.sin(w * t), "gamma_r": 0.2 * np.sin(w * t),
            "beta_r_dot": 0.01 * w * np.cos(w * t), "gamma_r_dot": 0.2 * w * np.cos(w * t)}


CASE1_BUMPS = [(3.0, 0.1, 1, 400.0), (4.5, 0.1, 4, -300.0), (8.0, 0.1, 2, 300.0)]
CASE2_BUMPS = [(2.0, 0.1, 1, 400.0), (7.0, 0.1, 4, -300.0), (8.5, 0.1, 2, 300.0)]
CASE2_OIL = [(3.0, 6.0, (2, 4), 0.5)]


def make_case(which: str, horizon: float = HORIZON):
    """The closed loop of scene ``which`` (``case1`` bumps, or ``case2`` oil and bumps) for a law, over ``horizon``."""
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
    return law_factory(cls, TS, name, title, **fixed)


class FOMRCase(CaseStudy):
    """The FOMR case study: its laws, scenes, tables beside Tables 2-4 and plots."""

    key = "fomr"
    order = 2  # seed 002
    title = "Four-wheel omnidirectional mobile robot, lateral control (seed 002)"
    tuning_cost = "mae"  # Tables 2 and 4: Max, Average (= mean |e|), ISD; the Average of yaw rate and sideslip
    tuned_dir = Path(__file__).resolve().parent / "tuned"
    benchmark = BENCHMARK  # the paper's figures and the goals of smcgen bench (bench.py)
    paper = "seed 002: decoupled fractional super-twisting SMC with MFNN disturbance estimator for a FOMR"

    def plants(self):
        return [FOMR(), FOMRSingleTrack()]

    def law_entries(self):
        return [
            LawEntry("fomr_tsmc", "TSMC (default gains)", _factory(TSMC)),
            LawEntry("fomr_dtsmc", "DTSMC (default gains)", _factory(DTSMC)),
            LawEntry("fomr_tsmc_retuned", "TSMC (re-tuned)", _factory(TSMC, "fomr_tsmc_retuned", "TSMC (re-tuned)"), generate=False),
            LawEntry("fomr_dtsmc_retuned", "DTSMC (re-tuned)", _factory(DTSMC, "fomr_dtsmc_retuned", "DTSMC (re-tuned)"), generate=False),
            LawEntry("fomr_fst_smc", "FST-SMC + MFNN (proposed, re-tuned MFNN)", _factory(FSTSMCRetuned), proposed=True),
            LawEntry("fomr_fst_smc_paper", "FST-SMC + MFNN (paper MFNN rates)", _factory(FSTSMC), generate=False),
            LawEntry("fomr_fst_smc_paper_hermite", "FST-SMC + MFNN (paper MFNN rates, Hermite functions)",
                     _factory(FSTSMC, "fomr_fst_smc_paper_hermite", "FST-SMC + MFNN (paper MFNN rates, Hermite functions)",
                              basis="hermite_functions"), generate=False),
            LawEntry("fomr_fst_smc_nomfnn", "FST-SMC without MFNN (ablation)",
                     _factory(FSTSMCRetuned, "fomr_fst_smc_nomfnn", "FST-SMC without MFNN", mfnn=False), generate=False),
            LawEntry("fomr_fst_smc_implicit", "FST-SMC + MFNN (implicit super-twisting core, not from paper)",
                     _factory(FSTSMCRetuned, "fomr_fst_smc_implicit", "FST-SMC + MFNN (implicit)", discretisation="implicit"),
                     generate=False),
        ]

    LAWS = ["fomr_tsmc", "fomr_dtsmc", "fomr_tsmc_retuned", "fomr_dtsmc_retuned", "fomr_fst_smc", "fomr_fst_smc_paper",
            "fomr_fst_smc_paper_hermite", "fomr_fst_smc_nomfnn"]

    def scenarios(self):
        lp = {"fomr_tsmc_retuned": RETUNED, "fomr_dtsmc_retuned": RETUNED}
        base = [
            Scenario("case1", "Case 1: Ackermann-mode references, uneven ground", list(self.LAWS), make_case("case1"), law_params=lp),
            Scenario("case2", "Case 2: sinusoidal references, oiled + uneven ground", list(self.LAWS), make_case("case2"), law_params=lp),
        ]
        implicit = [Scenario(f"{sc.key}_implicit", f"{sc.title}, FST-SMC with the implicit super-twisting core (not from paper)",
                             ["fomr_fst_smc_implicit"], sc.make) for sc in base]
        return base + implicit + self.tuned_copies(base)

    def tuning_setup(self):
        return TUNING


CASE = FOMRCase()  # the case study (entry point smcgen.cases: fomr)


# --- results ---------------------------------------------------------------------------------------

def criteria(e):
    """(Max, Average, ISD) of |e| in 1e-4 units; ISD read as the standard deviation of |e| (not defined by the paper)."""
    a = np.abs(np.asarray(e, dtype=float))
    return (1e4 * float(np.max(a)), 1e4 * float(np.mean(a)), 1e4 * float(np.std(a)))


def _rms(u):
    return float(np.sqrt(np.mean(np.asarray(u, dtype=float) ** 2)))


def _run_summary(r) -> dict | None:
    """What the tables read of one run (a per-run summary: :func:`smcgen.pipeline.runstore.summarize`): the
    criteria of e_gamma and e_beta, the RMS and peak of delta_f and M_z; None when the run diverged."""
    if r.diverged():
        return None
    return {"e_gamma": criteria(r["e_gamma"]), "e_beta": criteria(r["e_beta"]), "rms_delta_f": _rms(r["delta_f"]),
            "rms_M_z": _rms(r["M_z"]), "peak_delta_f": float(np.max(np.abs(r["delta_f"]))),
            "peak_M_z": float(np.max(np.abs(r["M_z"])))}


def pulse(t, t0, t1, amp, ramp=0.05):
    """Smoothed rectangular pulse (cosine edges of length ``ramp``) and its derivative."""
    a, da = smooth_step(t, t0, t0 + ramp)
    b, db = smooth_step(t, t1, t1 + ramp)
    return amp * (a - b), amp * (da - db)


def decoupling_demo(horizon: float = 3.0, plants=None, design=None):
    """Fig. 7: a pulse on one reference channel, the other channel's response, with / without the inverse system.

    ``plants``: the simulated plants (default the single-track model and the four-wheel truth);
    ``design``: the design model the demonstration law derives its inverse from (default the
    single-track model).  Returns rows (plant, inverse, excited channel, max |excited|, max |other|,
    ratio) and the runs.
    """
    rows, runs = [], {}
    for plant in plants if plants is not None else (FOMRSingleTrack(), FOMR()):
        for inv in ("exact", "diagonal"):
            law = InverseSystemDemo(TS, plant=design, inverse=inv)
            N = int(round(horizon / TS))
            t = TS * np.arange(N)
            for ch, (name, amp) in enumerate((("beta", 0.01), ("gamma", 0.1))):
                x, xd = pulse(t, 0.5, 1.5, amp)
                z = np.zeros(N)
                refs = {"beta_r": x if ch == 0 else z, "beta_r_dot": xd if ch == 0 else z,
                        "gamma_r": x if ch == 1 else z, "gamma_r_dot": xd if ch == 1 else z}
                r = ClosedLoop(law, plant, N, refs, n_sub=N_SUB).run_reference()
                other = "gamma" if ch == 0 else "beta"
                mx, mo = float(np.max(np.abs(r[name]))), float(np.max(np.abs(r[other])))
                # the ratio compares like units: other-channel deviation relative to its own pulse scale
                scale = 0.1 / 0.01 if ch == 0 else 0.01 / 0.1
                rows.append([plant.name, "with inverse system (derived D^-1)" if inv == "exact" else "without (diagonal)",
                             f"{name} pulse", mx, mo, (mo / scale) / mx])
                runs[(plant.name, inv, name)] = r
    return rows, runs


def retune_table():
    """Re-run the baseline gain grid on Case 1 and apply the 'same effort' rule (see RETUNED)."""
    prop = CASE.scenario("case1").closed_loop(CASE, "fomr_fst_smc").run_reference()
    m_ref = float(np.max(np.abs(prop["M_z"])))
    tab = Table("fomr_retune", "Baseline re-tuning grid, Case 1 (same grid for TSMC and DTSMC)",
                ["law", "K1", "K2", "yaw Max 1e-4", "yaw Avg 1e-4", "sideslip Max 1e-4", "sideslip Avg 1e-4", "peak |M_z| [N m]", "admissible"])
    chosen = {}
    for key in ("fomr_tsmc", "fomr_dtsmc"):
        law = CASE.law(key)
        best = None
        for K1 in GRID_K1:
            for K2 in GRID_K2:
                cl = make_case("case1")(law).replace(law_params={"K1_1": K1, "K1_2": K1, "K2_1": K2, "K2_2": K2})
                r = cl.run_reference()
                mz = float(np.max(np.abs(r["M_z"])))
                ok = mz <= m_ref and not r.diverged()
                cg, cb = criteria(r["e_gamma"]), criteria(r["e_beta"])
                tab.rows.append([key, K1, K2, cg[0], cg[1], cb[0], cb[1], mz, ok])
                if ok:
                    best = (K1, K2)
        chosen[key] = best
    agree = all(chosen[k] == (RETUNED["K1_1"], RETUNED["K2_1"]) for k in chosen)
    tab.notes.append(f"Rule: the largest (K1, K2) of the grid whose peak |M_z| <= the proposed law's {m_ref:.4g} N m. "
                     f"Chosen: {chosen}; the registered re-tuned set {RETUNED} {'agrees' if agree else 'DISAGREES'}.")
    return tab


HERMITE_TAU_W = (3e5, 5e3, 4e3)  # the printed tau_w and the two rates around the measured limit (not from paper)


HERMITE_KEY = "fomr_fst_smc_paper_hermite"


def _hermite_cells(r) -> tuple:
    """The yaw criteria (or "diverged"), max |G1_hat| and max |G2_hat| of run ``r``."""
    c = criteria(r["e_gamma"]) if not r.diverged() else ("diverged",) * 3
    return c, float(np.max(np.abs(r["G1_hat"]))), float(np.max(np.abs(r["G2_hat"])))


def _hermite_scan(r, sc: str, tau_w: float) -> tuple:
    """:func:`_hermite_cells` of the Hermite-basis law on scene ``sc`` with ``tau_w``: ``r`` (its run at the
    printed values, whose key holds the law's graph and values, the plant and the scene) when ``tau_w`` leaves
    the values unchanged, else the generated C loop with ``tau_w``."""
    law = CASE.law(HERMITE_KEY)
    loop = CASE.scenario(sc).make(law)
    values = law.resolve({"tau_w": tau_w})
    return _hermite_cells(r if values == loop.values else run_c(loop.replace(law_params=values)))


def hermite_learning_rate_table(runs=None) -> Table:
    """The normalised basis (orthonormal Hermite functions) with the paper's MFNN values, at the printed
    tau_w = 3e5 and at smaller rates: the sampled-learning-loop check and what the closed loop does
    (generated C loops, both cases; docs/equations.md#s002-mfnn-basis).  ``runs`` (the scenes' runs) supplies the printed-tau_w rows when it
    holds them."""
    tab = Table("fomr_hermite_learning_rate",
                "FST-SMC + MFNN with the rule basis normalised (Hermite functions), the paper's MFNN values, tau_w scanned",
                ["tau_w", "check Ts (tau_w ||r||^2)^0.5 (bound 1)", "case", "yaw Max / Average / ISD (x1e-4)",
                 "max |G1_hat| [rad/s]", "max |G2_hat| [rad/s^2]"])
    key = HERMITE_KEY
    law = CASE.law(key)
    loops = {sc: CASE.scenario(sc).make(law) for sc in ("case1", "case2")}  # one law object: one compiled library
    for tau_w in HERMITE_TAU_W:
        values = law.resolve({"tau_w": tau_w})
        check = {c.name: c for c in law.conditions(values)}["sampled_learning_loop"]
        for sc, loop in loops.items():
            if runs is not None and (sc, key) in runs:  # kept per run of the printed values (the scan's key)
                c, g1, g2 = summarize(runs, (sc, key), _hermite_scan, sc, tau_w)
            else:
                c, g1, g2 = _hermite_cells(run_c(loop.replace(law_params=values)))
            tab.rows.append([tau_w, check.value, sc, " / ".join(f"{v:.4g}" if isinstance(v, float) else v for v in c), g1, g2])
    rt = CASE.law("fomr_fst_smc")
    chk = {c.name: c for c in rt.conditions(rt.resolve())}["sampled_learning_loop"]
    tab.notes.append("Paper MFNN values (w(0) = 0.1176, varpi5(0) = 0.1, tau_1..5 = 1e4) with the basis of option "
                     "basis='hermite_functions' (||r||^2 = 5.29 instead of 5205 at e = 0); only tau_w varies. The printed basis "
                     "gives the check 39.5 at tau_w = 3e5; the registered re-tuned law (tau_w = 1, w(0) = 0, varpi5(0) = 0) "
                     f"{chk.value:.3g}. The check is a resolution heuristic for the Euler step of the learning law, not the sampled "
                     "loop's stability limit: the closed loop blows up at 5e3 although the check passes there. tau_w = 4e3 and "
                     "5e3 are not from paper.")
    return tab


def timing(law, values, W: np.ndarray, repeats: int = 20, py_steps: int = 2000):
    """Per-step time of the generated C law (clock_gettime around each step) and the Python reference."""
    pre = law_prefix(law)
    harness = environment().get_template("study/timing.c.jinja").render(
        pre=pre, inputs=[s.name for s in law.inputs], params=list(law.params.names))
    files = dict(law_sources(law).files)
    files["timing.c"] = harness
    lib = ctypes.CDLL(str(compile_shared(files, f"timing_{law.name}", extra_flags=["-D_POSIX_C_SOURCE=199309L"])))
    dp = ctypes.POINTER(ctypes.c_double)
    lib.smcgen_timing.argtypes = [dp, ctypes.c_long, dp, dp]
    W = np.ascontiguousarray(W, dtype=float)
    P = np.ascontiguousarray(law.pvec(values))
    N = W.shape[0]
    c_ns = []
    for _ in range(repeats):
        ns = np.zeros(N)
        lib.smcgen_timing(W.ctypes.data_as(dp), N, P.ctypes.data_as(dp), ns.ctypes.data_as(dp))
        c_ns.append(ns)
    c_ns = np.concatenate(c_ns)
    f = law.step_function
    z = law.initial_state(values)
    py = np.zeros(min(py_steps, N))
    for k in range(py.size):
        t0 = time.perf_counter()
        out, zn = f(z, W[k], P)
        py[k] = (time.perf_counter() - t0) * 1e9
        z = np.array(zn).ravel()
    return c_ns, py


def _tables(case, runs):
    labels = {e.key: e.label for e in case.law_entries()}
    out = []
    for sc, paper, tkey, tname in (("case1", PAPER_T2, "fomr_table2", "Table 2 (Case 1)"), ("case2", PAPER_T4, "fomr_table4", "Table 4 (Case 2)")):
        tab = Table(tkey, f"{tname}: Max / Average / ISD of |e| (x1e-4; yaw rate rad/s, sideslip rad), measured vs paper",
                    ["state", "method", "Max", "Average", "ISD", "paper Max", "paper Average", "paper ISD", "RMS delta_f [rad]", "RMS M_z [N m]"])
        for state, col, pi in (("yaw rate", "e_gamma", 0), ("sideslip angle", "e_beta", 1)):
            for key in case.LAWS:
                if (sc, key) not in runs:
                    continue
                m = summarize(runs, (sc, key), _run_summary)
                pp = paper.get(key, (None, None))[pi] if key in paper else (None, None, None)
                if m is None:
                    tab.rows.append([state, labels[key], "diverged", "-", "-", *pp, "-", "-"])
                    continue
                tab.rows.append([state, labels[key], *m[col], *pp, m["rms_delta_f"], m["rms_M_z"]])
        tab.notes.append("Paper columns are the paper's hardware experiment; the measured columns are this simulation "
                         "(truth: four-wheel model with nonlinear tyres, disturbances of the scene). ISD = std of |e| "
                         "(undefined in the paper). Baseline rows 'default gains' use K1 = 5, K2 = 0.3; 're-tuned' use "
                         f"{RETUNED}. The proposed law runs with the re-tuned MFNN set {MFNN_RETUNED}; "
                         "'paper MFNN rates' is tau_w = 3e5, w(0) = 0.1176, varpi5(0) = 0.1; 'Hermite functions' replaces "
                         "the printed rule basis (44) by the orthonormal Hermite functions (option basis).")
        out.append(tab)
    tt = tuned_table(case, runs)
    if tt.rows:
        out.append(tt)
    out.append(hermite_learning_rate_table(runs))
    out.append(trajectory_check(case, runs, ["case1", "case2"]))
    return out


def tuned_table(case, runs) -> Table:
    """TSMC, DTSMC and FST-SMC with their default values and with gains tuned alike (committed tuned/*.json)."""
    tab = Table("fomr_tuned", "Fair comparison: default vs tuned with the same tuner, cost, budget and peak limits "
                "(Average = mean |e|, x1e-4; yaw rate rad/s, sideslip rad)",
                ["law", "default: Case 1 yaw / sideslip Avg", "Case 2 yaw / sideslip Avg", "peak |delta_f|, |M_z|",
                 "tuned: Case 1 yaw / sideslip Avg", "Case 2 yaw / sideslip Avg", "peak |delta_f|, |M_z|", "tuning cost x1e-4",
                 "tuned parameters", "evaluations (rejected, diverged)", "evaluations/s",
                 "paper Case 1 yaw / sideslip Avg", "paper Case 2 yaw / sideslip Avg"])

    def cells(key, sfx):
        out, pk = [], []
        for sc in ("case1", "case2"):
            m = summarize(runs, (sc + sfx, key), _run_summary)
            if m is None:
                out.append("diverged" if (sc + sfx, key) in runs else "-")
                continue
            out.append(f"{m['e_gamma'][1]:.4g} / {m['e_beta'][1]:.4g}")
            pk.append((m["peak_delta_f"], m["peak_M_z"]))
        peak = f"{max(p[0] for p in pk):.4g} rad, {max(p[1] for p in pk):.4g} N m" if len(pk) == 2 else "-"
        return out + [peak]

    for key in TUNING.laws:
        doc = case.tuned_document(key)
        if doc is None or ("case1_tuned", key) not in runs:
            continue
        t = doc["tuning"]
        p2, p4 = PAPER_T2.get(key), PAPER_T4.get(key)
        tab.rows.append([case.law(key).title, *cells(key, ""), *cells(key, "_tuned"), 1e4 * t["cost"],
                         ", ".join(f"{k} = {doc['parameters'][k]:.4g}" for k in t["tuned"]),
                         f"{t['evaluations']} ({t['rejected']}, {t['diverged']})", t["evaluations_per_s"],
                         f"{p2[0][1]} / {p2[1][1]}" if p2 else "-", f"{p4[0][1]} / {p4[1][1]}" if p4 else "-"])
    tab.notes.append("Tuned by `smcgen tune --comparison fomr` (CMA-ES, seed 0): " + TUNING.note + " Integer exponents "
                     "(eta1, eta2), the nominal model and parameters with default 0 and no interval (w0) are not tuned. "
                     "'default' is the baselines' K1 = 5, K2 = 0.3 and the proposed law's re-tuned MFNN set; the grid re-tuned "
                     f"baselines ({RETUNED}) are in Tables 2 and 4.")
    tab.notes.append("Paper columns: Tables 2 and 4 (hardware, the paper's gains); measured columns are this simulation.")
    return tab


PLOTTED = ["fomr_tsmc_retuned", "fomr_dtsmc_retuned", "fomr_fst_smc", "fomr_fst_smc_nomfnn"]  # the laws of the scene plots


def _plot_scene(runs, out_dir: Path, sc: str, labels: dict) -> list[Path]:
    """The response, control and adaptive plots of scene ``sc`` (its runs of :data:`PLOTTED`)."""
    paths = []
    items = [(k, runs[(sc, k)]) for k in PLOTTED if (sc, k) in runs]
    if not items:
        return paths
    r0 = items[0][1]
    t = r0.t
    paths.append(time_panels(out_dir / f"fomr_{sc}_responses.png", f"FOMR {sc}: yaw rate and sideslip (Figs. 8-9 / 12-13)", [
        {"ylabel": "gamma [rad/s]", "lines": [(t, r0["gamma_r"], "reference", {"color": "k", "linestyle": "--"})]
         + [(r.t, r["gamma"], labels[k]) for k, r in items]},
        {"ylabel": "e_gamma [rad/s]", "lines": [(r.t, r["e_gamma"], labels[k]) for k, r in items]},
        {"ylabel": "beta [rad]", "lines": [(t, r0["beta_r"], "reference", {"color": "k", "linestyle": "--"})]
         + [(r.t, r["beta"], labels[k]) for k, r in items]},
        {"ylabel": "e_beta [rad]", "lines": [(r.t, r["e_beta"], labels[k]) for k, r in items]},
    ]))
    paths.append(time_panels(out_dir / f"fomr_{sc}_controls.png", f"FOMR {sc}: steer angle and yaw moment (Figs. 10 / 14)", [
        {"ylabel": "delta_f [rad]", "lines": [(r.t, r["delta_f"], labels[k]) for k, r in items]},
        {"ylabel": "M_z [N m]", "lines": [(r.t, r["M_z"], labels[k]) for k, r in items]},
    ]))
    r = runs[(sc, "fomr_fst_smc")] if (sc, "fomr_fst_smc") in runs else None
    if r is not None:
        paths.append(time_panels(out_dir / f"fomr_{sc}_adaptive.png", f"FOMR {sc}: sigma1 and estimated disturbances (Figs. 11 / 15)", [
            {"ylabel": "sigma1", "lines": [(r.t, r["sigma1_1"], "sigma1, channel 1"), (r.t, r["sigma1_2"], "sigma1, channel 2")]},
            {"ylabel": "G_hat", "lines": [(r.t, r["G1_hat"], "G1_hat [rad/s]"), (r.t, r["G2_hat"], "G2_hat [rad/s^2]")]},
        ]))
    return paths


def _plots(case, runs, out_dir: Path):
    labels = {e.key: e.label for e in case.law_entries()}
    paths = []
    for sc in ("case1", "case2"):
        # one scene's runs alive at a time; kept per scene, keyed by its runs
        paths += scene_files(runs, [(sc, k) for k in PLOTTED], _plot_scene, out_dir, sc, labels,
                             key=(sc, list(PLOTTED), sorted(labels.items())))
    docs = {case.law(k).title: d for k in TUNING.laws if (d := case.tuned_document(k)) is not None}
    if docs:
        paths.append(tuning_convergence(out_dir / "fomr_tuning_convergence.png",
                                        "FOMR fair comparison: best mean |e| (yaw rate, sideslip; Case 1, 2) vs evaluations", docs))
    return paths


def _extra(case, out_dir: Path, quick: bool = False):
    tabs, paths = [], []
    rows, demo = decoupling_demo()
    t7 = Table("fomr_fig7_decoupling", "Fig. 7 decoupling demonstration: pulse on one reference channel",
               ["plant", "inverse", "excitation", "max |excited| ", "max |other|", "cross-coupling ratio"])
    t7.rows = rows
    t7.notes.append("Pulses: beta_r 0.01 rad or gamma_r 0.1 rad/s for 0.5-1.5 s, outer loop v = dX_r/dt - 20 (X - X_r). "
                    "Ratio = (max |other| / its pulse scale) / max |excited|, the scale being the other channel's pulse "
                    "amplitude over the excited one's (0.1/0.01 for a beta pulse), so 1 means 'as large as its own pulse'.")
    tabs.append(t7)
    for plant in ("fomr",):
        lines_b = [(r.t, r["beta"], f"{inv}, {nm} pulse") for (pl, inv, nm), r in demo.items() if pl == plant]
        lines_g = [(r.t, r["gamma"], f"{inv}, {nm} pulse") for (pl, inv, nm), r in demo.items() if pl == plant]
        paths.append(time_panels(out_dir / "fomr_fig7_decoupling.png", "Fig. 7: decoupling (four-wheel truth)", [
            {"ylabel": "beta [rad]", "lines": lines_b}, {"ylabel": "gamma [rad/s]", "lines": lines_g}]))
    # computation time (Table 3)
    t3 = Table("fomr_table3", "Table 3: computation time per control step, generated C vs Python reference (Case 1 inputs)",
               ["method", "C max [us]", "C average [us]", "C STD [us]", "Python average [us]", "Python max [us]",
                "CasADi instructions", "paper max [ms]", "paper average [ms]", "paper STD"])
    sc = case.scenario("case1")
    for key in ("fomr_dtsmc", "fomr_tsmc", "fomr_fst_smc"):
        cl = sc.closed_loop(case, key)
        r = cl.run_reference()
        law = cl.law
        cols = []
        for s in law.inputs:
            cols.append(r[s.name] if s.name in r.measurement_names else cl.exo_dict[s.name])
        W = np.column_stack(cols)
        c_ns, py = timing(law, cl.values, W, repeats=2 if quick else 20, py_steps=500 if quick else 2000)
        t3.rows.append([case.entry(key).label, c_ns.max() / 1e3, c_ns.mean() / 1e3, c_ns.std() / 1e3, py.mean() / 1e3, py.max() / 1e3,
                        law.step_function.n_instructions(), *PAPER_T3[key]])
    t3.notes.append("C: -O2 -ffp-contract=off, one clock_gettime pair around each step (the timer itself costs tens of ns), "
                    "repeats x 10000 steps. Python: one call of the CasADi step Function per step. The paper's 21-23 ms "
                    "is a whole hardware control cycle (sensing, decision layer, actuation) on a 2.59 GHz PC, not the law alone.")
    tabs.append(t3)
    if not quick:
        tabs.append(retune_table())
    # decoupling analysis of both plants

    td = Table("fomr_decoupling_analysis", "Inverse-system decoupling analysis (Eqs. 12-13)",
               ["plant", "relative degrees", "rank D", "det D", "decouplable", "reason"])
    for p in case.plants():
        res = analyse_decoupling(p)
        det = "-" if res.determinant is None else sp_short(res.determinant)
        td.rows.append([p.name, str(res.relative_degrees), res.rank, det, res.decouplable, res.reason])
    tabs.append(td)
    tabs.append(det_box_table(quick))
    return tabs, paths


# Boxes of operating points on which det D of the plants is proved nonzero (interval arithmetic) or shown to
# vanish.  The operating box covers every simulated run of the proposed law and the re-tuned baselines in
# both scenes (|beta| <= 0.055, |gamma| <= 0.2, |delta_f| <= 0.12, |M_z| <= 1354 N m measured) with margin,
# oil on any wheel (kappa in [0.5, 1]) and the scenes' speed; the large box reaches the default TSMC's
# excursions (|gamma| 0.45, |M_z| 3048 N m) and beyond, where the front tyres saturate.
TRUTH_BOX = {"beta": (-0.07, 0.07), "gamma": (-0.25, 0.25), "delta_f": (-0.13, 0.13), "M_z": (-1500.0, 1500.0),
             "kappa1": (0.5, 1.0), "kappa2": (0.5, 1.0), "kappa3": (0.5, 1.0), "kappa4": (0.5, 1.0)}
TRUTH_BOX_LARGE = {**TRUTH_BOX, "gamma": (-0.5, 0.5), "delta_f": (-0.15, 0.15), "M_z": (-3500.0, 3500.0)}
DESIGN_BOX = {"v_x": (0.5, 1.5), "k": (0.0, 0.4), "c_f": (1.0e4, 2.0e4), "c_r": (1.0e4, 2.0e4)}
DESIGN_BOX_SINGULAR = {"v_x": (0.5, 1.5), "k": (0.5, 1.5)}


def det_box_table(quick: bool = False) -> Table:
    """det D != 0 on boxes of operating points, by interval arithmetic over the plants' own graphs."""
    tab = Table("fomr_det_box", "Decoupling matrix det D != 0 on boxes of operating points (interval arithmetic)",
                ["plant", "box", "result", "sub-boxes", "min |det D| proved", "where it fails"])
    cases = [(FOMRSingleTrack(), DESIGN_BOX, 20000), (FOMRSingleTrack(), DESIGN_BOX_SINGULAR, 5000),
             (FOMR(), TRUTH_BOX, 200000), (FOMR(), TRUTH_BOX_LARGE, 20000 if quick else 60000)]
    for plant, box, budget in cases:
        r = prove_nonsingular(plant, box, max_boxes=budget)
        where = "-"
        if not r.proved and r.witness:
            where = "det D = {:.3g} at {} (a sign change: det D = 0 inside)".format(
                r.witness["det"], ", ".join(f"{k} = {v:.3g}" for k, v in r.witness.items() if k != "det"))
        elif not r.proved:
            bad = sorted(r.unresolved, key=lambda u: u[1])[:1]
            where = "unresolved within the budget, e.g. " + "; ".join(
                ", ".join(f"{k} [{lo:.3g}, {hi:.3g}]" for k, (lo, hi) in rr.items()) + f": det {v:.3g} at the centre" for rr, v in bad)
        tab.rows.append([plant.name, ", ".join(f"{k} [{lo:g}, {hi:g}]" for k, (lo, hi) in box.items()),
                         "proved" if r.proved else "not proved", r.boxes, r.min_abs_det if r.proved else None, where])
    tab.notes.append("Every quantity outside the box is at the plant's nominal point (v_x = 1 m/s, default parameters, "
                     "no bump). Interval enclosures of det D (the Jacobian of the plant's own dX/dt in U, the instruction list "
                     "of its CasADi graph) are rounded outward; a sub-box whose enclosure excludes 0 is proved, the box is "
                     "bisected until all are or the budget of sub-boxes is spent. 'where it fails' shows the sub-box with the "
                     "smallest det D at its centre.")
    return tab


def sp_short(e, n=120):
    """A SymPy expression as text, cut to ``n`` characters."""
    s = sp.sstr(e)
    return s if len(s) <= n else s[:n] + " ..."


def _analyses(case):
    """The decoupling analysis of each plant (cached on disk; the decoupling table reads it)."""
    return [functools.partial(analyse_decoupling, p) for p in case.plants()]


FOMRCase.analyses = _analyses
FOMRCase.tables = lambda self, runs: _tables(self, runs)
FOMRCase.plots = lambda self, runs, out_dir: _plots(self, runs, Path(out_dir))
FOMRCase.extra = lambda self, out_dir, quick=False: _extra(self, Path(out_dir), quick)
