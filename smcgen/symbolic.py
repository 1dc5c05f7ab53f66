"""Deprecated import name of :mod:`smcgen.core.symbolic` (kept for one release; see CHANGELOG.md, "Migration").

``import smcgen.symbolic`` and ``from smcgen.symbolic import ...`` still work and give :mod:`smcgen.core.symbolic` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.core.symbolic import ...`` (or
``from smcgen.core import ...``) instead.
"""
import sys

from smcgen.core import symbolic as _new
from smcgen.core.util import warn_deprecated

warn_deprecated("smcgen.symbolic", "smcgen.core.symbolic")
sys.modules[__name__] = _new
