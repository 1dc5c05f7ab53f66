"""The stand-alone firmware examples under generated/<case>/ are fresh, build without Python
(make, gcc and clang, strict warnings) and print the Python reference's figures bit for bit."""
import shutil
import subprocess

import pytest

from smcgen.core.reproduce import CODE_PATHS, Reproduction, flatten
from smcgen.pipeline.firmware import example_figures, example_reference
from smcgen.pipeline.registry import all_cases
import _fw as fw

CASES = [k for k in all_cases() if fw.example_scene(all_cases()[k]) is not None]


@pytest.mark.parametrize("case", CASES)
def test_example_is_fresh(repo_root, case):
    for fn, text in fw.example_files(case):
        p = repo_root / "generated" / case / fn
        assert p.exists() and p.read_text() == text, f"{p} is stale: run 'python -m smcgen.pipeline.firmware'"


@pytest.mark.parametrize("cc", fw.HOST_CCS)
@pytest.mark.parametrize("case", CASES)
def test_example_builds_and_matches_reference(repo_root, tmp_path, case, cc):
    if not fw.have(cc):
        pytest.skip(f"{cc} is not installed (CI installs it: .ci/run)")
    if not fw.have("make"):
        pytest.skip("make is not installed")
    src = repo_root / "generated" / case
    laws = [f"{fw.law_prefix(fw._law(k))}.c" for k in fw.example_scene(all_cases()[case])[1]]
    missing = [f for f in laws if not (src / f).exists()]
    assert not missing, f"generated/{case} lacks {missing}: run 'smcgen generate all'"
    work = tmp_path / case
    shutil.copytree(src, work)
    r = subprocess.run(["make", "-s", "run", f"CC={cc}"], cwd=work, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert r.stderr.strip() == "", r.stderr  # warning-free (and -Werror)
    assert "all figures match the Python reference" in r.stdout
    assert "DIFFERENT" not in r.stdout
    n_fig = sum(1 for line in r.stdout.splitlines() if line.rstrip().endswith(" ok"))
    assert n_fig >= 4 * len(laws)


@pytest.mark.results
@pytest.mark.parametrize("case", CASES)
def test_example_reference_figures_are_reproduced(case):
    """The committed reference figures of the example (example_reference.json, which the example's C compares
    with) recomputed now, within each figure's measured tolerance (4 x the largest deviation over both glibc
    libm code paths and +1/-1/+2-ulp nudges of the plant's first initial state, at least 1e-9)."""
    doc = example_reference(case)
    assert doc is not None, f"{case}: no committed example_reference.json; run `python -m smcgen.pipeline.firmware --measure-tolerance`"
    rec = Reproduction.from_json(doc["reproduction"])
    assert rec.variants[: len(CODE_PATHS)] == list(CODE_PATHS) and doc["computed_on"]["cpu_flags"]
    bad = rec.mismatches(flatten(doc["figures"]), flatten(example_figures(case)))
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("case", CASES)
def test_example_makefile_builds_the_float_laws_for_the_m4f(repo_root, tmp_path, case):
    """``make m4f``: every committed float32 law of the case compiles for the Cortex-M4F, warning-free,
    and calls no double-precision helper or libm function (the FPU is single precision)."""
    if not fw.have(fw.M4F_CC):
        pytest.skip(f"{fw.M4F_CC} is not installed (CI installs it: .ci/run)")
    if not fw.have("make"):
        pytest.skip("make is not installed")
    src = repo_root / "generated" / case
    f32 = sorted(p.name for p in src.glob("*_f32.c"))
    assert len(f32) == len(list(src.glob("*_f32.h"))) == len([k for _, e in fw.generated_laws() for k in [e.key]
                                                              if k.startswith(case + "_")]), f32
    work = tmp_path / case
    shutil.copytree(src, work)
    r = subprocess.run(["make", "-s", "m4f"], cwd=work, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr.strip() == "", r.stdout[-3000:] + r.stderr[-3000:]
    for name in f32:
        obj = work / "m4f" / name.replace(".c", ".o")
        assert obj.exists(), obj
        assert not fw.double_precision_symbols(fw.undefined_symbols(obj, fw.M4F_CC)), name
