"""The committed tuning results of the case studies (cases/<paper>/tuned/<law>.json): one per law of
each comparison, in the format ``smcgen tune`` writes (re-run here with a tiny budget), produced with the
case's declared setup, with gains that pass every required condition of the law; and the case studies
run them on their ``*_tuned`` scenes."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smcgen import tune as T
from smcgen.core.reproduce import CODE_PATHS, flatten
from smcgen.pipeline.params import load_params
from smcgen.pipeline.registry import all_cases, get_case

COMPARISONS = {k: c for k, c in all_cases().items() if c.tuning_setup() is not None}
ITEMS = [(k, law) for k, c in COMPARISONS.items() for law in c.tuning_setup().laws]


def test_every_bundled_case_declares_a_comparison():
    assert {"gtestd", "pda", "fomr"} <= set(COMPARISONS)
    assert get_case("gtestd").tuning_cost == "mae" and get_case("pda").tuning_cost == "rmse" and get_case("fomr").tuning_cost == "mae"


@pytest.fixture(scope="module")
def fresh():
    """A tune of one comparison law with the declared setup but a tiny budget: the format to match."""
    spec = dataclasses.replace(T.comparison_specs("fomr")[1], budget=4)
    return T.tuned_document(T.tune(spec, workers=1))


@pytest.mark.parametrize("case_key, law_key", ITEMS)
def test_committed_result(case_key, law_key, fresh):
    case = COMPARISONS[case_key]
    setup = case.tuning_setup()
    path = case.tuned_dir / f"{law_key}.json"
    assert path.is_file(), f"missing {path}: run `smcgen tune --comparison {case_key}`"
    doc = case.tuned_document(law_key)
    assert set(doc) == set(fresh) == {"parameters", "tuning"}
    assert set(doc["tuning"]) == set(fresh["tuning"]) | {"reproduction"}  # the committed files carry measured tolerances
    assert "computed_on" in fresh["tuning"] and fresh["tuning"]["computed_on"]["cpu_flags"]  # a new run records its host
    assert set(doc["tuning"]["cost_breakdown"]) >= {"formula", "metric", "scenes", "status"}
    t = doc["tuning"]
    assert t["law"] == law_key and t["metric"] == setup.cost and t["budget"] == setup.budget and t["seed"] == setup.seed
    assert t["scenes"] == [f"{case_key}:{s}" for s in setup.scenes] and t["horizon"] == setup.horizon
    assert t["cost_breakdown"]["peak_limits"] == {n: v for n, v in setup.peak}
    assert t["evaluations"] == setup.budget and len([h for h in t["history"] if h.get("evaluation")]) == setup.budget
    assert t["status"] == "ok" and t["cost"] < T.FINITE_CAP and t["cost"] <= min(h["cost"] for h in t["history"] if h.get("evaluation"))
    law = case.law(law_key)
    pf = load_params(path, law)  # the --params loader reads it, every value checked against its conditions
    assert set(pf.values) == set(law.params.names) and pf.tuning["law"] == law_key
    resolved, failed = T.check_candidate(law, pf.values)
    assert resolved is not None and failed == [], failed


@pytest.mark.parametrize("case_key", sorted(COMPARISONS))
def test_tuned_scenes_run_the_committed_gains(case_key):
    case = COMPARISONS[case_key]
    setup = case.tuning_setup()
    tuned = {sc.key: sc for sc in case.scenarios() if sc.key.endswith("_tuned")}
    assert set(tuned) == {f"{s}_tuned" for s in setup.evaluate}
    for sc in tuned.values():
        assert not sc.verify and set(sc.laws) <= set(setup.laws)
        for key in sc.laws:
            cl = sc.closed_loop(case, key)
            doc = case.tuned_document(key)
            assert all(np.isclose(cl.values[k], doc["parameters"][k], rtol=0, atol=0) for k in doc["tuning"]["tuned"])


@pytest.mark.results
@pytest.mark.parametrize("case_key", sorted(COMPARISONS))
def test_committed_costs_are_reproduced(case_key):
    """Re-evaluating each committed tuned set with the declared setup gives its recorded cost and per-scene
    figures: the files are not stale (after a law or scene changes, `smcgen tune --comparison CASE` regenerates
    them). The tolerance of each figure is the one measured and recorded in the file (tuning.reproduction:
    4 x its largest deviation over both glibc libm code paths and +1/-1/+2-ulp nudges of the first tuned
    parameter, at least 1e-9; smcgen.core.reproduce), so the check holds on any x86-64 host."""
    bad = T.check_comparison(case_key)
    assert not bad, "\n".join(bad) + f"\nrun `smcgen tune --comparison {case_key}` (and --measure-tolerance)"


@pytest.mark.results
@pytest.mark.parametrize("case_key, law_key", ITEMS)
def test_committed_tolerances_were_measured(case_key, law_key):
    """Every figure of every committed set has a measured tolerance from both code paths and three nudges."""
    t = COMPARISONS[case_key].tuned_document(law_key)["tuning"]
    rec = T.comparison_reproduction(case_key, law_key)
    assert rec.variants[:2] == list(CODE_PATHS) and len(rec.variants) == len(CODE_PATHS) + 3
    floats = [k for k, v in flatten(T._figures(t["cost"], t["cost_breakdown"])).items() if isinstance(v, float)]
    assert "cost" in floats and set(floats) <= set(rec.rel_tol)
    assert rec.measured_on["cpu_flags"] and rec.measured_on["glibc"] and "computed_on" in t
