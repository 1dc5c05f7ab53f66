"""A user's own project, the rough edges: fixed set points, compiler messages under --quiet, modules
beside a model file, float file names, disturbance profiles, the margin convention, readable
derived equations, Law(name=, title=), lazy listing, header wording, a closed pipe."""
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from smcgen.cli import main
from smcgen.cbuild.compiler import STRICT_FLAGS, compile_check
from smcgen.codegen.generate import law_sources
from smcgen.core import CheckResult, Law, Param, ParamSet, Signal
from smcgen.core.mathview import derived_math
from smcgen.core.params import SmcgenError
from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.pipeline.registry import all_cases, clear_user_modules
from smcgen.pipeline.user import disturbance_profile, load_case


@pytest.fixture(autouse=True)
def _clean():
    clear_user_modules()
    yield
    clear_user_modules()


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def folder(tmp_path, repo_root):
    """A user's folder with dc_motor.py and pi_law.py (the examples) in it."""
    for name in ("dc_motor.py", "pi_law.py"):
        shutil.copy(repo_root / "examples" / name, tmp_path / name)
    return tmp_path


PI_MODEL = '''
from dc_motor import TS, DCMotor
from pi_law import PI

PLANT = DCMotor
CASE_KEY = "motor_pi"
COMMON = dict(output="theta", control="V", unit="rad", u_limits=(-12.0, 12.0))
LAWS = [PI(TS, name="motor_pi", **COMMON), PI(TS, name="motor_pi_hold", title="hold 20 rad", setpoint=20.0, **COMMON)]
'''


# --- a law whose only input is the measurement; a law without memory -----------------------------------
def test_fixed_setpoint_law_verifies(folder, capsys):
    """Its closed-loop driver used to fail under -Werror: unused parameter 'exo' (exit 5)."""
    (folder / "motor_pi.py").write_text(PI_MODEL)
    rc, out, err = run(capsys, "--model", str(folder / "motor_pi.py"), "verify", "motor_pi_hold")
    assert rc == 0, err
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 2 and all("PASS" in ln and "bit-identical True" in ln for ln in lines), out
    case = load_case(folder / "motor_pi.py")
    assert [s.name for s in case.law("motor_pi_hold").inputs] == ["theta"]
    r = case.scenario("step").closed_loop(case, "motor_pi_hold").run_reference()
    assert r["V"].max() == 12.0 and abs(r["e"][-1]) < 0.05  # saturated at first, then settled: anti-windup at work


STATELESS = '''
import casadi as ca
from smcgen.core import Law, Param, ParamSet, Plant, Signal

class Tank(Plant):
    name = "tank"
    states = (Signal("h"),)
    x0 = (0.0,)
    inputs = (Signal("q"),)
    outputs = (Signal("h"),)
    def dynamics(self, x, u, d, th):
        return u.q - 0.5 * x.h

class P(Law):
    name = "tank_p"
    inputs = (Signal("h"), Signal("h_ref"))
    outputs = (Signal("q"), Signal("e"))
    params = ParamSet([Param("kp", 3.0)])
    def define(self, b):
        e = b.inp.h_ref - b.inp.h
        b.output("q", b.p.kp * e)
        b.output("e", e)
'''


def test_law_without_memory_verifies(tmp_path, capsys):
    """No state slot: the driver's state copy functions used to leave 'st' and 'z' unused (exit 5)."""
    f = tmp_path / "tank.py"
    f.write_text(STATELESS)
    rc, out, err = run(capsys, "--model", str(f), "verify", "tank_p")
    assert rc == 0 and out.count("bit-identical True") == 2, err


# --- --quiet keeps the compiler's first error ------------------------------------------------------------
def test_quiet_compile_failure_names_the_error(repo_root):
    """A fresh process (a loop compiled earlier in this one would be reused) with a compiler that fails."""
    env = {**os.environ, "CC": "gcc -include /nonexistent/smcgen_missing_header.h"}
    cmd = [sys.executable, "-m", "smcgen", "--model", str(repo_root / "examples" / "dc_motor.py"), "verify", "dc_motor_smc"]
    r = subprocess.run(cmd + ["--quiet"], capture_output=True, text=True, env=env, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 5 and len(lines) == 1, r.stderr
    head, _, what = lines[0].partition("failed (gcc -include /nonexistent/smcgen_missing_header.h): ")
    assert head.startswith("smcgen: error: C compilation of ") and "closed_loop.c" in head, lines[0]
    assert "error" in what and "smcgen_missing_header.h" in what, lines[0]  # not an empty text after the colon
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 5 and "flags: -std=c99" in r.stderr and len(r.stderr.splitlines()) > 2  # flags and messages


# --- a module beside the model file ---------------------------------------------------------------------
def test_model_file_imports_a_module_beside_it(folder, capsys, monkeypatch):
    monkeypatch.chdir(folder.parent)  # neither the cwd nor PYTHONPATH holds the folder
    monkeypatch.delenv("PYTHONPATH", raising=False)
    (folder / "motor_pi.py").write_text(PI_MODEL)
    before = list(sys.path)
    rc, out, err = run(capsys, "--model", str(folder / "motor_pi.py"), "list")
    assert rc == 0 and "motor_pi_hold" in out, err
    assert sys.path == before  # the folder is on sys.path only while the file loads


# --- --precision float names ----------------------------------------------------------------------------
def test_float_build_names_are_documented(tmp_path, repo_root, capsys):
    sp_help = subprocess.run([sys.executable, "-m", "smcgen", "generate", "--help"], capture_output=True, text=True).stdout
    assert "<law>_f32.h/.c" in sp_help and "<law>_f32_*" in sp_help
    rc, out, err = run(capsys, "--model", str(repo_root / "examples" / "dc_motor.py"), "generate", "dc_motor_smc", "--out",
                       str(tmp_path), "--precision", "float", "--quiet")
    assert rc == 0
    h = (tmp_path / "dc_motor" / "dc_motor_smc_f32.h").read_text()
    assert "files dc_motor_smc_f32.h / dc_motor_smc_f32.c" in h and "prefixed dc_motor_smc_f32_ / DC_MOTOR_SMC_F32_" in h
    assert "void dc_motor_smc_f32_init(" in h
    readme = (repo_root / "README.md").read_text()
    assert "`<law>_f32.h`/`.c` with symbols `<law>_f32_*`" in readme


# --- disturbance profiles in the generic scenes -----------------------------------------------------------
@pytest.mark.parametrize("spec,at", [
    ("lambda t: 0.002 if t >= 0.5 else 0.0", {0.0: 0.0, 0.499: 0.0, 0.5: 0.002, 0.9: 0.002}),
    ("[(0.0, 0.0), (1.0, 0.004)]", {0.0: 0.0, 0.25: 0.001, 0.5: 0.002}),
    ("{'T_load': lambda t: 0.001 * t}", {0.0: 0.0, 0.5: 0.0005}),
    ("{'T_load': 0.003}", {0.0: 0.003, 0.7: 0.003}),
])
def test_disturbance_profile(folder, spec, at, capsys):
    (folder / "dist.py").write_text(open(folder / "dc_motor.py").read() + f"\nDISTURBANCE = {spec}\n")
    case = load_case(folder / "dist.py")
    cl = case.scenario("step").closed_loop(case, "dc_motor_smc")
    for t, v in at.items():
        assert cl.dist[int(round(t / cl.law.Ts)), 0] == pytest.approx(v, abs=1e-15)
    assert "disturbance profile" in case.scenario("sine").title
    clear_user_modules()
    rc, out, err = run(capsys, "--model", str(folder / "dist.py"), "verify", "dc_motor_smc")
    assert rc == 0 and out.count("bit-identical True") == 2, err
    plain = load_case(folder / "dc_motor.py")
    x_plain = plain.scenario("step").closed_loop(plain, "dc_motor_smc").run_reference().x
    assert not np.array_equal(cl.run_reference().x, x_plain)  # the profile reaches the plant


@pytest.mark.parametrize("spec,needle", [
    ("lambda t: (1.0, 2.0)", "returned 2 values, plant dc_motor has 1 disturbances (T_load)"),
    ("{'T_lod': 0.1}", "DISTURBANCE names 'T_lod', not a disturbance of plant dc_motor (did you mean 'T_load'?)"),
    ("lambda t: float('nan')", "violates DISTURBANCE(t) finite"),
    ("[(1.0, 0.0), (0.5, 1.0)]", "violates table times strictly increasing"),
    ("lambda t: 1 / 0", "ZeroDivisionError"),
])
def test_bad_disturbance_profile_is_one_line(folder, spec, needle, capsys):
    (folder / "dist.py").write_text(open(folder / "dc_motor.py").read() + f"\nDISTURBANCE = {spec}\n")
    rc, out, err = run(capsys, "--model", str(folder / "dist.py"), "list")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and needle in lines[0], err


def test_disturbance_profile_of_a_plant_without_disturbance(tmp_path):
    f = tmp_path / "tank.py"
    f.write_text(STATELESS)
    plant = load_case(f).plants()[0]
    with pytest.raises(SmcgenError, match="plant tank has no disturbance input"):
        disturbance_profile(lambda t: 0.0, np.zeros(3), plant)


# --- CheckResult: one margin convention -------------------------------------------------------------------
def test_margin_is_positive_on_a_pass_for_every_relation():
    assert CheckResult("a", "x < 5", "", True, value=3, bound=5).margin == 2
    assert CheckResult("b", "x > 5", "", True, value=7, bound=5, relation=">").margin == 2
    assert CheckResult("c", "x > 5", "", False, value=4, bound=5, relation=">").margin == -1
    assert CheckResult("d", "x >= 5", "", True, value=5, bound=5, relation=">=").margin == 0
    assert CheckResult("e", "0 < x < 2", "", True, value=0.5, bound=2, lower=0).margin == 0.5
    assert CheckResult("f", "0 < x < 2", "", False, value=-0.5, bound=2, lower=0).margin == -0.5
    with pytest.raises(SmcgenError, match="relation '=>' is not one of"):
        CheckResult("g", "x => 1", "", True, value=1, bound=1, relation="=>")
    d = CheckResult("b", "x > 5", "", True, value=7, bound=5, relation=">").as_dict()
    assert d["relation"] == ">" and d["margin"] == 2 and d["lower"] is None


def test_two_sided_tde_conditions_fail_with_a_negative_margin():
    """0 < ratio < 2 with a ratio below 0 used to report margin = 2 - ratio > 0 on a failure."""
    from smcgen.laws.gtestd.analysis import tde_ratio_condition
    from smcgen.pipeline.registry import find_law

    c = tde_ratio_condition(2000.0, 3.08)  # the printed +2000: the TDE loop's gain ratio is negative
    assert not c.passed and c.value < 0 and c.margin < 0
    _, entry = find_law("pda_afsta_fontsm")
    law = entry.factory()
    c = next(c for c in law.conditions({**law.resolve(), "Mbar": -0.004}) if c.name == "tde_gain_ratio")
    assert not c.passed and c.margin < 0


def test_every_bundled_condition_follows_the_convention():
    """For every law and numerical condition: a pass has margin >= 0, and margin < 0 is never a pass."""
    bad = []
    for case in all_cases().values():
        for e in case.law_entries():
            law = e.factory()
            for c in law.conditions(law.resolve()):
                if c.margin is not None and c.passed and c.margin < 0:
                    bad.append((e.key, c.name, c.value, c.bound, c.margin))
    assert bad == []


def test_pi_example_states_a_greater_than_condition(folder):
    sys.path.insert(0, str(folder))
    try:
        from pi_law import PI
    finally:
        sys.path.remove(str(folder))
    law = PI(1e-3, gains={"Kp": 2.0, "Ki": 10.0})
    routh = next(c for c in law.conditions(law.resolve()) if c.name == "routh")
    assert routh.relation == ">" and routh.passed and routh.margin == 38.0 * 2.0 - 10.0
    unstable = next(c for c in law.conditions({"Kp": 2.0, "Ki": 100.0}) if c.name == "routh")
    assert not unstable.passed and unstable.margin == 76.0 - 100.0


# --- derived equations: numbers as the parameters hold them ------------------------------------------------
class Leaky(Law):
    name = "leaky"
    title = "leaky integrator"
    inputs = (Signal("y"), Signal("y_ref"))
    outputs = (Signal("u"), Signal("e"))
    params = ParamSet([Param("k", 0.3)])

    def define(self, b):
        e = b.inp.y_ref - b.inp.y
        z = b.state("z", 1, 0.0)
        b.update("z", 0.97 * z + 0.1 * 0.7 * e)
        b.output("u", b.p.k * e + z / 3.0 + (math.pi / 7) * ((math.e / 5) * ((math.sqrt(2) / 9) * e)))
        b.output("e", e)


def test_derived_math_prints_floats_not_long_rationals():
    """CasADi's double constants become exact rationals in the analysis (1/3, 97/100, and a folded
    product printed as 383397077992591/10000000000000000); shown as the floats they are."""
    text = " ".join(sp.sstr(m.expr) for m in derived_math(Leaky(1e-3)))
    assert not re.search(r"\d{6,}/\d{6,}", text), text
    assert "0.97*z" in text and "0.07*y_ref" in text and "0.3333333333333333*z" in text, text
    k = (math.pi / 7) * (math.e / 5) * (math.sqrt(2) / 9)
    m = re.search(r"([0-9.]+)\*y_ref \+ 0\.3333", text)
    assert m and abs(float(m.group(1)) - k) < 1e-15, text  # the folded product, at double precision


# --- Law(name=, title=) -----------------------------------------------------------------------------------
def test_law_takes_name_and_title():
    a, b = Leaky(1e-3, name="leaky_a", title="A"), Leaky(1e-3, name="leaky b")
    assert (a.name, a.title, b.name, b.title) == ("leaky_a", "A", "leaky_b", "leaky integrator")
    assert Leaky.name == "leaky"  # the class keeps its own
    gen = law_sources(b)
    assert "leaky_b.h" in gen.files and "void leaky_b_init(" in gen.files["leaky_b.h"]
    with pytest.raises(SmcgenError, match="unknown option 'nmae'"):
        Leaky(1e-3, nmae="x")


# --- listing builds no law ---------------------------------------------------------------------------------
LAZY = STATELESS.replace("    def define(self, b):\n", "    def define(self, b):\n        open(MARK, 'a').write('built\\n')\n") + '''
MARK = __file__ + ".built"

class Broken(P):
    name = "tank_broken"
    def define(self, b):
        raise RuntimeError("a bug in my law")
'''


def test_list_builds_no_law_and_a_define_error_surfaces_on_use(tmp_path, capsys):
    f = tmp_path / "tank.py"
    f.write_text(LAZY)
    mark = Path(str(f) + ".built")
    rc, out, err = run(capsys, "--model", str(f), "list")
    assert rc == 0 and "tank_p" in out and "tank_broken" in out, err
    assert not mark.exists()  # define() never ran
    rc, out, err = run(capsys, "--model", str(f), "inspect", "tank_p")
    assert rc == 0 and mark.read_text() == "built\n"
    rc, out, err = run(capsys, "--model", str(f), "inspect", "tank_broken")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and "tank.py (line" in lines[0] and "law tank_broken: RuntimeError: a bug in my law" in lines[0]


# --- header and documentation wording --------------------------------------------------------------------
def test_user_law_header_does_not_claim_a_paper(tmp_path, repo_root, capsys):
    rc, _, _ = run(capsys, "--model", str(repo_root / "examples" / "dc_motor.py"), "generate", "dc_motor_smc", "--out",
                   str(tmp_path), "--quiet")
    h = (tmp_path / "dc_motor" / "dc_motor_smc.h").read_text()
    assert rc == 0 and "the paper's parameter values" not in h and "the model file's, not a paper's" in h
    bundled = (repo_root / "generated" / "gtestd" / "gtestd_pid.h").read_text()
    assert "Fill *p with the paper's parameter values." in bundled  # the bundled laws' defaults are the papers'


def test_control_output_is_documented_by_its_name():
    law = TDESlidingMode(1e-3, output="q", control="tau", u_limits=(-2.0, 2.0))
    h = law_sources(law).files["tde_sliding_mode.h"]
    assert re.search(r"double tau; /\* control signal tau = u_eq \+ u_sw, limited to \[-2, 2\]", h), h
    assert "control signal u" not in h
    assert any(m[0] == "control" and "the output tau" in m[2] for m in law.math())


def test_delay_line_of_one_sample_is_documented_once():
    law = TDESlidingMode(1e-3, output="y")
    docs = {s.name: s.doc for s in law.slots}
    assert docs["tde_u"] == "delay line: tde_u(k-1)"
    law5 = TDESlidingMode(1e-3, output="y", nu=5e-3)
    assert {s.name: s.doc for s in law5.slots}["tde_u"] == "delay line: tde_u(k-1) ... tde_u(k-5)"
    assert compile_check(law_sources(law).files, list(STRICT_FLAGS)).returncode == 0


# --- a reader that closes the pipe early -------------------------------------------------------------------
def test_json_into_a_pipe_closed_early():
    """`smcgen inspect fomr --json | head -c 200`: a normal end (exit 0), no traceback, no second error."""
    p = subprocess.Popen([sys.executable, "-m", "smcgen", "inspect", "fomr", "--json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    head = p.stdout.read(200)
    p.stdout.close()  # the reader stops here
    err = p.stderr.read().decode()
    rc = p.wait(timeout=300)
    assert head.startswith(b"{") and rc == 0 and err == "", (rc, err)
