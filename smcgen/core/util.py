"""Small shared helpers (name suggestions, C identifier sanitising)."""
from __future__ import annotations

import difflib
import importlib
import keyword
import re
from typing import Iterable

__all__ = ["C_KEYWORDS", "c_identifier", "did_you_mean", "import_optional", "warn_deprecated"]

C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto if inline
int long register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while
_Bool _Complex _Imaginary""".split())
"""The keywords of C99: no generated identifier is one (:func:`c_identifier`, the C printer's reserved names)."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` with the closest of ``choices`` to ``name``, or an empty string.

    Parameters
    ----------
    name : str
        The unknown name.
    choices : iterable of str
        The known names.
    """
    m = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.5)
    return f" (did you mean {m[0]!r}?)" if m else ""


def c_identifier(text: str) -> str:
    """Turn arbitrary user text into a safe C identifier (letters, digits, underscore only).

    Nothing of the input survives except ``[A-Za-z0-9_]``, so no user text can inject C code.
    """
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(text))
    s = re.sub(r"_+", "_", s).strip("_")
    if not s:
        s = "unnamed"
    if s[0].isdigit():
        s = "n_" + s
    if s in C_KEYWORDS or keyword.iskeyword(s):
        s = s + "_"
    return s


def import_optional(module: str):
    """The module, or None when that module itself does not exist; an import error inside it is raised."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module:
            return None
        raise


def warn_deprecated(old: str, new: str) -> None:
    """A :class:`DeprecationWarning` ``OLD is deprecated ...; use NEW instead``, attributed to the user's code.

    Called by a deprecated name's shim (a module's body or its ``__getattr__``); the warning points at
    the line of the user's code that imported or used the old name (Python skips its own import
    machinery's frames).

    Parameters
    ----------
    old : str
        The old name (``"smcgen.law"``).
    new : str
        What to write instead (``"smcgen.core.law"``).
    """
    import sys
    import warnings

    frame = sys._getframe(2)  # 1 is the shim (a module body or __getattr__), 2 its caller
    while frame is not None and _machinery(frame):
        frame = frame.f_back
    if frame is None:  # pragma: no cover - there is always a caller
        frame = sys._getframe(1)
    g = frame.f_globals
    warnings.warn_explicit(f"{old} is deprecated and will be removed in the next release; use {new} instead", DeprecationWarning,
                           frame.f_code.co_filename, frame.f_lineno, module=g.get("__name__", "?"),
                           registry=g.setdefault("__warningregistry__", {}))


def _machinery(frame) -> bool:
    """A frame of Python's or pytest's import machinery (not the code that imported a name)."""
    name = frame.f_globals.get("__name__", "") or ""
    return (frame.f_code.co_filename.startswith("<frozen") or name.startswith(("importlib", "_pytest.assertion"))
            or name in _SHIMS)


_SHIMS = {"smcgen.law", "smcgen.params", "smcgen.plant", "smcgen.symbolic"}
