"""Case study of seed 001: piezoelectric displacement amplifier (PDA), AFSTA-FONTSM.

Laws (global names): ``pda_afsta_fontsm`` (proposed, Eqs. 9, 10, 15), ``pda_msta_fontsm`` (Eq. 16),
``pda_amsta_fontsm`` (Eqs. 17-18), ``pda_asta_fontsm`` (Eqs. 19-21); the reaching laws of Table 1
``pda_sta_reaching``, ``pda_msta1_reaching``, ``pda_msta2_reaching``, ``pda_fsta_reaching``; and the
literal readings of the printed equations (``*_literal``, see each law's docstring).

Scenes (controllers at Ts = Dt = 0.1 ms, 10 kHz; plant :class:`smcgen.models.pda.PDA` in mm,
RK4 with 4 sub-steps per sample; x(0) = 0; 4 s each):

* ``step`` -- scene one: x_d = 100 um for t >= 0 (x_d' = x_d'' = 0);
* ``cos_T2`` -- scene two: x_d = 50 - 50 cos(pi t) um (period T = 2 s; the printed 50 - 50 cos(2 pi t)
  has period 1 s, docs/equations.md#s001-scene-two-period);
* ``cos_T1`` -- scene three: x_d = 50 - 50 cos(2 pi t) um;
* ``load_const`` -- scene four (a): the T = 1 s cosine with a constant 0.02 kg load on the output;
* ``load_sponge`` -- scene four (b): a 0.0042 kg sponge filled with water at 1.865 mL/s
  (m_load = 0.0042 + 0.001865 t kg, 0.0117 kg at 4 s; the printed "0.042 kg" is a typo);
* ``<scene>_fn100`` -- the five paper scenes on the 100 Hz stand-in plant (the earlier default; same mass,
  damping ratio, static gain; not from paper): Mbar/(m/T_em) = 1.58 > 1 instead of 0.39.  Which side of 1
  the ratio lies on decides whether a load helps or hurts the TDE and how much the reaching laws matter,
  and the paper gives no plant data to decide it, so both plants are reported side by side;
* ``cos_T1_variants`` -- the literal readings of Eqs. (15), (17), (19) on scene three;
* ``cos_T1_lpf`` -- scene three with the optional 1 kHz low-pass filter on x''(t - Dt);
* ``cos_T1_Mbar_matched`` -- scene three with Mbar = m/T_em of the default plant (0.0101) for all four
  laws: a sensitivity scene, not from paper (with Mbar = 0.004 the TDE runs at Mbar/(m/T_em) = 0.39);
* ``reach_s0_10`` / ``reach_s0_200`` -- Section 3: the four reaching laws on ds/dt = u + 3 sin t,
  s(0) = 10 for 2 s and s(0) = 200 for 10 s, omega(0) = 0.

Plant readings (:func:`plant_readings`, :func:`reading_sweep`, :func:`reading_tables`, :func:`default_reading`;
docs/equations.md#s001-plant-readings):
the paper gives no plant data, so the stand-in plant is swept over resonance (40-100 Hz), Mbar mismatch
(static gain 0.25-2 um/V at a fixed resonance), damping, measurement noise (3-100 nm rms, seeded, added to the
measured displacement that the laws read) and creep (:class:`smcgen.models.pda.PDACreep`, 3 % and 10 %), and
DEFAULT_RULE -- stated before the sweep was first run -- names the reading closest to the paper's AFSTA
reductions among the plausible ones.  The sweep takes about 2 minutes of generated C loops, so its rows are
committed (``plant_readings.json``, :func:`load_sweep`; reproduce with ``python -m smcgen.cases.pda
plant-readings``) and the report reads them.  Measured (2-core x86-64): the rule picks f_n = 50 Hz, 1 um/V
(Mbar/(m/T_em) = 0.39), no noise, no creep, with reductions 1.9 / 15.4 / 25.3 % (paper 56.86 / 54.03 / 50.24)
and the paper's order MSTA > AMSTA > ASTA > AFSTA in 6 of 6 pairs on both cosines; that reading is the default
plant of :class:`smcgen.models.pda.PDA`.  No reading comes within 40 points of the paper: the step's RMSE from
Tr on is set by the FONTSM manifold's slow approach, which all four laws share (reductions -0.1 to 2.5 % in every
plausible reading), and 3 nm of sensor noise already raises the cosine RMSEs four- to fivefold (the backward
difference e' and the TDE's second difference amplify it).  AFSTA's k1_hat grows, net, in every reading and scene
(:func:`k1_hat_finding`).

What a simulation can and cannot reproduce.  Section 3 is a simulation and is reproduced (7 of 8
times within 0.4 %; MSTA1 at s0 = 200 matches the first zero crossing of s, not the settling).
Section 4 consists of hardware experiments on a PDA whose parameters, hysteresis, noise, amplifier and
sensor the paper does not give; the smcgen plant is a documented stand-in (docs/equations.md#s001-plant-values) without
measurement noise.  What carries over: the rise time to the 1 % band (about 1.83 s, set by the FONTSM
manifold, vs 1.87-2.04 s), sub-um errors, the paper's ranking on the cosines (default plant) and the sign of the
load effect.  What does not: the size of the reductions versus MSTA-FONTSM (1.9 / 15.4 / 25.3 % against 56.86 /
54.03 / 50.24 %) and of the load increases (+1-2 % against +7-11 %).  In simulation the error floor is the
one-sample TDE error, which all four laws share; with the paper's gains the common k1 sig(s)^(1/2) term does most
of the work.  On the 100 Hz stand-in (Mbar/(m/T_em) = 1.58) AFSTA is 2-4 % worse than MSTA on the cosines and a
load lowers the errors (the ratio moves toward 1).
"""
from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from smcgen.laws.blocks.soe import SOE
from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
from smcgen.laws.pda.analysis import tde_error
from smcgen.laws.pda.amsta_fontsm import AMSTAFONTSM
from smcgen.laws.pda.asta_fontsm import ASTAFONTSM
from smcgen.laws.pda.msta_fontsm import MSTAFONTSM
from smcgen.laws.pda.sta_reaching import FSTAReaching, MSTA1Reaching, MSTA2Reaching, STAReaching
from smcgen.models.pda import F_N, PDA, PDACreep
from smcgen.models.sliding_variable import SlidingVariable

from smcgen.core import metrics
from smcgen.core.reproduce import Reproduction, host_record, nudge, record_in_file, write_json
from smcgen.core.tables import Table, fmt
from smcgen.pipeline.plots import time_panels, tuning_convergence
from smcgen.pipeline.runstore import scene_files, summarize
from smcgen.pipeline.trajectory import trajectory_check
from smcgen.core.simulate import ClosedLoop
from smcgen.core.case import CaseStudy, LawEntry, Scenario, TuningSetup, law_factory
from smcgen.cbuild.compiled import run_c

from .bench import BENCHMARK

__all__ = ["SWEEP_SUBSET", "TS", "HORIZON", "STEP_MM", "BAND_UM", "LOAD_CONST", "SPONGE_M0", "SPONGE_RATE",
           "FN_STANDIN", "MBAR_MATCHED", "REACH_TOL", "REACHING_IMPLICIT", "PAPER_REACH", "PAPER_TABLE2",
           "PAPER_T2_RED", "PAPER_T1_RED", "PAPER_LOAD", "TUNING", "SOE_VARIANTS", "panels", "cosine", "load_mass",
           "plant_variant", "PAPER_AFSTA_RED", "PLAUSIBLE_K_S", "PLAUSIBLE_NOISE_NM", "PLAUSIBLE_CREEP", "MU_PAPER",
           "RULE_REFERENCE", "PlantReading", "plant_readings", "reading_sweep", "default_reading", "save_sweep",
           "sweep_figures", "committed_sweep_figures", "load_sweep_reproduction", "measure_sweep_tolerance",
           "load_sweep", "sweep_main", "reading_tables", "k1_hat_finding", "markdown_sweep", "pda_scene",
           "reaching_scene", "convergence_time", "first_zero_crossing", "step_metrics", "tracking_metrics",
           "reduction", "PAPER_SCENES", "PDACase", "CASE"]

SWEEP_FILE = Path(__file__).with_name("plant_readings.json")
SWEEP_COMMAND = "python -m smcgen.cases.pda plant-readings"
SWEEP_SUBSET = ("fn50", "fn100", "fn50_noise3nm")  # recomputed by the tests: the default, the 100 Hz stand-in, a noise reading

TS = 1e-4  # s, 10 kHz (Section 4.1), Dt = Ts
HORIZON = 4.0  # s, every controller scene (not from paper; the sponge scene lasts 4 s)
N_SUB = 4
STEP_MM = 0.1  # 100 um
BAND_UM = 1.0  # 1 % of the step
LOAD_CONST = 0.02  # kg
SPONGE_M0 = 0.0042  # kg
SPONGE_RATE = 1.865e-3  # kg/s (1.865 mL/s of water)
M_MODEL, ZETA_MODEL = 0.05, 0.15
FN_STANDIN = 100.0  # Hz, the earlier stand-in plant, run beside the default (not from paper): Mbar/(m/T_em) = 1.58
MBAR_MATCHED = round(PDA.nominal_inertia(), 4)  # V s^2/mm, m/T_em of the default plant to 4 decimals (not from paper)
REACH_TOL = 1e-3  # |s| band for the reaching-law convergence time (docs/equations.md#s001-reaching-criterion)

CONTROLLERS = ["pda_msta_fontsm", "pda_amsta_fontsm", "pda_asta_fontsm", "pda_afsta_fontsm"]
REACHING = ["pda_sta_reaching", "pda_msta1_reaching", "pda_msta2_reaching", "pda_fsta_reaching"]
LITERAL = ["pda_amsta_fontsm_literal", "pda_asta_fontsm_literal", "pda_afsta_fontsm_literal"]
# the reaching laws with the implicit (backward-Euler) step (docs/implicit.md); not from paper
REACHING_IMPLICIT = [k + "_implicit" for k in REACHING]

# Seed 001, copied (docs/equations.md#s001-reaching-criterion, docs/equations.md#s001-paper-results).
PAPER_REACH = {  # (s0 = 10, s0 = 200, increase %)
    "pda_sta_reaching": (0.7006, 5.3217, 659.59),
    "pda_msta1_reaching": (0.2961, 0.5068, 71.16),
    "pda_msta2_reaching": (0.3603, 4.5556, 1164.39),
    "pda_fsta_reaching": (0.2549, 0.3108, 21.93),
}
PAPER_TABLE2 = {  # Tr [s], RMSE [um]
    "pda_msta_fontsm": (2.0399, 0.7529),
    "pda_amsta_fontsm": (1.9628, 0.5734),
    "pda_asta_fontsm": (1.9558, 0.4435),
    "pda_afsta_fontsm": (1.8736, 0.3248),
}
PAPER_TABLE2_RED = {"pda_amsta_fontsm": (3.78, 23.84), "pda_asta_fontsm": (4.12, 41.09), "pda_afsta_fontsm": (8.15, 56.86)}
PAPER_T2_RED = {  # RMSE, AAE, MAX reductions vs MSTA-FONTSM, scene two (%)
    "pda_amsta_fontsm": (25.21, 25.30, 17.20),
    "pda_asta_fontsm": (37.18, 37.07, 36.72),
    "pda_afsta_fontsm": (54.03, 54.62, 49.33),
}
PAPER_T1_RED = {"pda_afsta_fontsm": (50.24, None, None)}  # abstract; the other cells are not in the text
PAPER_LOAD = {"load_const": (10.94, 10.02, 19.91), "load_sponge": (6.97, 4.74, 10.25)}  # AFSTA vs its scene three

# Fair comparison (`smcgen tune --comparison pda`, results committed in tuned/): the four FONTSM laws tuned
# alike -- CMA-ES, the paper's RMSE (over 0-4 s) averaged over scenes two and three, the same budget; the
# actuator limit is the laws' own saturation (-20 V, 150 V).  The step scene is not tuned on (its RMSE over
# the whole run is the 100 um start; the paper measures it from Tr on) and shows how the tuned gains carry over.
TUNING = TuningSetup(
    laws=tuple(CONTROLLERS), scenes=("cos_T2", "cos_T1"), cost="rmse", budget=200, seed=0,
    evaluate=("step", "cos_T2", "cos_T1"),
    note="Tuned on scenes two and three (cost: mean of the two RMSEs over 0-4 s), budget 200 admissible sets per law; "
         "the voltage is limited to [-20, 150] V inside every law; the step scene is a held-out check.")


def _factory(cls, name=None, title=None, **fixed):
    return law_factory(cls, TS, name, title, **fixed)


SOE_VARIANTS = (("_soe_inf", SOE(memory="infinite")), ("_soe_win", SOE(memory="window")))  # (scene suffix, operator)
SOE_SCENES = (("cos_T2", "Scene two (T = 2 s cosine)", 2.0), ("cos_T1", "Scene three (T = 1 s cosine)", 1.0))


def panels(path: Path, title: str, rows: list[dict], xlabel: str = "t [s]", sharex: bool = True) -> Path:
    """The case study's figure style: :func:`smcgen.plots.time_panels`, lower panels, 110 dpi."""
    return time_panels(path, title, rows, xlabel, sharex=sharex, panel_height=2.3, extra_height=0.6, dpi=110)


def cosine(t, period):
    """x_d = 0.05 - 0.05 cos(2 pi t / T) mm and its two derivatives."""
    w = 2.0 * math.pi / period
    return 0.05 - 0.05 * np.cos(w * t), 0.05 * w * np.sin(w * t), 0.05 * w * w * np.cos(w * t)


def load_mass(t, kind):
    """The load mass on the amplifier at times ``t`` for load ``kind`` (none, const, sponge ...)."""
    if kind == "none":
        return np.zeros_like(t)
    if kind == "const":
        return np.full_like(t, LOAD_CONST)
    if kind == "sponge":
        return SPONGE_M0 + SPONGE_RATE * np.clip(t, 0.0, 4.0)
    raise ValueError(kind)


def plant_variant(f_n: float, zeta: float = ZETA_MODEL, m: float = M_MODEL, static_um_per_V: float = 1.0) -> dict:
    """Plant parameters k, c, T_em for a resonance f_n [Hz] (same construction as :mod:`smcgen.models.pda`)."""
    k = m * (2.0 * math.pi * f_n) ** 2
    return {"m": m, "k": k, "c": 2.0 * zeta * math.sqrt(k * m), "T_em": k * static_um_per_V * 1e-6}


# --- the plant reading: a documented sweep -------------------------------------------------------------
# The paper gives no plant number but the PDA's mass, so the stand-in plant is a reading.  Its knobs:
# resonance f_n, static gain K_s (with f_n it sets the TDE ratio Mbar/(m/T_em) = Mbar K_s (2 pi f_n)^2:
# the Mbar mismatch), damping, measurement noise (pda_scene) and creep (PDACreep).  The rule that picks a
# default, fixed before the sweep was first run, is DEFAULT_RULE; ``reading_sweep`` measures,
# ``default_reading`` applies the rule.
PAPER_AFSTA_RED = {"step": 56.86, "cos_T2": 54.03, "cos_T1": 50.24}  # RMSE reductions vs MSTA-FONTSM, abstract
SWEEP_SCENES = (("step", "step", None), ("cos_T2", "cos", 2.0), ("cos_T1", "cos", 1.0))
PLAUSIBLE_K_S = 0.8  # um/V: the 100 um step at <= 125 V, inside the 150 V limit with the ~8 % hysteresis
PLAUSIBLE_NOISE_NM = 30.0  # laser sensor at 10 kHz; 10x below the paper's smallest RMSE (0.32 um)
PLAUSIBLE_CREEP = 0.05  # PEA creep: 1-2 % of the displacement per time decade; 4 s scenes
TIE_POINTS = 2.0
MU_PAPER = 0.00025  # mm/s, mu of AFSTA (Eq. 9) = Delta of ASTA (Eq. 20), Section 4.1
DEFAULT_RULE = (
    "Plausible reading: TDE ratio 0 < Mbar/(m/T_em) < 2 (the paper's TDE was stable with Mbar = 0.004); static gain "
    f"K_s >= {PLAUSIBLE_K_S} um/V; all four laws settle into the 1 um band in the step scene (the paper reports Tr for all "
    f"four); noise <= {PLAUSIBLE_NOISE_NM:g} nm rms; creep <= {100 * PLAUSIBLE_CREEP:g} %.  Score D = RMS over step, T = 2 s "
    "and T = 1 s cosines of (AFSTA's RMSE reduction vs MSTA - the paper's 56.86 / 54.03 / 50.24 %), RMSE of the measured "
    "error (what the paper's sensor records).  Default: the plausible reading of least D; readings within "
    f"{TIE_POINTS:g} points of it tie, and the tie goes to fewer added effects (noise, creep), then lower noise, then "
    "the reading closer to the stand-in model of the time (100 Hz, 1 um/V).  The rule was fixed before the sweep was first run.")
RULE_REFERENCE = (100.0, 1.0)  # Hz, um/V: the tie-break's reference reading (the stand-in when the rule was stated)


@dataclass(frozen=True)
class PlantReading:
    """One reading of the unpublished PDA plant (every value not from paper).

    Parameters
    ----------
    key : str
        Row label.
    f_n : float
        First resonance [Hz].
    K_s : float
        Static gain [um/V].
    zeta : float
        Damping ratio.
    noise_nm : float
        Measurement noise, standard deviation [nm] (:func:`pda_scene`).
    creep : float
        Creep fraction gamma_c of :class:`smcgen.models.pda.PDACreep` (0: the plant without creep).
    tau_c : float
        Creep time constant [s].
    seed : int
        Seed of the noise sequence.
    """

    key: str
    f_n: float = 100.0
    K_s: float = 1.0
    zeta: float = ZETA_MODEL
    noise_nm: float = 0.0
    creep: float = 0.0
    tau_c: float = 1.0
    seed: int = 1

    def plant(self):
        return PDACreep() if self.creep > 0.0 else PDA()

    def plant_params(self) -> dict:
        p = plant_variant(self.f_n, self.zeta, M_MODEL, self.K_s)
        if self.creep > 0.0:
            p.update(gamma_c=self.creep, tau_c=self.tau_c)
        return p

    def tde_ratio(self, Mbar: float = None) -> float:
        """Mbar / (m/T_em) = Mbar K_s (2 pi f_n)^2 (K_s in mm/V), the quantity of the TDE condition 0 < . < 2."""
        Mbar = CASE_MBAR if Mbar is None else Mbar
        return Mbar * self.K_s * 1e-3 * (2.0 * math.pi * self.f_n) ** 2

    def effects(self) -> int:
        return int(self.noise_nm > 0) + int(self.creep > 0)

    def a_priori_plausible(self) -> tuple[bool, str]:
        """The plausibility conditions that need no simulation (DEFAULT_RULE); returns (ok, reasons)."""
        why = []
        if not 0.0 < self.tde_ratio() < 2.0:
            why.append(f"TDE ratio {self.tde_ratio():.2f} outside (0, 2)")
        if self.K_s < PLAUSIBLE_K_S:
            why.append(f"K_s {self.K_s:g} < {PLAUSIBLE_K_S:g} um/V")
        if self.noise_nm > PLAUSIBLE_NOISE_NM:
            why.append(f"noise {self.noise_nm:g} > {PLAUSIBLE_NOISE_NM:g} nm")
        if self.creep > PLAUSIBLE_CREEP:
            why.append(f"creep {100 * self.creep:g} % > {100 * PLAUSIBLE_CREEP:g} %")
        return not why, "; ".join(why)

    def scene(self, kind, period):
        return pda_scene(kind, period, plant_params=self.plant_params(), plant=self.plant(), noise_nm=self.noise_nm, seed=self.seed)


def plant_readings() -> list[PlantReading]:
    """The documented sweep of plant readings (rows of :func:`reading_sweep`).

    Families (each varies one knob from a base; K_s = 1 um/V, zeta = 0.15 unless named):
    resonance 40-100 Hz; Mbar mismatch at a fixed resonance through K_s (so that a TDE ratio is met at
    two resonances: 0.79 at 50 Hz / 2 um/V, 70 Hz / 1 um/V (0.77), 100 Hz / 0.5 um/V); damping 0.05;
    measurement noise 3-100 nm; creep 3 % and 10 %; two combinations.
    """
    R = PlantReading
    rows = [R(f"fn{f:g}", f_n=f) for f in (40.0, 50.0, 60.0, 70.0, 85.0, 100.0)]
    rows += [R("fn50_Ks0.8", 50.0, 0.8), R("fn50_Ks1.5", 50.0, 1.5), R("fn50_Ks2", 50.0, 2.0),
             R("fn100_Ks0.8", 100.0, 0.8), R("fn100_Ks0.5", 100.0, 0.5), R("fn100_Ks0.25", 100.0, 0.25)]
    rows += [R("fn50_zeta0.05", 50.0, zeta=0.05), R("fn100_zeta0.05", 100.0, zeta=0.05)]
    rows += [R(f"fn{f:g}_noise{n:g}nm", f_n=f, noise_nm=n) for f in (50.0, 100.0) for n in (3.0, 10.0, 30.0)]
    rows += [R("fn50_noise100nm", 50.0, noise_nm=100.0)]
    rows += [R("fn50_creep3", 50.0, creep=0.03), R("fn100_creep3", 100.0, creep=0.03), R("fn50_creep10", 50.0, creep=0.10)]
    rows += [R("fn40_noise10nm_creep3", 40.0, noise_nm=10.0, creep=0.03), R("fn50_noise10nm_creep3", 50.0, noise_nm=10.0, creep=0.03)]
    return rows


def _reading_metrics(r, kind) -> dict:
    """RMSE of the measured and of the true error [um] (step: from Tr on), Tr, the fraction of |s| <= mu."""
    e_meas = r["e"] * 1000.0
    e_true = 1000.0 * (r["xd"] - r.x[:-1, 0])
    i = 0
    tr = float("nan")
    if kind == "step":
        tr = metrics.settling_time(r.t, e_meas, BAND_UM)
        if not math.isfinite(tr):
            return {"Tr": tr, "RMSE": float("nan"), "RMSE_true": float("nan"), "frac_s_mu": float(np.mean(np.abs(r["s"]) <= MU_PAPER))}
        i = int(np.searchsorted(r.t, tr - 0.5 * (r.t[1] - r.t[0])))
    out = {"Tr": tr, "RMSE": metrics.rmse(e_meas[i:]), "RMSE_true": metrics.rmse(e_true[i:]),
           "frac_s_mu": float(np.mean(np.abs(r["s"]) <= MU_PAPER))}
    if "k1_hat" in r.output_names:
        k1 = r["k1_hat"]
        out.update(k1_hat_end=float(k1[-1]), k1_hat_min=float(np.min(k1)), k1_hat_max=float(np.max(k1)),
                   k1_hat_frac_down=float(np.mean(np.diff(k1) < 0.0)))
    return out


def reading_sweep(readings=None, runner: str = "reference", case=None, workers: int = 1) -> list[dict]:
    """Run the four FONTSM laws on step, T = 2 s and T = 1 s cosines for every plant reading.

    Returns one dict per reading: the reading, its TDE ratio, per scene and law the metrics of
    :func:`_reading_metrics`, AFSTA's RMSE reductions vs MSTA-FONTSM, the score D of DEFAULT_RULE, the
    number of law pairs ordered as in the paper (MSTA > AMSTA > ASTA > AFSTA in RMSE) per scene and the
    plausibility verdict.  ``runner``: ``"reference"`` (CasADi) or ``"c"`` (generated C, identical results);
    ``workers``: readings run in parallel threads (compiled loops release the GIL).
    """
    case = CASE if case is None else case
    rds = plant_readings() if readings is None else list(readings)
    if workers > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            return [r for part in pool.map(lambda rd: reading_sweep([rd], runner, case), rds) for r in part]
    out = []
    for rd in rds:
        row = {"reading": rd, "ratio": rd.tde_ratio(), "m": {}}
        for sk, kind, per in SWEEP_SCENES:
            make = rd.scene(kind, per)
            for k in CONTROLLERS:
                cl = make(case.law(k))
                r = cl.run_reference() if runner == "reference" else run_c(cl)
                row["m"][(sk, k)] = _reading_metrics(r, kind) if not r.diverged() else {"Tr": float("nan"), "RMSE": float("nan"),
                                                                                        "RMSE_true": float("nan"), "frac_s_mu": float("nan")}
        red, order = {}, {}
        for sk, _, _ in SWEEP_SCENES:
            rm = [row["m"][(sk, k)]["RMSE"] for k in CONTROLLERS]
            red[sk] = reduction(rm[0], rm[3])
            order[sk] = sum(1 for a in range(4) for b in range(a + 1, 4) if rm[a] > rm[b])  # paper: MSTA > AMSTA > ASTA > AFSTA
        row["red"], row["order"] = red, order
        d = [red[sk] - PAPER_AFSTA_RED[sk] for sk in red]
        row["D"] = float(np.sqrt(np.mean(np.square(d)))) if all(math.isfinite(v) for v in d) else float("nan")
        ok, why = rd.a_priori_plausible()
        if not all(math.isfinite(row["m"][("step", k)]["Tr"]) for k in CONTROLLERS):
            ok, why = False, "; ".join(w for w in (why, "a law never settles into the 1 um band (step)") if w)
        row["plausible"], row["why"] = ok, why
        out.append(row)
    return out


def default_reading(rows: list[dict]) -> dict | None:
    """The row DEFAULT_RULE picks among ``rows`` of :func:`reading_sweep` (None if no row is plausible)."""
    cand = [r for r in rows if r["plausible"] and math.isfinite(r["D"])]
    if not cand:
        return None
    best = min(r["D"] for r in cand)
    tied = [r for r in cand if r["D"] <= best + TIE_POINTS]

    def key(r):
        rd = r["reading"]
        return (rd.effects(), rd.noise_nm, abs(math.log(rd.f_n / RULE_REFERENCE[0])) + abs(math.log(rd.K_s / RULE_REFERENCE[1])), r["D"])

    return min(tied, key=key)


def _serial(rows: list[dict]) -> list[dict]:
    return [{**{k: v for k, v in r.items() if k not in ("reading", "m")}, "reading": asdict(r["reading"]),
             "m": {f"{sk}|{k}": v for (sk, k), v in r["m"].items()}} for r in rows]


def save_sweep(rows: list[dict], path: Path = SWEEP_FILE) -> None:
    """Write rows of :func:`reading_sweep` as JSON (the committed result file ``plant_readings.json``), with the host."""
    write_json({"command": SWEEP_COMMAND, "computed_on": host_record(), "rows": _serial(rows)}, path)


def sweep_figures(perturb: int = 0, keys: tuple | list = SWEEP_SUBSET) -> dict:
    """The sweep rows of ``keys`` recomputed (generated C loops), as ``{key: row without its reading}``.

    Parameters
    ----------
    perturb : int
        Ulps by which each reading's resonance f_n is nudged (0: as committed), for
        :func:`smcgen.core.reproduce.measure`.
    keys : tuple or list of str
        Readings of :func:`plant_readings`.

    Returns
    -------
    dict
        The figures, as :func:`committed_sweep_figures` gives the stored ones.
    """
    by = {r.key: r for r in plant_readings()}
    rds = [PlantReading(**{**asdict(by[k]), "f_n": nudge(by[k].f_n, perturb)}) for k in keys]
    return {r["reading"]["key"]: {k: v for k, v in r.items() if k != "reading"} for r in _serial(reading_sweep(rds, runner="c", workers=2))}


def committed_sweep_figures(path: Path = SWEEP_FILE, keys: tuple = SWEEP_SUBSET) -> dict:
    """The stored figures of ``keys`` in the form of :func:`sweep_figures`."""
    rows = {r["reading"]["key"]: r for r in json.loads(Path(path).read_text())["rows"]}
    return {k: {n: v for n, v in rows[k].items() if n != "reading"} for k in keys}


def load_sweep_reproduction(path: Path = SWEEP_FILE) -> Reproduction:
    """The measured tolerances of the file's :data:`SWEEP_SUBSET` figures (key ``reproduction``)."""
    doc = json.loads(Path(path).read_text())
    if "reproduction" not in doc:
        raise KeyError(f"{path} records no measured tolerance; run `{SWEEP_COMMAND} --measure-tolerance`")
    return Reproduction.from_json(doc["reproduction"])


def measure_sweep_tolerance(path: Path = SWEEP_FILE, keys: tuple | None = None) -> Reproduction:
    """Measure the tolerance of the sweep's figures across code paths and record it in the file.

    Parameters
    ----------
    path : Path
        The result file; its rows are kept, ``reproduction`` is written (and ``computed_on`` if missing).
    keys : tuple of str, optional
        The readings measured (default every row: the README quotes each figure with its stable digits).

    Returns
    -------
    Reproduction
        The record.
    """
    doc = json.loads(Path(path).read_text())
    keys = tuple(r["reading"]["key"] for r in doc["rows"]) if keys is None else tuple(keys)
    return record_in_file(path, "smcgen.cases.pda.study:sweep_figures", {"keys": list(keys)},
                          committed_sweep_figures(path, keys), "the resonance f_n")


def load_sweep(path: Path = SWEEP_FILE) -> list[dict]:
    """Rows of :func:`reading_sweep` from the committed result file (reproduce: ``python -m smcgen.cases.pda plant-readings``)."""
    rows = json.loads(Path(path).read_text())["rows"]
    return [{**r, "reading": PlantReading(**r["reading"]), "m": {tuple(k.split("|")): v for k, v in r["m"].items()}} for r in rows]


def sweep_main(argv=None) -> int:
    """``python -m smcgen.cases.pda plant-readings [--out FILE] [--workers N]``: run the sweep, write the result file."""
    ap = argparse.ArgumentParser(prog=SWEEP_COMMAND, description="Run the seed-001 plant-reading sweep (generated C loops).")
    ap.add_argument("--out", type=Path, default=SWEEP_FILE, help=f"result file (default {SWEEP_FILE})")
    ap.add_argument("--workers", type=int, default=2, help="parallel readings (default 2)")
    ap.add_argument("--measure-tolerance", action="store_true",
                    help="keep the rows; measure the tolerance of the recomputed subset on every libm code path and record it")
    args = ap.parse_args(argv)
    if args.measure_tolerance:
        rec = measure_sweep_tolerance(args.out)
        print(f"largest relative deviation {max(rec.max_deviation.values()):.3g} over {len(rec.variants)} variants -> {args.out}")
        return 0
    rows = reading_sweep(runner="c", workers=args.workers)
    save_sweep(rows, args.out)
    print(f"rows written; record their tolerances with `{SWEEP_COMMAND} --measure-tolerance`")
    print(markdown_sweep(rows))
    return 0


def reading_tables(rows: list[dict]) -> list[Table]:
    """The sweep as two tables: RMSE per law and scene; AFSTA's reductions vs the paper, D, ordering, |s| <= mu, k1_hat."""
    ta = Table("pda_plant_readings_rmse", "Plant readings: RMSE of the measured error [um] of the four laws (step from Tr on; cosines 0-4 s)",
               ["reading", "f_n [Hz]", "K_s [um/V]", "zeta", "noise [nm]", "creep [%]", "Mbar/(m/T_em)"]
               + [f"{sk} {lab}" for sk, _, _ in SWEEP_SCENES for lab in ("MSTA", "AMSTA", "ASTA", "AFSTA")])
    tb = Table("pda_plant_readings", "Plant readings: AFSTA-FONTSM RMSE reduction vs MSTA-FONTSM against the paper, and the default rule",
               ["reading", "Mbar/(m/T_em)", "red. step [%]", "red. T=2 s [%]", "red. T=1 s [%]", "D [points]",
                "pairs in paper order step/T2/T1 (of 6)", "AFSTA |s|<=mu step/T2/T1 [%]", "AFSTA k1_hat at 4 s step/T2/T1",
                "AFSTA true-error RMSE T=1 s [um]", "plausible", "why not"])
    pick = default_reading(rows)
    for r in rows:
        rd = r["reading"]
        ta.rows.append([rd.key, rd.f_n, rd.K_s, rd.zeta, rd.noise_nm, 100 * rd.creep, r["ratio"]]
                       + [r["m"][(sk, k)]["RMSE"] for sk, _, _ in SWEEP_SCENES for k in CONTROLLERS])
        tb.rows.append([rd.key + (" (default)" if r is pick else ""), r["ratio"], r["red"]["step"], r["red"]["cos_T2"], r["red"]["cos_T1"], r["D"],
                        "/".join(str(r["order"][sk]) for sk, _, _ in SWEEP_SCENES),
                        "/".join(f"{100 * r['m'][(sk, 'pda_afsta_fontsm')]['frac_s_mu']:.1f}" for sk, _, _ in SWEEP_SCENES),
                        "/".join(f"{r['m'][(sk, 'pda_afsta_fontsm')].get('k1_hat_end', float('nan')):.1f}" for sk, _, _ in SWEEP_SCENES),
                        r["m"][("cos_T1", "pda_afsta_fontsm")]["RMSE_true"], r["plausible"], r["why"] or "-"])
    ta.notes.append("Every reading is not from paper. K_s = static gain; the TDE ratio Mbar/(m/T_em) = Mbar K_s (2 pi f_n)^2 with "
                    "Mbar = 0.004. Noise: i.i.d. normal, seeded, added to the measured displacement (the laws' input x); the RMSE "
                    "is of the measured error, as the paper's sensor records it. Creep: smcgen.models.pda.PDACreep (tau_c = 1 s).")
    tb.notes.append("Paper: AFSTA's RMSE reductions vs MSTA-FONTSM 56.86 / 54.03 / 50.24 % (step / T = 2 s / T = 1 s, hardware). "
                    "Paper order of RMSE: MSTA > AMSTA > ASTA > AFSTA (6 of 6 pairs). |s| <= mu: share of samples where the "
                    "adaptation of k1_hat (Eq. 9) may decrease. " + DEFAULT_RULE)
    tb.notes.append(k1_hat_finding(rows))
    tb.notes.append(f"Committed result file cases/pda/{SWEEP_FILE.name}; reproduce with `{SWEEP_COMMAND}` "
                    "(generated C loops; about 2 minutes on 2 cores).")
    return [ta, tb]


def k1_hat_finding(rows: list[dict]) -> str:
    """What AFSTA's k1_hat (Eq. 9) does over the sweep, in one sentence with the figures of ``rows``."""
    m = [r["m"][(sk, "pda_afsta_fontsm")] for r in rows for sk, _, _ in SWEEP_SCENES if "k1_hat_end" in r["m"][(sk, "pda_afsta_fontsm")]]
    if not m:
        return ""
    k_m = AFSTAFONTSM(TS).resolve()["k_m"]
    gap = max(v["k1_hat_max"] - v["k1_hat_end"] for v in m)
    return (f"k1_hat only grows, net: in every reading and scene it starts at k_m = {k_m:g}, never falls below it "
            f"(minimum over the runs {min(v['k1_hat_min'] for v in m):.4g}) and ends the 4 s at {min(v['k1_hat_end'] for v in m):.4g}-"
            f"{max(v['k1_hat_end'] for v in m):.4g}, at most {gap:.2g} below its own running maximum. The samples with "
            f"|s| <= mu (up to {100 * max(v['frac_s_mu'] for v in m):.0f} % of a run) lower it by one Euler step "
            "eta1 Ts/sqrt 2 = 2.1e-3 each, the others raise it by the same step: Eq. (9) brings it back toward k_m only if "
            "|s| <= mu holds on most samples, which no reading reaches.")


def markdown_sweep(rows: list[dict], rec: Reproduction | None = None) -> str:
    """The README's sweep table: per reading the RMSE of the four laws on the T = 1 s cosine and AFSTA's reductions,
    D, |s| <= mu and k1_hat (columns of :func:`reading_tables`).

    Each figure is quoted with the digits that every measured code path and nudge leaves unchanged (``rec``,
    default the file's own record; :meth:`smcgen.core.reproduce.Reproduction.digits`).
    """
    if rec is None:
        try:
            rec = load_sweep_reproduction()
        except KeyError:
            rec = Reproduction({}, {}, [], {}, "not measured")

    def q(v, path, digits):
        return fmt(v, rec.digits(path, digits))

    def q1(v, path):  # one decimal at most, fewer digits where they are not stable
        fixed = f"{v:.1f}"
        return fixed if not math.isfinite(v) or v == 0 else fmt(round(v, 1), min(rec.digits(path, 4), max(1, len(fixed.replace(".", "").lstrip("0")))))

    af = "pda_afsta_fontsm"
    t = Table("pda_plant_readings_readme", "", ["reading", "Mbar/(m/T_em)", "RMSE T=1 s MSTA / AMSTA / ASTA / AFSTA [um]",
                                                 "AFSTA red. step / T=2 s / T=1 s [%] (paper 56.86 / 54.03 / 50.24)", "D",
                                                 "AFSTA |s|<=mu step/T2/T1 [%]", "AFSTA k1_hat at 4 s step/T2/T1", "plausible"])
    pick = default_reading(rows)
    for r in rows:
        key = r["reading"].key
        t.rows.append([key + (" (default)" if r is pick else ""), q(r["ratio"], f"{key}.ratio", 4),
                       " / ".join(q(r["m"][("cos_T1", k)]["RMSE"], f"{key}.m.cos_T1|{k}.RMSE", 3) for k in CONTROLLERS),
                       " / ".join(q(r["red"][sk], f"{key}.red.{sk}", 3) for sk, _, _ in SWEEP_SCENES), q(r["D"], f"{key}.D", 4),
                       "/".join(q1(100 * r["m"][(sk, af)]["frac_s_mu"], f"{key}.m.{sk}|{af}.frac_s_mu") for sk, _, _ in SWEEP_SCENES),
                       "/".join(q1(r["m"][(sk, af)].get("k1_hat_end", float("nan")), f"{key}.m.{sk}|{af}.k1_hat_end")
                                for sk, _, _ in SWEEP_SCENES),
                       r["plausible"]])
    return "\n".join(t.markdown().splitlines()[2:]) + "\n"


def pda_scene(kind: str, period: float | None = None, load: str = "none", horizon: float = HORIZON,
              plant_params: dict | None = None, plant=None, noise_nm: float = 0.0, seed: int = 1):
    """``make(law) -> ClosedLoop`` for a PDA scene.

    Parameters
    ----------
    kind, period, load, horizon
        The scene: ``"step"`` or ``"cos"`` with its period [s], the load kind, the length [s].
    plant_params : dict, optional
        Overrides of the plant's parameter defaults.
    plant : smcgen.core.Plant, optional
        The plant (default :class:`smcgen.models.pda.PDA`; :class:`~smcgen.models.pda.PDACreep` for creep).
    noise_nm : float
        Standard deviation [nm] of the measurement noise: ``x_meas,k = x(t_k) + n_k``, ``n_k`` i.i.d.
        normal, drawn from ``numpy.random.default_rng(seed)``; ``x_meas`` is the law's input ``x``
        (so it enters e, the backward difference e' and the TDE's second difference), the plant is not
        affected.  The same sequence for every law of a scene.
    seed : int
        Seed of the noise sequence.
    """
    if not (math.isfinite(noise_nm) and noise_nm >= 0.0):
        raise ValueError(f"pda_scene: noise_nm = {noise_nm!r} violates noise_nm >= 0, finite (measurement noise [nm])")

    def make(law):
        N = int(round(horizon / law.Ts))
        t = law.Ts * np.arange(N)
        if kind == "step":
            xd, xdd, xddd = np.full(N, STEP_MM), np.zeros(N), np.zeros(N)
        else:
            xd, xdd, xddd = cosine(t, period)
        dist = np.column_stack([load_mass(t, load), np.zeros(N)])
        noise = None
        if noise_nm > 0.0:
            noise = (1e-6 * noise_nm * np.random.default_rng(seed).standard_normal(N))[:, None]  # nm -> mm
        return ClosedLoop(law, plant if plant is not None else PDA(), N, {"xd": xd, "xd_dot": xdd, "xd_ddot": xddd},
                          dist=dist, n_sub=N_SUB, plant_params=plant_params, y_noise=noise)

    return make


def reaching_scene(s0: float, horizon: float):
    """The closed loop of the reaching-law comparison: the sliding variable from ``s0`` under a 3 sin(t)
    disturbance, over ``horizon``.
    """
    def make(law):
        N = int(round(horizon / law.Ts))
        t = law.Ts * np.arange(N)
        return ClosedLoop(law, SlidingVariable(), N, {"s_ref": np.zeros(N)}, dist=(3.0 * np.sin(t))[:, None], x0=[s0], n_sub=1)

    return make


def convergence_time(r, tol: float = REACH_TOL) -> float:
    """First time after which |s| <= tol for the rest of the run (docs/equations.md#s001-reaching-criterion)."""
    return metrics.settling_time(r.t, r["s"], tol)


def first_zero_crossing(r) -> float:
    """The first time ``s`` changes sign in run ``r`` (NaN when it never does)."""
    s = r["s"]
    idx = np.flatnonzero(np.sign(s) != np.sign(s[0]))
    return float(r.t[idx[0]]) if idx.size else float("nan")


def step_metrics(r) -> dict:
    """Tr: time after which |e| stays within the 1 % band (1 um); RMSE over the samples from Tr on."""
    e = r["e"] * 1000.0
    tr = metrics.settling_time(r.t, e, BAND_UM)
    if not math.isfinite(tr):
        return {"Tr": tr, "RMSE": float("nan"), "Tr_10_90": metrics.rise_time(r.t, r["x"], STEP_MM)}
    i = int(np.searchsorted(r.t, tr - 0.5 * (r.t[1] - r.t[0])))
    return {"Tr": tr, "RMSE": metrics.rmse(e[i:]), "Tr_10_90": metrics.rise_time(r.t, r["x"], STEP_MM)}


def tracking_metrics(r) -> dict:
    """RMSE, AAE, MAX of e in um over the whole run."""
    e = r["e"] * 1000.0
    return {"RMSE": metrics.rmse(e), "AAE": metrics.aae(e), "MAX": metrics.max_abs(e)}


CASE_MBAR = 0.004


def _diverged(r) -> bool:
    """Whether run ``r`` diverged (a per-run summary: :func:`smcgen.pipeline.runstore.summarize`)."""
    return bool(r.diverged())


def _tde_row(r, Mbar: float) -> list | None:
    """The TDE-error table's cells of run ``r`` (after the scene): rms and max of xi and dxi/dt, median |s|, the
    fraction of samples with |s| <= mu, k1_hat at the end; None when the run diverged."""
    if r.diverged():
        return None
    xi = tde_error(r, Mbar)
    dxi = np.diff(xi) / (r.t[1] - r.t[0])
    return [float(np.sqrt(np.mean(xi**2))), float(np.max(np.abs(xi))), float(np.sqrt(np.mean(dxi**2))),
            float(np.max(np.abs(dxi))), float(np.median(np.abs(r["s"]))), float(np.mean(np.abs(r["s"]) <= 0.00025)),
            float(r["k1_hat"][-1])]


def reduction(base, v):
    """How much smaller ``v`` is than ``base``, in percent (NaN when ``base`` is 0 or either is not finite)."""
    return 100.0 * (base - v) / base if base and math.isfinite(base) and math.isfinite(v) else float("nan")


PAPER_SCENES = [  # key, title, kind, period, load
    ("step", "Scene one: 100 um step", "step", None, "none"),
    ("cos_T2", "Scene two: 50 - 50 cos(pi t) um (T = 2 s)", "cos", 2.0, "none"),
    ("cos_T1", "Scene three: 50 - 50 cos(2 pi t) um (T = 1 s)", "cos", 1.0, "none"),
    ("load_const", "Scene four (a): T = 1 s cosine, constant 0.02 kg load", "cos", 1.0, "const"),
    ("load_sponge", "Scene four (b): T = 1 s cosine, sponge 0.0042 kg + water 1.865 mL/s", "cos", 1.0, "sponge"),
]


class PDACase(CaseStudy):
    """The PDA case study: its laws, scenes, tables beside the paper's and plots."""

    key = "pda"
    order = 1  # seed 001
    title = "Piezoelectric displacement amplifier (seed 001)"
    tuning_cost = "rmse"  # Table 2 and the scene reductions are RMSE (with AAE, MAX)
    tuned_dir = Path(__file__).resolve().parent / "tuned"
    benchmark = BENCHMARK  # the paper's figures and the goals of smcgen bench (bench.py)
    paper = ("Song et al., Time-delay control scheme with adaptive fixed-time convergent super-twisting "
             "fractional-order nonsingular terminal sliding mode for piezoelectric displacement amplifier")

    def plants(self):
        return [PDA(), SlidingVariable()]

    def law_entries(self):
        return [
            LawEntry("pda_afsta_fontsm", "AFSTA-FONTSM", _factory(AFSTAFONTSM), proposed=True),
            LawEntry("pda_msta_fontsm", "MSTA-FONTSM", _factory(MSTAFONTSM)),
            LawEntry("pda_amsta_fontsm", "AMSTA-FONTSM", _factory(AMSTAFONTSM)),
            LawEntry("pda_asta_fontsm", "ASTA-FONTSM", _factory(ASTAFONTSM)),
            LawEntry("pda_sta_reaching", "STA", _factory(STAReaching)),
            LawEntry("pda_msta1_reaching", "MSTA1", _factory(MSTA1Reaching)),
            LawEntry("pda_msta2_reaching", "MSTA2", _factory(MSTA2Reaching)),
            LawEntry("pda_fsta_reaching", "FSTA", _factory(FSTAReaching)),
            LawEntry("pda_afsta_fontsm_literal", "AFSTA-FONTSM (literal Eq. 15: k3_hat/2 outside the integral)",
                     _factory(AFSTAFONTSM, "pda_afsta_fontsm_literal", "AFSTA-FONTSM (literal)", k3_placement="outside"),
                     generate=False),
            LawEntry("pda_amsta_fontsm_literal", "AMSTA-FONTSM (literal Eq. 17: rho_hat sign(s), no k2 s)",
                     _factory(AMSTAFONTSM, "pda_amsta_fontsm_literal", "AMSTA-FONTSM (literal)", variant="literal"),
                     generate=False),
            LawEntry("pda_asta_fontsm_literal", "ASTA-FONTSM (literal Eq. 19: k2_hat sign(s))",
                     _factory(ASTAFONTSM, "pda_asta_fontsm_literal", "ASTA-FONTSM (literal)", variant="literal"),
                     generate=False),
            LawEntry("pda_afsta_fontsm_implicit", "AFSTA-FONTSM (implicit FSTA step)",
                     _factory(AFSTAFONTSM, "pda_afsta_fontsm_implicit", "AFSTA-FONTSM (implicit)", discretisation="implicit"),
                     generate=False),
            *[LawEntry(k + "_implicit", f"{lab} (implicit, backward Euler)",
                       _factory(cls, k + "_implicit", f"{lab} reaching law (implicit)", discretisation="implicit"), generate=False)
              for k, lab, cls in zip(REACHING, ("STA", "MSTA1", "MSTA2", "FSTA"),
                                     (STAReaching, MSTA1Reaching, MSTA2Reaching, FSTAReaching))],
        ]

    def tuning_setup(self):
        return TUNING

    def scenarios(self):
        base = self._scenarios()
        return base + self.tuned_copies(base)

    def _scenarios(self):
        return [
            *[Scenario(key, title, CONTROLLERS, pda_scene(kind, per, load)) for key, title, kind, per, load in PAPER_SCENES],
            Scenario("cos_T1_variants", "Scene three, literal readings of Eqs. (15), (17), (19)", LITERAL, pda_scene("cos", 1.0)),
            Scenario("cos_T1_lpf", "Scene three with a 1 kHz low-pass filter on x''(t - Dt)", CONTROLLERS, pda_scene("cos", 1.0),
                     law_options={k: {"lpf_hz": 1000.0} for k in CONTROLLERS}),
            Scenario("cos_T1_Mbar_matched", f"Scene three with Mbar = {MBAR_MATCHED:g} ~ m/T_em of the model (not from paper)", CONTROLLERS,
                     pda_scene("cos", 1.0), law_params={k: {"Mbar": MBAR_MATCHED} for k in CONTROLLERS}),
            *[Scenario(f"{key}_fn100", f"{title}; 100 Hz stand-in plant (earlier default, not from paper)", CONTROLLERS,
                       pda_scene(kind, per, load, plant_params=plant_variant(FN_STANDIN)))
              for key, title, kind, per, load in PAPER_SCENES],
            # AFSTA-FONTSM's four operators by the SOE-GL operator instead of GL (not from paper; tables only, no plots)
            *[Scenario(f"{sc}{sfx}", f"{title}, AFSTA-FONTSM's operators by the SOE-GL operator ({spec.memory} memory)",
                       ["pda_afsta_fontsm"], pda_scene("cos", per), law_options={"pda_afsta_fontsm": {"fractional": spec}},
                       verify=False)
              for sc, title, per in SOE_SCENES for sfx, spec in SOE_VARIANTS],
            Scenario("reach_s0_10", "Section 3, scene one: s(0) = 10, xi = 3 sin t", REACHING, reaching_scene(10.0, 2.0)),
            Scenario("reach_s0_200", "Section 3, scene two: s(0) = 200, xi = 3 sin t", REACHING, reaching_scene(200.0, 10.0)),
            # the proposed law with the implicit FSTA step on the paper's scenes (not from paper, docs/implicit.md)
            *[Scenario(f"{key}_implicit", f"{title}, AFSTA-FONTSM with the implicit FSTA step (not from paper)",
                       ["pda_afsta_fontsm_implicit"], pda_scene(kind, per, load)) for key, title, kind, per, load in PAPER_SCENES],
            # ... and on the explicit law's other scenes: the low-pass filter, the matched Mbar, the 100 Hz stand-in plant
            Scenario("cos_T1_lpf_implicit", "Scene three with the 1 kHz low-pass filter, AFSTA-FONTSM with the implicit FSTA step "
                     "(not from paper)", ["pda_afsta_fontsm_implicit"], pda_scene("cos", 1.0),
                     law_options={"pda_afsta_fontsm_implicit": {"lpf_hz": 1000.0}}),
            Scenario("cos_T1_Mbar_matched_implicit", f"Scene three with Mbar = {MBAR_MATCHED:g}, AFSTA-FONTSM with the implicit FSTA "
                     "step (not from paper)", ["pda_afsta_fontsm_implicit"], pda_scene("cos", 1.0),
                     law_params={"pda_afsta_fontsm_implicit": {"Mbar": MBAR_MATCHED}}),
            *[Scenario(f"{key}_fn100_implicit", f"{title}; 100 Hz stand-in plant, AFSTA-FONTSM with the implicit FSTA step "
                       "(not from paper)", ["pda_afsta_fontsm_implicit"],
                       pda_scene(kind, per, load, plant_params=plant_variant(FN_STANDIN)))
              for key, title, kind, per, load in PAPER_SCENES],
            Scenario("reach_s0_10_implicit", "Section 3, scene one, implicit reaching steps (not from paper)", REACHING_IMPLICIT,
                     reaching_scene(10.0, 2.0)),
            Scenario("reach_s0_200_implicit", "Section 3, scene two, implicit reaching steps (not from paper)", REACHING_IMPLICIT,
                     reaching_scene(200.0, 10.0)),
        ]

    # --- results --------------------------------------------------------------------------------
    extra_laws = tuple(REACHING)  # the laws the extra studies (the reaching-law study) read: smcgen run keys them by these

    def _labels(self):
        return {e.key: e.label for e in self.law_entries()}

    def reaching_table(self, runs) -> Table:
        labels = self._labels()
        tab = Table("pda_reaching", "Section 3: reaching-law convergence times (simulated here vs paper)",
                    ["law", "T s0=10 [s]", "paper", "diff [%]", "T s0=200 [s]", "paper", "diff [%]",
                     "first zero crossing s0=200 [s]", "increase [%]", "paper increase [%]"])
        for k in REACHING:
            a, b = ("reach_s0_10", k), ("reach_s0_200", k)
            if a not in runs or b not in runs:
                continue
            t10, t200 = summarize(runs, a, convergence_time), summarize(runs, b, convergence_time)
            p10, p200, pinc = PAPER_REACH[k]
            tab.rows.append([labels[k], t10, p10, 100 * (t10 - p10) / p10, t200, p200, 100 * (t200 - p200) / p200,
                             summarize(runs, b, first_zero_crossing), 100 * (t200 - t10) / t10, pinc])
        tab.notes.append(
            "Criterion: convergence time = first time after which |s| <= 1e-3 for the rest of the run. Disturbance xi = 3 sin t "
            "added to ds/dt (the same as phi = 3 cos t in domega/dt with omega(0) = 0). Forward Euler at 0.1 ms (RK4 of "
            "ds/dt = u + xi with u, xi held over the sample is exact Euler). Gains: FSTA k1 = k2 = k3 = 10, p = 1.5; the omega "
            "sign gain is 5 (= k3/2 of FSTA) in all four laws, MSTA k2 = 10, MSTA2 k4 = 1 (docs/equations.md#s001-reaching-gains).")
        tab.notes.append(
            "MSTA1 at s0 = 200 settles at 0.615 s; the paper's 0.5068 s matches the first zero crossing of s instead "
            "(the paper's times were probably read off its Fig. 3/4).")
        return tab

    def _paper_scene_tables(self, runs, sfx: str, plant_label: str, ratio_note: str) -> list[Table]:
        """Table 2, scenes two to four and the load increase for one plant (scene keys with suffix ``sfx``)."""
        labels = self._labels()
        tabs = []
        t2 = Table(f"pda_table2_step{sfx}", f"Scene one (100 um step), Table 2, {plant_label}: measured here vs paper (hardware)",
                   ["law", "Tr [s]", "RMSE in 1 % band [um]", "Tr 10-90 % [s]", "Tr red. vs MSTA [%]", "RMSE red. vs MSTA [%]",
                    "paper Tr [s]", "paper RMSE [um]", "paper Tr red. [%]", "paper RMSE red. [%]"])
        key = "step" + sfx
        base = summarize(runs, (key, "pda_msta_fontsm"), step_metrics)
        for k in CONTROLLERS:
            if (key, k) not in runs:
                continue
            m = summarize(runs, (key, k), step_metrics)
            pr = PAPER_TABLE2_RED.get(k, (None, None))
            t2.rows.append([labels[k], m["Tr"], m["RMSE"], m["Tr_10_90"],
                            reduction(base["Tr"], m["Tr"]) if base and k != "pda_msta_fontsm" else None,
                            reduction(base["RMSE"], m["RMSE"]) if base and k != "pda_msta_fontsm" else None,
                            *PAPER_TABLE2[k], *pr])
        t2.notes.append("Tr = time after which |e| stays within the 1 % band (1 um); RMSE over the samples from Tr to 4 s "
                        "(docs/equations.md#s001-step-metrics reading of 'within a 1 % errors range'). " + ratio_note)
        if t2.rows:
            tabs.append(t2)
        for sc, title, paper in (("cos_T2", "Scene two (T = 2 s cosine)", PAPER_T2_RED),
                                 ("cos_T1", "Scene three (T = 1 s cosine)", PAPER_T1_RED),
                                 ("cos_T1_lpf", "Scene three with the 1 kHz low-pass filter (not in the paper)", {}),
                                 ("cos_T1_Mbar_matched", f"Scene three with Mbar = {MBAR_MATCHED:g} for all laws (not from paper)", {}),
                                 ("load_const", "Scene four (a): constant 0.02 kg load", {}),
                                 ("load_sponge", "Scene four (b): sponge with water", {})):
            key = sc + sfx
            if not any((key, k) in runs for k in CONTROLLERS):
                continue
            tab = Table(f"pda_{key}", f"{title}, {plant_label}: RMSE, AAE, MAX over 0-4 s (measured here vs paper)",
                        ["law", "RMSE [um]", "AAE [um]", "MAX [um]", "RMSE red. [%]", "AAE red. [%]", "MAX red. [%]",
                         "paper RMSE red. [%]", "paper AAE red. [%]", "paper MAX red. [%]"])
            base = summarize(runs, (key, "pda_msta_fontsm"), tracking_metrics)
            for k in CONTROLLERS:
                if (key, k) not in runs:
                    continue
                m = summarize(runs, (key, k), tracking_metrics)
                red = [reduction(base[q], m[q]) if base and k != "pda_msta_fontsm" else None for q in ("RMSE", "AAE", "MAX")]
                tab.rows.append([labels[k], m["RMSE"], m["AAE"], m["MAX"], *red, *paper.get(k, (None, None, None))])
            tab.notes.append("Reductions are 100 (MSTA - law) / MSTA. Paper values are hardware measurements (Figs. 9-11); "
                             "cells the paper's text does not give are '-'.")
            if sc == "cos_T1_lpf":
                tab.notes.append("The filter adds phase lag inside the TDE loop. |s| never falls below mu, so k1_hat of AFSTA-FONTSM "
                                 "keeps growing at eta1/sqrt 2 (Eq. 9); with the filter the loop turns oscillatory once k1_hat "
                                 "is large (the voltage then sits at its limits part of the time). No noise is simulated, so the "
                                 "filter's benefit does not show here.")
            tabs.append(tab)
        if ("cos_T1" + sfx, "pda_afsta_fontsm") in runs:
            ref = summarize(runs, ("cos_T1" + sfx, "pda_afsta_fontsm"), tracking_metrics)
            tl = Table(f"pda_load_increase{sfx}", f"Scene four, {plant_label}: AFSTA-FONTSM under load vs its own scene three (increase, %)",
                       ["scene", "RMSE incr. [%]", "AAE incr. [%]", "MAX incr. [%]", "paper RMSE [%]", "paper AAE [%]", "paper MAX [%]"])
            for sc in ("load_const", "load_sponge"):
                if (sc + sfx, "pda_afsta_fontsm") not in runs:
                    continue
                m = summarize(runs, (sc + sfx, "pda_afsta_fontsm"), tracking_metrics)
                tl.rows.append([sc, *[100 * (m[q] - ref[q]) / ref[q] for q in ("RMSE", "AAE", "MAX")], *PAPER_LOAD[sc]])
            tl.notes.append("The load is added to the moving mass only (horizontal axis assumed). " + ratio_note)
            tabs.append(tl)
        return tabs

    def soe_table(self, runs) -> Table:
        """AFSTA-FONTSM with the paper's GL operators (L = 200) and with the SOE-GL operator, scenes two and
        three: the paper's RMSE and its difference from GL."""
        key = "pda_afsta_fontsm"
        tab = Table("pda_soe", "AFSTA-FONTSM, default plant: fractional operators by GL (paper, L = 200) vs the SOE-GL operator",
                    ["scene", "operator", "memory", "RMSE [um]", "RMSE - RMSE(GL) [um]", "relative [%]", "MAX [um]"])
        for sc, title, _ in SOE_SCENES:
            if (sc, key) not in runs:
                continue
            mb = summarize(runs, (sc, key), tracking_metrics)
            tab.rows.append([title, "GL (paper)", "window L = 200", mb["RMSE"], 0.0, 0.0, mb["MAX"]])
            for sfx, spec in SOE_VARIANTS:
                if (sc + sfx, key) not in runs:
                    continue
                if summarize(runs, (sc + sfx, key), _diverged):
                    tab.rows.append([title, f"SOE (J0 = {spec.J0}, tol = {spec.tol:g})", spec.memory, "diverged", "-", "-", "-"])
                    continue
                m = summarize(runs, (sc + sfx, key), tracking_metrics)
                tab.rows.append([title, f"SOE (J0 = {spec.J0}, tol = {spec.tol:g})",
                                 "window L = 200" if spec.memory == "window" else "infinite", m["RMSE"], m["RMSE"] - mb["RMSE"],
                                 100.0 * (m["RMSE"] - mb["RMSE"]) / mb["RMSE"], m["MAX"]])
        tab.notes.append("The case study keeps the paper's GL operators; SOE rows are the same law and scene with option "
                         "fractional = SOE(...) (laws/blocks/soe.py). RMSE over 0-4 s as in the scene tables. Not from paper.")
        return tab

    def tables(self, runs):
        labels = self._labels()
        d0, d1 = PDA.nominal_inertia(), PDA.nominal_inertia(m_load=LOAD_CONST)
        s0 = plant_variant(FN_STANDIN)
        s1 = PDA.nominal_inertia(s0), PDA.nominal_inertia(s0, m_load=LOAD_CONST)
        tabs = self._paper_scene_tables(
            runs, "", f"default plant f_n = {F_N:g} Hz",
            f"Default plant of docs/equations.md#s001-plant-values (the reading DEFAULT_RULE picks from the plant sweep): "
            f"Mbar/(m/T_em) = {CASE_MBAR / d0:.2f} without load, {CASE_MBAR / d1:.2f} with {LOAD_CONST:g} kg (further from 1: "
            "the TDE degrades, as a load degrades the paper's hardware).")
        tabs += self._paper_scene_tables(
            runs, "_fn100", f"{FN_STANDIN:g} Hz stand-in (earlier default, not from paper)",
            f"Stand-in plant f_n = {FN_STANDIN:g} Hz (same mass, damping ratio and static gain): Mbar/(m/T_em) = {CASE_MBAR / s1[0]:.2f} "
            f"without load, {CASE_MBAR / s1[1]:.2f} with {LOAD_CONST:g} kg (closer to 1: the TDE improves).")
        tabs.append(self.soe_table(runs))
        te = Table("pda_tde_error", "TDE error xi = (H - H_hat)/Mbar seen by AFSTA-FONTSM vs the assumption L of the stability checks",
                   ["scene", "rms xi [mm/s^2]", "max |xi| [mm/s^2]", "rms dxi/dt [mm/s^3]", "max |dxi/dt| [mm/s^3]",
                    "median |s| [mm/s]", "fraction |s| <= mu", "k1_hat at end"])
        for sc in [k for k, *_ in PAPER_SCENES] + [k + "_fn100" for k, *_ in PAPER_SCENES]:
            row = summarize(runs, (sc, "pda_afsta_fontsm"), _tde_row, CASE_MBAR)
            if row is not None:
                te.rows.append([sc, *row])
        te.notes.append("xi_k = (H_k - H_hat_k)/Mbar with H_k = u_k - Mbar (v_(k+1) - v_k)/Ts (mean plant acceleration over the sample), "
                        "from 10 ms on. The proof needs |dxi/dt| <= L; `smcgen inspect pda_afsta_fontsm` assumes L = 0.5 mm/s^3 and "
                        "finds mu_min(Q) >= 2 eps only for L <= 0.57 mm/s^3 with k_m = 190: the sampled TDE error alternates from "
                        "sample to sample and violates that by orders of magnitude, |s| stays above mu and k1_hat ramps up at eta1/sqrt 2.")
        if te.rows:
            tabs.append(te)
        tt = self.tuned_table(runs)
        if tt.rows:
            tabs.append(tt)
        tabs.append(trajectory_check(self, runs, [k for k, *_ in PAPER_SCENES]))
        if any(("cos_T1_variants", k) in runs for k in LITERAL):
            tv = Table("pda_variants", "Scene three: default reconstruction vs literal printed equations",
                       ["law", "RMSE [um]", "AAE [um]", "MAX [um]"])
            for k in CONTROLLERS[1:]:
                for sc, key in (("cos_T1", k), ("cos_T1_variants", k + "_literal")):
                    m = summarize(runs, (sc, key), tracking_metrics)
                    if m is not None:
                        tv.rows.append([labels[key], m["RMSE"], m["AAE"], m["MAX"]])
            tabs.append(tv)
        tabs += reading_tables(load_sweep())  # committed result file: the sweep takes minutes
        return tabs

    def tuned_table(self, runs) -> Table:
        """The four FONTSM laws with the paper's gains and with gains tuned alike (committed tuned/*.json)."""
        tab = Table("pda_tuned", "Fair comparison: paper gains vs tuned with the same tuner, cost and budget (RMSE [um])",
                    ["law", "paper gains: step Tr [s]", "step RMSE from Tr", "T=2 s RMSE", "T=1 s RMSE",
                     "tuned: step Tr [s]", "step RMSE from Tr", "T=2 s RMSE", "T=1 s RMSE",
                     "tuned RMSE red. vs tuned MSTA T=2 / T=1 [%]", "tuned parameters", "evaluations (rejected, diverged)",
                     "evaluations/s", "paper step RMSE", "paper RMSE red. T=2 / T=1 [%]"])

        def ok(k):  # a run that exists and did not diverge
            return k in runs and not summarize(runs, k, _diverged)

        def cells(key, sfx):
            st = ("step" + sfx, key)
            m = summarize(runs, st, step_metrics) if ok(st) else {"Tr": "-", "RMSE": "-"}
            out = [m["Tr"], m["RMSE"]]
            for sc in ("cos_T2", "cos_T1"):
                r = (sc + sfx, key)
                out.append(summarize(runs, r, tracking_metrics)["RMSE"] if ok(r) else "diverged")
            return out

        base = {sc: (sc + "_tuned", "pda_msta_fontsm") for sc in ("cos_T2", "cos_T1")}
        for key in TUNING.laws:
            doc = self.tuned_document(key)
            if doc is None or ("cos_T1_tuned", key) not in runs:
                continue
            t = doc["tuning"]
            tuned = cells(key, "_tuned")
            red = []
            for sc, v in (("cos_T2", tuned[2]), ("cos_T1", tuned[3])):
                b = base[sc]
                red.append(f"{reduction(summarize(runs, b, tracking_metrics)['RMSE'], v):.1f}" if ok(b)
                           and isinstance(v, float) and key != "pda_msta_fontsm" else "-")
            pr2 = PAPER_T2_RED.get(key, (None,))[0]
            pr1 = PAPER_T1_RED.get(key, (None,))[0]
            tab.rows.append([self.law(key).title, *cells(key, ""), *tuned, " / ".join(red),
                             ", ".join(f"{k} = {doc['parameters'][k]:.4g}" for k in t["tuned"]),
                             f"{t['evaluations']} ({t['rejected']}, {t['diverged']})", t["evaluations_per_s"],
                             PAPER_TABLE2[key][1], f"{pr2 if pr2 is not None else '-'} / {pr1 if pr1 is not None else '-'}"])
        tab.notes.append("Tuned by `smcgen tune --comparison pda` (CMA-ES, seed 0): " + TUNING.note + " Every parameter "
                         "with a sign or interval condition is tuned (Mbar, the FONTSM gains and powers, the reaching-law "
                         "gains and adaptation rates); a candidate that breaks a required condition (the TDE ratio "
                         "0 < Mbar/(m/T_em) < 2, AFSTA's mu_min(Q) >= 2 eps of Eqs. 34-36) is rejected, not simulated.")
        tab.notes.append("Paper columns: Table 2 (step RMSE in the 1 % band) and the RMSE reductions vs MSTA-FONTSM of scenes "
                         "two and three (hardware, paper gains); measured columns are this simulation (plant not from paper).")
        return tab

    def _plot_scene(self, runs, out_dir: Path, sc, labels) -> list[Path]:
        """The plots of scene ``sc`` (its runs that did not diverge): s and |s| of a reaching scene; x, e, u
        and the adaptive gains of the others."""
        paths = []
        items = [(k, runs[(sc.key, k)]) for k in sc.laws if (sc.key, k) in runs]
        items = [(k, r) for k, r in items if not r.diverged()]
        if not items:
            return paths
        if sc.key.startswith("reach"):
            paths.append(panels(out_dir / f"pda_{sc.key}.png", f"PDA {sc.title}", [
                {"ylabel": "s", "lines": [(r.t, r["s"], labels[k]) for k, r in items]},
                {"ylabel": "|s|", "yscale": "log", "lines": [(r.t, np.abs(r["s"]) + 1e-12, labels[k]) for k, r in items]},
            ]))
            return paths
        r0 = items[0][1]
        rows = [
            {"ylabel": "x [um]", "lines": [(r0.t, 1000 * r0["xd"], "x_d", {"color": "k", "linestyle": "--"})]
             + [(r.t, 1000 * r["x"], labels[k]) for k, r in items]},
            {"ylabel": "e [um]", "lines": [(r.t, 1000 * r["e"], labels[k]) for k, r in items],
             **({"yscale": "symlog", "yscale_kw": {"linthresh": 1.0}} if sc.key.startswith("step") else {})},
            {"ylabel": "u [V]", "lines": [(r.t, r["u"], labels[k]) for k, r in items]},
        ]
        paths.append(panels(out_dir / f"pda_{sc.key}.png", f"PDA {sc.title}", rows))
        gains = []
        for k, r in items:
            for g in ("k1_hat", "k3_hat", "k2_hat", "rho_hat"):
                if g in r.output_names:
                    gains.append({"ylabel": f"{g} ({labels[k].split(' ')[0]})", "lines": [(r.t, r[g], labels[k])]})
        if gains:
            paths.append(panels(out_dir / f"pda_{sc.key}_gains.png", f"PDA {sc.title}: adaptive gains (cf. Fig. 8c/d)", gains))
        return paths

    def plots(self, runs, out_dir: Path):
        labels = self._labels()
        out_dir = Path(out_dir)
        paths = []
        for sc in self.scenarios():
            if sc.key.endswith("_tuned") or "_soe" in sc.key:  # tuned copies and SOE variants: tables (and convergence plot)
                continue
            # one scene's runs alive at a time; kept per scene, keyed by its runs
            paths += scene_files(runs, [(sc.key, k) for k in sc.laws], self._plot_scene, out_dir, sc, labels,
                                 key=(sc.key, sc.title, list(sc.laws), sorted(labels.items())))
        docs = {self.law(k).title: d for k in TUNING.laws if (d := self.tuned_document(k)) is not None}
        if docs:
            paths.append(tuning_convergence(out_dir / "pda_tuning_convergence.png",
                                            "PDA fair comparison: best mean RMSE [mm] (scenes two, three) vs evaluations", docs))
        return paths

    def extra(self, out_dir: Path, quick: bool = False):
        """Section 3 reaching-law study (reference evaluator; cheap, so quick changes nothing)."""
        runs = {}
        for sk in ("reach_s0_10", "reach_s0_200"):
            sc = self.scenario(sk)
            for k in sc.laws:
                runs[(sk, k)] = sc.closed_loop(self, k).run_reference()
        tab = self.reaching_table(runs)
        paths = []
        if out_dir is not None:
            labels = self._labels()
            rows = []
            for sk in ("reach_s0_10", "reach_s0_200"):
                rows.append({"ylabel": f"|s| ({sk[6:].replace('_', ' = ')})", "yscale": "log",
                             "lines": [(runs[(sk, k)].t, np.abs(runs[(sk, k)]["s"]) + 1e-12, labels[k]) for k in REACHING]
                             + [(runs[(sk, REACHING[0])].t, np.full(runs[(sk, REACHING[0])].t.size, REACH_TOL), "|s| = 1e-3",
                                 {"color": "k", "linestyle": ":"})]})
            paths.append(panels(Path(out_dir) / "pda_reaching_study.png",
                                "Section 3: reaching laws, ds/dt = u + 3 sin t (convergence band |s| <= 1e-3)", rows, sharex=False))
        return [tab], paths

    def conditions(self, law_key, values):
        return self.law(law_key).conditions(values)


CASE = PDACase()  # the case study (entry point smcgen.cases: pda)
