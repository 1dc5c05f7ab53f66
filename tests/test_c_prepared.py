"""Prepared parameters: the step computes nothing that depends on the parameters only.

Every operation of a law's step whose operands are parameters and constants is hoisted into
``<law>_prepare`` (``st->pre``, computed by ``<law>_init``).  Checked on the step graph with
CasADi's own dependency analysis (every operation left in the step depends on the state or the
inputs), on the printed C (no statement of the step reads only parameters, prepared values and
literals) and for the bits (the C replays the Python reference exactly, statuses included).
"""
import re

import casadi as ca
import numpy as np
import pytest

import _fw as fw
from _c_helpers import LAWS, driver, replay

from smcgen.codegen.c_printer import CConfig
from smcgen.codegen.spec import law_spec

STATEMENT = re.compile(r"^\s*const (?:double|float|int) (\w+) = (.*);$")


def _spec(key, precision="double", prepare=True):
    return law_spec(fw._law(key), precision, prepare=prepare)


@pytest.mark.parametrize("key", LAWS)
def test_no_parameter_only_operation_is_left_in_the_step(key):
    law = fw._law(key)
    f = law.step_function
    spec, printed = _spec(key)
    sx = f.instructions_sx()
    zw = {ca.SX(s).element_hash() for i in (0, 1) for s in ca.symvar(f.sx_in(i))}
    for k in printed.emitted:  # every printed operation reads the state or an input
        assert any(s.element_hash() in zw for s in ca.symvar(sx[k])), (key, k, str(sx[k])[:200])
    # the hoisted values are exactly the parameter-only ones the step needs, and depend on p only
    p_hashes = {ca.SX(s).element_hash() for s in ca.symvar(f.sx_in(2))}
    for e in printed.prepared_exprs:
        assert ca.symvar(e) and all(s.element_hash() in p_hashes for s in ca.symvar(e))
    assert len(spec.prepared.fields) == len(printed.prepared)


@pytest.mark.parametrize("key", LAWS)
def test_printed_step_reads_parameters_only_as_loads(key):
    """In the C text: no statement of the step body is computed from parameters, prepared values
    and literals alone."""
    spec, _ = _spec(key)
    for line in spec.step.terms:
        m = STATEMENT.match(line)
        if not m:
            continue
        rhs = m.group(2)
        rest = re.sub(r"st->pre\.\w+|p->\w+(\.\w+)?|\b\d+(\.\d*)?(e[-+]?\d+)?f?\b|\b(pow|fabs|sqrt|exp|log|fmin|fmax|"
                      r"tanh|sin|cos|atan2|double|float|int)f?\b|[-+*/()?:<>=!&|,\s]", "", rhs)
        assert rest, f"{key}: a parameter-only statement in the step: {line.strip()}"


def test_hoisting_takes_the_operations_out_of_the_step():
    """AFSTA-FONTSM: pow(eps1, p - 1/2) and eta1 / sqrt 2 were computed at every step."""
    on, pon = _spec("pda_afsta_fontsm")
    off, poff = _spec("pda_afsta_fontsm", prepare=False)
    body = "\n".join(on.step.terms)
    assert "pow(p->eps1" not in body and "p->eta1 / 1.4142135623730951" not in body
    assert "pow(p->eps1" in "\n".join(on.prepared.lines) and "p->eta1 / 1.4142135623730951" in "\n".join(on.prepared.lines)
    assert pon.n_operations + on.prepared.n_operations == poff.n_operations
    assert pon.n_operations < poff.n_operations and not off.prepared.fields


@pytest.mark.parametrize("key", ["pda_afsta_fontsm", "gtestd_tde_anngfoftsmc_mfipidc", "fomr_fst_smc", "gtestd_pid"])
def test_prepared_c_replays_the_reference_bit_for_bit(key):
    law = fw._law(key)
    inst = law.instance()
    rng = np.random.default_rng(3)
    lo = np.array([law.input_ranges[s.name][0] for s in law.inputs])
    hi = np.array([law.input_ranges[s.name][1] for s in law.inputs])
    W = (lo + hi) / 2 + (hi - lo) / 2 * 0.01 * rng.standard_normal((300, law.nw))
    out, st = replay(driver(key, "double"), inst.p, W, law.nout)
    ref_out, ref_st = [], []
    for w in W:
        ref_out.append(list(inst.step_vector(w).values()))
        ref_st.append(inst.status)
    assert np.array_equal(st, np.array(ref_st)) and (st == 0).sum() > 150
    assert np.array_equal(out.view(np.uint64), np.array(ref_out).view(np.uint64))


def test_prepare_is_declared_and_called_by_init():
    for key in LAWS:
        law = fw._law(key)
        prefix = fw.law_prefix(law)
        files = dict(fw.law_files(key, "double"))
        h, c = files[prefix + ".h"], files[prefix + ".c"]
        assert f"void {prefix}_prepare(const {prefix}_params_t *p, {prefix}_prepared_t *pp);" in h
        assert f"{prefix}_prepared_t pre;" in h
        init = c[c.index(f"void {prefix}_init("):]
        assert f"{prefix}_prepare(p, &st->pre);" in init[: init.index("\n}\n")]


def test_float_build_is_prepared_too():
    spec, printed = law_spec(fw._law("pda_afsta_fontsm"), "float")
    assert spec.prepared.fields and "powf(p->eps1" in "\n".join(spec.prepared.lines)
    assert CConfig("float").real == spec.real
