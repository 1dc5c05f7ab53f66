"""User model files: loading, the generic tracking case, laws of the user's own, readable math."""
import textwrap

import pytest
import sympy as sp

from smcgen.pipeline.registry import all_cases, clear_user_modules, register_user_module
from smcgen.cli import main
from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.core.mathview import derived_math, items, latex_png
from smcgen.cbuild.compiled import run_c


@pytest.fixture(autouse=True)
def _clean():
    clear_user_modules()
    yield
    clear_user_modules()


FIRST_ORDER = textwrap.dedent('''
    """A first-order thermal plant with a law of the user's own (a PI)."""
    import casadi as ca

    from smcgen.core.law import Law
    from smcgen.laws.blocks.memory import integrate
    from smcgen.core.params import Param, ParamSet, positive
    from smcgen.core.plant import Plant
    from smcgen.core.symbolic import Signal

    TS = 0.01
    HORIZON = 0.5


    class Oven(Plant):
        name = "oven"
        title = "Oven"
        states = (Signal("T", "K"),)
        x0 = (0.0,)
        inputs = (Signal("P", "W"),)
        outputs = (Signal("T", "K"),)
        params = ParamSet([Param("tau", 0.2, unit="s", doc="time constant", conditions=(positive(),))])

        def dynamics(self, x, u, d, th):
            return (u.P - x.T) / th.tau


    class MyPI(Law):
        name = "oven_pi"
        title = "oven PI"
        inputs = (Signal("T"), Signal("T_ref"))
        outputs = (Signal("P"), Signal("e"))
        params = ParamSet([Param("kp", 2.0, conditions=(positive(),)), Param("ki", 5.0, conditions=(positive(),))])

        def define(self, b):
            e = b.inp.T_ref - b.inp.T
            b.output("P", b.p.kp * e + b.p.ki * integrate(b, "ie", e))
            b.output("e", e)
''')


def test_user_law_and_first_order_generic_law(tmp_path):
    f = tmp_path / "oven.py"
    f.write_text(FIRST_ORDER + textwrap.dedent('''
        from smcgen.laws.tde_sliding_mode import TDESlidingMode
        LAWS = [MyPI, lambda Ts: TDESlidingMode(Ts, name="oven_smc", output="T", order=1, gains={"chi": 5.0, "kappa": 20.0, "lam": 20.0, "Delta": 0.5})]
    '''))
    case = register_user_module(f)
    assert case.key == "oven" and "oven" in all_cases() and "gtestd" in all_cases()
    assert [e.key for e in case.law_entries()] == ["oven_pi", "oven_smc"]
    assert [s.key for s in case.scenarios()] == ["step", "sine"]
    assert main(["--model", str(f), "verify", "oven_pi", "--quiet"]) == 0
    assert main(["--model", str(f), "verify", "oven_smc", "--quiet"]) == 0
    sc = case.scenario("step")
    r = run_c(sc.closed_loop(case, "oven_smc"))
    assert abs(r["e"][-1]) < 1e-3  # the first-order TDE law tracks the step


def test_scenario_factory_and_default_laws(tmp_path):
    f = tmp_path / "oven2.py"
    f.write_text(FIRST_ORDER + textwrap.dedent('''
        import numpy as np
        from smcgen.core.simulate import ClosedLoop

        def scenario(law):
            N = 20
            return ClosedLoop(law, Oven(), N, {"T_ref": np.ones(N)})
    '''))
    case = register_user_module(f)
    assert [e.key for e in case.law_entries()] == ["oven_pi"]  # the Law subclass of the file, built with TS
    assert case.law("oven_pi").Ts == 0.01
    assert [s.key for s in case.scenarios()] == ["custom"]
    assert main(["--model", str(f), "verify", "oven_pi", "--quiet"]) == 0


def test_inspect_json_has_math_and_conditions(tmp_path, capsys, repo_root):
    import json

    assert main(["--model", str(repo_root / "examples" / "dc_motor.py"), "inspect", "dc_motor_smc", "--json",
                 "--set", "G_tilde_max=300"]) == 1  # the assumption now breaks kappa > G_tilde_max
    info = json.loads(capsys.readouterr().out)
    names = [m["name"] for m in info["math"]]
    assert {"sliding surface", "equivalent law", "switching law", "Lyapunov function", "Lyapunov derivative"} <= set(names)
    reach = next(c for c in info["conditions"] if c["name"] == "reaching")
    assert not reach["passed"] and reach["value"] == 300 and reach["bound"] == 200 and reach["margin"] == -100
    assert info["assumptions"]["G_tilde_max"] == 300


def test_plant_inspection_of_user_plant(repo_root, capsys):
    assert main(["--model", str(repo_root / "examples" / "dc_motor.py"), "inspect", "dc_motor"]) == 0
    out = capsys.readouterr().out
    assert "dc_motor" in out and "2" in out  # relative degree 2 from V to theta


@pytest.mark.parametrize("key", ["gtestd_pid", "gtestd_tde_mfipidc", "gtestd_tde_gtsmc_mfipidc", "gtestd_tde_gfoftsmc_mfipidc",
                                 "gtestd_tde_anngfoftsmc_mfipidc"])
def test_gtestd_laws_declare_equivalent_and_switching_math(key):
    from smcgen.pipeline.registry import find_law

    _, entry = find_law(key)
    its = items(entry.factory())
    names = {m.name for m in its}
    assert "tracking error" in names
    if "smc" in key:
        assert {"sliding surface", "equivalent law", "switching law", "control"} <= names
    for m in its:
        assert m.latex and m.text()
    assert sum(latex_png(m.latex) is not None for m in its) >= len(its) - 1  # mathtext renders (almost) all


def test_generic_law_derivation_and_default_math():
    law = TDESlidingMode(1e-3, order=2)
    checks = {c.name: c for c in law.conditions(law.resolve())}
    assert checks["closed_loop_surface"].passed  # the law substituted into ds/dt gives -G_tilde - kappa sw(s)
    s, Gt, kappa = sp.Symbol("s", real=True), sp.Symbol("G_tilde", real=True), sp.Symbol("kappa", positive=True)
    # derived from the law's graph: dV/dt outside the boundary layer
    assert sp.simplify(law.lyapunov_derivative() - (-Gt * s - kappa * sp.Abs(s))) == 0
    # the default math() of any law: outputs read off the CasADi graph
    d = derived_math(law)
    assert d[0].name == "output u" and "chi" in d[0].plain()
    bad = law.conditions(law.resolve({"chi": 0.4}))  # chi_plant/chi = 2.5: the TDE error grows
    tde = next(c for c in bad if c.name == "tde_contraction")
    assert not tde.passed and tde.value == pytest.approx(1.5)


def test_default_math_of_a_large_law_uses_its_documented_equations():
    law = TDESlidingMode(1e-3, nu=0.4)  # a 400-sample delay line: too many instructions to print term by term
    its = derived_math(law)
    assert its[0].is_text and "too large to print" in its[0].plain()
    docs = {m.eq: m.plain() for m in its[1:]}
    assert docs["switching law"].startswith("u_sw = kappa sw(s) / chi") and "TDE" in docs
    assert all(m.latex == "" for m in its)  # shown as text, never handed to mathtext


def test_case_object_and_scenarios_list(tmp_path, capsys):
    f = tmp_path / "full.py"
    f.write_text(FIRST_ORDER + textwrap.dedent('''
        import numpy as np
        from smcgen.core.case import CaseStudy, LawEntry, Scenario
        from smcgen.core.simulate import ClosedLoop

        def ramp(law):
            N = 30
            t = law.Ts * np.arange(N)
            return ClosedLoop(law, Oven(), N, {"T_ref": t})

        class MyCase(CaseStudy):
            key = "my oven case"  # sanitised to a C identifier
            title = "my oven"

            def plants(self):
                return [Oven()]

            def law_entries(self):
                return [LawEntry("my_pi", "PI", lambda Ts=TS, **o: MyPI(Ts))]

            def scenarios(self):
                return [Scenario("ramp", "ramp", ["my_pi"], ramp)]

        CASE = MyCase()
    '''))
    assert main(["--model", str(f), "verify", "my_pi"]) == 0
    assert "PASS  my_oven_case:ramp" in capsys.readouterr().out
    g = tmp_path / "list.py"
    g.write_text(FIRST_ORDER + textwrap.dedent('''
        import numpy as np
        from smcgen.core.case import Scenario
        from smcgen.core.simulate import ClosedLoop

        SCENARIOS = [Scenario("hold", "hold 2 K", ["oven_pi"], lambda law: ClosedLoop(law, Oven(), 25, {"T_ref": np.full(25, 2.0)}))]
    '''))
    assert main(["--model", str(g), "simulate", "oven:hold", "--json"]) == 0
    import json

    runs = json.loads(capsys.readouterr().out)["runs"]
    assert runs[0]["law"] == "oven_pi" and runs[0]["samples"] == 25 and not runs[0]["diverged"]
