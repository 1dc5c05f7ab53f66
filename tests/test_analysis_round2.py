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


def test_renamed_subclass_picks_its_form_from_the_structure(tmp_path, monkeypatch):
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
    from smcgen.laws.pda.msta_fontsm import MSTAFONTSM
    import smcgen.core.analysis as analysis

    class MyController(MSTAFONTSM):  # no name of a paper's law: the form comes from analysis_class
        pass

    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    monkeypatch.setenv("SMCGEN_CACHE", str(cache))
    analysis._CACHE.clear()
    law = MyController(1e-4, L=20)
    c = {c.name: c for c in analysis.checked_conditions(law, law.resolve())}
    assert c["closed_loop_surface"].applies and c["closed_loop_surface"].passed
    # the class is part of the cache key: the renamed copy and the original do not share an entry
    from smcgen.core.analysis import law_key
    assert law_key(law) != law_key(MSTAFONTSM(1e-4, L=20))
    assert law_key(AFSTAFONTSM(1e-4, L=20)) != law_key(AFSTAFONTSM(1e-4, L=20, k3_placement="outside"))


def test_unbounded_lyapunov_bound_is_a_failed_condition_not_an_internal_error(monkeypatch):
    import casadi as ca
    import smcgen.laws.blocks.switching as switching_mod
    from smcgen.core.analysis import checked_conditions
    from smcgen.core.mathview import items
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
    monkeypatch.setattr(switching_mod, "sign", ca.tanh)  # the seed-000 Lyapunov bound no longer applies
    law = TDEANNGFOFTSMCMFIPIDC(2e-5, L=100)
    c = {c.name: c for c in checked_conditions(law, law.resolve())}
    assert not c["negative_definite"].passed and c["negative_definite"].applies is False
    text = [m.text() for m in items(law) if m.name == "Lyapunov bound (derived)"]
    assert text and "no bound" in text[0]


def test_nan_value_fails_and_a_broken_analysis_is_one_failed_condition():
    from smcgen.core.analysis import checked_conditions
    from smcgen.core.law import CheckResult
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    class NaNLaw(TDESlidingMode):
        def conditions(self, values, assumptions=None):
            return [CheckResult("x", "x < 1", "", True, value=float("nan"), bound=1.0)]

    class Broken(TDESlidingMode):
        def conditions(self, values, assumptions=None):
            raise TypeError("invalid NaN comparison")

    law = NaNLaw(1e-3, output="y", order=1, control="u")
    (c,) = checked_conditions(law, law.resolve())
    assert not c.passed and "NaN" in c.detail
    law = Broken(1e-3, output="y", order=1, control="u")
    (c,) = checked_conditions(law, law.resolve())
    assert c.name == "analysis" and not c.passed and c.applies is False and "invalid NaN comparison" in c.detail
