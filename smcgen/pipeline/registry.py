"""The case registry: the bundled case studies and the users' model files, by key.

Bundled case studies are the modules named by the ``smcgen.cases`` entry points (see
``pyproject.toml``); another installed package can add its own the same way.  A module is turned
into a case study by :func:`smcgen.pipeline.user.case_from_module`, exactly like a model file given
with ``--model FILE``: its ``CASE``, or one built around its plant and ``LAWS``.
"""
from __future__ import annotations

import functools
import importlib
from importlib.metadata import entry_points

from smcgen.core.params import SmcgenError
from smcgen.core.util import did_you_mean

from .user import case_from_module, load_case

ENTRY_POINT_GROUP = "smcgen.cases"

_USER_CASES: dict = {}  # key -> CaseStudy of a user's model file (smcgen --model FILE)


@functools.lru_cache(maxsize=1)
def _bundled_cases() -> dict:
    found = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        case = case_from_module(importlib.import_module(ep.value), reserved_keys=set(found))
        case.key = ep.name
        found[ep.name] = case
    out = {k: found[k] for k in sorted(found, key=lambda k: (found[k].order, k))}  # CaseStudy.order, then key
    if not out:
        raise SmcgenError(f"no case study is registered (entry points {ENTRY_POINT_GROUP!r}): install smcgen with pip")
    return out


def register_user_module(path):
    """Load a user's model file (see :mod:`smcgen.pipeline.user`) and add its case study to :func:`all_cases`."""
    bundled = _bundled_cases()
    laws = {e.key for c in bundled.values() for e in c.law_entries()}
    laws |= {e.key for c in _USER_CASES.values() for e in c.law_entries()}
    case = load_case(path, reserved_keys=set(bundled) | set(_USER_CASES), reserved_laws=laws)
    _USER_CASES[case.key] = case
    return case


def clear_user_modules() -> None:
    """Forget every registered model file (tests; one CLI call registers its own)."""
    _USER_CASES.clear()


def is_bundled(case) -> bool:
    """Whether ``case`` is a registered case study of an installed package (not a model file)."""
    if _bundled_cases.cache_info().currsize == 0:  # the registry is not built: no case is one of its
        return False
    return any(case is c for c in _bundled_cases().values())


def all_cases():
    """Bundled case studies, then the user's (from ``--model`` files)."""
    return {**_bundled_cases(), **_USER_CASES}


def command_cases(case: str | None = None) -> dict:
    """The case studies a command's ``all`` means: ``case`` alone when given (a bundled case by name,
    or a model file's), else the model files' cases when ``--model`` loaded any, else every bundled one.

    Parameters
    ----------
    case : str or None
        A case study key (``--case``).
    """
    if case:
        return {case: get_case(case)}
    return dict(_USER_CASES) if _USER_CASES else dict(_bundled_cases())


def get_case(key: str):
    cases = all_cases()
    if key not in cases:
        raise SmcgenError(f"unknown case study {key!r}{did_you_mean(key, cases)}; known: {', '.join(cases)}")
    return cases[key]


def find_law(name: str):
    """(case, LawEntry) for a global law name, or a clear error with a suggestion."""
    names = {}
    for case in all_cases().values():
        for e in case.law_entries():
            names[e.key] = (case, e)
    if name in names:
        return names[name]
    raise SmcgenError(f"unknown law {name!r}{did_you_mean(name, names)}; 'smcgen list' shows the laws")


def find_scenario(name: str):
    """(case, Scenario) for 'case:scenario' or a unique scenario key."""
    hits = []
    for ck, case in all_cases().items():
        for s in case.scenarios():
            if name in (f"{ck}:{s.key}", s.key):
                hits.append((case, s))
    if len(hits) == 1:
        return hits[0]
    allnames = [f"{ck}:{s.key}" for ck, c in all_cases().items() for s in c.scenarios()]
    if not hits:
        raise SmcgenError(f"unknown scenario {name!r}{did_you_mean(name, allnames)}; 'smcgen list' shows the scenarios")
    raise SmcgenError(f"scenario {name!r} is ambiguous: use one of {[f'{c.key}:{s.key}' for c, s in hits]}")
