"""The C printer against CasADi's evaluator, operation by operation."""
import ctypes

import casadi as ca
import numpy as np
import pytest

from smcgen.codegen.build import compile_shared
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
