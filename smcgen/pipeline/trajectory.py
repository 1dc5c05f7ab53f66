"""The trajectory check of every case study: reaching condition and assumed bounds along the simulated loops."""
from __future__ import annotations

from typing import Iterable

from smcgen.core.analysis import trajectory_table
from smcgen.core.tables import Table

__all__ = ["trajectory_check"]


def trajectory_check(case, runs: dict, scenes: Iterable[str] | None = None, key: str | None = None) -> Table:
    """:func:`smcgen.core.analysis.trajectory_table` for the runs of ``case`` (``{(scene, law): SimResult}``),
    restricted to ``scenes`` (default: all), each law built with its scene's options and parameters."""
    labels = {e.key: e.label for e in case.law_entries()}
    wanted = None if scenes is None else list(scenes)
    entries, built = [], {}
    for sc in case.scenarios():
        if wanted is not None and sc.key not in wanted:
            continue
        for lk in sc.laws:
            r = runs.get((sc.key, lk))
            if r is None:
                continue
            opts = sc.law_options.get(lk, {})
            k = (lk, repr(sorted(opts.items())))
            if k not in built:
                built[k] = case.law(lk, **opts)
            law = built[k]
            entries.append((sc.key, labels.get(lk, lk), law, r, law.resolve(sc.law_params.get(lk))))
    if wanted is not None:
        entries.sort(key=lambda e: wanted.index(e[0]))
    return trajectory_table(key or f"{case.key}_trajectory",
                            f"{case.title}: reaching condition and assumed bounds along the simulated loops", entries)
