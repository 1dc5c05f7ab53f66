"""The tools and the core name no case study: no case key, law key or paper-table reference in
smcgen/bench.py, sweep.py, tune.py, pil.py, prove.py, fmu.py, pytest_plugin.py or smcgen/core/.

The keys come from the registry, so a new case study is covered as soon as it is registered; what a
case study brings to a tool it declares itself (e.g. ``CaseStudy.benchmark``)."""
from __future__ import annotations

import re
from pathlib import Path

from smcgen.pipeline.registry import all_cases

ROOT = Path(__file__).resolve().parents[1]
TOOLS = [ROOT / "smcgen" / f for f in ("bench.py", "sweep.py", "tune.py", "pil.py", "prove.py", "fmu.py", "pytest_plugin.py")]
TOOLS += sorted((ROOT / "smcgen" / "core").glob("*.py"))
PAPER_TABLE = re.compile(r"(?i)\b(?:table|tab\.|fig\.|figure)\s*\d+|\bseed\s*00\d\b")


def _names() -> set[str]:
    names = set()
    for key, case in all_cases().items():
        names.add(key)
        names.update(e.key for e in case.law_entries())
    return names


def _pattern(names) -> re.Pattern:
    return re.compile(r"(?<![A-Za-z0-9_])(?:" + "|".join(sorted(map(re.escape, names), key=len, reverse=True)) + r")(?![A-Za-z0-9])")


def _hits(paths, names) -> list[str]:
    keys = _pattern(names)
    out = []
    for p in paths:
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if keys.search(line) or PAPER_TABLE.search(line):
                out.append(f"{p.relative_to(ROOT) if p.is_relative_to(ROOT) else p.name}:{i}: {line.strip()}")
    return out


def test_the_tools_and_the_core_name_no_case_study_law_or_paper_table():
    names = _names()
    assert {"gtestd", "pda", "fomr"} <= names and len(names) > 20  # the bundled case studies and their laws
    assert all(p.is_file() for p in TOOLS)
    assert _hits(TOOLS, names) == []


def test_the_check_finds_a_case_key_a_law_key_and_a_paper_table(tmp_path):
    names = _names()
    law = next(iter(sorted(n for n in names if "_" in n)))
    f = tmp_path / "tool.py"
    f.write_text(f'A = "{law}"\nB = 1  # see Table 3\nC = "pda"\nD = "update"\nE = "pdas"\nF = "seed 002"\n')
    assert [h.split(":")[1] for h in _hits([f], names)] == ["1", "2", "3", "6"]
