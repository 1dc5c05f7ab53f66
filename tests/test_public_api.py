"""Every module of the installed packages declares its public names in ``__all__``, and each is documented.

Walks smcgen.core, smcgen.laws, smcgen.models, smcgen.pipeline and smcgen.cases as installed (``__main__``
modules, which run a command when imported, are not walked), and the tools' modules of :data:`TOOLS`.  Every name in ``__all__`` must exist (an
attribute, or a submodule of a package) and be documented: a module, class or function by its own docstring
(not a dataclass's generated signature), any other value by a comment on its assignment or the line above it,
or a string right after it, in the module that assigns it.
"""
import ast
import importlib
import inspect
import io
import pkgutil
import tokenize
from pathlib import Path

import pytest

PACKAGES = ("smcgen.core", "smcgen.laws", "smcgen.models", "smcgen.pipeline", "smcgen.cases")
TOOLS = ("smcgen.pytest_plugin", "smcgen.prove", "smcgen.pil", "smcgen.fmu")  # the tools' modules that declare __all__
PENDING: tuple[str, ...] = ()  # no __all__ yet


def _modules() -> list[str]:
    out = []
    for name in PACKAGES:
        pkg = importlib.import_module(name)
        out.append(name)
        out += [m.name for m in pkgutil.walk_packages(pkg.__path__, name + ".") if not m.name.endswith(".__main__")]
    return sorted(out) + list(TOOLS)


def _documented_assignment(module, name: str, depth: int = 0) -> bool:
    """``name`` is assigned at the top level of ``module`` with a comment or a string beside it (followed
    through ``from ... import``)."""
    src = inspect.getsource(module)
    tree = ast.parse(src)
    trailing, full = set(), set()
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            (full if tok.line.lstrip().startswith("#") else trailing).add(tok.start[0])
    for i, st in enumerate(tree.body):
        targets = st.targets if isinstance(st, ast.Assign) else [st.target] if isinstance(st, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            lines = range(st.lineno, (st.end_lineno or st.lineno) + 1)
            after = tree.body[i + 1] if i + 1 < len(tree.body) else None
            string_after = isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str)
            return (st.lineno - 1) in full or any(n in trailing for n in lines) or string_after
        if isinstance(st, ast.ImportFrom) and any((a.asname or a.name) == name for a in st.names) and depth < 4:
            base = importlib.import_module(st.module if not st.level else
                                           importlib.util.resolve_name("." * st.level + (st.module or ""), module.__package__))
            orig = next(a.name for a in st.names if (a.asname or a.name) == name)
            return _documented_assignment(base, orig, depth + 1)
    return False


def _own_doc(obj) -> str:
    doc = (obj.__doc__ or "").strip() if not inspect.isclass(obj) else (vars(obj).get("__doc__") or "").strip()
    if inspect.isclass(obj) and hasattr(obj, "__dataclass_fields__") and doc.startswith(obj.__name__ + "("):
        return ""  # the signature dataclasses write when the class has no docstring
    return doc


def problems(modname: str) -> list[str]:
    """What is wrong with ``modname``'s ``__all__`` (empty: nothing)."""
    mod = importlib.import_module(modname)
    names = vars(mod).get("__all__")
    if names is None:
        return [f"{modname}: no __all__"]
    out = []
    if len(set(names)) != len(names):
        out.append(f"{modname}: __all__ lists a name twice")
    for n in names:
        if hasattr(mod, n):
            obj = getattr(mod, n)
        elif hasattr(mod, "__path__"):
            try:
                obj = importlib.import_module(f"{modname}.{n}")
            except ImportError:
                out.append(f"{modname}: __all__ names {n!r}, which does not exist")
                continue
        else:
            out.append(f"{modname}: __all__ names {n!r}, which does not exist")
            continue
        if inspect.ismodule(obj) or inspect.isclass(obj) or inspect.isroutine(obj) or hasattr(obj, "__wrapped__"):
            if not _own_doc(getattr(obj, "__wrapped__", obj)) and not _own_doc(obj):
                out.append(f"{modname}.{n}: no docstring")
        elif not _documented_assignment(mod, n):
            out.append(f"{modname}.{n}: no comment or string documents it")
    return out


@pytest.mark.parametrize("modname", [m for m in _modules() if m not in PENDING])
def test_module_declares_and_documents_its_public_names(modname):
    found = problems(modname)
    assert not found, "\n".join(found)


def test_pending_modules_still_lack_all():
    """A module allowed without ``__all__`` for now still lacks it: once it declares one, remove it from
    :data:`PENDING` so that the check above covers it."""
    declared = [m for m in PENDING if "__all__" in vars(importlib.import_module(m))]
    assert not declared, f"remove from PENDING (they declare __all__ now): {declared}"


def test_the_check_finds_what_is_missing(tmp_path, monkeypatch):
    pkg = tmp_path / "allcheck_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""A package."""\n__all__ = ["good", "LIMIT", "bare", "undocumented", "ghost"]\n\n'
                                     'def good():\n    """Documented."""\n\n\ndef undocumented():\n    pass\n\n\n'
                                     'LIMIT = 3  # the limit\nbare = 4\n')
    (pkg / "none.py").write_text('"""No __all__."""\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    assert problems("allcheck_pkg") == ["allcheck_pkg.bare: no comment or string documents it",
                                        "allcheck_pkg.undocumented: no docstring",
                                        "allcheck_pkg: __all__ names 'ghost', which does not exist"]
    assert problems("allcheck_pkg.none") == ["allcheck_pkg.none: no __all__"]
    assert Path(importlib.import_module("allcheck_pkg").__file__).parent == pkg
