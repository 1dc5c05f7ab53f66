"""The trajectory check of every case study: reaching condition and assumed bounds along the simulated loops."""
from __future__ import annotations

from typing import Iterable

from smcgen.core.analysis import trajectory_table
from smcgen.core.tables import Table

from . import sections
from .runstore import summarize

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
            if (sc.key, lk) not in runs:
                continue
            opts = sc.law_options.get(lk, {})
            k = (lk, repr(sorted(opts.items())))
            if k not in built:
                built[k] = case.law(lk, **opts)
            law = built[k]
            values = law.resolve(sc.law_params.get(lk))
            # the rows of one run, kept with it: keyed by the law's definition and analysis code
            # (sections.law_digest) and parameter values beside the run's key
            rows = summarize(runs, (sc.key, lk), _rows, sc.key, labels.get(lk, lk), law, values,
                             key=(sc.key, labels.get(lk, lk), sections.law_digest(law), repr(sorted(values.items()))))
            entries.append((sc.key, rows))
    if wanted is not None:
        entries.sort(key=lambda e: wanted.index(e[0]))
    tab = trajectory_table(key or f"{case.key}_trajectory",
                           f"{case.title}: reaching condition and assumed bounds along the simulated loops", [])
    tab.rows = [row for _, rows in entries for row in rows]
    return tab


def _rows(run, scene: str, label: str, law, values) -> list:
    """The rows :func:`smcgen.core.analysis.trajectory_table` gives for one run."""
    return trajectory_table("", "", [(scene, label, law, run, values)]).rows
