"""Case studies, one module each, registered by key.

A module listed here that is not importable (not yet written) is skipped; any other import error
is raised.
"""
from __future__ import annotations


from ..params import SmcgenError
from ..util import did_you_mean, import_optional

MODULES = {
    "gtestd": "smcgen.cases.gtestd",  # seed 000: quartz-lamp ground thermal test device
    "pda": "smcgen.cases.pda",  # seed 001: piezoelectric displacement amplifier
    "fomr": "smcgen.cases.fomr",  # seed 002: four-wheel omnidirectional mobile robot
}


_USER_CASES: dict = {}  # key -> CaseStudy of a user's model file (smcgen --model FILE)


def register_user_module(path):
    """Load a user's model file (see :mod:`smcgen.user`) and add its case study to :func:`all_cases`."""
    from ..user import load_case

    bundled = _bundled_cases()
    laws = {e.key for c in bundled.values() for e in c.law_entries()}
    laws |= {e.key for c in _USER_CASES.values() for e in c.law_entries()}
    case = load_case(path, reserved_keys=set(bundled) | set(_USER_CASES), reserved_laws=laws)
    _USER_CASES[case.key] = case
    return case


def clear_user_modules() -> None:
    """Forget every registered model file (tests; one CLI call registers its own)."""
    _USER_CASES.clear()


def all_cases():
    """Bundled case studies, then the user's (from ``--model`` files)."""
    return {**_bundled_cases(), **_USER_CASES}


def _bundled_cases():
    out = {}
    for key, mod in MODULES.items():
        m = import_optional(mod)
        if m is not None:
            out[key] = m.CASE
    return out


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
