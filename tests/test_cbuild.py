"""Building and running C lives in smcgen.cbuild; the code generator keeps only emission.

* every old module path under smcgen.codegen still imports for one release, warns with a
  DeprecationWarning naming the new path and gives the moved module itself (private names too);
* the code generator's own modules load nothing of smcgen.cbuild (emission does not compile);
* each moved module declares ``__all__`` and every name in it exists.
"""
import importlib
import re
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MOVED = [("smcgen.codegen.build", "smcgen.cbuild.compiler"), ("smcgen.codegen.compiled", "smcgen.cbuild.compiled"),
         ("smcgen.codegen.firmware", "smcgen.cbuild.firmware"), ("smcgen.codegen.pil", "smcgen.cbuild.pil")]


@pytest.mark.parametrize("old, new", MOVED)
def test_old_path_warns_and_gives_the_moved_module(old, new, monkeypatch):
    moved = importlib.import_module(new)
    monkeypatch.delitem(sys.modules, old, raising=False)  # import the shim afresh, whatever ran before
    with pytest.warns(DeprecationWarning, match=rf"^{re.escape(old)} is deprecated and will be removed in the next release; use {re.escape(new)} instead$"):
        mod = importlib.import_module(old)
    assert mod is moved and sys.modules[old] is moved
    assert getattr(importlib.import_module("smcgen.codegen"), old.rsplit(".", 1)[1]) is moved


@pytest.mark.parametrize("new", [n for _, n in MOVED])
def test_moved_module_declares_all(new):
    mod = importlib.import_module(new)
    assert mod.__all__, new
    assert [n for n in mod.__all__ if not hasattr(mod, n)] == []


def test_emission_loads_no_c_builder():
    code = ("import smcgen.codegen.generate, smcgen.codegen.spec, smcgen.codegen.c_printer, smcgen.codegen.ir, smcgen.codegen.fmu\n"
            "import sys, json\nprint(json.dumps(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    mods = json.loads(out.stdout.splitlines()[-1])
    assert "smcgen.codegen.generate" in mods  # the probe is not vacuous
    assert [m for m in mods if m.startswith("smcgen.cbuild") or m in {o for o, _ in MOVED}] == []
