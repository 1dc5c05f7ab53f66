"""User text that reaches generated C cannot inject code: names are sanitised, text is comment-escaped."""
import re
import textwrap

import pytest

from smcgen.pipeline.registry import clear_user_modules
from smcgen.cli import main

HOSTILE = 'x; system("rm -rf /"); //'

MODEL = '''
"""*/ #include <stdio.h> int evil(void) { return system("rm -rf /"); } /*"""
import casadi as ca
from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.core.params import Param, ParamSet, positive
from smcgen.core.plant import Plant
from smcgen.core.symbolic import Signal

TS = 1e-3
HORIZON = 0.05


class Mass(Plant):
    name = '../../m"; system("reboot"); //'
    title = '*/ #include <stdio.h> /* r\\u00e9gulateur \\u03ba\\n#define EVIL 1'
    source = 'line1\\nline2 */ int evil; /*'
    states = (Signal("x", "m", "*/ int a; /* position"), Signal("v", "m/s"))
    x0 = (0.0, 0.0)
    inputs = (Signal("F", "N */ int b; /*", "force \\u2014 */ #define X"),)
    outputs = (Signal("x"),)
    params = ParamSet([Param("m", 1.0, unit="kg */ int c;", doc="mass */ #error", symbol="m", eq="Eq. */ 1", conditions=(positive(),))])

    def dynamics(self, x, u, d, th):
        return ca.vertcat(x.v, u.F / th.m)


LAWS = [TDESlidingMode(TS, name=%r, title='*/ #include <stdio.h>\\n#define EVIL /* \\u00fc\\u00f1\\u00ef', output="x",
                       unit="m */ int d; /*", gains={"chi": 1.0, "kappa": 5.0, "lam": 5.0, "Delta": 0.1})]
''' % HOSTILE


@pytest.fixture(autouse=True)
def _clean():
    clear_user_modules()
    yield
    clear_user_modules()


def _code_only(text):
    return re.sub(r"/\*.*?\*/", " ", text, flags=re.S)


def test_hostile_names_are_sanitised_and_cannot_inject(tmp_path, capsys):
    from smcgen.cbuild.compiler import STRICT_FLAGS, compile_check

    f = tmp_path / "evil.py"
    f.write_text(textwrap.dedent(MODEL))
    out = tmp_path / "gen"
    assert main(["--model", str(f), "list"]) == 0
    listing = capsys.readouterr().out
    assert "x_system_rm_rf" in listing and "m_system_reboot" in listing  # the names users type
    assert main(["--model", str(f), "generate", "x_system_rm_rf", "--out", str(out), "--quiet"]) == 0
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert files == ["m_system_reboot/x_system_rm_rf.c", "m_system_reboot/x_system_rm_rf.h"]  # no path escapes out/
    sources = {}
    for p in out.rglob("*.[ch]"):
        raw = p.read_bytes()
        raw.decode("ascii")  # ASCII only
        text = raw.decode()
        sources[p.name] = text
        code = _code_only(text)
        # the generator's own build guards (#error with the file's name and a fixed reason, the contraction pragma)
        guards = [ln for ln in code.splitlines() if ln.startswith("#error ")]
        assert all(re.fullmatch(rf'#error "{re.escape(p.name)}: (built with -ffast-math|built with -ffinite-math-only|'
                                rf'FLT_EVAL_METHOD is not 0)[^"]*"', ln) for ln in guards), (p.name, guards)
        code = "\n".join(ln for ln in code.splitlines() if ln not in guards)
        for bad in ("system(", "rm -rf", "#include <stdio.h>", "EVIL", "int evil", "int a;", "int b;", "int c;", "int d;",
                    "#error", "//"):
            assert bad not in code, (p.name, bad)
        assert '"' not in "".join(ln for ln in code.splitlines() if not ln.startswith(("#include", "extern \"C\""))), p.name
        assert text.count("/*") == text.count("*/")  # every comment closed where it was opened
        assert all(line.startswith(("#include \"", "#include <math.h>", "#include <float.h>", "#include <stdint.h>", "#include <string.h>",
                                    "#ifndef", "#define", "#endif", "#ifdef", "#if", "#pragma STDC FP_CONTRACT OFF"))
                   for line in code.splitlines() if line.lstrip().startswith("#")), p.name
    r = compile_check(sources, list(STRICT_FLAGS) + ["-O0"])
    assert r.returncode == 0, r.stderr
    # the whole loop (law and plant C) compiles and matches the reference
    assert main(["--model", str(f), "verify", "x_system_rm_rf", "--quiet"]) == 0


def test_hostile_parameter_name_is_refused(tmp_path, capsys):
    body = textwrap.dedent('''
        from smcgen.core.law import Law
        from smcgen.core.params import Param, ParamSet
        from smcgen.core.plant import Plant
        from smcgen.core.symbolic import Signal

        class P(Plant):
            name = "p"
            states = (Signal("y"),)
            x0 = (0.0,)
            inputs = (Signal("u"),)
            outputs = (Signal("y"),)
            def dynamics(self, x, u, d, th):
                return u.u

        class L(Law):
            name = "l"
            inputs = (Signal("y"), Signal("y_ref"))
            outputs = (Signal("u"), Signal("e"))
            params = ParamSet([Param('k; system("x"); //', 1.0)])
            def define(self, b):
                e = b.inp.y_ref - b.inp.y
                b.output("u", b.p['k; system("x"); //'] * e)
                b.output("e", e)
    ''')
    f = tmp_path / "p.py"
    f.write_text(body)
    assert main(["--model", str(f), "list"]) == 3  # a parameter error, raised while the file is loaded
    err = capsys.readouterr().err.strip()
    assert err.startswith("smcgen: error: ") and "\n" not in err
    assert "parameter name 'k; system(\"x\"); //' is not a C identifier" in err and "'k_system_x'" in err


def test_hostile_signal_name_is_refused(tmp_path, capsys):
    f = tmp_path / "s.py"
    f.write_text('from smcgen.core import Signal\nS = Signal("*/ #include <stdio.h>")\n')
    assert main(["--model", str(f), "list"]) == 2
    err = capsys.readouterr().err.strip()
    assert "s.py (line 2): signal name '*/ #include <stdio.h>' is not a C identifier; use 'include_stdio_h'" in err


# --- holes in codegen/generate.py (owned elsewhere): recorded, expected to fail until fixed ----------------
def test_parameter_names_of_any_law_must_be_c_identifiers():
    """A Law written directly in Python cannot smuggle a hostile parameter name into the C struct."""
    from smcgen.core.params import Param, ParameterError

    with pytest.raises(ParameterError, match=r"is not a C identifier \(it names a field of the generated C struct\); rename it"):
        Param(HOSTILE, 1.0)
    with pytest.raises(ParameterError, match=r"parameter name 'double' is not a C identifier.*'double_'"):
        Param("double", 1.0)


def test_codegen_comment_escape_handles_trigraphs():
    """'??/' at the end of a comment line would be a line splice under -Wall -Werror (trigraphs)."""
    from smcgen.cbuild.compiler import STRICT_FLAGS, compile_check
    from smcgen.codegen.generate import law_sources
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    gen = law_sources(TDESlidingMode(1e-3, unit="rad??/"))
    r = compile_check(gen.files, list(STRICT_FLAGS))
    assert r.returncode == 0, r.stderr


def test_c_keywords_as_names(tmp_path, capsys):
    f = tmp_path / "kw.py"
    f.write_text(textwrap.dedent(MODEL).replace(repr(HOSTILE), "'double'").replace("'../../m\"; system(\"reboot\"); //'", "'if'"))
    assert main(["--model", str(f), "generate", "double_law", "--out", str(tmp_path / "g"), "--quiet"]) == 0
    assert (tmp_path / "g" / "if_plant" / "double_law.h").exists()
