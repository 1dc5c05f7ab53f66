"""The generated law C is robust to its build.

* A build that would silently change the results is refused at compile time: ``-ffast-math`` and
  ``-ffinite-math-only`` (they reorder operations and let the compiler drop NaN tests) stop the
  compilation with an ``#error`` that names the flag.
* Every optimisation level gives the bits of ``-O2`` (under the documented ``-ffp-contract=off``):
  ``-O3`` and ``-Os`` replay the same inputs to the same outputs and statuses, NaN and out-of-range
  samples included.
* The NaN/Inf guard tests the bit pattern (``memcpy`` to an unsigned integer, exponent all ones),
  not ``x != x``.
"""
import ctypes

import numpy as np
import pytest

import _fw as fw
from _c_helpers import replay

KEYS = ["pda_afsta_fontsm", "fomr_fst_smc", "gtestd_tde_anngfoftsmc_mfipidc"]
N = 400


def _inputs(key, seed=0):
    """N input rows inside the declared ranges, with a NaN, an Inf and an out-of-range sample."""
    law = fw._law(key)
    rng = np.random.default_rng(seed)
    lo = np.array([law.input_ranges[s.name][0] for s in law.inputs])
    hi = np.array([law.input_ranges[s.name][1] for s in law.inputs])
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    W = mid + half * 0.01 * rng.standard_normal((N, law.nw))  # near the middle: the laws stay in their OK regime
    W[50, 0] = np.nan
    W[51, -1] = np.inf
    W[52, 0] = hi[0] + abs(hi[0]) + 1.0
    return W


def _lib(key, precision, opt):
    files = fw.driver_sources(key, precision)
    flags = [opt, *fw.EXACT_FLAGS, *(fw.FLOAT_FLAGS if precision == "float" else fw.STRICT_FLAGS)]
    b = fw.compile_c("gcc", files, flags, "shared", ["-lm"], name=f"drv_{key}_{precision}{opt}")
    return ctypes.CDLL(str(b.output))


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_unsafe_math_builds_are_refused(flag, precision):
    key = "pda_afsta_fontsm"
    files = dict(fw.law_files(key, precision))
    with pytest.raises(fw.CompileError, match=rf"#error.*built with {flag}"):
        fw.compile_c("gcc", files, ["-O3", flag, *fw.STRICT_FLAGS], "obj", name=f"refuse_{key}_{precision}{flag}")


def test_wider_evaluation_is_refused():
    """FLT_EVAL_METHOD != 0 (the x87 unit keeps intermediates in 80 bits) stops the build."""
    key = "fomr_fst_smc"
    files = dict(fw.law_files(key, "double"))
    files = {n: t.replace("#include <float.h>", "#include <float.h>\n#undef FLT_EVAL_METHOD\n#define FLT_EVAL_METHOD 2")
             for n, t in files.items()}
    with pytest.raises(fw.CompileError, match=r"#error.*FLT_EVAL_METHOD is not 0"):
        fw.compile_c("gcc", files, ["-O2", *fw.STRICT_FLAGS], "obj", name=f"refuse_{key}_flt_eval")


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("key", KEYS)
def test_every_optimisation_level_gives_the_bits_of_O2(key, precision):
    law = fw._law(key)
    W = _inputs(key)
    p = law.instance().p
    ref_out, ref_st = replay(_lib(key, precision, "-O2"), p, W, law.nout)
    assert ref_st[50] == 1 and ref_st[51] == 1 and ref_st[52] == 3  # the guard itself
    assert (ref_st == 0).sum() > N // 2
    for opt in ("-O3", "-Os"):
        out, st = replay(_lib(key, precision, opt), p, W, law.nout)
        assert np.array_equal(st, ref_st), (key, opt)
        assert np.array_equal(out.view(np.uint64), ref_out.view(np.uint64)), (key, opt)


def test_guard_reads_the_bit_pattern():
    text = dict(fw.law_files("pda_afsta_fontsm", "double"))["pda_afsta_fontsm.c"]
    assert "memcpy(&b, &x, sizeof b);" in text and "UINT64_C(0x7ff0000000000000)" in text
    assert "!= finite_" not in text and " - in->x)" not in text
    ftext = dict(fw.law_files("pda_afsta_fontsm", "float"))["pda_afsta_fontsm_f32.c"]
    assert "uint32_t b;" in ftext and "UINT32_C(0x7f800000)" in ftext
