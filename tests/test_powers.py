"""The ``exp_log`` and ``fixed`` readings of the powers (``laws/blocks/powers.py``, option ``powers`` of the PDA laws):
within their stated error bounds (of ``pow``, resp. of the exact power) over the operating ranges in double and
float, one ``log`` per base in the step (``fixed``: ``|s|^(3/2)`` from the shared ``sqrt|s|``), the fixed exponents
refused at any other value, seen through by the analysis, bit-identical C, and the paper's reading unchanged."""
import re

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from smcgen.cases.pda.study import CASE as PDA
from smcgen.cbuild.compiled import run_c
from smcgen.codegen.fmu import fmu_spec
from smcgen.codegen.generate import law_sources
from smcgen.core.analysis import checked_conditions
from smcgen.core.params import ParameterError
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.core.translate import to_sympy
import mpmath

from smcgen.laws.blocks.powers import abs_powers, exp_log_bound, half_power_bound, sig_powers
from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
from smcgen.laws.pda.asta_fontsm import ASTAFONTSM

KEY = "pda_afsta_fontsm"
U = {"double": 2.0 ** -53, "float": 2.0 ** -24}


def _samples(n=20000, seed=0):
    """Bases log-uniform over [1e-9, 1e3] (|e| in mm, |s| in mm/s) and exponents over (0, 3]."""
    rng = np.random.default_rng(seed)
    x = 10.0 ** rng.uniform(-9.0, 3.0, n)
    c = rng.uniform(0.01, 3.0, n)
    return x, c


def test_exp_log_is_within_its_bound_of_pow_in_double():
    x, c = _samples()
    X, C = ca.SX.sym("x"), ca.SX.sym("c")
    f = ca.Function("f", [X, C], abs_powers(X, [C], "exp_log"))  # the graph the reference and the C evaluate
    got = np.array(f(x, c)).ravel()
    ref = np.power(x, c)
    rel = np.abs(got - ref) / ref
    bound = np.array([exp_log_bound(a, b, U["double"]) for a, b in zip(x, c)])
    assert np.all(rel <= bound), float(np.max(rel / bound))
    # the bound's |c ln x| term is needed: far from |x| = 1 the error exceeds the term-free 4 u
    assert np.max(rel) > 4 * U["double"]
    assert np.max(rel) <= 190.5 * U["double"]  # the documented figure for these ranges


def test_exp_log_is_within_its_bound_of_pow_in_float():
    x, c = _samples(seed=1)
    x32, c32 = x.astype(np.float32), c.astype(np.float32)
    got = np.exp(c32 * np.log(x32)).astype(np.float64)  # float32 all through, as the float C
    ref = np.power(x32.astype(np.float64), c32.astype(np.float64))  # pow of the same float operands, in double
    rel = np.abs(got - ref) / ref
    bound = np.array([exp_log_bound(a, b, U["float"]) for a, b in zip(x32, c32)])
    assert np.all(rel <= bound), float(np.max(rel / bound))
    assert np.max(rel) > 4 * U["float"] and np.max(rel) <= 190.5 * U["float"]


def _exact_rel(got, x, k):
    """|got - |x|^(k/2)| / |x|^(k/2) with the power computed in 60-digit arithmetic."""
    with mpmath.workdps(60):
        return np.array([float(abs(mpmath.mpf(float(g)) / mpmath.power(mpmath.mpf(float(a)), mpmath.mpf(k) / 2) - 1))
                         for g, a in zip(got, x)])


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
def test_fixed_half_power_is_within_its_bound_in_double(k):
    x, _ = _samples(n=3000, seed=k)
    X = ca.SX.sym("x")
    f = ca.Function("f", [X], abs_powers(X, [k / 2], "fixed"))  # the graph the reference and the C evaluate
    got = np.array(f(x)).ravel()
    rel = _exact_rel(got, x, k)
    bound = half_power_bound(k, U["double"])
    assert np.all(rel <= bound), (float(np.max(rel)) / U["double"], bound / U["double"])
    if k == 2:
        assert np.max(rel) == 0.0  # |x| itself
    else:  # the bound is attained to within one rounding: it counts every rounding that occurs
        assert np.max(rel) > bound - U["double"], float(np.max(rel)) / U["double"]


@pytest.mark.parametrize("k", [1, 3, 5])
def test_fixed_half_power_is_within_its_bound_in_float(k):
    x, _ = _samples(n=3000, seed=10 + k)
    a = x.astype(np.float32)
    got = np.sqrt(a)  # float32 all through, as the float C: |x|^(k // 2) * sqrt|x|
    for _ in range(k // 2):
        got = (got * a).astype(np.float32) if got is not None else a
    rel = _exact_rel(got, a, k)
    bound = half_power_bound(k, U["float"])
    assert np.all(rel <= bound), (float(np.max(rel)) / U["float"], bound / U["float"])
    assert np.max(rel) > bound - U["float"]


def test_fixed_reads_literal_exponents():
    X = ca.SX.sym("x")
    e = abs_powers(X, [0.5, 1.5, 0.95, 0.95, 1.0], "fixed")
    assert str(e[1]) == "@1=fabs(x), (@1*sqrt(@1))"
    assert str(e[0]) == "sqrt(fabs(x))" and ca.is_equal(e[1].dep(1), e[0], 1)  # one sqrt|x|, shared
    assert e[2] is e[3] and str(e[4]) == "fabs(x)"  # equal literal exponents: computed once
    f = ca.Function("f", [X], sig_powers(X, [0.5, 0.95, 1.5, 2.5], "fixed"))
    assert [float(v) for v in f(0.0)] == [0.0, 0.0, 0.0, 0.0]
    assert [float(v) for v in f(-4.0)] == pytest.approx([-2.0, -(4.0 ** 0.95), -8.0, -32.0], rel=1e-15)
    c = ca.SX.sym("c")  # an exponent that is not a number falls back to exp(c log|x|)
    assert str(abs_powers(X, [c], "fixed")[0]) == "exp((c*log(fabs(x))))"
    assert half_power_bound(3, 1.0) == 2.0 and half_power_bound(2, 1.0) == 0.0
    with pytest.raises(ParameterError, match="k = 0 violates k integer >= 1"):
        half_power_bound(0, 1.0)


def test_sig_powers_at_zero_and_signs():
    X = ca.SX.sym("x")
    f = ca.Function("f", [X], sig_powers(X, [0.5, 0.95, 1.5], "exp_log"))
    assert [float(v) for v in f(0.0)] == [0.0, 0.0, 0.0]  # log 0 = -inf, exp(-inf) = 0
    assert [float(v) for v in f(-4.0)] == pytest.approx([-2.0, -(4.0 ** 0.95), -8.0], rel=1e-15)
    g = ca.Function("g", [X], sig_powers(X, [0.5, 0.95, 1.5], "pow"))
    assert [float(v) for v in g(-4.0)] == pytest.approx([-2.0, -(4.0 ** 0.95), -8.0], rel=1e-15)


def test_one_log_per_base_in_the_step():
    """The float C of the exp_log law: no powf on the inputs' path, one logf of |e|, one of |s|, one expf per power."""
    def calls(law):
        c = law_sources(law, "float").files[f"{KEY}_f32.c"]
        step = c[c.index(f"{KEY}_f32_status_t {KEY}_f32_step("):]
        return {f: len(re.findall(rf"\b{f}\(", step)) for f in ("powf", "expf", "logf", "sqrtf")}

    assert calls(AFSTAFONTSM(1e-4, fractional="soe")) == {"powf": 3, "expf": 0, "logf": 0, "sqrtf": 1}
    assert calls(AFSTAFONTSM(1e-4, fractional="soe", powers="exp_log")) == {"powf": 0, "expf": 3, "logf": 2, "sqrtf": 1}
    # fixed: sigma1 = sigma2 = 0.95 one exp(0.95 log|e|), |s|^(3/2) = |s| sqrt|s| from the sqrt k1_hat's term takes
    assert calls(AFSTAFONTSM(1e-4, fractional="soe", powers="fixed")) == {"powf": 0, "expf": 1, "logf": 1, "sqrtf": 1}


def test_fixed_exponents_are_fixed_at_generation():
    """powers = fixed: sigma1, sigma2, p are numbers in the step; the parameter check refuses any other value
    (one line naming parameter, value and condition), tuning leaves them out, the header says so."""
    law = AFSTAFONTSM(1e-4, powers="fixed")
    assert law.fixed_params == {"sigma1": 0.95, "sigma2": 0.95, "p": 1.5}
    assert AFSTAFONTSM(1e-4).fixed_params == {} and ASTAFONTSM(1e-4, powers="fixed").fixed_params == {"sigma1": 0.95, "sigma2": 0.95}
    assert law.resolve({"p": 1.5, "sigma1": 0.95})["p"] == 1.5
    with pytest.raises(ParameterError) as exc:
        law.resolve({"p": 1.6})
    msg = str(exc.value)
    assert msg == "AFSTA-FONTSM: parameter p = 1.6 violates p in 1.5 <= x <= 1.5 (Eq. 8, Sec. 4.1; fixed at generation: option powers = fixed)"
    assert AFSTAFONTSM(1e-4).resolve({"p": 1.6})["p"] == 1.6  # the class's parameters are untouched
    assert [p.name for p in law.params if not p.tunable] == ["sigma1", "sigma2", "p"]
    def read(lw):  # the parameters the step's outputs and next state depend on
        b = lw.built()
        step = ca.vertcat(*b.function.call([b.z, b.w_vec, b.p_vec]))
        return {n for n in lw.params.names if ca.depends_on(step, b.p[n])}

    assert {"sigma1", "sigma2", "p"} <= read(AFSTAFONTSM(1e-4))
    assert read(law) and not read(law) & {"sigma1", "sigma2", "p"}, read(law)
    h = law_sources(law, "double").files[f"{KEY}.h"]
    assert "powers = fixed" in h
    assert re.search(r"double p; /\* power of the fixed-time term \(fixed at generation, not read by the step\).*"
                     r"fixed at generation: option powers = fixed.*p in 1\.5 <= x <= 1\.5 \*/", h)
    # an FMU of the fixed law refuses another value too: its C check and its range are the fixed value
    fmu = {v.name: v for v in fmu_spec(law, law_sources(law, "double").files).variables}
    assert fmu["p"].min == fmu["p"].max == "1.5" and "(1.5 <= v && v <= 1.5)" in fmu["p"].check, fmu["p"]


def test_paper_reading_is_unchanged_and_the_option_shows_only_when_set():
    assert AFSTAFONTSM.default_options()["powers"] == "pow"
    d = law_sources(AFSTAFONTSM(1e-4), "double").files
    assert "powers" not in d[f"{KEY}.h"] and d[f"{KEY}.c"].count("pow(") >= 3
    h = law_sources(AFSTAFONTSM(1e-4, powers="exp_log"), "double").files[f"{KEY}.h"]
    assert "powers = exp_log" in h


@pytest.mark.parametrize("cls", [AFSTAFONTSM, ASTAFONTSM])
def test_bad_powers_is_a_one_line_error(cls):
    with pytest.raises(ParameterError) as exc:
        cls(1e-4, powers="fast")
    msg = str(exc.value)
    assert "option powers = 'fast' violates powers in ('pow', 'exp_log', 'fixed')" in msg and "\n" not in msg


def test_translation_reads_exp_log_as_the_power():
    x, c = ca.SX.sym("x"), ca.SX.sym("c")
    X, C = sp.Symbol("x", real=True), sp.Symbol("c", positive=True)
    assert to_sympy(ca.exp(c * ca.log(ca.fabs(x))), [(x, X), (c, C)]) == sp.Abs(X) ** C
    assert to_sympy(ca.exp(c * ca.log(x)), [(x, X), (c, C)]) == sp.exp(C * sp.log(X))  # no |.|: not a power of a magnitude
    assert to_sympy(ca.exp(c * x), [(x, X), (c, C)]) == sp.exp(C * X)


def test_analysis_sees_through_exp_log():
    """Every condition of the proposed law reads the same with the exp_log reading as with pow: it applies
    (the analysis proves sig(s)^p and sig(e)^sigma_i in the graph) and passes or fails alike."""
    def results(**o):
        law = PDA.law(KEY, fractional="soe", **o)
        return [(r.name, r.passed, r.applies) for r in checked_conditions(law, law.params.defaults())]

    pw, el, fx = results(powers="pow"), results(powers="exp_log"), results(powers="fixed")
    assert el == pw and fx == pw
    assert all(a is not False for _, _, a in el), el


def test_fixed_exponents_keep_the_verdicts_of_a_baseline():
    """A law with sigma1, sigma2 fixed only (ASTA-FONTSM): every condition reads as with pow."""
    def results(**o):
        law = PDA.law("pda_asta_fontsm", **o)
        return [(r.name, r.passed, r.applies) for r in checked_conditions(law, law.params.defaults())]

    fx = results(powers="fixed")
    assert fx == results(powers="pow") and all(a is not False for _, _, a in fx), fx


def test_exp_log_c_is_bit_identical_and_close_to_pow():
    sc = next(s for s in PDA.scenarios() if KEY in s.laws and not s.law_options.get(KEY))
    base = sc.closed_loop(PDA, KEY)
    n = 1200
    runs = {}
    for pw in ("pow", "exp_log", "fixed"):
        law = AFSTAFONTSM(base.law.Ts, fractional="soe", powers=pw)
        cl = ClosedLoop(law, base.plant, n, {k: v[:n] for k, v in base.exo_dict.items()}, dist=base.dist[:n], x0=base.x0,
                        law_params=base.values, n_sub=base.n_sub)
        runs[pw] = (cl.run_reference(), run_c(cl))
    for pw, (ref, cc) in runs.items():
        assert compare(ref, cc)["bit_identical"], pw
        assert np.array_equal(ref.z_final, cc.z_final), pw
    u0 = runs["pow"][0]["u"]
    for pw in ("exp_log", "fixed"):
        u1 = runs[pw][0]["u"]
        assert not np.array_equal(u0, u1), pw  # the option reaches the graph
        assert np.max(np.abs(u1 - u0)) <= 1e-9 * np.max(np.abs(u0)), pw  # the same closed loop to rounding
