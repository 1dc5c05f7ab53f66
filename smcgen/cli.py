"""The ``smcgen`` command line (``smcgen ...`` and ``python -m smcgen ...`` are the same).

Exit codes: 0 success; 1 a check or verification failed; 2 usage or input error (bad arguments,
unknown names, malformed model files); 3 a parameter breaks a condition; 4 no C compiler (for
``smcgen pil``: no cross compiler, newlib or QEMU; for ``smcgen prove``: no Frama-C); 5 C compilation failed; 70 internal error (a
bug: ``SMCGEN_DEBUG=1`` shows the traceback); 130 interrupted.

``--model FILE`` (repeatable, before or after the command) loads a user's plant and laws from a
Python file (see :mod:`smcgen.pipeline.user` and docs/own-plant.md); its case study then appears beside the
bundled ones in every command.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

import numpy as np

from smcgen import __version__
from smcgen.core.decoupling import analyse_decoupling
from smcgen.core.params import SmcgenError
from smcgen.core.tables import Table, dump_json, fmt
from smcgen.core.util import did_you_mean, import_optional
from smcgen.pipeline.generate import generate_law
from smcgen.pipeline.inspect import applies_text, inspect_law, origin_text
from smcgen.pipeline.params import add_arguments as add_param_arguments
from smcgen.pipeline.params import command_law, law_overrides, parse_sets
from smcgen.pipeline.registry import (all_cases, clear_user_modules, command_cases, find_law, find_scenario, get_case,
                                      register_user_module)
from smcgen.pipeline.run import run_report
from smcgen.pipeline.scenes import ENGINES, error_metrics, run_scenario
from smcgen.pipeline.verify import verify_one, verify_pairs

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_PARAM, EXIT_INTERNAL = 0, 1, 2, 3, 70
EXIT_CODES = {
    0: "success",
    1: "a condition or a verification failed",
    2: "usage or input error (arguments, unknown names, model files)",
    3: "a parameter breaks a condition (refused)",
    4: "no C compiler (pil: no cross compiler, newlib or QEMU; prove: no Frama-C)",
    5: "C compilation failed",
    70: "internal error (SMCGEN_DEBUG=1 shows the traceback)",
    130: "interrupted",
}

# Modules that add sub-commands: each defines add_command(add), where add(name, help) returns an
# argparse sub-parser that already has --json and --quiet; the module sets func= on it.
PLUGIN_COMMANDS = ("smcgen.bench", "smcgen.sweep", "smcgen.pil", "smcgen.tune", "smcgen.prove", "smcgen.fmu")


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
def cmd_inspect(args) -> int:
    sets = parse_sets(args.set)
    cases = all_cases()
    plants = {p.name: p for c in cases.values() for p in c.plants()}
    laws = {e.key for c in cases.values() for e in c.law_entries()}
    if args.name not in plants and args.name not in laws:
        raise SmcgenError(f"unknown law or plant {args.name!r}{did_you_mean(args.name, sorted(laws | set(plants)))}; "
                          "'smcgen list' shows the names" + ("" if args.model_files else " (a plant of your own needs --model FILE)"))
    if args.name in plants:
        if sets or args.params:
            raise SmcgenError(f"--set and --params apply to laws; {args.name!r} is a plant")
        res = analyse_decoupling(plants[args.name])
        print(dump_json(res.as_dict()) if args.json else res.text())
        return EXIT_OK
    info = inspect_law(args.name, sets, args.params)
    if args.json:
        print(dump_json(info))
    else:
        print(f"{info['title']}  ({info['law']}, {info['source']}), Ts = {info['Ts']} s")
        if info["parameter_file"]:
            pf = info["parameter_file"]
            print(f"parameter file: {pf['file']}" + (" (from a tuning run)" if pf["tuning"] else ""))
        print("parameters: " + ", ".join(f"{k} = {fmt(v)}" for k, v in info["parameters"].items()))
        if info["assumptions"]:
            print("assumptions: " + ", ".join(f"{k} = {fmt(v)}" for k, v in info["assumptions"].items()))
        print("input ranges (a step outside them returns status 3): " + "; ".join(
            f"{k} in [{'-inf' if v['range'][0] is None else fmt(v['range'][0])}, "
            f"{'inf' if v['range'][1] is None else fmt(v['range'][1])}] {v['unit']}" for k, v in info["input_ranges"].items()))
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
            if c.get("applies") is False:
                tag = "NO-APPLY"
            print(f"  [{tag}] {c['statement']}  ({c['eq']}){extra}")
            if c["detail"]:
                print(f"         {c['detail']}")
            if origin_text(c):
                print(f"         origin: {origin_text(c)}")
            if applies_text(c):
                print(f"         applies: {applies_text(c)}")
            if c.get("paper"):
                print(f"         paper: {c['paper']}" + (f" -- {c['paper_relation']}" if c.get("paper_relation") else ""))
        for sl in info.get("sampled") or []:  # origin: derived, sampled law (docs/equations.md#sall-sampled-law)
            if sl.get("signal") is None:
                print(f"sampled law: {sl['detail']}")
                continue
            ts_max = "inf" if sl["Ts_max"] is None else fmt(sl["Ts_max"])
            print(f"sampled law ({sl['origin']}): {sl['signal']}: band {fmt(sl['band'])} (order {sl['order']}), "
                  f"Ts = {fmt(sl['Ts'])} s, largest Ts {ts_max} s{'' if sl['holds'] else '  [Ts beyond it]'}")
            print(f"         {sl['discretisation']}")
    return EXIT_OK if info["all_required_pass"] else EXIT_FAIL


# --- simulate --------------------------------------------------------------------------------
def cmd_simulate(args) -> int:
    case, sc = find_scenario(args.scenario)
    laws = None
    if args.law:
        if args.law not in sc.laws:
            raise SmcgenError(f"scenario {sc.key}: law {args.law!r} is not part of it{did_you_mean(args.law, sc.laws)}; laws: {', '.join(sc.laws)}")
        laws = [args.law]
    law_params = {}
    if args.params or args.set:
        key = command_law(args.law, laws or sc.laws, args.params, f"scene {case.key}:{sc.key}")
        laws = [key]
        law_params[key] = law_overrides(case.law(key, **sc.law_options.get(key, {})), args.params, parse_sets(args.set)).values
    runs = run_scenario(case, sc, laws, args.engine, law_params)
    rows = []
    for (_, key), r in runs.items():
        errs = error_metrics(case.law(key, **sc.law_options.get(key, {})), r)
        first = next(iter(errs), None)
        rows.append({"law": key, "engine": r.label, "samples": len(r.t), "wall_s": r.wall_time, "diverged": r.diverged(),
                     "errors": errs, "error_signal": first,
                     "mae": errs[first]["mae"] if first else None, "max_abs": errs[first]["max_abs"] if first else None})
    if args.out:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise SmcgenError(f"output folder {out} is a file, not a folder; choose another --out")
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
def cmd_generate(args) -> int:
    targets = []
    if args.law == "all":
        for case in all_cases().values():
            targets += [(case, e) for e in case.law_entries() if e.generate]
    else:
        targets.append(find_law(args.law))
    sets = parse_sets(args.set)
    if (sets or args.params) and args.law == "all":
        raise SmcgenError("--set and --params need one law, not 'all'")
    paths = []
    for case, entry in _progress(args, targets, "generate"):
        paths += generate_law(case, entry, Path(args.out), args.precision, args.allow_unverified, sets, args.params)
    if args.json:
        print(dump_json({"files": [str(p) for p in paths]}))
    else:
        _say(args, "\n".join(str(p) for p in paths))
    return EXIT_OK


# --- verify ----------------------------------------------------------------------------------
def cmd_verify(args) -> int:
    if args.law == "all":
        items = [(c, None) for c in command_cases(args.case).values()]
    else:
        case, entry = find_law(args.law)
        if args.case and case.key != args.case:
            raise SmcgenError(f"--case {args.case!r}: law {args.law!r} is a law of case study {case.key!r}")
        items = [(case, entry.key)]
    results = []
    pairs = [(case, sc, k) for case, key in items for sc, k in verify_pairs(case, key, args.scenario)]
    if args.horizon is not None and not (np.isfinite(args.horizon) and args.horizon > 0):
        raise SmcgenError(f"--horizon {args.horizon!r} violates horizon > 0 (seconds)")
    overrides = None
    if args.params or args.set:
        if args.law == "all":
            raise SmcgenError("--set and --params need one law, not 'all'")
        overrides = law_overrides(entry.factory(), args.params, parse_sets(args.set)).values
    for case, sc, k in _progress(args, pairs, "verify"):
        r = verify_one(case, sc, k, args.horizon, law_params=overrides)
        results.append(r)
        _say(args, f"{'PASS' if r['passed'] else 'FAIL'}  {case.key}:{sc.key:<22} {k:<40} samples {r['samples']:>7}  "
                   f"max rel |dx| {r['max_rel_dx']:.2e}  |du| {r['max_rel_du']:.2e}  bit-identical {r['bit_identical']}")
    if not results:
        if args.scenario:
            known = sorted({sc.key for case, _ in items for sc in case.scenarios()})
            raise SmcgenError(f"nothing to verify for {args.law!r} in scenario {args.scenario!r}"
                              f"{did_you_mean(args.scenario, known)}; scenarios: {', '.join(known)}")
        raise SmcgenError(f"nothing to verify for {args.law!r}")
    if args.json:
        print(dump_json(results))
    return EXIT_OK if all(r["passed"] for r in results) else EXIT_FAIL


# --- run -------------------------------------------------------------------------------------
def cmd_run(args) -> int:
    cases = all_cases() if not args.case else {args.case: get_case(args.case)}
    summary = run_report(cases, Path(args.out), quick=args.quick, verify_horizon=args.verify_horizon,
                         generated_dir=Path(args.generated), say=lambda text="": _say(args, text),
                         progress=lambda it, desc: _progress(args, it, desc), recompute=args.recompute)
    if args.json:
        print(dump_json({k: v for k, v in summary.items() if k != "passed"}))
    else:
        _say(args, f"report written to {args.out}/report.html and {args.out}/report.md ({summary['wall_s']:.1f} s)")
    return EXIT_OK if summary["passed"] else EXIT_FAIL


# --- entry point -----------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors that say how to get help, and name suggestions."""

    def error(self, message):  # noqa: D401 - argparse API
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            choices = re.findall(r"'([^']*)'", m.group(2))
            head = message.split(":")[0]
            message = f"{head}: invalid choice {m.group(1)!r}{did_you_mean(m.group(1), choices)}; choose from {', '.join(choices)}"
        self.exit(EXIT_USAGE, f"smcgen: error: {message} (see '{self.prog} --help')\n")


MODEL_HELP = "load your own plant and laws from this Python file (repeatable; see docs/own-plant.md)"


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
    add_param_arguments(sp, "override a parameter or assumption and re-check (repeatable; wins over --params)")
    sp.set_defaults(func=cmd_inspect)
    sp = add("simulate", "run one scenario's closed loops")
    sp.add_argument("scenario", help="CASE:SCENARIO or a unique scenario name")
    sp.add_argument("--law", help="only this law")
    sp.add_argument("--engine", choices=ENGINES, default="c", help="generated C (default) or the Python reference")
    sp.add_argument("--out", help="write CSV trajectories and PNG plots to this folder")
    add_param_arguments(sp, "run the law with this parameter value (repeatable; wins over --params; with several laws "
                            "in the scene, choose one with --law)")
    sp.set_defaults(func=cmd_simulate)
    sp = add("generate", "emit C sources for a law (or 'all') into OUT/<case>/; refused if a required condition fails")
    sp.add_argument("law", help="law name or 'all'")
    sp.add_argument("--out", default="generated", help="output folder (default: generated)")
    sp.add_argument("--precision", choices=("double", "float"), default="double",
                    help="C real type: double writes <law>.h/.c with symbols <law>_*; float writes <law>_f32.h/.c with "
                         "symbols <law>_f32_* (sinf, powf, f literals), so both builds link into one program")
    add_param_arguments(sp, "parameter default (or assumption) for the generated C, checked against the conditions "
                            "(repeatable; wins over --params)")
    sp.add_argument("--allow-unverified", action="store_true", help="generate even if a required condition fails (marked in the header)")
    sp.set_defaults(func=cmd_generate)
    sp = add("verify", "compare the generated C closed loop with the Python reference, sample by sample")
    sp.add_argument("law", help="law name or 'all' (every law of the --model files when given, else of the bundled case studies)")
    sp.add_argument("--case", help="only this case study ('all' with --model and --case gtestd: a bundled case)")
    sp.add_argument("--scenario", help="only this scenario key")
    sp.add_argument("--horizon", type=float, help="only the first HORIZON seconds of each scene")
    add_param_arguments(sp, "verify with this parameter value (repeatable; wins over --params)")
    sp.set_defaults(func=cmd_verify)
    sp = add("run", "run every case study: simulations, tables beside the papers, plots, verification; write an HTML report")
    sp.add_argument("--out", default="report", help="report folder (default: report)")
    sp.add_argument("--case", help="only this case study")
    sp.add_argument("--quick", action="store_true", help="shorter extra studies")
    sp.add_argument("--verify-horizon", type=float, default=0.5, help="seconds of each law verified in the report (default 0.5)")
    sp.add_argument("--generated", default="generated", help="folder of generated C whose <case>/resources.json the report shows (default: generated)")
    sp.add_argument("--recompute", action="store_true",
                    help="compute every section again (by default a section whose content key is in the result cache is reused)")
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


def check_output_folder(out) -> None:
    """Refuse an output folder that cannot be one (it, or a folder above it, is a file), before any work.

    Every command with ``--out`` (simulate, generate, run, bench, sweep, tune) checks it here, with
    one message, before it simulates, compiles or measures anything.

    Parameters
    ----------
    out : str or path or None
        The ``--out`` value (None: the command writes nothing).

    Raises
    ------
    SmcgenError
        ``output folder OUT is a file, not a folder; choose another --out`` (exit 2); for a file
        above it, ``output folder OUT: FILE is a file, not a folder; ...``.
    """
    if out is None:
        return
    out = Path(out)
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            what = f"output folder {out} is a file" if p == out else f"output folder {out}: {p} is a file"
            raise SmcgenError(f"{what}, not a folder; choose another --out")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.model_files = list(args.model or []) + list(getattr(args, "model_sub", []) or [])
    try:
        check_output_folder(getattr(args, "out", None))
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
    except BrokenPipeError:  # the reader closed the pipe (e.g. `smcgen list | head`): a normal end
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes stdout at exit
        return EXIT_OK
    except OSError as exc:  # a file or folder the user named cannot be read or written (full, read-only, ...)
        if exc.filename is None:
            if os.environ.get("SMCGEN_DEBUG"):
                raise
            return _report_error(args, exc, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc} "
                                 "(this is a bug in smcgen; SMCGEN_DEBUG=1 shows the traceback)")
        return _report_error(args, exc, EXIT_USAGE, f"cannot use {exc.filename}: {exc.strerror or exc}")
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("SMCGEN_DEBUG"):
            raise
        return _report_error(args, exc, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc} "
                             "(this is a bug in smcgen; SMCGEN_DEBUG=1 shows the traceback)")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
