"""Case study of seed 000: quartz-lamp ground thermal test device, TDE-ANNGFOFTSMC-MFIPIDC.

Scenes (0-15 s, target of Section 4.1, T1(0) = T1*(0) = 289.1 K):

* ``case1`` -- Case I: the proposed law with sign(s) versus the saturation function;
* ``case2`` -- Case II: no disturbance, every law;
* ``case3`` -- Case III: filament-resistance disturbance R = 3.08 (1 + 0.0045 dT1*/dt);
* ``case3_tcr`` -- Case III read physically: R = 3.08 (1 + 0.0045 (T1 - T0)) (tungsten TCR);
* ``case2_limited`` -- the physically limited mode, 0 <= alpha <= pi (Section 2's range);
* ``hazard_backward_tde`` / ``hazard_ts_1e-4`` -- the reproduction hazards of docs/equations.md#s000-hazards:
  the one-sample-late TDE derivative and a 5x larger sample time;
* ``hazard_pid_unfiltered`` -- the PID with the paper's gains and an unfiltered one-sample derivative
  (its derivative loop has the pole -K_td dTdot1/dalpha, up to -2.8: it diverges).

Paper-faithful mode (the default): the law runs at Ts = 2e-5 s (50 kHz; the paper used variable-step
ode45), the plant is integrated by RK4 with 4 sub-steps per sample, alpha is not limited (the paper's
results need alpha in [-5.1, 3.9] rad, outside (0, pi): docs/equations.md#s000-feasibility), chi = -2000.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from smcgen.laws.gtestd.pid import PID, PIDRetuned
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
from smcgen.laws.gtestd.tde_gfoftsmc_mfipidc import TDEGFOFTSMCMFIPIDC
from smcgen.laws.gtestd.tde_gtsmc_mfipidc import TDEGTSMCMFIPIDC
from smcgen.laws.gtestd.tde_mfipidc import TDEMFIPIDC
from smcgen.laws.blocks.soe import SOE
from smcgen.models.gtestd import GTESTD, GTESTDTemperatureResistance, resistance_case3, target, target_dot

from smcgen.core import metrics
from smcgen.pipeline.plots import time_panels, tuning_convergence
from smcgen.pipeline.runstore import scene_files, summarize
from smcgen.pipeline.trajectory import trajectory_check
from smcgen.core.tables import Table
from smcgen.core.simulate import ClosedLoop
from smcgen.core.case import CaseStudy, LawEntry, Scenario, TuningSetup, law_factory

from . import readings
from .bench import BENCHMARK

__all__ = ["TS", "SOE_VARIANTS", "HORIZON", "PAPER_TABLE5", "TUNING_HORIZON", "PAPER_QUALITATIVE",
           "CONVERGENCE_BANDS", "CHATTER_FROM", "CHATTER_WINDOW", "HF_WINDOW", "convergence_time",
           "chattering_amplitude", "high_frequency_rms", "GTESTDCase", "CASE"]

TS = 2e-5  # s, law sample time (paper-faithful mode)
SOE_VARIANTS = (("_soe_inf", SOE(memory="infinite")), ("_soe_win", SOE(memory="window")))  # (scene suffix, operator)
HORIZON = 15.0  # s
N_SUB = 4

# Table 5 of seed 000 (MSE, MAE without / with disturbance), copied; the GTSMC with-disturbance
# cell "0.000876810.3852" is split 0.0008768 / 10.3852 (docs/equations.md#s000-table5-cell).
PAPER_TABLE5 = {
    "gtestd_tde_anngfoftsmc_mfipidc": (0.0003585, 0.0812, 0.0004002, 0.0919),
    "gtestd_tde_gtsmc_mfipidc": (0.000695, 0.6031, 0.0008768, 10.3852),
    "gtestd_tde_mfipidc": (0.0042, 0.8904, 0.0043, 0.9048),
    "gtestd_pid": (0.0046, 1.2740, 0.0047, 1.2992),
}
PAPER_RANKING = ["gtestd_tde_anngfoftsmc_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_mfipidc", "gtestd_pid"]

# Fair comparison (`smcgen tune --comparison gtestd`, results committed in tuned/): every law of Table 5
# tuned alike -- CMA-ES, the paper's MAE averaged over Case II and Case III, the same budget, the same
# peak |alpha| limit -- on the first TUNING_HORIZON s of both scenes (750 000 samples per full scene;
# 5 s keeps a tune near a minute on 2 cores), then evaluated on the full 15 s scenes (scenes *_tuned).
# Peak limit rule ("same effort"): the proposed law's peak |alpha| with its paper gains over Case II and
# Case III (33.18 rad, Case III), rounded up to two significant digits.
TUNING_HORIZON = 5.0  # s
TUNING = TuningSetup(
    laws=("gtestd_pid", "gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc"),
    scenes=("case2", "case3"), cost="mae", budget=100, seed=0, horizon=TUNING_HORIZON, peak=(("alpha", 34.0),),
    evaluate=("case2", "case3"),
    note="Tuned on the first 5 s of Case II and Case III (cost: mean of the two MAEs), evaluated on the full 15 s; "
         "peak |alpha| <= 34 rad (the proposed law's paper-gain peak, rounded up); budget 100 admissible sets per law.")

# Section 4.3 (Case II, Figs. 7-8), the paper's words on convergence and chattering, copied.
PAPER_QUALITATIVE = {
    "gtestd_tde_anngfoftsmc_mfipidc": ("converges and stabilises almost at the initial moment", "only approximately 0.2 K"),
    "gtestd_tde_gtsmc_mfipidc": ("converges and stabilises almost at the initial moment", "more obvious, close to 2 K"),
    "gtestd_tde_mfipidc": ("holds convergence at approximately 0.5 s", "more obvious, close to 2 K"),
    "gtestd_pid": ("holds convergence at approximately 4 s", "more obvious, close to 2 K"),
}
CONVERGENCE_BANDS = (0.2, 2.0, 10.0)  # K: |e| bands (the paper's two chattering levels, and 10 K; not from paper)
CHATTER_FROM = 1.0  # s: chattering is measured after the start-up
CHATTER_WINDOW = 0.5  # s: window of the peak-to-peak amplitude
HF_WINDOW = 0.05  # s: moving average removed for the high-frequency part


def convergence_time(t, e, band: float) -> float:
    """First time after which |e| <= band for the rest of the run (NaN: |e| > band at the end)."""
    return metrics.settling_time(t, e, band)


def chattering_amplitude(t, e, t0: float = CHATTER_FROM, window: float = CHATTER_WINDOW) -> tuple[float, float]:
    """Peak-to-peak amplitude max(e) - min(e) over consecutive windows of ``window`` s from ``t0`` on.

    Returns the median and the maximum over the windows [K] (the paper's "chattering amplitude",
    read off its error plots; the definition is not from paper).
    """
    t, e = np.asarray(t), np.asarray(e)
    i0 = int(np.searchsorted(t, t0 - 1e-12))
    n = int(round(window / (t[1] - t[0])))
    m = (e.size - i0) // n
    w = e[i0:i0 + m * n].reshape(m, n)
    pp = w.max(axis=1) - w.min(axis=1)
    return float(np.median(pp)), float(np.max(pp))


def high_frequency_rms(t, e, t0: float = CHATTER_FROM, window: float = HF_WINDOW) -> float:
    """RMS of e minus its centred ``window``-s moving average, from ``t0`` on [K]: the part of the
    peak-to-peak amplitude that is chattering rather than slow drift."""
    t, e = np.asarray(t), np.asarray(e, dtype=float)
    n = max(1, int(round(window / (t[1] - t[0]))))
    c = np.concatenate([[0.0], np.cumsum(e)])
    half = n // 2
    lo = np.clip(np.arange(e.size) - half, 0, e.size)
    hi = np.clip(np.arange(e.size) + n - half, 0, e.size)
    avg = (c[hi] - c[lo]) / (hi - lo)
    i0 = int(np.searchsorted(t, t0 - 1e-12))
    return float(np.sqrt(np.mean((e[i0:] - avg[i0:]) ** 2)))


def _factory(cls, name=None, title=None, **fixed):
    return law_factory(cls, TS, name, title, **fixed)


def _tde_error_size(r, chi: float, Ts: float) -> tuple[float, float]:
    """max |G_tilde| and its 99th percentile along run ``r`` (:func:`readings.tde_error`)."""
    Gt = np.abs(readings.tde_error(r, chi, Ts))
    return float(np.max(Gt)), float(np.percentile(Gt, 99))


def _time_at_limits(r) -> tuple[float, float]:
    """The shares [%] of run ``r``'s samples at alpha = 0 and at alpha = pi."""
    a = r["alpha"]
    return 100 * float(np.mean(a <= 1e-12)), 100 * float(np.mean(a >= math.pi - 1e-12))


def _peak_alpha(r) -> float:
    """max |alpha| along run ``r``."""
    return float(np.max(np.abs(r["alpha"])))


def _convergence_and_chattering(r):
    """Run ``r``'s convergence times (:data:`CONVERGENCE_BANDS`), chattering amplitude (median, max) and
    high-frequency RMS of e; False when it diverged."""
    if r.diverged():
        return False
    e = r["e"]
    if not np.all(np.abs(e) < 1e4):
        return False
    med, mx = chattering_amplitude(r.t, e)
    return [convergence_time(r.t, e, b) for b in CONVERGENCE_BANDS], med, mx, high_frequency_rms(r.t, e)


class GTESTDCase(CaseStudy):
    """The GTESTD case study: its laws, scenes, tables beside Table 5 and plots."""

    key = "gtestd"
    order = 0  # seed 000
    title = "Quartz-lamp ground thermal test device (seed 000)"
    tuning_cost = "mae"  # Table 5 reports MSE and MAE; its MSE column is inconsistent (docs/equations.md#s000-table5-mse)
    tuned_dir = Path(__file__).resolve().parent / "tuned"
    benchmark = BENCHMARK  # the paper's figures and the goals of smcgen bench (bench.py)
    paper = ("Lv et al., Adaptive Neural Network Global Fractional Order Fast Terminal Sliding Mode "
             "Model-Free Intelligent PID Control for Hypersonic Vehicle's Ground Thermal Environment, Aerospace 2023")

    def plants(self):
        return [GTESTD(), GTESTDTemperatureResistance()]

    def law_entries(self):
        return [
            LawEntry("gtestd_pid", "PID (paper gains, filtered derivative N = 100)", _factory(PID)),
            LawEntry("gtestd_pid_retuned", "PID (re-tuned K_td = -0.01)", _factory(PIDRetuned)),
            LawEntry("gtestd_tde_mfipidc", "TDE-MFIPIDC", _factory(TDEMFIPIDC)),
            LawEntry("gtestd_tde_gtsmc_mfipidc", "TDE-GTSMC-MFIPIDC", _factory(TDEGTSMCMFIPIDC)),
            LawEntry("gtestd_tde_gfoftsmc_mfipidc", "TDE-GFOFTSMC-MFIPIDC (fixed g0)", _factory(TDEGFOFTSMCMFIPIDC)),
            LawEntry("gtestd_tde_anngfoftsmc_mfipidc", "TDE-ANNGFOFTSMC-MFIPIDC", _factory(TDEANNGFOFTSMCMFIPIDC), proposed=True),
            LawEntry(
                "gtestd_tde_anngfoftsmc_mfipidc_sat", "TDE-ANNGFOFTSMC-MFIPIDC (sat)",
                _factory(TDEANNGFOFTSMCMFIPIDC, "gtestd_tde_anngfoftsmc_mfipidc_sat", "TDE-ANNGFOFTSMC-MFIPIDC (sat)", switching="sat"),
            ),
            LawEntry(  # not from paper: the backward-Euler sign (docs/implicit.md)
                "gtestd_tde_anngfoftsmc_mfipidc_implicit", "TDE-ANNGFOFTSMC-MFIPIDC (implicit sign)",
                _factory(TDEANNGFOFTSMCMFIPIDC, "gtestd_tde_anngfoftsmc_mfipidc_implicit", "TDE-ANNGFOFTSMC-MFIPIDC (implicit sign)",
                         discretisation="implicit"),
                generate=False,
            ),
        ]

    @staticmethod
    def _make(disturbance: str = "none", horizon: float = HORIZON):
        def make(law):
            N = int(round(horizon / law.Ts))
            t = law.Ts * np.arange(N)
            plant = GTESTD()
            if disturbance == "none":
                R = np.full(N, 3.08)
            elif disturbance == "case3":
                R = resistance_case3(t)
            else:  # "tcr": R follows the filament temperature inside the plant
                plant, R = GTESTDTemperatureResistance(), np.full(N, 3.08)
            return ClosedLoop(law, plant, N, {"T1_ref": target(t), "T1_ref_dot": target_dot(t)}, dist=R[:, None], n_sub=N_SUB)

        return make

    def scenarios(self):
        main = ["gtestd_pid", "gtestd_pid_retuned", "gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc",
                "gtestd_tde_gfoftsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc"]
        tde_laws = ["gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc"]
        limited = {k: {"alpha_limits": (0.0, math.pi)} for k in main}
        base = [
            Scenario("case1", "Case I: sign vs saturation (no disturbance)",
                     ["gtestd_tde_anngfoftsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc_sat"], self._make()),
            Scenario("case2", "Case II: no disturbance", main, self._make()),
            Scenario("case3", "Case III: resistance disturbance R = 3.08(1 + 0.0045 dT1*/dt)", main, self._make("case3")),
            Scenario("case3_tcr", "Case III variant: R = 3.08(1 + 0.0045 (T1 - T0)) (temperature coefficient)", main,
                     self._make("tcr")),
            Scenario("case2_limited", "Case II, physically limited 0 <= alpha <= pi", main, self._make(), law_options=limited),
            Scenario("hazard_backward_tde", "Hazard: one-sample-late TDE derivative (Case II)", tde_laws, self._make(),
                     law_options={k: {"tde_scheme": "backward"} for k in tde_laws}, verify=False),
            Scenario("hazard_ts_1e-4", "Hazard: Ts = 1e-4 s instead of 2e-5 s (Case II)", tde_laws, self._make(),
                     law_options={k: {"Ts": 1e-4} for k in tde_laws}, verify=False),
            Scenario("hazard_pid_unfiltered", "Hazard: PID with an unfiltered derivative (Case II)", ["gtestd_pid"], self._make(),
                     law_options={"gtestd_pid": {"derivative": "unfiltered"}}, verify=False),
        ]
        # the proposed law with the implicit (backward-Euler) sign on the scenes of its explicit form (not from paper)
        imp = "gtestd_tde_anngfoftsmc_mfipidc_implicit"
        base += [Scenario(f"{sc.key}_implicit", f"{sc.title}, the proposed law with the implicit sign (not from paper)", [imp],
                          sc.make, law_options={imp: sc.law_options["gtestd_tde_anngfoftsmc_mfipidc"]}
                          if "gtestd_tde_anngfoftsmc_mfipidc" in sc.law_options else {})
                 for sc in base if sc.key in ("case2", "case3", "case3_tcr", "case2_limited")]
        # the proposed law's D^phi e by the SOE-GL operator instead of GL (not from paper; tables only, no plots)
        soe = [Scenario(f"case2{sfx}", f"Case II, D^phi e by the SOE-GL operator ({spec.memory} memory)",
                        ["gtestd_tde_anngfoftsmc_mfipidc"], self._make(),
                        law_options={"gtestd_tde_anngfoftsmc_mfipidc": {"fractional": spec}}, verify=False)
               for sfx, spec in SOE_VARIANTS]
        return base + soe + self.tuned_copies(base)

    def tuning_setup(self):
        return TUNING

    def soe_table(self, runs) -> Table:
        """The proposed law with the paper's GL operator (L = 1000) and with the SOE-GL operator, Case II:
        the paper's MAE and its difference from GL."""
        key = "gtestd_tde_anngfoftsmc_mfipidc"
        tab = Table("gtestd_soe", "Case II, proposed law: D^phi e by GL (paper, L = 1000) vs the SOE-GL operator",
                    ["operator", "memory", "MAE no dist [K]", "MAE - MAE(GL) [K]", "relative [%]", "max|e| [K]"])
        sb = summarize(runs, ("case2", key), self._stats)
        if sb is None:
            return tab
        tab.rows.append(["GL (paper)", "window L = 1000", sb.get("mae", "diverged"), 0.0, 0.0, sb.get("max", "diverged")])
        for sfx, spec in SOE_VARIANTS:
            st = summarize(runs, (f"case2{sfx}", key), self._stats)
            if st is None:
                continue
            if st["diverged"] or sb["diverged"]:
                tab.rows.append([f"SOE (J0 = {spec.J0}, tol = {spec.tol:g})", spec.memory, "diverged", "-", "-", "-"])
                continue
            tab.rows.append([f"SOE (J0 = {spec.J0}, tol = {spec.tol:g})",
                             "window L = 1000" if spec.memory == "window" else "infinite", st["mae"], st["mae"] - sb["mae"],
                             100.0 * (st["mae"] - sb["mae"]) / sb["mae"], st["max"]])
        tab.notes.append("The case study keeps the paper's GL operator; SOE rows are the same law and scene with option "
                         "fractional = SOE(...) (laws/blocks/soe.py: J0 exact GL weights plus a fitted sum of exponentials; "
                         "window: the truncated GL sum over L samples to the fit tolerance, infinite: the whole history). "
                         "Not from paper.")
        return tab

    # --- results --------------------------------------------------------------------------------
    @staticmethod
    def _stats(r):
        e = r["e"]
        a = r["alpha"]
        if r.diverged() or not np.all(np.abs(e) < 1e4):
            bad = np.flatnonzero(~(np.abs(e) < 1e3))
            return {"diverged": True, "t_div": float(r.t[bad[0]]) if bad.size else float("nan")}
        return {
            "diverged": False, "mse": metrics.mse(e), "mae": metrics.mae(e), "max": metrics.max_abs(e),
            "amin": float(np.min(a)), "amax": float(np.max(a)), "chatter": metrics.chattering(a),
        }

    tde_error = staticmethod(readings.tde_error)

    def tables(self, runs):
        labels = {e.key: e.label for e in self.law_entries()}
        tabs = []
        t5 = Table("gtestd_table5", "Seed 000 Table 5: MSE and MAE over 0-15 s (measured here vs paper)",
                   ["law", "MSE no dist", "MAE no dist [K]", "MSE dist", "MAE dist [K]", "max|e| no dist [K]",
                    "alpha range no dist [rad]", "paper MSE no dist", "paper MAE no dist", "paper MSE dist", "paper MAE dist"])
        ranking = []
        for key in self.scenario("case2").laws:
            sa, sb = summarize(runs, ("case2", key), self._stats), summarize(runs, ("case3", key), self._stats)
            if sa is None or sb is None:
                continue
            paper = PAPER_TABLE5.get(key, (None,) * 4)

            def cell(s, k):
                return f"diverged at {s['t_div']:.4g} s" if s["diverged"] else s[k]

            t5.rows.append([labels[key], cell(sa, "mse"), cell(sa, "mae"), cell(sb, "mse"), cell(sb, "mae"),
                            cell(sa, "max"), "-" if sa["diverged"] else f"[{sa['amin']:.3g}, {sa['amax']:.3g}]", *paper])
            if not sa["diverged"] and key in PAPER_TABLE5 or key == "gtestd_pid_retuned":
                if not sa["diverged"]:
                    ranking.append((sa["mae"], key))
        t5.notes.append("MSE = (1/n) sum e^2 and MAE = (1/n) sum |e| over every sample (Ts = 2e-5 s). The paper's MSE column "
                        "violates MSE >= MAE^2 in every row, so MAE is the comparable column (docs/equations.md#s000-table5-mse).")
        t5.notes.append("Measured ranking by MAE without disturbance: " + " < ".join(labels[k] for _, k in sorted(ranking))
                        + ". Paper ranking: " + " < ".join(labels[k] for k in PAPER_RANKING) + ".")
        tabs.append(t5)
        tt = Table("gtestd_case3_tcr", "Case III variants: printed R(dT1*/dt) vs temperature-driven R(T1)",
                   ["law", "MAE printed R [K]", "max|e| printed R [K]", "MAE R(T1) [K]", "max|e| R(T1) [K]"])
        for key in self.scenario("case2").laws:
            sa, sb = summarize(runs, ("case3", key), self._stats), summarize(runs, ("case3_tcr", key), self._stats)
            if sa is None or sb is None:
                continue
            tt.rows.append([labels[key], sa.get("mae", "diverged"), sa.get("max", "diverged"),
                            sb.get("mae", "diverged"), sb.get("max", "diverged")])
        tabs.append(tt)
        tabs.append(self.soe_table(runs))
        t1 = Table("gtestd_case1", "Case I: sign(s) vs saturation function (no disturbance)",
                   ["law", "MSE", "MAE [K]", "max|e| [K]", "mean |d alpha| per sample [rad]"])
        for key in self.scenario("case1").laws:
            s = summarize(runs, ("case1", key), self._stats)
            if s is None:
                continue
            t1.rows.append([labels[key], s.get("mse"), s.get("mae"), s.get("max"), s.get("chatter")])
        t1.notes.append("Paper: the saturation function gives no significant improvement over sign.")
        tabs.append(t1)
        ta = Table("gtestd_assumptions", "Stability assumptions vs the simulated TDE error (Case II)",
                   ["law", "max |G_tilde| [K/s]", "99th pct |G_tilde| [K/s]", "bound the proof needs", "bound value [K/s]", "holds"])
        bounds = {"gtestd_tde_gtsmc_mfipidc": ("kappa (Eq. 66)", lambda v: v["kappa"]),
                  "gtestd_tde_gfoftsmc_mfipidc": ("g0 (Eq. 38)", lambda v: v["g0"]),
                  "gtestd_tde_anngfoftsmc_mfipidc": ("sigma_a < kappa/eta (Eq. 55), |G_tilde| <= W*^T H + sigma_a", lambda v: v["kappa"] / v["eta"])}
        for key, (text, fn) in bounds.items():
            s = summarize(runs, ("case2", key), self._stats)
            if s is None or s["diverged"]:
                continue
            law = self.law(key)
            v = law.resolve()
            g_max, g_99 = summarize(runs, ("case2", key), _tde_error_size, float(v["chi"]), float(law.Ts))
            ta.rows.append([labels[key], g_max, g_99, text, fn(v), bool(g_max < fn(v))])
        ta.notes.append("G_tilde = G - G_hat with G = (T1(k+1) - T1(k))/Ts - chi alpha(k), the lumped term the sample actually had. "
                        "With chi = -2000 every switch of sign(s) moves chi alpha by thousands of K/s, so G is not the slowly "
                        "varying term Assumption 2 takes it to be; the proofs' bounds do not hold along the simulated loop, "
                        "although the loop tracks.")
        tabs.append(ta)
        tabs.append(trajectory_check(self, runs, ["case1", "case2", "case3"]))
        tl = Table("gtestd_limited", "Physically limited mode, 0 <= alpha <= pi (Case II)",
                   ["law", "MAE [K]", "max|e| [K]", "time at alpha = 0 [%]", "time at alpha = pi [%]"])
        for key in self.scenario("case2_limited").laws:
            s = summarize(runs, ("case2_limited", key), self._stats)
            if s is None:
                continue
            lo, hi = summarize(runs, ("case2_limited", key), _time_at_limits)
            tl.rows.append([labels[key], s.get("mae", "diverged"), s.get("max", "diverged"), lo, hi])
        tl.notes.append("Full power heats at most ~89 K/s but the target rises at up to 243 K/s, and it cools faster than the "
                        "lamp can: no controller can track this target with alpha in [0, pi] (docs/equations.md#s000-feasibility).")
        tabs.append(tl)
        th = Table("gtestd_hazards", "Reproduction hazards (Case II): TDE derivative scheme and sample time",
                   ["scene", "law", "result"])
        for sc in ("case2", "hazard_backward_tde", "hazard_ts_1e-4"):
            for key in ["gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc"]:
                s = summarize(runs, (sc, key), self._stats)
                if s is None:
                    continue
                th.rows.append([sc, labels[key], f"diverged at t = {s['t_div']:.4g} s" if s["diverged"] else f"MAE = {s['mae']:.4g} K"])
        for sc in ("case2", "hazard_pid_unfiltered"):
            s = summarize(runs, (sc, "gtestd_pid"), self._stats)
            if s is not None:
                th.rows.append([sc, labels["gtestd_pid"] if sc == "case2" else "PID (paper gains, unfiltered derivative)",
                                f"diverged at t = {s['t_div']:.4g} s" if s["diverged"] else f"MAE = {s['mae']:.4g} K"])
        th.notes.append("case2: forward TDE derivative (T(k-d+1) - T(k-d))/Ts paired with alpha(k-d), Ts = 2e-5 s; "
                        "PID derivative N s/(s + N), N = 100, backward Euler. The unfiltered one-sample difference closes a loop "
                        "through the plant slope with the pole -K_td dTdot1/dalpha, up to -2.84 for the paper's K_td = -0.05: it "
                        "diverges; the filter moves the pole to (1 - K_td g N Ts)/(1 + N Ts), stable for |K_td| max|g| < 1 + 2/(N Ts) "
                        "(`smcgen inspect gtestd_pid`, condition derivative_loop).")
        tabs.append(th)
        tt = self.tuned_table(runs)
        if tt.rows:
            tabs.append(tt)
        tq = self.qualitative_table(runs)
        if tq.rows:
            tabs.append(tq)
        tabs.append(readings.network_readings_table(readings.load_rows()))
        return tabs

    def tuned_table(self, runs) -> Table:
        """Table 5's laws with their paper gains and with gains tuned alike (committed tuned/*.json)."""
        tab = Table("gtestd_tuned", "Fair comparison: paper gains vs tuned with the same tuner, cost, budget and peak limit (MAE [K] over 0-15 s)",
                    ["law", "paper gains: MAE no dist", "MAE dist", "peak |alpha| [rad]",
                     "tuned: MAE no dist", "MAE dist", "peak |alpha| [rad]", "tuned parameters", "tuning cost (5 s)",
                     "evaluations (rejected, diverged)", "evaluations/s", "paper MAE no dist", "paper MAE dist"])

        def cells(key, sfx):
            out = []
            peaks = []
            for sc in ("case2", "case3"):
                s = summarize(runs, (sc + sfx, key), self._stats)
                out.append("-" if s is None else (f"diverged at {s['t_div']:.4g} s" if s["diverged"] else s["mae"]))
                if s is not None and not s["diverged"]:
                    peaks.append(summarize(runs, (sc + sfx, key), _peak_alpha))
            return out + [max(peaks) if len(peaks) == 2 else "-"]

        for key in TUNING.laws:
            doc = self.tuned_document(key)
            if doc is None or ("case2_tuned", key) not in runs:
                continue
            t = doc["tuning"]
            pv = ", ".join(f"{k} = {doc['parameters'][k]:.4g}" for k in t["tuned"])
            paper = PAPER_TABLE5.get(key, (None,) * 4)
            tab.rows.append([self.law(key).title, *cells(key, ""), *cells(key, "_tuned"), pv, t["cost"],
                             f"{t['evaluations']} ({t['rejected']}, {t['diverged']})", t["evaluations_per_s"], paper[1], paper[3]])
        tab.notes.append("Tuned by `smcgen tune --comparison gtestd` (CMA-ES, seed 0): " + TUNING.note + " A candidate that "
                         "fails a required condition of the law (e.g. the PID's derivative-loop condition, the TDE "
                         "ratio 0 < chi_true/chi < 2, sigma_a,max < kappa/eta) is rejected, not simulated. Integer exponents "
                         "(n, m, p, q) and parameters the loop does not use (varpi, Delta with sign(s)) are not tuned.")
        tab.notes.append("The paper calls its comparison controllers 'pre-tuned optimally' without saying how; this table "
                         "gives every law the same tuning effort. Paper columns: Table 5 (paper gains, ode45).")
        return tab

    def qualitative_table(self, runs) -> Table:
        """Section 4.3's claims on convergence and chattering (Case II) as measured rows beside the paper's words
        (docs/equations.md#s000-qualitative)."""
        labels = {e.key: e.label for e in self.law_entries()}
        bands = " / ".join(f"{b:g}" for b in CONVERGENCE_BANDS)
        tq = Table("gtestd_qualitative", "Case II: convergence time and chattering amplitude (fixed step, Ts = 2e-5 s) beside the paper's words",
                   ["law", f"convergence time |e| <= {bands} K [s]", "paper: convergence",
                    f"pk-pk e after {CHATTER_FROM:g} s, median (max) over {CHATTER_WINDOW:g} s windows [K]",
                    f"high-frequency RMS of e after {CHATTER_FROM:g} s [K]", "paper: chattering amplitude"])
        for key in self.scenario("case2").laws:
            q = summarize(runs, ("case2", key), _convergence_and_chattering)
            if q is None or q is False:
                continue
            tc, med, mx, hf = q
            words = PAPER_QUALITATIVE.get(key, ("-", "-"))
            tq.rows.append([labels[key], " / ".join("never" if not math.isfinite(v) else f"{v:.3g}" for v in tc), words[0],
                            f"{med:.3g} ({mx:.3g})", hf, words[1]])
        tq.notes.append(f"Convergence time: the first time after which |e| <= band until 15 s ('never': |e| > band at 15 s; 0: "
                        f"from the first sample on). Chattering amplitude: max(e) - min(e) in each {CHATTER_WINDOW:g} s window from "
                        f"{CHATTER_FROM:g} s to 15 s, median and maximum over the windows; high-frequency RMS: e minus its centred "
                        f"{1000 * HF_WINDOW:g} ms moving average (separates chattering from slow drift). Definitions not from paper; the paper "
                        "reads both off its Figs. 7-8 (Simulink ode45, variable step), this is the fixed-step mode.")
        return tq

    def _plot_scene(self, runs, out_dir: Path, sc, labels) -> list[Path]:
        return self._scene_plots(sc, runs, labels, out_dir)

    def _scene_plots(self, sc, runs, labels, out_dir: Path) -> list[Path]:
        """The response and adaptive-gain figures of scene ``sc``."""
        paths = []
        items = [(k, runs[(sc.key, k)]) for k in sc.laws if (sc.key, k) in runs]
        items = [(k, r) for k, r in items if not self._stats(r)["diverged"]]
        if not items:
            return []
        t = items[0][1].t
        resp = [(t, items[0][1]["T1_ref"], "target T1*", {"color": "k", "linestyle": "--"})]
        resp += [(r.t, r["T1"], labels[k]) for k, r in items]
        err = [(r.t, r["e"], labels[k]) for k, r in items]
        ctl = [(r.t, r["alpha"], labels[k]) for k, r in items]
        paths.append(time_panels(out_dir / f"gtestd_{sc.key}.png", f"GTESTD {sc.title}", [
            {"ylabel": "T1 [K]", "lines": resp},
            {"ylabel": "e [K] (symlog)", "lines": err, "yscale": "symlog", "yscale_kw": {"linthresh": 0.01}},
            {"ylabel": "alpha [rad]", "lines": ctl},
        ]))
        adaptive = [(r.t, r["g0_hat"], labels[k]) for k, r in items if "g0_hat" in r.output_names]
        if adaptive:
            paths.append(time_panels(out_dir / f"gtestd_{sc.key}_adaptive.png", f"GTESTD {sc.title}: adaptive gain",
                                     [{"ylabel": "g0_hat [K/s]", "lines": adaptive}]))
        return paths

    def plots(self, runs, out_dir: Path):
        labels = {e.key: e.label for e in self.law_entries()}
        paths = []
        for sc in self.scenarios():
            if not sc.key.endswith("_tuned") and "_soe" not in sc.key:  # tuned copies and SOE variants: tables only
                # one scene's runs alive at a time; kept per scene, keyed by its runs
                paths += scene_files(runs, [(sc.key, k) for k in sc.laws], self._plot_scene, out_dir, sc, labels,
                                     key=(sc.key, sc.title, list(sc.laws), sorted(labels.items())))
        docs = {self.law(k).title: d for k in TUNING.laws if (d := self.tuned_document(k)) is not None}
        if docs:
            paths.append(tuning_convergence(out_dir / "gtestd_tuning_convergence.png",
                                            "GTESTD fair comparison: best mean MAE [K] (first 5 s of Case II, III) vs evaluations", docs))
        return paths


CASE = GTESTDCase()  # the case study (entry point smcgen.cases: gtestd)
