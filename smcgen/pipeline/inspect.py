"""What ``smcgen inspect`` shows: a law's parameters, equations and conditions, or a plant's decoupling."""
from __future__ import annotations

import numpy as np

from smcgen.core.display import applies_text, origin_text  # noqa: F401 - part of this module's interface
from smcgen.core.mathview import MathItem, items

from .params import law_overrides
from .registry import find_law
from .user import law_conditions

__all__ = ["inspect_law", "law_math"]


def inspect_law(name: str, sets: dict, params=None) -> dict:
    """A law's parameters, assumptions, options, equations and conditions.

    ``params`` (a parameter file, :mod:`smcgen.pipeline.params`) and then ``sets`` (``--set``) are
    applied to the law's defaults and assumptions.
    """
    case, entry = find_law(name)
    law = case.with_plant(entry.factory())
    ov = law_overrides(law, params, sets)
    psets, asets = ov.values, ov.assumptions
    values = law.resolve(psets)
    checks = law_conditions(law, values, asets)
    an = law.analysis()
    try:
        sampled = [sl.as_dict() for sl in an.sampled(values, asets)] if an is not None and hasattr(an, "sampled") else []
    except (ArithmeticError, TypeError, ValueError, KeyError, NotImplementedError) as exc:
        sampled = [{"signal": None, "detail": f"not evaluated: {type(exc).__name__}: {exc}", "origin": "derived, sampled law"}]
    anames = set(law.assumptions.names) if len(law.assumptions) else set()
    return {
        "law": law.name, "title": law.title, "case": case.key, "source": law.source, "Ts": law.Ts,
        "parameters": values,
        "assumptions": law.assumptions.resolve(law.title, asets) if anames else {},
        "structural_options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in law.options.items()},
        "input_ranges": {s.name: {"range": [v if np.isfinite(v) else None for v in law.input_ranges[s.name]],
                                  "unit": s.unit, "reason": law.input_range_reason(s.name)} for s in law.inputs},
        "plant": getattr(law.plant, "name", None),
        "state_size": law.nz, "operations": law.step_function.n_instructions(),
        "math": [m.as_dict() | {"pretty": m.text()} for m in law_math(law)],
        "conditions": [c.as_dict() for c in checks],
        "sampled": sampled,
        "parameter_file": ov.file.provenance if ov.file is not None else None,
        "all_required_pass": all(c.passed for c in checks if c.required) and all(c.applies is not False for c in checks),
        "analysis_applies": all(c.applies is not False for c in checks),
    }


def law_math(law) -> list:
    """The law's readable equations; an equation that cannot be formed is shown as a line saying why (never an internal error)."""
    try:
        return items(law)
    except (ArithmeticError, TypeError, ValueError, KeyError, IndexError, NotImplementedError, AttributeError) as exc:
        why = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
        return [MathItem("equations", f"the law's equations could not be formed: {why}", "", is_text=True)]

