"""The ``smcgen`` command line (``smcgen ...`` and ``python -m smcgen ...`` are the same).

Exit codes: 0 success; 1 a check or verification failed; 2 usage or input error (bad arguments,
unknown names, malformed model files); 3 a parameter breaks a condition; 4 no C compiler; 5 C
compilation failed; 70 internal error (a bug: ``SMCGEN_DEBUG=1`` shows the traceback); 130
interrupted.

``--model FILE`` (repeatable, before or after the command) loads a user's plant and laws from a
Python file (see :mod:`smcgen.user` and the README section "Adding your own plant"); its case study then appears beside the
bundled ones in every command.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .params import SmcgenError
from .report import Table, dump_json, fmt, write_tables
from .util import import_optional

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_PARAM, EXIT_INTERNAL = 0, 1, 2, 3, 70
EXIT_CODES = {
    0: "success",
    1: "a condition or a verification failed",
    2: "usage or input error (arguments, unknown names, model files)",
    3: "a parameter breaks a condition (refused)",
    4: "no C compiler",
    5: "C compilation failed",
    70: "internal error (SMCGEN_DEBUG=1 shows the traceback)",
    130: "interrupted",
}

# Modules that add sub-commands: each defines add_command(add), where add(name, help) returns an
# argparse sub-parser that already has --json and --quiet; the module sets func= on it.
PLUGIN_COMMANDS = ("smcgen.bench", "smcgen.sweep")


def _parse_sets(items):
    out = {}
    for it in items or []:
        if "=" not in it:
            raise SmcgenError(f"--set {it!r}: expected name=value")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise SmcgenError(f"--set {it!r}: value {v!r} is not a number") from None
    return out


def _say(args, text=""):
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm

                tqdm.write(text, file=sys.stdout)  # keeps a progress bar on stderr intact
                sys.stdout.flush()
                return
            except ImportError:  # pragma: no cover - tqdm is a dependency
                pass
        print(text, flush=True)


def _progress(args, iterable, desc: str, total: int | None = None):
    """A progress bar on stderr (tqdm) for long loops; off under --quiet/--json or without a terminal."""
    if getattr(args, "quiet", False) or getattr(args, "json", False) or not sys.stderr.isatty():
        return iterable
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return iterable
    return tqdm(iterable, desc=desc, total=total, leave=False, file=sys.stderr, dynamic_ncols=True)


# --- list ------------------------------------------------------------------------------------
def cmd_list(args) -> int:
    from .cases import all_cases

    data = []
    for key, case in all_cases().items():
        data.append({
            "case": key, "title": case.title,
            "plants": [p.name for p in case.plants()],
            "laws": [{"name": e.key, "label": e.label, "proposed": e.proposed} for e in case.law_entries()],
            "scenarios": [{"name": f"{key}:{s.key}", "title": s.title, "laws": s.laws} for s in case.scenarios()],
        })
    if args.json:
        print(dump_json(data))
        return EXIT_OK
    for c in data:
        print(f"{c['case']}: {c['title']}")
        print(f"  plants:    {', '.join(c['plants'])}")
        print("  laws:")
        for law in c["laws"]:
            print(f"    {law['name']:<40} {law['label']}{'  (proposed)' if law['proposed'] else ''}")
        print("  scenarios:")
        for s in c["scenarios"]:
            print(f"    {s['name']:<40} {s['title']}")
    return EXIT_OK


# --- inspect ---------------------------------------------------------------------------------
def inspect_law(name: str, sets: dict) -> dict:
    from .cases import find_law

    case, entry = find_law(name)
    law = entry.factory()
    pnames = set(law.params.names)
    anames = set(law.assumptions.names) if len(law.assumptions) else set()
    unknown = set(sets) - pnames - anames
    if unknown:
        from .util import did_you_mean

        k = sorted(unknown)[0]
        raise SmcgenError(f"{law.title}: --set {k}: unknown parameter or assumption{did_you_mean(k, pnames | anames)}")
    values = law.resolve({k: v for k, v in sets.items() if k in pnames})
    checks = law.conditions(values, {k: v for k, v in sets.items() if k in anames})
    from .mathview import items

    return {
        "law": law.name, "title": law.title, "case": case.key, "source": law.source, "Ts": law.Ts,
        "parameters": values,
        "assumptions": law.assumptions.resolve(law.title, {k: v for k, v in sets.items() if k in anames}) if anames else {},
        "structural_options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in law.options.items()},
        "state_size": law.nz, "operations": law.step_function.n_instructions(),
        "math": [m.as_dict() | {"pretty": m.text()} for m in items(law)],
        "conditions": [c.as_dict() for c in checks],
        "all_required_pass": all(c.passed for c in checks if c.required),
    }


def cmd_inspect(args) -> int:
    sets = _parse_sets(args.set)
    from .cases import all_cases

    cases = all_cases()
    plants = {p.name: p for c in cases.values() for p in c.plants()}
    laws = {e.key for c in cases.values() for e in c.law_entries()}
    if args.name not in plants and args.name not in laws:
        from .util import did_you_mean

        raise SmcgenError(f"unknown law or plant {args.name!r}{did_you_mean(args.name, sorted(laws | set(plants)))}; "
                          "'smcgen list' shows the names" + ("" if args.model_files else " (a plant of your own needs --model FILE)"))
    if args.name in plants:
        if sets:
            raise SmcgenError(f"--set applies to laws; {args.name!r} is a plant")
        try:
            from .decoupling import analyse_decoupling
        except ImportError:
            raise SmcgenError("plant inspection (decoupling analysis) is not available in this build") from None
        res = analyse_decoupling(plants[args.name])
        print(dump_json(res.as_dict()) if args.json else res.text())
        return EXIT_OK
    info = inspect_law(args.name, sets)
    if args.json:
        print(dump_json(info))
    else:
        print(f"{info['title']}  ({info['law']}, {info['source']}), Ts = {info['Ts']} s")
        print("parameters: " + ", ".join(f"{k} = {fmt(v)}" for k, v in info["parameters"].items()))
        if info["assumptions"]:
            print("assumptions: " + ", ".join(f"{k} = {fmt(v)}" for k, v in info["assumptions"].items()))
        print(f"state: {info['state_size']} reals; step: {info['operations']} CasADi instructions")
        if info["math"]:
            print("equations:")
        for m in info["math"]:
            print(f"  {m['name']}" + (f"  ({m['eq']})" if m["eq"] else ""))
            for line in m["pretty"].splitlines():
                print(f"      {line}")
        print("conditions:" if info["conditions"] else "conditions: none declared")
        for c in info["conditions"]:
            tag = "PASS" if c["passed"] else ("FAIL" if c["required"] else "NOTE")
            extra = ""
            if c["value"] is not None:
                extra = f"  value = {fmt(c['value'])}"
                if c["bound"] is not None:
                    extra += f", bound = {fmt(c['bound'])}, margin = {fmt(c['margin'])}"
            print(f"  [{tag}] {c['statement']}  ({c['eq']}){extra}")
            if c["detail"]:
                print(f"         {c['detail']}")
    return EXIT_OK if info["all_required_pass"] else EXIT_FAIL


# --- simulate --------------------------------------------------------------------------------
def _run_scenario(case, sc, laws=None, engine="c"):
    """Every law of the scene.  Compiled loops are built one by one, then run on all cores at once:
    the C loop releases the GIL (ctypes) and keeps no global state, so threads run it in parallel."""
    keys = list(laws or sc.laws)
    loops = {key: sc.closed_loop(case, key) for key in keys}
    if engine != "c":
        return {(sc.key, k): cl.run_reference() for k, cl in loops.items()}
    for cl in loops.values():
        cl.c_library  # generate and compile (cached by content hash) before the parallel part
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(len(keys), os.cpu_count() or 1)) as pool:
        results = dict(zip(keys, pool.map(lambda k: loops[k].run_c(), keys)))
    return {(sc.key, k): results[k] for k in keys}


def cmd_simulate(args) -> int:
    from .cases import find_scenario

    case, sc = find_scenario(args.scenario)
    laws = None
    if args.law:
        if args.law not in sc.laws:
            from .util import did_you_mean

            raise SmcgenError(f"scenario {sc.key}: law {args.law!r} is not part of it{did_you_mean(args.law, sc.laws)}; laws: {', '.join(sc.laws)}")
        laws = [args.law]
    runs = _run_scenario(case, sc, laws, args.engine)
    rows = []
    for (_, key), r in runs.items():
        err_name = next((n for n in r.output_names if n.startswith("e")), r.output_names[0])
        e = r[err_name]
        rows.append({"law": key, "engine": r.label, "samples": len(r.t), "wall_s": r.wall_time, "diverged": r.diverged(),
                     "error_signal": err_name, "mae": float(np.mean(np.abs(e))), "max_abs": float(np.max(np.abs(e)))})
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for (_, key), r in runs.items():
            cols = ["t"] + r.output_names + r.measurement_names
            data = np.column_stack([r.t, r.out, r.y])
            np.savetxt(out / f"{sc.key}_{key}.csv", data, delimiter=",", header=",".join(cols), comments="")
        case.plots(runs, out)
    if args.json:
        print(dump_json({"scenario": f"{case.key}:{sc.key}", "runs": rows}))
    else:
        t = Table("sim", f"{case.key}:{sc.key}  {sc.title}", ["law", "engine", "samples", "wall [s]", "MAE", "max|e|", "diverged"])
        for r in rows:
            t.rows.append([r["law"], r["engine"], r["samples"], r["wall_s"], r["mae"], r["max_abs"], r["diverged"]])
        print(t.text())
    return EXIT_OK


# --- generate --------------------------------------------------------------------------------
def _split_sets(law, sets: dict):
    pnames = set(law.params.names)
    anames = set(law.assumptions.names) if len(law.assumptions) else set()
    unknown = set(sets) - pnames - anames
    if unknown:
        from .util import did_you_mean

        k = sorted(unknown)[0]
        raise SmcgenError(f"{law.title}: --set {k}: unknown parameter or assumption{did_you_mean(k, pnames | anames)}; "
                          f"known: {', '.join(sorted(pnames | anames))}")
    return {k: v for k, v in sets.items() if k in pnames}, {k: v for k, v in sets.items() if k in anames}


def _failure_text(c) -> str:
    extra = ""
    if c.value is not None and c.bound is not None:
        extra = f": value {fmt(c.value)}, bound {fmt(c.bound)}, margin {fmt(c.margin)}"
    return f"{c.statement} ({c.eq}){extra}"


def generate_law(case, entry, out_dir: Path, precision: str = "double", allow_unverified: bool = False,
                 sets: dict | None = None) -> list[Path]:
    from .codegen.generate import law_sources, write_files
    from .params import ParameterError

    law = entry.factory()
    psets, asets = _split_sets(law, sets or {})
    values = law.resolve(psets)
    failed = [c for c in law.conditions(values, asets or None) if c.required and not c.passed]
    notes = []
    if failed:
        msg = "; ".join(_failure_text(c) for c in failed)
        if not allow_unverified:
            raise ParameterError(f"{law.title}: refusing to generate, a condition fails: {msg}; change the parameter "
                                 "(smcgen inspect shows every condition) or pass --allow-unverified")
        notes.append(f"UNVERIFIED: generated although conditions fail: {msg}")
    if psets:
        notes.append("Parameter defaults overridden: " + ", ".join(f"{k} = {v!r}" for k, v in sorted(psets.items())))
    gen = law_sources(law, precision, notes, defaults=psets or None)
    return write_files(gen.files, out_dir / case.key)


def cmd_generate(args) -> int:
    from .cases import all_cases, find_law

    targets = []
    if args.law == "all":
        for case in all_cases().values():
            targets += [(case, e) for e in case.law_entries() if e.generate]
    else:
        targets.append(find_law(args.law))
    sets = _parse_sets(args.set)
    if sets and args.law == "all":
        raise SmcgenError("--set needs one law, not 'all'")
    paths = []
    for case, entry in _progress(args, targets, "generate"):
        paths += generate_law(case, entry, Path(args.out), args.precision, args.allow_unverified or entry.allow_unverified, sets)
    if args.json:
        print(dump_json({"files": [str(p) for p in paths]}))
    else:
        _say(args, "\n".join(str(p) for p in paths))
    return EXIT_OK


# --- verify ----------------------------------------------------------------------------------
def verify_pairs(case, law_key=None, scenario=None):
    for sc in case.scenarios():
        if not sc.verify or (scenario and sc.key != scenario):
            continue
        for key in sc.laws:
            if law_key is None or key == law_key:
                yield sc, key


def verify_one(case, sc, key, horizon=None, tol=1e-9):
    from .simulate import compare

    cl = sc.closed_loop(case, key)
    if horizon is not None:
        N = min(cl.N, max(1, int(round(horizon / cl.law.Ts))))
        cl = type(cl)(cl.law, cl.plant, N, {k: v[:N] for k, v in cl.exo_dict.items()}, dist=cl.dist[:N], x0=cl.x0,
                      law_params=cl.values, n_sub=cl.n_sub)
    ref = cl.run_reference()
    c = cl.run_c()
    # A run that blows up (the paper's PID gains do) is compared up to the first non-finite sample of
    # the reference; from there on the generated C holds its last valid output (status 2) by design.
    finite = np.isfinite(ref.out).all(axis=1) & np.isfinite(ref.x[:-1]).all(axis=1)
    k_div = int(np.argmin(finite)) if not finite.all() else cl.N
    d = compare(ref, c, k_div)
    expected_status = (0,) if k_div == cl.N else (1, 2)  # after a blow-up: non-finite result or measurement
    d.update({"case": case.key, "scenario": sc.key, "law": key, "samples": cl.N, "compared_samples": k_div,
              "reference_diverged_at": None if k_div == cl.N else float(ref.t[k_div]),
              "ref_wall_s": ref.wall_time, "c_wall_s": c.wall_time, "c_status": c.status,
              "passed": bool(d["max_rel_dx"] <= tol and d["max_rel_du"] <= tol and c.status in expected_status and k_div > 0)})
    return d


def cmd_verify(args) -> int:
    from .cases import all_cases, find_law

    if args.law == "all":
        items = [(c, None) for c in all_cases().values()]
    else:
        case, entry = find_law(args.law)
        items = [(case, entry.key)]
    results = []
    pairs = [(case, sc, k) for case, key in items for sc, k in verify_pairs(case, key, args.scenario)]
    if args.horizon is not None and not (np.isfinite(args.horizon) and args.horizon > 0):
        raise SmcgenError(f"--horizon {args.horizon!r} violates horizon > 0 (seconds)")
    for case, sc, k in _progress(args, pairs, "verify"):
        r = verify_one(case, sc, k, args.horizon)
        results.append(r)
        _say(args, f"{'PASS' if r['passed'] else 'FAIL'}  {case.key}:{sc.key:<22} {k:<40} samples {r['samples']:>7}  "
                   f"max rel |dx| {r['max_rel_dx']:.2e}  |du| {r['max_rel_du']:.2e}  bit-identical {r['bit_identical']}")
    if not results:
        if args.scenario:
            from .util import did_you_mean

            known = sorted({sc.key for case, _ in items for sc in case.scenarios()})
            raise SmcgenError(f"nothing to verify for {args.law!r} in scenario {args.scenario!r}"
                              f"{did_you_mean(args.scenario, known)}; scenarios: {', '.join(known)}")
        raise SmcgenError(f"nothing to verify for {args.law!r}")
    if args.json:
        print(dump_json(results))
    return EXIT_OK if all(r["passed"] for r in results) else EXIT_FAIL


# --- run -------------------------------------------------------------------------------------
def cmd_run(args) -> int:
    from .cases import all_cases, get_case

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = all_cases() if not args.case else {args.case: get_case(args.case)}
    summary = {"version": __version__, "cases": {}}
    md = [f"# smcgen report (smcgen {__version__})", ""]
    t_start = time.perf_counter()
    html_cases = []
    for key, case in cases.items():
        t0 = time.perf_counter()
        cdir = out / key
        cdir.mkdir(parents=True, exist_ok=True)
        _say(args, f"== {key}: {case.title}")
        runs = {}
        for sc in _progress(args, case.scenarios(), f"{key} scenes"):
            ts = time.perf_counter()
            runs.update(_run_scenario(case, sc))
            _say(args, f"   scene {sc.key:<24} {len(sc.laws)} laws  {time.perf_counter() - ts:6.1f} s")
        tables = case.tables(runs)
        pngs = case.plots(runs, cdir)
        xt, xp = case.extra(cdir, quick=args.quick)
        tables += xt
        pngs += xp
        ver = []
        for sc, k in _progress(args, list(verify_pairs(case)), f"{key} verify"):
            if any(v["law"] == k for v in ver):
                continue
            ver.append(verify_one(case, sc, k, horizon=args.verify_horizon))
        vt = Table(f"{key}_verification", f"Generated C vs Python reference (first {args.verify_horizon} s of each law's first scene)",
                   ["scene", "law", "samples", "max rel |dx|", "max rel |du|", "bit-identical", "passed"])
        for v in ver:
            vt.rows.append([v["scenario"], v["law"], v["samples"], v["max_rel_dx"], v["max_rel_du"], v["bit_identical"], v["passed"]])
        vt.notes.append("`smcgen verify all` (and the test suite) compares every law on every scene over the full horizon.")
        tables.append(vt)
        write_tables(tables, cdir)
        wall = time.perf_counter() - t0
        md += [f"## {case.title}", "", f"Paper: {case.paper}", "", f"Wall time: {wall:.1f} s", ""]
        for t in tables:
            md.append(t.markdown())
            _say(args, t.text() + "\n")
        for p in pngs:
            md.append(f"![{p.stem}]({p.relative_to(out).as_posix()})")
        md.append("")
        summary["cases"][key] = {"tables": [t.as_dict() for t in tables], "plots": [str(p.relative_to(out)) for p in pngs],
                                 "wall_s": wall, "verification": ver}
        html_cases.append({"case": case, "tables": tables, "plots": pngs, "verification": ver, "wall_s": wall})
    summary["wall_s"] = time.perf_counter() - t_start
    (out / "report.md").write_text("\n".join(md) + "\n")
    dump_json(summary, out / "summary.json")
    from .html_report import write_html_report

    html = write_html_report(out / "report.html", html_cases, generated_dir=Path(args.generated), wall_s=summary["wall_s"])
    summary["html"] = str(html)
    if args.json:
        print(dump_json(summary))
    else:
        _say(args, f"report written to {out}/report.html and {out}/report.md ({summary['wall_s']:.1f} s)")
    ok = all(v["passed"] for c in summary["cases"].values() for v in c["verification"])
    return EXIT_OK if ok else EXIT_FAIL


# --- entry point -----------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors that say how to get help, and name suggestions."""

    def error(self, message):  # noqa: D401 - argparse API
        from .util import did_you_mean

        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = re.findall(r"'([^']*)'", m.group(2))
            head = message.split(":")[0]
            message = f"{head}: invalid choice {m.group(1)!r}{did_you_mean(m.group(1), choices)}; choose from {', '.join(choices)}"
        self.exit(EXIT_USAGE, f"smcgen: error: {message} (see '{self.prog} --help')\n")


MODEL_HELP = "load your own plant and laws from this Python file (repeatable; see the README section 'Adding your own plant')"


def build_parser() -> argparse.ArgumentParser:
    epilog = "exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items())
    p = _Parser(prog="smcgen", description="Design robust controllers symbolically, check them, ship them as C.",
                epilog=epilog, allow_abbrev=False)
    p.add_argument("--version", action="version", version=f"smcgen {__version__}")
    p.add_argument("--model", action="append", metavar="FILE", default=[], help=MODEL_HELP)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser,
                           help="one of the commands below; 'smcgen COMMAND --help' describes it")

    def add(name, help_):
        sp = sub.add_parser(name, help=help_, description=help_, epilog=epilog, allow_abbrev=False)
        sp.add_argument("--json", action="store_true", help="print machine-readable JSON")
        sp.add_argument("--quiet", action="store_true", help="print only results and errors")
        sp.add_argument("--model", action="append", metavar="FILE", dest="model_sub", default=argparse.SUPPRESS, help=MODEL_HELP)
        return sp

    add("list", "list case studies, plants, laws and scenarios").set_defaults(func=cmd_list)
    sp = add("inspect", "show a law's equations, parameters and stability conditions (status, margin), or a plant's decoupling analysis")
    sp.add_argument("name", help="law or plant name (see 'smcgen list')")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter or assumption and re-check (repeatable)")
    sp.set_defaults(func=cmd_inspect)
    sp = add("simulate", "run one scenario's closed loops")
    sp.add_argument("scenario", help="CASE:SCENARIO or a unique scenario name")
    sp.add_argument("--law", help="only this law")
    sp.add_argument("--engine", choices=("c", "reference"), default="c", help="generated C (default) or the Python reference")
    sp.add_argument("--out", help="write CSV trajectories and PNG plots to this folder")
    sp.set_defaults(func=cmd_simulate)
    sp = add("generate", "emit C sources for a law (or 'all') into OUT/<case>/; refused if a required condition fails")
    sp.add_argument("law", help="law name or 'all'")
    sp.add_argument("--out", default="generated", help="output folder (default: generated)")
    sp.add_argument("--precision", choices=("double", "float"), default="double", help="C real type")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="parameter default (or assumption) for the generated C, checked against the conditions (repeatable)")
    sp.add_argument("--allow-unverified", action="store_true", help="generate even if a required condition fails (marked in the header)")
    sp.set_defaults(func=cmd_generate)
    sp = add("verify", "compare the generated C closed loop with the Python reference, sample by sample")
    sp.add_argument("law", help="law name or 'all'")
    sp.add_argument("--scenario", help="only this scenario key")
    sp.add_argument("--horizon", type=float, help="only the first HORIZON seconds of each scene")
    sp.set_defaults(func=cmd_verify)
    sp = add("run", "run every case study: simulations, tables beside the papers, plots, verification; write an HTML report")
    sp.add_argument("--out", default="report", help="report folder (default: report)")
    sp.add_argument("--case", help="only this case study")
    sp.add_argument("--quick", action="store_true", help="shorter extra studies")
    sp.add_argument("--verify-horizon", type=float, default=0.5, help="seconds of each law verified in the report (default 0.5)")
    sp.add_argument("--generated", default="generated", help="folder of generated C whose <case>/resources.json the report shows (default: generated)")
    sp.set_defaults(func=cmd_run)
    for mod in PLUGIN_COMMANDS:
        m = import_optional(mod)
        if m is not None:
            m.add_command(add)
    return p


def _report_error(args, exc, code: int, text: str) -> int:
    lines = text.splitlines() or [""]
    print(f"smcgen: error: {lines[0]}", file=sys.stderr)
    if len(lines) > 1 and not getattr(args, "quiet", False):
        print("\n".join("  " + ln for ln in lines[1:]), file=sys.stderr)
    if getattr(args, "json", False):
        print(dump_json({"error": lines[0], "exit_code": code, "type": type(exc).__name__}))
    return code


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.model_files = list(args.model or []) + list(getattr(args, "model_sub", []) or [])
    try:
        from .cases import clear_user_modules, register_user_module

        clear_user_modules()
        seen = set()
        for path in args.model_files:
            key = os.path.realpath(path)
            if key not in seen:  # the same file given twice is loaded once
                seen.add(key)
                register_user_module(path)
        return int(args.func(args))
    except SmcgenError as exc:
        return _report_error(args, exc, getattr(exc, "exit_code", EXIT_USAGE), str(exc))
    except KeyboardInterrupt:
        print("smcgen: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("SMCGEN_DEBUG"):
            raise
        return _report_error(args, exc, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc} "
                             "(this is a bug in smcgen; SMCGEN_DEBUG=1 shows the traceback)")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
