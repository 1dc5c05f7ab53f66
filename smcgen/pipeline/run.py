"""``smcgen run``: every scene of every case study, the tables beside the papers, plots, a
verification of the generated C, and the report (``report.md``, ``report.html``, CSV, PNG,
``summary.json``)."""
from __future__ import annotations

import cProfile
import ctypes
import multiprocessing as mp
import os
import tempfile
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Callable

from smcgen import __version__
from smcgen.core.params import SmcgenError
from smcgen.core.tables import Table, dump_json, write_tables

from .chattering import chattering_report
from .html_report import case_section, law_sections, write_html_report
from .runstore import RunStore
from .scenes import run_scenario
from .verify import verify_one, verify_pairs


def _quiet(text: str = "") -> None:
    return None


def _plain(iterable, desc: str = "", total=None):
    return iterable


# --- the report's tasks ------------------------------------------------------------------------
# A case study's report is split into tasks that run in worker processes: each scene (its runs are
# written into the case's RunStore folder), then the tables and plots from those runs; the extra
# studies, the verification of each law and the law sections of the HTML report run beside them.
# Every task returns (result, lines, start, end); the lines are printed per case study, in order.

_JOBS: dict = {}  # {case key: {"case", "out", "quick", "verify_horizon", "generated_dir"}} (set before the pool forks)


def _scene_task(key: str, index: int, folder: str):
    job = _JOBS[key]
    case = job["case"]
    sc = case.scenarios()[index]
    t0 = time.monotonic()
    spilled = {}
    lock = threading.Lock()

    def keep(k, r):
        s = RunStore.spill(Path(folder), r)
        with lock:
            spilled[k] = s

    run_scenario(case, sc, sink=keep)
    t1 = time.monotonic()
    return spilled, [f"   scene {sc.key:<24} {len(sc.laws)} laws  {t1 - t0:6.1f} s"], t0, t1


def _tables_task(key: str, folder: str, spilled: dict):
    job = _JOBS[key]
    case = job["case"]
    t0 = time.monotonic()
    runs = RunStore(Path(folder))
    order = [(sc.key, law) for sc in case.scenarios() for law in sc.laws]  # the order run_scenario returns them
    for k in sorted(spilled, key=lambda k: order.index(k) if k in order else len(order)):
        runs.adopt(k, spilled[k])
    tables = case.tables(runs)
    pngs = case.plots(runs, job["out"] / key)
    return (tables, pngs), [], t0, time.monotonic()


def _extra_task(key: str):
    job = _JOBS[key]
    t0 = time.monotonic()
    res = job["case"].extra(job["out"] / key, quick=job["quick"])
    return res, [], t0, time.monotonic()


def _verify_task(key: str, scene_index: int, law: str):
    job = _JOBS[key]
    case = job["case"]
    t0 = time.monotonic()
    res = verify_one(case, case.scenarios()[scene_index], law, horizon=job["verify_horizon"])
    return res, [], t0, time.monotonic()


def _analysis_task(key: str, index: int):
    job = _JOBS[key]
    t0 = time.monotonic()
    job["case"].analyses()[index]()  # cached on disk: the study that needs it reads the cache
    return None, [], t0, time.monotonic()


def _laws_task(key: str):
    job = _JOBS[key]
    t0 = time.monotonic()
    return law_sections(job["case"]), [], t0, time.monotonic()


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


class _Serial:
    """The executor of one worker: tasks run in this process when they are submitted."""

    def submit(self, fn, *args):
        fut = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - re-raised by result()
            fut.set_exception(exc)
        return fut

    def shutdown(self, wait=True, cancel_futures=False):
        return None


def _run_tasks(cases: dict, folders: dict, workers: int, progress):
    """Run every task of every case study; yields ``(case key, results)`` as each case completes,
    in the order of ``cases``.  Ready tasks are started by priority: a case's scenes and then its
    tables (the longest chain) first, in case order, then the extra studies, law sections and verifications."""
    keys = list(cases)
    rank = {k: i for i, k in enumerate(keys)}
    ready = []  # (priority, seq, case key, kind, task)
    seq = iter(range(1 << 30))
    pending_scenes = {}
    pending_analyses = {}  # the extra studies start when the case's analyses are cached
    spilled = {k: {} for k in keys}
    results = {k: {"verification": {}, "start": None, "end": None, "lines": [], "n_open": 0} for k in keys}
    for k, case in cases.items():
        scenes = case.scenarios()
        pending_scenes[k] = len(scenes)
        # (with the analysis cache off, the study computes its analyses itself)
        n_analyses = pending_analyses[k] = len(case.analyses()) if os.environ.get("SMCGEN_ANALYSIS_CACHE", "1") != "0" else 0
        for i in range(n_analyses):
            ready.append(((-1, rank[k]), next(seq), k, "analysis", (_analysis_task, (k, i))))
        for i in range(len(scenes)):
            ready.append(((0, rank[k]), next(seq), k, "scene", (_scene_task, (k, i, str(folders[k])))))
        if n_analyses == 0:
            ready.append(((2, rank[k]), next(seq), k, "extra", (_extra_task, (k,))))
        ready.append(((2, rank[k]), next(seq), k, "laws", (_laws_task, (k,))))
        seen = set()
        for i, sc in enumerate(scenes):
            if not sc.verify:
                continue
            for law in sc.laws:
                if law not in seen:
                    seen.add(law)
                    ready.append(((3, rank[k]), next(seq), k, ("verify", law), (_verify_task, (k, i, law))))
        results[k]["n_open"] = n_analyses + len(scenes) + 3 + len(seen)  # analyses, scenes, tables, extra, laws, verifications
        if not scenes:
            ready.append(((1, rank[k]), next(seq), k, "tables", (_tables_task, (k, str(folders[k]), {}))))
    total = sum(r["n_open"] for r in results.values())
    pool = _Serial() if workers == 1 else ProcessPoolExecutor(workers, mp_context=mp.get_context("fork"))
    running = {}
    done_cases = set()
    next_out = 0
    bar = None  # made after the workers are forked (a progress bar may start a thread)
    try:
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
                    spilled[k].update(res)
                    pending_scenes[k] -= 1
                    if pending_scenes[k] == 0:
                        ready.append(((1, rank[k]), next(seq), k, "tables", (_tables_task, (k, str(folders[k]), spilled[k]))))
                elif isinstance(kind, tuple):
                    r["verification"][kind[1]] = res
                elif kind == "analysis":
                    pending_analyses[k] -= 1
                    if pending_analyses[k] == 0:
                        ready.append(((2, rank[k]), next(seq), k, "extra", (_extra_task, (k,))))
                else:
                    r[kind] = res
                if r["n_open"] == 0:
                    done_cases.add(k)
            while next_out < len(keys) and keys[next_out] in done_cases:
                yield keys[next_out], results[keys[next_out]]
                next_out += 1
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def run_report(cases: dict, out: Path, quick: bool = False, verify_horizon: float = 0.5,
               generated_dir: Path = Path("generated"), say: Callable[[str], None] = _quiet,
               progress=_plain) -> dict:
    """Run ``cases`` (``{key: CaseStudy}``) and write the report into ``out``; returns the summary.

    ``say`` receives progress lines and tables as text, ``progress(iterable, desc)`` may wrap loops
    in a progress bar.  ``summary["passed"]`` is false when a verification failed.  The work runs in
    :func:`report_workers` processes (:func:`_run_tasks`); each case's lines and tables are printed
    when the case is complete, in order.  A case's wall time is from its first task's start to its
    last task's end (its tasks overlap other cases' tasks).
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
    _JOBS.update({k: {"case": c, "out": out, "quick": quick, "verify_horizon": verify_horizon,
                      "generated_dir": generated_dir} for k, c in cases.items()})
    with tempfile.TemporaryDirectory(prefix="smcgen-runs-") as tmp:
        folders = {k: Path(tmp) / k for k in cases}
        for f in folders.values():
            f.mkdir()
        n_tasks = sum(len(c.scenarios()) + 3 for c in cases.values())
        try:
            for key, res in _run_tasks(cases, folders, report_workers(n_tasks), progress):
                case = cases[key]
                say(f"== {key}: {case.title}")
                for line in res["lines"]:
                    say(line)
                tables, pngs = res["tables"]
                xt, xp = res["extra"]
                tables, pngs = tables + xt, pngs + xp
                ver = [res["verification"][law] for law in dict.fromkeys(k for _, k in verify_pairs(case))]
                vt = Table(f"{key}_verification", f"Generated C vs Python reference (first {verify_horizon} s of each law's first scene)",
                           ["scene", "law", "samples", "max rel |dx|", "max rel |du|", "bit-identical", "passed"])
                for v in ver:
                    vt.rows.append([v["scenario"], v["law"], v["samples"], v["max_rel_dx"], v["max_rel_du"], v["bit_identical"], v["passed"]])
                vt.notes.append("`smcgen verify all` (and the test suite) compares every law on every scene over the full horizon.")
                tables.append(vt)
                write_tables(tables, out / key)
                wall = res["end"] - res["start"]
                md += [f"## {case.title}", "", f"Paper: {case.paper}", "", f"Wall time: {wall:.1f} s", ""]
                for t in tables:
                    md.append(t.markdown())
                    say(t.text() + "\n")
                for p in pngs:
                    md.append(f"![{p.stem}]({p.relative_to(out).as_posix()})")
                md.append("")
                summary["cases"][key] = {"tables": [t.as_dict() for t in tables], "plots": [str(p.relative_to(out)) for p in pngs],
                                         "wall_s": wall, "verification": ver}
                c = {"case": case, "tables": tables, "plots": pngs, "verification": ver, "wall_s": wall}
                c["html"] = case_section(c, generated_dir, laws_html=res["laws"])
                html_cases.append(c)
        finally:
            _JOBS.clear()
    md += chattering_report(cases, out, say=say, factors=(1,) if quick else (1, 5, 10))  # explicit vs implicit switching
    summary["wall_s"] = time.perf_counter() - t_start
    (out / "report.md").write_text("\n".join(md) + "\n")
    dump_json(summary, out / "summary.json")
    html = write_html_report(out / "report.html", html_cases, generated_dir=generated_dir, wall_s=summary["wall_s"])
    summary["html"] = str(html)
    summary["passed"] = all(v["passed"] for c in summary["cases"].values() for v in c["verification"])
    return summary
