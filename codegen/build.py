"""Deprecated import name of :mod:`smcgen.cbuild.compiler` (kept for one release; see CHANGELOG.md, "Migration").

Building and running C left the code generator for :mod:`smcgen.cbuild`.  ``import smcgen.codegen.build`` and
``from smcgen.codegen.build import ...`` still work and give :mod:`smcgen.cbuild.compiler` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.cbuild.compiler import ...`` instead.
"""
import sys

from smcgen.cbuild import compiler as _new
from smcgen.core.util import warn_deprecated

__all__ = list(_new.__all__)

warn_deprecated("smcgen.codegen.build", "smcgen.cbuild.compiler")
sys.modules[__name__] = _new
