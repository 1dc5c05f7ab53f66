"""What the case studies declare for ``smcgen bench`` (smcgen.core.benchmark), and how the bench reads it."""
from pathlib import Path
from types import SimpleNamespace

import pytest

import smcgen.bench as bench
from smcgen.core.benchmark import CaseBenchmark, LawEdit, OperatorGoal, RatioGoal, SOELaw, StepTimeFigure
from smcgen.core.case import LawEntry
from smcgen.core.params import SmcgenError
from smcgen.pipeline.registry import all_cases

ROOT = Path(__file__).resolve().parents[1]


def test_every_registered_declaration_names_laws_of_its_case():
    seen = 0
    for case in all_cases().values():
        b = bench.case_benchmark(case)
        keys = {e.key for e in case.law_entries()}
        named = [g for goal in b.ratio_goals for g in goal.laws] + list(b.float_goals)
        named += [bench.declared_law(case, x.law) for x in (*b.soe_laws, *b.operator_goals)]
        if b.step_time is not None:
            named.append(bench.declared_law(case, b.step_time.law))
        assert set(named) <= keys, case.key
        for s in b.soe_laws:
            law = case.entry(bench.declared_law(case, s.law)).factory()
            orders = s.orders(law)
            assert orders and all(isinstance(a, float) for a in orders)
        seen += len(named)
    assert seen >= 9  # the bundled case studies declare goals


def test_the_declared_law_edit_occurs_once_in_its_file():
    edit = bench.law_edit()
    assert edit is not None
    text = (ROOT / edit.path).read_text()
    assert text.count(edit.old) == 1 and edit.new not in text
    assert edit.law in {e.key for c in all_cases().values() for e in c.law_entries()}


def test_the_law_edit_is_applied_once_or_refused(tmp_path):
    edit = LawEdit("motor_pi", "laws/pi.py", "K_p", "1.0", "1.5")
    f = tmp_path / "laws" / "pi.py"
    f.parent.mkdir()
    f.write_text('P = [Param("K_p", 1.0, unit="V"), Param("K_i", 1.0, unit="V/s")]\n')
    bench.apply_law_edit(tmp_path, edit)
    assert f.read_text() == 'P = [Param("K_p", 1.5, unit="V"), Param("K_i", 1.0, unit="V/s")]\n'
    with pytest.raises(SmcgenError) as exc:
        bench.apply_law_edit(tmp_path, edit)  # applied already
    assert str(exc.value) == ("bench run: laws/pi.py contains 'Param(\"K_p\", 1.0, ' 0 times, not once; "
                              "update the LawEdit of law motor_pi")


@pytest.mark.parametrize("make, words", [
    (lambda: CaseBenchmark(ratio_goals=[RatioGoal("x", ("a",), 1.0)]), "ratio_goals = [RatioGoal"),
    (lambda: RatioGoal("x", "a_law", 1.0), "laws = 'a_law' violates laws a tuple of law keys"),
    (lambda: StepTimeFigure(-1.0, "Ref. 1"), "seconds = -1.0 violates seconds > 0"),
    (lambda: OperatorGoal("x", 60.0, 0), "max_state_bytes = 0 violates max_state_bytes > 0"),
    (lambda: SOELaw((0.5,)), "orders = (0.5,) violates orders a function"),
    (lambda: LawEdit("a", "b.py", "K", "1.0", "1.0"), "after = '1.0' violates after != before"),
])
def test_bad_declaration_is_one_line_naming_the_field(make, words):
    with pytest.raises(SmcgenError) as exc:
        make()
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_papers_without_a_time_in_one_sentence():
    assert bench._no_time_sentence(["Seed 000", "Seed 001"]).startswith("Seeds 000 and 001 report no computation time")
    assert bench._no_time_sentence(["Ref. 1", "Ref. 2", "Ref. 3"]).startswith("Refs. 1, 2 and 3 report")
    assert bench._no_time_sentence(["Smith 2020", "Jones 2021"]).startswith("Smith 2020 and Jones 2021 report")
    assert bench._no_time_sentence(["Ref. 1"]) == ("Ref. 1 reports no computation time, so its step is set against its "
                                                   "own sample period only.")


def _row(law, double, float_, casadi, proposed=False):
    return {"case": "motor", "law": law, "label": law.upper(), "proposed": proposed, "Ts": 1e-3, "memory_L": None,
            "ns_smcgen_double": double, "ns_smcgen_float": float_, "ratio_smcgen_casadi": double / casadi}


def test_a_new_case_study_brings_its_own_figure_and_goals(monkeypatch):
    decl = CaseBenchmark(paper="Ref. 9", step_time=StepTimeFigure(2e-3, "Ref. 9 p. 4", "a mean time", "on a 1 GHz PC"),
                         ratio_goals=(RatioGoal("motor laws", ("motor_pi", "motor_smc"), 0.5),), float_goals=("motor_smc",))
    entries = [LawEntry("motor_pi", "PI", lambda: None), LawEntry("motor_smc", "SMC", lambda: None, proposed=True)]
    case = SimpleNamespace(key="motor", benchmark=decl, law_entries=lambda: entries,
                           entry=lambda k: next(e for e in entries if e.key == k))
    monkeypatch.setattr(bench, "all_cases", lambda: {"motor": case})
    res = {"laws": [_row("motor_pi", 40.0, 30.0, 100.0), _row("motor_smc", 200.0, 250.0, 100.0, proposed=True)]}
    goals = {g["target"]: g for g in bench.perf_targets(res)}
    ratio = goals["motor laws <= 0.5 x CasADi's C"]
    assert ratio["met"] is False and ratio["measured"] == "`motor_pi` 0.40, `motor_smc` 2.00"
    assert goals["`motor_smc` float step <= double step"]["met"] is False
    lines = bench.targets(res["laws"])
    assert any("Ref. 9 p. 4 reports a mean time of 2.0 ms per control step on a 1 GHz PC; the generated step is 1.0e-04"
               in line for line in lines)
    assert not any("report no computation time" in line for line in lines)
