"""`smcgen run` reuses a report section only while nothing it depends on changed.

A user's model with two laws (the dc_motor example and a second law with other gains) is reported
with an empty result cache, again with nothing changed (every section reused, the figures identical
to the cold run's), then after editing one thing a section depends on -- a law's gain default, the
plant's equations, a scene's signal, the code that simulates, the code that tabulates, a library
version -- counting the sections computed again.
"""
import json

import numpy as np
import pytest

from smcgen.cli import main
from smcgen.cbuild import compiled
from smcgen.pipeline import sections

SECOND_LAW = '''
LAWS.append(TDESlidingMode(
    TS, name="dc_motor_smc_b", title="DC motor TDE sliding-mode position control (second gains)",
    output="theta", order=2, control="V", unit="rad", u_limits=(-12.0, 12.0),
    gains={"chi": 1500.0, "lam": 15.0, "kappa": 150.0, "Delta": 0.5},
    assume={"chi_plant": 1250.0, "G_tilde_max": 50.0, "s0": 15.0},
    input_ranges={"theta": THETA_RANGE, "theta_ref": THETA_RANGE, "theta_ref_dot": (-1e3, 1e3),
                  "theta_ref_ddot": (-1e6, 1e6)},
))
'''


@pytest.fixture
def model(tmp_path, repo_root, monkeypatch):
    monkeypatch.setenv("SMCGEN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("SMCGEN_JOBS", "1")  # the sections in this process: the monkeypatched keys apply
    src = (repo_root / "examples" / "dc_motor.py").read_text()
    path = tmp_path / "motor.py"
    path.write_text(src.replace("HORIZON = 1.0", "HORIZON = 0.3") + SECOND_LAW)
    return path


def _run(model, out, *extra):
    # each `smcgen` command is a new process; here the model file is edited between runs of one process,
    # so the libraries this process loaded for the old file's loops are forgotten
    compiled._LIBS.clear()
    assert main(["--model", str(model), "run", "--case", "dc_motor", "--out", str(out), "--quiet", "--verify-horizon", "0.1",
                 *extra]) == 0
    summary = json.loads((out / "summary.json").read_text())["cases"]["dc_motor"]
    return summary, {r["section"]: r["status"] for r in summary["sections"]}


def _computed(status):
    return sorted(k for k, v in status.items() if v == "computed")


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


ALL = sorted(["run step/dc_motor_smc", "run sine/dc_motor_smc", "run step/dc_motor_smc_b", "run sine/dc_motor_smc_b",
              "law dc_motor_smc", "law dc_motor_smc_b", "verify dc_motor_smc", "verify dc_motor_smc_b", "tables", "plots", "extra"])


def test_reused_sections_match_the_cold_run(model, tmp_path):
    cold, status = _run(model, tmp_path / "cold")
    assert _computed(status) == ALL
    warm, status = _run(model, tmp_path / "warm")
    assert _computed(status) == [] and sorted(status) == ALL
    for k in ("tables", "verification", "plots"):
        assert warm[k] == cold[k], k
    for png in cold["plots"]:
        assert (tmp_path / "warm" / png).read_bytes() == (tmp_path / "cold" / png).read_bytes(), png
    for csv in sorted((tmp_path / "cold" / "dc_motor").glob("*.csv")):
        assert (tmp_path / "warm" / "dc_motor" / csv.name).read_text() == csv.read_text(), csv.name
    # --recompute computes every section again, with the same figures
    again, status = _run(model, tmp_path / "again", "--recompute")
    assert _computed(status) == ALL
    assert again["tables"] == cold["tables"]


def test_each_dependency_recomputes_what_depends_on_it(model, tmp_path, monkeypatch):
    _run(model, tmp_path / "r0")
    case_level = ["extra", "plots", "tables"]

    # a gain default of one law: that law's runs, its section and verification, and the case's tables
    _edit(model, '"kappa": 150.0', '"kappa": 160.0')
    _, status = _run(model, tmp_path / "r1")
    assert _computed(status) == sorted(["run step/dc_motor_smc_b", "run sine/dc_motor_smc_b", "law dc_motor_smc_b",
                                        "verify dc_motor_smc_b", *case_level])

    # the plant's equations: every run, law (analysed on the plant) and verification
    _edit(model, "- th.b * x.omega - d.T_load", "- 2 * th.b * x.omega - d.T_load")
    _, status = _run(model, tmp_path / "r2")
    assert _computed(status) == ALL

    # one scene's signal (the sine's frequency): the sine runs only; the step runs and verifications stay
    _edit(model, "SINE = (0.5, 1.0)", "SINE = (0.5, 2.0)")
    _, status = _run(model, tmp_path / "r3")
    assert _computed(status) == sorted(["run sine/dc_motor_smc", "run sine/dc_motor_smc_b", *case_level])

    # the code that tabulates (smcgen.pipeline): the case's tables, law sections and verifications, no run
    report_code = sections.report_code()
    monkeypatch.setattr(sections, "report_code", lambda: report_code + "edited")
    _, status = _run(model, tmp_path / "r4")
    assert _computed(status) == sorted(["law dc_motor_smc", "law dc_motor_smc_b", "verify dc_motor_smc",
                                        "verify dc_motor_smc_b", *case_level])

    # the code that simulates (smcgen.core, smcgen.codegen): every run and what reads it
    simulation_code = sections.simulation_code()
    monkeypatch.setattr(sections, "simulation_code", lambda: simulation_code + "edited")
    _, status = _run(model, tmp_path / "r5")
    assert [k for k in ALL if k.startswith("run ") and status[k] != "computed"] == []

    # a library version (NumPy's): every section
    monkeypatch.undo()
    monkeypatch.setenv("SMCGEN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("SMCGEN_JOBS", "1")
    for f in (sections.versions, sections.simulation_code, sections.report_code):
        f.cache_clear()
    monkeypatch.setattr(np, "__version__", np.__version__ + "+edited")
    try:
        _, status = _run(model, tmp_path / "r6")
        assert _computed(status) == ALL
    finally:
        monkeypatch.undo()
        for f in (sections.versions, sections.simulation_code, sections.report_code):
            f.cache_clear()


def test_an_edited_law_recomputes_only_its_runs_summaries(model, tmp_path, monkeypatch):
    """The case's tables, computed again after one law's gain edit, read the other law's per-run
    summaries (the trajectory rows) from the cache and equal the tables of a cold run of the edited file."""
    _run(model, tmp_path / "r0")
    _edit(model, '"kappa": 150.0', '"kappa": 160.0')
    edited, status = _run(model, tmp_path / "r1")
    rec = next(r for r in edited["sections"] if r["section"] == "tables")
    assert rec["status"] == "computed"
    assert rec["parts"] == {"computed": 2, "reused": 2}  # dc_motor_smc_b's two runs computed, dc_motor_smc's reused
    monkeypatch.setenv("SMCGEN_CACHE", str(tmp_path / "cold-cache"))
    cold, status = _run(model, tmp_path / "cold")
    assert next(r for r in cold["sections"] if r["section"] == "tables")["parts"] == {"computed": 4, "reused": 0}
    assert edited["tables"] == cold["tables"]
    assert edited["tables"][1]["rows"], "the trajectory table has rows"


def test_a_damaged_run_entry_is_computed_again(model, tmp_path):
    cold, _ = _run(model, tmp_path / "cold")
    big = max((tmp_path / "cache" / "runs").glob("*.buf"), key=lambda p: p.stat().st_size)
    data = bytearray(big.read_bytes())
    data[len(data) // 2] ^= 0xFF
    big.write_bytes(bytes(data))
    # a comment in the model file: no graph changes, so every run is reused, but the case's tables are
    # computed again from the runs; the damaged one fails its SHA-256 check and is simulated again
    model.write_text(model.read_text() + "# a comment\n")
    warm, status = _run(model, tmp_path / "warm")
    assert _computed(status) == ["extra", "plots", "tables"]
    assert warm["tables"] == cold["tables"]
    assert big.read_bytes() != bytes(data)  # stored again, undamaged


def test_a_laws_recipe_leaves_out_the_other_laws_modules(tmp_path, monkeypatch):
    """An edited law file changes the recipe of the laws whose code reaches it, not of the others."""
    import importlib.util
    import sys

    def load(name, text):
        path = tmp_path / f"{name}.py"
        path.write_text(text)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        monkeypatch.setitem(sys.modules, name, mod)
        spec.loader.exec_module(mod)
        return path

    load("_smcgen_user_t_common", "GAIN = 1.0\n")
    load("_smcgen_user_t_a", "from _smcgen_user_t_common import GAIN\nclass A:\n    k = GAIN\n")
    b = load("_smcgen_user_t_b", "class B:\n    k = 2.0\n")
    load("_smcgen_user_t_case", "from _smcgen_user_t_a import A\nfrom _smcgen_user_t_b import B\n"
                                "class Case:\n    key = 't'\n    def source_files(self):\n        return []\n")
    case = sys.modules["_smcgen_user_t_case"].Case()
    laws = ["_smcgen_user_t_a", "_smcgen_user_t_b"]
    before = {m: sections.recipe_digest(case, m, laws, "scene") for m in laws}
    b.write_text("class B:\n    k = 3.0  # edited\n")
    after = {m: sections.recipe_digest(case, m, laws, "scene") for m in laws}
    assert after["_smcgen_user_t_a"] == before["_smcgen_user_t_a"]
    assert after["_smcgen_user_t_b"] != before["_smcgen_user_t_b"]
    # a module only A's code reaches: editing it changes A's recipe, not B's
    (tmp_path / "_smcgen_user_t_common.py").write_text("GAIN = 1.25\n")
    assert sections.recipe_digest(case, "_smcgen_user_t_a", laws, "scene") != after["_smcgen_user_t_a"]
    assert sections.recipe_digest(case, "_smcgen_user_t_b", laws, "scene") == after["_smcgen_user_t_b"]


def test_a_case_sections_code_leaves_out_the_other_cases_laws():
    """The code digest of one case's sections reaches the other cases' laws only through the registry of
    cases; they are left out, the case's own laws are not."""
    import sys

    from smcgen.pipeline import run
    from smcgen.pipeline.registry import all_cases

    cases = all_cases()
    run._JOBS.update({k: {"case": c, "law_modules": sorted({type(c.law(e.key)).__module__ for e in c.law_entries()})}
                      for k, c in cases.items()})
    try:
        mod = type(cases["pda"]).__module__
        full = sections._closure(mod, id(sys.modules[mod]), (), names=True)
        cut = sections._closure(mod, id(sys.modules[mod]), run._other_cases("pda"), names=True)
        assert "smcgen.laws.gtestd.pid" in full and "smcgen.laws.gtestd.pid" not in cut
        assert set(run._JOBS["pda"]["law_modules"]) <= set(cut)
        assert "smcgen.laws.pda" not in " ".join(run._other_cases("pda"))
    finally:
        run._JOBS.clear()


def _chattering(out):
    records = json.loads((out / "summary.json").read_text())["chattering_sections"]
    files = {p.name: p.read_text() for p in sorted((out / "chattering").iterdir())}
    return {r["section"]: r["status"] for r in records}, files


def test_an_edited_law_recomputes_only_its_switching_rows(model, tmp_path, monkeypatch):
    """The explicit-vs-implicit switching table is kept per law: a gain edit of one law computes that law's
    rows again, reuses the other's, and the assembled table equals a cold run's of the edited file."""
    _run(model, tmp_path / "r0")
    status, files = _chattering(tmp_path / "r0")
    assert status == {"chattering dc_motor/dc_motor_smc": "computed", "chattering dc_motor/dc_motor_smc_b": "computed"}
    _run(model, tmp_path / "r1")
    status, again = _chattering(tmp_path / "r1")
    assert set(status.values()) == {"reused"} and again == files
    _edit(model, '"kappa": 150.0', '"kappa": 160.0')
    _run(model, tmp_path / "r2")
    status, edited = _chattering(tmp_path / "r2")
    assert status == {"chattering dc_motor/dc_motor_smc": "reused", "chattering dc_motor/dc_motor_smc_b": "computed"}
    assert edited != files  # the edited law's rows changed
    monkeypatch.setenv("SMCGEN_CACHE", str(tmp_path / "cold-cache"))
    _run(model, tmp_path / "cold")
    status, cold = _chattering(tmp_path / "cold")
    assert set(status.values()) == {"computed"}
    assert edited == cold and any("dc_motor_smc_b" in text for text in cold.values())


def test_the_switching_code_digest_leaves_out_every_case_and_law():
    """The switching rows' code digest reaches the cases and their laws only through the registry of cases;
    they are left out (a law's own code is in its row's key), so an edited law changes no other law's rows."""
    import sys

    from smcgen.pipeline import chattering, run
    from smcgen.pipeline.registry import all_cases

    cases = all_cases()
    run._JOBS.update({k: {"case": c, "law_modules": sorted({type(c.law(e.key)).__module__ for e in c.law_entries()})}
                      for k, c in cases.items()})
    try:
        mod = chattering.__name__
        full = sections._closure(mod, id(sys.modules[mod]), (), names=True)
        cut = sections._closure(mod, id(sys.modules[mod]), run._cases_code(), names=True)
        assert "smcgen.laws.gtestd.pid" in full  # through smcgen.pipeline.registry
        laws = {m for job in run._JOBS.values() for m in job["law_modules"]}
        assert laws & set(full) and not laws & set(cut)
        assert not [m for m in cut if m.startswith("smcgen.cases.") and m.endswith(".study")]
        assert "smcgen.pipeline.verify" in cut and "smcgen.core.simulate" in cut
    finally:
        run._JOBS.clear()


def test_the_pda_extra_studies_are_keyed_by_the_reaching_laws_only(monkeypatch):
    """Seed 001's extra studies read its reaching laws only (``extra_laws``): another law's digest or an edit
    of another law's file leaves their key unchanged; a reaching law's digest or file changes it."""
    import sys

    from smcgen.pipeline import run
    from smcgen.pipeline.registry import all_cases

    cases = all_cases()
    run._JOBS.update({k: {"case": c, "quick": False, "digest": "case",
                          "law_modules": sorted({type(c.law(e.key)).__module__ for e in c.law_entries()})}
                      for k, c in cases.items()})
    try:
        pda = cases["pda"]
        digests = {e.key: "d-" + e.key for e in pda.law_entries()}
        key = run._laws_section_key("pda", "extra", ("case", "code"), digests)
        assert run._laws_section_key("pda", "extra", ("case", "code"), {**digests, "pda_msta_fontsm": "edited"}) == key
        assert run._laws_section_key("pda", "extra", ("case", "code"), {**digests, "pda_sta_reaching": "edited"}) != key
        real = sections.files_digest

        def edited(name):  # the digest of a file list as if module ``name``'s file were edited
            path = str(sys.modules[name].__file__)
            return lambda paths: real(paths) + ("edited" if any(str(p) == path for p in paths) else "")

        sections._closure.cache_clear()
        monkeypatch.setattr(sections, "files_digest", edited("smcgen.laws.pda.msta_fontsm"))
        assert run._laws_section_key("pda", "extra", ("case", "code"), digests) == key
        monkeypatch.setattr(sections, "files_digest", edited("smcgen.laws.pda.sta_reaching"))
        assert run._laws_section_key("pda", "extra", ("case", "code"), digests) != key
        # a case that names no extra_laws keys the section by all its laws
        fomr = {e.key: "d-" + e.key for e in cases["fomr"].law_entries()}
        base = run._laws_section_key("fomr", "extra", ("case", "code"), fomr)
        assert run._laws_section_key("fomr", "extra", ("case", "code"), {**fomr, "fomr_tsmc": "edited"}) != base
    finally:
        run._JOBS.clear()
