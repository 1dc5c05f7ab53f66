"""Deprecated import name of :mod:`smcgen.cbuild.firmware` (kept for one release; see CHANGELOG.md, "Migration").

Building and running C left the code generator for :mod:`smcgen.cbuild`.  ``import smcgen.codegen.firmware`` and
``from smcgen.codegen.firmware import ...`` still work and give :mod:`smcgen.cbuild.firmware` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.cbuild.firmware import ...`` instead.
"""
import sys

from smcgen.cbuild import firmware as _new
from smcgen.core.util import warn_deprecated

__all__ = list(_new.__all__)

warn_deprecated("smcgen.codegen.firmware", "smcgen.cbuild.firmware")
sys.modules[__name__] = _new
