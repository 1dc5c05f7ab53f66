"""The pytest plugin (smcgen.pytest_plugin): a model file's laws as tests, from a scratch folder.

The README section "Testing your model with pytest" runs verbatim (examples/dc_motor.py and
examples/pi_law.py copied into the folder first); further cases check that the plugin's tests fail
when they should: a failing condition, an expected failure that passes, a float bound too tight,
a model file with an error, a fixture without a model.
"""
import re
import shutil
import subprocess
import sys
import textwrap

import pytest

import _readme


@pytest.fixture
def folder(tmp_path, repo_root):
    for name in ("dc_motor.py", "pi_law.py"):
        shutil.copy(repo_root / "examples" / name, tmp_path / name)
    return tmp_path


def pytest_in(folder, *args):
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args], cwd=folder, capture_output=True,
                          text=True, env=_readme.environment(), timeout=600)


def outcomes(stdout):
    """``{nodeid: outcome}`` of a ``-rA`` summary."""
    return {m.group(2): m.group(1) for m in re.finditer(r"^(PASSED|FAILED|XFAIL|XPASS|ERROR|SKIPPED) (\S+)", stdout, re.M)}


def test_readme_section_verbatim(folder):
    text = _readme.section("Testing your model with pytest")
    files = [mk for mk, _, _ in _readme.blocks(text) if mk.startswith("file:")]
    assert files == ["file: dc_motor_pi.py", "file: test_dc_motor.py", "file: conftest.py"]
    out = _readme.run_section(text, folder)
    first = next(r for c, r in out.items() if c.startswith("pytest --smcgen-model dc_motor.py"))
    ids = re.findall(r"^(dc_motor\.py::\S+) PASSED", first.stdout, re.M)
    # the plugin checks what inspect checks: with the plant given to the law, also its relative degree
    assert ids == ["dc_motor.py::dc_motor_smc::condition[relative_degree]", "dc_motor.py::dc_motor_smc::condition[tde_contraction]", "dc_motor.py::dc_motor_smc::condition[closed_loop_surface]",
                   "dc_motor.py::dc_motor_smc::condition[reaching]", "dc_motor.py::dc_motor_smc::condition[discrete_boundary_layer]",
                   "dc_motor.py::dc_motor_smc::compile[double]", "dc_motor.py::dc_motor_smc::compile[float]",
                   "dc_motor.py::dc_motor_smc::verify[step]", "dc_motor.py::dc_motor_smc::float[step]",
                   "dc_motor.py::dc_motor_smc::verify[sine]", "dc_motor.py::dc_motor_smc::float[sine]"], first.stdout
    assert "11 passed" in first.stdout
    pi = next(r for c, r in out.items() if "dc_motor_pi.py" in c)
    assert "XFAIL dc_motor_pi.py::dc_motor_pi_fast::condition[routh] - Ki = 100 > a Kp = 76" in pi.stdout, pi.stdout
    assert re.search(r"\b\d+ passed, 1 xfailed\b", pi.stdout) and "failed," not in pi.stdout.replace("xfailed", "")
    last = out["pytest -q -rx"]
    # both model files through conftest.py, and the three tests of test_dc_motor.py (each narrowed to one law)
    m = re.search(r"(\d+) passed, 1 xfailed", last.stdout)
    assert m and int(m.group(1)) == int(re.search(r"(\d+) passed", pi.stdout).group(1)) + 11 + 3, last.stdout


def test_readme_float_figures_are_measured(folder):
    """The README states the DC motor's float envelopes (1.2e-5 and 1.3e-5); they are the measured ones."""
    sys.path.insert(0, str(folder))
    try:
        from smcgen.pipeline.user import load_case
        from smcgen.pipeline.verify import float_envelope

        case = load_case(folder / "dc_motor.py")
        env = {sc.key: float_envelope(sc.closed_loop(case, "dc_motor_smc"))["envelope"] for sc in case.scenarios()}
    finally:
        sys.path.remove(str(folder))
    assert f"{env['step']:.2g}" == "1.2e-05" and f"{env['sine']:.2g}" == "1.3e-05", env
    assert "the DC motor measures 1.2e-5 and\n1.3e-5" in _readme.section("Testing your model with pytest")


BAD = '''
from dc_motor import *  # noqa: F401,F403
from dc_motor import DCMotor, TDESlidingMode, TS

PLANT = DCMotor
CASE_KEY = "dc_bad"
COMMON = dict(output="theta", order=2, control="V", unit="rad", u_limits=(-12.0, 12.0))
LAWS = [
    TDESlidingMode(TS, name="weak", gains={"chi": 1500.0, "lam": 20.0, "kappa": 40.0, "Delta": 0.5},
                   assume={"chi_plant": 1250.0, "G_tilde_max": 50.0}, **COMMON),
    TDESlidingMode(TS, name="strong", gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
                   assume={"chi_plant": 1250.0, "G_tilde_max": 50.0}, **COMMON),
]
EXPECTED_FAILURES = {"strong": {"reaching": "claimed, but it holds"}}
FLOAT_BOUND = {"strong": 1e-9}
'''


def test_failing_checks_fail(folder):
    (folder / "bad.py").write_text(BAD)
    r = pytest_in(folder, "--smcgen-model", "bad.py", "-rA", "-q", "--smcgen-horizon", "0.2")
    res = outcomes(r.stdout)
    assert r.returncode == 1, r.stdout
    assert res["bad.py::weak::condition[reaching]"] == "FAILED"  # kappa = 40 < G_tilde_max = 50, not listed
    assert "[FAIL] G_tilde_max < kappa (dV/dt <= -(kappa - G_tilde_max)|s| < 0) (Lyapunov): value 50, bound 40, margin -10" in r.stdout
    assert res["bad.py::strong::condition[reaching]"] == "FAILED"  # expected to fail, passes: strict xfail
    assert "[XPASS(strict)] claimed, but it holds" in r.stdout
    assert res["bad.py::strong::float[step]"] == "FAILED" and "> bound 1e-09" in r.stdout
    assert res["bad.py::weak::float[step]"] == "PASSED" and res["bad.py::weak::verify[step]"] == "PASSED"
    assert res["bad.py::strong::compile[float]"] == "PASSED"
    assert "Traceback" not in r.stdout  # the plugin's failures are their reports, not stack traces


def test_unknown_expected_failure_is_a_collection_error(folder):
    (folder / "bad.py").write_text(BAD.replace('"reaching": "claimed, but it holds"', '"reachng": "typo"'))
    r = pytest_in(folder, "--smcgen-model", "bad.py", "-q", "--collect-only")
    assert r.returncode != 0 and "EXPECTED_FAILURES['strong'] names 'reachng', not a required condition" in r.stdout


def test_model_file_error_is_one_line(folder):
    (folder / "broken.py").write_text("import casadi\nx = undefined_name\n")
    r = pytest_in(folder, "--smcgen-model", "broken.py", "-q")
    assert r.returncode != 0 and "smcgen: model file broken.py (line 2): NameError: name 'undefined_name' is not defined" in r.stdout


def test_fixture_without_model_is_a_usage_error(folder):
    (folder / "test_x.py").write_text(textwrap.dedent('''
        def test_x(smcgen_law):
            assert smcgen_law
    '''))
    r = pytest_in(folder, "-q")
    assert r.returncode != 0 and "uses smcgen_law, but no smcgen model file is given" in r.stdout


def test_plugin_is_inert_without_models(folder):
    (folder / "test_y.py").write_text("def test_y():\n    assert True\n")
    r = pytest_in(folder, "-q", "test_y.py")
    assert r.returncode == 0 and "1 passed" in r.stdout


def test_ini_file_names_models(folder):
    (folder / "pytest.ini").write_text("[pytest]\nsmcgen_models = dc_motor.py\n")
    r = pytest_in(folder, "-q", "--collect-only")
    assert "11 tests collected" in r.stdout, r.stdout


def test_node_ids_of_a_model_file_beside_the_project_select(folder):
    """conftest.py names ../dc_motor.py: the ids start with the file's path, and pytest runs an id it printed."""
    proj = folder / "proj"
    proj.mkdir()
    (proj / "conftest.py").write_text('SMCGEN_MODELS = ["../dc_motor.py"]\n')
    r = pytest_in(proj, "-q", "--collect-only")
    ids = [ln for ln in r.stdout.splitlines() if "::" in ln]
    assert len(ids) == 11 and all(i.startswith("../dc_motor.py::dc_motor_smc::") for i in ids), r.stdout
    r = pytest_in(proj, "-q", "-rA", next(i for i in ids if i.endswith("::condition[reaching]")))
    assert r.returncode == 0 and "1 passed" in r.stdout and "::condition[reaching]" in r.stdout, r.stdout + r.stderr


HOT = '''
from thermal_chain import *  # noqa: F401,F403 - the plant, the scenes and the law class of thermal_chain.py
from thermal_chain import TS, ChainPI, ThermalChain

PLANT = ThermalChain
CASE_KEY = "thermal_hot"
LAWS = [ChainPI(TS, name="thermal_pi_hot", output="T3", control="P", unit="degC", u_limits=(0.0, 100.0),
                gains={"Kp": 20.0, "Ki": 100.0})]
EXPECTED_FAILURES = {"thermal_pi_hot": {"closed_loop_poles": "Ki = 100 puts two poles in the right half plane"}}
FLOAT_BOUND = {"thermal_pi_hot": {"sine": 1e-12}}
'''


def test_relative_degree_three_plant_of_a_user(folder, repo_root):
    """A second user plant (examples/thermal_chain.py): three thermal masses, relative degree 3, operating
    point 20 degC, a law whose condition reads the plant (self.plant), the generic scenes around 20 degC."""
    shutil.copy(repo_root / "examples" / "thermal_chain.py", folder / "thermal_chain.py")
    r = pytest_in(folder, "--smcgen-model", "thermal_chain.py", "-rA", "-q")
    res = outcomes(r.stdout)
    assert r.returncode == 0, r.stdout
    assert res == {f"thermal_chain.py::thermal_pi::{c}": "PASSED" for c in (
        "condition[closed_loop_poles]", "compile[double]", "compile[float]", "verify[step]", "float[step]", "verify[sine]",
        "float[sine]")}, r.stdout
    (folder / "hot.py").write_text(HOT)
    r = pytest_in(folder, "--smcgen-model", "hot.py", "-rA", "-q", "--smcgen-horizon", "1.0")
    res = outcomes(r.stdout)
    assert res["hot.py::thermal_pi_hot::condition[closed_loop_poles]"] == "XFAIL", r.stdout
    assert res["hot.py::thermal_pi_hot::float[sine]"] == "FAILED" and "> bound 1e-12" in r.stdout  # the per-scene bound
    assert res["hot.py::thermal_pi_hot::float[step]"] == "PASSED"  # the default bound on the other scene
    assert "Traceback" not in r.stdout


def test_thermal_chain_scenes_start_at_the_operating_point(repo_root):
    sys.path.insert(0, str(repo_root / "examples"))
    try:
        from smcgen.core.decoupling import analyse_decoupling
        from smcgen.pipeline.user import load_case

        case = load_case(repo_root / "examples" / "thermal_chain.py")
        assert case.operating_point() == 20.0
        step = case.scenario("step").closed_loop(case, "thermal_pi")
        sine = case.scenario("sine").closed_loop(case, "thermal_pi")
        assert set(step.exo_dict["T3_ref"]) == {25.0}
        assert sine.exo_dict["T3_ref"][0] == 20.0 and abs(sine.exo_dict["T3_ref"].mean() - 20.0) < 0.05
        r = step.run_reference()
        assert r["T3"][0] == 20.0 and abs(r["e"][-1]) < 1e-3  # settles at 25 degC with the fan on from 5 s
        assert analyse_decoupling(case.plants()[0]).relative_degrees == [3]
    finally:
        sys.path.remove(str(repo_root / "examples"))


def test_wrongly_sized_output_is_one_collection_line(folder):
    src = (folder / "dc_motor.py").read_text()
    (folder / "wrong.py").write_text(src + '''

from smcgen.core import Law, Param, ParamSet
import casadi as _ca


class Wrong(Law):
    name = "wrong_size"
    inputs = (Signal("theta"), Signal("theta_ref"))
    outputs = (Signal("V"), Signal("s"))
    params = ParamSet([Param("k", 1.0)])

    def define(self, b):
        s = b.inp.theta_ref - b.inp.theta
        b.output("V", b.p.k * s)
        b.output("s", _ca.vertcat(s, s))


LAWS = [Wrong]
''')
    r = pytest_in(folder, "--smcgen-model", "wrong.py", "-q")
    assert r.returncode != 0 and "Traceback" not in r.stdout and len(r.stdout.splitlines()) < 20, r.stdout
    assert ("smcgen: model file wrong.py: law wrong_size: output 's' is declared of size 1 (a scalar Signal) "
            "but is set to an expression of size 2x1") in r.stdout, r.stdout
