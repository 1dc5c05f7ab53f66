"""Deprecated import name of :mod:`smcgen.core.params` (kept for one release; see CHANGELOG.md, "Migration").

``import smcgen.params`` and ``from smcgen.params import ...`` still work and give :mod:`smcgen.core.params` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.core.params import ...`` (or
``from smcgen.core import ...``) instead.
"""
import sys

from smcgen.core import params as _new
from smcgen.core.util import warn_deprecated

warn_deprecated("smcgen.params", "smcgen.core.params")
sys.modules[__name__] = _new
