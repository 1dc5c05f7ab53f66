"""Every committed result file records its host and measured tolerances, and docs/reproducibility.md states
what was measured, generated from those records (docs/reproducibility.md, smcgen.core.reproduce)."""
import json
import math
from pathlib import Path

import pytest

from smcgen import tune as T
from smcgen.core.reproduce import CODE_PATHS, FACTOR, REL_FLOOR, Reproduction
from smcgen.pipeline.firmware import example_reference_path, example_scene
from smcgen.pipeline.registry import all_cases, get_case, is_bundled


def bundled_cases() -> list:
    """The keys of the bundled case studies (a model file another test loaded in this process is not one)."""
    return sorted(k for k, c in all_cases().items() if is_bundled(c))

ROOT = Path(__file__).resolve().parents[1]


def records() -> list[tuple[str, dict, Reproduction]]:
    """``(label, computed_on, record)`` of every committed result file, in a fixed order."""
    out = []
    for key in bundled_cases():
        case = get_case(key)
        if case.tuning_setup() is not None:
            for spec in T.comparison_specs(key):
                t = case.tuned_document(spec.law)["tuning"]
                out.append((f"{key}/tuned/{spec.law}.json", t["computed_on"], Reproduction.from_json(t["reproduction"])))
        for p in sorted(Path(case_dir(key)).glob("*.json")):
            doc = json.loads(p.read_text())
            if "reproduction" in doc:
                out.append((f"{key}/{p.name}", doc["computed_on"], Reproduction.from_json(doc["reproduction"])))
    return out


def case_dir(key: str) -> Path:
    return example_reference_path(key).parent


def summary(recs) -> str:
    """The measured table of docs/reproducibility.md."""
    lines = ["| result file | figures | above the floor | unstable | largest deviation | its figure | largest tolerance |",
             "|---|---:|---:|---:|---:|---|---:|"]
    for label, _, rec in recs:
        finite = {k: v for k, v in rec.max_deviation.items() if math.isfinite(v)}
        worst = max(finite, key=finite.get) if finite else "-"
        above = sum(1 for t in rec.rel_tol.values() if t is not None and t > REL_FLOOR)
        unstable = sum(1 for t in rec.rel_tol.values() if t is None)
        tols = [t for t in rec.rel_tol.values() if t is not None]
        lines.append(f"| `{label}` | {len(rec.rel_tol)} | {above} | {unstable} | {finite.get(worst, 0.0):.2g} | "
                     f"`{worst}` | {max(tols, default=REL_FLOOR):.2g} |")
    return "\n".join(lines) + "\n"


def test_every_result_file_has_a_record():
    recs = records()
    labels = [r[0] for r in recs]
    assert "gtestd/network_readings.json" in labels and "pda/plant_readings.json" in labels
    assert sum(1 for lab in labels if "/tuned/" in lab) == sum(len(T.comparison_specs(k)) for k in bundled_cases()
                                                              if get_case(k).tuning_setup() is not None)
    assert {k for k in bundled_cases() if example_scene(get_case(k)) is not None} <= {lab.split("/")[0] for lab in labels
                                                                                   if lab.endswith("example_reference.json")}
    for label, host, rec in recs:
        assert rec.variants[: len(CODE_PATHS)] == list(CODE_PATHS), label
        assert rec.measured_on["cpu_flags"] and rec.measured_on["glibc"], label
        assert host, label
        assert all(t is None or t >= REL_FLOOR for t in rec.rel_tol.values()), label
        assert all(t is None or t == pytest.approx(max(REL_FLOOR, FACTOR * rec.max_deviation[k]))
                   for k, t in rec.rel_tol.items()), label


def test_the_page_states_what_was_measured():
    expected = summary(records())
    page = (ROOT / "docs" / "reproducibility.md").read_text()
    assert expected in page, "docs/reproducibility.md: the measured table is stale; it should read\n" + expected
