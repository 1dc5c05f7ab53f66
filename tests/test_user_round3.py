"""What a new user with an own relative-degree-3 plant runs into: each bad input is one line with its
exit code, and what the documentation promises is what the code does."""
import textwrap

import pytest
import sympy as sp

from smcgen.cli import main
from smcgen.pipeline.registry import clear_user_modules


@pytest.fixture(autouse=True)
def _clean():
    clear_user_modules()
    yield
    clear_user_modules()


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("smcgen: error: "), err
    return lines[0]


@pytest.fixture
def dc(repo_root):
    return str(repo_root / "examples" / "dc_motor.py")


def model(tmp_path, body, name="m.py"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return str(p)


# a law of the user's own, built from the blocks, whose output "s" is set to a 2-vector
WRONG_SIZE = '''
import casadi as ca
from smcgen.core import Law, Param, ParamSet, Plant, Signal

class P(Plant):
    name = "p3"
    states = (Signal("x1"), Signal("x2"))
    x0 = (0.0, 0.0)
    inputs = (Signal("u"),)
    outputs = (Signal("x1"),)
    def dynamics(self, x, u, d, th):
        return ca.vertcat(x.x2, u.u)

class L(Law):
    name = "wrong_size"
    inputs = (Signal("x1"), Signal("x1_ref"), Signal("x1_ref_dot"), Signal("x1_ref_ddot"))
    outputs = (Signal("u"), Signal("s"))
    params = ParamSet([Param("k", 1.0)])
    def define(self, b):
        s = b.inp.x1_ref - b.inp.x1
        b.output("u", b.p.k * s)
        b.output("s", ca.vertcat(s, s))
'''


@pytest.mark.parametrize("command", [["inspect", "wrong_size"], ["generate", "wrong_size", "--out", "OUT"],
                                     ["simulate", "p3:step", "--engine", "reference"], ["verify", "wrong_size", "--horizon", "0.01"]])
def test_wrongly_sized_output_is_one_line(capsys, tmp_path, command):
    path = model(tmp_path, WRONG_SIZE)
    command = [str(tmp_path / "out") if c == "OUT" else c for c in command]
    rc, out, err = run(capsys, "--model", path, *command)
    line = one_line_error(err)
    assert rc == 2, err
    assert "law wrong_size: output 's' is declared of size 1 (a scalar Signal) but is set to an expression of size 2x1" in line


def test_undeclared_output_is_named(tmp_path):
    from smcgen.core import SmcgenError
    from smcgen.pipeline.user import load_case

    case = load_case(model(tmp_path, WRONG_SIZE.replace('b.output("s", ca.vertcat(s, s))', 'b.output("ss", s)')))
    with pytest.raises(SmcgenError, match=r"law wrong_size: output 'ss' is not declared \(did you mean 's'\?\); declared outputs: u, s"):
        case.law("wrong_size").step_function


def test_pretty_names_keep_their_subscripts():
    from smcgen.core.mathview import MathItem

    for unicode in (True, False):
        text = MathItem("u", sp.Eq(sp.Symbol("u"), sp.Symbol("x1_ref_ddot") + sp.Symbol("theta_ref_ddot")), "").text(unicode)
        assert "x1_ref_ddot" in text and "_ref_ddot" in text.split("+")[1], text
        assert "ḋ" not in text
    assert "θ_ref_ddot" in MathItem("a", sp.Symbol("theta_ref_ddot")).text(True)
    assert MathItem("a", sp.Symbol("x_1")).text(True) == "x₁"  # plain subscripts as SymPy prints them


def _dc_with(tmp_path, repo_root, old, new):
    src = (repo_root / "examples" / "dc_motor.py").read_text()
    assert old in src
    return model(tmp_path, src.replace(old, new), name="dc_motor.py")


@pytest.mark.parametrize("old, new, code, needle", [
    ('"kappa": 200.0', '"kapa": 200.0', 2, "unknown gain 'kapa' (did you mean 'kappa'?); known: chi, lam, kappa, Delta"),
    ('"s0": 20.0', '"s_0": 20.0', 2, "unknown assumption 's_0' (did you mean 's0'?)"),
    ("order=2,", "ordr=2,", 2, "unknown option 'ordr' (did you mean 'order'?)"),
    ('"theta_ref": THETA_RANGE', '"theta_rf": THETA_RANGE', 2, "option input_ranges names unknown input 'theta_rf'"),
    ('"kappa": 200.0', '"kappa": -1.0', 3, "parameter kappa = -1.0 violates kappa > 0 (reaching law)"),
    ('"kappa": 200.0', '"kappa": "big"', 3, "parameter kappa = 'big' is not a number"),
])
def test_unknown_names_in_a_model_file_are_usage_errors(capsys, tmp_path, repo_root, old, new, code, needle):
    """One rule for every unknown name (exit 2, as --help says); a known name with a bad value is exit 3."""
    path = _dc_with(tmp_path, repo_root, old, new)
    rc, out, err = run(capsys, "--model", path, "list")
    assert rc == code and needle in one_line_error(err), err


def test_help_documents_exit_2_for_unknown_names(capsys):
    with pytest.raises(SystemExit):
        main(["list", "--help"])
    out = capsys.readouterr().out
    assert "2 usage or input error (arguments, unknown names, model files)" in " ".join(out.split())


def test_gain_defaults_are_public_api():
    from smcgen.core import Param, ParameterError, ParamSet, UnknownNameError, positive

    gains = ParamSet([Param("kp", 1.0, conditions=(positive(),)), Param("ki", 2.0, conditions=(positive(),))])
    new = gains.with_defaults({"ki": 5.0}, "my law", "gain")
    assert new.defaults() == {"kp": 1.0, "ki": 5.0} and gains.defaults() == {"kp": 1.0, "ki": 2.0}
    with pytest.raises(UnknownNameError, match=r"my law: unknown gain 'kq' \(did you mean 'kp'\?\); known: kp, ki") as exc:
        gains.with_defaults({"kq": 1.0}, "my law", "gain")
    assert exc.value.exit_code == 2 and isinstance(exc.value, ParameterError)
    with pytest.raises(ParameterError, match=r"my law: parameter ki = -1.0 violates ki > 0") as exc:
        gains.with_defaults({"ki": -1.0}, "my law", "gain")
    assert exc.value.exit_code == 3


OWN_SCENES = '''
import numpy as np
from dc_motor import DCMotor, LAWS, TS  # noqa: F401
from smcgen.core import ClosedLoop, Scenario

PLANT = DCMotor
CASE_KEY = "dc_own"
HORIZON = {horizon}

def make(law):
    N = int(round(HORIZON / TS))
    return ClosedLoop(law, DCMotor(), N, {{"theta_ref": np.ones(N), "theta_ref_dot": np.zeros(N), "theta_ref_ddot": np.zeros(N)}})

SCENARIOS = [{scene}]
'''


@pytest.mark.parametrize("horizon, scene, needle", [
    ("-1.0", 'Scenario("hold", "hold", ["dc_motor_smc"], make)', "HORIZON = -1.0 violates HORIZON > 0 (seconds)"),
    ("float('nan')", 'Scenario("hold", "hold", ["dc_motor_smc"], make)', "HORIZON = nan violates HORIZON > 0"),
    ("0.1", 'Scenario("a b", "hold", ["dc_motor_smc"], make)', "(line 14): Scenario key = 'a b' violates key letters, digits"),
    ("0.1", 'Scenario("hold", "hold", "dc_motor_smc", make)', "Scenario hold: laws = 'dc_motor_smc' violates laws a list of law names"),
    ("0.1", 'Scenario("hold", "hold", ["dc_motor_smc"], None)', "Scenario hold: make = None violates make a function law -> ClosedLoop"),
    ("0.1", 'Scenario("hold", "hold", ["dc_motor_sm"], make)', "scene hold names law 'dc_motor_sm' (did you mean 'dc_motor_smc'?)"),
    ("0.1", 'Scenario("hold", "hold", ["dc_motor_smc"], lambda law: np.zeros(-1))',
     "scene hold: make(dc_motor_smc): ValueError: negative dimensions are not allowed"),
    ("0.1", 'Scenario("hold", "hold", ["dc_motor_smc"], lambda law: 3)', "scene hold: make(dc_motor_smc) returned int, not a"),
])
def test_own_scenes_are_checked_where_they_are_made(capsys, tmp_path, repo_root, horizon, scene, needle):
    for name in ("dc_motor.py",):
        (tmp_path / name).write_text((repo_root / "examples" / name).read_text())
    path = model(tmp_path, OWN_SCENES.format(horizon=horizon, scene=scene), name="own.py")
    rc, out, err = run(capsys, "--model", path, "verify", "dc_motor_smc", "--horizon", "0.01")
    assert rc == 2 and needle in one_line_error(err), err


def test_own_scene_that_is_right_runs(capsys, tmp_path, repo_root):
    (tmp_path / "dc_motor.py").write_text((repo_root / "examples" / "dc_motor.py").read_text())
    path = model(tmp_path, OWN_SCENES.format(horizon="0.05", scene='Scenario("hold", "hold", ["dc_motor_smc"], make)'), name="own.py")
    rc, out, err = run(capsys, "--model", path, "simulate", "dc_own:hold", "--engine", "reference")
    assert rc == 0 and "dc_motor_smc" in out, err


@pytest.mark.parametrize("command", [
    ["simulate", "dc_motor:step", "--engine", "reference"], ["generate", "dc_motor_smc"], ["run", "--case", "dc_motor"],
    ["bench", "--law", "dc_motor_smc"], ["sweep", "dc_motor:step", "-n", "2"], ["tune", "dc_motor_smc", "--scene", "dc_motor:step"],
])
@pytest.mark.parametrize("below", [False, True])
def test_output_folder_that_is_a_file_is_one_message_before_any_work(capsys, tmp_path, dc, command, below):
    (tmp_path / "taken").write_text("a file\n")
    out = tmp_path / "taken" / "sub" if below else tmp_path / "taken"
    rc, stdout, err = run(capsys, "--model", dc, *command, "--out", str(out))
    where = f": {tmp_path / 'taken'} is a file" if below else " is a file"
    assert rc == 2 and one_line_error(err) == f"smcgen: error: output folder {out}{where}, not a folder; choose another --out"
    assert stdout == ""  # nothing measured, simulated or printed before the refusal


OLD_RELEASE_MODEL = '''
"""A model file written for the previous release: old import names, Param fields by position, Integrator."""
import casadi as ca

from smcgen.law import Law
from smcgen.params import Param, ParamSet, positive
from smcgen.plant import Plant
from smcgen.symbolic import Signal
from smcgen.laws.blocks.memory import Integrator


class Tank(Plant):
    name = "old_tank"
    states = (Signal("h", "m", "level"),)
    x0 = (0.0,)
    inputs = (Signal("q", "m/s", "inflow per area"),)
    outputs = (Signal("h", "m", "level"),)
    params = ParamSet([Param("a", 0.5, "1/s", "outflow rate", "a", "plant", (positive(),))])

    def dynamics(self, x, u, d, th):
        return ca.vertcat(u.q - th.a * x.h)


class OldPI(Law):
    name = "old_pi"
    inputs = (Signal("h"), Signal("h_ref"), Signal("h_ref_dot"))
    outputs = (Signal("q"), Signal("e"))
    params = ParamSet([Param("kp", 2.0, "-", "proportional gain"), Param("ki", 1.0, "1/s", "integral gain")])

    def define(self, b):
        e = b.inp.h_ref - b.inp.h
        it = Integrator(b, "int_e", e)
        it.commit()
        b.output("q", b.p.kp * e + b.p.ki * it.value)
        b.output("e", e)
'''


def test_previous_release_model_file_loads_with_warnings_naming_the_new_names(tmp_path):
    import subprocess
    import sys

    import _readme

    (tmp_path / "old.py").write_text(OLD_RELEASE_MODEL)
    r = subprocess.run([sys.executable, "-m", "smcgen", "--model", "old.py", "simulate", "old_tank:step", "--engine", "reference"],
                       cwd=tmp_path, capture_output=True, text=True, env=_readme.environment(), timeout=300)
    assert r.returncode == 0 and "old_pi" in r.stdout, r.stderr
    for old, new in (("smcgen.law", "smcgen.core.law"), ("smcgen.params", "smcgen.core.params"), ("smcgen.plant", "smcgen.core.plant"),
                     ("smcgen.symbolic", "smcgen.core.symbolic"),
                     ("smcgen.laws.blocks.memory.Integrator", "smcgen.laws.blocks.memory.integral")):
        assert f"DeprecationWarning: {old} is deprecated and will be removed in the next release; use {new}" in r.stderr, r.stderr
    assert ("DeprecationWarning: Param('a', 0.5, '1/s', 'outflow rate', 'a', 'plant', (Condition(" in r.stderr
            and "use Param('a', 0.5, unit=..., doc=..., symbol=..., eq=..., conditions=...) (keywords) instead" in r.stderr), r.stderr
    assert "old.py:5: DeprecationWarning: smcgen.law is deprecated" in r.stderr  # at the user's line


def test_old_names_are_the_new_objects():
    import importlib

    with pytest.warns(DeprecationWarning, match="use smcgen.laws.blocks.memory.integral"):
        from smcgen.laws.blocks.memory import Integrator  # noqa: F401
    from smcgen.core import law, params, plant, symbolic

    for mod, new in (("smcgen.law", law), ("smcgen.params", params), ("smcgen.plant", plant), ("smcgen.symbolic", symbolic)):
        assert importlib.import_module(mod) is new
    from smcgen.core import Param

    with pytest.warns(DeprecationWarning, match=r"Param\('k', 1.0, unit=..., doc=...\) \(keywords\)"):
        p = Param("k", 1.0, "1/s", "a gain")
    assert (p.unit, p.doc) == ("1/s", "a gain")
    with pytest.raises(TypeError, match="multiple values for argument 'unit'"):
        Param("k", 1.0, "1/s", unit="s")
    with pytest.raises(ImportError, match="cannot import name 'Integrater'"):
        from smcgen.laws.blocks.memory import Integrater  # noqa: F401


def test_float_bound_per_law_and_scene(tmp_path):
    import types

    from smcgen.pipeline.user import ModelFileError, float_bound

    mod = types.SimpleNamespace(__smcgen_path__=tmp_path / "m.py", FLOAT_BOUND={"a": {"step": 1e-9}, "b": 2e-3})
    assert float_bound(mod, "a", "step", ["step", "sine"]) == 1e-9
    assert float_bound(mod, "a", "sine", ["step", "sine"]) is None  # the default bound applies
    assert float_bound(mod, "b", "sine") == 2e-3 and float_bound(mod, "c", "step") is None
    mod.FLOAT_BOUND = {"a": {"stp": 1e-9}}
    with pytest.raises(ModelFileError, match=r"FLOAT_BOUND\['a'\] names scene 'stp' \(did you mean 'step'\?\)"):
        float_bound(mod, "a", "step", ["step", "sine"])
    mod.FLOAT_BOUND = {"a": {"step": -1.0}}
    with pytest.raises(ModelFileError, match=r"FLOAT_BOUND\['a'\]\['step'\] = -1.0 violates FLOAT_BOUND > 0"):
        float_bound(mod, "a", "step", ["step"])


def test_float_envelope_is_what_the_readme_says(repo_root, tmp_path):
    """README: each state's largest float-vs-double difference divided by its peak |x| over the run."""
    import numpy as np
    import _readme

    from smcgen.cbuild.compiled import run_driver
    from smcgen.pipeline.user import load_case
    from smcgen.pipeline.verify import float_envelope

    text = " ".join(_readme.section("Testing your model with pytest").split())
    assert "`max_k |x_float - x_double|` of each state divided by that state's peak `|x|` over the run" in text
    assert "relative to the state's range" not in text
    case = load_case(repo_root / "examples" / "dc_motor.py")
    cl = case.scenario("sine").closed_loop(case, "dc_motor_smc").truncated(300)
    xd, xf = cl.run_reference().x, run_driver(cl, "float").x
    expected = np.max(np.max(np.abs(xf - xd), axis=0) / np.max(np.abs(xd), axis=0))
    assert float_envelope(cl)["envelope"] == pytest.approx(expected, rel=1e-12)
    ranges = np.ptp(xd, axis=0)
    assert not np.isclose(expected, np.max(np.max(np.abs(xf - xd), axis=0) / ranges), rtol=1e-3)  # the two readings differ here


def test_error_in_a_users_conditions_is_one_line(capsys, tmp_path):
    body = WRONG_SIZE.replace('b.output("s", ca.vertcat(s, s))', 'b.output("s", s)') + '''
    def conditions(self, values, assumptions=None):
        return [1 / 0]
'''
    path = model(tmp_path, body)
    for command in (["inspect", "wrong_size"], ["generate", "wrong_size", "--out", str(tmp_path / "g")]):
        rc, out, err = run(capsys, "--model", path, *command)
        assert rc == 2 and one_line_error(err) == ("smcgen: error: law wrong_size: conditions() (m.py, line 25): ZeroDivisionError: "
                                                  "division by zero"), err
