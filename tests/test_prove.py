"""``smcgen prove``: Frama-C's EVA on a generated step, alarms by kind, the tables of explained alarms.

Lean: one small law (gtestd_pid, a few seconds per analysis) end to end, the same law's C with an
injected defect (the analysis must raise the alarm of that kind), the table matching on synthetic
results, the committed tables' form, and exit 4 without Frama-C.  Every law in both precisions
is analysed by ``smcgen prove all`` in CI (.ci/run).
"""
import json
import shutil

import pytest

from smcgen import prove
from smcgen.cli import main
from smcgen.cbuild.firmware import prove_source
from smcgen.codegen.spec import law_prefix
from smcgen.pipeline.generate import generated_laws, law_files, law_of
from smcgen.pipeline.registry import all_cases, find_law

FRAMA = pytest.mark.skipif(shutil.which(prove.FRAMA_C) is None,
                           reason=f"{prove.FRAMA_C} not installed (CI installs {prove.DEBIAN_PACKAGE}: .ci/run)")
KEY = "gtestd_pid"


@FRAMA
def test_small_law_has_no_alarm_and_is_not_vacuous(capsys):
    rc = main(["prove", KEY, "--precision", "double", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert rc == 0, res
    (r,) = res["results"]
    assert r["error"] is None and r["alarms"] == [] and r["counts"] == {}
    assert r["ok_reachable"]
    reached, total = r["statements"]
    assert 0 < reached <= total and reached >= 0.8 * total  # the step's body is analysed, not cut off early
    assert res["passed"] and res["unexplained"] == [] and res["stale"] == []


def _mutated(old: str, new: str, precision: str = "double") -> dict:
    law = law_of(KEY)
    files = prove_source(law, dict(law_files(KEY, precision)), precision)
    name = law_prefix(law, precision) + ".c"
    assert old in files[name]
    files[name] = files[name].replace(old, new, 1)
    return prove.analyse_files(files, law_prefix(law, precision) + "_init", 64, timeout=120)


@FRAMA
def test_injected_defects_raise_their_alarm():
    # a division by an input whose accepted range contains 0: 1/0 is +inf, a non-finite result
    r = _mutated("const double t7 = t6 / 1.002;", "const double t7 = t6 / in->T1;")
    assert r["error"] is None
    kinds = {a["kind"] for a in r["alarms"]}
    assert kinds & {"division by zero", "non-finite float (overflow to infinity, NaN)"}, r["alarms"]
    # a history index that runs past the array
    r = _mutated("st->D_e_prev = t0;", "{ double h_[2]; int j_; for (j_ = 0; j_ < 2; ++j_) { h_[j_] = t0; } "
                 "st->D_e_prev = h_[(int)(in->T1 > 1.0) + 1]; }")
    assert "out-of-bounds index or access" in {a["kind"] for a in r["alarms"]}, r["alarms"]
    # a read of a value never written
    r = _mutated("st->D_e_prev = t0;", "{ double u_[2]; u_[0] = t0; st->D_e_prev = u_[(int)(in->T1 > 1.0)]; }")
    assert "uninitialised read" in {a["kind"] for a in r["alarms"]}, r["alarms"]
    # sqrt of a value that can be negative (Frama-C's libm builtin)
    r = _mutated("const double t7 = t6 / 1.002;", "const double t7 = sqrt(t6) / 1.002;")
    assert r["alarms"], "sqrt of a possibly negative argument raised no alarm"


# The three spans partition_annotations splits, in the generator's form, in a loop of any length:
# w is kept in [-1, 1] by a flag-selected clamp, t9 is a square, t10 gates t9 as a real factor.
PARTITIONED_LOOP = """#include <math.h>
#include "__fc_builtin.h"
static double w;
void t_init(void) { w = 0.0; }
int main(void)
{
    t_init();
    while (Frama_C_nondet(0, 1)) {
        const double g = Frama_C_double_interval(-1.0, 1.0);
        const double t0 = w + g;
        const double t1 = (t0 > 1.0 ? 1.0 : (t0 < -1.0 ? -1.0 : t0));
        const int t2 = (1.0 < t0);
        const int t3 = (t0 < (-1.0));
        /* proj_w: w projected into [-1, 1] */
        const int proj_w = (t2 || t3);
        const double t4 = (proj_w ? t1 : 0.0);
        const int t5 = (!proj_w);
        const double t6 = (t5 ? t0 : 0.0);
        const double t7 = t4 + t6;
        const double t8 = 1.0e150 * t7;
        const double t9 = t8 * t8;
        const double t10s = -1.0 * t9;
        const double t11 = exp(t10s);
        const int t12 = (t9 < 2.0e1);
        const double t13 = ((double)t12) * t9;
        const double t14 = exp(t13);
        w = t7 + 0.0 * (t11 + t14);
        Frama_C_show_each_loop_ok(0);
    }
    return 0;
}
"""


@FRAMA
def test_partitions_bound_a_flag_selected_clamp_a_square_and_a_gate():
    # w unbounded overflows t8 * t8, t9 negative or ungated overflows exp, so every kind of span must be split for 0 alarms; each one
    # left out raises an alarm (the check can fail)
    text, counts = prove.partition_annotations(PARTITIONED_LOOP)
    assert counts == {"projection": 1, "gate": 1, "square": 1}, counts
    opts = ("-eva", "-eva-precision", "0", "-eva-no-show-progress")
    r = prove.analyse_files({"t.c": text}, "t_init", 4, timeout=120, options=opts)
    assert r["error"] is None and r["ok_reachable"] and r["alarms"] == [], r["alarms"]
    for left_out in prove.PARTITION_KINDS:
        kinds = tuple(k for k in prove.PARTITION_KINDS if k != left_out)
        r = prove.analyse_files({"t.c": prove.partition_annotations(PARTITIONED_LOOP, kinds)[0]}, "t_init", 4,
                                timeout=120, options=opts)
        assert r["error"] is None and r["alarms"], f"no alarm without the {left_out} partitions"


@pytest.mark.parametrize("precision", prove.PRECISIONS)
def test_partitions_of_the_mfnn_law_are_comments_around_every_projection(precision):
    key = "fomr_fst_smc"
    case, _ = find_law(key)
    assert prove.law_settings(case)[key]["partition"] is True
    law = law_of(key)
    name = law_prefix(law, precision) + ".c"
    c = dict(law_files(key, precision))[name]
    text, counts = prove.partition_annotations(c)
    # one partitioned span per projected element (the box of every learned quantity of the MFNN)
    assert counts["projection"] == sum(t.expr.numel() for t in law.tags if t.role == "projection") > 0
    assert counts["gate"] > 0 and counts["square"] > 0
    added = [ln for ln in text.split("\n") if ln not in c.split("\n")]
    assert all(ln.strip().startswith(("/*@ split ", "/*@ merge ")) and ln.strip().endswith("*/ ;") for ln in added)
    assert "\n".join(ln for ln in text.split("\n") if ln.strip() not in {a.strip() for a in added}) == c
    splits = [ln.strip()[len("/*@ split "):] for ln in added if "split" in ln]
    merges = [ln.strip()[len("/*@ merge "):] for ln in added if "merge" in ln]
    assert sorted(splits) == sorted(merges) and len(splits) == 2 * counts["projection"] + counts["gate"] + counts["square"]
    # the level-0 settings keep the driver's first steps unrolled
    assert prove.eva_options(key)[-4:] == ("-eva-precision", "0", "-eva-auto-loop-unroll", "16")
    assert prove.eva_options("gtestd_pid") == prove.EVA_OPTIONS


def test_partition_annotations_refuse_a_projection_of_another_form():
    with pytest.raises(prove.SmcgenError, match="projection"):
        prove.partition_annotations("    x = 0;\n    const int a = (x < y);\n    const int b = (y < x);\n    /* proj_w: w projected */\n    const int p = a;\n")
    with pytest.raises(prove.SmcgenError, match="partition kinds"):
        prove.partition_annotations("", ("box",))


def _result(alarms):
    return [{"law": "a", "precision": "double", "error": None,
             "alarms": [{"kind": k, "property": p, "file": "a.c", "line": 1} for k, p in alarms]}]


def test_table_explains_listed_alarms_and_flags_new_and_stale_ones():
    entries = [{"law": "a", "precision": "double", "kind": "uninitialised read", "property": "\\initialized(x) &&\n  \\initialized(y)",
                "reason": "written by init"},
               {"law": "a", "precision": "double", "kind": "division by zero", "property": "y != 0", "reason": "r"}]
    res = _result([("uninitialised read", r"\initialized(x) && \initialized(y)"), ("non-finite float (overflow to infinity, NaN)", "z")])
    unexplained, stale = prove.explain(res, entries)
    assert res[0]["alarms"][0]["reason"] == "written by init"  # whitespace-insensitive match
    assert [a["property"] for a in unexplained] == ["z"]  # a new alarm fails
    assert [e["property"] for e in stale] == ["y != 0"]  # so does an entry no longer raised
    # the same alarm in the other precision is not explained by a double entry
    res = _result([("uninitialised read", r"\initialized(x) && \initialized(y)")])
    res[0]["precision"] = "float"
    assert len(prove.explain(res, entries)[0]) == 1


def test_committed_tables_are_well_formed():
    laws = {e.key for _, e in generated_laws()}
    for case in all_cases().values():
        path = prove.table_path(case)
        if path is None or not path.is_file():
            continue
        for e in prove.load_table(case):
            assert e["law"] in laws and e["precision"] in prove.PRECISIONS, e
            assert e["kind"] in prove.KIND_ORDER, e
            assert len(e["reason"].split()) >= 6, e  # a reason, not a placeholder
        for law, why in prove.not_analysed(case).items():
            assert law in laws and len(why.split()) >= 6, (law, why)


def test_missing_frama_c_exits_4_naming_the_package(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["prove", KEY]) == 4
    err = capsys.readouterr().err
    assert prove.DEBIAN_PACKAGE in err and err.count("\n") == 1


def test_bad_arguments_exit_2(capsys):
    assert main(["prove", "no_such_law"]) == 2
    assert main(["prove", KEY, "--jobs", "0"]) == 2
    assert "jobs" in capsys.readouterr().err


def test_law_settings_refuse_an_entry_without_reason_or_with_a_bare_value(tmp_path, monkeypatch):
    case = next(iter(all_cases().values()))
    table = tmp_path / "prove_alarms.json"
    monkeypatch.setattr(prove, "table_path", lambda c: table)
    table.write_text(json.dumps({"alarms": [], "settings": [{"law": "x", "partition": True}]}))
    with pytest.raises(prove.SmcgenError, match="lacks reason"):
        prove.law_settings(case)
    table.write_text(json.dumps({"alarms": [], "settings": [{"law": "x", "eva_options": ["0"], "reason": "r"}]}))
    with pytest.raises(prove.SmcgenError, match="must be EVA options"):
        prove.law_settings(case)
    table.write_text(json.dumps({"alarms": [], "settings": [{"law": "x", "eva_options": ["-eva-precision", "0"], "reason": "r"}]}))
    assert prove.law_settings(case) == {"x": {"partition": False, "eva_options": ("-eva-precision", "0"), "reason": "r"}}
