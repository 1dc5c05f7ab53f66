"""Every public name of the author API has a numpydoc docstring documenting every parameter.

The author API is what a plant or law file uses: :mod:`smcgen.core`'s Plant, Law, StepBuilder,
Param, ParamSet, Condition and its helpers, Signal, Option, Tag, CheckResult, ``sig``, and every
public function and class of :mod:`smcgen.laws.blocks` (as python-control's docstrings_test: a
callable with parameters has a ``Parameters`` section naming each of them, ``name : type``; a class
documents its constructor's parameters under ``Parameters`` or, for a dataclass, ``Attributes``).
"""
import importlib
import inspect
import pkgutil
import re

import pytest

import smcgen.core as core
import smcgen.laws.blocks as blocks

CORE = [core.Plant, core.Law, core.StepBuilder, core.Param, core.ParamSet, core.Relation, core.Condition, core.positive,
        core.nonnegative, core.negative, core.nonzero, core.in_range, core.positive_integer, core.odd_positive_integer,
        core.Signal, core.Option, core.Tag, core.option_text, core.CheckResult, core.sig, core.BuiltStep]


def _block_modules():
    return [importlib.import_module(f"{blocks.__name__}.{m.name}") for m in pkgutil.iter_modules(blocks.__path__)]


def _public(module):
    return [obj for name, obj in vars(module).items()
            if not name.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
            and getattr(obj, "__module__", None) == module.__name__]


def _sections(doc: str) -> dict[str, str]:
    """numpydoc sections: ``{"Parameters": text, ...}`` (a title line underlined by dashes)."""
    lines = doc.splitlines()
    out, cur = {}, None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and re.fullmatch(r"-{3,}", lines[i + 1].strip()) and line.strip():
            cur = line.strip()
            out[cur] = ""
            continue
        if cur is not None and not re.fullmatch(r"-{3,}", line.strip()):
            out[cur] += line + "\n"
    return out


def _documented(section: str) -> set[str]:
    names = set()
    for line in section.splitlines():
        m = re.match(r"^(\*{0,2}\w+(?:, \*{0,2}\w+)*) :", line) or re.match(r"^(\*{0,2}\w+(?:, \*{0,2}\w+)*)$", line)
        if m and not line.startswith(" "):
            names.update(n.strip() for n in m.group(1).split(","))
    return names


def _params(obj) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    out = []
    for name, p in sig.parameters.items():
        if name in ("self", "cls") or name.startswith("_"):
            continue
        out.append("*" + name if p.kind == p.VAR_POSITIONAL else "**" + name if p.kind == p.VAR_KEYWORD else name)
    return out


def _problems(qualname: str, obj, sections_allowed=("Parameters",)) -> list[str]:
    doc = inspect.getdoc(obj)
    if inspect.isclass(obj) and "__init__" in vars(obj) and vars(obj)["__init__"].__doc__:
        doc = (doc or "") + "\n\n" + inspect.getdoc(vars(obj)["__init__"])  # the constructor documented on __init__
    if not doc or not doc.strip():
        return [f"{qualname}: no docstring"]
    params = _params(obj)
    if not params:
        return []
    secs = _sections(doc)
    have = set().union(set(), *[_documented(secs[s]) for s in sections_allowed if s in secs])
    if not any(s in secs for s in sections_allowed):
        return [f"{qualname}: parameters {params} but no {' / '.join(sections_allowed)} section"]
    missing = [p for p in params if p not in have and p.lstrip("*") not in have]
    return [f"{qualname}: parameter {p} not documented" for p in missing]


def _check_class(cls) -> list[str]:
    out = []
    own_init = "__init__" in vars(cls) or hasattr(cls, "__dataclass_fields__")
    if own_init:
        out += _problems(cls.__qualname__, cls, ("Parameters", "Attributes"))
    elif not (inspect.getdoc(cls) or "").strip():
        out.append(f"{cls.__qualname__}: no docstring")
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if isinstance(member, property):
            if not (member.__doc__ or "").strip():
                out.append(f"{cls.__qualname__}.{name}: no docstring")
        elif hasattr(member, "func") and hasattr(member, "attrname"):  # functools.cached_property
            if not (member.__doc__ or "").strip():
                out.append(f"{cls.__qualname__}.{name}: no docstring")
        elif inspect.isfunction(member):
            out += _problems(f"{cls.__qualname__}.{name}", member)
    return out


def _check(obj) -> list[str]:
    return _check_class(obj) if inspect.isclass(obj) else _problems(obj.__qualname__, obj)


def test_author_api_of_the_core_is_documented():
    problems = [p for obj in CORE for p in _check(obj)]
    assert not problems, "undocumented:\n" + "\n".join(problems)


@pytest.mark.parametrize("module", _block_modules(), ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_every_public_block_is_documented(module):
    objs = _public(module)
    assert objs or module.__name__.endswith("__init__"), module
    problems = [p for obj in objs for p in _check(obj)]
    assert not problems, f"{module.__name__} undocumented:\n" + "\n".join(problems)


def test_the_check_catches_a_missing_parameter():
    def f(a, b):
        """Something.

        Parameters
        ----------
        a : int
            The first.
        """

    def g(a):
        """No section."""

    assert _problems("f", f) == ["f: parameter b not documented"]
    assert _problems("g", g) == ["g: parameters ['a'] but no Parameters section"]
