"""Deprecated import name of :mod:`smcgen.core.plant` (kept for one release; see CHANGELOG.md, "Migration").

``import smcgen.plant`` and ``from smcgen.plant import ...`` still work and give :mod:`smcgen.core.plant` itself, with a
:class:`DeprecationWarning` naming the new import; write ``from smcgen.core.plant import ...`` (or
``from smcgen.core import ...``) instead.
"""
import sys

from smcgen.core import plant as _new
from smcgen.core.util import warn_deprecated

warn_deprecated("smcgen.plant", "smcgen.core.plant")
sys.modules[__name__] = _new
