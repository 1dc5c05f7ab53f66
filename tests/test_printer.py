"""The C printer against CasADi's evaluator, operation by operation."""
import ctypes
import re

import casadi as ca
import numpy as np
import pytest

from smcgen.cbuild.compiler import compile_shared
from smcgen.codegen.c_printer import CConfig, UnsupportedOperation, print_function

X = ca.SX.sym("x", 3)
a, b, c = X[0], X[1], X[2]
EXPRS = {
    "add": a + b, "sub": a - b, "mul": a * b, "div": a / b, "neg": -a, "sq": a * a, "twice": 2 * a, "inv": 1 / b,
    "exp": ca.exp(a / 10), "log": ca.log(ca.fabs(b) + 1), "sqrt": ca.sqrt(ca.fabs(a)), "sin": ca.sin(a), "cos": ca.cos(a),
    "tan": ca.tan(a / 10), "atan": ca.atan(a), "tanh": ca.tanh(a), "fabs": ca.fabs(a), "sign": ca.sign(a),
    "pow": ca.fabs(a) ** b, "constpow": ca.fabs(a) ** (4.0 / 3.0), "fmin": ca.fmin(a, b), "fmax": ca.fmax(a, b),
    "lt": a < b, "le": a <= b, "eq": a == b, "ne": a != b, "not": ca.logic_not(a > 0), "and": ca.logic_and(a > 0, b > 0),
    "or": ca.logic_or(a > 0, b > 0), "if_else": ca.if_else(a > c, a * b, c - b), "atan2": ca.atan2(a, b),
    "floor": ca.floor(a), "ceil": ca.ceil(a), "sinh": ca.sinh(a / 10), "cosh": ca.cosh(a / 10), "fmod": ca.fmod(a, b),
    "erf": ca.erf(a), "copysign": ca.copysign(a, b), "const_big": a * 1.0e300 * 1.0e-300, "const_small": a + 1e-310,
}
F = ca.Function("probe", [X], [ca.vertcat(*EXPRS.values())])


@pytest.fixture(scope="module")
def lib():
    pf = print_function(F, [[f"x[{i}]" for i in range(3)]], [[f"y[{i}]" for i in range(len(EXPRS))]], CConfig("double"))
    src = "#include <math.h>\nvoid probe(const double *x, double *y)\n{\n" + "\n".join("    " + s for s in pf.lines + pf.store_lines()) + "\n}\n"
    path = compile_shared({"probe.c": src}, "printer_probe")
    L = ctypes.CDLL(str(path))
    L.probe.argtypes = [ctypes.POINTER(ctypes.c_double)] * 2
    return L


def test_every_operation_is_bit_identical_to_casadi(lib):
    rng = np.random.default_rng(1)
    xs = np.vstack([rng.normal(scale=3, size=(300, 3)), [[0.0, 1.0, 0.0], [-0.0, -2.0, 1.0], [1.0, 1.0, 1.0]]])
    for x in xs:
        x = np.ascontiguousarray(x)
        y = np.zeros(len(EXPRS))
        lib.probe(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), y.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        ref = np.array(F(x)).ravel()
        same = (y == ref) | (np.isnan(y) & np.isnan(ref))
        bad = [name for name, ok in zip(EXPRS, same) if not ok]
        assert not bad, f"x = {x}: {bad}"


def test_float_printer_uses_float_functions_and_literals():
    pf = print_function(F, [[f"x[{i}]" for i in range(3)]], [[f"y[{i}]" for i in range(len(EXPRS))]], CConfig("float"))
    body = "\n".join(pf.lines)
    for fn in ("sinf(", "cosf(", "powf(", "fabsf(", "sqrtf(", "expf(", "tanhf(", "fminf("):
        assert fn in body
    for fn in (" sin(", " pow(", " fabs(", " sqrt("):
        assert fn not in body
    assert "const double" not in body
    assert "2.0f" in body or "2.0e0f" in body


def test_literals():
    d, f = CConfig("double"), CConfig("float")
    assert d.literal(0.1) == "0.1" and float(d.literal(0.1)) == 0.1
    assert d.literal(-2.0) == "(-2.0)"
    assert d.literal(1e-300) == "1.0e-300"
    assert d.literal(float("inf")) == "INFINITY" and d.literal(float("nan")) == "NAN"
    assert f.literal(0.1).endswith("f") and np.float32(float(f.literal(0.1)[:-1])) == np.float32(0.1)
    assert f.literal(1e300) == "INFINITY"  # out of float range: stated, not silently wrong
    with pytest.raises(ValueError, match="precision"):
        CConfig("half")


def test_unsupported_operation_is_reported():
    x = ca.MX.sym("x")
    with pytest.raises(UnsupportedOperation, match="only SX functions"):
        print_function(ca.Function("m", [x], [x]), [["x"]], [["y"]], CConfig())


def test_repeated_operations_are_printed_once_and_stay_bit_identical():
    """CSE: CasADi builds sin(a - b) twice (two nodes); the C computes it once, with CasADi's bits."""
    from smcgen.codegen import ir

    y = ca.vertcat(ca.sin(a - b) * c + ca.sin(a - b), (a - b) * 2.0 + 1.0, (a - b) * 2.0 - 1.0)
    f = ca.Function("cse", [X], [y])
    prog = ir.from_casadi(f)
    dedup = ir.eliminate_common_subexpressions(prog)
    assert len(dedup.same) >= 3  # the second a - b, sin(a - b), (a - b) * 2 and the repeated constant 2
    pf = print_function(f, [[f"x[{i}]" for i in range(3)]], [[f"y[{i}]" for i in range(3)]], CConfig("double"))
    assert pf.op_counts["sin"] == 1 and pf.op_counts["sub"] == 2  # a - b once, the last subtraction
    rhs = [line.split(" = ", 1)[1] for line in pf.body]
    assert len(rhs) == len(set(rhs)), "no statement repeats another"
    assert not any(re.fullmatch(r"const double t\d+ = \(?-?[0-9.e]+\)?;", line) for line in pf.body), "no constant temporaries"
    assert all("x[" not in line.split(" = ", 1)[0] for line in pf.body)  # inputs are read inline, not copied
    plain = print_function(f, [[f"x[{i}]" for i in range(3)]], [[f"y[{i}]" for i in range(3)]], CConfig("double", cse=False))
    assert plain.op_counts["sin"] == 2 and plain.n_operations > pf.n_operations
    src = "#include <math.h>\nvoid cse(const double *x, double *y)\n{\n" + "\n".join("    " + s for s in pf.lines + pf.store_lines()) + "\n}\n"
    lib = ctypes.CDLL(str(compile_shared({"cse.c": src}, "printer_cse")))
    lib.cse.argtypes = [ctypes.POINTER(ctypes.c_double)] * 2
    for x in np.random.default_rng(3).normal(scale=2, size=(50, 3)):
        x = np.ascontiguousarray(x)
        out = np.zeros(3)
        lib.cse(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        assert np.array_equal(out, np.array(f(x)).ravel())


def test_comments_and_named_locals():
    """A comment lands before the statement computing its quantity; its name names the local when free."""
    from smcgen.codegen.c_printer import Comment

    d = a - b
    y = ca.vertcat(d * d + c, a)  # the second output copies an input
    f = ca.Function("named", [X], [y])
    comments = [Comment(d, "d: the difference (Eq. 1)", "delta"), Comment(a, "a: an input", "a"),
                Comment(ca.SX(2.0), "two: a constant", "two"), Comment(ca.sin(c), "unused: not an output", "u")]
    pf = print_function(f, [[f"x[{i}]" for i in range(3)]], [["y[0]", "y[1]"]], CConfig(), comments=comments)
    assert pf.body[0] == "/* two: a constant: the constant 2.0 */"
    i = pf.body.index("/* d: the difference (Eq. 1) */")
    assert pf.body[i + 1] == "const double delta = x_0 - x[1];"  # the copied input's local serves its other uses too
    assert pf.loads == ["const double x_0 = x[0];", "/* a: an input: x[0] */"]  # copied input read into a local
    assert pf.store_lines() == [f"y[0] = {pf.locals_of(0)[0]};", "y[1] = x_0;"]
    assert dict(pf.comment_sites) == {"d: the difference (Eq. 1)": "statement", "a: an input": "input",
                                      "two: a constant": "constant", "unused: not an output": "unused"}
    taken = print_function(f, [[f"x[{i}]" for i in range(3)]], [["y[0]", "y[1]"]], CConfig(reserved=("delta",)),
                           comments=comments[:1])
    assert "const double delta =" not in "\n".join(taken.body)  # a reserved name is never taken
    assert "const double d =" not in "\n".join(print_function(f, [[f"x[{i}]" for i in range(3)]], [["y[0]", "y[1]"]], CConfig(),
                                                          comments=[Comment(d, "d", "d")]).body)  # d is the plant's d[]


def test_precision_is_table_data():
    from smcgen.codegen.c_printer import MATH_FUNCTIONS, PRECISIONS

    assert PRECISIONS["float"].c_type == "float" and PRECISIONS["float"].literal_suffix == "f"
    assert CConfig("float").fn(MATH_FUNCTIONS[ca.OP_POW]) == "powf" and CConfig().fn("pow") == "pow"
