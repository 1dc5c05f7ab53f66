"""Seed 001 plant readings: measurement noise in the closed loop, the creep plant, the sweep and its default rule."""
import math
from pathlib import Path

import numpy as np
import pytest

from smcgen.cases.pda.study import (CASE, SWEEP_COMMAND, SWEEP_SUBSET, PlantReading, committed_sweep_figures,
                                    load_sweep_reproduction, default_reading, k1_hat_finding, load_sweep,
                                    markdown_sweep, pda_scene, plant_readings, reading_sweep, reading_tables, save_sweep)
from smcgen.models.pda import F_N, PDA, PDACreep
from smcgen.core.params import SmcgenError
from smcgen.core.reproduce import CODE_PATHS, flatten
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.cbuild.compiled import run_c


def test_noise_enters_the_measurement_only_and_c_matches_reference():
    law = CASE.law("pda_afsta_fontsm")
    cl = pda_scene("cos", 1.0, noise_nm=10.0, seed=3, horizon=0.3)(law)
    a, b = cl.run_reference(), run_c(cl)
    assert compare(a, b)["bit_identical"]
    n = cl.y_noise[:, 0]
    assert 9.0e-6 < np.std(n) < 11.0e-6  # 10 nm in mm
    assert np.array_equal(a["x"], a.x[:-1, 0] + n)  # the recorded measurement is state + noise
    assert np.array_equal(a["e"], a["xd"] - (a.x[:-1, 0] + n))  # and it is what the law reads
    quiet = pda_scene("cos", 1.0, horizon=0.3)(law).run_reference()
    assert not np.array_equal(quiet["u"], a["u"])
    again = pda_scene("cos", 1.0, noise_nm=10.0, seed=3, horizon=0.3)(law).run_reference()
    assert np.array_equal(again["u"], a["u"])  # seeded


def test_noise_errors():
    law = CASE.law("pda_msta_fontsm")
    with pytest.raises(SmcgenError, match="y_noise"):
        ClosedLoop(law, PDA(), 10, {"xd": np.zeros(10), "xd_dot": np.zeros(10), "xd_ddot": np.zeros(10)},
                   y_noise=np.zeros(9))
    with pytest.raises(ValueError, match="noise_nm"):
        pda_scene("cos", 1.0, noise_nm=-1.0)


def test_creep_grows_the_static_displacement_by_gamma_c():
    p = PDACreep()
    th = p.theta({"gamma_c": 0.05, "tau_c": 0.5})
    F = p.discretize(1e-4, 4)
    x = np.zeros(p.nx)
    for _ in range(int(5.0 / 1e-4)):  # 10 creep time constants at 50 V
        x = np.array(F(x, [50.0], [0.0, 0.0], th)).ravel()
    Ks = 1e-3  # mm/V of the model (1 um/V)
    assert x[0] / (Ks * (x[2] - x[3])) == pytest.approx(1.05, rel=1e-4)
    assert x[4] == pytest.approx(0.05 * (x[2] - x[3]), rel=1e-4)


def test_readings_ratios_and_a_priori_plausibility():
    rows = {r.key: r for r in plant_readings()}
    assert rows["fn100"].tde_ratio() == pytest.approx(1.579, abs=1e-3)
    assert rows["fn50"].tde_ratio() == pytest.approx(0.3948, abs=1e-4)
    assert rows["fn50_Ks2"].tde_ratio() == pytest.approx(rows["fn100_Ks0.5"].tde_ratio())
    assert not rows["fn100_Ks0.25"].a_priori_plausible()[0] and not rows["fn50_noise100nm"].a_priori_plausible()[0]
    assert rows["fn50_creep3"].plant().name == "pda_creep" and rows["fn50"].plant().name == "pda"


def _row(key, D, plausible=True, **kw):
    return {"reading": PlantReading(key, **kw), "D": D, "plausible": plausible}


def test_default_rule_ties_and_plausibility():
    rows = [_row("a", 30.0, plausible=False), _row("b", 41.0, f_n=50.0, noise_nm=3.0), _row("c", 42.5, f_n=50.0),
            _row("d", 42.5, f_n=70.0), _row("e", 44.0, f_n=100.0)]
    assert default_reading(rows)["reading"].key == "d"  # tied with b (within 2 points), no noise, closer to 100 Hz than c
    assert default_reading(rows[:2])["reading"].key == "b"
    assert default_reading([rows[0]]) is None


def test_sweep_on_the_50hz_reading_orders_the_laws_as_the_paper():
    rows = reading_sweep([PlantReading("fn50", 50.0)], runner="c")
    r = rows[0]
    assert r["plausible"]
    assert r["order"]["cos_T2"] == 6 and r["order"]["cos_T1"] == 6  # MSTA > AMSTA > ASTA > AFSTA on both cosines
    assert 10.0 < r["red"]["cos_T2"] < 20.0 and 20.0 < r["red"]["cos_T1"] < 30.0
    assert r["m"][("cos_T1", "pda_afsta_fontsm")]["frac_s_mu"] > 0.05  # k1_hat adapts both ways here
    tabs = reading_tables(rows)
    assert [t.key for t in tabs] == ["pda_plant_readings_rmse", "pda_plant_readings"]
    assert "(default)" in tabs[1].rows[0][0] and math.isfinite(tabs[1].rows[0][5])


# --- the committed sweep ----------------------------------------------------------------------------
ROOT = Path(__file__).resolve().parents[1]
@pytest.fixture(scope="module")
def sweep():
    return load_sweep()


def test_sweep_file_holds_every_reading(sweep):
    assert [r["reading"] for r in sweep] == plant_readings()


@pytest.mark.results
def test_sweep_subset_recomputed_matches_the_file(sweep, tmp_path):
    """The default, the 100 Hz stand-in and a noise reading rerun now, against the file within each figure's
    measured tolerance (key ``reproduction``: 4 x the largest deviation over both glibc libm code paths and
    +1/-1/+2-ulp nudges of f_n, at least 1e-9; figures that diverge on some variant are checked for finiteness only)."""
    fresh = reading_sweep([r for r in plant_readings() if r.key in SWEEP_SUBSET], runner="c", workers=2)
    save_sweep(fresh, tmp_path / "sub.json")  # the file's own round trip
    assert [r["reading"] for r in load_sweep(tmp_path / "sub.json")] == [r["reading"] for r in fresh]
    rec = load_sweep_reproduction()
    assert rec.variants[: len(CODE_PATHS)] == list(CODE_PATHS) and len(rec.variants) == len(CODE_PATHS) + 3
    bad = rec.mismatches(flatten(committed_sweep_figures()), flatten(committed_sweep_figures(tmp_path / "sub.json")))
    assert not bad, "\n".join(bad)


def test_rule_pick_is_the_case_studys_default_plant(sweep):
    """DEFAULT_RULE (stated before the sweep) picks 50 Hz, 1 um/V, no noise, no creep: the PDA model's defaults."""
    pick = default_reading(sweep)["reading"]
    assert (pick.f_n, pick.K_s, pick.noise_nm, pick.creep) == (50.0, 1.0, 0.0, 0.0) and F_N == pick.f_n
    d = PDA.params.defaults()
    p = pick.plant_params()
    assert all(d[k] == pytest.approx(v, rel=1e-12) for k, v in p.items())
    law = CASE.law("pda_afsta_fontsm")
    tde = {c.name: c for c in law.conditions(law.resolve())}["tde_gain_ratio"]
    assert tde.value == pytest.approx(pick.tde_ratio(), rel=1e-12)  # the TDE condition uses the default plant


def test_k1_hat_grows_net_in_every_run(sweep):
    runs = [r["m"][(sk, "pda_afsta_fontsm")] for r in sweep for sk in ("step", "cos_T2", "cos_T1")]
    runs = [m for m in runs if "k1_hat_end" in m]
    assert len(runs) > 60
    assert all(m["k1_hat_min"] >= 190.0 - 2.2e-3 and m["k1_hat_end"] > 200.0 for m in runs)
    assert max(m["k1_hat_max"] - m["k1_hat_end"] for m in runs) < 5.0
    assert "k_m = 190" in k1_hat_finding(sweep)


def test_readme_and_report_carry_the_sweep(sweep):
    assert markdown_sweep(sweep) in (ROOT / "docs" / "results-pda.md").read_text()
    tabs = {t.key: t for t in CASE.tables({})}
    assert len(tabs["pda_plant_readings"].rows) == len(sweep)
    assert any(SWEEP_COMMAND in n for n in tabs["pda_plant_readings"].notes)
