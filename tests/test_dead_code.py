"""No dead code in the package: vulture finds no function, method, class, property or import that nothing uses.

vulture (``min_confidence`` 60, the level of unused functions) reads the package's sources (smcgen/, codegen/,
laws/, models/, cases/) and, as users of their names, the tests and examples (a public function a test or an
example calls is used) and ``tests/vulture_whitelist.py`` (names used from outside Python code, each with its
reason).  The Jinja templates count as users too: every ``.name`` they read becomes a use (a method or a
property the templates call is used).  Unused variables and attributes are not checked: the typed template contexts' fields are read only
by the Jinja templates, and some attributes are set for a foreign API (ctypes callbacks, zip entries).
"""
from pathlib import Path

import vulture  # the test extra installs it: a missing vulture fails here instead of skipping the check

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ("smcgen", "codegen", "laws", "models", "cases")
USERS = ("tests", "examples")
MIN_CONFIDENCE = 60
KINDS = ("function", "method", "class", "property", "import", "unreachable_code")
# called by name: the C printer's per-operation methods, IPython display hooks, pytest hooks and fixtures
IGNORE_NAMES = ["_print_*", "_repr_*_", "pytest_*"]
IGNORE_DECORATORS = ["@pytest.fixture"]


TEMPLATES = ROOT / "codegen" / "templates"


def template_uses(out: Path) -> Path:
    """A Python file under ``out`` that reads, as ``_.name``, every attribute the Jinja templates read."""
    import re

    names = set()
    for t in sorted(TEMPLATES.rglob("*")):
        if t.is_file():
            for block in re.findall(r"\{[{%](.*?)[%}]\}", t.read_text(), flags=re.S):
                names.update(re.findall(r"\.([A-Za-z_]\w*)", block))
    f = out / "template_uses.py"
    f.write_text("_ = object()\n" + "".join(f"_.{n}\n" for n in sorted(names)))
    return f


def unused(sources: list[Path], users: list[Path]) -> list[str]:
    """``file:line: kind name`` of every unused definition in ``sources`` (``users`` only count as uses)."""
    v = vulture.Vulture(ignore_names=IGNORE_NAMES, ignore_decorators=IGNORE_DECORATORS)
    v.scavenge([str(p) for p in list(sources) + list(users)])
    roots = [p.resolve() for p in sources]
    out = []
    for item in v.get_unused_code(min_confidence=MIN_CONFIDENCE):
        path = Path(item.filename).resolve()
        if item.typ in KINDS and any(path == r or r in path.parents for r in roots):
            out.append(f"{path.relative_to(ROOT) if ROOT in path.parents else path}:{item.first_lineno}: "
                       f"unused {item.typ} {item.name!r}")
    return sorted(out)


def test_the_package_has_no_dead_code(tmp_path):
    found = unused([ROOT / p for p in PACKAGE], [ROOT / p for p in USERS] + [template_uses(tmp_path)])
    assert not found, ("dead code (remove it, or list it in tests/vulture_whitelist.py with the reason it is used):\n"
                       + "\n".join(found))


def test_the_check_finds_a_new_unused_function(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "mod.py").write_text("def used():\n    return 1\n\n\ndef forgotten():\n    return 2\n\n\nVALUE = used()\n")
    found = unused([pkg], [ROOT / "tests" / "vulture_whitelist.py"])
    assert len(found) == 1 and found[0].endswith("unused function 'forgotten'"), found


def test_template_uses_are_read_from_the_templates(tmp_path):
    """The templates' reads are found (a property only a template reads is not reported), and a name no template
    reads is not among them."""
    text = template_uses(tmp_path).read_text()
    assert "_.head_field\n" in text and "_.example\n" in text and "_.forgotten_name_\n" not in text


def test_the_whitelist_names_only_defined_names():
    """Every whitelisted name is still defined in the package (a stale entry would hide a new dead one)."""
    import ast

    listed = [n.attr for n in ast.walk(ast.parse((ROOT / "tests" / "vulture_whitelist.py").read_text()))
              if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "_"]
    defined = set()
    for p in PACKAGE:
        for f in (ROOT / p).rglob("*.py"):
            for n in ast.walk(ast.parse(f.read_text())):
                if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    defined.add(n.name)
    assert listed and not [n for n in listed if n not in defined]
