"""What ``smcgen inspect`` shows: a law's parameters, equations and conditions, or a plant's decoupling."""
from __future__ import annotations

import numpy as np

from smcgen.core.display import applies_text, origin_text  # noqa: F401 - part of this module's interface
from smcgen.core.mathview import items

from .params import law_overrides
from .registry import find_law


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
    checks = law.conditions(values, asets)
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
        "math": [m.as_dict() | {"pretty": m.text()} for m in items(law)],
        "conditions": [c.as_dict() for c in checks],
        "parameter_file": ov.file.provenance if ov.file is not None else None,
        "all_required_pass": all(c.passed for c in checks if c.required) and all(c.applies is not False for c in checks),
        "analysis_applies": all(c.applies is not False for c in checks),
    }
