"""The figures the documentation quotes from the committed tuned sets: each is the committed value rounded to
the digits it quotes, and it quotes no more digits than every measured libm code path and one-ulp nudge leave
unchanged (docs/reproducibility.md; the committed values themselves are reproduced by tests/test_tune_cases.py)."""
import math
import re
from pathlib import Path

import pytest

from smcgen import tune as T
from smcgen.pipeline.registry import get_case

ROOT = Path(__file__).resolve().parents[1]
# the fair-comparison tables: (case, marker before the table, law -> row label, cells checked: column -> (scene, error, scale))
TABLES = {
    "fomr": ("Fair comparison (`smcgen tune --comparison fomr`", {"fomr_tsmc": "TSMC", "fomr_dtsmc": "DTSMC", "fomr_fst_smc": "**FST-SMC + MFNN**"},
             {3: [("fomr:case1", "e_gamma", 1e4), ("fomr:case1", "e_beta", 1e4)],
              4: [("fomr:case2", "e_gamma", 1e4), ("fomr:case2", "e_beta", 1e4)]}),
    "pda": ("Fair comparison (`smcgen tune --comparison pda`", {"pda_msta_fontsm": "MSTA-FONTSM", "pda_amsta_fontsm": "AMSTA-FONTSM",
                                             "pda_asta_fontsm": "ASTA-FONTSM", "pda_afsta_fontsm": "**AFSTA-FONTSM**"},
            {2: [None, None, ("pda:cos_T2", "e", 1e3), ("pda:cos_T1", "e", 1e3)]}),  # mm -> um; Tr and the held-out step are not tuning figures
}
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def documents() -> list[Path]:
    return [ROOT / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))


def table_after(marker: str) -> tuple[Path, list[list[str]]]:
    """The first markdown table after ``marker`` in the README or a docs page: its body rows as cells."""
    for path in documents():
        text = path.read_text()
        i = text.find(marker)
        if i < 0:
            continue
        lines = text[i:].splitlines()
        start = next(k for k, ln in enumerate(lines) if ln.startswith("|"))
        rows = []
        for ln in lines[start + 2:]:
            if not ln.startswith("|"):
                break
            rows.append([c.strip() for c in ln.strip("|").split("|")])
        return path, rows
    raise AssertionError(f"no document quotes the table after {marker!r}")


def significant_digits(text: str) -> int:
    mant = text.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return max(1, len(mant))


def rounded(x: float, digits: int) -> float:
    return float(f"{x:.{digits - 1}e}")


@pytest.mark.results
@pytest.mark.parametrize("case_key", sorted(TABLES))
def test_quoted_tuned_figures_carry_their_stable_digits(case_key):
    marker, labels, columns = TABLES[case_key]
    path, rows = table_after(marker)
    by_label = {r[0]: r for r in rows}
    case = get_case(case_key)
    checked = 0
    for law, label in labels.items():
        assert label in by_label, f"{path.name}: no row {label!r} after {marker!r}"
        t = case.tuned_document(law)["tuning"]
        rec = T.comparison_reproduction(case_key, law)
        for col, figures in columns.items():
            quoted = NUMBER.findall(by_label[label][col])
            assert len(quoted) == len(figures), (label, by_label[label][col])
            for q, fig in zip(quoted, figures):
                if fig is None:
                    continue
                scene, err, scale = fig
                value = scale * t["cost_breakdown"]["scenes"][scene]["errors"][err]
                stable = rec.digits(f"cost_breakdown.scenes.{scene}.errors.{err}", 6)
                d = significant_digits(q)
                assert d <= stable, (f"{path.name}: {label} {scene} {err} quoted as {q} ({d} digits) but only {stable} are stable "
                                     f"across libm code paths (largest deviation "
                                     f"{rec.max_deviation[f'cost_breakdown.scenes.{scene}.errors.{err}']:.2g})")
                assert math.isclose(float(q), rounded(value, d), rel_tol=1e-12), \
                    f"{path.name}: {label} {scene} {err} quoted as {q}, committed {value!r} rounds to {rounded(value, d):.{d}g}"
                checked += 1
    assert checked == sum(len([f for f in figs if f]) for figs in columns.values()) * len(labels)


def test_digit_counting():
    assert [significant_digits(s) for s in ("0.06507", "0.020", "530.1", "2.527e-04", "0.000310", "16")] == [4, 2, 4, 4, 3, 2]
    assert rounded(0.065071, 3) == 0.0651 and rounded(0.0201, 2) == 0.02
