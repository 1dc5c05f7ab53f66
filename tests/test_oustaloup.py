"""Oustaloup recursive approximation: accuracy against the exact operator, equality with its numpy form, C."""
import numpy as np
import pytest

from smcgen.laws.probes import FractionalProbe
from smcgen.bench import probe_inputs
from smcgen.laws.blocks.fractional import fractional_derivative
from smcgen.laws.blocks.oustaloup import frequency_response, oustaloup_accuracy, oustaloup_filter, oustaloup_sections
from smcgen.models.sliding_variable import SlidingVariable
from smcgen.core.params import ParameterError
from smcgen.core.simulate import ClosedLoop, compare
from smcgen.cbuild.compiled import run_c

BAND, TS = (1e-2, 1e3), 1e-4


def test_accuracy_against_the_exact_frequency_response():
    acc = {N: oustaloup_accuracy(0.5, N, BAND, TS, gl_L=2000) for N in (2, 6)}
    # inner decades [10 wb, wh/10]: the documented figures of `smcgen bench`
    assert acc[6]["max_gain_err_db_inner"] < 0.2 and acc[6]["max_phase_err_deg_inner"] < 3.5
    assert acc[2]["max_gain_err_db_inner"] > 1.0  # a low order ripples visibly
    # the mid-band point is exact up to the ripple; the gain follows |w|^a across the band
    w = np.array([1.0, 10.0])
    H = frequency_response(0.5, 8, BAND, TS, w)
    assert np.allclose(np.abs(H), w ** 0.5, rtol=0.01)
    assert np.allclose(np.degrees(np.angle(H)), 45.0, atol=3.0)


@pytest.mark.parametrize("a,tol", [(-0.3, 0.1), (0.5, 0.05)])
def test_time_response_close_to_grunwald_letnikov(a, tol):
    # GL with a 0.5 s memory truncates the integral's long tail; the derivative agrees more closely
    acc = oustaloup_accuracy(a, 8, BAND, TS, gl_L=5000)
    assert acc["rel_rms_vs_gl"] < tol, acc


def test_symbolic_block_equals_numpy_filter_bit_for_bit():
    law = FractionalProbe(TS, fractional="oustaloup", N=5, band=BAND)
    inst = law.instance()
    u = probe_inputs(300)[:, 0]
    y = np.array([inst.step(u=float(v))["y"] for v in u])
    assert np.array_equal(y, oustaloup_filter(u, 0.5, 5, BAND, TS))
    assert law.nz == 5 and law.step_function.n_instructions() < 80  # O(N), no memory window


def test_generated_c_closed_loop_is_bit_identical():
    law = FractionalProbe(1e-3, fractional="oustaloup", N=6, band=(1e-1, 1e2))
    N = 300
    cl = ClosedLoop(law, SlidingVariable(), N, {"u": probe_inputs(N)[:, 0]}, dist=np.zeros((N, 1)), x0=[0.0], n_sub=1)
    ref, c = cl.run_reference(), run_c(cl)
    assert compare(ref, c)["bit_identical"]
    assert np.array_equal(ref.z_final, c.z_final)


def test_parameter_conditions():
    with pytest.raises(ParameterError, match=r"order a = 1\.5 violates -1 < a < 1"):
        oustaloup_sections(1.5, 4, BAND, TS)
    with pytest.raises(ParameterError, match=r"violates wh < pi/Ts"):
        oustaloup_sections(0.5, 4, (1.0, 1e5), TS)
    with pytest.raises(ParameterError, match=r"violates 0 < wb < wh"):
        oustaloup_sections(0.5, 4, (10.0, 1.0), TS)
    with pytest.raises(ParameterError, match=r"method = 'rl' violates method in"):
        fractional_derivative(None, "x", 0.0, 0.5, method="rl")


def test_default_stays_grunwald_letnikov():
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC

    law = TDEANNGFOFTSMCMFIPIDC(2e-5)
    assert any(s.name == "gfoftsm_De_hist" and s.size == 999 for s in law.slots)
