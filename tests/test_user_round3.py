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
