"""The case registry: the bundled case studies and the users' model files, by key.

Bundled case studies are the modules named by the ``smcgen.cases`` entry points (see
``pyproject.toml``); another installed package can add its own the same way.  A module is turned
into a case study by :func:`smcgen.pipeline.user.case_from_module`, exactly like a model file given
with ``--model FILE``: its ``CASE``, or one built around its plant and ``LAWS``.
"""
from __future__ import annotations

import functools
import hashlib
import importlib
import tempfile
from importlib.metadata import entry_points
from pathlib import Path

from smcgen.core.params import SmcgenError
from smcgen.core.util import did_you_mean

from .user import case_from_module, load_case

__all__ = ["register_user_module", "clear_user_modules", "user_model_sources", "ensure_user_models",
           "call_with_models", "is_bundled", "all_cases", "command_cases", "get_case", "find_law", "find_scenario"]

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


_USER_SOURCES: dict = {}  # case key -> (file name, SHA-256, bytes) of the model file it was loaded from


def register_user_module(path):
    """Load a user's model file (see :mod:`smcgen.pipeline.user`) and add its case study to :func:`all_cases`."""
    bundled = _bundled_cases()
    laws = {e.key for c in bundled.values() for e in c.law_entries()}
    laws |= {e.key for c in _USER_CASES.values() for e in c.law_entries()}
    case = load_case(path, reserved_keys=set(bundled) | set(_USER_CASES), reserved_laws=laws)
    _USER_CASES[case.key] = case
    try:
        blob = Path(path).expanduser().resolve().read_bytes()
        _USER_SOURCES[case.key] = (Path(path).name, hashlib.sha256(blob).hexdigest(), blob)
    except OSError:  # pragma: no cover - it was just read
        pass
    return case


def clear_user_modules() -> None:
    """Forget every registered model file (tests; one CLI call registers its own)."""
    _USER_CASES.clear()
    _USER_SOURCES.clear()


def user_model_sources() -> tuple:
    """``((file name, SHA-256, bytes), ...)`` of the registered model files: what a process that did not
    load them (a Dask worker) needs to register the same case studies (:func:`ensure_user_models`)."""
    return tuple(_USER_SOURCES.values())


def ensure_user_models(sources) -> None:
    """Register the model files ``sources`` (:func:`user_model_sources` of the client) in this process,
    unless the same content is registered already: each is written, under its own name, into a new
    private folder (0700) and loaded like ``--model FILE``.  A registered case of the same key but other
    content (the file was edited since) is replaced.  A model file that imports files beside it needs
    them importable on the worker."""
    have = {v[1]: k for k, v in _USER_SOURCES.items()}
    for name, digest, blob in sources:
        if digest in have:
            continue
        if hashlib.sha256(blob).hexdigest() != digest:
            raise SmcgenError(f"model file {name}: its content does not match its SHA-256 (damaged in transfer)")
        folder = Path(tempfile.mkdtemp(prefix="smcgen-model-"))
        path = folder / Path(name).name
        path.write_bytes(blob)
        stale = [k for k, v in _USER_SOURCES.items() if v[0] == name]
        for k in stale:
            _USER_CASES.pop(k, None)
            _USER_SOURCES.pop(k, None)
        register_user_module(path)


def call_with_models(sources, fn, *args):
    """``fn(*args)`` after :func:`ensure_user_models` ``(sources)``: a task sent to a Dask worker that
    may not have the client's model files."""
    ensure_user_models(sources)
    return fn(*args)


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
    """The case study ``key`` (bundled or from a loaded model file); one-line error naming the known ones otherwise."""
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
