"""``smcgen bench``: time per control step, fractional-memory scaling, compiled closed loops, sweeps.

Every timing is measured on this machine in one run and reported, never asserted (shared machines
are noisy: compare the ratios measured in the same run).  Method:

* **smcgen C** -- the generated law (``law_sources``, double and float) with a timing harness,
  compiled by :func:`smcgen.cbuild.compiler.compile_shared` (``-O2 -ffp-contract=off -fno-fast-math``);
* **CasADi C** -- ``casadi.CodeGenerator`` output of the *same* symbolic step function
  (``Law.step_function``), compiled with the same optimisation flags and called through the same
  kind of harness: the state is double-buffered (``z`` in, ``z_next`` out, pointers swapped), so
  neither side copies more than its generated code does;
* **Python reference** -- ``Law.step_function(z, w, p)`` through CasADi's Python interface, the
  state kept as a CasADi DM between calls.

Both C sides see the same input sequence (the law's inputs recorded from a closed-loop run of its
first scene, or seeded random inputs), the same parameter values, and alternate in rounds; each
figure is the median over many batches of the mean time per step within a batch.
"""
from __future__ import annotations

import ctypes
import functools
import io
import json
import math
import os
import platform
import pstats
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from pathlib import Path

import casadi as ca
import numpy as np

from smcgen.cbuild.compiler import EXACT_FLAGS, OPT_FLAGS, compile_shared, find_compiler, tool_version
from smcgen.cbuild.compiled import CompiledLoop, compiled, run_c
from smcgen.codegen.generate import closed_loop_source, environment, law_prefix, law_sources, plant_sources, ring_slots
from smcgen.core.benchmark import CaseBenchmark, LawEdit
from smcgen.core.diskcache import write_atomic
from smcgen.core.reproduce import host_record
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.tables import dump_json
from smcgen.core.simulate import ClosedLoop
from smcgen.laws.blocks.gl import gl_weights
from smcgen.laws.blocks.oustaloup import oustaloup_accuracy
from smcgen.laws.blocks.soe import SOE, soe_fit
from smcgen.laws.probes import FractionalProbe
from smcgen.models.sliding_variable import SlidingVariable
from smcgen.pipeline.params import add_arguments as add_param_arguments
from smcgen.pipeline.params import command_law, law_overrides, parse_sets
from smcgen.pipeline.registry import all_cases, command_cases, find_law, get_case, is_bundled
from smcgen.pipeline.scenes import with_law_params
from smcgen.sweep import benchmark_rate

__all__ = ["DEFAULT_SECTIONS", "README_BEGIN", "README_END", "RUN_LABELS", "SECTION_KEYS", "merge_results", "StepLib", "add_command", "apply_law_edit",
           "bench_law", "broadband_inputs", "case_benchmark", "casadi_lib", "closed_loop_rates", "cmd_bench", "declared_law",
           "law_edit", "machine", "markdown", "parse_options", "measure_libs", "measured_run", "perf_targets", "probe_inputs",
           "profile_run", "profile_text", "python_step_ns", "readme_section", "recorded_inputs", "repo_root",
           "run_bench", "run_wall", "scaling_gl", "scaling_oustaloup", "scaling_soe", "smcgen_lib", "soe_law_rows",
           "soe_laws", "soe_probe_error", "splice_readme", "sweep_rate", "targets", "targets_markdown"]


# --- libraries ---------------------------------------------------------------------------------
@dataclass
class StepLib:
    label: str
    lib: ctypes.CDLL
    casadi: bool
    nw: int
    z0: np.ndarray | None = None
    p: np.ndarray | None = None
    compile_s: float = 0.0
    n_operations: int = 0
    n_loads: int = 0
    n_stores: int = 0
    code_lines: int = 0
    state_bytes: int = 0  # sizeof(<law>_state_t) (smcgen libraries)

    def run(self, W: np.ndarray, batch: int, reps: int) -> np.ndarray:
        W = np.ascontiguousarray(W, dtype=float)
        ns = np.zeros(reps)
        chk = ctypes.c_double(0.0)
        dp = ctypes.POINTER(ctypes.c_double)
        args = [W.ctypes.data_as(dp), ctypes.c_long(W.shape[0]), ctypes.c_long(batch), ctypes.c_long(reps),
                ns.ctypes.data_as(dp), ctypes.byref(chk)]
        if self.casadi:
            z0 = np.ascontiguousarray(self.z0 if self.z0.size else np.zeros(1))
            p = np.ascontiguousarray(self.p if self.p.size else np.zeros(1))
            args += [z0.ctypes.data_as(dp), p.ctypes.data_as(dp)]
        if self.lib.bench_run(*args) != 0:
            raise SmcgenError(f"bench {self.label}: harness allocation failed")
        return ns


def _count_lines(files) -> int:
    return sum(t.count("\n") for n, t in files.items() if n.endswith(".c"))


def smcgen_lib(law: Law, precision: str = "double", ring_buffers: bool = True, tag: str = "",
               defaults: dict | None = None) -> StepLib:
    gen = law_sources(law, precision, ring_buffers=ring_buffers, defaults=defaults or None)
    prefix = law_prefix(law, precision)
    files = dict(gen.files)
    files["bench_harness.c"] = environment().get_template("bench/smcgen.c.jinja").render(
        prefix=prefix, real=precision, nw=law.nw, out0=law.outputs[0].name)
    t0 = time.perf_counter()
    path = compile_shared(files, f"bench_{prefix}{tag}")
    dt = time.perf_counter() - t0
    lib = ctypes.CDLL(str(path))
    lib.bench_run.restype = ctypes.c_int
    lib.bench_state_size.restype = ctypes.c_long
    return StepLib(f"smcgen {precision}", lib, False, law.nw, compile_s=dt, n_operations=gen.n_operations,
                   n_loads=gen.n_loads, n_stores=gen.n_stores, code_lines=_count_lines(gen.files),
                   state_bytes=int(lib.bench_state_size()))


def casadi_lib(law: Law, values=None) -> StepLib:
    """CasADi's own C for ``law.step_function``, same optimisation flags as smcgen's."""
    f = law.step_function
    fname = f.name()
    cg = ca.CodeGenerator(fname + ".c", {"with_header": False, "casadi_real": "double"})
    cg.add(f)
    src = cg.dump()
    files = {fname + ".c": src,
             "bench_harness.c": environment().get_template("bench/casadi.c.jinja").render(
                 fname=fname, nz=max(law.nz, 1), nw=law.nw, nout=max(law.nout, 1))}
    t0 = time.perf_counter()
    path = compile_shared(files, f"bench_casadi_{fname}", strict=False)
    dt = time.perf_counter() - t0
    lib = ctypes.CDLL(str(path))
    lib.bench_run.restype = ctypes.c_int
    values = law.resolve() if values is None else values
    nz_next = f.nnz_out(1)
    n_ops = sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST))
    n_in = sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) == ca.OP_INPUT)
    return StepLib("CasADi C", lib, True, law.nw, law.initial_state(values), law.pvec(values), dt, n_ops, n_in,
                   f.nnz_out(0) + nz_next, src.count("\n"))


def python_step_ns(law: Law, W: np.ndarray, reps: int = 2000, values=None) -> float:
    f = law.step_function
    values = law.resolve() if values is None else values
    z = ca.DM(law.initial_state(values))
    p = ca.DM(law.pvec(values))
    Wd = [ca.DM(w) for w in W[: min(len(W), reps)]]
    ts = []
    for k in range(reps):
        t0 = time.perf_counter_ns()
        out, z = f(z, Wd[k % len(Wd)], p)
        ts.append(time.perf_counter_ns() - t0)
    return float(statistics.median(ts))


# --- inputs ------------------------------------------------------------------------------------
def recorded_inputs(case, key: str, n: int = 4000, seed: int = 0, law_params: dict | None = None) -> tuple[np.ndarray, str]:
    """The law's input sequence from the first ``n`` samples of its first scene (generated C loop;
    ``law_params`` replaces some of the law's parameters)."""
    law = case.law(key)
    for sc in case.scenarios():
        if key not in sc.laws or sc.law_options.get(key):
            continue
        cl = with_law_params(sc.closed_loop(case, key), law_params).truncated(n)
        N = cl.N
        r = run_c(cl)
        cols = []
        for s in law.inputs:
            if s.name in r.measurement_names:
                cols.append(r.y[:, r.measurement_names.index(s.name)])
            else:
                cols.append(r.exo[s.name])
        W = np.column_stack(cols)
        ok = np.isfinite(W).all(axis=1) & np.isfinite(r.out).all(axis=1)
        k = int(np.argmin(ok)) if not ok.all() else N
        if k >= 50:
            return W[:k], f"{case.key}:{sc.key}, first {k} samples"
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, law.nw)), f"seeded normal inputs ({n})"


# --- measurements ------------------------------------------------------------------------------
def _timed_rounds(libs: dict[str, StepLib], W: np.ndarray, batch: int, reps: int, rounds: int) -> dict[str, float]:
    """Median ns per step of each library; the libraries alternate in ``rounds`` rounds."""
    samples: dict[str, list[float]] = {k: [] for k in libs}
    for _ in range(rounds):
        for k, lib in libs.items():
            samples[k] += lib.run(W, batch, reps).tolist()
    return {k: float(np.median(v)) for k, v in samples.items()}


def _batch_for(est_ns: float, target_ns: float = 2e5) -> int:
    return int(min(20000, max(50, target_ns / max(est_ns, 1.0))))


def measure_libs(libs: dict[str, StepLib], W: np.ndarray, quick: bool = False) -> dict[str, float]:
    probe = {k: float(np.median(lib.run(W, 200, 3))) for k, lib in libs.items()}
    batch = _batch_for(max(probe.values()))
    reps, rounds = (20, 3) if quick else (60, 5)
    return _timed_rounds(libs, W, batch, reps, rounds)


def bench_law(case, entry, quick: bool = False, python: bool = True, law_params: dict | None = None) -> dict:
    """Step times of one law; ``law_params`` (``--params`` / ``--set``) replace some of its parameters
    (the C defaults, the CasADi and Python parameter vectors and the recorded inputs' closed loop)."""
    law = entry.factory()
    values = law.resolve(law_params)
    W, src = recorded_inputs(case, entry.key, 2000 if quick else 4000, law_params=law_params)
    libs = {"double": smcgen_lib(law, "double", defaults=law_params), "float": smcgen_lib(law, "float", defaults=law_params),
            "casadi": casadi_lib(law, values)}
    ns = measure_libs(libs, W, quick)
    py = python_step_ns(law, W, 300 if quick else 2000, values) if python else float("nan")
    L = law.options.get("L")
    frac = law.options.get("fractional", "gl")
    frac = frac if isinstance(frac, str) else repr(frac)
    return {
        "case": case.key, "law": entry.key, "label": entry.label, "proposed": bool(entry.proposed), "Ts": law.Ts,
        "memory_L": L, "fractional": frac, "nz": law.nz, "ring_slots": ring_slots(law),
        "ops": libs["double"].n_operations, "loads": libs["double"].n_loads, "stores_smcgen": libs["double"].n_stores,
        "stores_casadi": libs["casadi"].n_stores,
        "ns_smcgen_double": ns["double"], "ns_smcgen_float": ns["float"], "ns_casadi": ns["casadi"], "ns_python": py,
        "state_bytes": libs["double"].state_bytes,
        "ratio_smcgen_casadi": ns["double"] / ns["casadi"],
        "compile_s": {k: v.compile_s for k, v in libs.items()}, "inputs": src,
        "fraction_of_Ts": ns["double"] * 1e-9 / law.Ts,
        "parameters": dict(law_params or {}),
    }


# --- fractional-operator scaling ----------------------------------------------------------------
def probe_inputs(n: int = 4000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-4
    return (np.sin(2 * math.pi * 5 * t) + 0.1 * rng.normal(size=n))[:, None]


def scaling_gl(Ls=(10, 100, 1000, 10000), quick: bool = False, casadi: bool = True) -> list[dict]:
    W = probe_inputs()
    rows = []
    for L in Ls:
        law = FractionalProbe(1e-4, L=int(L))
        libs = {"ring": smcgen_lib(law, "double", tag=f"_L{L}"),
                "shift": smcgen_lib(law, "double", ring_buffers=False, tag=f"_L{L}_shift")}
        if casadi:
            libs["casadi"] = casadi_lib(law)
        ns = measure_libs(libs, W, quick)
        rows.append({"L": int(L), "ops": libs["ring"].n_operations, "ns_smcgen_ring": ns["ring"],
                     "ns_smcgen_shift": ns["shift"], "ns_casadi": ns.get("casadi", float("nan")),
                     "compile_s_ring": libs["ring"].compile_s})
    xs = np.array([r["L"] for r in rows], dtype=float)
    for key in ("ns_smcgen_ring", "ns_smcgen_shift", "ns_casadi"):
        ys = np.array([r[key] for r in rows])
        if np.all(np.isfinite(ys)) and len(xs) >= 2:
            slope, icpt = np.polyfit(xs, ys, 1)
            for r in rows:
                r[key.replace("ns_", "fit_slope_ns_per_L_")] = float(slope)
                r[key.replace("ns_", "fit_intercept_ns_")] = float(icpt)
    return rows


def scaling_oustaloup(Ns=(2, 4, 6, 8, 12), quick: bool = False) -> list[dict]:
    W = probe_inputs()
    rows = []
    for N in Ns:
        law = FractionalProbe(1e-4, fractional="oustaloup", N=int(N))
        libs = {"smcgen": smcgen_lib(law, "double", tag=f"_N{N}"), "casadi": casadi_lib(law)}
        ns = measure_libs(libs, W, quick)
        acc = oustaloup_accuracy(0.5, int(N), law.options["band"], 1e-4)
        rows.append({"N": int(N), "ops": libs["smcgen"].n_operations, "nz": law.nz, "ns_smcgen": ns["smcgen"],
                     "ns_casadi": ns["casadi"], **acc})
    return rows


def broadband_inputs(n: int = 100_000, Ts: float = 1e-4, seed: int = 0) -> np.ndarray:
    """Sines at 2, 17, 130 and 900 Hz (amplitudes 1, 0.5, 0.3, 0.2) plus white noise (std 0.1), seeded."""
    rng = np.random.default_rng(seed)
    t = Ts * np.arange(n)
    u = sum(A * np.sin(2 * math.pi * f * t + ph) for A, f, ph in ((1.0, 2.0, 0.3), (0.5, 17.0, 1.1), (0.3, 130.0, 2.0),
                                                                   (0.2, 900.0, 0.7)))
    return u + 0.1 * rng.standard_normal(n)


def soe_probe_error(order: float, L: int | None, spec, n: int = 100_000, Ts: float = 1e-4) -> dict:
    """The SOE-GL probe (generated C) on :func:`broadband_inputs` against the exact GL sum
    (``numpy.convolve`` with ``gl_weights`` over the ``L`` window, or over the whole history for
    ``L = None``): ``err_rms`` = max_k |y_soe - y_gl| / RMS(y_gl), ``err_max`` = the same over max |y_gl|."""
    law = FractionalProbe(Ts, order=order, L=int(L) if L else 1000, fractional=spec)
    u = broadband_inputs(n, Ts)
    cl = ClosedLoop(law, SlidingVariable(), n, {"u": u}, dist=np.zeros((n, 1)), x0=[0.0], n_sub=1)
    y = run_c(cl).out[:, 0]
    gl = np.convolve(u, gl_weights(order, int(L) if L else n))[:n] * Ts ** (-order)
    err = float(np.max(np.abs(y - gl)))
    return {"err_rms": err / float(np.sqrt(np.mean(gl**2))), "err_max": err / float(np.max(np.abs(gl))),
            "state_bytes": int(compiled(cl).lib.smcgen_state_size()), "law": law}


def scaling_soe(orders=(0.3, 0.5, 0.9, -0.5), Ls=(100, 1000, 10000, None), n: int = 100_000, quick: bool = False,
                J0: int = 16, tol: float = 1e-7) -> list[dict]:
    """SOE-GL operator (:mod:`smcgen.laws.blocks.soe`): per order and memory (``None`` = infinite),
    the fitted ``M``, the weight error (S6), the output error of :func:`soe_probe_error` over ``n``
    broadband samples, ns per step of the generated C beside GL of the same window, and
    ``sizeof(state_t)`` of the probe (delay line as a mirrored ring buffer + accumulators + held output)."""
    W = probe_inputs()
    rows = []
    for a in orders:
        for L in Ls:
            spec = SOE(J0=J0, tol=tol, memory="window" if L else "infinite")
            fit = soe_fit(float(a), J0, L, tol, spec.horizon, spec.M_max)
            acc = soe_probe_error(float(a), L, spec, n)
            tag = f"_soe_a{a}_L{L}".replace(".", "p").replace("-", "m")
            libs = {"soe": smcgen_lib(acc["law"], "double", tag=tag)}
            if L:
                libs["gl"] = smcgen_lib(FractionalProbe(1e-4, order=a, L=int(L)), "double", tag=tag + "_gl")
            ns = measure_libs(libs, W, quick)
            rows.append({"order": float(a), "L": L if L else "inf", "J0": J0, "M": fit.M, "tol": tol,
                         "weight_rel_err": fit.max_rel_err, "out_err_rms": acc["err_rms"], "out_err_max": acc["err_max"],
                         "n_samples": n, "ns_soe": ns["soe"], "ns_gl": ns.get("gl", float("nan")),
                         "state_bytes": acc["state_bytes"]})
    return rows


def case_benchmark(case) -> CaseBenchmark:
    """What ``case`` declares for the bench (its ``benchmark`` attribute; an empty declaration when it has none)."""
    bench = getattr(case, "benchmark", None)
    if bench is None:
        return CaseBenchmark()
    if not isinstance(bench, CaseBenchmark):
        raise SmcgenError(f"case study {case.key}: benchmark = {bench!r} violates benchmark a "
                          "smcgen.core.benchmark.CaseBenchmark or None")
    return bench


def declared_law(case, key: str | None) -> str:
    """The law key a declaration of ``case`` names (``None``: the case's proposed law)."""
    if key is not None:
        return case.entry(key).key
    entry = next((e for e in case.law_entries() if e.proposed), None)
    if entry is None:
        raise SmcgenError(f"case study {case.key}: its benchmark declaration names the proposed law, but no law is proposed")
    return entry.key


def soe_laws(cases=None) -> list[tuple[str, str]]:
    """``(case key, law key)`` of every law the case studies (default: the registered ones) declare
    for the SOE-GL rows (:class:`smcgen.core.benchmark.SOELaw`), in case order."""
    cases = all_cases() if cases is None else cases
    return [(c.key, declared_law(c, s.law)) for c in cases.values() for s in case_benchmark(c).soe_laws]


def soe_law_rows(quick: bool = False, laws=None) -> list[dict]:
    """Laws whose fractional operators are GL by default (``laws``: ``(case key, law key)``, default
    :func:`soe_laws`), with the SOE-GL operator instead (infinite memory and the law's window ``L``)
    beside the default: ns per step (double, float, CasADi C), the law's state bytes, and, for a law
    with one fractional operator (its :class:`~smcgen.core.benchmark.SOELaw` gives one order), the
    operator's own state (``sizeof(state_t)`` of the :class:`FractionalProbe` with the same order and
    operator: the operator's state plus one held output)."""
    rows = []
    for case_key, key in (soe_laws() if laws is None else laws):
        case = get_case(case_key)
        entry = case.entry(key)
        decl = next(s for s in case_benchmark(case).soe_laws if declared_law(case, s.law) == key)
        for label, spec in (("gl", "gl"), ("soe_infinite", SOE(memory="infinite")), ("soe_window", SOE(memory="window"))):
            e = dc_replace(entry, factory=functools.partial(entry.factory, fractional=spec))
            r = bench_law(case, e, quick, python=False)
            law = e.factory()
            L = int(law.options["L"])
            r.update({"operator": label, "L": L})
            orders = [float(a) for a in decl.orders(law)]
            if len(orders) == 1:
                probe = FractionalProbe(law.Ts, order=orders[0], L=L, fractional=spec)
                r.update({"order": orders[0], "operator_state_bytes": smcgen_lib(probe, "double", tag=f"_state_{label}").state_bytes})
            if label != "gl":
                fits = [soe_fit(a, spec.J0, L if spec.memory == "window" else None, spec.tol, spec.horizon, spec.M_max) for a in orders]
                r.update({"M": max(f.M for f in fits), "J0": spec.J0, "tol": spec.tol, "memory": spec.memory})
            rows.append(r)
    return rows


# --- smcgen run: fresh clone, cold and warm caches, and its profile -----------------------------
def _proc_tree(pid: int) -> list[int]:
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                ppid = int(Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d))
    out = [pid]
    i = 0
    while i < len(out):
        out += kids.get(out[i], [])
        i += 1
    return out


def _rss_pss_kb(pid: int) -> tuple[int, int]:
    rss = pss = 0
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Rss:"):
                rss = int(line.split()[1])
            elif line.startswith("Pss:"):
                pss = int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return rss, pss


def measured_run(cmd: list[str], env: dict, cwd: str | None = None, interval: float = 0.1) -> dict:
    """Run ``cmd``; wall time, CPU time (user + system of the process and its descendants, from
    ``wait4``) and memory sampled every ``interval`` s from ``/proc``: the peak of the summed PSS of
    the process tree (shared pages counted once), the peak summed RSS, the largest single RSS and
    ``ru_maxrss`` (the largest process, kernel's count)."""
    load = os.getloadavg()
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak_pss = peak_rss = peak_one = 0
    stop = threading.Event()

    def sample():
        nonlocal peak_pss, peak_rss, peak_one
        while not stop.is_set():
            mem = [_rss_pss_kb(q) for q in _proc_tree(p.pid)]
            peak_rss = max(peak_rss, sum(m[0] for m in mem))
            peak_pss = max(peak_pss, sum(m[1] for m in mem))
            peak_one = max([peak_one] + [m[0] for m in mem])
            stop.wait(interval)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    stop.set()
    th.join()
    return {"wall_s": time.perf_counter() - t0, "cpu_s": ru.ru_utime + ru.ru_stime, "exit": p.returncode,
            "peak_pss_tree_mb": peak_pss / 1024, "peak_rss_tree_mb": peak_rss / 1024, "peak_rss_process_mb": peak_one / 1024,
            "maxrss_mb": ru.ru_maxrss / 1024, "load_before": load, "stderr_tail": err[-2000:] if p.returncode else ""}


def repo_root() -> Path | None:
    """The git work tree smcgen runs from (None for an installed copy)."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / ".git").exists() and (root / "pyproject.toml").is_file() else None


def law_edit(cases=None) -> LawEdit | None:
    """The edit of "one law edited": the first :class:`~smcgen.core.benchmark.LawEdit` the case studies
    (default: the registered ones) declare, applied to the fresh clone between the warm run and the third run."""
    cases = all_cases() if cases is None else cases
    return next((b.law_edit for c in cases.values() if (b := case_benchmark(c)).law_edit is not None), None)


def apply_law_edit(root: Path, edit: LawEdit) -> None:
    """Apply ``edit`` to the source file ``root / edit.path`` (a fresh clone's); its text to replace
    must occur exactly once there."""
    path = root / edit.path
    text = path.read_text() if path.is_file() else ""
    if text.count(edit.old) != 1:
        raise SmcgenError(f"bench run: {edit.path} contains {edit.old!r} {text.count(edit.old)} times, not once; "
                          f"update the LawEdit of law {edit.law}")
    path.write_text(text.replace(edit.old, edit.new))


RUN_LABELS = ("cold_cache", "warm_cache", "law_edited")


def run_wall(out_dir: str, fresh_clone: bool = True) -> dict:
    """``smcgen run`` end to end in a new process: cold caches (empty ``SMCGEN_CACHE`` and matplotlib
    cache), then a rerun with nothing changed (every section reused from the result cache), then, in a
    fresh clone, a rerun after editing one law's gain default (:func:`law_edit`: only that law's
    sections are computed; no such run when no case declares an edit).  With ``fresh_clone`` (and a git work tree), in a fresh
    ``git clone`` of the committed HEAD with its own virtual environment (``pip install -e`` of the
    clone and its ``smcgen`` script, as the README's quick start; the installation is timed apart), so the run sees exactly what a new user sees; otherwise with this
    interpreter.  Each run: :func:`measured_run` figures and the per-case wall times of the report."""
    res: dict = {"load_before": os.getloadavg(), "machine": machine()}
    edit = law_edit()
    if edit is not None:
        res["law_edit"] = {"law": edit.law, "path": edit.path, "param": edit.param, "before": edit.before, "after": edit.after}
    with tempfile.TemporaryDirectory(prefix="smcgen-bench-run-") as tmp:
        tmp = Path(tmp)
        root = repo_root()
        cwd, py = None, sys.executable
        if fresh_clone and root is not None:
            clone = tmp / "clone"
            subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", str(root), str(clone)], check=True)
            head = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
            subprocess.run([sys.executable, "-m", "venv", str(tmp / "venv")], check=True)
            py = str(tmp / "venv" / "bin" / "python")
            t0 = time.perf_counter()
            # as the README's quick start: an editable install of the clone, then the `smcgen` script
            pip = subprocess.run([py, "-m", "pip", "install", "-q", "-e", str(clone)], capture_output=True, text=True)
            if pip.returncode != 0:
                raise SmcgenError(f"bench run: pip install of the fresh clone failed: {pip.stderr[-500:]}")
            res.update({"fresh_clone": True, "commit": head, "install_s": time.perf_counter() - t0})
            cwd = str(clone)
        else:
            res["fresh_clone"] = False
        env = dict(os.environ, SMCGEN_CACHE=str(tmp / "cache"), MPLCONFIGDIR=str(tmp / "mpl"))
        env.pop("SMCGEN_PROFILE", None)
        for label in RUN_LABELS:
            if label == "law_edited":
                if not cwd or edit is None:  # the edit is made to a clone, never to this working tree
                    continue
                apply_law_edit(Path(cwd), edit)
            out = str(tmp / "report") if fresh_clone else out_dir
            cmd = [str(Path(py).parent / "smcgen")] if cwd else [py, "-m", "smcgen"]
            r = measured_run(cmd + ["run", "--out", out, "--quiet"], env, cwd)
            if r["exit"] != 0:  # a failed run measures nothing
                raise SmcgenError(f"bench run: `smcgen run` ({label.replace('_', ' ')}) exited {r['exit']}: "
                                  + (r["stderr_tail"].strip().splitlines() or ["no message"])[-1])
            try:  # per case study, as the report states them
                summ = json.loads((Path(out) / "summary.json").read_text())
                r["cases_s"] = {k: v.get("wall_s") for k, v in summ.get("cases", {}).items()}
                recs = [rec for v in summ.get("cases", {}).values() for rec in v.get("sections", [])]
                recs += summ.get("chattering_sections", [])  # the switching table's sections, one per law
                r["sections_computed"] = sum(rec["status"] == "computed" for rec in recs)
                r["sections_reused"] = sum(rec["status"] == "reused" for rec in recs)
            except (OSError, ValueError):
                pass
            res[label] = r
            res[label + "_s"] = r["wall_s"]
            res[label + "_exit"] = r["exit"]
    res["load_after"] = os.getloadavg()
    return res


def profile_run(top: int = 40) -> dict:
    """``smcgen run`` with every task under cProfile (``SMCGEN_PROFILE``), cold then warm caches:
    the tasks' statistics merged (times summed over the worker processes, cProfile's overhead
    included, so only the shares count) as text: time per task kind and case, then the ``top``
    entries by cumulative time."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="smcgen-bench-profile-") as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, SMCGEN_CACHE=str(tmp / "cache"), MPLCONFIGDIR=str(tmp / "mpl"))
        for label in ("cold", "warm"):
            pdir = tmp / f"prof_{label}"
            pdir.mkdir()
            env["SMCGEN_PROFILE"] = str(pdir)
            r = measured_run([sys.executable, "-m", "smcgen", "run", "--out", str(tmp / "report"), "--quiet"], env)
            files = sorted(str(f) for f in pdir.glob("*.prof"))
            per: dict[str, float] = {}
            for f in files:
                kind = Path(f).name.rsplit("-", 2)[0]
                per[kind] = per.get(kind, 0.0) + pstats.Stats(f).total_tt
            buf = io.StringIO()
            if files:
                st = pstats.Stats(*files, stream=buf)
                st.strip_dirs().sort_stats("cumulative").print_stats(top)
            text = re.sub(r"^.*\.prof\n", "", buf.getvalue(), flags=re.M)  # the per-file header lines
            out[label] = {"run": r, "tasks_s": dict(sorted(per.items(), key=lambda kv: -kv[1])), "stats": text.strip()}
    return out


def profile_text(prof: dict, machine_text: str, load: tuple) -> str:
    """One profile (:func:`profile_run` entry) as the committed text file."""
    r = prof["run"]
    lines = ["Command: SMCGEN_PROFILE=DIR SMCGEN_CACHE=<new folder> python -m smcgen run --out <tmp> --quiet "
             "(made by `smcgen bench --sections profile --out benchmarks`)",
             f"Machine: {machine_text}; load average before the run {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}",
             f"Run under cProfile: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU (profiler overhead included: only the shares count)",
             "", "Profiled time per task (summed over tasks and worker processes) [s]:"]
    lines += [f"  {v:8.1f}  {k}" for k, v in prof["tasks_s"].items()]
    lines += ["", prof["stats"], ""]
    return "\n".join(lines)


# --- closed loops ------------------------------------------------------------------------------
def closed_loop_rates(cases, quick: bool = False, laws=None) -> list[dict]:
    """Samples per second of every law's (or each of ``laws``') first scene: Python reference vs
    compiled C closed loop, and the generation + compilation time of each compiled loop (cold cache)."""
    rows = []
    with tempfile.TemporaryDirectory() as cold:
        old = os.environ.get("SMCGEN_CACHE")
        os.environ["SMCGEN_CACHE"] = cold  # cold cache: measure generation + compilation
        try:
            for case in cases.values():
                for entry in case.law_entries():
                    sc = next((s for s in case.scenarios() if entry.key in s.laws), None)
                    if sc is None or (laws and entry.key not in laws):
                        continue
                    cl = sc.closed_loop(case, entry.key)
                    cl = cl.truncated(20000 if quick else 100000)
                    N = cl.N
                    t0 = time.perf_counter()
                    lib = CompiledLoop(cl)  # generation + compilation (cold cache)
                    t_build = time.perf_counter() - t0
                    walls = [lib.run(cl).wall_time for _ in range(3)]
                    clr = cl.truncated(5000 if quick else 20000)
                    Nref = clr.N
                    clr._cl_function  # built once, as run_reference would
                    ref = clr.run_reference()
                    t1 = time.perf_counter()
                    t_gen = _generation_time(cl.truncated(10))
                    rows.append({"case": case.key, "law": entry.key, "scene": sc.key, "samples_c": N,
                                 "samples_per_s_c": N / float(np.median(walls)), "samples_reference": Nref,
                                 "samples_per_s_reference": Nref / ref.wall_time,
                                 "speedup": (N / float(np.median(walls))) / (Nref / ref.wall_time),
                                 "generate_s": t_gen, "generate_compile_s": t_build,
                                 "compile_s": max(t_build - t_gen, 0.0)})
                    del t1
        finally:
            if old is None:
                os.environ.pop("SMCGEN_CACHE", None)
            else:
                os.environ["SMCGEN_CACHE"] = old
    return rows


def _generation_time(cl) -> float:
    t0 = time.perf_counter()
    law_sources(cl.law)
    plant_sources(cl.plant, cl.law.Ts, cl.n_sub)
    closed_loop_source(cl.law, cl.plant, cl.exo_names)
    return time.perf_counter() - t0


def sweep_rate(quick: bool = False, cases: dict | None = None, laws=None) -> list[dict]:
    """Simulations per second of a sweep (:func:`smcgen.sweep.benchmark_rate`) of ``cases`` (or ``laws``)."""
    return benchmark_rate(quick=quick, cases=cases, laws=laws)


# --- report ------------------------------------------------------------------------------------
def machine() -> dict:
    host = host_record()
    return {"cpu": host["cpu"], "cores": os.cpu_count(), "python": platform.python_version(), "casadi": ca.__version__,
            "compiler": tool_version(find_compiler()), "flags": " ".join(OPT_FLAGS + EXACT_FLAGS),
            **{k: v for k, v in host.items() if k not in ("cpu", "cores", "python", "casadi")}}


def _f(v, nd=0):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:,.{nd}f}"
    return str(v)


def _pct(fraction: float) -> str:
    """A fraction as a percentage with three significant digits (``0.0126`` -> ``1.26``)."""
    return f"{100.0 * fraction:.3g}"


def _period(Ts: float) -> str:
    """A sample period in the unit that reads best (``2e-05`` -> ``20 us``)."""
    return f"{Ts * 1e3:g} ms" if Ts >= 1e-3 else f"{Ts * 1e6:g} us"


def _registered_benchmarks() -> dict[str, tuple]:
    """``{case key: (case, its CaseBenchmark)}`` of the registered case studies."""
    return {k: (c, case_benchmark(c)) for k, c in all_cases().items()}


def _step_figure(benches: dict, row: dict):
    """The paper's step time declared for the law of a result ``row`` (None: none)."""
    case, bench = benches.get(row["case"], (None, CaseBenchmark()))
    fig = bench.step_time
    if fig is None or declared_law(case, fig.law) != row["law"]:
        return None
    return fig


def _and(names: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _no_time_sentence(papers: list[str]) -> str:
    """The papers that report no computation time, in one sentence (``Ref. 1 and Ref. 2`` names sharing
    their first word are said once: ``Refs. 1 and 2``)."""
    if len(papers) == 1:
        return f"{papers[0]} reports no computation time, so its step is set against its own sample period only."
    heads = {p.split(" ", 1)[0] for p in papers}
    if len(heads) == 1 and all(" " in p for p in papers):
        head = heads.pop()
        head = head[:-1] + "s." if head.endswith(".") else head + "s"
        names = f"{head} {_and([p.split(' ', 1)[1] for p in papers])}"
    else:
        names = _and(papers)
    return f"{names} report no computation time, so their steps are set against their own sample periods only."


def targets(laws: list[dict]) -> list[str]:
    """Markdown lines: each proposed law's step against the 1 us target and against its own sample period.

    A law whose case study declares the computation time its paper reports
    (:class:`smcgen.core.benchmark.StepTimeFigure`) is also set against that figure; the papers of the
    other case studies (as their declarations name them) are said to report none.
    """
    prop = [r for r in laws if r["proposed"]]
    if not prop:
        return []
    benches = _registered_benchmarks()
    out = ["Proposed laws against the 1 us target and against their own sample periods:", ""]
    without: list[str] = []
    for r in prop:
        d, f = r["ns_smcgen_double"], r["ns_smcgen_float"]
        line = (f"* {r['label']} (`{r['law']}`, Ts = {_period(r['Ts'])}, memory L = {_f(r['memory_L'])}): {d:.0f} ns per step "
                f"(double), {f:.0f} ns (float), {'within' if d <= 1000 else 'above'} the 1 us target; "
                f"{_pct(d * 1e-9 / r['Ts'])} % of its {_period(r['Ts'])} sample period.")
        fig = _step_figure(benches, r)
        if fig is not None:
            line += (f" {fig.where} reports {fig.quantity} of {fig.seconds * 1e3:.1f} ms per control step"
                     + (f" {fig.conditions}" if fig.conditions else "")
                     + f"; the generated step is {d * 1e-9 / fig.seconds:.1e} of that.")
        else:
            paper = benches.get(r["case"], (None, CaseBenchmark()))[1].paper
            if paper and paper not in without:
                without.append(paper)
        out.append(line)
    out.append("")
    if without:
        out.append(_no_time_sentence(without))
    slow = [r for r in prop if r["ns_smcgen_float"] > 1000 >= r["ns_smcgen_double"]]
    if slow:
        out.append("In float, " + ", ".join(f"`{r['law']}` ({r['ns_smcgen_float']:.0f} ns)" for r in slow)
                   + " is slower than in double and above 1 us on this x86 host; the double build meets the target.")
    out.append("")
    return out


def _kib(n: int) -> str:
    return f"{n // 1024} KB" if n % 1024 == 0 else f"{n} B"


def perf_targets(res: dict) -> list[dict]:
    """The performance targets against this run's figures: ``{"target", "measured", "met"}`` with
    ``met`` None when the run did not measure it (a section left out).

    The ``smcgen run`` targets are the tool's own; then the goals the registered case studies declare
    (:class:`smcgen.core.benchmark.CaseBenchmark`): every ratio goal, every operator goal, every
    float goal, each kind in case order."""
    out = []

    def add(target, measured, met):
        out.append({"target": target, "measured": measured, "met": met})

    rw = res.get("run_wall") or {}
    cold, warm, edited = rw.get("cold_cache"), rw.get("warm_cache"), rw.get("law_edited")
    where = "fresh clone" if rw.get("fresh_clone") else "this installation"
    if cold:
        add("`smcgen run`, cold caches: wall <= 30 s", f"{cold['wall_s']:.1f} s ({where}, {cold['cpu_s']:.0f} s CPU)",
            cold["exit"] == 0 and cold["wall_s"] <= 30.0)
        add("`smcgen run`, cold caches: peak memory <= 600 MB", f"{cold['peak_pss_tree_mb']:.0f} MB PSS of the process tree "
            f"(summed RSS {cold['peak_rss_tree_mb']:.0f} MB, largest process {cold['peak_rss_process_mb']:.0f} MB)",
            cold["peak_pss_tree_mb"] <= 600.0)
    else:
        add("`smcgen run`, cold caches: wall <= 30 s, peak memory <= 600 MB", "not measured (section run)", None)
    if warm:
        add("`smcgen run`, nothing changed: wall <= 5 s", f"{warm['wall_s']:.1f} s ({warm['cpu_s']:.0f} s CPU)",
            warm["exit"] == 0 and warm["wall_s"] <= 5.0)
    else:
        add("`smcgen run`, nothing changed: wall <= 5 s", "not measured (section run)", None)
    if edited:
        add("`smcgen run`, one law's gain default edited: wall <= 15 s",
            f"{edited['wall_s']:.1f} s ({edited['cpu_s']:.0f} s CPU; {edited.get('sections_computed', '?')} sections computed, "
            f"{edited.get('sections_reused', '?')} reused)", edited["exit"] == 0 and edited["wall_s"] <= 15.0)
    else:
        add("`smcgen run`, one law's gain default edited: wall <= 15 s", "not measured (section run in a fresh clone)", None)
    laws = {r["law"]: r for r in res.get("laws") or []}
    benches = list(_registered_benchmarks().values())
    for _, bench in benches:
        for g in bench.ratio_goals:
            got = [laws[k] for k in g.laws if k in laws]
            add(f"{g.title} <= {g.ratio:.1f} x CasADi's C",
                ", ".join(f"`{r['law']}` {r['ratio_smcgen_casadi']:.2f}" for r in got) or "not measured",
                all(r["ratio_smcgen_casadi"] <= g.ratio for r in got) if got else None)
    soe = {(r["law"], r["operator"]): r for r in res.get("soe_laws") or []}
    for case, bench in benches:
        for g in bench.operator_goals:
            target = (f"{g.title} with the SOE surface: <= {g.max_ns:g} ns per step with fractional state "
                      f"<= {_kib(g.max_state_bytes)}")
            r = soe.get((declared_law(case, g.law), "soe_infinite"))
            if r:
                add(target, f"{r['ns_smcgen_double']:.1f} ns (infinite memory, M = {r.get('M')}), operator state "
                    f"{r.get('operator_state_bytes')} B",
                    r["ns_smcgen_double"] <= g.max_ns and (r.get("operator_state_bytes") or 1e9) <= g.max_state_bytes)
            else:
                add(target, "not measured (section soe)", None)
    for _, bench in benches:
        for key in bench.float_goals:
            r = laws.get(key)
            add(f"`{key}` float step <= double step",
                f"float {r['ns_smcgen_float']:.0f} ns, double {r['ns_smcgen_double']:.0f} ns" if r else "not measured",
                r["ns_smcgen_float"] <= r["ns_smcgen_double"] if r else None)
    return out


def targets_markdown(res: dict) -> list[str]:
    """The targets block: each target, the measured value, met / not met."""
    rows = perf_targets(res)
    out = ["Performance targets, this run:", "", "| target | measured | |", "|---|---|---|"]
    for r in rows:
        out.append(f"| {r['target']} | {r['measured']} | {'met' if r['met'] else ('not measured' if r['met'] is None else '**not met**')} |")
    out.append("")
    return out


README_BEGIN = "<!-- smcgen bench --out benchmarks: begin (generated from benchmarks/results.json) -->"
README_END = "<!-- smcgen bench: end -->"


def readme_section(res: dict) -> str:
    """The README's measured performance part (``README_section.md``): the machine and load, the
    targets block, the laws, the SOE tables and ``smcgen run``; every other table is in results.md."""
    keep = {k: res[k] for k in ("machine", "quick", "load_before", "load_after", "laws", "soe", "soe_laws", "run_wall",
                                "scaling_gl") if k in res}
    return markdown(keep)


def splice_readme(readme: Path, section: str) -> None:
    """Replace the text between :data:`README_BEGIN` and :data:`README_END` of ``readme`` by ``section``."""
    text = readme.read_text()
    if README_BEGIN not in text or README_END not in text:
        raise SmcgenError(f"--readme {readme}: no '{README_BEGIN}' ... '{README_END}' markers to replace")
    head, rest = text.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    write_atomic(readme, head + README_BEGIN + "\n\n" + section.strip() + "\n\n" + README_END + tail)


def markdown(res: dict) -> str:
    m = res["machine"]
    out = [f"Measured by `smcgen bench` on {m['cpu']} ({m['cores']} cores), {m['compiler']}, `{m['flags']}`, "
           f"CasADi {m['casadi']}, Python {m['python']}"
           + (f"; load average {res['load_before'][0]:.2f} / {res['load_before'][1]:.2f} / {res['load_before'][2]:.2f} "
              f"(1 / 5 / 15 min) at the start, {res.get('load_after', res['load_before'])[0]:.2f} at the end"
              if res.get("load_before") else "")
           + ". Median time per `step` call; ratio = smcgen double / CasADi C, both measured in the same run.", ""]
    out += targets_markdown(res)
    if res.get("laws"):
        out += ["| law | Ts [us] | L | ops/step | smcgen double [ns] | smcgen float [ns] | CasADi C [ns] | Python [ns] | "
                "smcgen/CasADi | double step / Ts [%] |",
                "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["laws"]:
            name = f"**{r['label']}**" if r["proposed"] else r["label"]
            out.append(f"| {name} (`{r['law']}`) | {_f(r['Ts'] * 1e6)} | {_f(r['memory_L'])} | {r['ops']} | {_f(r['ns_smcgen_double'])} | "
                       f"{_f(r['ns_smcgen_float'])} | {_f(r['ns_casadi'])} | {_f(r['ns_python'])} | {r['ratio_smcgen_casadi']:.2f} | "
                       f"{_pct(r['ns_smcgen_double'] * 1e-9 / r['Ts'])} |")
        out.append("")
        out += targets(res["laws"])
    if res.get("scaling_gl"):
        out += ["Grunwald-Letnikov memory length L (probe law y = D^0.5 u, Ts = 1e-4 s): ring buffer vs the same "
                "generated code with the history shifted (what the symbolic shift register does literally) vs CasADi C.", "",
                "| L | ops/step | smcgen ring [ns] | smcgen shift [ns] | CasADi C [ns] | ring/CasADi |", "|---:|---:|---:|---:|---:|---:|"]
        for r in res["scaling_gl"]:
            out.append(f"| {r['L']} | {r['ops']} | {_f(r['ns_smcgen_ring'])} | {_f(r['ns_smcgen_shift'])} | {_f(r['ns_casadi'])} | "
                       f"{r['ns_smcgen_ring'] / r['ns_casadi']:.2f} |")
        r0 = res["scaling_gl"][0]
        if "fit_slope_ns_per_L_smcgen_ring" in r0:
            out.append("")
            out.append(f"Linear fits t = a + b L: ring b = {r0['fit_slope_ns_per_L_smcgen_ring']:.3f} ns per sample of memory "
                       f"(a = {r0['fit_intercept_ns_smcgen_ring']:.0f} ns); shift b = {r0['fit_slope_ns_per_L_smcgen_shift']:.3f}; "
                       f"CasADi b = {r0.get('fit_slope_ns_per_L_casadi', float('nan')):.3f}.")
        out.append("")
    if res.get("scaling_oustaloup"):
        out += ["Oustaloup recursive approximation of D^0.5 (band [1e-2, 1e3] rad/s, Ts = 1e-4 s, Tustin sections), "
                "order N: time per step and accuracy: max gain / phase error against the exact (j w)^0.5 over the whole band "
                "and over its inner decades [0.1, 100] rad/s, and the RMS difference from GL with L = 10 000 for a 5 Hz sine "
                "(relative to the GL output's RMS).", "",
                "| N | states | ops/step | smcgen [ns] | CasADi C [ns] | gain err band / inner [dB] | phase err band / inner [deg] | vs GL (time) |",
                "|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["scaling_oustaloup"]:
            out.append(f"| {r['N']} | {r['nz']} | {r['ops']} | {_f(r['ns_smcgen'])} | {_f(r['ns_casadi'])} | "
                       f"{r['max_gain_err_db']:.2f} / {r.get('max_gain_err_db_inner', float('nan')):.3f} | "
                       f"{r['max_phase_err_deg']:.1f} / {r.get('max_phase_err_deg_inner', float('nan')):.2f} | {r['rel_rms_vs_gl']:.3f} |")
        out.append("")
    if res.get("closed_loop"):
        out += ["Closed loops (law + RK4 plant), first scene of each law: samples per second, Python reference "
                "(CasADi mapaccum) vs the compiled C loop; generation and compilation of the loop from a cold cache.", "",
                "| law | scene | reference [samples/s] | compiled C [samples/s] | speed-up | generate [s] | compile [s] |",
                "|---|---|---:|---:|---:|---:|---:|"]
        for r in res["closed_loop"]:
            out.append(f"| `{r['law']}` | {r['case']}:{r['scene']} | {_f(r['samples_per_s_reference'])} | {_f(r['samples_per_s_c'])} | "
                       f"{r['speedup']:.0f} | {r['generate_s']:.2f} | {r['compile_s']:.2f} |")
        out.append("")
    if res.get("soe"):
        out += ["SOE-GL operator (laws/blocks/soe.py, J0 = 16 exact weights, fit tolerance 1e-7) on the probe y = D^alpha u "
                f"(Ts = 1e-4 s): M exponentials, max relative weight error (S6), max |y_soe - y_gl| relative to max |y_gl| and to "
                f"RMS(y_gl) over {res['soe'][0]['n_samples']:,} broadband samples (sines 2-900 Hz plus white noise) against the exact "
                "GL sum of the same memory (infinite: the whole history), ns per step of the generated C beside GL of the same "
                "window, and sizeof(state_t) of the probe (the operator's state plus the held output).", "",
                "| alpha | L | J0 | M | weight err | out err / max | out err / RMS | SOE [ns] | GL [ns] | state [B] |",
                "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["soe"]:
            out.append(f"| {r['order']:g} | {r['L']} | {r['J0']} | {r['M']} | {r['weight_rel_err']:.1e} | {r['out_err_max']:.1e} | "
                       f"{r['out_err_rms']:.1e} | {_f(r['ns_soe'])} | {_f(r['ns_gl'])} | {r['state_bytes']:,} |")
        out.append("")
    if res.get("soe_laws"):
        out += ["Laws with the SOE-GL operator instead of their default GL (option fractional; the case studies keep GL): ns per "
                "step, ratio to CasADi's C of the same symbolic step, the law's state and the fractional operator's own state "
                "(probe with the same order and operator).", "",
                "| law | operator | L | M | smcgen double [ns] | smcgen float [ns] | CasADi C [ns] | smcgen/CasADi | law state [B] | operator state [B] |",
                "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in res["soe_laws"]:
            out.append(f"| `{r['law']}` | {r['operator']} | {r['L']} | {r.get('M', '-')} | {_f(r['ns_smcgen_double'], 1)} | "
                       f"{_f(r['ns_smcgen_float'], 1)} | {_f(r['ns_casadi'], 1)} | {r['ratio_smcgen_casadi']:.2f} | "
                       f"{r['state_bytes']:,} | {_f(r.get('operator_state_bytes'))} |")
        out.append("")
    if res.get("run_wall"):
        rw = res["run_wall"]
        where = (f"a fresh `git clone` (commit {rw['commit'][:10]}) installed into a new virtual environment"
                 if rw.get("fresh_clone") else "this installation")
        if rw.get("machine"):
            where += f", on {rw['machine']['cpu']} ({rw['machine']['cores']} cores)"
        edit = rw.get("law_edit")
        if edit is None:  # a run recorded before the edit was part of its record
            decl = law_edit()
            edit = decl and {"law": decl.law, "path": decl.path, "param": decl.param, "before": decl.before, "after": decl.after}
        edited = (f"one law edited: the gain default of `{edit['law']}`'s {edit['param']} ({edit['before']} -> {edit['after']}, "
                  f"`{edit['path']}`) changed in the clone, then run again" if edit else "no law edited (no case declares an edit)")
        out += [f"`smcgen run` end to end (all case studies) in {where}; cold: empty SMCGEN_CACHE and matplotlib cache; "
                f"nothing changed: the same caches again; {edited}. "
                f"Load average before {rw['load_before'][0]:.2f}, after {rw['load_after'][0]:.2f}. "
                "Memory: peak of the summed PSS of the process tree (shared pages counted once), peak summed RSS, largest "
                "single process. Sections: computed / reused from the result cache.", "",
                "| run | wall [s] | CPU [s] | peak PSS, tree [MB] | peak RSS, tree [MB] | largest process [MB] | sections computed / reused "
                "| per case [s] | exit |",
                "|---|---:|---:|---:|---:|---:|---|---|---:|"]
        names = {"cold_cache": "cold", "warm_cache": "nothing changed", "law_edited": "one law edited"}
        for label in RUN_LABELS:
            r = rw.get(label)
            if not r:
                continue
            cases = ", ".join(f"{k} {v:.1f}" for k, v in (r.get("cases_s") or {}).items())
            secs = f"{r['sections_computed']} / {r['sections_reused']}" if "sections_computed" in r else "-"
            out.append(f"| {names[label]} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_pss_tree_mb']:.0f} | "
                       f"{r['peak_rss_tree_mb']:.0f} | {r['peak_rss_process_mb']:.0f} | {secs} | {cases} | {r['exit']} |")
        out.append("")
    if res.get("profile"):
        for label, prof in res["profile"].items():
            top = ", ".join(f"{k} {v:.1f} s" for k, v in list(prof["tasks_s"].items())[:6])
            out.append(f"Profile ({label} caches, `benchmarks/profile_{label}.txt`): {prof['run']['wall_s']:.1f} s under cProfile; "
                       f"largest task kinds: {top}.")
        out.append("")
    if res.get("sweep"):
        out += ["`smcgen sweep` (closed loops over parameter uncertainty):", "",
                "| case | law | simulations | samples each | backend | workers | wall [s] | simulations/s |",
                "|---|---|---:|---:|---|---:|---:|---:|"]
        for r in res["sweep"]:
            out.append(f"| {r['case']} | `{r['law']}` | {r['n']} | {r['samples']} | {r['backend']} | {r['workers']} | "
                       f"{r['wall_s']:.2f} | {r['sims_per_s']:.1f} |")
        out.append("")
    return "\n".join(out)


def run_bench(cases=None, laws=None, sections=("laws", "scaling", "closed_loop", "sweep"), quick: bool = False,
              python: bool = True, say=print, run_out: str | None = None, law_params: dict | None = None,
              generic: bool | None = None, law_options: dict | None = None) -> dict:
    """Every section of ``smcgen bench`` on ``cases`` and, when given, only ``laws``; ``law_params``
    ``{law key: {parameter: value}}`` and ``law_options`` ``{law key: {option: value}}`` (structural
    options, e.g. ``chains``) for the laws section.  ``generic``: also the operator scaling
    rows (GL, Oustaloup, SOE sizes, no law's; default: only when no ``laws`` are named)."""
    law_params = law_params or {}
    law_options = law_options or {}
    cases = all_cases() if cases is None else cases
    res: dict = {"machine": machine(), "quick": quick, "load_before": os.getloadavg()}
    if "laws" in sections:
        res["laws"] = []
        for case in cases.values():
            for e in case.law_entries():
                if (laws and e.key not in laws) or (not laws and not e.generate):  # --law also names variants not in generated/
                    continue
                opts = law_options.get(e.key)
                if opts:
                    e = dc_replace(e, factory=functools.partial(e.factory, **opts))
                r = bench_law(case, e, quick, python, law_params.get(e.key))
                r["options"] = dict(opts or {})
                say(f"  {e.key:<40} smcgen {r['ns_smcgen_double']:9.0f} ns  float {r['ns_smcgen_float']:9.0f} ns  "
                    f"CasADi {r['ns_casadi']:9.0f} ns  Python {r['ns_python']:9.0f} ns  ratio {r['ratio_smcgen_casadi']:.2f}")
                res["laws"].append(r)
    if generic is None:
        generic = not laws
    if "scaling" in sections and generic:
        res["scaling_gl"] = scaling_gl((10, 100, 1000) if quick else (10, 100, 1000, 10000), quick)
        for r in res["scaling_gl"]:
            say(f"  GL L={r['L']:<6} ring {r['ns_smcgen_ring']:9.0f} ns  shift {r['ns_smcgen_shift']:9.0f} ns  CasADi {r['ns_casadi']:9.0f} ns")
        res["scaling_oustaloup"] = scaling_oustaloup((2, 4, 8) if quick else (2, 4, 6, 8, 12), quick)
        for r in res["scaling_oustaloup"]:
            say(f"  Oustaloup N={r['N']:<3} {r['ns_smcgen']:9.0f} ns  CasADi {r['ns_casadi']:9.0f} ns  "
                f"gain err {r['max_gain_err_db']:.3f} dB  phase err {r['max_phase_err_deg']:.3f} deg")
    if "soe" in sections:
        if generic:
            res["soe"] = scaling_soe((0.3, 0.5, 0.9), (100, 1000, 10000, None), n=20_000 if quick else 100_000, quick=quick)
            for r in res["soe"]:
                say(f"  SOE alpha={r['order']:<4} L={r['L']!s:<6} M={r['M']:<3} err {r['out_err_max']:.1e}  {r['ns_soe']:7.1f} ns  "
                    f"state {r['state_bytes']} B")
        chosen = [(c, k) for c, k in soe_laws(cases) if not laws or k in laws]
        res["soe_laws"] = soe_law_rows(quick, chosen) if chosen else []
        for r in res["soe_laws"]:
            say(f"  {r['law']:<36} {r['operator']:<13} {r['ns_smcgen_double']:7.1f} ns  ratio {r['ratio_smcgen_casadi']:.2f}  "
                f"state {r['state_bytes']} B")
    if "closed_loop" in sections:
        res["closed_loop"] = closed_loop_rates(cases, quick, laws)
        for r in res["closed_loop"]:
            say(f"  closed loop {r['law']:<40} reference {r['samples_per_s_reference']:10.0f}/s  C {r['samples_per_s_c']:12.0f}/s  "
                f"build {r['generate_compile_s']:.2f} s")
    if "run" in sections and run_out and (laws or not all(is_bundled(c) for c in cases.values())):
        raise SmcgenError("--sections run times the bundled report from a fresh clone; it takes no --law or --model")
    if "run" in sections and run_out:
        res["run_wall"] = run_wall(run_out)
        for label in RUN_LABELS:
            r = res["run_wall"].get(label)
            if r is None:
                continue
            say(f"  smcgen run, {label.replace('_', ' ')}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, peak PSS "
                f"{r['peak_pss_tree_mb']:.0f} MB, sections {r.get('sections_computed', '-')} computed / "
                f"{r.get('sections_reused', '-')} reused, exit {r['exit']}")
    if "profile" in sections:
        res["profile"] = profile_run()
        for label, prof in res["profile"].items():
            say(f"  profile {label}: {prof['run']['wall_s']:.1f} s under cProfile")
    if "sweep" in sections:
        res["sweep"] = sweep_rate(quick, cases, laws)
        for r in res["sweep"]:
            say(f"  sweep {r['law']:<40} {r['backend']:<8} {r['sims_per_s']:.1f} simulations/s")
    res["load_after"] = os.getloadavg()
    return res


DEFAULT_SECTIONS = ("laws", "scaling", "soe", "closed_loop", "sweep")


def parse_options(items) -> dict:
    """``["name=value", ...]`` (``--option``) as ``{name: value}``: an integer, else a number, else the word.

    Parameters
    ----------
    items : sequence of str
        ``name=value`` items.

    Returns
    -------
    dict
        The options, for the law's factory.
    """
    out: dict = {}
    for it in items or []:
        k, sep, v = it.partition("=")
        if not sep or not k.strip() or not v.strip():
            raise SmcgenError(f"--option {it!r}: expected name=value")
        v = v.strip()
        for conv in (int, float):
            try:
                out[k.strip()] = conv(v)
                break
            except ValueError:
                continue
        else:
            out[k.strip()] = v
    return out


# The keys of results.json each section writes (the laws section also the machine and the load it ran under).
SECTION_KEYS = {"laws": ("laws", "machine", "quick", "load_before", "load_after"), "scaling": ("scaling_gl", "scaling_oustaloup"),
                "soe": ("soe", "soe_laws"), "closed_loop": ("closed_loop",), "run": ("run_wall",), "sweep": ("sweep",),
                "profile": ("profile",)}


def merge_results(old: dict, new: dict) -> dict:
    """``old`` results with the sections measured in ``new`` replacing theirs (``smcgen bench --update``).

    A section's keys (:data:`SECTION_KEYS`) come whole from one run: the run-wall section carries its own
    machine and load figures, the others name the machine of the laws section, which is replaced only when
    the laws section is measured again; measuring it on another machine while keeping such a section is a
    one-line error (the kept figures would be attributed to the new machine).

    Parameters
    ----------
    old, new : dict
        The committed results and those of this run.
    """
    of_laws = set(SECTION_KEYS["laws"])
    measured = [k for keys in SECTION_KEYS.values() for k in keys if k in new and ("laws" in new or k not in of_laws)]
    if "laws" in new and new.get("machine") != old.get("machine"):
        # the kept sections that name no machine of their own were measured on the old laws section's machine
        kept = sorted(k for k in old if k not in of_laws and k not in measured and k != "run_wall")
        if kept:
            raise SmcgenError(f"--update: the laws section is measured on another machine than {old.get('machine', {}).get('cpu')!r} "
                              f"of the kept sections {kept}; measure them too (--sections) or write to a new --out folder")
    return {**old, **{k: new[k] for k in measured}}


def _load_results(path: Path) -> dict:
    if not path.is_file():
        raise SmcgenError(f"--update: {path} does not exist (run without --update first)")
    try:
        res = json.loads(path.read_text())
    except ValueError as exc:
        raise SmcgenError(f"--update: {path} is not JSON ({exc})") from None
    if not isinstance(res, dict) or "machine" not in res:
        raise SmcgenError(f"--update: {path} is not a results.json of smcgen bench (no machine)")
    return res


def cmd_bench(args) -> int:
    cases = command_cases(args.case)  # with --model: the model files' cases
    if args.law:
        for name in args.law:
            case, _ = find_law(name)
            if case.key not in cases:
                if args.case:
                    raise SmcgenError(f"--law {name!r} is a law of case study {case.key!r}, not of --case {args.case!r}")
                cases[case.key] = case
    sections = tuple(s.strip() for s in args.sections.split(",")) if args.sections else DEFAULT_SECTIONS
    known = {"laws", "scaling", "soe", "closed_loop", "run", "sweep", "profile"}
    bad = set(sections) - known
    if bad:
        raise SmcgenError(f"--sections {args.sections!r}: unknown {sorted(bad)}; known: {', '.join(sorted(known))}")
    quiet = args.quiet or args.json

    def say(text):
        if not quiet:
            print(text, flush=True)

    law_params = {}
    if args.params or args.set:
        names = [e.key for c in cases.values() for e in c.law_entries() if e.generate]
        key = command_law(args.law[0] if args.law and len(args.law) == 1 else None, args.law or names, args.params,
                          "the benchmarked laws" if not args.law else "the --law list")
        case, entry = find_law(key)
        law_params[key] = law_overrides(entry.factory(), args.params, parse_sets(args.set)).values
        args.law = [key]
    law_options = {}
    if args.option:
        if not args.law:
            raise SmcgenError("--option sets a structural option of the --law laws; name them with --law")
        opts = parse_options(args.option)
        for key in args.law:
            case, entry = find_law(key)
            entry.factory(**opts)  # an unknown option or a bad value: one-line ParameterError naming it
            law_options[key] = opts
    with tempfile.TemporaryDirectory() as tmp:
        res = run_bench(cases, args.law, sections, args.quick, not args.no_python, say, run_out=str(Path(tmp) / "report"),
                        law_params=law_params, generic=not args.law and not args.model_files, law_options=law_options)
    if args.update and not args.out:
        raise SmcgenError("--update merges into the results.json of --out; name the folder with --out")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        if args.update:
            res = merge_results(_load_results(out / "results.json"), res)
        write_atomic(out / "results.json", json.dumps(res, indent=1, default=float) + "\n")
        write_atomic(out / "results.md", markdown(res) + "\n")
        write_atomic(out / "README_section.md", readme_section(res) + "\n")
        for label, prof in (res.get("profile") or {}).items() if "profile" in sections else ():
            m = res["machine"]
            (out / f"profile_{label}.txt").write_text(profile_text(prof, f"{m['cpu']} ({m['cores']} cores), Python {m['python']}",
                                                                   prof["run"].get("load_before", res["load_before"])))
    if args.readme:
        splice_readme(Path(args.readme), readme_section(res))
    if args.json:
        print(dump_json(res))
    elif not args.quiet:
        print(markdown(res))
    return 0


def add_command(add) -> None:
    sp = add("bench", "time the generated C step against CasADi's generated C and the Python reference; scaling, closed loops, "
                      "sweeps (with --model: the model files' laws)")
    sp.add_argument("--case", help="only this case study")
    sp.add_argument("--law", action="append", help="only this law (repeatable): every section is limited to it (the laws, "
                                                   "SOE-law, closed-loop and sweep rows; no operator scaling rows)")
    sp.add_argument("--sections", help="comma-separated: laws,scaling,soe,closed_loop,run,sweep,profile "
                                       "(default: all but run and profile)")
    sp.add_argument("--quick", action="store_true", help="fewer repetitions and sizes")
    sp.add_argument("--no-python", action="store_true", help="skip the Python reference timings")
    sp.add_argument("--out", help="write results.json, results.md, README_section.md (and profile_cold.txt, profile_warm.txt) into this folder")
    sp.add_argument("--readme", help="replace the generated part of this README (between its smcgen bench markers) by README_section.md")
    sp.add_argument("--update", action="store_true", help="with --out: keep the sections of its results.json not measured "
                                                          "now (e.g. --sections run --update re-times smcgen run only)")
    add_param_arguments(sp, "time the law with this parameter value (repeatable; wins over --params; one --law)")
    sp.add_argument("--option", action="append", metavar="NAME=VALUE",
                    help="build the --law laws with this structural option (repeatable; laws section), e.g. chains=8")
    sp.set_defaults(func=cmd_bench)
