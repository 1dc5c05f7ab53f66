"""Generation policy: which laws are generated, with which defaults, and when generation is refused.

A law is generated only if every required condition of its analysis passes for the parameter values
the C will carry as defaults; otherwise generation is refused (:class:`ParameterError`, exit code 3)
unless the caller allows it, and then the header says ``UNVERIFIED`` and why.  ``smcgen generate``,
the firmware examples and the resource report all go through :func:`generate_law`, so the files
they use are the files a user gets.
"""
from __future__ import annotations

import functools
import tempfile
from pathlib import Path
from typing import Mapping

from smcgen.codegen.generate import law_sources, write_files
from smcgen.core.law import Law
from smcgen.core.params import ParameterError
from smcgen.core.tables import fmt

from .params import Overrides, law_overrides, parse_sets, split_sets  # noqa: F401 - parse_sets, split_sets: API
from .registry import all_cases, find_law, is_bundled
from .user import law_conditions

__all__ = ["failure_text", "law_notes", "defaults_doc", "law_source_files", "generate_law", "generated_laws",
           "law_of", "law_files", "law_operations"]


def failure_text(c) -> str:
    """One failed condition as text: statement, equation, value, bound, margin."""
    extra = ""
    if c.value is not None and c.bound is not None:
        extra = f": value {fmt(c.value)}, bound {fmt(c.bound)}, margin {fmt(c.margin)}"
    return f"{c.statement} ({c.eq}){extra}"


def law_notes(law: Law, sets: Mapping[str, float] | Overrides | None = None, allow_unverified: bool = False) -> tuple[list[str], dict]:
    """Header notes and parameter overrides of a law's generated C; refuses a failing condition.

    ``sets`` are ``--set`` values, or the :class:`~smcgen.pipeline.params.Overrides` of a parameter
    file and ``--set`` (:func:`~smcgen.pipeline.params.law_overrides`).  Returns ``(notes,
    parameter overrides)``.  Raises :class:`ParameterError` when a required condition fails and
    ``allow_unverified`` is false.
    """
    ov = sets if isinstance(sets, Overrides) else law_overrides(law, None, sets or {})
    psets, asets = ov.values, ov.assumptions
    values = law.resolve(psets)
    checks = law_conditions(law, values, asets or None)
    failed = [c for c in checks if c.required and not c.passed and c.applies is not False]
    foreign = [c for c in checks if c.applies is False]
    notes = []
    if foreign:
        msg = "; ".join(f"{c.name}: {next(e for e in c.evidence if not e.applies).what} -- "
                        f"{next(e for e in c.evidence if not e.applies).differs}" for c in foreign[:3])
        if not allow_unverified:
            raise ParameterError(f"{law.title}: refusing to generate, the stability analysis does not apply to the law as "
                                 f"implemented: {msg}; smcgen inspect {law.name} shows every condition, or pass --allow-unverified")
        notes.append(f"UNVERIFIED: generated although the analysis does not apply: {msg}")
    if failed:
        msg = "; ".join(failure_text(c) for c in failed)
        if not allow_unverified:
            raise ParameterError(f"{law.title}: refusing to generate, a condition fails: {msg}; change the parameter "
                                 "(smcgen inspect shows every condition) or pass --allow-unverified")
        notes.append(f"UNVERIFIED: generated although conditions fail: {msg}")
    if ov.file is not None:
        notes += ov.file.header_notes()
    if psets:
        notes.append("Parameter defaults overridden: " + ", ".join(f"{k} = {v!r}" for k, v in sorted(psets.items())))
    if asets:
        notes.append("Conditions checked with the assumptions: " + ", ".join(f"{k} = {v!r}" for k, v in sorted(asets.items())))
    return notes, psets


def defaults_doc(case, ov: Overrides, sets: Mapping[str, float] | None = None) -> str | None:
    """What the generated ``<law>_params_default`` fills in (None: the template's "the paper's parameter values")."""
    with_sets = " and the --set values" if any(k in ov.values for k in (sets or {})) else ""
    if ov.file is not None:
        return ov.file.defaults_doc() + with_sets
    if ov.values:
        return "the default parameter values with the overrides listed above"
    if not is_bundled(case):
        return "the default parameter values listed above (the model file's, not a paper's)"
    return None


def law_source_files(case, entry, precision: str = "double", allow_unverified: bool = False, sets: dict | None = None,
                     params: str | Path | None = None, notes: list[str] | None = None) -> dict[str, str]:
    """``{file name: text}`` of one law's ``.h`` / ``.c`` exactly as :func:`generate_law` writes them.

    ``params`` is a parameter file (:mod:`smcgen.pipeline.params`) whose values become the C
    defaults; ``sets`` (``--set``) are applied on top of it; ``notes`` are extra header lines.
    Raises :class:`ParameterError` when a required condition fails, unless ``allow_unverified``
    (or the entry's own flag).
    """
    law = case.with_plant(entry.factory())
    ov = law_overrides(law, params, sets or {})
    policy, psets = law_notes(law, ov, allow_unverified or entry.allow_unverified)
    return law_sources(law, precision, policy + list(notes or []), defaults=psets or None,
                       defaults_doc=defaults_doc(case, ov, sets)).files


def generate_law(case, entry, out_dir: Path, precision: str = "double", allow_unverified: bool = False,
                 sets: dict | None = None, params: str | Path | None = None, notes: list[str] | None = None) -> list[Path]:
    """Write one law's ``.h`` / ``.c`` into ``out_dir/<case>/`` under the generation policy
    (:func:`law_source_files`); ``notes`` are extra header lines."""
    files = law_source_files(case, entry, precision, allow_unverified, sets, params, notes)
    return write_files(files, Path(out_dir) / case.key)


def generated_laws():
    """``[(case, entry)]`` of every registered law that is generated, in registry order."""
    return [(case, e) for case in all_cases().values() for e in case.law_entries() if e.generate]


@functools.lru_cache(maxsize=None)
def law_of(key: str) -> Law:
    """The law registered as ``key``, built once (its case study's settings)."""
    case, entry = find_law(key)
    return case.with_plant(entry.factory())


@functools.lru_cache(maxsize=None)
def law_files(key: str, precision: str = "double") -> tuple[tuple[str, str], ...]:
    """The ``.h`` and ``.c`` of a law exactly as ``smcgen generate LAW --precision P`` writes them
    (so header notes such as UNVERIFIED match)."""
    case, entry = find_law(key)
    with tempfile.TemporaryDirectory() as d:
        paths = generate_law(case, entry, Path(d), precision, allow_unverified=True)
        return tuple(sorted((p.name, p.read_text()) for p in paths))


@functools.lru_cache(maxsize=None)
def law_operations(key: str) -> tuple[int, tuple[tuple[str, int], ...]]:
    """Arithmetic operations per step of a registered law and their counts by operation."""
    gen = law_sources(law_of(key), "double")
    return gen.n_operations, tuple(sorted(gen.op_counts.items()))
