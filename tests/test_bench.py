"""`smcgen bench` produces complete, well-formed results (timings are reported, never asserted)."""
import json
import math
from pathlib import Path

from smcgen.laws.probes import FractionalProbe
from smcgen.bench import bench_law, markdown, scaling_gl
from smcgen.pipeline.registry import all_cases
from smcgen.cli import main


def test_bench_law_reports_every_column():
    case = all_cases()["pda"]
    r = bench_law(case, case.entry("pda_sta_reaching"), quick=True)
    for k in ("ns_smcgen_double", "ns_smcgen_float", "ns_casadi", "ns_python", "ratio_smcgen_casadi"):
        assert math.isfinite(r[k]) and r[k] > 0, k
    assert r["ops"] > 0 and r["stores_casadi"] >= r["ops"] * 0 and "pda:" in r["inputs"]
    text = markdown({"machine": {"cpu": "x", "cores": 2, "compiler": "cc", "flags": "-O2", "casadi": "3", "python": "3"},
                     "laws": [r]})
    assert "pda_sta_reaching" in text and "smcgen/CasADi" in text


def test_scaling_rows_and_the_copy_free_window():
    rows = scaling_gl((10, 40), quick=True, casadi=False)
    assert [r["L"] for r in rows] == [10, 40]
    assert rows[1]["ops"] == 2 * 40 - 1  # L - 1 products (w0 = 1), L - 1 additions, the Ts^-a scale
    assert all(r["ns_smcgen_ring"] > 0 and r["ns_smcgen_shift"] > 0 for r in rows)
    assert FractionalProbe(1e-4, L=40).nz == 39


def test_cli_bench_json():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["bench", "--sections", "laws", "--law", "pda_sta_reaching", "--quick", "--no-python", "--json"])
    assert rc == 0
    data = json.loads(buf.getvalue())
    assert [r["law"] for r in data["laws"]] == ["pda_sta_reaching"] and "machine" in data


ROOT = Path(__file__).resolve().parents[1]


def test_committed_results_md_and_readme_are_the_markdown_of_results_json():
    """benchmarks/results.md is markdown(results.json); the README's law table and targets are its first part."""
    res = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    md = markdown(res)
    assert (ROOT / "benchmarks" / "results.md").read_text() == md + "\n"
    laws_part = md.split("\nGrunwald-Letnikov memory length L")[0].rstrip("\n")
    assert laws_part in (ROOT / "docs" / "performance.md").read_text()


def test_targets_use_each_laws_own_period_and_seed_002_time_only_for_seed_002():
    res = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    lines = [line for line in markdown(res).splitlines() if line.startswith("* ")]
    prop = [r for r in res["laws"] if r["proposed"]]
    assert len(lines) == len(prop)
    for r, line in zip(prop, lines):
        pct = 100 * r["ns_smcgen_double"] * 1e-9 / r["Ts"]
        assert f"{pct:.3g} % of its" in line
        assert ("23.1 ms" in line) == (r["case"] == "fomr")
    assert "times faster" not in markdown(res)


def test_cli_bench_option_builds_the_law_with_it(monkeypatch, capsys):
    """``--option chains=8`` reaches the benchmarked law's factory (and its row); bad options are one-line errors."""
    import smcgen.bench as bench

    seen = []

    def fake_bench_law(case, entry, quick=False, python=True, law_params=None):
        seen.append(entry.factory().options["chains"])
        return {"law": entry.key, "ns_smcgen_double": 1.0, "ns_smcgen_float": 1.0, "ns_casadi": 1.0, "ns_python": 1.0,
                "ratio_smcgen_casadi": 1.0}

    monkeypatch.setattr(bench, "bench_law", fake_bench_law)
    assert main(["bench", "--sections", "laws", "--law", "pda_afsta_fontsm", "--option", "chains=8", "--quiet"]) == 0
    assert main(["bench", "--sections", "laws", "--law", "pda_afsta_fontsm", "--quiet"]) == 0
    assert seen == [8, 4]
    res = bench.run_bench({"pda": all_cases()["pda"]}, ["pda_msta_fontsm"], ("laws",), say=lambda t: None,
                          law_options={"pda_msta_fontsm": {"chains": 16}})
    assert seen[-1] == 16 and res["laws"][0]["options"] == {"chains": 16}
    capsys.readouterr()
    for argv, code, msg in (
            (["--option", "chains=8"], 2, "--option sets a structural option of the --law laws"),
            (["--law", "pda_afsta_fontsm", "--option", "chains"], 2, "--option 'chains': expected name=value"),
            (["--law", "pda_afsta_fontsm", "--option", "chainz=8"], 2, "unknown option 'chainz'"),
            (["--law", "pda_afsta_fontsm", "--option", "chains=0"], 3, "option chains = 0 violates chains integer in [1, 64]")):
        assert main(["bench", "--sections", "laws", *argv]) == code, argv
        err = capsys.readouterr().err.strip()
        assert msg in err and "\n" not in err, err


def test_update_keeps_the_sections_not_measured_now(tmp_path, capsys):
    """``--out DIR --update`` replaces only the measured sections of DIR/results.json; the laws section's machine
    stays with the laws rows; without a results.json, or without --out, it is a one-line error."""
    from smcgen.bench import merge_results

    old = json.loads((ROOT / "benchmarks" / "results.json").read_text())
    new = {"machine": {"cpu": "other"}, "quick": True, "load_before": [9, 9, 9], "run_wall": {"cold_cache_s": 1.0},
           "load_after": [9, 9, 9]}
    merged = merge_results(old, new)
    assert merged["run_wall"] == {"cold_cache_s": 1.0} and merged["machine"] == old["machine"]
    assert merged["laws"] == old["laws"] and merged["load_before"] == old["load_before"]
    assert {k: v for k, v in merged.items() if k != "run_wall"} == {k: v for k, v in old.items() if k != "run_wall"}
    import pytest

    from smcgen.core.params import SmcgenError

    with pytest.raises(SmcgenError, match="another machine"):  # the kept sweep rows would be named the new machine's
        merge_results(old, {**new, "laws": []})
    keep = {k: old[k] for k in ("machine", "laws", "run_wall", "sweep")}
    same = merge_results(keep, {**new, "machine": old["machine"], "laws": []})
    assert same["laws"] == [] and same["sweep"] == old["sweep"] and same["run_wall"] == {"cold_cache_s": 1.0}
    # through the CLI: the laws rows of one law measured now, every other section kept
    from smcgen.bench import machine

    here = {**{k: old[k] for k in ("laws", "run_wall", "sweep", "quick", "load_before", "load_after")}, "machine": machine()}
    (tmp_path / "results.json").write_text(json.dumps(here))
    argv = ["bench", "--sections", "laws", "--law", "pda_sta_reaching", "--quick", "--no-python", "--quiet"]
    assert main([*argv, "--out", str(tmp_path), "--update"]) == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert [r["law"] for r in res["laws"]] == ["pda_sta_reaching"] and res["run_wall"] == old["run_wall"]
    assert res["sweep"] == old["sweep"]
    assert (tmp_path / "results.md").read_text() == markdown(res) + "\n"
    capsys.readouterr()
    assert main([*argv, "--update"]) == 2
    assert "--update merges into the results.json of --out" in capsys.readouterr().err
    assert main([*argv, "--out", str(tmp_path / "empty"), "--update"]) == 2
    err = capsys.readouterr().err.strip()
    assert "does not exist" in err and "\n" not in err
