"""Chattering of the explicit and the implicit (backward-Euler) switching, side by side.

For every shipped law (in ``generated/``) of the registered case studies that has the structural option ``discretisation``
(docs/implicit.md), on every verified scene that runs it, at the scene's sample period and at 5x
and 10x it, the explicit and the implicit form run the same closed loop (the generated C,
:func:`smcgen.cbuild.compiled.run_c`) and are compared over the last half of the run (the part
after reaching; :data:`WINDOW`; a run is at most :data:`MAX_SAMPLES` samples, the first part of
its scene):

* ``mean |du|``: the mean of ``|u_k - u_(k-1)|`` of each control the law feeds the plant (one row each);
* ``HF share``: the share of the power of ``u - mean(u)`` above a tenth of the Nyquist frequency;
* ``band``: ``max |s|`` of the channel's sliding variable (``s``, or ``s1``, ``s2``, ...);
* ``rms e``: the RMS of the channel's tracking error (:attr:`Law.error_signals`), else of ``s``.

The ratio explicit / implicit of ``mean |du|`` is the figure of docs/implicit.md (goal >= 10 at equal
or better tracking error); :func:`chattering_table` notes every row that misses it.
"""
from __future__ import annotations

import os
from pathlib import Path
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from smcgen.cbuild.compiled import compiled, run_c
from smcgen.core.params import SmcgenError
from smcgen.core.tables import Table, write_tables

from .verify import float_envelope

__all__ = ["FACTORS", "WINDOW", "HF_FRACTION", "GOAL", "MAX_SAMPLES", "FLOAT_SAMPLES", "chattering_metrics",
           "law_pairs", "chattering_pairs", "chattering_rows", "chattering_table", "float_rows", "float_table",
           "chattering_tables", "chattering_markdown", "chattering_report"]

FACTORS = (1, 5, 10)  # multiples of the scene's sample period
WINDOW = 0.5  # the metrics use the last half of each run
HF_FRACTION = 0.1  # "high frequency": above this fraction of the Nyquist frequency
GOAL = 10.0  # mean |du| explicit / implicit
MAX_SAMPLES = 200_000  # each loop runs at most this many samples (the first part of its scene)
FLOAT_SAMPLES = 5_000  # the float32 rows: the first samples of each law's first scene


def chattering_metrics(u, s, e, Ts: float, window: float = WINDOW) -> dict:
    """``mean_du``, ``hf_share``, ``band``, ``rms_e`` of one run over its last ``window`` (module docstring).

    Parameters
    ----------
    u, s, e : array_like
        The control, the sliding variable and the tracking error per sample.
    Ts : float
        Sample period [s].
    window : float, optional
        Fraction of the run at its end that the metrics use (0 < window <= 1).
    """
    u, s, e = (np.asarray(a, dtype=float) for a in (u, s, e))
    k0 = int(len(u) * (1.0 - window))
    uw = u[k0:]
    x = uw - np.mean(uw)
    P = np.abs(np.fft.rfft(x)) ** 2
    f = np.fft.rfftfreq(len(x), Ts)
    total = float(np.sum(P))
    hf = float(np.sum(P[f > HF_FRACTION * 0.5 / Ts])) / total if total > 0 else 0.0
    return {"mean_du": float(np.mean(np.abs(np.diff(uw)))) if len(uw) > 1 else 0.0, "hf_share": hf,
            "band": float(np.max(np.abs(s[k0:]))), "rms_e": float(np.sqrt(np.mean(e[k0:] ** 2)))}


def _variant(case, key: str, options: dict):
    """The law ``key`` of ``case`` with ``options``: from its factory, or (a law given as an instance
    in a model file) rebuilt by its own :meth:`variant`."""
    law = case.law(key)
    if hasattr(law, "variant"):
        return case.with_plant(law.variant(**options))
    return case.law(key, **options)


def _signals(law, plant, run):
    """``[(control name, u, s, e)]`` per channel: the law's outputs that drive the plant, its sliding
    variables (``s`` or ``s1``, ``s2``, ...) and tracking errors (:attr:`Law.error_signals`, else ``s``), in order."""
    outs = [o.name for o in law.outputs]
    us = [n for n in outs if n in {i.name for i in plant.inputs}] or outs[:1]
    ss = ["s"] if "s" in outs or "s" in run.measurement_names else [n for n in outs if n[:1] == "s" and n[1:].isdigit()]
    errs = list(getattr(law, "error_signals", ()) or [])
    rows = []
    for j, un in enumerate(us):
        sn = ss[min(j, len(ss) - 1)]
        s = run[sn]
        if errs:
            e = run[errs[min(j, len(errs) - 1)]]
        else:
            e = s - run["s_ref"] if "s_ref" in [x.name for x in law.inputs] else s
        rows.append((un, run[un], s, e))
    return rows


def law_pairs(case, key: str):
    """``(case, scene, key)`` of law ``key`` of ``case`` on each verified scene that runs it unchanged, when the
    law is shipped (in ``generated/``), explicit and has the option ``discretisation`` (none otherwise)."""
    entry = next((e for e in case.law_entries() if e.key == key), None)
    if entry is None or not entry.generate:  # the shipped laws (variants kept for comparison are not repeated)
        return []
    law = case.law(key)
    if law.options.get("discretisation") != "explicit":
        return []
    try:
        _variant(case, key, {"discretisation": "implicit"})
    except SmcgenError:  # a model file's law given as an instance, without variant(): not rebuilt
        return []
    # a scene that changes the law's options or parameters is a variant: not repeated
    return [(case, sc, key) for sc in case.scenarios()
            if sc.verify and key in sc.laws and not sc.law_options.get(key) and not sc.law_params.get(key)]


def chattering_pairs(cases):
    """``(case, scene, law key)`` of every explicit law with the option ``discretisation`` on each verified scene
    (:func:`law_pairs` of every law, in the order of the cases and their laws)."""
    for case in cases.values():
        for entry in case.law_entries():
            yield from law_pairs(case, entry.key)


def chattering_rows(cases, factors=FACTORS, max_samples: int = MAX_SAMPLES, pairs=None) -> list[dict]:
    """One dict per (scene, law, sample-period factor): the metrics of the explicit and the implicit form.

    ``pairs`` (``(case, scene, law key)``, default :func:`chattering_pairs` of ``cases``) limits the rows to
    those pairs, in their order.  Each loop runs at most ``max_samples`` samples (the first part of the scene); the compiled loops are
    built one by one, then run on all cores (threads: the C loop releases the GIL).
    """
    jobs = []
    for case, sc, key in (chattering_pairs(cases) if pairs is None else pairs):
        base = sc.law_options.get(key, {})
        law0 = _variant(case, key, dict(base))
        Ts0 = law0.Ts
        for fac in factors:
            opts = {**base, "Ts": Ts0 * fac}
            if law0.options.get("nu") == Ts0:  # a one-sample TDE delay stays one sample
                opts["nu"] = Ts0 * fac
            for disc in ("explicit", "implicit"):
                law = _variant(case, key, {**opts, "discretisation": disc})
                cl = sc.make(law)
                if sc.law_params.get(key):
                    cl = cl.replace(law_params={**cl.values, **sc.law_params[key]})
                if cl.N > max_samples:
                    cl = cl.truncated(max_samples)
                compiled(cl)
                jobs.append(((case.key, sc.key, key, fac), disc, law, cl))

    def one(job):
        _, disc, law, cl = job
        r = run_c(cl)
        return [(un, chattering_metrics(u, s, e, law.Ts) | {"status": int(r.status), "Ts": law.Ts, "samples": cl.N})
                for un, u, s, e in _signals(law, cl.plant, r)]

    if not jobs:
        return []
    with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
        metrics = list(pool.map(one, jobs))
    rows = {}
    for (ident, disc, _, _), per_channel in zip(jobs, metrics):
        c, s, k, fac = ident
        for un, m in per_channel:
            rows.setdefault(ident + (un,), {"case": c, "scene": s, "law": k, "factor": fac, "control": un})[disc] = m
    return list(rows.values())


def chattering_table(rows) -> Table:
    """The table of :func:`chattering_rows`, with a note on every row below the goal."""
    tab = Table("chattering", "Explicit vs implicit (backward-Euler) switching: chattering over the last half of each run",
                ["scene", "law", "u", "Ts [s]", "mean|du| expl", "mean|du| impl", "ratio", "HF share expl", "HF share impl",
                 "band max|s| expl", "band impl", "rms e expl", "rms e impl"])
    for r in rows:
        x, m = r["explicit"], r["implicit"]
        ratio = x["mean_du"] / m["mean_du"] if m["mean_du"] > 0 else (float("nan") if x["mean_du"] == 0 else float("inf"))
        tab.rows.append([f"{r['case']}:{r['scene']}", r["law"], r["control"], m["Ts"], x["mean_du"], m["mean_du"], ratio, x["hf_share"],
                         m["hf_share"], x["band"], m["band"], x["rms_e"], m["rms_e"]])
        misses = []
        if not ratio >= GOAL:
            misses.append(f"mean|du| ratio {ratio:.3g} < {GOAL:g}")
        if m["rms_e"] > x["rms_e"]:
            misses.append(f"rms e implicit {m['rms_e']:.3g} > explicit {x['rms_e']:.3g}")
        if x["status"] or m["status"]:
            misses.append(f"step status explicit {x['status']}, implicit {m['status']} (a rejected step holds u: the loop left "
                          "its ranges)")
        if misses:
            tab.notes.append(f"{r['case']}:{r['scene']} {r['law']} ({r['control']}) at {m['Ts']:g} s misses the goal: {'; '.join(misses)} "
                             "(docs/implicit.md#when-it-does-not-help)")
    tab.notes.append(f"Metrics over the last {WINDOW:.0%} of each run (after reaching; a run is the first {MAX_SAMPLES} samples "
                     f"of its scene at most); HF share: power of u - mean(u) above "
                     f"{HF_FRACTION:g} x Nyquist; goal: mean|du| explicit / implicit >= {GOAL:g} at equal or better rms e "
                     "(docs/implicit.md).")
    return tab


def float_rows(cases, samples: int = FLOAT_SAMPLES, pairs=None) -> list[dict]:
    """The float32 build's closed-loop envelope (:func:`~.verify.float_envelope`) of the explicit and the implicit
    form of every law of :func:`chattering_pairs` (or of ``pairs``), on its first scene's first ``samples`` samples."""
    rows, seen = [], set()
    for case, sc, key in (chattering_pairs(cases) if pairs is None else pairs):
        if key in seen:
            continue
        seen.add(key)
        row = {"case": case.key, "scene": sc.key, "law": key}
        for disc in ("explicit", "implicit"):
            law = _variant(case, key, {**sc.law_options.get(key, {}), "discretisation": disc})
            cl = sc.make(law).truncated(samples)
            if sc.law_params.get(key):
                cl = cl.replace(law_params={**cl.values, **sc.law_params[key]})
            row[disc] = float_envelope(cl)
        rows.append(row)
    return rows


def float_table(rows) -> Table:
    """The table of :func:`float_rows`."""
    tab = Table("chattering_float", "Float32 build, explicit vs implicit switching: closed-loop state envelope against the double reference",
                ["scene", "law", "samples", "envelope expl", "envelope impl", "impl / expl", "status expl", "status impl"])
    for r in rows:
        x, m = r["explicit"], r["implicit"]
        ratio = m["envelope"] / x["envelope"] if x["envelope"] > 0 else float("nan")
        tab.rows.append([f"{r['case']}:{r['scene']}", r["law"], m["compared_samples"], x["envelope"], m["envelope"], ratio,
                         x["float_status"], m["float_status"]])
    tab.notes.append("Envelope: max over the plant states of max_k |x_float - x_double| / max_k |x_double| over the first "
                     f"{FLOAT_SAMPLES} samples (smcgen.pipeline.verify.float_envelope); the measured bound of each shipped law's "
                     "explicit form is in tests/test_c_float.py.")
    return tab


def chattering_tables(cases, out, say=None, factors=FACTORS) -> list[Table]:
    """Run :func:`chattering_rows` and :func:`float_rows`, write both tables into ``out/chattering/`` and return them.

    Parameters
    ----------
    cases : dict
        ``{key: CaseStudy}`` as ``smcgen run`` has them.
    out : path
        The report folder.
    say : callable, optional
        Receives each table as text.
    factors : sequence of int, optional
        Multiples of each scene's sample period.

    Returns
    -------
    list of Table
        The switching table and the float32 table; empty when no case has a law with the option.
    """
    rows = chattering_rows(cases, factors)
    if not rows:
        return []
    tabs = [chattering_table(rows), float_table(float_rows(cases))]
    write_tables(tabs, Path(out) / "chattering")
    if say is not None:
        for tab in tabs:
            say(tab.text() + "\n")
    return tabs


def chattering_markdown(tabs) -> list[str]:
    """The report's Markdown lines for the tables of :func:`chattering_tables` (none when there are none)."""
    if not tabs:
        return []
    return ["## Explicit vs implicit switching", ""] + [tab.markdown() for tab in tabs] + [""]


def chattering_report(cases, out, say=None, factors=FACTORS) -> list[str]:
    """:func:`chattering_tables` (the same parameters) as the report's Markdown lines (:func:`chattering_markdown`)."""
    return chattering_markdown(chattering_tables(cases, out, say=say, factors=factors))
