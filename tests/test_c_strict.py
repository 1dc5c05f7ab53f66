"""Every generated law, double and float, compiles warning-free with gcc and clang under
-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion -Wfloat-conversion -Werror;
its object has no mutable file-scope data, calls no allocator and no function of its own (no recursion)."""
import pytest

import _fw as fw

from _c_helpers import LAWS, parallel

COMPILERS = [cc for cc in fw.HOST_CCS]
ITEMS = [(k, p, cc) for k in LAWS for p in ("double", "float") for cc in COMPILERS]
ALLOWED_CALLS = fw.DOUBLE_LIBM | {n + "f" for n in fw.DOUBLE_LIBM} | {"memcpy", "memmove", "memset"}


@pytest.fixture(scope="module")
def builds():
    def build(item):
        key, prec, cc = item
        if not fw.have(cc):
            return None
        try:
            graph = ["-fcallgraph-info=su"] if cc == "gcc" else []
            return fw.compile_c(cc, dict(fw.law_files(key, prec)), ["-O2", *fw.EXACT_FLAGS, *fw.FLOAT_FLAGS, *graph], "obj",
                                name=f"strict_{cc}_{key}_{prec}")
        except fw.CompileError as exc:
            return exc

    return parallel(build, ITEMS)


@pytest.mark.parametrize("key,precision,cc", ITEMS)
def test_strict_compile(builds, key, precision, cc):
    b = builds[(key, precision, cc)]
    if b is None:
        pytest.skip(f"{cc} is not installed (CI installs it: .ci/run)")
    assert not isinstance(b, Exception), str(b)
    assert b.stderr.strip() == "", b.stderr
    syms = fw.symbols(b.output, cc)
    mutable = [(t, n) for t, n, _ in syms if t in "DdBbCGgSs"]
    assert not mutable, f"mutable file-scope data: {mutable}"
    undefined = {n for t, n, _ in syms if t == "U"}
    assert undefined <= ALLOWED_CALLS, f"unexpected calls: {sorted(undefined - ALLOWED_CALLS)}"
    if precision == "float":
        assert not fw.double_precision_symbols(undefined), sorted(undefined)
    prefix = fw.law_prefix(fw._law(key), precision)
    defined = {n for t, n, _ in syms if t == "T"}
    assert defined == {f"{prefix}_params_default", f"{prefix}_prepare", f"{prefix}_init", f"{prefix}_step"}, defined
    # every stack frame has a static size (no VLA, no alloca)
    for fn, (size, kind) in b.stack_usage().items():
        assert kind == "static", (fn, kind)
    if cc == "gcc":  # no recursion: the law's functions call the C library and init calls prepare, nothing else
        edges = b.call_graph()
        assert edges or not any(n in fw.DOUBLE_LIBM or n[:-1] in fw.DOUBLE_LIBM for n in undefined)
        internal = {(a, t) for a, t in edges if t in defined}
        assert internal <= {(f"{prefix}_init", f"{prefix}_prepare")}, edges


@pytest.mark.parametrize("key", LAWS)
def test_float_source_has_no_double(key):
    text = "\n".join(t for _, t in fw.law_files(key, "float"))
    code = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith(("/*", "*")))
    assert "double" not in code
    for fn in ("sqrt(", "pow(", "fabs(", "fmin(", "fmax(", "tanh(", "exp(", "log("):
        assert " " + fn not in code and "(" + fn not in code, fn
