"""smcgen.core.reproduce: host records, measured tolerances and the check of a re-computation
against a committed result (docs/reproducibility.md)."""
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from smcgen.core import reproduce as R
from smcgen.core.params import SmcgenError


def test_host_record_names_cpu_flags_glibc_and_libraries():
    rec = R.host_record()
    assert rec["cpu"] and set(rec["cpu_flags"]) == {"sse4_2", "avx", "avx2", "fma", "avx512f"}
    assert rec["glibc"].startswith("glibc ") and all(rec[k] not in ("", "not installed") for k in ("numpy", "scipy", "casadi"))


def test_code_paths_reach_the_child_and_change_glibc_choice():
    """The tunable is read by the child's glibc; the record of the child says which path it ran."""
    for name, env in R.CODE_PATHS.items():
        got = R.run_in_path("smcgen.core.reproduce:host_record", {}, env)
        assert got["glibc_tunables"] == env.get("GLIBC_TUNABLES", ""), name


def test_nudge_and_relative_deviation():
    assert R.nudge(1.0, 1) == math.nextafter(1.0, 2.0) and R.nudge(1.0, -2) < R.nudge(1.0, -1) < 1.0 and R.nudge(3.0, 0) == 3.0
    assert R.relative_deviation(2.0, 2.0) == 0.0 and R.relative_deviation(1.0, 1.1) == pytest.approx(0.1 / 1.1)
    assert R.relative_deviation(float("nan"), 1.0) == math.inf and R.relative_deviation(float("inf"), float("inf")) == 0.0


def test_stable_digits():
    assert [R.stable_digits(t) for t in (1e-9, 9e-4, 1e-3, 0.02, 0.5)] == [4, 3, 3, 1, 1]


def _record(tol, dev):
    return R.Reproduction(tol, dev, ["a", "b"], {"cpu": "test cpu"}, "test")


def test_check_fails_outside_the_tolerance_and_names_its_origin():
    rec = _record({"x": 4e-3, "y": None}, {"x": 1e-3, "y": math.inf})
    assert rec.mismatches({"x": 1.0, "y": 2.0, "n": 3}, {"x": 1.003, "y": 7.0, "n": 3}) == []
    bad = rec.mismatches({"x": 1.0, "y": 2.0, "n": 3}, {"x": 1.005, "y": float("nan"), "n": 4})
    by = {line.split(":", 1)[0]: line for line in bad}
    assert sorted(by) == ["n", "x", "y"]
    assert "tolerance 0.004" in by["x"] and "largest deviation 0.001" in by["x"] and "test cpu" in by["x"]
    assert "unstable" in by["y"] and "n: recomputed 4 != committed 3" == by["n"]
    assert "floor" in rec.mismatches({"z": 1.0}, {"z": 1.0 + 1e-8})[0]  # not measured: the floor applies
    assert rec.mismatches({"x": 1.0}, {"x": 1.0, "extra": 2.0})  # a changed set of figures is a mismatch


def test_record_round_trip_and_stale_factor():
    rec = _record({"x": 4e-3}, {"x": 1e-3})
    back = R.Reproduction.from_json(rec.to_json())
    assert back.rel_tol == rec.rel_tol and back.max_deviation == rec.max_deviation
    doc = rec.to_json()
    doc["factor"] = 2.0
    with pytest.raises(SmcgenError, match="factor 2.0"):
        R.Reproduction.from_json(doc)


def chaotic(perturb: int = 0) -> dict:
    """A logistic map at r = 3.9 from x0 nudged by ``perturb`` ulps: chaos amplifies the last bit."""
    x = R.nudge(0.3, perturb)
    for _ in range(100):
        x = 3.9 * x * (1.0 - x)
    return {"chaotic": x, "smooth": math.exp(R.nudge(0.3, perturb)), "label": "map"}


def test_measure_tells_a_chaotic_figure_from_a_smooth_one(monkeypatch):
    here = str(Path(__file__).parent)
    monkeypatch.setenv("PYTHONPATH", here + os.pathsep + os.environ.get("PYTHONPATH", ""))
    committed = chaotic(0)
    rec = R.measure("test_reproduce:chaotic", {}, committed, perturbations=(1, -1))
    assert rec.variants[: len(R.CODE_PATHS)] == list(R.CODE_PATHS) and len(rec.variants) == len(R.CODE_PATHS) + 2
    assert rec.max_deviation["chaotic"] > 1e-3 and rec.rel_tol["chaotic"] == pytest.approx(R.FACTOR * rec.max_deviation["chaotic"])
    assert rec.max_deviation["smooth"] < 1e-15 and rec.rel_tol["smooth"] == R.REL_FLOOR
    assert "label" not in rec.rel_tol


def test_a_failing_child_is_an_error():
    with pytest.raises(SmcgenError, match="failed"):
        R.run_in_path("smcgen.core.reproduce:no_such_function", {}, {})


if __name__ == "__main__":  # the measuring children import this module by name
    sys.exit(subprocess.call([sys.executable, "-m", "pytest", __file__]))
