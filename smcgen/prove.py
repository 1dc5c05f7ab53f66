"""``smcgen prove``: absence of runtime errors in a law's generated step, by Frama-C's EVA.

For each law and precision the law's C exactly as ``smcgen generate`` writes it (default
parameters) is analysed together with a generated analysis driver
(:func:`smcgen.cbuild.firmware.prove_source`, template ``prove.c.jinja``): the driver calls
``<law>_params_default`` and ``<law>_init``, then ``<law>_step`` with every input anywhere in its
accepted range, two steps one by one and then a loop of any number of steps that EVA widens until
the state is stable.  EVA (abstract interpretation: sound over-approximation, not a test run)
reports every operation it cannot prove free of a runtime error as an *alarm*.  A law the
case study's table gives ``settings`` (:func:`law_settings`) is analysed with its own EVA options
and, with ``partition``, with EVA partitioning annotations added to its copy of the C
(:func:`partition_annotations`, comments only).  The alarms are counted
by kind (:data:`KINDS`): division by zero, non-finite float result (overflow to infinity, NaN),
float-to-int or integer overflow, invalid argument of a libm function (Frama-C's own
specifications and builtins of pow, sqrt, log, ...), out-of-bounds index or access,
uninitialised read, other.

Every alarm that remains must be listed, with the reason it cannot occur (or why it is harmless),
in the case study's committed table ``prove_alarms.json`` (beside its ``study.py``); an alarm that is
not listed, and a listed alarm that is no longer raised, fail the check (exit 1).  An analysis in
which no OK step is reachable fails too (it would prove nothing).  A law the table lists under
``not_analysed`` (with the reason) is skipped by ``smcgen prove all``, which names it.

Exit codes: 0 every alarm is explained, 1 an alarm is not (or a table entry is stale, or an
analysis failed), 2 usage error, 4 Frama-C is missing (Debian package ``frama-c-base``).
"""
from __future__ import annotations

import csv
import inspect
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

from .cbuild.firmware import PROVE_STEPS, prove_source
from .codegen.spec import law_prefix
from .core.params import SmcgenError
from .core.tables import dump_json
from .pipeline.generate import generated_laws, law_files, law_of
from .pipeline.registry import find_law, is_bundled

__all__ = ["DEFAULT_TIMEOUT", "EVA_OPTIONS", "KINDS", "LIBM", "CONTRACT_CLAUSES", "ToolMissing", "check_frama_c",
           "PARTITION_KINDS", "law_settings", "eva_options", "partition_annotations", "eva_command", "kind_of", "analyse", "analyse_files", "table_path", "load_table", "not_analysed",
           "explain", "prove", "cmd_prove", "add_command"]

FRAMA_C = "frama-c"
DEBIAN_PACKAGE = "frama-c-base"
TABLE_NAME = "prove_alarms.json"
PRECISIONS = ("double", "float")
DEFAULT_TIMEOUT = 900.0  # seconds per analysis

# EVA settings: precision level 1 (loops of up to 16 iterations unrolled, slevel 10), no subdivision
# of non-linear expressions (the largest law's straight-line step of ~2800 statements stays within a
# minute), and the init function analysed state by state (its loops over the state arrays, so every
# element is known initialised); -eva-precision 1 keeps the whole suite of laws within a few minutes.
EVA_OPTIONS = ("-eva", "-eva-precision", "1", "-eva-subdivide-non-linear", "0", "-eva-no-show-progress")


# Frama-C's alarm names (the "property kind" column of -report-csv) by the kinds reported here
KINDS = {
    "division_by_zero": "division by zero",
    "is_nan_or_infinite": "non-finite float (overflow to infinity, NaN)",
    "is_nan": "non-finite float (overflow to infinity, NaN)",
    "float_to_int": "float-to-int or integer overflow",
    "overflow": "float-to-int or integer overflow",
    "shift": "float-to-int or integer overflow",
    "precondition": "invalid argument of a libm function",
    "index_bound": "out-of-bounds index or access",
    "mem_access": "out-of-bounds index or access",
    "pointer_value": "out-of-bounds index or access",
    "initialization": "uninitialised read",
}
# libm functions whose preconditions are argument checks (Frama-C's math.h)
LIBM = frozenset(f + suffix for f in ("acos", "asin", "atan", "atan2", "cos", "sin", "tan", "cosh", "sinh", "tanh", "exp",
                                      "exp2", "expm1", "log", "log10", "log1p", "log2", "pow", "sqrt", "cbrt", "fabs",
                                      "fmod", "fmin", "fmax", "hypot", "floor", "ceil", "round", "trunc")
                 for suffix in ("", "f", "l"))
# clauses of function contracts in the report (what a called function's specification promises)
CONTRACT_CLAUSES = ("assigns clause", "from clause", "postcondition", "exits clause", "terminates clause",
                    "complete behaviors", "disjoint behaviors", "allocates clause")
KIND_ORDER = ("division by zero", "non-finite float (overflow to infinity, NaN)", "float-to-int or integer overflow",
              "invalid argument of a libm function", "out-of-bounds index or access", "uninitialised read", "other")


class ToolMissing(SmcgenError):
    """Frama-C is not installed (exit code 4)."""

    exit_code = 4


def check_frama_c() -> str:
    """The path of ``frama-c``; raises :class:`ToolMissing` naming the Debian package when it is missing."""
    path = shutil.which(FRAMA_C)
    if path is None:
        raise ToolMissing(f"Frama-C is not installed ({FRAMA_C} is not on PATH); install the Debian package "
                          f"{DEBIAN_PACKAGE} (apt-get install {DEBIAN_PACKAGE})")
    return path


_PROJ = re.compile(r"^\s*/\* proj_\S+?[:\s].*\*/$")
_HI = re.compile(r"^\s*const int (\w+) = \((.+) < (\w+)\);$")
_LO = re.compile(r"^\s*const int (\w+) = \((\w+) < (.+)\);$")
_EITHER = re.compile(r"^\s*const int (\w+) = \((\w+) \|\| (\w+)\);$")
_SUM = re.compile(r"^\s*const (?:float|double) \w+ = \w+ \+ \w+;$")
_FLAG = re.compile(r"^(\s*)const int (\w+) = \(([^()<>=]+|\([^()<>=]+\)) (<|<=) ([^()<>=]+|\([^()<>=]+\))\);$")
_SQUARE = re.compile(r"^(\s*)const (float|double) \w+ = (\w+) \* \3;$")
GATE_WINDOW = 8  # lines: a flag's uses as a real factor this close to each other form one partitioned span


PARTITION_KINDS = ("projection", "gate", "square")  # the spans partition_annotations splits: a flag-selected clamp, a flag-gated factor, a square


def partition_annotations(c_text: str, kinds: tuple[str, ...] = PARTITION_KINDS) -> tuple[str, dict[str, int]]:
    """A law's generated C with EVA partitioning annotations (``split`` / ``merge``) added; the counts.

    The annotations are ACSL comments: the compiled C is unchanged, and EVA's result stays a sound
    over-approximation wherever they are placed (they only decide which abstract states EVA keeps
    apart before joining them).  Three spans of the step are split, each by the test that decides
    it, so the values in each part are reduced by that test:

    * a projection clamp (the comment ``proj_<slot>`` of the generator, the comparisons
      ``hi < q`` and ``q < lo`` before it, the select ``(proj ? clamp : 0) + (!proj ? q : 0)`` after it):
      split on ``lo <= q`` and ``q <= hi`` from the comparisons to the sum, so the unprojected
      update is seen inside ``[lo, hi]``;
    * a comparison flag used as a real factor (``((double)f) * x``, a membership that does not
      fire): split on the comparison from the flag to its last use of the same span (uses at most
      :data:`GATE_WINDOW` lines apart);
    * a square ``x * x``: split on ``0 <= x`` around it, so the square is seen non-negative.

    Parameters
    ----------
    c_text : str
        The law's ``.c`` as generated.
    kinds : tuple of str, optional
        Which of the spans above to split (default all of :data:`PARTITION_KINDS`).

    Returns
    -------
    (str, dict)
        The annotated text and ``{"projection": n, "gate": n, "square": n}`` (spans split).
    """
    bad = set(kinds) - set(PARTITION_KINDS)
    if bad:
        raise SmcgenError(f"partition kinds {sorted(bad)} violate kinds in {PARTITION_KINDS}")
    lines = c_text.split("\n")
    spans: list[tuple[int, int, str, tuple[str, ...]]] = []  # (first line, line after the last, indent, tests)
    counts = {"projection": 0, "gate": 0, "square": 0}
    for i, ln in enumerate(lines):
        if _PROJ.match(ln) and i >= 2:
            hi, lo, either = _HI.match(lines[i - 2]), _LO.match(lines[i - 1]), _EITHER.match(lines[i + 1])
            if not (hi and lo and either and hi.group(3) == lo.group(2) and either.group(2, 3) == (hi.group(1), lo.group(1))):
                raise SmcgenError(f"line {i + 1} of the generated C: projection {ln.strip()!r} is not preceded by its "
                                  f"comparisons hi < q, q < lo and followed by proj = (a || b)")
            end = next((j for j in range(i + 2, min(i + 8, len(lines))) if _SUM.match(lines[j])), None)
            if end is None:
                raise SmcgenError(f"line {i + 1} of the generated C: projection {ln.strip()!r} has no select sum after it")
            q = hi.group(3)
            ind = re.match(r"\s*", ln).group(0)
            if "projection" in kinds:
                spans.append((i - 2, end + 1, ind, (f"{lo.group(3)} <= {q}", f"{q} <= {hi.group(2)}")))
                counts["projection"] += 1
            continue
        m = _FLAG.match(ln)
        if m:
            use = re.compile(r"\(\((?:float|double)\)" + m.group(2) + r"\)")
            last, k = None, i + 1
            while k < len(lines) and k - (last if last is not None else i) <= GATE_WINDOW:
                if use.search(lines[k]):
                    last = k
                k += 1
            if last is not None and "gate" in kinds:
                spans.append((i, last + 1, m.group(1), (f"{m.group(3)} {m.group(4)} {m.group(5)}",)))
                counts["gate"] += 1
            continue
        m = _SQUARE.match(ln)
        if m and "square" in kinds:
            zero = "0.0f" if m.group(2) == "float" else "0.0"
            spans.append((i, i + 1, m.group(1), (f"{zero} <= {m.group(3)}",)))
            counts["square"] += 1
    # each annotation on a null statement of its own (ACSL cannot annotate a declaration initialised by a
    # call); at one line, the merges of the span ending there come before the splits of the one starting
    before: dict[int, list[str]] = {}
    for first, after, ind, tests in spans:
        before.setdefault(after, []).extend(f"{ind}/*@ merge {t}; */ ;" for t in tests)
    for first, after, ind, tests in spans:
        before.setdefault(first, []).extend(f"{ind}/*@ split {t}; */ ;" for t in tests)
    out = []
    for i, ln in enumerate(lines):
        out.extend(before.get(i, ()))
        out.append(ln)
    return "\n".join(out), counts


def eva_options(key: str) -> tuple[str, ...]:
    """The EVA options of law ``key``: :data:`EVA_OPTIONS`, its precision level replaced by the
    law's own ``eva_options`` where its case study's table gives them (:func:`law_settings`).

    Parameters
    ----------
    key : str
        Law name.
    """
    return _with_own_options(_settings_of(key))


def _with_own_options(settings: dict) -> tuple[str, ...]:
    own = settings.get("eva_options")
    if not own:
        return EVA_OPTIONS
    i = EVA_OPTIONS.index("-eva-precision")
    return (*EVA_OPTIONS[:i], *EVA_OPTIONS[i + 2:], *own)


def _settings_of(key: str) -> dict:
    case, _ = find_law(key)
    return law_settings(case).get(key, {})


def eva_command(c_files: list[Path], init_function: str, init_states: int, report: Path,
                options: tuple[str, ...] = EVA_OPTIONS) -> list[str]:
    """The ``frama-c`` command line analysing ``c_files`` from ``main`` and writing the property report.

    Parameters
    ----------
    c_files : list of Path
        Absolute paths of the C files (Frama-C resolves relative names against ``$PWD``).
    init_function : str
        The law's ``<prefix>_init``, analysed with ``init_states`` separate states.
    init_states : int
        At least the iterations of its loops (every state array element initialised, strong updates).
    report : Path
        Where ``-report-csv`` writes the properties not proved valid.
    options : tuple of str, optional
        EVA's options (:func:`eva_options`).
    """
    return [FRAMA_C, *options, f"-eva-slevel-function={init_function}:{init_states}", *map(str, c_files),
            "-main", "main", "-then", "-report-csv", str(report), "-report-no-proven"]


def kind_of(row: dict) -> str:
    """The reported kind of one row of Frama-C's property report (:data:`KINDS`, else ``"other"``).

    A precondition of a called function (``"precondition of expf"``) is an invalid argument of a
    libm function when the function is one (``math.h``), else ``"other"``.
    """
    k = row["property kind"]
    m = re.fullmatch(r"precondition of (\w+)", k)
    if m:
        return KINDS["precondition"] if m.group(1) in LIBM else "other"
    return KINDS.get(k, "other")


def analyse(key: str, precision: str = "double", timeout: float = DEFAULT_TIMEOUT, keep: str | Path | None = None) -> dict:
    """Run EVA on law ``key``'s generated step in ``precision``; the alarms and figures of the run.

    Parameters
    ----------
    key : str
        Law name (``smcgen list``).
    precision : {"double", "float"}
        Which build of the law.
    timeout : float
        Seconds before the analysis is abandoned (reported as an error).
    keep : str or Path, optional
        Folder where the analysed files and Frama-C's log are kept (default: a temporary folder).

    Returns
    -------
    dict
        ``law``, ``precision``, ``alarms`` (list of ``{kind, alarm, function, file, line, property}``),
        ``counts`` (by kind), ``ok_reachable``, ``statements`` (reached, total), ``seconds`` (wall), ``cpu_s`` (Frama-C's CPU time), ``error``, ``eva_options``.
    """
    law = law_of(key)
    files = prove_source(law, dict(law_files(key, precision)), precision)
    settings = _settings_of(key)
    if settings.get("partition"):
        name = f"{law_prefix(law, precision)}.c"
        files[name], _ = partition_annotations(files[name])
    init_states = 2 * sum(s.size for s in law.slots) + len(law.outputs) + 16
    out = analyse_files(files, f"{law_prefix(law, precision)}_init", init_states, timeout, Path(keep) / precision / key if keep else None,
                        options=_with_own_options(settings))
    return {"law": key, "precision": precision, **out}


def analyse_files(files: dict[str, str], init_function: str, init_states: int, timeout: float = DEFAULT_TIMEOUT,
                  keep: str | Path | None = None, options: tuple[str, ...] = EVA_OPTIONS) -> dict:
    """Run EVA on ``files`` (a law's C and its analysis driver ``prove.c``, :func:`analyse`).

    Parameters
    ----------
    files : dict
        ``{file name: text}``; the ``.c`` files are analysed together from ``main``.
    init_function : str
        The law's ``<prefix>_init`` (analysed state by state).
    init_states : int
        States of that analysis (at least the iterations of its loops).
    timeout : float
        Seconds before the analysis is abandoned.
    keep : str or Path, optional
        Folder to write the files and the log to (default: a temporary folder).
    options : tuple of str, optional
        EVA's options (:func:`eva_options`).

    Returns
    -------
    dict
        As :func:`analyse`, without ``law`` and ``precision``.
    """
    out = {"alarms": [], "counts": {}, "ok_reachable": False, "statements": None, "seconds": 0.0, "cpu_s": 0.0,
           "error": None, "steps": PROVE_STEPS, "eva_options": list(options)}
    with tempfile.TemporaryDirectory(prefix="smcgen-prove-") as tmp:
        d = Path(keep) if keep is not None else Path(tmp)
        d.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            (d / name).write_text(text)
        d = d.resolve()
        report = d / "report.csv"
        cmd = eva_command(sorted(d / n for n in files if n.endswith(".c")), init_function, init_states, report, options)
        t0 = time.perf_counter()
        code, cpu = _run(cmd, d, d / "frama-c.log", timeout)
        out["seconds"] = time.perf_counter() - t0
        out["cpu_s"] = cpu
        log = (d / "frama-c.log").read_text(errors="replace")
        if code is None:
            out["error"] = f"the analysis did not finish within {timeout:g} s"
            return out
        if code != 0 or not report.is_file():
            last = [ln for ln in log.splitlines() if ln.strip()][-3:]
            out["error"] = f"frama-c exited with {code}: " + " / ".join(s.strip() for s in last)
            return out
        out["ok_reachable"] = re.search(r"Frama_C_show_each_loop_ok", log) is not None
        m = re.search(r"(\d+) statements reached \(out of (\d+)\)", log)
        out["statements"] = [int(m.group(1)), int(m.group(2))] if m else None
        with report.open(newline="") as fh:
            for row in csv.DictReader(fh, delimiter="\t"):
                if row["status"] in ("Valid", "Valid under hyp.", "Considered valid"):
                    continue
                if row["property kind"] in CONTRACT_CLAUSES:
                    continue  # clauses of the library's and the driver's contracts, not alarms of the analysed code
                out["alarms"].append({"kind": kind_of(row), "alarm": row["property kind"], "function": row["function"],
                                      "file": row["file"], "line": int(row["line"] or 0), "property": row["property"],
                                      "status": row["status"]})
    out["alarms"].sort(key=lambda a: (KIND_ORDER.index(a["kind"]), a["file"], a["line"], a["property"]))
    for a in out["alarms"]:
        out["counts"][a["kind"]] = out["counts"].get(a["kind"], 0) + 1
    return out


def _run(cmd: list[str], cwd: Path, log: Path, timeout: float) -> tuple[int | None, float]:
    """Run ``cmd`` with its output in ``log``; ``(exit code or None on timeout, CPU seconds of the process)``."""
    t_end = time.perf_counter() + timeout
    with log.open("w") as fh:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, env={**os.environ, "PWD": str(cwd)})
        while True:
            pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait again
                return proc.returncode, ru.ru_utime + ru.ru_stime
            if time.perf_counter() > t_end:
                proc.kill()
                _, _, ru = os.wait4(proc.pid, 0)
                proc.returncode = -9
                return None, ru.ru_utime + ru.ru_stime
            time.sleep(0.05)


def table_path(case) -> Path | None:
    """The committed table of explained alarms of a bundled case study (beside its module), else None."""
    if not is_bundled(case):
        return None
    return Path(inspect.getfile(type(case))).resolve().parent / TABLE_NAME


def load_table(case) -> list[dict]:
    """The entries ``{law, precision, kind, property, reason}`` of a case study's table (empty without one).

    Parameters
    ----------
    case : CaseStudy
        The case study.
    """
    with _table_doc(case, "explained alarms") as (path, doc):
        if doc is None:
            return []
        entries = list(doc["alarms"])
        for e in entries:
            missing = [k for k in ("law", "precision", "kind", "property", "reason") if not str(e.get(k, "")).strip()]
            if missing:
                raise SmcgenError(f"{path}: entry {e!r} lacks {', '.join(missing)}")
        return entries


@contextmanager
def _table_doc(case, what: str):
    """``(path, parsed table)`` of a case study (``None`` without a table); a malformed table, found
    while reading it or its entries in the block, is a one-line error naming ``what`` it should hold."""
    path = table_path(case)
    if path is None or not path.is_file():
        yield path, None
        return
    try:
        yield path, json.loads(path.read_text())
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise SmcgenError(f"{path}: not a table of {what} ({type(exc).__name__}: {exc})") from None


def law_settings(case) -> dict[str, dict]:
    """``{law: {"partition": bool, "eva_options": tuple, "reason": str}}``: the laws a case study's table
    analyses with their own settings (``settings`` of ``prove_alarms.json``).

    ``partition`` adds EVA's partitioning annotations to the law's analysed copy of the C
    (:func:`partition_annotations`); ``eva_options`` replace the precision level of
    :data:`EVA_OPTIONS` (:func:`eva_options`); ``reason`` says why the law needs them.

    Parameters
    ----------
    case : CaseStudy
        The case study.
    """
    with _table_doc(case, "settings") as (path, doc):
        out = {}
        for e in (doc or {}).get("settings", []):
            if not str(e.get("reason", "")).strip():
                raise SmcgenError(f"{path}: settings entry {e!r} lacks reason")
            opts = tuple(str(o) for o in e.get("eva_options", ()))
            if "-eva" in opts or any(not o.startswith("-") and (j == 0 or not opts[j - 1].startswith("-"))
                                     for j, o in enumerate(opts)):
                raise SmcgenError(f"{path}: settings of {e['law']}: eva_options {list(opts)} must be EVA options with their values")
            out[str(e["law"])] = {"partition": bool(e.get("partition", False)), "eva_options": opts, "reason": str(e["reason"])}
        return out


def not_analysed(case) -> dict[str, str]:
    """``{law: reason}`` of the laws a case study's table lists as not analysed by ``smcgen prove all``.

    ``smcgen prove all`` skips them and says so (``smcgen prove LAW`` still analyses one); the
    reason says why the analysis is not part of the check (e.g. its run time or its alarms).

    Parameters
    ----------
    case : CaseStudy
        The case study.
    """
    with _table_doc(case, "explained alarms") as (_, doc):
        return {str(e["law"]): str(e["reason"]) for e in (doc or {}).get("not_analysed", [])}


def _key(law: str, precision: str, kind: str, prop: str) -> tuple:
    return law, precision, kind, " ".join(prop.split())


def explain(results: list[dict], entries: list[dict]) -> tuple[list[dict], list[dict]]:
    """Attach each alarm's reason from the table; ``(unexplained alarms, stale table entries)``.

    A table entry matches every alarm of its law, precision and kind with the same property text
    (whitespace-insensitive); an entry matching no alarm of an analysed law and precision is stale.

    Parameters
    ----------
    results : list of dict
        :func:`analyse` results.
    entries : list of dict
        Table entries (:func:`load_table`).
    """
    reasons = {_key(e["law"], e["precision"], e["kind"], e["property"]): e["reason"] for e in entries}
    used, unexplained = set(), []
    for r in results:
        for a in r["alarms"]:
            k = _key(r["law"], r["precision"], a["kind"], a["property"])
            a["reason"] = reasons.get(k)
            if a["reason"] is None:
                unexplained.append({"law": r["law"], "precision": r["precision"], **a})
            else:
                used.add(k)
    analysed = {(r["law"], r["precision"]) for r in results if r["error"] is None}
    stale = [e for e in entries if (e["law"], e["precision"]) in analysed
             and _key(e["law"], e["precision"], e["kind"], e["property"]) not in used]
    return unexplained, stale


def prove(keys: list[str], precisions: tuple[str, ...] = PRECISIONS, jobs: int = 2, timeout: float = DEFAULT_TIMEOUT,
          keep: str | Path | None = None, on_result=None) -> dict:
    """Analyse every law of ``keys`` in every precision and check the alarms against the tables.

    Parameters
    ----------
    keys : list of str
        Law names.
    precisions : tuple of str
        ``"double"`` and/or ``"float"``.
    jobs : int
        Analyses run at the same time.
    timeout : float
        Seconds per analysis.
    keep : str or Path, optional
        Keep the analysed files and logs under ``keep/<precision>/<law>/``.
    on_result : callable, optional
        Called with each result, in the order of ``keys`` and ``precisions``.

    Returns
    -------
    dict
        ``results`` (per law and precision, :func:`analyse` with each alarm's ``reason``),
        ``unexplained``, ``stale``, ``passed``, ``wall_s``.
    """
    if isinstance(jobs, bool) or int(jobs) != jobs or jobs < 1:
        raise SmcgenError(f"--jobs {jobs!r} violates jobs >= 1 (an integer)")
    if not (timeout > 0 and timeout < float("inf")):
        raise SmcgenError(f"--timeout {timeout!r} violates 0 < timeout < inf (seconds)")
    check_frama_c()
    cases = {}
    for k in keys:
        case, _ = find_law(k)
        cases[case.key] = case
    t0 = time.perf_counter()
    tasks = [(k, p) for k in keys for p in precisions]
    with ThreadPoolExecutor(max_workers=int(jobs)) as pool:
        futures = [pool.submit(analyse, k, p, timeout, keep) for k, p in tasks]
        results = []
        for f in futures:
            results.append(f.result())
            if on_result is not None:
                on_result(results[-1])
    entries = [e for c in cases.values() for e in load_table(c) if e["law"] in keys and e["precision"] in precisions]
    unexplained, stale = explain(results, entries)
    bad = [r for r in results if r["error"] is not None or not r["ok_reachable"]]
    return {"results": results, "unexplained": unexplained, "stale": stale,
            "passed": not unexplained and not stale and not bad, "wall_s": time.perf_counter() - t0,
            "eva_options": list(EVA_OPTIONS), "tables": sorted(str(table_path(c)) for c in cases.values())}


def _line(r: dict) -> str:
    if r["error"] is not None:
        return f"ERROR {r['law']:<40} {r['precision']:<6} {r['error']}"
    n = len(r["alarms"])
    explained = sum(a.get("reason") is not None for a in r["alarms"]) if "reason" in (r["alarms"][0] if n else {}) else None
    counts = ", ".join(f"{r['counts'][k]} {k}" for k in KIND_ORDER if k in r["counts"]) or "none"
    st = r["statements"]
    cov = f"{st[0]}/{st[1]} statements" if st else "coverage unknown"
    tail = "" if explained is None else f" ({explained} explained)"
    return (f"{r['law']:<40} {r['precision']:<6} {n:>3} alarms{tail}: {counts}; {cov}; "
            f"OK step {'reachable' if r['ok_reachable'] else 'NOT reachable'}; {r['seconds']:.1f} s ({r['cpu_s']:.1f} s CPU)")


def cmd_prove(args) -> int:
    """``smcgen prove``: Frama-C EVA on one law or all; exit 0 when every alarm is explained, 1 otherwise."""
    skipped = {}
    if args.law == "all":
        laws = generated_laws()
        for case in {c.key: c for c, _ in laws}.values():
            skipped.update(not_analysed(case))
        keys = [e.key for _, e in laws if e.key not in skipped]
    else:
        find_law(args.law)
        keys = [args.law]
    precisions = PRECISIONS if args.precision is None else (args.precision,)
    quiet = args.quiet or args.json
    res = prove(keys, precisions, args.jobs, args.timeout, args.keep,
                on_result=None if quiet else (lambda r: print(_line(r), flush=True)))
    res["not_analysed"] = skipped
    if args.json:
        print(dump_json(res))
        return 0 if res["passed"] else 1
    for k, why in skipped.items():
        print(f"NOT ANALYSED {k}: {why}")
    for a in res["unexplained"]:
        print(f"UNEXPLAINED {a['law']} {a['precision']} {a['file']}:{a['line']} {a['kind']}: {a['property']}")
    for e in res["stale"]:
        print(f"STALE (listed, no longer raised) {e['law']} {e['precision']} {e['kind']}: {e['property']}")
    for r in res["results"]:
        if r["error"] is None and not r["ok_reachable"]:
            print(f"VACUOUS {r['law']} {r['precision']}: no OK step is reachable in the analysis")
    n = sum(len(r["alarms"]) for r in res["results"])
    print(f"{'PASS' if res['passed'] else 'FAIL'}: {len(res['results'])} analyses, {n} alarms, "
          f"{len(res['unexplained'])} unexplained, {len(res['stale'])} stale table entries"
          + (f", {len(skipped)} laws not analysed (listed above)" if skipped else "") + f"; {res['wall_s']:.1f} s")
    return 0 if res["passed"] else 1


def add_command(add) -> None:
    """Register ``smcgen prove`` and its arguments with the command-line parser (``add`` makes a subparser)."""
    sp = add("prove", "Frama-C EVA on a law's generated step (or 'all') over the declared input ranges and the default "
                      "parameters: alarms by kind, each checked against the case study's table of explained alarms")
    sp.add_argument("law", help="law name or 'all'")
    sp.add_argument("--precision", choices=PRECISIONS, default=None, help="only this build (default: both)")
    sp.add_argument("--jobs", type=int, default=2, help="analyses run at the same time (default 2)")
    sp.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, help=f"seconds per analysis (default {DEFAULT_TIMEOUT:g})")
    sp.add_argument("--keep", metavar="DIR", help="keep the analysed C, the driver and Frama-C's log under DIR/<precision>/<law>/")
    sp.set_defaults(func=cmd_prove)
