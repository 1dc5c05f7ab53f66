"""Rich display in notebooks: a law, a condition result, a plant (decoupling analysis), a simulation result."""
from __future__ import annotations

import html
import re
from pathlib import Path

import pytest

from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.pipeline.registry import clear_user_modules, find_law, register_user_module

MOTOR = Path(__file__).resolve().parents[1] / "examples" / "dc_motor.py"


@pytest.fixture(scope="module")
def motor():
    clear_user_modules()
    case = register_user_module(MOTOR)
    _, entry = find_law("dc_motor_smc")
    yield case, case.with_plant(entry.factory())
    clear_user_modules()


def test_law_shows_parameters_equations_and_conditions(motor):
    case, law = motor
    h = law._repr_html_()
    for p in law.params:
        assert f"<td>{p.name}</td>" in h
    assert "<td>user</td>" in h  # provenance of a model file's values
    checks = law.conditions(law.resolve())
    assert len(checks) >= 2
    for c in checks:
        assert html.escape(c.statement) in h
    assert h.count("data:image/png;base64,") >= 5  # the equations, rendered
    assert "derived: plant model dc_motor" in h and "yes (symbolic)" in h
    md = law._repr_markdown_()
    assert "| lam | 20 | 1/s |" in md and "$$ s = e \\lambda + \\dot{e} $$" in md


def test_condition_result_shows_its_status(motor):
    _, law = motor
    ok = {c.name: c for c in law.conditions(law.resolve())}
    bad = {c.name: c for c in law.conditions(law.resolve({"kappa": 1.0}))}
    name = next(n for n in ok if ok[n].passed and not bad[n].passed)
    assert '<b class="pass">PASS</b>' in ok[name]._repr_html_()
    assert '<b class="fail">FAIL</b>' in bad[name]._repr_html_()
    assert bad[name]._repr_markdown_().splitlines()[2].startswith("| FAIL |")
    latex = [c for c in ok.values() if c.latex]
    assert all(c._repr_latex_() == f"${c.latex}$" for c in latex)
    assert all(c._repr_latex_() is None for c in ok.values() if not c.latex)


def test_plant_shows_its_decoupling_analysis(motor):
    _, law = motor
    h = law.plant._repr_html_()
    assert "Inverse-system decoupling of dc_motor" in h and "relative degrees alpha = [2]" in h
    assert "<td>rank of D</td><td>1</td>" in h and "armature voltage" in h
    assert "decouplable" in law.plant._repr_markdown_()


def test_user_text_is_escaped():
    law = TDESlidingMode(1e-3, name="esc", title="<script>alert(1)</script>", output="y", order=1, control="u",
                         gains={"chi": 1.0, "lam": 1.0, "kappa": 1.0, "Delta": 0.5})
    h = law._repr_html_()
    assert "<script>alert" not in h and "&lt;script&gt;alert(1)&lt;/script&gt;" in h


def test_simulation_result_shows_and_plots(motor):
    case, law = motor
    sc = case.scenarios()[0]
    r = sc.closed_loop(case, law.name).truncated(200).run_reference()
    h = r._repr_html_()
    assert "python reference: 200 samples" in h and "status 0" in h
    assert len(re.findall(r"<tr><td>law output</td>", h)) == law.nout
    assert "| state | omega |" in r._repr_markdown_()
    fig = r.plot()
    assert len(fig.axes) == law.nout + 1  # the law's outputs and the measurement
    fig = r.plot(["e", "omega"])
    assert [a.get_ylabel() for a in fig.axes] == ["e", "omega"]
    with pytest.raises(KeyError, match="not a signal of this run"):
        r.plot(["nope"])
