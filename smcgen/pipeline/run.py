"""``smcgen run``: every scene of every case study, the tables beside the papers, plots, a
verification of the generated C, and the report (``report.md``, ``report.html``, CSV, PNG,
``summary.json``), assembled from sections reused from the result cache when nothing they depend on
changed (:mod:`smcgen.pipeline.sections`)."""
from __future__ import annotations

import cProfile
import ctypes
import multiprocessing as mp
import os
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from smcgen import __version__
from smcgen.core import diskcache
from smcgen.core.params import SmcgenError
from smcgen.core.tables import Table, dump_json, write_tables

from . import sections
from .chattering import chattering_markdown, chattering_rows, chattering_table, float_rows, float_table, law_pairs
from .executors import open_executor
from .html_report import case_section, law_section, write_html_report
from .runstore import CachedRuns, frozen
from .scenes import run_scenario
from .verify import TOLERANCE, verify_one, verify_pairs


__all__ = ["CASE_SECTIONS", "CaseSection", "report_workers", "return_large_blocks", "run_report"]


def _quiet(text: str = "") -> None:
    return None


def _plain(iterable, desc: str = "", total=None):
    return iterable


# --- the report's sections ---------------------------------------------------------------------
# The report is assembled from sections, each stored in the result cache (smcgen.core.diskcache,
# kinds "runs" and "sections") under the SHA-256 of everything it depends on (smcgen.pipeline.sections):
# the run of each law on each scene, each law's HTML, the case sections of CASE_SECTIONS (tables and
# plots from the runs, the extra studies) and each law's verification.  A section found in the cache
# is reused, the others are computed in worker processes.  Every task returns (result, lines, start,
# end); the lines are printed per case study, in order.  A task's result carries its section records
# {"section", "status" ("computed" or "reused"), "key", "s"}, which the report lists.

_JOBS: dict = {}  # {case key: {"case", "out", "quick", "verify_horizon", "generated_dir", "recompute", "digest"}}


@dataclass(frozen=True)
class CaseSection:
    """A part of a case study's report: tables and plots computed by ``compute(case, runs, out_dir, quick)``
    -> ``(tables, plot paths)``.

    Attributes
    ----------
    name : str
        The section's name in the report (and in its cache key).
    compute : callable
        ``compute(case, runs, out_dir, quick)``; ``runs`` is ``{(scene key, law key): SimResult}`` when
        :attr:`needs_runs`, else None.
    needs_runs : bool
        Computed from the runs of every scene (its key holds their keys), or from the case's laws alone
        (its key holds their definitions; it starts once the case's analyses are cached).
    """

    name: str
    compute: Callable
    needs_runs: bool = True


def _tables(case, runs, out_dir: Path, quick: bool):
    return case.tables(runs), []


def _plots(case, runs, out_dir: Path, quick: bool):
    return [], case.plots(runs, out_dir)


def _extra_studies(case, runs, out_dir: Path, quick: bool):
    return case.extra(out_dir, quick=quick)


# The case sections of every report, in the order their tables appear (append one to add a section).  The
# tables and the plots are two sections: computed at once on two workers after one law's runs changed.
CASE_SECTIONS: list[CaseSection] = [
    CaseSection("tables", _tables),
    CaseSection("plots", _plots),
    CaseSection("extra", _extra_studies, needs_runs=False),
]


def _record(name: str, status: str, key: str, seconds: float) -> dict:
    return {"section": name, "status": status, "key": key[:16], "s": round(float(seconds), 3)}


def _lookup(job: dict, kind: str, key: str):
    """A section from the result cache, or a miss (always a miss with ``recompute``)."""
    if job["recompute"]:
        return False, None
    return diskcache.lookup(kind, key)


def _scene_task(key: str, index: int):
    """Run the laws of one scene whose runs are not in the cache; store each new run."""
    job = _JOBS[key]
    case = job["case"]
    sc = case.scenarios()[index]
    t0 = time.monotonic()
    digests, records, loops = {}, [], {}
    for law in sc.laws:
        t = time.monotonic()
        law_obj = case.law(law, **sc.law_options.get(law, {}))
        recipe = sections.recipe_digest(case, type(law_obj).__module__, (*job["law_modules"], *_other_cases(key)), "scene", sc.key, law,
                                        repr(sorted((k, repr(v)) for k, v in sc.law_options.get(law, {}).items())),
                                        repr(sorted((k, repr(v)) for k, v in sc.law_params.get(law, {}).items())))
        hit, dig = _lookup(job, "recipes", recipe)
        if not hit:
            cl = loops[law] = sc.closed_loop(case, law)
            dig = sections.loop_digest(cl)
            diskcache.store("recipes", recipe, dig)
        run_key = diskcache.key_digest("run", dig)
        digests[law] = (run_key, dig)
        if not job["recompute"] and diskcache.contains("runs", run_key):
            records.append(_record(f"run {sc.key}/{law}", "reused", run_key, time.monotonic() - t))
            loops.pop(law, None)
        else:
            loops.setdefault(law, None)
    todo = [law for law in sc.laws if law in loops]
    ends = {}

    def keep(k, r):
        diskcache.store("runs", digests[k[1]][0], frozen(r), arrays=True)
        ends[k[1]] = time.monotonic()

    if todo:
        run_scenario(case, sc, laws=todo, sink=keep, loops={k: v for k, v in loops.items() if v is not None})
    t1 = time.monotonic()
    for law in todo:
        records.append(_record(f"run {sc.key}/{law}", "computed", digests[law][0], ends.get(law, t1) - t0))
    line = f"   scene {sc.key:<24} {len(sc.laws)} laws  {t1 - t0:6.1f} s" + (f"  ({len(sc.laws) - len(todo)} reused)" if len(todo) < len(sc.laws) else "")
    return {"scene": sc.key, "digests": digests, "records": records}, [line], t0, t1


def _case_section_task(key: str, index: int, section_key: str, run_keys: dict):
    """Compute case section ``CASE_SECTIONS[index]`` and store it (tables and the plots' bytes)."""
    job = _JOBS[key]
    case = job["case"]
    sec = CASE_SECTIONS[index]
    t0 = time.monotonic()
    runs = None
    if sec.needs_runs:
        by_scene = {s.key: s for s in case.scenarios()}

        def rerun(k):
            return run_scenario(case, by_scene[k[0]], laws=[k[1]])[k]

        # summaries and plots of single runs and scenes are kept per run (smcgen.pipeline.runstore.summarize):
        # keyed by the runs' keys, the code reached from the summary's module except the laws' modules
        # (their effect is in the runs' keys) and the other cases', and the code and versions of
        # smcgen.core and smcgen.pipeline
        runs = CachedRuns(run_keys, rerun, code=sections.report_code(), skip=(*job["law_modules"], *_other_cases(key)))
    out_dir = job["out"] / key
    tables, pngs = sec.compute(case, runs, out_dir, job["quick"])
    value = {"tables": tables, "plots": [(Path(p).relative_to(out_dir).as_posix(), Path(p).read_bytes()) for p in pngs]}
    diskcache.store("sections", section_key, value)
    t1 = time.monotonic()
    rec = _record(sec.name, "computed", section_key, t1 - t0)
    if runs is not None:
        rec["parts"] = dict(runs.counts)  # run summaries and scene plots computed / read from the cache
    return (tables, list(pngs), rec), [], t0, t1


def _verify_task(key: str, scene_index: int, law: str, section_key: str):
    job = _JOBS[key]
    case = job["case"]
    t0 = time.monotonic()
    res = verify_one(case, case.scenarios()[scene_index], law, horizon=job["verify_horizon"])
    diskcache.store("sections", section_key, res)
    t1 = time.monotonic()
    return (res, _record(f"verify {law}", "computed", section_key, t1 - t0)), [], t0, t1


def _analysis_task(key: str, index: int):
    job = _JOBS[key]
    t0 = time.monotonic()
    job["case"].analyses()[index]()  # cached on disk: the study that needs it reads the cache
    return None, [], t0, time.monotonic()


def _laws_task(key: str):
    """Each law's HTML section (reused or rendered and stored) and each law's digest."""
    job = _JOBS[key]
    case = job["case"]
    t0 = time.monotonic()
    html, digests, records = [], {}, []
    for entry in case.law_entries():
        t = time.monotonic()
        law = case.law(entry.key)
        recipe = sections.recipe_digest(case, type(law).__module__, (*job["law_modules"], *_other_cases(key)), "law", entry.key)
        hit, dig = _lookup(job, "recipes", recipe)
        if not hit:
            dig = sections.law_digest(law)
            diskcache.store("recipes", recipe, dig)
        digests[entry.key] = dig
        sk = diskcache.key_digest("law section", dig, case.key, entry.key, entry.label, entry.proposed, sections.report_code())
        hit, text = _lookup(job, "sections", sk)
        if not hit:
            text = law_section(case, entry)
            diskcache.store("sections", sk, text)
        html.append(text)
        records.append(_record(f"law {entry.key}", "reused" if hit else "computed", sk, time.monotonic() - t))
    return {"html": "\n".join(html), "digests": digests, "records": records}, [], t0, time.monotonic()


def return_large_blocks() -> None:
    """glibc only: serve every allocation of 1 MiB or more by its own mapping, returned to the system
    when freed (the default threshold grows with each freed block, up to 32 MiB, after which run
    arrays of a few MiB come from the heap and stay counted in the process's memory once freed)."""
    try:
        libc = ctypes.CDLL(None)
        libc.mallopt(ctypes.c_int(-3), ctypes.c_int(1 << 20))  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        pass


def _call(task):
    """Run one task; with ``$SMCGEN_PROFILE`` (a folder) under cProfile, its statistics written to
    ``<folder>/<task>-<case>-<pid>-<n>.prof`` (``smcgen bench --sections profile`` merges them)."""
    fn, args = task
    return_large_blocks()
    folder = os.environ.get("SMCGEN_PROFILE")
    if not folder:
        return fn(*args)
    prof = cProfile.Profile()
    try:
        return prof.runcall(fn, *args)
    finally:
        fd, path = tempfile.mkstemp(prefix=f"{fn.__name__.strip('_')}-{args[0]}-{os.getpid()}-", suffix=".prof", dir=folder)
        os.close(fd)
        prof.dump_stats(path)


def report_workers(n_tasks: int) -> int:
    """Processes that run the report's tasks: ``$SMCGEN_JOBS``, else one per core; 1 (in this
    process) where processes cannot be forked."""
    env = os.environ.get("SMCGEN_JOBS")
    try:
        n = int(env) if env else (os.cpu_count() or 1)
    except ValueError:
        raise SmcgenError(f"SMCGEN_JOBS = {env!r} is not an integer (processes that run the report)") from None
    if n < 1:
        raise SmcgenError(f"SMCGEN_JOBS = {n} violates SMCGEN_JOBS >= 1 (processes that run the report)")
    if "fork" not in mp.get_all_start_methods():
        return 1
    return max(1, min(n, n_tasks))


def _other_cases(k: str) -> tuple[str, ...]:
    """The modules of the other cases of the report and of their laws, except those case ``k`` or its laws
    are defined in: what case ``k``'s code reaches only through the pipeline's registry of cases (they
    change no figure of case ``k``, so they are left out of its sections' code digests)."""
    job = _JOBS[k]
    mine = set(job["law_modules"]) | {type(job["case"]).__module__}
    return tuple(sorted({m for o, other in _JOBS.items() if o != k
                         for m in [*other["law_modules"], type(other["case"]).__module__]} - mine))


def _laws_section_key(k: str, name: str, base: tuple, digests: dict) -> str:
    """The key of case ``k``'s section ``name`` computed from its laws (not its runs): the digests of every
    law of the case, or, when the case names the laws its extra studies read (``extra_laws``), of those
    only, with the code its module reaches except the modules of its other laws (an edit of another law
    leaves the section's key unchanged)."""
    job = _JOBS[k]
    case = job["case"]
    laws = getattr(case, "extra_laws", None)
    if laws is None:
        return diskcache.key_digest("case section", name, *base, sorted(digests.items()), job["quick"])
    own = {f for law in laws for f in sections.closure_files(type(case.law(law)).__module__)}
    skip = (*_other_cases(k), *(m for m in job["law_modules"] if m not in own))
    return diskcache.key_digest("case section", name, job["digest"], sections.closure_digest(type(case).__module__, skip),
                                [(law, digests[law]) for law in laws], job["quick"])


def _plan_case_sections(k: str, needs_runs: bool, r: dict) -> list:
    """Look up the case sections of ``CASE_SECTIONS`` with ``needs_runs`` of case ``k``: a reused one goes
    into ``r["sections"]`` (its plots written into the report folder), a missing one is returned as
    ``(index, section key, run keys)`` to compute."""
    job = _JOBS[k]
    case = job["case"]
    out_dir = job["out"] / k
    base = (job["digest"], sections.closure_digest(type(case).__module__, _other_cases(k)))
    todo = []
    for i, sec in enumerate(CASE_SECTIONS):
        if sec.needs_runs != needs_runs:
            continue
        t = time.monotonic()
        if needs_runs:
            run_keys = {sk: r["runs"][sk][0] for sk in r["order"] if sk in r["runs"]}
            key = diskcache.key_digest("case section", sec.name, *base, list(run_keys.items()))
        else:
            run_keys = {}
            key = _laws_section_key(k, sec.name, base, r["laws"]["digests"])
        hit, value = _lookup(job, "sections", key)
        if hit:
            pngs = []
            for name, blob in value["plots"]:
                path = out_dir / name
                path.parent.mkdir(parents=True, exist_ok=True)
                diskcache.write_atomic(path, blob)
                pngs.append(path)
            r["sections"][i] = (value["tables"], pngs, _record(sec.name, "reused", key, time.monotonic() - t))
        else:
            todo.append((i, key, run_keys))
    return todo


def _run_tasks(cases: dict, workers: int, progress):
    """Run every task of every case study; yields ``(case key, results)`` as each case completes,
    in the order of ``cases``.  Ready tasks are started by priority: a case's scenes and then its
    tables (the longest chain) first, in case order, then the extra studies, law sections and verifications.
    A case's run-based sections are looked up once its scenes are done (their keys hold the runs'
    keys), its other sections once its laws' digests are known."""
    keys = list(cases)
    rank = {k: i for i, k in enumerate(keys)}
    ready = []  # (priority, seq, case key, kind, task)
    seq = iter(range(1 << 30))
    pending_scenes, pending_analyses, after_analyses = {}, {}, {k: [] for k in keys}
    results = {k: {"verification": {}, "start": None, "end": None, "lines": [], "n_open": 0, "runs": {}, "records": [],
                   "sections": {}, "laws": None, "order": [(sc.key, law) for sc in case.scenarios() for law in sc.laws]}
               for k, case in cases.items()}

    def add(prio, k, kind, task):
        ready.append(((prio, rank[k]), next(seq), k, kind, task))
        results[k]["n_open"] += 1

    def plan_runs_done(k):
        r = results[k]
        for i, key, run_keys in _plan_case_sections(k, True, r):
            add(1, k, ("section", i), (_case_section_task, (k, i, key, run_keys)))
        job = _JOBS[k]
        case = job["case"]
        seen = set()
        for i, sc in enumerate(case.scenarios()):
            if not sc.verify:
                continue
            for law in sc.laws:
                if law in seen:
                    continue
                seen.add(law)
                t = time.monotonic()
                key = diskcache.key_digest("verify", r["runs"][(sc.key, law)][1], repr(job["verify_horizon"]), repr(TOLERANCE),
                                           sections.report_code())
                hit, value = _lookup(job, "sections", key)
                if hit:
                    r["verification"][law] = value
                    r["records"].append(_record(f"verify {law}", "reused", key, time.monotonic() - t))
                else:
                    add(3, k, ("verify", law), (_verify_task, (k, i, law, key)))

    def plan_laws_done(k):
        todo = _plan_case_sections(k, False, results[k])
        if not todo:
            return
        case = cases[k]
        n_analyses = len(case.analyses()) if os.environ.get("SMCGEN_ANALYSIS_CACHE", "1") != "0" else 0
        pending_analyses[k] = n_analyses
        for i in range(n_analyses):
            add(-1, k, "analysis", (_analysis_task, (k, i)))
        for i, key, run_keys in todo:
            if n_analyses:
                after_analyses[k].append((i, key, run_keys))
                results[k]["n_open"] += 1  # counted now, started when the analyses are cached
            else:
                add(2, k, ("section", i), (_case_section_task, (k, i, key, run_keys)))

    for k, case in cases.items():
        scenes = case.scenarios()
        pending_scenes[k] = len(scenes)
        for i in range(len(scenes)):
            add(0, k, "scene", (_scene_task, (k, i)))
        add(2, k, "laws", (_laws_task, (k,)))
    total = sum(r["n_open"] for r in results.values())
    for k in keys:
        if pending_scenes[k] == 0:
            plan_runs_done(k)
    running = {}
    done_cases = set()
    next_out = 0
    bar = None  # made after the workers are forked (a progress bar may start a thread)
    with open_executor(workers) as pool:  # forked processes, or this process for one worker
        while ready or running:
            ready.sort(key=lambda r: (r[0], r[1]))
            while ready and len(running) < workers:
                _, _, k, kind, task = ready.pop(0)
                running[pool.submit(_call, task)] = (k, kind)
                if workers == 1:
                    break
            if bar is None:
                bar = iter(progress(range(total), "report tasks"))
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in done:
                k, kind = running.pop(fut)
                res, lines, t0, t1 = fut.result()
                next(bar, None)
                r = results[k]
                r["start"] = t0 if r["start"] is None else min(r["start"], t0)
                r["end"] = t1 if r["end"] is None else max(r["end"], t1)
                r["lines"] += lines
                r["n_open"] -= 1
                if kind == "scene":
                    r["runs"].update({(res["scene"], law): d for law, d in res["digests"].items()})
                    r["records"] += res["records"]
                    pending_scenes[k] -= 1
                    if pending_scenes[k] == 0:
                        plan_runs_done(k)
                elif kind == "laws":
                    r["laws"] = res
                    r["records"] += res["records"]
                    plan_laws_done(k)
                elif kind == "analysis":
                    pending_analyses[k] -= 1
                    if pending_analyses[k] == 0:
                        for i, key, run_keys in after_analyses[k]:
                            r["n_open"] -= 1
                            add(2, k, ("section", i), (_case_section_task, (k, i, key, run_keys)))
                        after_analyses[k] = []
                elif kind[0] == "section":
                    r["sections"][kind[1]] = res
                elif kind[0] == "verify":
                    r["verification"][kind[1]] = res[0]
                    r["records"].append(res[1])
                if r["n_open"] == 0 and pending_scenes[k] == 0 and r["laws"] is not None:
                    done_cases.add(k)
            while next_out < len(keys) and keys[next_out] in done_cases:
                yield keys[next_out], results[keys[next_out]]
                next_out += 1


def _cases_code() -> tuple[str, ...]:
    """The modules of every case of the report and of their laws: what the switching code reaches through the
    pipeline's registry of cases, left out of its code digest (each law's own code is in its row's key)."""
    return tuple(sorted({m for job in _JOBS.values() for m in (*job["law_modules"], type(job["case"]).__module__)}))


def _chattering(cases: dict, done: dict, out: Path, say, quick: bool) -> tuple[list, list]:
    """The explicit-vs-implicit switching tables (:mod:`smcgen.pipeline.chattering`) assembled from one
    content-keyed section per shipped law: its rows (each factor, scene and control) and its float32 row.
    A law's key holds its definition (:func:`~smcgen.pipeline.sections.law_digest`: graphs, parameters,
    assumptions, plant, the source of its class's modules), the code its class's module reaches
    (:func:`~smcgen.pipeline.sections.closure_digest`: what builds its implicit and resampled variants), the
    keys of its runs on the case's scenes (every sample of their signals), the code of
    :mod:`smcgen.pipeline.chattering` and what it reaches, the code that simulates, the versions and the
    factors: an edited law recomputes its own rows only, even beside other laws in one model file.  A scene's
    code is seen through its signals at the scene's own sample period.  ``done`` is ``{case key: results}``
    of :func:`_run_tasks`; returns the tables and the section records."""
    factors = (1,) if quick else (1, 5, 10)
    code = diskcache.key_digest(sections.closure_digest(__package__ + ".chattering", _cases_code()), sections.simulation_code())
    parts, todo, records = [], [], []
    for k, case in cases.items():
        job, r = _JOBS[k], done[k]
        for entry in case.law_entries():
            if not entry.generate:
                continue
            t = time.monotonic()
            loops = sorted(d[1] for (sk, law), d in r["runs"].items() if law == entry.key)
            key = diskcache.key_digest("chattering law", code, r["laws"]["digests"][entry.key],
                                       sections.closure_digest(type(case.law(entry.key)).__module__), loops, factors)
            hit, value = _lookup(job, "sections", key)
            parts.append([k, entry.key, key, value if hit else None])
            if hit:
                records.append(_record(f"chattering {k}/{entry.key}", "reused", key, time.monotonic() - t))
            else:
                todo.append((parts[-1], t))
    if todo:
        t0 = time.monotonic()
        pairs = {id(part): law_pairs(cases[part[0]], part[1]) for part, _ in todo}
        every = [p for part, _ in todo for p in pairs[id(part)]]
        rows = chattering_rows(cases, factors, pairs=every)
        floats = float_rows(cases, pairs=every)
        for part, t in todo:
            part[3] = {"rows": [x for x in rows if (x["case"], x["law"]) == (part[0], part[1])],
                       "float": [x for x in floats if (x["case"], x["law"]) == (part[0], part[1])]}
            diskcache.store("sections", part[2], part[3])
        share = (time.monotonic() - t0) / len(todo)  # the rows of the missing laws are run together (threads)
        for part, t in todo:
            records.append(_record(f"chattering {part[0]}/{part[1]}", "computed", part[2], share))
    order = {f"chattering {k}/{e}": i for i, (k, e, _, _) in enumerate(parts)}
    records.sort(key=lambda rec: order[rec["section"]])
    rows = [x for part in parts for x in part[3]["rows"]]
    if not rows:
        return [], records
    tabs = [chattering_table(rows), float_table([x for part in parts for x in part[3]["float"]])]
    write_tables(tabs, out / "chattering")
    n = sum(rec["status"] == "computed" for rec in records)
    say(f"== chattering: {n} laws computed, {len(records) - n} reused")
    for tab in tabs:
        say(tab.text() + "\n")
    return tabs, records


def run_report(cases: dict, out: Path, quick: bool = False, verify_horizon: float = 0.5,
               generated_dir: Path = Path("generated"), say: Callable[[str], None] = _quiet,
               progress=_plain, recompute: bool = False) -> dict:
    """Run ``cases`` (``{key: CaseStudy}``) and write the report into ``out``; returns the summary.

    ``say`` receives progress lines and tables as text, ``progress(iterable, desc)`` may wrap loops
    in a progress bar.  ``summary["passed"]`` is false when a verification failed.  The report is
    assembled from sections (the module's comment above): each is reused from the result cache when
    its content key is there, else computed in :func:`report_workers` processes (:func:`_run_tasks`)
    and stored; ``recompute`` computes every section (and stores it).  ``summary["cases"][key]
    ["sections"]`` lists each section with ``"computed"`` or ``"reused"``.  Each case's lines and
    tables are printed when the case is complete, in order.  A case's wall time is from its first
    task's start to its last task's end (its tasks overlap other cases' tasks).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    generated_dir = Path(generated_dir)
    return_large_blocks()
    summary = {"version": __version__, "cases": {}}
    md = [f"# smcgen report (smcgen {__version__})", ""]
    t_start = time.perf_counter()
    html_cases = []
    for key in cases:
        (out / key).mkdir(parents=True, exist_ok=True)
    _JOBS.clear()
    _JOBS.update({k: {"case": c, "out": out, "quick": quick, "verify_horizon": verify_horizon, "generated_dir": generated_dir,
                      "recompute": bool(recompute), "digest": sections.case_digest(c),
                      "law_modules": sorted({type(c.law(e.key)).__module__ for e in c.law_entries()})} for k, c in cases.items()})
    n_tasks = sum(len(c.scenarios()) + 3 for c in cases.values())
    done = {}
    try:
        for key, res in _run_tasks(cases, report_workers(n_tasks), progress):
            done[key] = res
            case = cases[key]
            say(f"== {key}: {case.title}")
            for line in res["lines"]:
                say(line)
            order = {f"run {sc}/{law}": i for i, (sc, law) in enumerate(res["order"])}
            order.update({f"law {e.key}": len(order) + i for i, e in enumerate(case.law_entries())})
            records = sorted(res["records"], key=lambda rec: (order.get(rec["section"], len(order)), rec["section"]))
            tables, pngs = [], []
            for i in range(len(CASE_SECTIONS)):
                if i in res["sections"]:
                    t, p, rec = res["sections"][i]
                    tables += t
                    pngs += p
                    records.append(rec)
            ver = [res["verification"][law] for law in dict.fromkeys(k for _, k in verify_pairs(case))]
            vt = Table(f"{key}_verification", f"Generated C vs Python reference (first {verify_horizon} s of each law's first scene)",
                       ["scene", "law", "samples", "max rel |dx|", "max rel |du|", "bit-identical", "passed"])
            for v in ver:
                vt.rows.append([v["scenario"], v["law"], v["samples"], v["max_rel_dx"], v["max_rel_du"], v["bit_identical"], v["passed"]])
            vt.notes.append("`smcgen verify all` (and the test suite) compares every law on every scene over the full horizon.")
            tables.append(vt)
            write_tables(tables, out / key)
            wall = res["end"] - res["start"]
            n_reused = sum(rec["status"] == "reused" for rec in records)
            say(f"   sections: {len(records) - n_reused} computed, {n_reused} reused")
            md += [f"## {case.title}", "", f"Paper: {case.paper}", "", f"Wall time: {wall:.1f} s", ""]
            for t in tables:
                md.append(t.markdown())
                say(t.text() + "\n")
            for p in pngs:
                md.append(f"![{p.stem}]({p.relative_to(out).as_posix()})")
            md.append("")
            md += [f"Sections: {len(records) - n_reused} computed, {n_reused} reused from the result cache "
                   "(keyed by content: docs/performance.md).", "", "| section | status | key | s |", "|---|---|---|---|"]
            md += [f"| {rec['section']} | {rec['status']} | `{rec['key']}` | {rec['s']:.2f} |" for rec in records]
            md.append("")
            summary["cases"][key] = {"tables": [t.as_dict() for t in tables], "plots": [str(p.relative_to(out)) for p in pngs],
                                     "wall_s": wall, "verification": ver, "sections": records}
            c = {"case": case, "tables": tables, "plots": pngs, "verification": ver, "wall_s": wall}
            c["html"] = case_section(c, generated_dir, laws_html=res["laws"]["html"])
            html_cases.append(c)
        # explicit vs implicit switching: one section per law, reused while nothing that law's rows read changed
        chatter, chatter_records = _chattering(cases, done, out, say, quick)
    finally:
        _JOBS.clear()
    md += chattering_markdown(chatter)
    if chatter_records:
        n = sum(rec["status"] == "computed" for rec in chatter_records)
        md += [f"Switching sections: {n} computed, {len(chatter_records) - n} reused.", "",
               "| section | status | key | s |", "|---|---|---|---|"]
        md += [f"| {rec['section']} | {rec['status']} | `{rec['key']}` | {rec['s']:.2f} |" for rec in chatter_records]
        md.append("")
    summary["chattering_sections"] = chatter_records
    summary["wall_s"] = time.perf_counter() - t_start
    diskcache.write_atomic(out / "report.md", ("\n".join(md) + "\n").encode())
    dump_json(summary, out / "summary.json")
    summary["chattering"] = [t.as_dict() for t in chatter]
    html = write_html_report(out / "report.html", html_cases, generated_dir=generated_dir, wall_s=summary["wall_s"],
                             extra=[("chattering", "Explicit vs implicit switching", chatter)] if chatter else ())
    summary["html"] = str(html)
    summary["passed"] = all(v["passed"] for c in summary["cases"].values() for v in c["verification"])
    return summary
