"""Every bundled law (the registry's list): the verdict never depends on the cache.

docs/equations.md#sall-analysis-round-two.  The in-process half of tests/test_analysis_fuzz.py: each bundled law's
conditions (``inspect_law``) on a cold cache (a new cache folder, nothing in memory) and again with the derivation
read back from the disk cache must give the same verdicts; the laws that pass as bundled must still pass.
"""
import pytest

import smcgen.core.analysis as analysis

from test_analysis_fuzz import verdict


# every bundled law (from the registry), each cold then warm; these passed as bundled before and must still
PASSING = ["gtestd_pid_retuned", "gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_gfoftsmc_mfipidc",
           "gtestd_tde_anngfoftsmc_mfipidc", "pda_msta_fontsm", "pda_amsta_fontsm_literal", "pda_asta_fontsm_literal",
           "pda_sta_reaching", "pda_fsta_reaching", "fomr_tsmc_retuned", "fomr_fst_smc_nomfnn"]


def bundled_laws() -> list:
    """Every law of every bundled case study, as the registry lists them."""
    from smcgen.pipeline.registry import all_cases, is_bundled
    return [e.key for c in all_cases().values() if is_bundled(c) for e in c.law_entries()]


def test_every_bundled_law_is_covered():
    laws = bundled_laws()
    assert set(PASSING) <= set(laws) and len(laws) == len(set(laws)) >= 26


@pytest.fixture(scope="module")
def bundled_cache(tmp_path_factory):
    cache = tmp_path_factory.mktemp("bundled_cache")
    cache.chmod(0o700)
    return cache


@pytest.mark.parametrize("name", bundled_laws())
def test_bundled_law_same_verdict_on_cold_and_warm_cache(name, bundled_cache, monkeypatch):
    from smcgen.pipeline.inspect import inspect_law
    monkeypatch.setenv("SMCGEN_CACHE", str(bundled_cache))
    analysis._CACHE.clear()
    cold = inspect_law(name, {})
    analysis._CACHE.clear()  # nothing in memory: the derivation is read back from the disk cache
    warm = inspect_law(name, {})
    assert "conditions" in cold and verdict(cold) == verdict(warm)
    if name in PASSING:
        assert cold["all_required_pass"], [c["name"] for c in cold["conditions"] if c["required"] and not c["passed"]]
