"""The summation order of the PDA laws' Grunwald-Letnikov dot products (option ``chains``,
``laws/blocks/fontsm.py``): part of the symbolic step, so the C stays bit-identical to its reference
for every order, and the sums agree with the one-chain (sequential) sum to rounding."""
import math

import numpy as np
import pytest

from smcgen.cases.pda.study import CASE as PDA
from smcgen.cbuild.compiled import run_c
from smcgen.codegen.generate import law_sources
from smcgen.core.params import ParameterError
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.laws.blocks.gl import gl_weights, split_dot
from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM

KEY = "pda_afsta_fontsm"
N = 1200


def _runs(chains_list):
    sc = next(s for s in PDA.scenarios() if KEY in s.laws and not s.law_options.get(KEY))
    base = sc.closed_loop(PDA, KEY)
    out = {}
    for c in chains_list:
        law = AFSTAFONTSM(base.law.Ts, chains=c)
        cl = ClosedLoop(law, base.plant, N, {k: v[:N] for k, v in base.exo_dict.items()}, dist=base.dist[:N], x0=base.x0,
                        law_params=base.values, n_sub=base.n_sub)
        out[c] = (cl.run_reference(), run_c(cl))
    return out


def test_chains_c_is_bit_identical_and_close_to_one_chain():
    runs = _runs((1, 4, 8))
    for c, (ref, cc) in runs.items():
        assert compare(ref, cc)["bit_identical"], f"chains = {c}"
        assert np.array_equal(ref.z_final, cc.z_final), f"chains = {c}"
    s1 = runs[1][0]["s"]
    for c in (4, 8):
        s = runs[c][0]["s"]
        assert not np.array_equal(s, s1), f"chains = {c} sums in the one-chain order"  # the option reaches the graph
        # same closed loop to rounding: the orders differ only in the last bits of each sum
        assert np.max(np.abs(s - s1)) <= 1e-9 * np.max(np.abs(s1))
        assert np.max(np.abs(runs[c][0]["u"] - runs[1][0]["u"])) <= 1e-9 * np.max(np.abs(runs[1][0]["u"]))


@pytest.mark.parametrize("parts", [1, 4, 8, 16])
def test_split_dot_with_more_chains_is_as_accurate(parts):
    """Every order is within the a-priori rounding bound of the exact sum (math.fsum) on 200 GL terms."""
    import casadi as ca

    rng = np.random.default_rng(parts)
    w = gl_weights(0.99, 200)
    v = rng.normal(size=200)
    x = ca.SX.sym("x", 200)
    got = float(ca.Function("f", [x], [split_dot(w, [x[i] for i in range(200)], parts)])(v))
    exact = math.fsum(float(a) * float(b) for a, b in zip(w, v))
    bound = 200 * 2.3e-16 * sum(abs(float(a) * float(b)) for a, b in zip(w, v))
    assert abs(got - exact) <= bound


def test_chains_option_in_header_and_errors():
    law = AFSTAFONTSM(1e-4, chains=8)
    h = law_sources(law, "double").files["pda_afsta_fontsm.h"]
    assert "chains = 8" in h
    assert "8 multiply-accumulate chain(s)" in law_sources(law, "double").files["pda_afsta_fontsm.c"]
    for bad in (0, 65, 2.0, True):
        with pytest.raises(ParameterError) as exc:
            AFSTAFONTSM(1e-4, chains=bad)
        msg = str(exc.value)
        assert f"chains = {bad!r} violates chains integer in [1, 64]" in msg and "\n" not in msg
    assert "chains" not in law_sources(AFSTAFONTSM(1e-4, fractional="soe"), "double").files["pda_afsta_fontsm.h"].split("*/")[0]
