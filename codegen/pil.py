"""Deprecated import name of :mod:`smcgen.cbuild.pil` (kept for one release; see CHANGELOG.md, "Migration").

Building and running C left the code generator for :mod:`smcgen.cbuild`.  ``import smcgen.codegen.pil`` and
``from smcgen.codegen.pil import ...`` still work and give :mod:`smcgen.cbuild.pil` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.cbuild.pil import ...`` instead.
"""
import sys

from smcgen.cbuild import pil as _new
from smcgen.core.util import warn_deprecated

__all__ = list(_new.__all__)

warn_deprecated("smcgen.codegen.pil", "smcgen.cbuild.pil")
sys.modules[__name__] = _new
