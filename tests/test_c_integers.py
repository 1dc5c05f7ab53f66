"""Integers where integers belong in the generated law C (C99).

* The sample counter is a ``uint32_t`` that saturates at ``UINT32_MAX`` (the reference's counter
  saturates at 2^32 - 1 too), advanced in integer arithmetic; near the cap the C and the reference
  agree value for value.
* A truth value (comparison, not, and, or) is an ``int`` flag, converted to the real type only where
  a real is needed; the step never stores a flag as a double.
* The step returns ``<law>_status_t``, an enum of the four statuses.
"""
import re

import numpy as np
import pytest

import _fw as fw
from _c_helpers import LAWS

from smcgen.cbuild.compiled import CompiledLoop
from smcgen.codegen.spec import COUNTER_MAX, counter_slots


def _files(key, precision="double"):
    law = fw._law(key)
    prefix = fw.law_prefix(law, precision)
    files = dict(fw.law_files(key, precision))
    return law, prefix, files[prefix + ".h"], files[prefix + ".c"]


@pytest.mark.parametrize("key", LAWS)
def test_status_enum_flags_and_counter(key):
    law, prefix, h, c = _files(key)
    assert re.search(rf"typedef enum \{{.*{prefix.upper()}_STATUS_INPUT_OUT_OF_RANGE = 3\s*\}} {prefix}_status_t;", h, re.S)
    assert f"{prefix}_status_t {prefix}_step(" in h and f"{prefix}_status_t {prefix}_step(" in c
    assert not re.search(r"#define \w+_STATUS_", h)
    # no truth value computed as a double
    assert not re.search(r"\(\((double|float)\)\([^;]*(<|>|==|!=|&&|\|\||!\()", c), "a flag printed as a real"
    for name in counter_slots(law):
        assert re.search(rf"^\s*uint32_t {name};", h, re.M)
        assert f"st->{name} = (st->{name} < UINT32_MAX) ? (uint32_t)(st->{name} + 1u) : st->{name};" in c
        assert "UINT32_MAX" in h  # the stated saturation


def test_every_fractional_or_tde_law_has_an_integer_counter():
    counted = [k for k in LAWS if "k" in [s.name for s in fw._law(k).slots]]
    assert counted and all(counter_slots(fw._law(k)) == ["k"] for k in counted)


def test_flags_are_ints():
    _, _, _, c = _files("pda_afsta_fontsm")
    assert re.search(r"const int aw_k1_hat = \(t\d+ \|\| t\d+\);", c)
    assert re.search(r"const int t\d+ = \(2\.0 <= \(\(double\)st->k\)\);", c)


def test_counter_saturates_like_the_reference():
    """From k = 2^32 - 4, eight steps: the C counter stops at UINT32_MAX exactly as the reference's,
    and every other value of the memory, every output and the plant state stay bit-identical to it."""
    from smcgen.pipeline.registry import find_law

    key = "pda_afsta_fontsm"
    case, _ = find_law(key)
    cl = fw.law_scene(case, key).closed_loop(case, key).truncated(8)
    law = cl.law
    names = [s.name for s in law.slots]
    off = sum(s.size for s in law.slots[: names.index("k")])
    z0 = cl.z0.copy()
    z0[off] = COUNTER_MAX - 4
    cl.z0 = z0
    ref = cl.run_reference()
    res = CompiledLoop(cl).run(cl)
    assert ref.z_final[off] == COUNTER_MAX and res.z_final[off] == COUNTER_MAX
    assert np.array_equal(res.z_final, ref.z_final)
    assert np.array_equal(res.out, ref.out) and np.array_equal(res.x, ref.x)
