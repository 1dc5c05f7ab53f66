"""Names that the dead-code check (tests/test_dead_code.py) must not report, each with why it is used.

vulture reads this file as one more source: an attribute access below counts as a use of that name.
Dispatch by name is handled in the test itself (``_print_<Op>`` of the C printer, ``_repr_*_`` display
hooks, ``pytest_*`` hooks, ``@pytest.fixture`` functions), not listed here.
"""
from vulture.whitelist_utils import Whitelist

_ = Whitelist()

# called by name from outside Python code
_.sweep_figures  # cases/pda/study.py: named by its dotted path in the reproduction record (record_in_file)
_.__getattr__  # laws/blocks/memory.py: module __getattr__ (PEP 562) serving a deprecated name
_._latex  # laws/gtestd/equations.py: SymPy's LaTeX printer hook
_._sympystr  # laws/gtestd/equations.py: SymPy's str printer hook
_.runtest  # smcgen/pytest_plugin.py: pytest.Item API, called by pytest
_.reportinfo  # smcgen/pytest_plugin.py: pytest.Item API, called by pytest

# author API: what a user's law, test or table calls (documented, not called inside the package)
_.integrate  # laws/blocks/memory.py: a running integral in one call (docs/equations.md, a model file's law)
_.isd  # smcgen/core/metrics.py: the integral of squared error (docs/equations.md names it beside the tables' ISD)
_.run_float  # smcgen/pytest_plugin.py: SceneLoop.run_float of the smcgen_closed_loop fixture (docs/pytest.md)

