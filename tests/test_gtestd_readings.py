"""Seed 000 network readings (Eqs. 42-48): the committed result file against a recomputed subset, the
README table against the file, and the findings the report states."""
from pathlib import Path

import numpy as np
import pytest

from smcgen.cases.gtestd import readings as R
from smcgen.core.reproduce import CODE_PATHS, flatten
from smcgen.cases.gtestd.study import CASE, PAPER_TABLE5

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def rows():
    return R.load_rows()


def test_file_holds_every_reading_once_in_order(rows):
    assert [r["key"] for r in rows] == [rd.key for rd in R.NETWORK_READINGS]
    assert [r["label"] for r in rows] == [rd.label for rd in R.NETWORK_READINGS]
    assert len({rd.key for rd in R.NETWORK_READINGS}) == len(R.NETWORK_READINGS)
    with pytest.raises(KeyError, match="R99"):
        R.reading("R99")


@pytest.mark.results
def test_subset_recomputed_matches_the_file(rows):
    """The default, the 4h^3 normaliser and W0 = 100, rerun now (generated C loops, Case II and III), against
    the file within each figure's measured tolerance (key ``reproduction`` of the file: 4 x the largest
    deviation over both glibc libm code paths and +1/-1/+2-ulp nudges of kappa, at least 1e-9)."""
    rec = R.load_reproduction()
    assert rec.variants[: len(CODE_PATHS)] == list(CODE_PATHS) and len(rec.variants) == len(CODE_PATHS) + 3
    bad = rec.mismatches(flatten(R.committed_subset(rows)), flatten(R.subset_figures()))
    assert not bad, "\n".join(bad)


def test_readme_table_is_generated_from_the_file(rows):
    assert R.markdown(rows) in (ROOT / "docs" / "results-gtestd.md").read_text()


def test_report_table_reads_the_file(rows):
    t = {t.key: t for t in CASE.tables({})}["gtestd_network_readings"]
    assert [r[0] for r in t.rows] == [r["key"] for r in rows]
    assert any("not Eqs. (42)-(48)" in n for n in t.notes) and any(R.COMMAND in n for n in t.notes)


def test_findings_the_report_states(rows):
    """docs/equations.md#s000-rbf-readings: the headline MAE is reproduced whatever the network does;
    no reading makes g0_hat bound the TDE error on more than a quarter of the samples."""
    by = {r["key"]: r["case2"] for r in rows}
    assert by["R0"]["mae"] == pytest.approx(PAPER_TABLE5["gtestd_tde_anngfoftsmc_mfipidc"][1], rel=0.05)
    assert abs(by["R1"]["mae"] - by["R0"]["mae"]) < 1e-3  # network off: the same MAE
    quiet = [m for k, m in by.items() if not m["diverged"] and m["g0_max"] <= 1.1e3 and k != "R29"]
    assert len(quiet) >= 15 and max(m["mae"] for m in quiet) - min(m["mae"] for m in quiet) < 1e-3
    assert by["R29"]["mae"] > 5 * by["R0"]["mae"]  # kappa/eta is what the MAE depends on
    assert max(m["frac_g0_bounds"] for m in by.values() if not m["diverged"]) < 0.25
    assert by["R0"]["g0_max"] < 1.0 < by["R0"]["Gt_p99"] / 1000.0  # g0_hat ~0.1 K/s against |G_tilde| ~8.5e3 K/s


def test_scene_metrics_on_a_diverged_run():
    class Run:  # a record whose error leaves the 1e3 K band at t = 1 s
        t = np.array([0.0, 1.0, 2.0])

        def diverged(self):
            return False

        def __getitem__(self, name):
            return np.array([0.0, 2e3, 5e4])

    assert R.scene_metrics(Run(), 2500.0, -2000.0, 2e-5) == {"diverged": True, "t_div": 1.0}
