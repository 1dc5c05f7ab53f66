"""Ring-buffer layout and loop printing of history slots: the generated C stays bit-identical to the reference."""
import numpy as np
import pytest

from smcgen.laws.probes import FractionalProbe
from smcgen.bench import probe_inputs
from smcgen.cbuild.compiler import STRICT_FLAGS, compile_check
from smcgen.codegen.generate import is_shift_register, law_sources, ring_slots
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
from smcgen.models.sliding_variable import SlidingVariable
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.cbuild.compiled import run_c


def _probe_loop(L=50, N=400, **options):
    law = FractionalProbe(1e-3, L=L, **options)
    u = probe_inputs(N)[:, 0]
    return ClosedLoop(law, SlidingVariable(), N, {"u": u}, dist=np.zeros((N, 1)), x0=[0.0], n_sub=1)


def test_shift_registers_are_detected_structurally():
    law = TDEANNGFOFTSMCMFIPIDC(2e-5)
    slots = {s.name: s for s in law.slots}
    assert set(ring_slots(law)) == {"tde_y", "tde_u", "gfoftsm_De_hist"}
    assert not is_shift_register(slots["W_hat"])  # adaptive weights: every element updated
    assert not is_shift_register(slots["k"])  # a scalar
    gen = law_sources(law)
    h = gen.files[f"{law.name}.h"]
    assert "double tde_y[1000];" in h and "int tde_y_head;" in h  # 2 x 500 mirrored + head
    assert "double gfoftsm_De_hist[1998];" in h
    assert gen.ring_slots == ("gfoftsm_De_hist", "tde_u", "tde_y")
    c = gen.files[f"{law.name}.c"]
    assert "multiply-accumulate" in c and "for (int" in c  # the GL dot product is a loop
    for api in ("_params_default(", "_init(", "_step("):
        assert law.name + api in h


def test_ring_buffer_closed_loop_is_bit_identical_and_state_matches():
    cl = _probe_loop(L=50, N=400)  # the window wraps 8 times
    ref, c = cl.run_reference(), run_c(cl)
    d = compare(ref, c)
    assert d["bit_identical"], d
    assert np.array_equal(ref.z_final, c.z_final)  # the struct, read back in the reference's order


def test_state_loaded_from_z0_is_laid_out_in_the_ring():
    cl = _probe_loop(L=20, N=200)
    cl.z0 = np.random.default_rng(4).normal(size=cl.law.nz)  # not what <law>_init would give
    ref, c = cl.run_reference(), run_c(cl)
    assert compare(ref, c)["bit_identical"]
    assert np.array_equal(ref.z_final, c.z_final)


@pytest.mark.parametrize("L", [2, 3, 9, 33])  # no ring (L-1 < 4), short chains (no loop), remainders
def test_short_and_odd_memories(L):
    cl = _probe_loop(L=L, N=120)
    ref, c = cl.run_reference(), run_c(cl)
    assert compare(ref, c)["bit_identical"], L
    assert np.array_equal(ref.z_final, c.z_final)


def test_proposed_law_state_after_wrapping_windows():
    from smcgen.cases.gtestd.study import CASE

    cl = CASE.scenario("case2").closed_loop(CASE, "gtestd_tde_anngfoftsmc_mfipidc")
    N = 2500  # TDE lines of 500 wrap 5 times, the GL window of 999 twice
    cl = ClosedLoop(cl.law, cl.plant, N, {k: v[:N] for k, v in cl.exo_dict.items()}, dist=cl.dist[:N], x0=cl.x0,
                    law_params=cl.values, n_sub=cl.n_sub)
    ref, c = cl.run_reference(), run_c(cl)
    assert compare(ref, c)["bit_identical"]
    assert np.array_equal(ref.z_final, c.z_final)


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("ring,loops", [(True, True), (False, True), (True, False), (False, False)])
def test_layout_variants_compile_warning_free(precision, ring, loops):
    law = FractionalProbe(1e-3, L=40)
    gen = law_sources(law, precision, ring_buffers=ring, loops=loops)
    r = compile_check(gen.files, list(STRICT_FLAGS) + ["-O2"])
    assert r.returncode == 0, r.stderr
    c = gen.files[[k for k in gen.files if k.endswith(".c")][0]]
    assert ("for (int" in c) == loops
    assert ("_head" in c) == ring
