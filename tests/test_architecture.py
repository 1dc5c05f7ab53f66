"""The layering: core <- models <- laws and core <- codegen <- cbuild (laws and codegen siblings),
then cbuild <- pipeline <- cases <- tools <- cli.

* importing the code generator (and using it on a law) loads neither the CLI, the pipeline nor any
  case study;
* the core loads no code generator, pipeline, law, plant or case study;
* the core, the code generator, the C builder and the pipeline name no paper;
* no function-local import of an smcgen module (a cycle hidden in a function body);
* the import-linter contracts of pyproject.toml hold (on a regular install, where every package
  sits under smcgen/).
"""
from __future__ import annotations

import ast
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [ROOT / d for d in ("smcgen", "codegen", "laws", "models", "cases")]


def _loaded(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.splitlines()[-1])


def test_codegen_runs_on_a_law_without_cli_pipeline_or_cases():
    mods = _loaded(
        "from smcgen.laws.probes import FractionalProbe\n"
        "from smcgen.codegen.generate import law_sources\n"
        "gen = law_sources(FractionalProbe(1e-3, L=20))\n"
        "assert 'fractional_probe.c' in gen.files and gen.n_operations > 0\n")
    bad = [m for m in mods if m.startswith(("smcgen.cli", "smcgen.pipeline", "smcgen.cases", "smcgen.bench", "smcgen.sweep"))]
    assert bad == []
    assert "smcgen.codegen.generate" in mods  # the probe itself is not vacuous


def test_core_loads_nothing_above_it():
    mods = _loaded("import smcgen.core, smcgen.core.decoupling, smcgen.core.mathview, smcgen.core.simulate")
    bad = [m for m in mods if m.startswith("smcgen.") and not m.startswith("smcgen.core")]
    assert bad == []


PAPER_WORDS = re.compile(r"(?i:gtestd|\bpda\b|fomr|seed 00\d|quartz|piezo|omnidirectional)|\bEQUATIONS\.md")


@pytest.mark.parametrize("folder", ["smcgen/core", "codegen", "smcgen/cbuild", "smcgen/pipeline"])
def test_core_codegen_and_pipeline_name_no_paper(folder):
    hits = []
    for p in sorted((ROOT / folder).rglob("*")):
        if p.suffix in (".py", ".jinja", ".c", ".h", ".ld") and p.is_file():
            for i, line in enumerate(p.read_text().splitlines(), 1):
                if PAPER_WORDS.search(line):
                    hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert hits == []


def _local_smcgen_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    name = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
    out = []
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("smcgen")):
                    out.append(f"{name}:{node.lineno} from {'.' * node.level}{node.module}")
                elif isinstance(node, ast.Import) and any(a.name.startswith("smcgen") for a in node.names):
                    out.append(f"{name}:{node.lineno} import {node.names[0].name}")
    return out


def test_no_function_local_import_of_smcgen_modules():
    hits = [h for d in SOURCES for p in sorted(d.rglob("*.py")) for h in _local_smcgen_imports(p)]
    assert hits == []


def test_local_import_detector_finds_one(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import smcgen.core\n\ndef f():\n    from smcgen.core import law\n    from . import x\n    return law, x\n")
    assert _local_smcgen_imports(f) == ["m.py:4 from smcgen.core", "m.py:5 from .None"]


@pytest.mark.skipif(shutil.which("lint-imports") is None and not Path(sys.executable).with_name("lint-imports").exists(),
                    reason="import-linter is not installed (pip install -e '.[test]')")
def test_import_linter_contracts(tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-compile", "--target", str(target), str(ROOT)],
                   check=True, capture_output=True, text=True)
    shutil.rmtree(ROOT / "build", ignore_errors=True)
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    r = subprocess.run([exe, str(ROOT / "pyproject.toml")], capture_output=True, text=True, cwd=tmp_path,
                       env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "broken" in r.stdout and " 0 broken" in r.stdout
