"""Resource report of every generated law: code size, struct bytes, worst stack, operation count.

Measured per law (``generated/<case>/resources.{md,json}``, written by
``python -m smcgen.pipeline.firmware``):

* ``.text`` of the law object on the host (gcc ``-Os``, double and float builds) and on the
  Cortex-M4F (``arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os``,
  float build), plus ``.data`` / ``.bss`` (must be 0: no mutable file-scope state);
* ``sizeof`` of the state and parameter structs (host double, Cortex-M4F float), read from the
  symbol sizes of a probe object, so the figures follow whatever layout the generator emits;
* the worst stack of ``<law>_step`` (``-fstack-usage``; "static" = no variable-size frame);
* arithmetic operations per step (the printer's count);
* the recovery after bursts of huge and of extreme in-range inputs (:func:`burst_recovery`).

:data:`BUDGETS` are the limits the test suite holds every law to; :data:`BUDGET_REASONS` defends them.
"""
from __future__ import annotations

import ctypes
import functools
import json

import numpy as np

from smcgen.cbuild.compiler import (EXACT_FLAGS, FLOAT_FLAGS, M4F_CC, M4F_FLAGS, STRICT_FLAGS, compile_c, have, section_sizes,
                                    symbols, tool_version)
from smcgen.cbuild.firmware import driver_sources, longest_memory
from smcgen.codegen.generate import environment, law_prefix
from smcgen.core.params import SmcgenError

from .generate import generated_laws, law_files, law_of, law_operations
from .registry import all_cases, find_law
from .verify import law_scene

__all__ = ["struct_sizes", "BURST_VALUES", "nominal_inputs", "burst_inputs", "burst_recovery", "measure",
           "toolchain", "budget_violations", "case_report", "report_files"]

HOST_CC = "gcc"

BUDGETS = {
    "m4f_text": 32 * 1024,
    "m4f_data_bss": 0,
    "m4f_state": 24 * 1024,
    "m4f_params": 256,
    "m4f_stack": 2048,
    "host_double_text": 64 * 1024,
}
BUDGET_REASONS = {
    "m4f_text": "Cortex-M4F .text per law at the bundled laws' memory lengths (GL memory up to L = 1000, TDE delay "
                "lines up to 500 samples) <= 32 KiB: one eighth of a 256 KiB-flash part (e.g. STM32F401xC), "
                "so a controller, its alternatives and the application fit together",
    "m4f_data_bss": "no initialised or zeroed file-scope data: all memory is in the caller's state struct",
    "m4f_state": "float state struct <= 24 KiB: fits a 64 KiB-SRAM part with 40 KiB left for the application; "
                 "leaves room for a ring-buffer layout that doubles the delay lines",
    "m4f_params": "parameter struct <= 256 B (64 float gains)",
    "m4f_stack": "worst stack of one step <= 2 KiB, so a step fits a 4 KiB control-task stack with headroom",
    "host_double_text": "host double .text <= 64 KiB (simulation and hardware-in-the-loop builds)",
}


def _probe(prefix: str) -> str:
    return environment().get_template("resources/sizeof.c.jinja").render(prefix=prefix)


def _struct_sizes(cc: str, flags, files: dict, prefix: str) -> dict:
    src = {fn: t for fn, t in files.items() if fn.endswith(".h")}
    src["probe.c"] = _probe(prefix)
    b = compile_c(cc, src, list(flags), "obj", name="probe")
    sizes = {n: s for _, n, s in symbols(b.output, cc)}
    return {"state": sizes["smcgen_sizeof_state"], "params": sizes["smcgen_sizeof_params"]}


def struct_sizes(cc: str, flags, files: dict, prefix: str) -> dict:
    """``{"state": bytes, "params": bytes}``: ``sizeof`` the law's state and parameter structs as ``cc``
    with ``flags`` lays them out (read off a compiled probe object, nothing is run).

    Parameters
    ----------
    cc : str
        Compiler command.
    flags : sequence of str
        Its flags (the target's ABI decides the layout).
    files : dict
        The law's generated ``{file name: text}`` (the headers are used).
    prefix : str
        The law's C prefix.
    """
    return _struct_sizes(cc, flags, files, prefix)


def _object(cc: str, flags, files: dict, prefix: str) -> dict:
    b = compile_c(cc, files, list(flags), "obj", name=f"res_{prefix}")
    sec = section_sizes(b.output, cc)
    st = b.stack_usage().get(f"{prefix}_step", (None, ""))
    return {**sec, "stack": st[0], "stack_kind": st[1]}


BURST_VALUES = (1e100, 1e300)  # single huge samples, each on every input in turn


def nominal_inputs(key: str) -> np.ndarray:
    """The inputs of law ``key`` at the first sample of its verified scene (plant output at x0, references)."""
    case, _ = find_law(key)
    sc = law_scene(case, key)
    if sc is None:
        raise SmcgenError(f"law {key}: no verified scene to take nominal inputs from")
    cl = sc.closed_loop(case, key)
    y = np.array(cl.plant.h(cl.x0, cl.theta)).ravel()
    return np.array([cl.exo[0, i] if kind == "exo" else y[i] for kind, i in cl.sources])


def burst_inputs(law, w0: np.ndarray, seed: int = 1) -> dict[str, tuple[np.ndarray, int, int]]:
    """``{burst: (W, first burst sample, first sample after it)}``: constant nominal inputs ``w0`` with

    * one sample of 1e100 and of 1e300 on each input;
    * ``M + 10`` samples of +/-DBL_MAX (random signs) on every input (``M``: the longest memory);
    * ``M + 10`` samples of in-range extremes: every input at an end of its accepted range;

    each followed by ``M + 100`` nominal samples.
    """
    M = longest_memory(law)
    at, L = 20, M + 10
    rng = np.random.default_rng(seed)
    lo, hi = law.input_bounds()
    out = {}
    for i, sig in enumerate(law.inputs):
        for v in BURST_VALUES:
            W = np.tile(w0, (at + 1 + M + 100, 1))
            W[at, i] = v
            out[f"{sig.name} = {v:g}"] = (W, at, at + 1)
    W = np.tile(w0, (at + L + M + 100, 1))
    W[at:at + L] = rng.choice([-1.0, 1.0], size=(L, law.nw)) * np.finfo(float).max
    out[f"all = +/-DBL_MAX x {L}"] = (W, at, at + L)
    W = np.tile(w0, (at + L + M + 100, 1))
    ends = np.where(rng.random((L, law.nw)) < 0.5, lo, hi)
    W[at:at + L] = np.where(np.isfinite(ends), ends, np.where(ends < 0, -1e6, 1e6))
    out[f"all at range ends x {L}"] = (W, at, at + L)
    return out


def burst_recovery(key: str) -> tuple[dict, dict]:
    """Recovery of law ``key`` (C, default parameters) after the bursts of :func:`burst_inputs`.

    Per burst, ``recovery`` is the number of samples after its end until the step is OK for good
    (every later sample OK), ``None`` if it never is (latched).  ``rejected_state_kept``: after
    every burst the guard rejected entirely (huge values), the law continues exactly as if the burst
    had not happened (outputs equal to the undisturbed run's, shifted by the burst length).
    Measured with the double build and, under ``float_*``, the float build on the same bursts.
    Returns the summary and ``{burst: recovery}`` (double).
    """
    law = law_of(key)
    w0 = nominal_inputs(key)
    p = law.instance().p
    summary, per_double = {"memory": longest_memory(law)}, {}
    for precision, tag in (("double", ""), ("float", "float_")):
        lib = _replay_lib(key, precision)
        per, kept = {}, True
        for name, (W, start, end) in burst_inputs(law, w0).items():
            out, status = _replay(lib, p, W, law.nout)
            bad = np.flatnonzero(status[end:] != 0)
            rec = 0 if not bad.size else (None if bad[-1] == len(status) - end - 1 else int(bad[-1] + 1))
            per[name] = rec
            if (status[start:end] != 0).all():  # every burst sample rejected: compare with the undisturbed run
                clean, _ = _replay(lib, p, np.delete(W, np.s_[start:end], axis=0), law.nout)
                kept &= bool(np.array_equal(out[end:], clean[start:]))
        recs = [v for v in per.values() if v is not None]
        summary.update({f"{tag}bursts": len(per), f"{tag}latched": sum(v is None for v in per.values()),
                        f"{tag}worst_recovery": max(recs) if recs else None, f"{tag}rejected_state_kept": kept})
        if precision == "double":
            per_double = per
        else:
            summary["float_latched_by"] = ", ".join(k for k, v in per.items() if v is None)
    return summary, per_double


@functools.lru_cache(maxsize=None)
def _replay_lib(key: str, precision: str = "double"):
    law = law_of(key)
    files = driver_sources(law, dict(law_files(key, precision)), precision)
    b = compile_c(HOST_CC, files, ["-O2"] + list(EXACT_FLAGS) + list(FLOAT_FLAGS), "shared", ["-lm"], name=f"drv_{key}_{precision}")
    lib = ctypes.CDLL(str(b.output))
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    lib.smcgen_fw_replay.argtypes = [dp, ctypes.c_int, dp, ctypes.c_long, dp, ip]
    lib.smcgen_fw_replay.restype = None
    return lib


def _replay(lib, p, W, nout):
    W = np.ascontiguousarray(W, dtype=float)
    N = W.shape[0]
    out = np.zeros((N, nout))
    status = np.zeros(N, dtype=np.intc)
    p = np.ascontiguousarray(p if len(p) else np.zeros(1), dtype=float)
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    lib.smcgen_fw_replay(p.ctypes.data_as(dp), 0, W.ctypes.data_as(dp), N, out.ctypes.data_as(dp), status.ctypes.data_as(ip))
    return out, status


@functools.lru_cache(maxsize=None)
def measure(key: str) -> dict:
    """Resources of law ``key``'s generated C: operation counts, burst recovery, host and Cortex-M4F
    section sizes, stack and struct sizes (None for the M4F without its cross compiler); cached per law.
    """
    law = law_of(key)
    n_ops, counts = law_operations(key)
    out = {"law": key, "title": law.title, "Ts": law.Ts, "n_operations": n_ops, "op_counts": dict(counts),
           "nz": law.nz, "n_params": len(law.params), "n_inputs": len(law.inputs), "n_outputs": len(law.outputs),
           }
    out["recovery"], out["recovery_per_burst"] = burst_recovery(key)
    fd, ff = dict(law_files(key, "double")), dict(law_files(key, "float"))
    pd, pf = law_prefix(law, "double"), law_prefix(law, "float")
    host = ["-Os"] + list(EXACT_FLAGS) + list(STRICT_FLAGS)
    hd = _object(HOST_CC, host, fd, pd)
    hf = _object(HOST_CC, ["-Os"] + list(EXACT_FLAGS) + list(FLOAT_FLAGS), ff, pf)
    sd = _struct_sizes(HOST_CC, host, fd, pd)
    out["host"] = {"double_text": hd["text"], "double_data_bss": hd["data"] + hd["bss"], "double_stack": hd["stack"],
                   "float_text": hf["text"], "float_stack": hf["stack"], "double_state": sd["state"], "double_params": sd["params"]}
    if have(M4F_CC):
        m4 = list(M4F_FLAGS) + list(EXACT_FLAGS) + list(FLOAT_FLAGS)
        mo = _object(M4F_CC, m4, ff, pf)
        ms = _struct_sizes(M4F_CC, m4, ff, pf)
        out["m4f"] = {"text": mo["text"], "data_bss": mo["data"] + mo["bss"], "stack": mo["stack"], "stack_kind": mo["stack_kind"],
                      "state": ms["state"], "params": ms["params"]}
    else:
        out["m4f"] = None
    return out


def toolchain() -> dict:
    """Versions of the host compiler and of the Cortex-M4F cross compiler (None when missing)."""
    return {"host": tool_version(HOST_CC), "m4f": tool_version(M4F_CC) if have(M4F_CC) else None}


def budget_violations(m: dict) -> list[str]:
    """The ways the measured resources ``m`` (:func:`measure`) break the committed budgets, one line each (empty: none)."""
    bad = []
    if m["host"]["double_text"] > BUDGETS["host_double_text"]:
        bad.append(f"host double .text {m['host']['double_text']} > {BUDGETS['host_double_text']}")
    if m["host"]["double_data_bss"] != 0:
        bad.append(f"host .data+.bss {m['host']['double_data_bss']} != 0")
    x = m["m4f"]
    if x is not None:
        for field, budget in (("text", "m4f_text"), ("state", "m4f_state"), ("params", "m4f_params"), ("stack", "m4f_stack")):
            if x[field] is None or x[field] > BUDGETS[budget]:
                bad.append(f"Cortex-M4F {field} {x[field]} > {BUDGETS[budget]}")
        if x["data_bss"] != BUDGETS["m4f_data_bss"]:
            bad.append(f"Cortex-M4F .data+.bss {x['data_bss']} != 0")
        if x["stack_kind"] != "static":
            bad.append(f"Cortex-M4F step stack is {x['stack_kind']!r}, not static")
    return bad


def case_report(case_key: str) -> dict:
    """The resource report of every generated law of case ``case_key``: toolchain, budgets and each law's :func:`measure`."""
    laws = [e.key for case, e in generated_laws() if case.key == case_key]
    return {"case": case_key, "toolchain": toolchain(), "budgets": dict(BUDGETS),
            "laws": {k: measure(k) for k in laws}}


def _md(rep: dict) -> str:
    tc = rep["toolchain"]
    lines = [f"# Resources of the generated laws: {rep['case']}", "",
             "Written by `python -m smcgen.pipeline.firmware` (do not edit by hand); held to the budgets below by "
             "`tests/test_c_resources.py`.", "",
             f"* host: `{tc['host']}`, `gcc -Os -ffp-contract=off` (x86-64)",
             f"* Cortex-M4F: `{tc['m4f'] or 'arm-none-eabi-gcc not installed: not measured'}`, "
             "`-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -Os -ffp-contract=off`, float build", "",
             "| law | ops/step | M4F .text [B] | M4F state [B] | M4F params [B] | M4F step stack [B] | host double .text [B] "
             "| host float .text [B] | host double state [B] | host step stack [B] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for k, m in rep["laws"].items():
        x = m["m4f"] or {}
        h = m["host"]
        lines.append(f"| {k} | {m['n_operations']} | {x.get('text', '-')} | {x.get('state', '-')} | {x.get('params', '-')} "
                     f"| {x.get('stack', '-')} | {h['double_text']} | {h['float_text']} | {h['double_state']} | {h['double_stack']} |")
    lines += ["", "`.data` + `.bss` of every law object: 0 bytes (no mutable file-scope state). Stack frames are all static "
              "(`-fstack-usage`): no variable-size arrays, no recursion.", "", "## Budgets", ""]
    for k, v in rep["budgets"].items():
        lines.append(f"* `{k}` <= {v} B: {BUDGET_REASONS[k]}")
    lines += ["", "## Robustness contract", "",
              "* `<law>_step` returns `STATUS_OK` (0), `STATUS_NONFINITE_INPUT` (1: an input is NaN or +/-Inf), "
              "`STATUS_INPUT_OUT_OF_RANGE` (3: an input is outside its accepted range `p->in_min` .. `p->in_max`) or "
              "`STATUS_NONFINITE_RESULT` (2: an output or a value of the next state came out NaN or +/-Inf). "
              "On 1, 2 and 3 the state is left unchanged and the outputs are those of the last OK step (0 before the "
              "first); after an OK step every value of the state is finite. The Python reference "
              "(`LawInstance.step`, `.status`) does exactly the same.",
              "* Every input has a declared physical range (the plants' outputs and the laws' references, each with "
              "its reason in the generated header; defaults of the parameter-struct fields `in_min` / `in_max`, "
              "settable per instance, and of the law option `input_ranges`). A huge value (1e100, DBL_MAX) is "
              "rejected like a NaN, so it never enters a history, delay line, integral or network.",
              "* No division by zero and no NaN from fractional powers at e = 0 or s = 0 (sig(x)^a = |x|^a sign(x), a > 0); "
              "B-spline widths h_i <= 0 are refused when the law is built.",
              "* Actuator limits: where a law has a limits option it clips its control output, its delay lines store "
              "the applied (limited) value, and its integral, super-twisting and adaptive states are frozen while the "
              "control is limited (conditional integration; docs/equations.md#sall-actuator-limits).",
              "* Tested: `tests/test_c_fuzz.py` runs 100 000 random and adversarial calls per law and precision under "
              "AddressSanitizer + UndefinedBehaviorSanitizer (+ float-divide-by-zero), every other phase of 2000 calls "
              "with randomly scaled gains, and checks the contract above after every call and the recovery after "
              "bursts; C and Python agree bit for bit on sequences with NaN/Inf/huge inputs.", "",
              "Recovery, measured with the double C (default parameters, constant inputs of the first sample of the "
              "law's verified scene): one sample of 1e100 and of 1e300 on each input in turn, M + 10 samples of "
              "+/-DBL_MAX on every input, and M + 10 samples with every input at an end of its range (M: the longest "
              "memory, delay line or fractional window); recovery = samples after the burst until every later step is "
              "OK; the same bursts on the float build beside it (1e100, 1e300 and DBL_MAX become +/-Inf there).", "",
              "| law | longest memory M [samples] | bursts | latched (double) | worst recovery (double) [samples] "
              "| latched (float) | worst recovery (float) [samples] "
              "| after a rejected burst the law continues as if it had not happened (double, float) |",
              "|---|---:|---:|---:|---:|---:|---:|---|"]
    latched_float = []
    for k, m in rep["laws"].items():
        r = m["recovery"]
        worst, fworst = ("-" if v is None else v for v in (r["worst_recovery"], r["float_worst_recovery"]))
        kept = "yes" if r["rejected_state_kept"] and r["float_rejected_state_kept"] else "NO"
        lines.append(f"| {k} | {r['memory']} | {r['bursts']} | {r['latched']} | {worst} | {r['float_latched']} | {fworst} | {kept} |")
        if r["float_latched"]:
            latched_float.append(f"{k} (float, {r['float_latched_by']})")
    if latched_float:
        lines += ["", "Latched: " + "; ".join(latched_float) + ". The bursts at the ends of the input ranges are values the "
                  "law accepts; its own adaptation can then make the next results non-finite: the guard holds state and "
                  "outputs (status 2) and the law needs `<law>_init`."]
    lines += ["", "## Operations per step", ""]
    for k, m in rep["laws"].items():
        lines.append(f"* {k}: " + ", ".join(f"{op} {n}" for op, n in m["op_counts"].items()))
    return "\n".join(lines) + "\n"


def report_files() -> dict[str, str]:
    """``{<case>/resources.json, <case>/resources.md: text}`` of every case with generated laws."""
    out = {}
    for key in all_cases():
        rep = case_report(key)
        if not rep["laws"]:
            continue
        out[f"{key}/resources.json"] = json.dumps(rep, indent=1, sort_keys=True) + "\n"
        out[f"{key}/resources.md"] = _md(rep)
    return out
