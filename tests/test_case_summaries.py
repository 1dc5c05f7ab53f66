"""The seed-001 and seed-002 tables read each run through per-run summaries (smcgen.pipeline.runstore.summarize).

Short runs of a few scenes stand for a report's runs: the tables computed with every summary new (a cold run),
then after one law's runs changed (an edited gain: new run keys for that law only) -- every summary computed
again reads only that law's runs, the others are reused -- and the tables then equal those of a cold run of the
edited runs.
"""
import sys
import uuid

import pytest

from smcgen.cbuild.compiled import run_c
from smcgen.pipeline.registry import all_cases
from smcgen.pipeline.runstore import CachedRuns


class SpyRuns(CachedRuns):
    """CachedRuns that remembers which runs each computed summary or plot set read."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._read, self.computed = {}, []

    def digest(self, what, ks, fn, parts):
        key = super().digest(what, ks, fn, parts)
        self._read[key] = list(ks)
        return key

    def cached(self, kind, key, compute):
        before = self.counts["computed"]
        value = super().cached(kind, key, compute)
        if self.counts["computed"] > before:
            self.computed.append(self._read[key])
        return value


def _edited(cl):
    """The loop with its first positive parameter 5 % larger (a gain edit)."""
    name = next(k for k, v in cl.values.items() if isinstance(v, float) and v > 0)
    return cl.replace(law_params={**cl.values, name: 1.05 * cl.values[name]})


@pytest.mark.parametrize("case_key, scenes, laws, edited, samples", [
    ("pda", ["step", "cos_T1", "load_const", "reach_s0_10", "reach_s0_200"],
     {"pda_msta_fontsm", "pda_afsta_fontsm", "pda_sta_reaching", "pda_msta1_reaching"}, "pda_msta_fontsm", 2000),
    ("fomr", ["case1", "case2"], {"fomr_tsmc_retuned", "fomr_fst_smc", "fomr_fst_smc_paper_hermite"}, "fomr_fst_smc", 1500),
])
def test_an_edited_law_recomputes_only_its_summaries(case_key, scenes, laws, edited, samples, monkeypatch):
    case = all_cases()[case_key]
    if case_key == "fomr":  # the Hermite scan at the printed tau_w only: its row is the run's (no full-length loops)
        monkeypatch.setattr(sys.modules[type(case).__module__], "HERMITE_TAU_W", (3e5,))
    by_key = {sc.key: sc for sc in case.scenarios()}
    runs, after = {}, {}
    for sk in scenes:
        for law in [k for k in by_key[sk].laws if k in laws]:  # a few laws: lean (the tables skip missing runs)
            cl = by_key[sk].closed_loop(case, law).truncated(samples)
            runs[(sk, law)] = run_c(cl)
            after[(sk, law)] = run_c(_edited(cl)) if law == edited else runs[(sk, law)]
    skip = tuple(sorted({type(case.law(e.key)).__module__ for e in case.law_entries()}))

    run_id = uuid.uuid4().hex  # run keys no earlier session stored summaries of

    def cached(ns, mapping, changed=()):
        keys = {k: f"{run_id}-{ns}-{'edited-' if k in changed else ''}{case_key}-{k[0]}-{k[1]}" for k in mapping}
        return SpyRuns(keys, lambda k: mapping[k], code="test", skip=skip)

    cold = cached("a", runs)
    tables = [t.as_dict() for t in case.tables(cold)]
    assert cold.counts["computed"] > len(runs)  # (a summary read twice in one table is reused the second time)
    if case_key == "pda":  # (fomr's trajectory rows cost seconds each: its tables once more would double the test)
        assert tables == [t.as_dict() for t in case.tables(runs)]  # the summaries are what the runs give directly

    mine = {k for k in runs if k[1] == edited}
    warm = cached("a", after, changed=mine)
    got = [t.as_dict() for t in case.tables(warm)]
    assert warm.computed, "the edited law's summaries are computed again"
    assert all(set(ks) <= mine for ks in warm.computed), warm.computed
    assert len(warm.computed) < cold.counts["computed"] and warm.counts["reused"] > cold.counts["reused"]
    assert got != tables  # the edit shows in the tables

    fresh = cached("b", after)
    assert got == [t.as_dict() for t in case.tables(fresh)]
    assert fresh.counts == cold.counts  # a cold run computes every summary
