"""SOE-GL operator (laws/blocks/soe.py, fractional.soe_derivative): fit, accuracy against the exact GL
sum, bit-identical C, option plumbing and argument errors.

Error measure of the operator output (``test_output_matches_exact_gl``): over the 1e5 samples of a
seeded broadband input (sines at 2, 17, 130, 900 Hz + white noise), ``max_k |y_soe(k) - y_gl(k)|``
divided by the RMS of the exact GL output ``y_gl``; asserted <= 1e-6, and <= the a-priori bound
``tol * sum_(j >= J0) |w_j| * max |u| * Ts^-a`` that (S6) implies (plus rounding).
"""
import math

import numpy as np
import pytest

from smcgen.bench import broadband_inputs, probe_inputs
from smcgen.cases.gtestd.study import CASE as GTESTD
from smcgen.cases.pda.study import CASE as PDA
from smcgen.cbuild.compiled import run_c
from smcgen.core.params import ParameterError
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.laws.blocks.fractional import fractional_derivative
from smcgen.laws.blocks.gl import gl_weights
from smcgen.laws.blocks.soe import SOE, SOE_M_MAX, soe_fit
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
from smcgen.laws.probes import FractionalProbe
from smcgen.models.sliding_variable import SlidingVariable

TS = 1e-4
N_SAMPLES = 100_000


def _loop(law, u):
    n = len(u)
    return ClosedLoop(law, SlidingVariable(), n, {"u": u}, dist=np.zeros((n, 1)), x0=[0.0], n_sub=1)


@pytest.mark.parametrize("a", [0.3, 0.5, 0.9, -0.5])
@pytest.mark.parametrize("L", [100, 1000, 10000, None])
def test_fit_meets_tolerance_on_every_lag(a, L):
    fit = soe_fit(a, 16, L, 1e-7)
    assert 1 <= fit.M <= SOE_M_MAX
    N = L if L else fit.N
    w = gl_weights(a, N)[16:] if N <= 20000 else None
    if w is not None:  # independent recomputation of (S6) from the stored double constants
        n = np.arange(len(w), dtype=float)
        approx = sum(c * np.exp(n * math.log(r)) for c, r in zip(fit.c, fit.r))
        assert np.max(np.abs(approx / w - 1.0)) <= 1e-7
    assert fit.max_rel_err <= 1e-7
    assert all(0.0 < r < 1.0 for r in fit.r)
    assert fit.cancellation < 1.5  # no large coefficients of opposite signs


def _exact_gl_at(u, a, L, ks):
    """Direct sums ``sum_j w_j u[k - j]`` over the window (or the whole history) at the indices ``ks``."""
    w = gl_weights(a, L if L else len(u))
    return np.array([np.dot(w[: min(k + 1, len(w))], u[k::-1][: min(k + 1, len(w))]) for k in ks]) * TS ** (-a)


@pytest.mark.parametrize("a", [0.3, 0.5, 0.9, -0.5])
@pytest.mark.parametrize("L", [100, 1000, 10000, None])
def test_output_matches_exact_gl(a, L):
    spec = SOE(memory="window" if L else "infinite")
    law = FractionalProbe(TS, order=a, L=L or 1000, fractional=spec)
    u = broadband_inputs(N_SAMPLES, TS)
    y = run_c(_loop(law, u)).out[:, 0]  # the C is bit-identical to the reference (tests below)
    if L:
        ks = np.arange(N_SAMPLES)
        gl = np.convolve(u, gl_weights(a, L))[:N_SAMPLES] * TS ** (-a)
    else:  # whole history: direct sums at every 40th sample and the last 500 (longest histories)
        ks = np.unique(np.concatenate([np.arange(0, N_SAMPLES, 40), np.arange(N_SAMPLES - 500, N_SAMPLES)]))
        gl = _exact_gl_at(u, a, None, ks)
    err = np.max(np.abs(y[ks] - gl))
    rms = np.sqrt(np.mean(gl**2))
    assert err / rms <= 1e-6, (err / rms, a, L)
    fit = soe_fit(a, 16, L, spec.tol)
    tail = np.sum(np.abs(gl_weights(a, L if L else N_SAMPLES)[16:]))
    bound = spec.tol * tail * np.max(np.abs(u)) * TS ** (-a)
    assert err <= bound + 1e-12 * np.max(np.abs(gl)), (err, bound)
    assert fit.M <= SOE_M_MAX


def test_window_variant_equals_truncated_gl_not_full_history():
    """The window operator forgets the sample leaving the L-window (Eq. S4): a unit impulse stops
    contributing exactly after L samples, the infinite-memory one keeps the tail."""
    L = 40
    u = np.zeros(200)
    u[0] = 1.0
    yw = run_c(_loop(FractionalProbe(TS, order=0.5, L=L, fractional=SOE()), u)).out[:, 0]
    yi = run_c(_loop(FractionalProbe(TS, order=0.5, L=L, fractional=SOE(memory="infinite")), u)).out[:, 0]
    w = gl_weights(0.5, 200) * TS ** (-0.5)
    assert np.max(np.abs(yw[:L] - w[:L])) <= 1e-7 * np.max(np.abs(w[16:L])) * 2 + 1e-12
    assert np.max(np.abs(yw[L:])) <= 1e-12 * np.max(np.abs(w))  # rounding only
    assert np.all(np.abs(yi[L:] / w[L:] - 1.0) <= 1e-7 * 1.01)


@pytest.mark.parametrize("memory,L,N", [("window", 100, 700), ("window", 33, 400), ("infinite", 100, 700)])
def test_c_is_bit_identical_to_reference(memory, L, N):
    law = FractionalProbe(TS, order=0.5, L=L, fractional=SOE(memory=memory))
    cl = _loop(law, probe_inputs(N)[:, 0])  # the delay line (a ring buffer) wraps several times
    ref, c = cl.run_reference(), run_c(cl)
    assert compare(ref, c)["bit_identical"]
    assert np.array_equal(ref.z_final, c.z_final)


def test_proposed_gtestd_law_with_soe_surface_is_bit_identical():
    base = GTESTD.scenario("case2").closed_loop(GTESTD, "gtestd_tde_anngfoftsmc_mfipidc")
    N = 1500
    for spec in (SOE(memory="infinite"), "soe"):
        law = TDEANNGFOFTSMCMFIPIDC(2e-5, fractional=spec)
        assert any(s.name == "gfoftsm_De_soe" for s in law.slots)
        cl = ClosedLoop(law, base.plant, N, {k: v[:N] for k, v in base.exo_dict.items()}, dist=base.dist[:N], x0=base.x0,
                        law_params=base.values, n_sub=base.n_sub)
        ref, c = cl.run_reference(), run_c(cl)
        assert compare(ref, c)["bit_identical"]


def test_pda_fontsm_with_soe_is_bit_identical_and_close_to_gl():
    class AFSTAFONTSMSOE(AFSTAFONTSM):
        @classmethod
        def default_options(cls):
            return {**super().default_options(), "fractional": "soe"}

    key = "pda_afsta_fontsm"
    sc = next(s for s in PDA.scenarios() if key in s.laws and not s.law_options.get(key))
    base = sc.closed_loop(PDA, key)
    N = 1200
    runs = {}
    for tag, law in (("gl", base.law), ("soe", AFSTAFONTSMSOE(base.law.Ts))):
        cl = ClosedLoop(law, base.plant, N, {k: v[:N] for k, v in base.exo_dict.items()}, dist=base.dist[:N], x0=base.x0,
                        law_params=base.values, n_sub=base.n_sub)
        runs[tag] = (cl.run_reference(), run_c(cl))
    ref, c = runs["soe"]
    assert compare(ref, c)["bit_identical"]
    names = {s.name for s in AFSTAFONTSMSOE(base.law.Ts).slots}
    assert {"fontsm_f1_l1_soe", "fontsm_f1_l1p1_soe", "fontsm_f2_l2m1_soe", "fontsm_f2_l2_soe"} <= names
    u_gl, u_soe = runs["gl"][1]["u"], c["u"]  # same L = 200 window: the closed loops agree closely
    assert np.max(np.abs(u_soe - u_gl)) <= 1e-6 * np.max(np.abs(u_gl))


def test_default_laws_stay_gl():
    for law in (TDEANNGFOFTSMCMFIPIDC(2e-5), AFSTAFONTSM(1e-4)):
        assert not any(s.name.endswith("_soe") for s in law.slots)


@pytest.mark.parametrize("kwargs,match", [
    ({"J0": 0}, r"parameter J0 = 0 violates J0 integer >= 1"),
    ({"J0": 2.5}, r"parameter J0 = 2.5 violates J0 integer >= 1"),
    ({"tol": 0.0}, r"parameter tol = 0.0 violates 1e-10 <= tol <= 0.01"),
    ({"tol": math.nan}, r"parameter tol = nan violates"),
    ({"memory": "short"}, r"parameter memory = 'short' violates memory in \('window', 'infinite'\)"),
    ({"M_max": 33}, r"parameter M_max = 33 violates 1 <= M_max <= 32"),
    ({"M_max": 0}, r"parameter M_max = 0 violates 1 <= M_max <= 32"),
    ({"horizon": 10}, r"parameter horizon = 10 violates horizon integer > J0 = 16"),
])
def test_bad_settings_are_one_line_parameter_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match) as ei:
        SOE(**kwargs)
    assert "\n" not in str(ei.value)


@pytest.mark.parametrize("args,match", [
    ((0.5, 16, 10), r"parameter L = 10 violates L integer > J0 = 16"),
    ((0.5, 16, 16), r"parameter L = 16 violates L integer > J0 = 16"),
    ((0.5, 16, 100.5), r"parameter L = 100.5 violates L integer > J0 = 16"),
    ((1.0, 16, 100), r"parameter a = 1.0 violates a not an integer"),
    ((-1.5, 16, 100), r"parameter a = -1.5 violates a > -1"),
    ((1.5, 1, 100), r"parameter J0 = 1 violates J0 > a = 1.5"),
])
def test_bad_fit_arguments(args, match):
    with pytest.raises(ParameterError, match=match) as ei:
        soe_fit(*args)
    assert "\n" not in str(ei.value)


def test_unreachable_tolerance_names_the_error_reached():
    with pytest.raises(ParameterError, match=r"parameter tol = 1e-10 violates tol >= .* M = 3 exponentials") as ei:
        soe_fit(0.5, 16, 1000, 1e-10, M_max=3)
    assert "\n" not in str(ei.value)


def test_bad_method_and_law_options():
    with pytest.raises(ParameterError, match=r"option fractional = 'soe2' violates fractional in \('gl', 'oustaloup', 'soe'\)"):
        TDEANNGFOFTSMCMFIPIDC(2e-5, fractional="soe2")
    with pytest.raises(ParameterError, match=r"parameter L = 10 violates L integer > J0 = 16"):
        TDEANNGFOFTSMCMFIPIDC(2e-5, fractional="soe", L=10).step_function
    with pytest.raises(ParameterError, match=r"method = 'x' violates method in"):
        fractional_derivative(None, "d", None, 0.5, method="x")


def test_fits_are_cached_and_deterministic():
    f1 = soe_fit(0.5, 16, 1000, 1e-7)
    assert soe_fit(0.5, 16, 1000, 1e-7) is f1
    soe_fit.cache_clear()
    f2 = soe_fit(0.5, 16, 1000, 1e-7)
    assert f2 is not f1 and f2.c == f1.c and f2.r == f1.r
