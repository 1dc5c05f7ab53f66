"""Deprecated import name of :mod:`smcgen.core.law` (kept for one release; see CHANGELOG.md, "Migration").

``import smcgen.law`` and ``from smcgen.law import ...`` still work and give :mod:`smcgen.core.law` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.core.law import ...`` (or
``from smcgen.core import ...``) instead.
"""
import sys

from smcgen.core import law as _new
from smcgen.core.util import warn_deprecated

warn_deprecated("smcgen.law", "smcgen.core.law")
sys.modules[__name__] = _new
