"""FOMR laws of seed 002: oracles, parameter conditions, stability checks, C vs Python closed loops."""
import math

import casadi as ca
import numpy as np
import pytest

from smcgen.cases.fomr.study import CASE, criteria, decoupling_demo, make_case, timing
from smcgen.laws.blocks.estimators import hermite_type, mfnn_forward
from smcgen.laws.fomr.fst_smc import FSTSMC, FSTSMCRetuned
from smcgen.laws.fomr.tsmc import TSMC
from smcgen.models.fomr import FOMR
from smcgen.models.fomr_single_track import FOMRSingleTrack
from smcgen.core.params import Param, ParameterError, ParamSet
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.cbuild.compiled import run_c


def test_registered():
    from smcgen.pipeline.registry import all_cases

    c = all_cases()["fomr"]
    keys = [e.key for e in c.law_entries()]
    for k in ("fomr_fst_smc", "fomr_tsmc", "fomr_dtsmc"):
        assert k in keys
    assert {p.name for p in c.plants()} == {"fomr", "fomr_single_track"}


@pytest.mark.parametrize("theta", [0.0, 0.3, 0.77])
def test_hermite_type_recursion(theta):
    # by hand from Pi_1 = 1, Pi_2 = 2t, Pi_n = 2t Pi_(n-1) - 2(n-1) Pi_(n-2)
    hand = [1.0, 2 * theta, 4 * theta**2 - 4, 8 * theta**3 - 20 * theta, 16 * theta**4 - 72 * theta**2 + 32]
    for n in range(1, 6):
        assert float(hermite_type(ca.DM(theta), n)) == pytest.approx(hand[n - 1], abs=1e-12)


def test_mfnn_forward_against_hand_computation():
    rng = np.random.default_rng(0)
    a1, a2 = rng.normal(0, 0.01, 5), rng.normal(0, 0.03, 5)
    b1, b2 = 0.004 + 0.002 * rng.random(5), 0.02 + 0.01 * rng.random(5)
    v3, v4 = 0.1 * rng.random(5), 0.1 * rng.random(5)
    k1p, k2p, rp = rng.random(5), rng.random(5), rng.random(25)
    e1, e2, c, psi = 0.003, -0.01, 1.3, 0.4
    k1, k2, th, r = mfnn_forward(ca.DM(e1), ca.DM(e2), *[list(map(ca.DM, v)) for v in (a1, a2, b1, b2, v3, v4, k1p, k2p, rp)], c, psi)
    K1 = np.exp(-c * (e1 + v3 * k1p - a1) ** 2 / b1**2)
    K2 = np.exp(-c * (e2 + v4 * k2p - a2) ** 2 / b2**2)
    for i in range(5):
        for j in range(5):
            t = K1[i] * K2[j]
            P = [1.0, 2 * t, 4 * t**2 - 4, 8 * t**3 - 20 * t, 16 * t**4 - 72 * t**2 + 32][j]
            want = (1 - psi) * math.exp(-t * t / 2) * P + psi * rp[5 * i + j]
            assert float(r[5 * i + j]) == pytest.approx(want, rel=1e-12, abs=1e-14)
            assert float(th[5 * i + j]) == pytest.approx(t, rel=1e-12, abs=1e-300)


def test_fst_smc_tracks_design_model_exactly_without_disturbance():
    law = FSTSMC(1e-3, mfnn=False)
    N = 2000
    t = 1e-3 * np.arange(N)
    w = 0.4 * math.pi
    refs = {"beta_r": 0.01 * np.sin(w * t), "gamma_r": 0.2 * np.sin(w * t),
            "beta_r_dot": 0.01 * w * np.cos(w * t), "gamma_r_dot": 0.2 * w * np.cos(w * t)}
    r = ClosedLoop(law, FOMRSingleTrack(), N, refs, n_sub=2).run_reference()
    assert np.max(np.abs(r["e_beta"])) < 1e-4 and np.max(np.abs(r["e_gamma"])) < 1e-3
    # and a constant disturbance degrades it (the estimator's job)
    r2 = ClosedLoop(law, FOMRSingleTrack(), N, refs, dist=np.tile([0.0, 1.0], (N, 1)), n_sub=2).run_reference()
    assert np.max(np.abs(r2["e_gamma"])) > 10 * np.max(np.abs(r["e_gamma"]))


def test_mfnn_reduces_case1_errors():
    sc = CASE.scenario("case1")
    with_ = sc.closed_loop(CASE, "fomr_fst_smc").run_reference()
    without = sc.closed_loop(CASE, "fomr_fst_smc_nomfnn").run_reference()
    for col in ("e_beta", "e_gamma"):
        assert np.mean(np.abs(with_[col])) < np.mean(np.abs(without[col]))


def test_truth_linearisation_equals_design_model():
    p, q = FOMR(), FOMRSingleTrack()
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 2)
    J = ca.Function("J", [x, u], [ca.jacobian(p.f(x, u, p.d_nominal, p.theta()), ca.vertcat(x, u))])
    Jq = ca.Function("Jq", [x, u], [ca.jacobian(q.f(x, u, [0, 0], q.theta()), ca.vertcat(x, u))])
    assert np.allclose(np.array(J([0, 0], [0, 0])), np.array(Jq([0, 0], [0, 0])), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("over, word", [
    ({"eta1": 4.0}, "eta1"), ({"eta1": 7.0}, "1 < eta1/eta2 < 2"), ({"alpha": 0.4}, "alpha"),
    ({"k": 1.0}, "c_f != k c_r"), ({"tau_w": -1.0}, "tau_w"),
])
def test_parameter_errors(over, word):
    with pytest.raises(ParameterError) as exc:
        FSTSMC(1e-3).resolve(over)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def test_option_errors():
    with pytest.raises(ParameterError, match="rho"):
        FSTSMC(1e-3, rho=1.2)
    with pytest.raises(ParameterError, match="inverse"):
        TSMC(1e-3, inverse="pseudo")


def test_stability_conditions():
    law = CASE.law("fomr_fst_smc")
    vals = law.resolve()
    assert vals["tau_w"] == 1.0 and vals["w0"] == 0.0
    res = {c.name: c for c in law.conditions(vals)}
    for k in ("eq29", "eq30_diagonal", "Pm_positive", "eq31_channel1", "eq31_channel2", "thm2_rates"):
        assert res[k].passed, k
    assert res["eq31_channel1"].value == pytest.approx((2 * 0.05 + 2 * 0.05**3 + 0.05) / 2)
    assert res["eq31_channel1"].margin > 0
    bad = {c.name: c for c in law.conditions(law.resolve({"sigma_min_1": 0.05}))}
    assert not bad["eq31_channel1"].passed and bad["eq31_channel2"].passed
    # the paper's learning rate fails the sampled learning-loop check at Ts = 1 ms
    paper = {c.name: c for c in CASE.law("fomr_fst_smc_paper").conditions(CASE.law("fomr_fst_smc_paper").resolve())}
    assert not paper["sampled_learning_loop"].passed


def test_decoupling_demo_ratios():
    rows, _ = decoupling_demo(horizon=2.0)
    ratio = {(r[0], r[1].split()[0], r[2]): r[5] for r in rows}
    assert ratio[("fomr_single_track", "with", "beta pulse")] < 0.01
    assert ratio[("fomr_single_track", "without", "beta pulse")] > 0.3
    assert ratio[("fomr", "with", "beta pulse")] < 0.1 * ratio[("fomr", "without", "beta pulse")]


@pytest.mark.parametrize("case", ["case1", "case2"])
@pytest.mark.parametrize("key", ["fomr_fst_smc", "fomr_tsmc", "fomr_dtsmc"])
def test_c_matches_reference(key, case):
    cl = CASE.scenario(case).closed_loop(CASE, key)
    a, b = cl.run_reference(), run_c(cl)
    assert b.status == 0
    cmp = compare(a, b)
    assert cmp["max_rel_dx"] <= 1e-9 and cmp["max_rel_du"] <= 1e-9, cmp
    assert not a.diverged()


# --- MFNN rule basis and membership cutoff (options basis, mf_cutoff) -----------------------------------
def test_hermite_functions_are_the_normalised_hermite_functions():
    from numpy.polynomial.hermite import hermval

    from smcgen.laws.blocks.estimators import hermite_function

    x = np.linspace(-6.0, 6.0, 2401)
    vals = []
    for m in range(6):
        want = hermval(x, [0.0] * m + [1.0]) * np.exp(-x * x / 2) / math.sqrt(2.0**m * math.factorial(m) * math.sqrt(math.pi))
        got = np.array([float(hermite_function(ca.DM(v), m)) for v in x])
        assert np.allclose(got, want, rtol=1e-12, atol=1e-14)
        assert np.max(np.abs(got)) <= math.pi**-0.25 + 1e-12
        vals.append(got)
    G = np.array([[float(np.sum(a * b)) * (x[1] - x[0]) for b in vals] for a in vals])  # orthonormal on the real line
    assert np.allclose(G, np.eye(6), atol=1e-6)


def test_rule_energy_and_learning_loop_check_per_basis():
    printed, herm = FSTSMC(1e-3), FSTSMC(1e-3, basis="hermite_functions")
    cp = {c.name: c for c in printed.conditions(printed.resolve())}["sampled_learning_loop"]
    ch = {c.name: c for c in herm.conditions(herm.resolve())}["sampled_learning_loop"]
    assert cp.value == pytest.approx(39.52, abs=0.01) and ch.value == pytest.approx(1.26, abs=0.01)
    assert not ch.passed  # 1.26 > 1 at the paper's tau_w = 3e5


def test_membership_cutoff_zero_beyond_and_continuous_below():
    from smcgen.laws.blocks.estimators import membership

    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [membership(x, 20.0), ca.jacobian(membership(x, 20.0), x)])
    tail = math.exp(-20.0)
    for v in (0.0, 0.3, 5.0, 19.999):
        k, d = (float(q) for q in f(v))
        assert k == pytest.approx((math.exp(-v) - tail) / (1.0 - tail), rel=1e-15, abs=1e-300)
        assert d == pytest.approx(-math.exp(-v) / (1.0 - tail), rel=1e-15)
        assert abs(k - math.exp(-v)) <= tail  # within exp(-A) of the Gaussian
    assert float(f(0.0)[0]) == 1.0
    for v in (20.0, 25.0, 400.0, 1e300):
        k, d = (float(q) for q in f(v))
        assert k == 0.0 and d == 0.0
    # continuous at A: just below it the membership is ~ exp(-A) (A - x), not exp(-A)
    assert 0.0 < float(f(20.0 - 1e-6)[0]) < 1e-6 * tail * 1.01


@pytest.mark.parametrize("opt, word", [({"basis": "hermite"}, "basis"), ({"mf_cutoff": -1.0}, "mf_cutoff"),
                                       ({"mf_cutoff": float("inf")}, "mf_cutoff")])
def test_mfnn_option_errors(opt, word):
    with pytest.raises(ParameterError) as exc:
        FSTSMC(1e-3, **opt)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def _memberships(key, n, **opt):
    law = CASE.law(key, **opt)
    cl = make_case("case1")(law)
    r = cl.run_reference()
    f, z, p = law.step_function, cl.z0, cl.p
    W = np.column_stack([r[s.name] if s.name in r.measurement_names else cl.exo_dict[s.name] for s in law.inputs])
    names = [(s.name, s.size) for s in law.slots]
    idx, off = [], 0
    for nm, size in names:
        if nm in ("mfnn_k1", "mfnn_k2"):
            idx += list(range(off, off + size))
        off += size
    K = []
    for k in range(n):
        _, z = f(z, W[k], p)
        K.append(np.array(z).ravel()[idx])
    return np.array(K)


def test_membership_cutoff_removes_tiny_memberships():
    # the inner recurrence of Eqs. (46)-(47) alternates between 1 and exp(-400) at e = 0 (no fixed point)
    plain = _memberships("fomr_fst_smc", 1200, mf_cutoff=None)
    assert np.any((plain > 0) & (plain < 1e-100))
    cut = _memberships("fomr_fst_smc", 1200)
    # nothing between 0 and 1e-30 (a membership that small needs x within 1e-21 of A)
    assert not np.any((cut > 0) & (cut < 1e-30))


@pytest.mark.results
def test_case2_is_sensitive_to_the_last_bit_with_the_cutoff():
    """Case 2 of the proposed law (default gains) amplifies last-bit changes, with the membership cutoff as
    without it: among one- to four-ulp nudges of psi_r some nudge moves the sideslip Max by more than 1 %
    (measured on a 2-core AMD EPYC: 3.0 % on glibc's default libm variants, 95 % without AVX2 and FMA; 17-224 %
    without the cutoff), while most nudges move it by less than 1e-6. This is why the figures of this loop
    are compared within measured tolerances and quoted with their stable digits (docs/reproducibility.md)."""
    law = CASE.law("fomr_fst_smc")
    assert law.options["mf_cutoff"] == 20.0

    def sideslip_max(psi):
        cl = make_case("case2")(law).replace(law_params={"psi_r": psi})
        return criteria(cl.run_reference()["e_beta"])[0]

    base = sideslip_max(0.5)
    devs = sorted(abs(sideslip_max(0.5 + k * 2.0**-53) / base - 1.0) for k in (1, 2, 3, 4, -1, -2, -3, -4))
    assert devs[-1] > 0.01 and devs[0] < 1e-6, devs


# --- the design model drives the inverse system (Eq. 15) ------------------------------------------------------

class EditedSingleTrack(FOMRSingleTrack):
    """The single-track model with one more term: the yaw moment also pushes the sideslip, c_mz M_z / (m v_x)."""

    name = "fomr_single_track_edited"
    params = ParamSet(list(FOMRSingleTrack.params) + [Param("c_mz", 2.0, unit="-", doc="yaw moment into sideslip (test term)")],
                      list(FOMRSingleTrack.params.relations))

    def dynamics(self, x, u, d, th):
        return super().dynamics(x, u, d, th) + ca.vertcat(th.c_mz * u.M_z / (th.m * th.v_x), 0.0)


class StifferSingleTrack(FOMRSingleTrack):
    """The single-track model with another front cornering stiffness default."""

    name = "fomr_single_track_stiff"
    params = ParamSet([Param(p.name, 2.0e4 if p.name == "c_f" else p.default, unit=p.unit, doc=p.doc, symbol=p.symbol, eq=p.eq, conditions=p.conditions, source=p.source) for p in FOMRSingleTrack.params], list(FOMRSingleTrack.params.relations))


def _tag_value(law, name):
    i0 = 0
    T = np.array(law.tag_function(law.initial_state(law.resolve()), np.zeros(law.nw), law.pvec(law.resolve()))).ravel()
    for t in law.tags:
        n = t.expr.numel()
        if t.name == name:
            return T[i0:i0 + n]
        i0 += n
    raise KeyError(name)


def test_edited_design_model_changes_the_inverse_and_keeps_the_decoupling():
    base, edited = FSTSMCRetuned(1e-3), FSTSMCRetuned(1e-3, plant=EditedSingleTrack())
    d0, d1 = _tag_value(base, "D_inv"), _tag_value(edited, "D_inv")
    assert d0[2] == 0.0 and d1[2] != 0.0  # the derived inverse is no longer lower triangular (column-major entry (0, 1))
    assert not np.allclose(d0, d1)
    c = {x.name: x for x in edited.conditions(edited.resolve())}
    assert c["closed_loop_surface"].applies  # the derived inverse still cancels B exactly
    rows, _ = decoupling_demo(2.0, plants=[EditedSingleTrack()], design=EditedSingleTrack())
    with_inverse = [r for r in rows if r[1].startswith("with ")]
    assert len(with_inverse) == 2 and all(r[5] <= 0.01 for r in with_inverse)
    # the inverse of the unedited model (what a hand-written B^-1 would be) leaks on the edited plant
    rows, _ = decoupling_demo(2.0, plants=[EditedSingleTrack()], design=None)
    assert max(r[5] for r in rows if r[1].startswith("with ")) > 0.1


def test_design_model_changes_the_generated_c():
    from smcgen.codegen.generate import law_sources

    def c_text(law):
        return next(v for k, v in law_sources(law).files.items() if k.endswith(".c"))

    ref = c_text(FSTSMCRetuned(1e-3))
    assert c_text(FSTSMCRetuned(1e-3)) == ref  # deterministic
    assert c_text(FSTSMCRetuned(1e-3, plant=EditedSingleTrack())) != ref  # an equation of the plant
    stiff = FSTSMCRetuned(1e-3, plant=StifferSingleTrack())
    assert stiff.resolve()["c_f"] == 2.0e4 and c_text(stiff) != ref  # a parameter of the plant


def test_four_wheel_truth_det_on_the_operating_box():
    from smcgen.cases.fomr.study import TRUTH_BOX, TRUTH_BOX_LARGE
    from smcgen.core.decoupling import prove_nonsingular

    r = prove_nonsingular(FOMR(), TRUTH_BOX)
    assert r.proved and r.sign == 1 and r.min_abs_det > 0
    big = prove_nonsingular(FOMR(), TRUTH_BOX_LARGE, max_boxes=20000)
    assert not big.proved and big.sign_change and big.witness["det"] < 0  # the front tyres saturate: det D crosses 0
    single = prove_nonsingular(FOMRSingleTrack(), {"k": (0.5, 1.5)}, max_boxes=2000)
    assert not single.proved and single.sign_change  # c_f = k c_r at k = 1


@pytest.mark.parametrize("box, word", [({"w": -1.0, "centre": 1.0, "width": 1.0, "varpi": 1.0}, "mfnn_box['w']"),
                                       ({"w": 1.0, "centre": 1.0, "width": float("nan"), "varpi": 1.0}, "mfnn_box['width']"),
                                       ({"w": 1.0}, "mfnn_box"),
                                       ({"w": 1.0, "centre": 1.0, "width": 1e-4, "varpi": 1.0}, "width bound")])
def test_mfnn_box_errors(box, word):
    with pytest.raises(ParameterError) as exc:
        CASE.law("fomr_fst_smc", mfnn_box=box)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def _learned_after_extremes(box, n=300):
    """The learned MFNN slots after n samples with every input at a random end of its range (seeded)."""
    law = CASE.law("fomr_fst_smc", mfnn_box=box)
    f, z, p = law.step_function, law.initial_state(law.params.defaults()), law.pvec(law.params.defaults())
    lo, hi = law.input_bounds()
    rng = np.random.default_rng(7)
    for k in range(n):
        _, z = f(z, np.where(rng.random(law.nw) < 0.5, lo, hi), p)
    z = np.array(z, dtype=float).ravel()
    out, off = {}, 0
    for s in law.slots:
        out[s.name] = z[off:off + s.size]
        off += s.size
    return out


def test_mfnn_box_bounds_what_the_network_learns_from_extreme_errors():
    """Errors at the ends of their ranges: the unbounded law learns feedback gains far outside any
    useful range (varpi5 ~ 1e12 was what latched the float build); the box keeps every learned slot in it."""
    box = CASE.law("fomr_fst_smc").options["mfnn_box"]
    free = _learned_after_extremes(None)
    boxed = _learned_after_extremes(box)
    learned = [k for k in boxed if k.startswith("mfnn_") and k not in ("mfnn_k1", "mfnn_k2", "mfnn_r", "mfnn_y")]
    assert max(np.max(np.abs(free[k])) for k in learned) > 10.0 * max(box.values())
    for k in learned:
        v = boxed[k]
        bound = {"w": box["w"], "b": box["width"], "a": box["centre"]}.get(k.split("_")[1][0], box["varpi"])
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= bound), (k, v)


def test_mfnn_box_never_acts_on_the_case_study_scenes():
    """The box is a guard, not a change of the law on its scenes: with and without it Case 1 is identical."""
    runs = [make_case("case1")(CASE.law("fomr_fst_smc", **opt)).truncated(4000).run_reference() for opt in ({}, {"mfnn_box": None})]
    assert np.array_equal(runs[0].out, runs[1].out) and np.array_equal(runs[0].x, runs[1].x)


def test_table3_timing_harness_times_every_step_of_the_generated_law():
    law = CASE.law("fomr_tsmc")
    values = law.resolve()
    W = np.zeros((40, len(law.inputs)))
    c_ns, py = timing(law, values, W, repeats=2, py_steps=5)
    assert c_ns.shape == (80,) and py.shape == (5,)  # one figure per step and repeat: the template's loop ran N times
    assert np.all(np.isfinite(c_ns)) and np.all(c_ns >= 0) and c_ns.mean() > 0
    assert np.all(py > 0)
