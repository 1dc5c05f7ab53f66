"""One owner of the generated C's spelling: codegen.naming names every identifier, the printer never
gives a local one of the generator's names, and the templates concatenate no identifier themselves."""
import re
from pathlib import Path

import casadi as ca
import pytest

from smcgen.codegen import c_printer, naming
from smcgen.codegen.c_printer import RESERVED, CConfig, Comment, print_function
from smcgen.codegen.generate import TEMPLATES, environment, law_sources, plant_sources
from smcgen.codegen.naming import LawNames, PlantNames
from smcgen.core import util
from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.models.sliding_variable import SlidingVariable


@pytest.mark.parametrize("bad", ["int", "a-b", "2fast", "", "x y", "static"])
def test_names_refuse_a_prefix_that_is_no_c_identifier(bad):
    with pytest.raises(ValueError, match=r"prefix = .* violates prefix is a C identifier"):
        LawNames(bad)
    with pytest.raises(ValueError, match=r"prefix = .* violates"):
        PlantNames(bad)
    with pytest.raises(ValueError, match=r"file_prefix = .* violates"):
        PlantNames("motor_plant", bad if bad else "-")


def test_law_names_spell_the_api():
    n = LawNames("motor_f32")
    assert (n.step, n.prepare, n.init, n.params_default) == ("motor_f32_step", "motor_f32_prepare", "motor_f32_init",
                                                              "motor_f32_params_default")
    assert (n.params_t, n.state_t, n.inputs_t, n.outputs_t, n.prepared_t, n.status_t) == (
        "motor_f32_params_t", "motor_f32_state_t", "motor_f32_inputs_t", "motor_f32_outputs_t", "motor_f32_prepared_t",
        "motor_f32_status_t")
    assert n.status_ok == "MOTOR_F32_STATUS_OK" and n.macro_name("TS") == "MOTOR_F32_TS"
    assert n.include_guard == "SMCGEN_MOTOR_F32_H" and (n.header, n.source) == ("motor_f32.h", "motor_f32.c")
    with pytest.raises(ValueError, match="code = 'LATE' violates"):
        n.status("LATE")
    assert naming.law_prefix("motor", "float") == "motor_f32" and naming.plant_prefix("dc motor") == "dc_motor_plant"


def test_reserved_set_holds_every_fixed_name_the_generator_spells():
    fixed = {naming.FINITE_BITS, naming.FINITE_RESULT, naming.HELD_OUTPUTS, naming.PREPARED_PARAM}
    assert fixed <= naming.STEP_IDENTIFIERS <= RESERVED
    assert util.C_KEYWORDS <= RESERVED and c_printer.C_KEYWORDS is util.C_KEYWORDS
    assert "finite_out_" not in RESERVED and "finite_in_" not in RESERVED  # spelled nowhere
    for name in [naming.finite_group(2, 7), naming.NO_PREPARED, *fixed]:
        assert naming.is_generator_name(name), name
    assert not naming.is_generator_name("finite")
    assert naming.is_temporary("t", naming.temporary("t", 12)) and not naming.is_temporary("t", "theta_hat")
    assert all(naming.is_temporary("t", x) for x in naming.loop_names("t", 3))
    assert naming.is_temporary("t", naming.loop_accumulator("t", 1, 2)) and naming.is_temporary("t", naming.loop_pointer("t", 1, 0))


@pytest.mark.parametrize("tag", ["finite_res_", "finite_0_0_", "held_outputs_", "pp", "st", "int", "t3", "ti0"])
def test_a_tag_named_like_a_generator_name_gets_a_temporary(tag):
    x = ca.SX.sym("x", 2)
    v = ca.sin(x[0]) * x[1]
    f = ca.Function("f", [x], [v + 1.0])
    pf = print_function(f, [["x[0]", "x[1]"]], [["y[0]"]], CConfig(), comments=[Comment(v, "a tag", tag)])
    declared = re.findall(r"const double (\w+) =", "\n".join(pf.body))
    assert declared and tag not in declared
    ok = print_function(f, [["x[0]", "x[1]"]], [["y[0]"]], CConfig(), comments=[Comment(v, "a tag", "v_tag")])
    assert "v_tag" in re.findall(r"const double (\w+) =", "\n".join(ok.body))  # a free name is taken


def test_member_spells_a_field_read_and_refuses_an_injected_one():
    assert naming.member(naming.STATE, "W_hat", 3) == "st->W_hat[3]" and naming.member(naming.INPUTS, "T1") == "in->T1"
    with pytest.raises(ValueError, match=r"field = 'x; abort\(\)' violates field is a C identifier"):
        naming.member(naming.PARAMS, "x; abort()")


def test_finite_tree_is_a_tree_of_short_groups_ending_in_the_result():
    assert naming.finite_tree([]) == [(naming.FINITE_RESULT, ("1",))]
    values = [f"v{i}" for i in range(9)]
    tree = naming.finite_tree(values, width=4)
    assert tree[-1][0] == naming.FINITE_RESULT and all(len(terms) <= 4 for _, terms in tree)
    leaves = [t for _, terms in tree for t in terms if t.startswith(naming.FINITE_BITS)]
    assert leaves == [f"{naming.FINITE_BITS}({v})" for v in values]  # each value once, in order
    locals_ = [name for name, _ in tree]
    used = [t for _, terms in tree for t in terms if not t.startswith(naming.FINITE_BITS)]
    assert sorted(used) == sorted(locals_[:-1])  # every group feeds the root, none twice
    with pytest.raises(ValueError, match="width = 1 violates"):
        naming.finite_tree(values, width=1)


def test_every_prefixed_identifier_of_a_law_is_one_the_names_spell():
    law = TDESlidingMode(1e-3)
    n = LawNames(law.name)
    spelled = {getattr(n, a) for a in ("step", "prepare", "init", "params_default", "params_t", "state_t", "inputs_t",
                                       "outputs_t", "prepared_t", "status_t", "inputs_layout_check")}
    spelled |= {n.status(c) for c in naming.STATUSES} | {n.macro_name(m) for m in ("TS", "N_STATE", "N_PARAMS", "N_INPUTS",
                                                                                    "N_OUTPUTS")}
    spelled |= {n.include_guard, n.macro_name("STATUS") + "_"}  # the last: "<MACRO>_STATUS_* code" in a comment
    files = law_sources(law).files
    assert set(files) == {n.header, n.source}
    found = set()
    for text in files.values():
        found |= set(re.findall(rf"\b(?:{law.name}|{n.macro}|SMCGEN_{n.macro})_\w+", text))
    assert found and found <= spelled, sorted(found - spelled)
    assert "SMCGEN_" + n.macro + "_H" in found


def test_plant_files_take_the_file_prefix_the_symbols_keep_theirs():
    plant = SlidingVariable()
    pre = naming.plant_prefix(plant.name)
    plain = plant_sources(plant, 1e-3, 1).files
    named = plant_sources(plant, 1e-3, 1, file_prefix="example_plant").files
    assert set(plain) == {f"{pre}.h", f"{pre}.c"} and set(named) == {"example_plant.h", "example_plant.c"}
    assert '#include "example_plant.h"' in named["example_plant.c"] and " * example_plant.c\n" in named["example_plant.c"]
    assert f"void {pre}_step(" in named["example_plant.c"] and f"SMCGEN_{pre.upper()}_H" in named["example_plant.h"]
    assert named["example_plant.c"].replace("example_plant", pre) == plain[f"{pre}.c"]
    with pytest.raises(ValueError, match="file_prefix = 'example-plant' violates"):
        plant_sources(plant, 1e-3, 1, file_prefix="example-plant")


def test_no_template_concatenates_an_identifier():
    """A template reads identifiers from ``names`` / a spec's ``names``: no ``{{ x.prefix }}_step`` of its own."""
    pattern = re.compile(r"\{\{ *[\w.]+\.(?:prefix|law|plant|macro|name|slot)(?:\|upper)? *\}\}_\w|\w_\{\{ *[\w.]+\.prefix *\}\}")
    bad = {p.name: pattern.findall(p.read_text()) for p in sorted(Path(TEMPLATES).glob("*.jinja"))}
    bad = {k: v for k, v in bad.items() if v}
    assert not bad, bad
    assert environment().from_string("{{ names.law('m').step }} {{ names.plant('q_plant').output }}").render() == \
        "m_step q_plant_output"
