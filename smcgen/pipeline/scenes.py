"""Running a case study's scenes: every law of a scene, with the generated C or the reference."""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from smcgen.cbuild.compiled import compiled, run_c

__all__ = ["with_law_params", "run_scenario", "error_metrics"]

ENGINES = ("c", "reference")


def with_law_params(cl, overrides=None):
    """``cl`` with some law parameters replaced (the scene's own values kept for the others)."""
    if not overrides:
        return cl
    return cl.replace(law_params={**cl.values, **dict(overrides)})


def run_scenario(case, sc, laws=None, engine: str = "c", law_params: dict | None = None, sink=None, loops=None) -> dict:
    """``{(scene key, law key): SimResult}`` for the laws of scene ``sc`` (all, or ``laws``).

    ``law_params`` ``{law key: {parameter: value}}`` replaces parameters of those laws (``--params``,
    ``--set``) on top of the scene's.  With ``engine="c"`` the compiled loops are built one by one,
    then run on all cores at once: the C loop releases the GIL (ctypes) and keeps no global state,
    so threads run it in parallel.  With ``sink``, each result is handed to ``sink((scene key, law
    key), SimResult)`` as soon as its loop ends and not kept (the returned dict is empty): the
    memory of a scene is then that of the loops running, not of all its results.  ``loops``
    ``{law key: ClosedLoop}`` gives loops already built for some of the laws.
    """
    keys = list(laws or sc.laws)
    law_params = law_params or {}
    built = loops or {}
    loops = {key: with_law_params(built[key] if key in built else sc.closed_loop(case, key), law_params.get(key)) for key in keys}
    if engine == "reference":
        if sink is None:
            return {(sc.key, k): cl.run_reference() for k, cl in loops.items()}
        for k, cl in loops.items():
            sink((sc.key, k), cl.run_reference())
        return {}
    for cl in loops.values():
        compiled(cl)  # generate and compile (cached by content hash) before the parallel part

    def one(k):
        r = run_c(loops[k])
        if sink is None:
            return r
        sink((sc.key, k), r)
        return None

    with ThreadPoolExecutor(max_workers=max(1, min(len(keys), os.cpu_count() or 1))) as pool:
        results = dict(zip(keys, pool.map(one, keys)))
    return {} if sink is not None else {(sc.key, k): results[k] for k in keys}


def error_metrics(law, r) -> dict:
    """MAE and max |e| of each of the law's declared tracking errors (:attr:`Law.error_signals`)."""
    out = {}
    for name in law.error_signals:
        e = r[name]
        out[name] = {"mae": float(np.mean(np.abs(e))), "max_abs": float(np.max(np.abs(e)))}
    return out
