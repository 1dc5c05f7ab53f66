"""Deprecated import name of :mod:`smcgen.cbuild.compiled` (kept for one release; see CHANGELOG.md, "Migration").

Building and running C left the code generator for :mod:`smcgen.cbuild`.  ``import smcgen.codegen.compiled`` and
``from smcgen.codegen.compiled import ...`` still work and give :mod:`smcgen.cbuild.compiled` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.cbuild.compiled import ...`` instead.
"""
import sys

from smcgen.cbuild import compiled as _new
from smcgen.core.util import warn_deprecated

__all__ = list(_new.__all__)

warn_deprecated("smcgen.codegen.compiled", "smcgen.cbuild.compiled")
sys.modules[__name__] = _new
