"""Robustness of every generated step function.

* Fuzz: 100 000 calls per law and precision with random and adversarial inputs (NaN, +/-Inf, huge,
  subnormal, signed zeros, the ends of the accepted ranges, measurement == reference so that e = 0
  and s = 0 exactly, long constant runs), every other phase of 2000 calls with randomly scaled gains,
  under AddressSanitizer + UndefinedBehaviorSanitizer (+ float-divide-by-zero), aborting on the first
  report.  The harness checks after every call: status in {OK, NONFINITE_INPUT (exactly when an
  input is NaN/Inf), INPUT_OUT_OF_RANGE (exactly when a finite input is outside its range),
  NONFINITE_RESULT}; a non-OK step leaves the state byte for byte unchanged and returns the previous
  outputs; every output is finite; after an OK step every value of the state is finite.  Bursts of
  huge values must leave the state untouched, and after a burst of extreme in-range values the law
  is OK again within its longest memory.
* The Python reference (LawInstance) mirrors the guard: on an adversarial sequence the double C and
  the reference agree bit for bit, statuses included.
* Anti-windup of the limited GTESTD laws.
"""
import math
import os
import re
import subprocess

import numpy as np
import pytest

import _fw as fw

from _c_helpers import LAWS, driver, parallel, replay

CC = "gcc"  # ASan + UBSan (+ float-divide-by-zero); gcc builds the sanitised harness twice as fast as clang
# Every law, in both precisions, is OK again after every burst of in-range extremes.  (Without the MFNN's
# projection box, fomr_fst_smc learned varpi5 ~ 1e12 from such a burst and its float step then overflowed
# for good: 3 of 25 bursts latched it until <law>_init.)
CASES = [(k, p) for k in LAWS for p in ("double", "float")]


@pytest.fixture(scope="module")
def fuzz_runs():
    def build_and_run(item):
        key, prec = item
        b = fw.compile_c(CC, fw.fuzz_source(key, prec), [*fw.SANITIZE_FLAGS, *fw.EXACT_FLAGS, *fw.FLOAT_FLAGS], "exe", ["-lm"],
                         name=f"fuzz_{key}_{prec}")
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=0:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
        return subprocess.run([str(b.output)], capture_output=True, text=True, env=env, timeout=300)

    return parallel(build_and_run, CASES)


@pytest.mark.parametrize("key,precision", CASES)
def test_fuzz_under_sanitizers(fuzz_runs, key, precision):
    r = fuzz_runs[(key, precision)]
    assert r.returncode == 0, f"{key} ({precision}): exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-4000:]}"
    assert "runtime error" not in r.stderr and "Sanitizer" not in r.stderr, r.stderr[-4000:]
    m = re.search(r"calls (\d+) ok (\d+) nonfinite_input (\d+) nonfinite_result (\d+) out_of_range (\d+) resets (\d+) "
                  r"param_sets (\d+) bursts (\d+) max_recovery (\d+) extreme_latched (\d+) state_violations (\d+) "
                  r"burst_violations (\d+) violations (\d+)", r.stdout)
    assert m, r.stdout
    calls, ok, nin, nres, nrange, _, psets, bursts, recovery, xlatched, sviol, bviol, viol = map(int, m.groups())
    assert calls == fw.FUZZ_CALLS >= 100_000 and ok + nin + nres + nrange == calls and viol == 0
    assert sviol == 0, f"{key} ({precision}): {sviol} OK steps left a non-finite value in the state"
    assert bviol == 0, f"{key} ({precision}): {bviol} huge bursts changed the state"  # huge values never enter
    assert recovery <= fw.longest_memory(fw._law(key))
    assert xlatched == 0, f"{key} ({precision}): not OK again after {xlatched} bursts of in-range extremes"
    assert ok >= 1000 and nin > 0.05 * calls and nrange > 0.05 * calls  # the valid and the guarded paths are exercised
    assert psets >= 20 and bursts >= 20  # varied parameter structs and bursts happened


def _adversarial_inputs(law, n=400, seed=3):
    """Values inside each input's range (around its middle; 300 +- 50 where unbounded) with NaN,
    +/-Inf, huge (out of range), zeros, subnormals, equal inputs and repeats mixed in."""
    rng = np.random.default_rng(seed)
    nw = law.nw
    lo, hi = law.input_bounds()
    finite = np.isfinite(lo) & np.isfinite(hi)
    mid = np.where(finite, 0.5 * (np.where(finite, lo, 0) + np.where(finite, hi, 0)), 300.0)
    scale = np.where(finite, (np.where(finite, hi, 1) - np.where(finite, lo, 0)) / 20.0, 50.0)
    W = rng.normal(size=(n, nw)) * scale + mid
    specials = [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, -0.0, 1e-310]
    for k in range(n):
        c = k % 10
        if c == 3:
            W[k, rng.integers(nw)] = specials[rng.integers(len(specials))]
        elif c == 6 and nw > 1:
            W[k, 1] = W[k, 0]  # equal measurement and reference: e = 0
        elif c == 8:
            W[k] = W[k - 1]
    return W


@pytest.mark.parametrize("key", LAWS)
def test_c_matches_python_reference_on_nonfinite_inputs(key):
    law = fw._law(key)
    inst = law.instance()
    W = _adversarial_inputs(law)
    out, status = replay(driver(key, "double"), inst.p, W, law.nout)
    ref, ref_status = [], []
    for w in W:
        ref.append(list(inst.step_vector(w).values()))
        ref_status.append(inst.status)
    ref = np.array(ref)
    assert np.array_equal(status, np.array(ref_status)), (status, ref_status)
    assert {0, 1, 3} <= set(ref_status)
    same = (out == ref) | (np.isnan(out) & np.isnan(ref))
    assert same.all(), f"{key}: C and Python reference differ at samples {np.flatnonzero(~same.all(axis=1))[:10]}"
    assert np.isfinite(out).all()


def test_python_guard_holds_outputs_and_state():
    from smcgen.laws.gtestd.tde_mfipidc import TDEMFIPIDC

    inst = TDEMFIPIDC(2e-5).instance()
    a = inst.step(T1=300.0, T1_ref=301.0, T1_ref_dot=1.0)
    z = inst.z.copy()
    b = inst.step(T1=math.nan, T1_ref=301.0, T1_ref_dot=1.0)
    assert inst.status == inst.STATUS_NONFINITE_INPUT and b == a and np.array_equal(inst.z, z)
    c = inst.step(T1=-1e308, T1_ref=1e308, T1_ref_dot=1.0)  # outside the declared ranges
    assert inst.status == inst.STATUS_INPUT_OUT_OF_RANGE and c == a and np.array_equal(inst.z, z)
    inst.step(T1=300.0, T1_ref=301.0, T1_ref_dot=1.0)
    assert inst.status == inst.STATUS_OK and not np.array_equal(inst.z, z)
    wide = TDEMFIPIDC(2e-5).instance(input_ranges={"T1": (-math.inf, math.inf), "T1_ref": (-math.inf, math.inf)})
    a = wide.step(T1=300.0, T1_ref=301.0, T1_ref_dot=1.0)
    z = wide.z.copy()
    c = wide.step(T1=-1e308, T1_ref=1e308, T1_ref_dot=1.0)  # accepted; e overflows to inf: the result is not finite
    assert wide.status == wide.STATUS_NONFINITE_RESULT and c == a and np.array_equal(wide.z, z)


def test_anti_windup_when_alpha_is_limited():
    """With 0 <= alpha <= pi the integrals and the RBF weights stop growing while the limit is active."""
    from smcgen.cases.gtestd.study import CASE

    N = 10000
    for key, slot in (("gtestd_pid_retuned", "int_e"), ("gtestd_tde_mfipidc", "int_e"), ("gtestd_tde_anngfoftsmc_mfipidc", "W_hat")):
        final = {}
        for limited in (False, True):
            sc = CASE.scenario("case2_limited" if limited else "case2")
            cl = fw.short_loop(CASE, sc, key, N)
            law = cl.law
            assert (law.options["alpha_limits"] is not None) == limited
            # the reference closed loop, keeping its final law state
            n = cl.CHUNK
            f = cl._chunk_function(cl._cl_function, n)
            x, z, alpha = cl.x0, cl.z0, []
            for k in range(0, N, n):
                xs, z, rec = f(x, z, cl.exo[k:k + n].T, cl.dist[k:k + n].T, cl.p, cl.theta)
                x = np.array(xs)[:, -1]
                alpha.append(np.array(rec)[cl.plant.ny])
            z_last = np.array(z).ravel()
            alpha = np.concatenate(alpha)
            names = [s.name for s in law.slots]
            off = sum(s.size for s in law.slots[: names.index(slot)])
            size = law.slots[names.index(slot)].size
            final[limited] = float(np.max(np.abs(z_last[off:off + size])))
            if limited:
                assert alpha.min() >= 0.0 and alpha.max() <= math.pi
                assert np.mean((alpha <= 0.0) | (alpha >= math.pi)) > 0.5  # the limit is active most of the time
        assert final[True] < 0.5 * final[False], f"{key}: {slot} = {final[True]} with limits vs {final[False]} without"


@pytest.mark.parametrize("key", LAWS)
@pytest.mark.parametrize("precision", ["double", "float"])
def test_zero_error_and_zero_sliding_variable_stay_finite(key, precision):
    """Inputs that make e = 0 and s = 0 exactly (every input equal, from the initial state): no
    division by zero, no NaN from fractional powers |e|^a or |s|^a; every step is OK."""
    law = fw._law(key)
    lib = driver(key, precision)
    lo, hi = law.input_bounds()
    for value in (0.0, 0.05, 300.0):
        value = min(max(value, lo.max()), hi.min())  # inside every input's range
        W = np.full((600, law.nw), value)
        out, status = replay(lib, law.instance().p, W, law.nout)
        assert (status == 0).all(), (value, np.flatnonzero(status)[:5])
        assert np.isfinite(out).all()


def test_zero_bspline_width_is_refused():
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import WIDTHS, TDEANNGFOFTSMCMFIPIDC
    from smcgen.core.params import ParameterError

    w = WIDTHS.copy()
    w[2] = 0.0
    with pytest.raises(ParameterError, match=r"widths h = .* violate h_i > 0 \(Eq\. 47\)"):
        TDEANNGFOFTSMCMFIPIDC(2e-5, widths=w).step_function
