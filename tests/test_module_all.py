"""``__all__`` of the tool modules, the run pipeline, the executors and the benchmark declarations
names every public function and class each defines, and nothing it does not have."""
import importlib
import inspect

import pytest

MODULES = ["smcgen.bench", "smcgen.sweep", "smcgen.tune", "smcgen.pipeline.run", "smcgen.pipeline.executors",
           "smcgen.core.benchmark"]


@pytest.mark.parametrize("name", MODULES)
def test_all_lists_every_public_definition(name):
    mod = importlib.import_module(name)
    defined = {n for n, o in vars(mod).items() if not n.startswith("_") and (inspect.isfunction(o) or inspect.isclass(o))
               and o.__module__ == name}
    assert defined - set(mod.__all__) == set()
    assert [n for n in mod.__all__ if not hasattr(mod, n)] == []
    assert len(set(mod.__all__)) == len(mod.__all__)
