"""``smcgen pil``: processor-in-the-loop check of a law's float C on an emulated Cortex-M4F.

The law's float C (``law_sources(law, "float")`` with the scene's parameter values as defaults) is
built for the Cortex-M4F (QEMU ``mps2-an386``) and for the host, both are fed the same input
sequence and every output of every step is compared (:mod:`smcgen.cbuild.pil` does the work).

Input sequence: the law's inputs (plant measurements and exogenous signals, by name) recorded from
the double-precision Python reference closed loop of the scene (:meth:`ClosedLoop.run_reference`),
rounded to float32, the float law's input type.  Recording from the double reference makes the
sequence independent of the float C under test; the target and the host see the same rows.

Exit codes: 0 the comparison holds within the bound (:data:`smcgen.cbuild.pil.BOUND_TEXT`), 1 it
does not, 4 the cross compiler, newlib or QEMU is missing (the message names the Debian package).
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from .cbuild import pil as cpil
from .cbuild.compiler import EXACT_FLAGS, FLOAT_FLAGS, M4F_CC, M4F_FLAGS
from .codegen.generate import law_prefix, law_sources
from .core.params import SmcgenError
from .core.simulate import input_sources
from .core.tables import dump_json
from .core.util import did_you_mean
from .pipeline.registry import find_law, find_scenario
from .pipeline.resources import struct_sizes
from .pipeline.verify import float_envelope, law_scene, scene_float_bound

__all__ = ["CORE_MHZ", "law_inputs", "pil_check", "cmd_pil", "add_command"]

DEFAULT_SAMPLES = 2000
CORE_MHZ = 168  # the Cortex-M4F clock the share of the core is given for (e.g. STM32F4: 168 MHz)


def law_inputs(case, sc, key: str, samples: int):
    """``(closed loop, W)``: the scene's loop of ``key`` cut to ``samples`` and the law's inputs per
    step (N x n_in, double) recorded from its Python reference run."""
    cl = sc.closed_loop(case, key).truncated(samples)
    ref = cl.run_reference()
    cols = [ref.y[:, j] if src == "y" else cl.exo[:, j] for src, j in input_sources(cl.law, cl.plant, cl.exo_names)]
    return cl, np.column_stack(cols)


def pil_check(key: str, scene: str | None = None, samples: int = DEFAULT_SAMPLES, options: dict | None = None) -> dict:
    """Run the PIL check of law ``key`` on ``scene`` (``CASE:SCENE``; default the law's first verified scene).

    Parameters
    ----------
    key : str
        Law name (``smcgen list``).
    scene : str, optional
        ``CASE:SCENE`` or a unique scene key that runs the law.
    samples : int
        Steps fed to the law (at most the scene's horizon).
    options : dict, optional
        Structural options of the law on top of the scene's (``--option``, e.g. ``{"powers": "exp_log"}``).

    Returns
    -------
    dict
        :meth:`smcgen.cbuild.pil.PilReport.as_dict` plus case, scene, input source and wall time.
    """
    t0 = time.perf_counter()
    if isinstance(samples, bool) or int(samples) != samples or samples < 1:
        raise SmcgenError(f"--samples {samples!r} violates samples >= 1 (an integer number of steps)")
    case, entry = find_law(key)
    if scene is None:
        sc = law_scene(case, key)
        if sc is None:
            raise SmcgenError(f"law {key!r} is in no verified scene of {case.key}; pass --scene CASE:SCENE")
    else:
        scase, sc = find_scenario(scene)
        if scase.key != case.key or key not in sc.laws:
            raise SmcgenError(f"--scene {scene!r}: law {key!r} is not part of it{did_you_mean(key, sc.laws)}; "
                              f"laws: {', '.join(sc.laws)}")
    if options:
        sc = dataclasses.replace(sc, law_options={**sc.law_options, key: {**sc.law_options.get(key, {}), **options}})
    cpil.check_tools(True)
    cl, W = law_inputs(case, sc, key, int(samples))
    if not np.array_equal(cl.z0, cl.law.initial_state(cl.values)):
        raise SmcgenError(f"scene {case.key}:{sc.key}: law {key!r} starts from a state other than its init; "
                          "the PIL driver starts from <law>_init")
    prog = cpil.law_program(cl.law, cl.values)
    rep = cpil.run_pil(prog, W, reference=cpil.law_program(cl.law, cl.values, "double"))
    d = rep.as_dict()
    d["prefix"] = d.pop("law")
    d["structs"] = struct_sizes(M4F_CC, [*M4F_FLAGS, *EXACT_FLAGS, *FLOAT_FLAGS], law_sources(cl.law, "float").files,
                                law_prefix(cl.law, "float"))
    d["core"] = {"mhz": CORE_MHZ, "Ts": cl.law.Ts, "insns_per_sample": CORE_MHZ * 1e6 * cl.law.Ts,
                 "share_max": d["insns"]["max"] / (CORE_MHZ * 1e6 * cl.law.Ts),
                 "share_mean": d["insns"]["mean"] / (CORE_MHZ * 1e6 * cl.law.Ts)}
    out = {"law": key, "case": case.key, "scene": f"{case.key}:{sc.key}",
           "inputs": "law inputs of the double-precision Python reference closed loop, rounded to float32",
           "input_names": [s.name for s in cl.law.inputs], **d}
    # the target agrees with the host's float build; is that build fit for the loop?  Its closed loop on
    # the same samples against the double reference, under the bound of the pytest plugin's float check
    env = float_envelope(cl, scene_float_bound(case, key, sc.key))
    out["float_closed_loop"] = {k: env[k] for k in ("envelope", "bound", "compared_samples", "samples", "float_status", "passed")}
    if not env["passed"]:
        out["passed"] = False
        out["reasons"] = list(out.get("reasons") or []) + [
            f"the float build's closed loop leaves the double reference: state envelope {env['envelope']:.3g} > bound "
            f"{env['bound']:g} (FLOAT_BOUND; compared {env['compared_samples']} of {env['samples']} samples), although the "
            "target matches the host"]
    out["wall_s"] = time.perf_counter() - t0
    return out


def _text(r: dict) -> str:
    c = r["comparison"]
    lines = [f"pil {r['law']} on {r['scene']}: {r['steps']} steps; inputs ({', '.join(r['input_names'])}) from the "
             "double Python reference closed loop, rounded to float32",
             f"  target: {r['flags']['qemu']}",
             f"          arm-none-eabi-gcc {r['flags']['target']}",
             f"  host:   gcc {r['flags']['host']} (x86-64)",
             f"  {'output':<12} {'max ulp':>8} {'ulp of full scale':>18} {'steps differing':>16} {'first':>6} "
             f"{'max |t - h|':>11} {'float envelope':>15} {'bound':>10}"]
    for n, e in c["outputs"].items():
        first = "-" if e["first_step"] is None else str(e["first_step"])
        env = e.get("float_envelope")
        lines.append(f"  {n:<12} {e['max_ulp']:>8} {e['max_fullscale_ulp']:>18.3g} {e['steps_differing']:>16} {first:>6} "
                     f"{e['max_abs']:>11.3g} {'-' if env is None else format(env, '.3g'):>15} {e['bound_abs']:>10.3g}")
    lines.append(f"  status: {c['status_mismatches']} steps differ, {c['non_ok_steps']} non-OK steps on the target")
    i = r["insns"]
    lines.append(f"  instructions per step (SysTick, -icount shift=10): mean {i['mean']:.0f}, max {i['max']}, min {i['min']}")
    co = r["core"]
    lines.append(f"  share of a {co['mhz']} MHz core at Ts = {co['Ts']:g} s ({co['insns_per_sample']:.0f} instructions per "
                 f"sample at one per cycle): max {100 * co['share_max']:.1f} %, mean {100 * co['share_mean']:.1f} %")
    lines.append(f"  stack high-water of the step calls: {r['stack_bytes']} B (the step's own frame: {r['step_frame']} B)")
    lines.append(f"  RAM of one instance: state struct {r['structs']['state']} B, parameter struct {r['structs']['params']} B")
    im, lo = r["image"], r["law_object"]
    lines.append(f"  linked image .text {im['text']} B, .data {im['data']} B, .bss {im['bss']} B; "
                 f"law object .text {lo['text']} B, .data {lo['data']} B, .bss {lo['bss']} B")
    lines.append(f"  wall time: target run {r['wall_target_s']:.2f} s, host run {r['wall_host_s']:.3f} s, "
                 f"whole check {r['wall_s']:.1f} s")
    d = r["diagnosis"]
    if d is not None:
        for f, e in d["probe"].items():
            lines.append(f"  libm {f}: newlib and glibc differ on {e['results_differ']} of {e['arguments']} arguments "
                         f"of the run (max {e['max_ulp']} ulp)")
        fd = d["first_difference"]
        if fd is not None:
            lines.append(f"  first differing libm call: {fd['function']}({', '.join(fd['args_decimal'])}) at step {fd['step']}: "
                         f"host {fd['host']}, target {fd['target']} ({fd['ulp']} ulp)")
        lines.append("  host rerun with the target's libm results: "
                     + ("bit-identical to the target (the whole difference is libm's"
                        + (f"; needed: {', '.join(d['necessary'])})" if d["necessary"] else ")")
                        if d["explained_by_libm"] else "NOT bit-identical: the difference is not only libm's"))
    lines.append(f"  bound: {r['bound']}")
    f = r["float_closed_loop"]
    lines.append(f"  float build in the closed loop vs the double reference: state envelope {f['envelope']:.3g}, bound "
                 f"{f['bound']:g} (max |x_float - x_double| / peak |x| per state, {f['compared_samples']} samples)")
    lines.append(("PASS" if r["passed"] else "FAIL: " + "; ".join(r["reasons"])))
    return "\n".join(lines)


def cmd_pil(args) -> int:
    """``smcgen pil``: the processor-in-the-loop check of one law; exit 0 when it passed, 1 otherwise."""
    opts = {}
    for it in args.option or []:
        k, sep, v = it.partition("=")
        if not sep or not k.strip() or not v.strip():
            raise SmcgenError(f"--option {it!r}: expected name=value")
        v = v.strip()
        opts[k.strip()] = int(v) if v.lstrip("-").isdigit() else v
    r = pil_check(args.law, args.scene, args.samples, opts)
    if args.json:
        print(dump_json(r))
    else:
        print(_text(r))
    return 0 if r["passed"] else 1


def add_command(add) -> None:
    """Register ``smcgen pil`` and its arguments with the command-line parser (``add`` makes a subparser)."""
    sp = add("pil", "processor-in-the-loop: run a law's float C on an emulated Cortex-M4F (QEMU mps2-an386) and compare "
                    "every output with the host build")
    sp.add_argument("law", help="law name (see 'smcgen list')")
    sp.add_argument("--scene", help="CASE:SCENE whose reference closed loop gives the inputs (default: the law's first verified scene)")
    sp.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, help=f"steps (default {DEFAULT_SAMPLES})")
    sp.add_argument("--option", action="append", metavar="NAME=VALUE",
                    help="build the law with this structural option on top of the scene's (repeatable), e.g. powers=exp_log")
    sp.set_defaults(func=cmd_pil)
