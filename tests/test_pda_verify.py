"""Generated C vs the Python reference for all eight PDA laws on every scene, the Section 3
convergence times against the paper, the symbolic stability checks, and the registration.

The five scenes of the paper and the two reaching-law scenes run on their full horizon (controllers
4 s = 40 000 samples, reaching laws 2 s and 10 s); the extra scenes (literal variants, low-pass
filter, matched Mbar, the 100 Hz stand-in plant) are verified on their first 1 s (10 000 samples) to keep
the module short (`smcgen verify` covers their full horizon).  The
closed loop with the generated C law and plant must match the CasADi reference sample by
sample with max relative difference <= 1e-9 (they come out bit-identical).
"""
from __future__ import annotations


import numpy as np
import pytest

from smcgen.pipeline.registry import get_case
from smcgen.cases.pda.study import CASE, PAPER_REACH, convergence_time, first_zero_crossing, step_metrics, tracking_metrics
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.cbuild.compiled import run_c
from smcgen.pipeline import verify

PAIRS = [(sc.key, k) for sc in CASE.scenarios() for k in sc.laws]
PREFIX = {"cos_T1_variants": 1.0, "cos_T1_lpf": 1.0, "cos_T1_Mbar_matched": 1.0}  # s
PREFIX.update({sc.key: 1.0 for sc in CASE.scenarios() if sc.key.endswith("_fn100")})
PREFIX.update({sc.key: 1.0 for sc in CASE.scenarios() if sc.key.endswith("_implicit")})  # implicit reaching steps
_REF = {}


def _loop(scene, law):
    cl = CASE.scenario(scene).closed_loop(CASE, law)
    if scene in PREFIX:
        N = int(round(PREFIX[scene] / cl.law.Ts))
        cl = ClosedLoop(cl.law, cl.plant, N, {n: v[:N] for n, v in cl.exo_dict.items()}, dist=cl.dist[:N], x0=cl.x0,
                        law_params=cl.values, n_sub=cl.n_sub)
    return cl


def _reference(scene, law):
    if (scene, law) not in _REF:
        _REF[(scene, law)] = _loop(scene, law).run_reference()
    return _REF[(scene, law)]


def test_registered():
    case = get_case("pda")
    keys = {e.key for e in case.law_entries()}
    assert {"pda_afsta_fontsm", "pda_msta_fontsm", "pda_amsta_fontsm", "pda_asta_fontsm", "pda_sta_reaching",
            "pda_msta1_reaching", "pda_msta2_reaching", "pda_fsta_reaching"} <= keys
    verified = {k for sc in case.scenarios() if sc.verify for k in sc.laws}
    assert {e.key for e in case.law_entries() if e.generate} <= verified


@pytest.mark.parametrize("scene, law", PAIRS)
def test_c_matches_reference(scene, law):
    c = run_c(_loop(scene, law))
    r = _reference(scene, law)
    assert c.status == 0
    assert not r.diverged()
    d = compare(r, c)
    assert d["max_rel_dx"] <= 1e-9 and d["max_rel_du"] <= 1e-9, d


@pytest.mark.parametrize("law", list(PAPER_REACH))
def test_reaching_law_convergence_times(law):
    """docs/equations.md#s001-reaching-criterion: 7 of 8 published times reproduce within 0.4 %; MSTA1 at s0 = 200 matches
    its first zero crossing (0.5082 s vs 0.5068 s), it settles in |s| <= 1e-3 only at ~0.615 s."""
    p10, p200, _ = PAPER_REACH[law]
    t10 = convergence_time(_reference("reach_s0_10", law))
    r200 = _reference("reach_s0_200", law)
    t200 = convergence_time(r200)
    assert abs(t10 - p10) / p10 < 0.005
    if law == "pda_msta1_reaching":
        assert abs(first_zero_crossing(r200) - p200) / p200 < 0.005
        assert 0.60 < t200 < 0.63
    else:
        assert abs(t200 - p200) / p200 < 0.005


def test_fsta_has_smallest_growth_of_convergence_time():
    """The paper's claim of Section 3: FSTA's time grows least from s0 = 10 to s0 = 200 (21.93 %)."""
    inc = {k: convergence_time(_reference("reach_s0_200", k)) / convergence_time(_reference("reach_s0_10", k)) for k in PAPER_REACH}
    assert min(inc, key=inc.get) == "pda_fsta_reaching"
    assert inc["pda_fsta_reaching"] - 1 == pytest.approx(0.2193, abs=0.01)


def test_step_rise_time_and_error_magnitudes():
    """docs/equations.md#s001-units: the ideal FONTSM decay gives ~1.83 s to the 1 % band (paper 1.87-2.04 s,
    hardware); the sub-um RMSE is of the paper's order (0.32-0.75 um)."""
    for law in ("pda_msta_fontsm", "pda_afsta_fontsm"):
        m = step_metrics(_reference("step", law))
        assert 1.75 < m["Tr"] < 2.1
        assert 0.1 < m["RMSE"] < 1.0
        t = tracking_metrics(_reference("cos_T1", law))
        assert t["MAX"] < 2.0


def test_stability_checks_afsta():
    law = CASE.law("pda_afsta_fontsm")
    res = {c.name: c for c in law.conditions(law.resolve())}
    assert res["P_positive_definite"].passed and res["Q_matches_eq34"].passed
    assert res["Q_min_eig_ge_2eps"].passed and res["tde_gain_ratio"].passed
    assert res["gain_condition_eq11"].passed
    # a larger disturbance-derivative bound breaks mu_min(Q) >= 2 eps for k_m = 190
    res2 = {c.name: c for c in law.conditions(law.resolve(), {"L": 1.0})}
    assert not res2["Q_min_eig_ge_2eps"].passed


def test_q_threshold_against_numeric_eigenvalues():
    """Independent check of the SymPy proof: at k1 = k1_req the smallest eigenvalue of Q(z) on the
    box is >= 2 eps (dense grid), and 1 % below k1_req it is < 2 eps somewhere."""
    from smcgen.laws.pda.analysis import AFSTA_ASSUMPTIONS

    law = CASE.law("pda_afsta_fontsm")
    v = law.resolve()
    a = AFSTA_ASSUMPTIONS.resolve("t")
    eps, k2, eps1, p, lam, L = v["eps"], v["k2"], v["eps1"], v["p"], a["lam"], a["L"]
    kreq = law.analysis().k1_required(v, a)  # from A derived off the law's graph
    R = eps1 ** (p - 0.5)

    def min_eig(k1):
        k3 = 2 * eps * k1 + 2 * eps * k2 * R
        worst = np.inf
        for r in np.linspace(0, R, 41):
            for psi in np.linspace(-2 * L, 2 * L, 41):
                q11 = 2 * k1 * lam + 4 * eps * (2 * eps * k1 - k3) + 2 * (lam + 4 * eps**2) * k2 * r + 4 * eps * psi
                q12 = k3 - 2 * eps * k1 - 2 * eps * k2 * r - lam - 4 * eps**2 - psi
                worst = min(worst, np.linalg.eigvalsh(np.array([[q11, q12], [q12, 4 * eps]]))[0])
        return worst

    assert min_eig(kreq) >= 2 * eps - 1e-9
    assert min_eig(0.99 * kreq) < 2 * eps


def test_eq11_is_the_q_positive_threshold():
    """Finding documented in smcgen.laws.pda.analysis: (1 - delta) x RHS of Eq. (11) equals the derived
    Q > 0 threshold for the Section 4.1 gains, and is below the mu_min(Q) >= 2 eps threshold."""
    from smcgen.laws.pda.analysis import AFSTA_ASSUMPTIONS

    law = CASE.law("pda_afsta_fontsm")
    an = law.analysis()
    v = law.resolve()
    a = AFSTA_ASSUMPTIONS.resolve("t")
    assert an.eq11_rhs(v, a) * (1 - a["delta"]) == pytest.approx(an.k1_required(v, a, margin=False), rel=1e-3)
    assert an.eq11_rhs(v, a) < an.k1_required(v, a)


def test_truncated_loop_keeps_the_scene_plant(monkeypatch):
    """A scene on the 100 Hz stand-in cut short (``smcgen verify --horizon``) still runs on the 100 Hz plant."""
    sc = CASE.scenario("step_fn100")
    cl = sc.closed_loop(CASE, "pda_afsta_fontsm")
    short = cl.truncated(100)
    nominal = CASE.scenario("step").closed_loop(CASE, "pda_afsta_fontsm")
    assert not np.array_equal(cl.theta, nominal.theta)  # the scene's plant differs from the default one
    assert np.array_equal(short.theta, cl.theta) and short.N == 100
    assert np.array_equal(short.exo, cl.exo[:100]) and np.array_equal(short.dist, cl.dist[:100])
    seen = []
    monkeypatch.setattr(verify, "verify_loop", lambda loop, tol=verify.TOLERANCE: seen.append(loop) or {"passed": True})
    verify.verify_one(CASE, sc, "pda_afsta_fontsm", horizon=0.01)
    assert len(seen) == 1 and seen[0].N == 100 and np.array_equal(seen[0].theta, cl.theta)
