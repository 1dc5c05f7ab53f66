"""Seed 000 (GTESTD): model oracles, parameter conditions, C-vs-reference verification, results."""
import math

import numpy as np
import pytest

from smcgen.cases.gtestd.study import CASE, PAPER_TABLE5
from smcgen.pipeline.verify import verify_one, verify_pairs
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
from smcgen.models.gtestd import GTESTD, resistance_case3, target, target_dot
from smcgen.core.params import ParameterError
from smcgen.cbuild.compiled import run_c

# --- model -----------------------------------------------------------------------------------


def test_target_polynomial_reconstruction():
    """docs/equations.md#s000-target: 289.1 K -> 1699.4 K peak near 10 s -> 1649.6 K at 15 s."""
    t = np.arange(16.0)
    expected = [289.10, 507.09, 748.12, 983.94, 1195.36, 1371.07, 1506.33, 1601.53, 1660.87, 1690.91, 1699.40,
                1694.12, 1682.02, 1668.54, 1657.22, 1649.56]
    assert np.allclose(target(t), expected, atol=0.01)
    fine = np.linspace(0, 15, 150001)
    assert fine[np.argmax(target(fine))] == pytest.approx(10.03, abs=0.01)
    # derivative by an independent central difference
    h = 1e-5
    assert np.allclose(target_dot(t), (target(t + h) - target(t - h)) / (2 * h), rtol=1e-6, atol=1e-4)
    assert target_dot(0.0) == pytest.approx(194.6)


def test_plant_rates_and_input_gain():
    f = GTESTD().f
    th = GTESTD().theta()
    assert float(f([289.1], [0.0], [3.08], th)) == pytest.approx(89.3, abs=0.05)  # full power at 289 K
    assert float(f([1700.0], [math.pi], [3.08], th)) == pytest.approx(-7.57, abs=0.01)  # zero power at 1700 K
    assert GTESTD.true_input_gain() == pytest.approx(-28.43, abs=0.01)
    # local slope at alpha = pi/2 equals twice the linear gain (cos(2 alpha) - 1 = -2)
    h = 1e-6
    slope = (float(f([500.0], [math.pi / 2 + h], [3.08], th)) - float(f([500.0], [math.pi / 2 - h], [3.08], th))) / (2 * h)
    assert slope == pytest.approx(2 * GTESTD.true_input_gain(), rel=1e-6)


def test_case3_resistance():
    assert resistance_case3(0.0) == pytest.approx(3.08 * (1 + 0.0045 * 194.6))


# --- parameters ------------------------------------------------------------------------------


@pytest.mark.parametrize("key,value,pattern", [
    ("eta", -0.02, r"parameter eta = -0\.02 violates eta > 0 \(Eq\. 30, Table 2\)"),
    ("chi", 2000.0, r"parameter chi = 2000\.0 violates chi < 0 \(Eq\. 16, Tables 2-4\)"),
    ("p", 2.0, r"parameters p = 2\.0, q = 3\.0 violate p > q > 0 \(Eq\. 30\)"),
    ("q", 1.5, r"parameter q = 1\.5 violates q positive integer \(Eq\. 30, Table 2\)"),
    ("kappa", float("nan"), r"parameter kappa = nan violates kappa finite"),
])
def test_condition_violations_are_one_clear_line(key, value, pattern):
    law = TDEANNGFOFTSMCMFIPIDC(2e-5)
    with pytest.raises(ParameterError, match=pattern) as exc:
        law.resolve({key: value})
    assert "\n" not in str(exc.value) and str(exc.value).startswith("TDE-ANNGFOFTSMC-MFIPIDC: ")


def test_structural_option_violations():
    with pytest.raises(ParameterError, match=r"option phi = 1\.5 violates 0 < phi < 1 \(Eq\. 30, Table 2\)"):
        TDEANNGFOFTSMCMFIPIDC(2e-5, phi=1.5)
    with pytest.raises(ParameterError, match=r"nu = 0\.01 violates nu = d\*Ts"):
        TDEANNGFOFTSMCMFIPIDC(3e-5).step_function
    with pytest.raises(ParameterError, match=r"unknown parameter 'kapa' \(did you mean 'kappa'\?\)"):
        TDEANNGFOFTSMCMFIPIDC(2e-5).resolve({"kapa": 1.0})


def test_lyapunov_condition_reacts_to_gains():
    law = TDEANNGFOFTSMCMFIPIDC(2e-5)
    ok = {c.name: c for c in law.conditions(law.resolve())}
    assert ok["lyapunov_derivative"].passed and ok["negative_definite"].passed
    assert ok["negative_definite"].bound == pytest.approx(50 / 0.02)
    bad = {c.name: c for c in law.conditions(law.resolve({"kappa": 1.0}))}  # kappa/eta = 50 < sigma_a,max = 100
    assert not bad["negative_definite"].passed
    assert math.isinf(bad["settling_time_bound"].value)


# --- verification: generated C vs Python reference -------------------------------------------

PAIRS = [(sc.key, k) for sc, k in verify_pairs(CASE)]


@pytest.mark.parametrize("scene,law", PAIRS)
def test_c_matches_reference_first_second(scene, law):
    """Every law on every scene: closed loop with the generated C vs the Python reference, sample by
    sample over the first 1 s (50 000 samples; the target's steepest part).  The full 15 s horizon is
    checked for the proposed law below and for every pair by `smcgen verify all` in CI."""
    r = verify_one(CASE, CASE.scenario(scene), law, horizon=1.0)
    assert r["passed"], r
    assert r["max_rel_dx"] <= 1e-9 and r["max_rel_du"] <= 1e-9, r
    assert r["bit_identical"], r


def test_c_matches_reference_full_horizon_proposed():
    r = verify_one(CASE, CASE.scenario("case2"), "gtestd_tde_anngfoftsmc_mfipidc")
    assert r["samples"] == 750000
    assert r["bit_identical"], r


# --- results ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def case2_runs():
    sc = CASE.scenario("case2")
    return {k: run_c(sc.closed_loop(CASE, k)) for k in sc.laws}


def test_proposed_law_reproduces_paper_mae(case2_runs):
    """Paper Table 5: MAE 0.0812 K without disturbance; measured here within 10 %."""
    e = case2_runs["gtestd_tde_anngfoftsmc_mfipidc"]["e"]
    assert np.mean(np.abs(e)) == pytest.approx(PAPER_TABLE5["gtestd_tde_anngfoftsmc_mfipidc"][1], rel=0.10)


def test_paper_pid_gains_track_with_filtered_derivative_and_diverge_without(case2_runs):
    """Paper gains with N s/(s + N), N = 100 (the default) track; the unfiltered derivative diverges
    (its loop pole -K_td dTdot1/dalpha reaches -2.8); the re-tuned unfiltered PID tracks."""
    e = case2_runs["gtestd_pid"]["e"]
    assert np.all(np.isfinite(e)) and 4.0 < np.mean(np.abs(e)) < 8.0 and np.max(np.abs(e)) < 30.0
    r = run_c(CASE.scenario("hazard_pid_unfiltered").closed_loop(CASE, "gtestd_pid"))
    assert r.diverged() or np.max(np.abs(r["e"])) > 1e3
    e = case2_runs["gtestd_pid_retuned"]["e"]
    assert np.all(np.isfinite(e)) and np.mean(np.abs(e)) < 10.0


def test_chattering_and_convergence_metrics_by_hand():
    from smcgen.cases.gtestd.study import chattering_amplitude, convergence_time, high_frequency_rms

    t = np.arange(0.0, 15.0, 1e-3)
    e = 0.5 * np.sin(2 * np.pi * 100 * t + 0.3) + np.where(t < 3.0, 20.0 * (3.0 - t), 0.0)  # 1 K pk-pk chatter, a ramp to 3 s
    med, mx = chattering_amplitude(t, e)
    assert med == pytest.approx(1.0, rel=1e-3) and mx > 9.0  # the windows on the ramp (1-3 s) add the ramp's 10 K
    assert convergence_time(t, e, 0.6) == pytest.approx(2.99, abs=5e-3) and convergence_time(t, e, 0.4) > 14.9
    assert high_frequency_rms(t, e) == pytest.approx(0.5 / math.sqrt(2), rel=2e-2)  # the ramp is removed, the sine is not


def test_qualitative_claims_fixed_step(case2_runs):
    """docs/equations.md#s000-qualitative: the proposed law's chattering is the paper's ~0.2 K order; the
    baselines' is not the paper's ~2 K in fixed step; the PID enters the 10 K band after ~1.8 s, never 2 K."""
    from smcgen.cases.gtestd.study import chattering_amplitude, convergence_time

    r = case2_runs["gtestd_tde_anngfoftsmc_mfipidc"]
    med, mx = chattering_amplitude(r.t, r["e"])
    assert 0.1 < med < 0.5 and mx < 0.5
    for k in ("gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc"):
        rk = case2_runs[k]
        assert chattering_amplitude(rk.t, rk["e"])[1] < 1.0
        assert convergence_time(rk.t, rk["e"], 2.0) == 0.0
    p = case2_runs["gtestd_pid"]
    assert 1.0 < convergence_time(p.t, p["e"], 10.0) < 3.0 and math.isnan(convergence_time(p.t, p["e"], 2.0))
    rows = {row[0]: row for row in CASE.qualitative_table({("case2", k): v for k, v in case2_runs.items()}).rows}
    assert rows["TDE-ANNGFOFTSMC-MFIPIDC"][5] == "only approximately 0.2 K"


@pytest.mark.parametrize("method", ["backward_euler", "forward_euler", "tustin", "unfiltered"])
def test_derivative_loop_pole_matches_the_law(method):
    """The pole derived from the law's graph (its derivative path linearised, PIDAnalysis) against the law's
    own step function on the linearised plant T_(k+1) = T_k + Ts g alpha_k (K_tp, K_ti ~ 0): the decay ratio of alpha."""
    import sympy as sp

    from smcgen.laws.gtestd.pid import PID

    Ts, N, g = 2e-5, 5000.0, -40.0
    opts = {"derivative": "unfiltered"} if method == "unfiltered" else {"N": N, "filter_method": method}
    law = PID(Ts, **opts)
    Kd = -0.02 if method == "unfiltered" else -0.05
    inst = law.instance({"K_tp": -1e-300, "K_ti": -1e-300, "K_td": Kd})
    inst.step(T1=0.0, T1_ref=0.0, T1_ref_dot=0.0)
    T, alphas = 1.0, []  # a unit step of T excites the derivative path
    for _ in range(20):
        a = inst.step(T1=T, T1_ref=0.0, T1_ref_dot=0.0)["alpha"]
        alphas.append(a)
        T += Ts * g * a
    der = law.analysis().derived
    pole = float(der["pole"].subs({sp.Symbol("K", real=True): Kd * g}))
    assert alphas[-1] / alphas[-2] == pytest.approx(pole, rel=1e-7)
    assert abs(pole) < 1


def test_pid_derivative_condition_bounds():
    from smcgen.laws.gtestd.pid import PID

    def cond(**o):
        law = PID(2e-5, **o)
        return {c.name: c for c in law.conditions(law.resolve())}["derivative_loop"]

    c = cond()  # N = 100, backward Euler: |K_td| max slope = 2.84 < 1 + 2/(N Ts) = 1001
    assert c.passed and c.value == pytest.approx(0.05 * 56.86, rel=1e-3) and c.bound == pytest.approx(1001.0)
    assert cond(N=1000.0).bound == pytest.approx(101.0)
    assert cond(filter_method="forward_euler").bound == pytest.approx(999.0)
    assert cond(filter_method="tustin").bound == pytest.approx(1000.0)
    bad = cond(derivative="unfiltered")
    assert not bad.passed and bad.bound == 1.0
    assert not cond(N=1e6).passed  # 1 + 2/(N Ts) = 1.1 < 2.84
    with pytest.raises(ParameterError, match=r"option N = 0\.0 violates N > 0"):
        PID(2e-5, N=0.0)
    with pytest.raises(ParameterError, match=r"option N = 200000\.0 violates N Ts < 2"):
        PID(2e-5, N=2e5, filter_method="forward_euler")
    with pytest.raises(ParameterError, match=r"option derivative = 'raw' violates derivative in"):
        PID(2e-5, derivative="raw")


def _bspline_np(x, o, h):
    r = np.sqrt(((np.asarray(x)[:, None] - o) ** 2).sum(axis=0))
    d = h - r
    return np.where(r <= h, (h**3 + 3 * h * h * d + 3 * h * d * d - 3 * d**3) / (4 * h * h),
                    np.where(r <= 2 * h, (2 * h - r) ** 3 / (4 * h * h), 0.0))


def test_rbf_network_readings():
    """W0, input scaling and the adaptation forms of Eq. (44): g0_hat after one update, by hand."""
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import CENTRES, CENTRES_COLUMNWISE, WIDTHS

    assert CENTRES_COLUMNWISE[:, 0].tolist() == [1.0, 1.0] and CENTRES_COLUMNWISE[:, 4].tolist() == [3.0, 2.0]
    Ts, eta = 2e-5, 0.02
    T, ref, ref_dot = 289.0, 289.1, 0.5  # e = 0.1 K, edot = 0.5 K/s at both samples (T constant)
    x = np.array([ref - T, ref_dot])

    def g0s(**o):
        inst = TDEANNGFOFTSMCMFIPIDC(Ts, **o).instance()
        out = [inst.step(T1=T, T1_ref=ref, T1_ref_dot=ref_dot) for _ in range(2)]
        return out[0]["s"], out[0]["g0_hat"], out[1]["g0_hat"]

    s0, g0, g1 = g0s(W0=3.0)
    H = _bspline_np(x, CENTRES, WIDTHS)
    assert g0 == pytest.approx(3.0 * H.sum(), rel=1e-12)
    assert g1 == pytest.approx((3.0 + Ts * 0.6 * eta * abs(s0) * H) @ H, rel=1e-12)
    _, _, g_over = g0s(adaptation="abs_s_over_eta")
    _, _, g_eta = g0s()
    assert g_over / g_eta == pytest.approx(1 / eta**2, rel=1e-9)
    _, _, g_signed = g0s(adaptation="eta_s")
    assert g_signed == pytest.approx(np.sign(s0) * g_eta, rel=1e-9)
    sc = (10.0, 100.0)
    _, g0_sc, _ = g0s(W0=1.0, input_scale=sc)
    assert g0_sc == pytest.approx(_bspline_np(x / np.array(sc), CENTRES, WIDTHS).sum(), rel=1e-12)
    with pytest.raises(ParameterError, match=r"option adaptation = 'x' violates adaptation in"):
        TDEANNGFOFTSMCMFIPIDC(Ts, adaptation="x")
    with pytest.raises(ParameterError, match=r"option input_scale = \(1\.0, 0\.0\) violates"):
        TDEANNGFOFTSMCMFIPIDC(Ts, input_scale=(1.0, 0.0))
    with pytest.raises(ParameterError, match=r"option W0 = nan violates W0 finite"):
        TDEANNGFOFTSMCMFIPIDC(Ts, W0=float("nan"))


def test_alpha_leaves_the_physical_range_in_paper_mode(case2_runs):
    """The paper's results need alpha outside (0, pi) (docs/equations.md#s000-feasibility)."""
    a = case2_runs["gtestd_tde_mfipidc"]["alpha"]
    assert a.min() < -4.5 and a.max() > 3.5


def test_limited_mode_cannot_track():
    sc = CASE.scenario("case2_limited")
    r = run_c(sc.closed_loop(CASE, "gtestd_tde_anngfoftsmc_mfipidc"))
    assert r["alpha"].min() >= 0.0 and r["alpha"].max() <= math.pi
    assert np.mean(np.abs(r["e"])) > 100.0  # full power cannot follow 243 K/s


def test_oustaloup_option_of_the_proposed_law():
    """The user chooses the fractional operator per law: Oustaloup (O(N)) instead of GL (O(L))."""

    sc = CASE.scenario("case2")
    cl_gl = sc.closed_loop(CASE, "gtestd_tde_anngfoftsmc_mfipidc")
    law = CASE.law("gtestd_tde_anngfoftsmc_mfipidc", fractional="oustaloup", oustaloup_N=6)
    assert law.nz < cl_gl.law.nz - 900  # no 1000-sample GL window
    r = run_c(sc.make(law))
    assert np.mean(np.abs(r["e"])) < 0.2  # still tracks (GL: 0.078 K)
    with pytest.raises(ParameterError, match=r"option fractional = 'rl' violates fractional in \('gl', 'oustaloup', 'soe'\)"):
        CASE.law("gtestd_tde_anngfoftsmc_mfipidc", fractional="rl")
