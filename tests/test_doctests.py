"""The ``Examples`` sections of the author API run as doctests, and the names a user writes with have one.

Each example is small and fast (no C compiler).  :data:`MODULES` are run whole; :data:`REQUIRED` are the
names whose docstring must hold an ``Examples`` section with at least one example.
"""
import doctest
import importlib
import inspect
import pkgutil

import pytest

import smcgen.laws.blocks as blocks

MODULES = ["smcgen.core.plant", "smcgen.core.law", "smcgen.core.case", "smcgen.core.simulate", "smcgen.pytest_plugin"] + [
    f"{blocks.__name__}.{m.name}" for m in pkgutil.iter_modules(blocks.__path__)]
REQUIRED = ["smcgen.core.plant:Plant", "smcgen.core.law:Law", "smcgen.core.law:Law.built", "smcgen.core.law:StepBuilder",
            "smcgen.core.law:StepBuilder.state", "smcgen.core.law:StepBuilder.update", "smcgen.core.law:StepBuilder.tag",
            "smcgen.core.law:StepBuilder.output", "smcgen.core.case:Scenario", "smcgen.core.simulate:ClosedLoop",
            "smcgen.pytest_plugin:smcgen_law", "smcgen.pytest_plugin:smcgen_closed_loop", "smcgen.pytest_plugin:smcgen_c_step"]
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS


def _blocks() -> list[str]:
    """Every block of :mod:`smcgen.laws.blocks`: a public function that writes into a law's StepBuilder ``b``."""
    out = []
    for m in pkgutil.iter_modules(blocks.__path__):
        mod = importlib.import_module(f"{blocks.__name__}.{m.name}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj) and list(inspect.signature(obj).parameters)[:1] == ["b"]:
                out.append(f"{mod.__name__}:{name}")
    return out


def _resolve(spec: str):
    mod, _, qual = spec.partition(":")
    obj = importlib.import_module(mod)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return getattr(obj, "__wrapped__", obj)


@pytest.mark.parametrize("modname", MODULES)
def test_examples_run(modname):
    mod = importlib.import_module(modname)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    tests = doctest.DocTestFinder().find(mod, modname)
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0, f"{res.failed} of {res.attempted} examples of {modname} failed (output above)"


def _examples(obj) -> list:
    doc = inspect.getdoc(obj) or ""
    return doctest.DocTestParser().get_examples(doc) if "Examples\n--------" in doc else []


# names still without an Examples section (strict: an entry fails once its example exists)
PENDING: set[str] = set()


@pytest.mark.parametrize("spec", [pytest.param(s, marks=pytest.mark.xfail(strict=True, reason="no Examples section yet"))
                                  if s in PENDING else s for s in REQUIRED + _blocks()])
def test_the_name_has_an_example(spec):
    assert _examples(_resolve(spec)), f"{spec}: no Examples section with an example"
