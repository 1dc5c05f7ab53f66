"""Processor-in-the-loop (PIL) runs of a law's float C on an emulated Cortex-M4F (QEMU ``mps2-an386``).

One driver, ``pil_main.c`` (template ``templates/pil/main.c.jinja``), is compiled twice from the
same law sources:

* target: ``arm-none-eabi-gcc`` with :data:`TARGET_FLAGS` (Cortex-M4F hard float, FPv4-SP), newlib
  with semihosting (``--specs=rdimon.specs``), the start-up ``templates/pil/startup.c`` (vector
  table; reset handler that copies ``.data``, zeroes ``.bss``, enables the FPU in CPACR, calls
  ``main``) and the linker script ``templates/pil/mps2_an386.ld``; run by :data:`QEMU` with
  semihosting, so the program reads its inputs from and writes its outputs to files of the host;
* host: ``gcc`` on x86-64 with :data:`HOST_FLAGS`, the same flags less the target ones.

Both read the same float32 input rows (one per step) and write, per step, the status and every
output; :func:`compare` gives the ulp distance of each output, step by step.  Basic float
arithmetic (+ - * / sqrt) is correctly rounded on both (IEEE 754 binary32, no fused multiply-add:
``-ffp-contract=off``, subnormals kept: the FPSCR's FZ bit is 0 after reset), so the two builds are
bit-identical unless a libm function (newlib on the target, glibc on the host) rounds differently.
When they differ, :func:`diagnose_libm` relinks both with ``-Wl,--wrap=F`` for every float libm
function ``F`` the law calls, records every call (step, function, arguments, result) and finds the
first call whose arguments agree and whose results do not: the function that makes the difference,
and reruns the host with the target's libm results to prove that libm explains all of it.  The
bound the check holds (:func:`verdict`, :data:`BOUND_TEXT`) is stated beside :data:`LIBM_ULP_BOUND`.

Measured on the target:

* instructions per step: QEMU's ``-icount shift=10`` makes every instruction take 1024 ns of
  virtual time, and SysTick counts the 25 MHz processor clock of the board, so one instruction is
  25.6 ticks; the driver reads SysTick before and after each step call and the count of
  instructions is the rounded ratio (exact: two readings differ by less than one tick from 25.6 n),
  less the instructions of two back-to-back readings.  The DWT cycle counter is not emulated by
  QEMU 7.2 (it reads 0) and Debian's QEMU ships no TCG plugins (no ``libinsn.so``);
* stack high-water mark: before each chunk of 64 steps the free stack below ``main``'s frame is
  painted with ``0xDEADBEEF``, after it the untouched words are counted from the bottom;
* ``.text`` / ``.data`` / ``.bss`` of the linked image and of the law object (``arm-none-eabi-size``).

No case study is imported here: the functions take the law's sources (or a :class:`~smcgen.core.law.Law`)
and an input array.
"""
from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import jinja2
import numpy as np

from smcgen import __version__
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError

from smcgen.codegen import generate as _generate
from smcgen.codegen.generate import law_prefix, law_sources

from .compiler import EXACT_FLAGS, FLOAT_FLAGS, M4F_FLAGS, compile_c, section_sizes, undefined_symbols

__all__ = [
    "TEMPLATES", "TARGET_CC", "HOST_CC", "QEMU", "QEMU_MACHINE", "PACKAGES", "TARGET_FLAGS", "HOST_FLAGS",
    "TARGET_LINK", "ICOUNT_SHIFT", "SYSCLK_HZ", "TICKS_PER_INSN", "MAX_STEP_INSNS", "STACK_BYTES", "CHUNK",
    "LIBM_FLOAT", "LIBM_ULP_BOUND", "OUTPUT_FULLSCALE_BOUND", "BOUND_TEXT", "ToolMissing", "PilError", "Program",
    "TargetBuild", "Run", "PilReport", "check_tools", "program", "law_program", "build_target", "build_host",
    "qemu_command", "run_target", "run_host", "libm_probe", "ulp_distance", "compare", "compare_traces",
    "diagnose_libm", "verdict", "run_pil"
]

TEMPLATES = _generate.TEMPLATES.parent / "pil"  # the driver, start-up and linker script live with the other C templates
TARGET_CC = "arm-none-eabi-gcc"
HOST_CC = "gcc"
QEMU = "qemu-system-arm"
QEMU_MACHINE = ("-M", "mps2-an386", "-cpu", "cortex-m4")
# The Debian package that brings each tool.
PACKAGES = {TARGET_CC: "gcc-arm-none-eabi", "newlib (librdimon.a)": "libnewlib-arm-none-eabi", QEMU: "qemu-system-arm",
            HOST_CC: "gcc"}
TARGET_FLAGS = tuple(M4F_FLAGS) + tuple(EXACT_FLAGS) + tuple(FLOAT_FLAGS) + ("-ffunction-sections", "-fdata-sections")
HOST_FLAGS = tuple(f for f in M4F_FLAGS if not f.startswith("-m")) + tuple(EXACT_FLAGS) + tuple(FLOAT_FLAGS)
TARGET_LINK = ("--specs=rdimon.specs", "-nostartfiles", "-T", "mps2_an386.ld", "-Wl,--gc-sections", "-lm")
ICOUNT_SHIFT = 10  # -icount shift=10: one instruction = 2**10 ns of virtual time
SYSCLK_HZ = 25_000_000  # mps2-an386 processor clock, SysTick's CLKSOURCE = 1
TICKS_PER_INSN = (2 ** ICOUNT_SHIFT) * 1e-9 * SYSCLK_HZ  # 25.6
MAX_STEP_INSNS = int((1 << 24) / TICKS_PER_INSN)  # the 24-bit SysTick wraps after this many
STACK_BYTES = 0x10000  # the painted stack region of the linker script
CHUNK = 64  # steps between two semihosting transfers (the driver's SMCGEN_PIL_CHUNK)

# float libm functions whose calls diagnose_libm can trace: name -> number of float arguments
LIBM_FLOAT = {**{f: 1 for f in (
    "expf exp2f expm1f logf log2f log10f log1pf sinf cosf tanf asinf acosf atanf sinhf coshf tanhf asinhf acoshf "
    "atanhf sqrtf cbrtf erff erfcf tgammaf lgammaf floorf ceilf roundf truncf rintf nearbyintf fabsf").split()},
    **{f: 2 for f in "powf atan2f fmodf hypotf fmaxf fminf copysignf fdimf remainderf nextafterf".split()}}


class ToolMissing(SmcgenError):
    """A cross compiler, newlib or QEMU is not installed (exit code 4)."""

    exit_code = 4


class PilError(SmcgenError):
    """The target or host program did not run to its end (exit code 1)."""

    exit_code = 1


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)


def _missing(tool: str) -> ToolMissing:
    return ToolMissing(f"{tool} not found: install the Debian package {PACKAGES[tool]} (apt-get install {PACKAGES[tool]})")


@functools.lru_cache(maxsize=None)
def _newlib_ok() -> bool:
    r = subprocess.run([TARGET_CC, *M4F_FLAGS, "-print-file-name=librdimon.a"], capture_output=True, text=True)
    return r.returncode == 0 and os.path.isabs(r.stdout.strip())


def check_tools(target: bool = True) -> None:
    """Raise :class:`ToolMissing` naming the first missing tool and its Debian package.

    Parameters
    ----------
    target : bool
        Also require the cross compiler, newlib and QEMU (else only the host compiler).
    """
    tools = [HOST_CC] + ([TARGET_CC, QEMU] if target else [])
    for t in tools:
        if shutil.which(t) is None:
            raise _missing(t)
    if target and not _newlib_ok():
        raise _missing("newlib (librdimon.a)")


# --- sources -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Program:
    """The law's sources and the PIL driver: everything both builds compile."""

    prefix: str  # the law's C prefix, e.g. tsmc_f32
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    files: tuple[tuple[str, str], ...]  # law .h/.c and pil_main.c
    precision: str = "float"  # the law's real type

    @property
    def law_files(self) -> dict[str, str]:
        return {fn: t for fn, t in self.files if fn.startswith(self.prefix + ".")}


def program(law_files: Mapping[str, str], prefix: str, inputs: Sequence[str], outputs: Sequence[str],
            title: str = "", precision: str = "float") -> Program:
    """The PIL program of a law's generated float C.

    Parameters
    ----------
    law_files : mapping
        ``{file name: text}`` with ``{prefix}.h`` and ``{prefix}.c`` (e.g. ``law_sources(law, "float").files``).
    prefix : str
        The law's C prefix (``law_prefix(law, "float")``).
    inputs, outputs : sequence of str
        The law's input and output names, in the order of its inputs/outputs structs.
    title : str
        Shown in the driver's header comment.
    precision : {"float", "double"}
        The law's real type (the inputs are float32 rows either way; a double law gets them widened).
    """
    if precision not in ("float", "double"):
        raise SmcgenError(f"pil: precision {precision!r} violates precision in ('float', 'double')")
    for ext in (".h", ".c"):
        if prefix + ext not in law_files:
            raise SmcgenError(f"pil: law_files has no {prefix + ext!r} (prefix {prefix!r}); files: {sorted(law_files)}")
    if not inputs or not outputs:
        raise SmcgenError(f"pil: law {prefix!r} needs at least one input and one output (inputs {list(inputs)}, outputs {list(outputs)})")
    main = _env().get_template("main.c.jinja").render(version=__version__, title=title.replace("*/", "* /"), law=prefix,
                                                       inputs=list(inputs), outputs=list(outputs), real=precision)
    files = dict(law_files)
    files["pil_main.c"] = main
    return Program(prefix, tuple(inputs), tuple(outputs), tuple(sorted(files.items())), precision)


def law_program(law: Law, defaults: Mapping[str, float] | None = None, precision: str = "float") -> Program:
    """:func:`program` of a :class:`~smcgen.core.law.Law`'s C (``law_sources(law, precision, defaults=...)``).

    Parameters
    ----------
    law : smcgen.core.law.Law
        The law.
    defaults : mapping, optional
        Parameter values compiled in as the defaults (e.g. a scene's values); the paper's otherwise.
    precision : {"float", "double"}
        ``"double"`` gives the host reference of :func:`run_pil` (the float build's own rounding envelope).
    """
    gen = law_sources(law, precision, defaults=dict(defaults) if defaults else None)
    return program(gen.files, law_prefix(law, precision), [s.name for s in law.inputs], [s.name for s in law.outputs],
                   law.title, precision)


def _trace_files(functions: Sequence[str], replaced: Sequence[str] = ()) -> dict[str, str]:
    fns = [{"name": f, "arity": LIBM_FLOAT[f], "replaced": f in replaced} for f in functions]
    return {"pil_trace.c": _env().get_template("trace.c.jinja").render(version=__version__, functions=fns)}


def _board_files() -> dict[str, str]:
    return {"startup.c": (TEMPLATES / "startup.c").read_text(), "mps2_an386.ld": (TEMPLATES / "mps2_an386.ld").read_text()}


# --- builds --------------------------------------------------------------------------------------
@dataclass
class TargetBuild:
    elf: Path
    image: dict  # text, data, bss of the linked image
    law: dict  # text, data, bss of the law object alone
    step_frame: int | None  # the step function's own frame (-fstack-usage), bytes
    libm: tuple[str, ...]  # float libm functions the law object calls


def build_target(prog: Program, trace: Sequence[str] = ()) -> TargetBuild:
    """Compile and link the target ELF (cached by content hash); ``trace``: libm functions to wrap."""
    check_tools(True)
    files = dict(prog.files)
    files.update(_board_files())
    flags = list(TARGET_FLAGS) + ["-DSMCGEN_PIL_TARGET"]
    link = list(TARGET_LINK)
    if trace:
        files.update(_trace_files(trace))
        flags.append("-DSMCGEN_PIL_TRACE")
        link.append("-Wl," + ",".join(f"--wrap={f}" for f in trace))
    b = compile_c(TARGET_CC, files, flags, "exe", link, name=f"pil_{prog.prefix}")
    lo = compile_c(TARGET_CC, prog.law_files, list(TARGET_FLAGS), "obj", name=f"pil_obj_{prog.prefix}")
    frame = lo.stack_usage().get(f"{prog.prefix}_step", (None, ""))[0]
    libm = tuple(sorted(set(undefined_symbols(lo.output, TARGET_CC)) & set(LIBM_FLOAT)))
    return TargetBuild(b.output, section_sizes(b.output, TARGET_CC), section_sizes(lo.output, TARGET_CC), frame, libm)


def build_host(prog: Program, trace: Sequence[str] = (), replaced: Sequence[str] | None = None) -> tuple[Path, tuple[str, ...]]:
    """Compile the host executable (cached); returns it and the float libm functions the law calls.

    ``trace``: libm functions to wrap; ``replaced``: those of them whose results are taken from a
    replayed target trace (:func:`run_host` with ``replay``)."""
    check_tools(False)
    files = dict(prog.files)
    flags = list(HOST_FLAGS)
    libs = ["-lm"]
    if trace:
        files.update(_trace_files(trace, replaced or ()))
        flags.append("-DSMCGEN_PIL_TRACE")
        if replaced is not None:
            flags.append("-DSMCGEN_PIL_REPLAY")
        libs = ["-Wl," + ",".join(f"--wrap={f}" for f in trace), "-lm"]
    b = compile_c(HOST_CC, files, flags, "exe", libs, name=f"pilhost_{prog.prefix}")
    lo = compile_c(HOST_CC, prog.law_files, list(HOST_FLAGS), "obj", name=f"pilhost_obj_{prog.prefix}")
    return b.output, tuple(sorted(set(undefined_symbols(lo.output, HOST_CC)) & set(LIBM_FLOAT)))


# --- runs ----------------------------------------------------------------------------------------
@dataclass
class Run:
    """Per-step records of one run of the driver."""

    status: np.ndarray  # (N,) int32
    out: np.ndarray  # (N, n_out) float32
    insns: np.ndarray | None  # (N,) instructions of each step call (target only)
    stack: int | None  # bytes of stack below main's frame ever written during the steps (target only)
    wall_s: float
    trace: np.ndarray | None = None  # libm call records (diagnose_libm)
    console: str = ""
    replay_misses: int | None = None  # calls whose step, function or arguments differed from the replayed trace


def _records(n_out: int, precision: str = "float") -> np.dtype:
    return np.dtype([("status", "<i4"), ("ticks", "<u4"), ("out", "<f4" if precision == "float" else "<f8", (n_out,))])


_TRACE = np.dtype([("step", "<i4"), ("fn", "<i4"), ("a", "<f4"), ("b", "<f4"), ("r", "<f4")])
_SUMMARY = re.compile(r"smcgen-pil steps (\d+) stack (\d+) overhead (\d+)")
_MISSES = re.compile(r"smcgen-pil replay misses (\d+) of (\d+)")


def _inputs(W, n_in: int) -> np.ndarray:
    W = np.asarray(W)
    if W.ndim != 2 or W.shape[1] != n_in or W.shape[0] < 1:
        raise SmcgenError(f"pil: inputs have shape {W.shape}; expected (N, {n_in}) with N >= 1 (one row of law inputs per step)")
    return np.ascontiguousarray(W, dtype="<f4")


def _run_in_dir(cmd: list[str], inputs: Mapping[str, bytes], outputs: Sequence[str], timeout: float,
                what: str) -> tuple[str, dict[str, bytes], float]:
    """Run ``cmd`` in a fresh folder holding ``inputs``; the console text, the ``outputs`` files, wall time."""
    with tempfile.TemporaryDirectory(prefix="smcgen-pil-") as d:
        for fn, data in inputs.items():
            Path(d, fn).write_bytes(data)
        t0 = time.perf_counter()
        try:
            r = subprocess.run(cmd, cwd=d, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise PilError(f"pil: the {what} run did not finish within {timeout:g} s") from None
        wall = time.perf_counter() - t0
        console = (r.stdout or "") + (r.stderr or "")
        if r.returncode != 0 or "smcgen-pil error" in console:
            last = console.strip().splitlines()[-1] if console.strip() else "no output"
            raise PilError(f"pil: the {what} run failed with exit code {r.returncode}: {last}")
        out = {fn: Path(d, fn).read_bytes() for fn in outputs if Path(d, fn).exists()}
    return console, out, wall


def _execute(cmd: list[str], W: np.ndarray, n_out: int, timeout: float, target: bool, traced: bool,
             replay: np.ndarray | None = None, precision: str = "float") -> Run:
    files = {"pil_inputs.bin": W.tobytes()}
    if replay is not None:
        files["pil_replay.bin"] = np.ascontiguousarray(replay, dtype=_TRACE).tobytes()
    what = "target (QEMU)" if target else "host"
    console, out, wall = _run_in_dir(cmd, files, ["pil_outputs.bin", "pil_trace.bin"], timeout, what)
    m = _SUMMARY.search(console)
    if m is None:
        raise PilError(f"pil: the {what} run printed no summary line: {console.strip()[-200:]!r}")
    rec = np.frombuffer(out.get("pil_outputs.bin", b""), dtype=_records(n_out, precision))
    trace = np.frombuffer(out.get("pil_trace.bin", b""), dtype=_TRACE) if traced else None
    if len(rec) != W.shape[0] or int(m.group(1)) != W.shape[0]:
        raise PilError(f"pil: {len(rec)} output records for {W.shape[0]} input rows")
    insns = stack = None
    if target:
        ratio = rec["ticks"].astype(float) / TICKS_PER_INSN
        n = np.rint(ratio)
        if np.max(np.abs(ratio - n)) > 0.1:
            raise PilError(f"pil: SysTick readings are not multiples of {TICKS_PER_INSN} ticks per instruction "
                           f"(max deviation {np.max(np.abs(ratio - n)):.3f}); is QEMU's mps2-an386 clock still {SYSCLK_HZ} Hz?")
        insns = n.astype(np.int64) - int(round(int(m.group(3)) / TICKS_PER_INSN))
        stack = int(m.group(2))
    mm = _MISSES.search(console)
    run = Run(rec["status"].copy(), rec["out"].copy(), insns, stack, wall, None if trace is None else trace.copy(), console)
    run.replay_misses = int(mm.group(1)) if mm else None
    return run


def qemu_command(elf: Path) -> list[str]:
    """The QEMU command line of a target run."""
    return [QEMU, *QEMU_MACHINE, "-nographic", "-monitor", "none", "-semihosting-config", "enable=on,target=native",
            "-icount", f"shift={ICOUNT_SHIFT}", "-kernel", str(elf)]


def run_target(elf: Path, W, n_out: int, timeout: float = 600.0, traced: bool = False) -> Run:
    """Run the target ELF under QEMU on inputs ``W`` (N x n_in, cast to float32)."""
    check_tools(True)
    W = np.ascontiguousarray(W, dtype="<f4")
    return _execute(qemu_command(elf), W, n_out, timeout, True, traced)


def run_host(exe: Path, W, n_out: int, timeout: float = 600.0, traced: bool = False, replay: np.ndarray | None = None,
             precision: str = "float") -> Run:
    """Run the host executable on inputs ``W`` (N x n_in, cast to float32); ``replay``: a target trace
    for a build with ``replaced`` functions; ``precision``: the law's real type (its output records)."""
    W = np.ascontiguousarray(W, dtype="<f4")
    return _execute([str(exe)], W, n_out, timeout, False, traced or replay is not None, replay, precision)


# --- libm probe ----------------------------------------------------------------------------------
_PROBE_ARG = np.dtype([("fn", "<i4"), ("a", "<f4"), ("b", "<f4")])


def libm_probe(functions: Sequence[str], calls: np.ndarray, timeout: float = 600.0) -> dict:
    """Evaluate newlib's (target) and glibc's (host) float libm functions on the same arguments.

    Parameters
    ----------
    functions : sequence of str
        Function names (:data:`LIBM_FLOAT`); ``calls["fn"]`` indexes them.
    calls : structured array with fields fn, a, b
        The arguments (e.g. every call a trace recorded).

    Returns
    -------
    dict
        Per function: distinct arguments evaluated, how many results differ, max ulp, and the
        first differing argument with both results.
    """
    check_tools(True)
    fns = [{"name": f, "arity": LIBM_FLOAT[f]} for f in functions]
    src = _env().get_template("probe.c.jinja").render(version=__version__, functions=fns)
    args = np.zeros(len(calls), dtype=_PROBE_ARG)
    for k in ("fn", "a", "b"):
        args[k] = calls[k]
    args = np.unique(args.view(np.dtype((np.void, _PROBE_ARG.itemsize)))).view(_PROBE_ARG)
    tfiles = {"pil_probe.c": src, **_board_files()}
    tb = compile_c(TARGET_CC, tfiles, list(TARGET_FLAGS) + ["-DSMCGEN_PIL_TARGET"], "exe", list(TARGET_LINK), name="pil_probe")
    hb = compile_c(HOST_CC, {"pil_probe.c": src}, list(HOST_FLAGS), "exe", ["-lm"], name="pilhost_probe")
    res = {}
    inputs = {"pil_probe_in.bin": args.tobytes()}
    _, tout, _ = _run_in_dir(qemu_command(tb.output), inputs, ["pil_probe_out.bin"], timeout, "target libm probe")
    _, hout, _ = _run_in_dir([str(hb.output)], inputs, ["pil_probe_out.bin"], timeout, "host libm probe")
    rt = np.frombuffer(tout.get("pil_probe_out.bin", b""), dtype="<f4")
    rh = np.frombuffer(hout.get("pil_probe_out.bin", b""), dtype="<f4")
    if len(rt) != len(args) or len(rh) != len(args):
        raise PilError(f"pil: libm probe returned {len(rt)} (target) and {len(rh)} (host) results for {len(args)} arguments")
    d = ulp_distance(rh, rt)
    diff = rh.view("<u4") != rt.view("<u4")
    for i, f in enumerate(functions):
        sel = args["fn"] == i
        bad = np.flatnonzero(sel & diff)
        e = {"arguments": int(sel.sum()), "results_differ": int(bad.size), "max_ulp": int(d[bad].max()) if bad.size else 0}
        if bad.size:
            j = bad[int(np.argmax(d[bad]))]
            a = [float(args["a"][j])] + ([float(args["b"][j])] if LIBM_FLOAT[f] == 2 else [])
            e["worst"] = {"args": [float.hex(x) for x in a], "args_decimal": [repr(x) for x in a],
                          "host": float.hex(float(rh[j])), "target": float.hex(float(rt[j]))}
        res[f] = e
    return res


# --- comparison ----------------------------------------------------------------------------------
def _ordered(x: np.ndarray) -> np.ndarray:
    i = np.ascontiguousarray(x, dtype="<f4").view("<i4").astype(np.int64)
    return np.where(i < 0, -(i & 0x7FFFFFFF), i)


def ulp_distance(a, b) -> np.ndarray:
    """Number of float32 values between ``a`` and ``b`` (0 for equal values, +0/-0 and two NaNs;
    ``2**32`` when exactly one is NaN)."""
    a = np.asarray(a, dtype=np.float32)
    b = np.asarray(b, dtype=np.float32)
    d = np.abs(_ordered(a) - _ordered(b))
    na, nb = np.isnan(a), np.isnan(b)
    d = np.where(na & nb, 0, d)
    return np.where(na ^ nb, 1 << 32, d)


def compare(host: Run, target: Run, names: Sequence[str], reference: Run | None = None) -> dict:
    """Per output: max ulp distance, max absolute difference and the same in ulps of the output's full
    scale (max |host output|), steps that differ, first differing step; status agreement.

    With ``reference`` (the double build on the same inputs), also the float build's own rounding
    envelope per output: max |host float - double| (``float_envelope``, over steps where both are
    finite) and the absolute bound of :func:`verdict`, ``bound_abs`` = max(envelope,
    :data:`OUTPUT_FULLSCALE_BOUND` ulps of the full scale)."""
    d = ulp_distance(host.out, target.out)
    bits = host.out.view("<u4") != target.out.view("<u4")
    per = {}
    with np.errstate(invalid="ignore", over="ignore"):
        dv = np.abs(host.out.astype(float) - target.out.astype(float))
    for j, n in enumerate(names):
        bad = np.flatnonzero(bits[:, j])
        hj = host.out[:, j]
        fin = np.isfinite(hj)
        scale = float(np.max(np.abs(hj[fin]))) if fin.any() else 0.0
        unit = float(np.spacing(np.float32(scale))) if scale > 0 else float(np.finfo(np.float32).smallest_subnormal)
        fs = float(np.nanmax(dv[:, j])) / unit if bad.size else 0.0
        per[n] = {"max_ulp": int(d[:, j].max()), "max_abs": float(np.nanmax(dv[:, j])) if bad.size else 0.0,
                  "max_fullscale_ulp": fs if np.isfinite(fs) else float("inf"),
                  "full_scale": scale, "steps_differing": int(bad.size), "first_step": int(bad[0]) if bad.size else None}
        floor = OUTPUT_FULLSCALE_BOUND * unit
        if reference is not None:
            r = reference.out[:, j]
            ok = fin & np.isfinite(r)
            env = float(np.max(np.abs(hj[ok].astype(float) - r[ok]))) if ok.any() else 0.0
            per[n]["float_envelope"] = env
            per[n]["bound_abs"] = max(env, floor)
        else:
            per[n]["bound_abs"] = floor
    sbad = np.flatnonzero(host.status != target.status)
    first = np.flatnonzero(bits.any(axis=1))
    return {"outputs": per, "bit_identical": bool(not bits.any() and not sbad.size),
            "status_mismatches": int(sbad.size), "first_status_mismatch": int(sbad[0]) if sbad.size else None,
            "first_differing_step": int(first[0]) if first.size else None,
            "non_ok_steps": int(np.count_nonzero(target.status != 0))}


def compare_traces(host: np.ndarray, target: np.ndarray, functions: Sequence[str]) -> dict:
    """Walk two libm call traces together up to the first call whose step, function or arguments differ.

    Returns, per function, the calls compared and those with equal arguments but different results
    (with the max ulp and the first such call), and the first such call overall: the libm function
    that makes the two builds diverge (``None`` when every compared result agrees).
    """
    n = min(len(host), len(target))
    key = ("step", "fn", "a", "b")
    same = np.ones(n, dtype=bool)
    for k in key:
        hk, tk = host[k][:n], target[k][:n]
        same &= (hk.view("<u4") == tk.view("<u4")) if hk.dtype.kind == "f" else (hk == tk)
    stop = int(np.argmin(same)) if not same.all() else n
    h, t = host[:stop], target[:stop]
    rd = ulp_distance(h["r"], t["r"])
    rbits = h["r"].view("<u4") != t["r"].view("<u4")
    per = {}
    for i, f in enumerate(functions):
        sel = h["fn"] == i
        bad = np.flatnonzero(sel & rbits)
        per[f] = {"calls": int(sel.sum()), "results_differ": int(bad.size), "max_ulp": int(rd[bad].max()) if bad.size else 0}
        if bad.size:
            j = bad[0]
            per[f]["first"] = _call(h[j], t[j], f)
    firsts = np.flatnonzero(rbits)
    first = _call(h[firsts[0]], t[firsts[0]], functions[h["fn"][firsts[0]]]) if firsts.size else None
    return {"calls_compared": stop, "calls_host": int(len(host)), "calls_target": int(len(target)),
            "functions": per, "first_difference": first}


def _call(h, t, f: str) -> dict:
    args = [float(h["a"])] + ([float(h["b"])] if LIBM_FLOAT[f] == 2 else [])
    return {"function": f, "step": int(h["step"]), "args": [float.hex(a) for a in args],
            "args_decimal": [repr(a) for a in args], "host": float.hex(float(h["r"])), "target": float.hex(float(t["r"])),
            "ulp": int(ulp_distance(h["r"], t["r"]).ravel()[0])}


def _same(a: Run, b: Run) -> bool:
    return bool(np.array_equal(a.out.view("<u4"), b.out.view("<u4")) and np.array_equal(a.status, b.status))


def diagnose_libm(prog: Program, W, functions: Sequence[str], timeout: float = 600.0) -> dict:
    """Find the libm function(s) that make the target and host outputs differ.

    Three checks on builds whose float libm calls are wrapped (``-Wl,--wrap=F``):

    * trace: every call (step, function, arguments, result) on both; the first call with equal
      arguments and different results names the function where the two runs part;
    * probe: newlib and glibc evaluated on every argument either run passed (:func:`libm_probe`);
    * replay: the host rerun with the target's recorded results for all traced functions, then for
      every function but one that differs; bit-identical outputs then prove that libm explains the
      whole difference (``explained_by_libm``), and a function without which they are not is one
      the difference needs (``necessary``).

    Parameters
    ----------
    prog : Program
        The PIL program.
    W : array (N, n_in)
        The inputs of the run.
    functions : sequence of str
        Float libm functions to trace (names in :data:`LIBM_FLOAT`; others are ignored).
    timeout : float
        Seconds allowed for each run.
    """
    fns = [f for f in functions if f in LIBM_FLOAT]
    if not fns:
        return {"traced": [], "calls_compared": 0, "functions": {}, "first_difference": None, "probe": {},
                "replay": {}, "explained_by_libm": False, "necessary": []}
    W = _inputs(W, len(prog.inputs))
    no = len(prog.outputs)
    tb = build_target(prog, fns)
    he, _ = build_host(prog, fns)
    rt = run_target(tb.elf, W, no, timeout, traced=True)
    rh = run_host(he, W, no, timeout, traced=True)
    res = compare_traces(rh.trace, rt.trace, fns)
    res["traced"] = fns
    res["probe"] = libm_probe(fns, np.concatenate([rh.trace, rt.trace]), timeout)
    replay = {}
    differing = [f for f in fns if res["probe"][f]["results_differ"]]
    for name, repl in [("all", fns)] + [(f, [g for g in fns if g != f]) for f in differing]:
        hr, _ = build_host(prog, fns, replaced=repl)
        r = run_host(hr, W, no, timeout, replay=rt.trace)
        replay[name] = {"replaced": list(repl), "bit_identical": _same(r, rt) and r.replay_misses == 0,
                        "argument_mismatches": r.replay_misses}
    res["replay"] = replay
    res["explained_by_libm"] = replay["all"]["bit_identical"]
    # f is necessary when the target's results of every other function do not reproduce the target
    res["necessary"] = [f for f in differing if res["explained_by_libm"] and not replay[f]["bit_identical"]]
    return res


# --- the whole check -----------------------------------------------------------------------------
# The bound.  Basic float operations are correctly rounded on both machines, so everything the
# generated C computes itself is bit-identical (0 ulp).  Where newlib and glibc round a libm result
# differently, the check requires (1) the replay proof that libm explains the whole difference,
# (2) LIBM_ULP_BOUND: the two libraries differ by at most 1 ulp on every argument the runs passed
# (assumed: one library rounds almost correctly, within 0.5 ulp plus a little, and the other within
# 1 ulp of the exact value; two such results are at most one float32 step apart, and a larger gap
# means one of them is inaccurate there; measured: expf and powf are never more than 1 ulp apart on
# the proposed laws' runs), and (3) every output's max
# |target - host| within the float build's own rounding envelope, max |host float - host double|
# on the same inputs, or within OUTPUT_FULLSCALE_BOUND = 64 float32 ulps of its full scale (max
# |output| of the host run; the 64-epsilon allowance of tests/test_c_float.py) when that is larger.
# A 1-ulp libm difference is one rounding among the thousands a float step makes; the law's
# dynamics may amplify it (an adaptive or learning state integrates it), but no further than they
# amplify float32 rounding itself, which the envelope measures.  A target beyond it fails, and the
# report says which libm call started the difference.
LIBM_ULP_BOUND = 1
OUTPUT_FULLSCALE_BOUND = 64.0


@dataclass
class PilReport:
    law: str
    steps: int
    comparison: dict
    insns: dict  # mean, max, min per step
    stack_bytes: int
    step_frame: int | None
    image: dict
    law_object: dict
    libm: tuple[str, ...]
    wall_target_s: float
    wall_host_s: float
    diagnosis: dict | None = None
    passed: bool = False
    reasons: list = field(default_factory=list)  # why the bound does not hold
    bound: str = ""
    flags: dict = field(default_factory=dict)  # compiler, linker and QEMU command lines

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def verdict(cmp: dict, diagnosis: dict | None) -> tuple[bool, list[str]]:
    """Whether a comparison holds within the bound (see :data:`LIBM_ULP_BOUND`), and why not.

    Parameters
    ----------
    cmp : dict
        From :func:`compare`.
    diagnosis : dict or None
        From :func:`diagnose_libm` (needed when the outputs are not bit-identical).
    """
    if cmp["bit_identical"]:
        return True, []
    why = []
    if cmp["status_mismatches"]:
        why.append(f"step status differs on {cmp['status_mismatches']} steps (first: step {cmp['first_status_mismatch']})")
    if diagnosis is None:
        return False, why + ["outputs differ and the libm diagnosis was not run"]
    if not diagnosis["explained_by_libm"]:
        why.append("the host with the target's libm results is not bit-identical to the target: "
                   "the difference is not (only) libm")
    for f, e in diagnosis["probe"].items():
        if e["max_ulp"] > LIBM_ULP_BOUND:
            why.append(f"{f}: newlib and glibc differ by {e['max_ulp']} ulp > {LIBM_ULP_BOUND} on arguments of the run")
    for n, e in cmp["outputs"].items():
        if not e["max_abs"] <= e["bound_abs"]:
            env = e.get("float_envelope")
            why.append(f"output {n}: max |target - host| {e['max_abs']:.3g} ({e['max_fullscale_ulp']:.3g} ulps of its full scale) "
                       f"> bound {e['bound_abs']:.3g} (" + (f"float-vs-double envelope {env:.3g}, " if env is not None else "")
                       + f"{OUTPUT_FULLSCALE_BOUND:g} ulps of full scale)")
    return not why, why


BOUND_TEXT = (f"bit-identical (0 ulp) unless newlib and glibc round a libm result differently; then the host rerun with "
              f"the target's libm results must be bit-identical to the target, the two libraries must differ by at most "
              f"{LIBM_ULP_BOUND} ulp on the arguments seen, and every output's max |target - host| must stay within the float "
              f"build's own rounding envelope (max |host float - host double| on the same inputs) or "
              f"{OUTPUT_FULLSCALE_BOUND:g} float32 ulps of its full scale, whichever is larger")


def run_pil(prog: Program, W, timeout: float = 600.0, diagnose: bool = True, reference: Program | None = None) -> PilReport:
    """Build, run on the target and the host, compare; diagnose libm when the outputs differ.

    Parameters
    ----------
    prog : Program
        From :func:`program` or :func:`law_program`.
    W : array (N, n_in)
        Law inputs per step (cast to float32: the float law's input type).
    timeout : float
        Seconds allowed for each run.
    diagnose : bool
        Run :func:`diagnose_libm` when the outputs are not bit-identical.
    reference : Program, optional
        The same law in double (``law_program(law, defaults, "double")``), run on the host on the
        same inputs for the float rounding envelope of the bound; without it only the 64-ulp
        full-scale allowance applies.

    Returns
    -------
    PilReport
        ``passed`` and ``reasons`` from :func:`verdict` (the bound: :data:`BOUND_TEXT`).
    """
    check_tools(True)
    W = _inputs(W, len(prog.inputs))
    tb = build_target(prog)
    he, hlibm = build_host(prog)
    rt = run_target(tb.elf, W, len(prog.outputs), timeout)
    rh = run_host(he, W, len(prog.outputs), timeout)
    rd = None
    if reference is not None:
        if reference.precision != "double" or reference.outputs != prog.outputs or reference.inputs != prog.inputs:
            raise SmcgenError(f"pil: reference {reference.prefix!r} must be the double build of {prog.prefix!r} "
                              "(same inputs and outputs)")
        hd, _ = build_host(reference)
        rd = run_host(hd, W, len(prog.outputs), timeout, precision="double")
    cmp = compare(rh, rt, prog.outputs, rd)
    ins = rt.insns
    if ins.max() >= MAX_STEP_INSNS:
        raise PilError(f"pil: a step took {int(ins.max())} instructions, beyond the {MAX_STEP_INSNS} SysTick can count")
    rep = PilReport(prog.prefix, int(W.shape[0]), cmp,
                    {"mean": float(ins.mean()), "max": int(ins.max()), "min": int(ins.min())},
                    rt.stack, tb.step_frame, tb.image, tb.law, tb.libm, rt.wall_s, rh.wall_s, bound=BOUND_TEXT,
                    flags={"target": " ".join(TARGET_FLAGS + TARGET_LINK), "host": " ".join(HOST_FLAGS),
                           "qemu": " ".join(qemu_command(Path("app.elf")))})
    if not cmp["bit_identical"] and diagnose:
        rep.diagnosis = diagnose_libm(prog, W, sorted(set(tb.libm) | set(hlibm)), timeout)
    rep.passed, rep.reasons = verdict(cmp, rep.diagnosis)
    return rep
