"""The step's guard, in the Python reference and in the generated C.

* Status 0 means the state is finite: a step whose next state would hold a NaN/Inf commits nothing.
* Every input has a declared physical range; an input outside it is rejected (status 3) like a
  NaN, so a huge sample cannot enter a history, delay line, integral or network: no law latches and
  none is poisoned after one 1e100 / 1e300 sample or a +/-DBL_MAX burst longer than its memory.
* The ranges are overridable per law (option ``input_ranges``) and per instance (``LawInstance``,
  C fields ``in_min`` / ``in_max``), with one-line errors for bad ranges.
"""
import ctypes
import dataclasses
import math

import numpy as np
import pytest

import _fw as fw
from _c_helpers import LAWS, driver, replay

from smcgen.core.params import ParameterError, SmcgenError
from smcgen.core.symbolic import Signal

DBL_MAX = np.finfo(float).max


def _nominal(key):
    """The inputs of ``key`` at the first sample of its verified scene (plant output at x0, references)."""
    from smcgen.pipeline.registry import find_law
    from smcgen.pipeline.verify import law_scene

    case, _ = find_law(key)
    cl = law_scene(case, key).closed_loop(case, key)
    y = np.array(cl.plant.h(cl.x0, cl.theta)).ravel()
    return np.array([cl.exo[0, i] if kind == "exo" else y[i] for kind, i in cl.sources])


def _run(inst, W):
    """Statuses and outputs of ``inst`` stepped through the rows of ``W``."""
    st, out = [], []
    for w in W:
        out.append(list(inst.step_vector(w).values()))
        st.append(inst.status)
    return np.array(st), np.array(out)


def _msta_unlimited():
    """MSTA-FONTSM without voltage limits (with limits, anti-windup would hold omega here)."""
    from smcgen.pipeline.registry import find_law

    return find_law("pda_msta_fontsm")[1].factory(u_limits=None)


def test_status_ok_means_a_finite_state():
    """MSTA-FONTSM: xd_dot = 1e308 keeps every output finite (s = 1e308, u = 4e304) but overflows the
    super-twisting state omega (k4 s).  The step must not return 0 with that state: by default the
    value is out of range (3); with the range opened the result check catches it (2)."""
    law = _msta_unlimited()
    w0 = _nominal("pda_msta_fontsm")
    bad = w0.copy()
    bad[2] = 1e308  # xd_dot
    for opened in (False, True):
        inst = law.instance(input_ranges={"xd_dot": (-math.inf, math.inf)}) if opened else law.instance()
        inst.step_vector(w0)
        z = inst.z.copy()
        inst.step_vector(bad)
        assert inst.status != 0 or np.isfinite(inst.z).all(), "status 0 with a non-finite state"
        assert inst.status == (2 if opened else 3) and np.array_equal(inst.z, z)


def test_c_rejects_a_non_finite_next_state():
    """The same in the double C, with the range opened through the parameter struct (in_min/in_max)."""
    from smcgen.cbuild.firmware import driver_sources
    from smcgen.codegen.generate import law_sources

    law = _msta_unlimited()
    w0 = _nominal("pda_msta_fontsm")
    W = np.tile(w0, (6, 1))
    W[3, 2] = 1e308
    lo, hi = law.input_bounds({"xd_dot": (-math.inf, math.inf)})
    files = driver_sources(law, law_sources(law).files)
    lib = ctypes.CDLL(str(fw.compile_c("gcc", files, ["-O2", *fw.EXACT_FLAGS], "shared", ["-lm"], name="drv_msta_unlimited").output))
    out, status = replay(lib, law.instance().p, W, law.nout, bounds=(lo, hi))
    assert list(status) == [0, 0, 0, 2, 0, 0] and np.array_equal(out[3], out[2])
    ref_st, ref_out = _run(law.instance(input_ranges={"xd_dot": (-math.inf, math.inf)}), W)
    assert np.array_equal(status, ref_st) and np.array_equal(out, ref_out)


@pytest.mark.parametrize("key", LAWS)
def test_every_input_has_a_declared_range_with_a_reason(key):
    law = fw._law(key)
    for s in law.inputs:
        lo, hi = law.input_ranges[s.name]
        assert math.isfinite(lo) and math.isfinite(hi) and lo < hi, (key, s.name)
        assert len(law.input_range_reason(s.name)) > 10, (key, s.name)
    text = dict(fw.law_files(key, "double"))[fw.law_prefix(law) + ".h"]
    assert "in_min" in text and "STATUS_INPUT_OUT_OF_RANGE = 3" in text


def test_measurement_ranges_come_from_the_plants():
    from smcgen.models.fomr import FOMR
    from smcgen.models.gtestd import GTESTD
    from smcgen.models.pda import PDA

    for plant, key in ((GTESTD, "gtestd_tde_mfipidc"), (PDA, "pda_afsta_fontsm"), (FOMR, "fomr_fst_smc")):
        law = fw._law(key)
        for y in plant.outputs:
            assert y.range is not None and law.input_ranges[y.name] == y.range


@pytest.mark.parametrize("key,inp,value", [
    ("fomr_fst_smc", "beta", 1e100),  # was: status 0 once (delta_f = -2.5e233 held), then status 2 for good
    ("pda_afsta_fontsm", "x", 1e300),  # was: latched in status 2
    ("pda_msta_fontsm", "x", 1e300),
    ("gtestd_pid", "T1", 1e300),  # was: the integral poisoned, |alpha| ~ 4e294 until init
    ("gtestd_tde_mfipidc", "T1", 1e300),
])
def test_one_huge_sample_neither_latches_nor_poisons(key, inp, value):
    """After one huge sample the law continues exactly like the undisturbed law (Python reference)."""
    law = fw._law(key)
    w0 = _nominal(key)
    W = np.tile(w0, (60, 1))
    i = [s.name for s in law.inputs].index(inp)
    W[20, i] = value
    st, out = _run(law.instance(), W)
    clean_st, clean = _run(law.instance(), np.delete(W, 20, axis=0))
    assert st[20] != 0 and (st[21:] == 0).all(), st
    assert np.array_equal(out[21:], clean[20:])
    assert np.array_equal(out[20], out[19])  # the held outputs are those of the last OK step


@pytest.mark.parametrize("key", ["gtestd_tde_gtsmc_mfipidc", "gtestd_tde_anngfoftsmc_mfipidc"])
def test_dbl_max_burst_longer_than_the_delay_line_does_not_latch(key):
    """+/-DBL_MAX on every input for longer than the TDE delay line (500 samples) and the GL window:
    before, the law latched in status 2 from the moment the values reached the end of the line."""
    law = fw._law(key)
    start, end = 20, 20 + 1010
    W = np.tile(_nominal(key), (end + 30, 1))
    W[start:end] = np.random.default_rng(1).choice([-1.0, 1.0], size=(end - start, law.nw)) * DBL_MAX
    st, out = _run(law.instance(), W)
    assert (st[start:end] != 0).all() and (st[end:] == 0).all()
    assert np.isfinite(out).all()


def test_range_override_per_law_and_per_instance():
    from smcgen.laws.gtestd.tde_mfipidc import TDEMFIPIDC

    narrow = TDEMFIPIDC(2e-5, input_ranges={"T1": (250.0, 2000.0)})
    assert narrow.input_ranges["T1"] == (250.0, 2000.0) and narrow.input_ranges["T1_ref"] == (0.0, 4000.0)
    assert "input_ranges" in narrow.input_range_reason("T1")
    inst = narrow.instance()
    inst.step(T1=2500.0, T1_ref=300.0, T1_ref_dot=0.0)
    assert inst.status == inst.STATUS_INPUT_OUT_OF_RANGE
    wide = narrow.instance(input_ranges={"T1": (0.0, 3000.0)})
    wide.step(T1=2500.0, T1_ref=300.0, T1_ref_dot=0.0)
    assert wide.status == wide.STATUS_OK
    with pytest.raises(ParameterError, match=r"option input_ranges names unknown input 'T2'.*did you mean 'T1'"):
        TDEMFIPIDC(2e-5, input_ranges={"T2": (0.0, 1.0)}).input_ranges
    with pytest.raises(ParameterError, match=r"input_ranges\['T1'\]: range = \(5.0, 1.0\) violates lo < hi"):
        TDEMFIPIDC(2e-5, input_ranges={"T1": (5.0, 1.0)})
    with pytest.raises(SmcgenError, match=r"signal 'y': range = \(1.0, nan\) violates lo < hi"):
        Signal("y", range=(1.0, math.nan))


def test_c_default_ranges_and_per_instance_override():
    """The C rejects exactly where the reference does; in_min / in_max set per instance move the bound."""
    key = "gtestd_tde_mfipidc"
    law = fw._law(key)
    W = np.array([[300.0, 300.0, 0.0], [4000.0, 300.0, 0.0], [4001.0, 300.0, 0.0], [-0.5, 300.0, 0.0], [300.0, 300.0, 1e4]])
    _, status = replay(driver(key, "double"), law.instance().p, W, law.nout)
    assert list(status) == [0, 0, 3, 3, 0]
    lo, hi = law.input_bounds({"T1": (-1.0, 5000.0), "T1_ref_dot": (-1.0, 1.0)})
    _, status = replay(driver(key, "double"), law.instance().p, W, law.nout, bounds=(lo, hi))
    assert list(status) == [0, 0, 0, 0, 3]
    _, fstatus = replay(driver(key, "float"), law.instance().p, W, law.nout)
    assert list(fstatus) == [0, 0, 3, 3, 0]


def test_guarded_samples_stop_the_comparison_where_the_guard_rejects():
    """A diverging reference (paper PID gains, unfiltered derivative) is compared up to the first
    sample the guard rejects: T1 leaves its range before anything is NaN."""
    from smcgen.pipeline.registry import get_case

    case = get_case("gtestd")
    cl = case.scenario("hazard_pid_unfiltered").closed_loop(case, "gtestd_pid").truncated(200)
    ref = cl.run_reference()
    k = cl.guarded_samples(ref)
    w = cl.law_inputs(ref)
    assert 0 < k < cl.N and np.isfinite(w[k]).all() and not ((w[k] >= cl.in_min) & (w[k] <= cl.in_max)).all()
    from smcgen.cbuild.compiled import run_c

    c = run_c(cl)
    assert c.status == 3 and np.array_equal(c.out[:k], ref.out[:k])


def test_signal_range_is_optional_and_reported():
    sig = Signal("v", "m/s", "speed")
    assert sig.range is None
    rng = dataclasses.replace(sig, range=(0, 10), range_reason="why")
    assert rng.range == (0.0, 10.0)
