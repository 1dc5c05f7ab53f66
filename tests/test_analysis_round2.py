"""The derived analysis, second round: computed paper relations, no fixed pass, no internal error, cache keys.

docs/equations.md#sall-analysis-round-two.  Every check here can fail: the relation helper is
given thresholds in each order, the informational lines are driven to their failing side, the
evidence that replaced a fixed ``True`` is fed a plant gain that does not exist.
"""
import math

import pytest
import sympy as sp

from smcgen.core.analysis import threshold_relation
from smcgen.laws.pda.analysis import gain_evidence


def test_threshold_relation_is_computed_in_each_direction():
    a, b = sp.symbols("a b", positive=True)
    assert threshold_relation(a + b, b + a) == "same"
    # x < a + b derived; the printed x < a excludes more: stronger (sufficient for the derived one)
    assert threshold_relation(a + b, a, side="upper") == "stronger"
    assert threshold_relation(a, a + b, side="upper") == "weaker"
    # x > a (derived) against the printed x > a + b: the printed excludes more
    assert threshold_relation(a, a + b, side="lower") == "stronger"
    c = sp.Symbol("c", real=True)
    assert threshold_relation(c, 1, side="upper") == "differs"  # sign of c - 1 unknown without values
    assert threshold_relation(c, 1, {"c": 3.0}, side="upper") == "stronger"
    assert threshold_relation(None, a).startswith("differs")
    assert threshold_relation(sp.nan, a).startswith("differs")


def test_plant_gain_evidence_fails_without_a_finite_gain():
    facts = {"order_ua": 2, "M_value": 0.5, "M": sp.Symbol("M")}
    assert gain_evidence(facts).applies
    assert not gain_evidence({**facts, "M_value": math.inf}).applies
    assert not gain_evidence({**facts, "M_value": 0.0}).applies
    assert not gain_evidence({**facts, "order_ua": 3}).applies


@pytest.fixture(scope="module")
def ann():
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
    return TDEANNGFOFTSMCMFIPIDC(2e-5, L=100)


def test_gtestd_reaching_time_is_informational_and_can_fail(ann):
    v = ann.resolve()
    ok = {c.name: c for c in ann.conditions(v)}
    rt = ok["reaching_time_bound"]
    assert rt.required is False and rt.passed and "informational" in rt.detail
    assert rt.paper_relation == "stronger"  # the printed kappa drops eta sigma_a,max from the margin
    big = {c.name: c for c in ann.conditions(v, {"sigma_a_max": 2 * v["kappa"] / v["eta"]})}
    assert not big["reaching_time_bound"].passed and math.isinf(big["reaching_time_bound"].value)
    assert not big["negative_definite"].passed
    assert ok["negative_definite"].paper_relation == "same"


def test_pda_step1_relation_names_the_dropped_terms():
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
    law = AFSTAFONTSM(1e-4, L=20)
    c = {c.name: c for c in law.conditions(law.resolve())}
    rel = c["reaching_step1"].paper_relation
    assert rel.startswith("differs") and "k1_hat" in rel and "omega" in rel
    assert c["P_positive_definite"].applies and c["tde_gain_ratio"].applies
