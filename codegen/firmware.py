"""Firmware builds of the generated C: strict warnings, float32, Cortex-M4F, sanitizers, examples.

* :func:`compile_c` -- compile sources with any compiler and flags, cached by content hash
  (objects, executables or shared libraries, with ``-fstack-usage`` files kept);
* :data:`STRICT_FLAGS`, :data:`FLOAT_FLAGS`, :data:`M4F_FLAGS`, :data:`SANITIZE_FLAGS` -- the
  flag sets the tests and the resource report use;
* :func:`double_precision_symbols` -- the double-precision helpers (``__aeabi_d*``, ``__aeabi_f2d``,
  ``__*df*``) and double libm functions an object references;
* :func:`driver_sources` / :func:`fuzz_source` -- the replay / closed-loop / two-instance driver
  and the fuzz harness of one law (templates ``replay.c.jinja``, ``fuzz.c.jinja``);
* :func:`example_files` / :func:`committed_files` -- the stand-alone firmware example of each case
  study (``example_main.c``, ``Makefile``, ``example_data.h``, ``example_plant.{c,h}``) and the
  resource report (``resources.md``, ``resources.json``) under ``generated/<case>/``.

``python -m smcgen.codegen.firmware [--out DIR]`` writes the committed files (default ``generated/``).
Everything is deterministic: no timestamps, sorted iteration, ``repr`` numbers.
"""
from __future__ import annotations

import functools
import hashlib
import math
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from smcgen import __version__
from smcgen.params import SmcgenError
from smcgen.util import c_identifier

from .build import CompileError, cache_dir
from .generate import _comment_safe, environment, law_prefix, law_sources, plant_sources

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Werror")
FLOAT_FLAGS = STRICT_FLAGS + ("-Wdouble-promotion", "-Wfloat-conversion")
EXACT_FLAGS = ("-ffp-contract=off", "-fno-fast-math")
M4F_CC = "arm-none-eabi-gcc"
M4F_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os")
SANITIZE_FLAGS = ("-fsanitize=address,undefined,float-divide-by-zero", "-fno-sanitize-recover=all",
                  "-fno-omit-frame-pointer", "-g", "-O1")
HOST_CCS = ("gcc", "clang")
FUZZ_CALLS = 100_000

# C99 <math.h> double functions (their float versions end in f)
DOUBLE_LIBM = frozenset(
    "acos asin atan atan2 cos sin tan cosh sinh tanh acosh asinh atanh exp exp2 expm1 frexp ldexp log log10 "
    "log1p log2 logb ilogb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma tgamma ceil floor "
    "nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo copysign nan nextafter "
    "nexttoward fdim fmax fmin fma".split()
)
_DOUBLE_HELPER = re.compile(r"^(__aeabi_d\w*|__aeabi_\w*2d|__\w*df\d?|__\w*df\w*)$")


def have(tool: str) -> bool:
    return shutil.which(tool) is not None


@functools.lru_cache(maxsize=None)
def tool_version(tool: str) -> str:
    try:
        out = subprocess.run([tool, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.splitlines()[0].strip() if out else ""


def binutil(cc: str, name: str) -> str:
    """The binutils program matching ``cc`` (``arm-none-eabi-nm`` for the cross compiler)."""
    if cc.startswith("arm-none-eabi-"):
        return "arm-none-eabi-" + name
    return name


@dataclass
class Build:
    dir: Path
    output: Path
    stderr: str

    def stack_usage(self) -> dict[str, tuple[int, str]]:
        """``{function: (bytes, qualifier)}`` from the ``-fstack-usage`` files of the build."""
        out = {}
        for su in sorted(self.dir.glob("*.su")):
            for line in su.read_text().splitlines():
                parts = line.rsplit("\t", 2)
                if len(parts) == 3:
                    out[parts[0].rsplit(":", 1)[-1]] = (int(parts[1]), parts[2].strip())
        return out


    def call_graph(self) -> list[tuple[str, str]]:
        """``(caller, callee)`` edges from gcc's ``-fcallgraph-info`` files of the build (if any)."""
        edges = []
        for ci in sorted(self.dir.glob("*.ci")):
            edges += re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci.read_text())
        return edges


def compile_c(cc: str, sources: Mapping[str, str], flags: Sequence[str], kind: str = "obj",
              libs: Sequence[str] = (), name: str = "fw") -> Build:
    """Compile ``{file name: text}`` with ``cc``; ``kind`` is ``obj`` (one object of all ``.c``
    files, linked relocatably), ``exe`` or ``shared``.  Raises :class:`CompileError` with the
    compiler's messages.  Reuses a cached build of identical input."""
    h = hashlib.sha256()
    h.update((tool_version(cc) + "\0" + cc + "\0" + kind + "\0" + "\0".join(list(flags) + list(libs))).encode())
    for fn in sorted(sources):
        h.update(fn.encode() + b"\0" + sources[fn].encode() + b"\0")
    key = h.hexdigest()[:24]
    out_dir = cache_dir() / f"{name}-{key}"
    target = {"obj": "out.o", "exe": "out.exe", "shared": "libout.so"}[kind]
    if (out_dir / target).exists():
        return Build(out_dir, out_dir / target, (out_dir / "stderr.txt").read_text())
    tmp = out_dir.with_name(out_dir.name + f".tmp{os.getpid()}.{id(sources)}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for fn, text in sources.items():
        (tmp / fn).write_text(text)
    cfiles = sorted(fn for fn in sources if fn.endswith(".c"))
    base = [cc] + list(flags) + ["-I", "."]
    if kind == "obj":
        # one object per file (stack-usage files named after each), then a relocatable link
        errs = []
        objs = []
        for c in cfiles:
            r = subprocess.run(base + ["-fstack-usage", "-c", c, "-o", c[:-2] + ".o"], capture_output=True, text=True, cwd=tmp)
            errs.append(r.stderr)
            if r.returncode != 0:
                shutil.rmtree(tmp, ignore_errors=True)
                raise CompileError(f"{cc} {' '.join(flags)}: compiling {c} failed:\n{r.stderr[:4000]}")
            objs.append(c[:-2] + ".o")
        if len(objs) == 1:
            os.replace(tmp / objs[0], tmp / target)
        else:
            r = subprocess.run([binutil(cc, "ld"), "-r", "-o", target] + objs, capture_output=True, text=True, cwd=tmp)
            if r.returncode != 0:
                shutil.rmtree(tmp, ignore_errors=True)
                raise CompileError(f"relocatable link failed:\n{r.stderr[:4000]}")
        stderr = "".join(errs)
    else:
        extra = ["-fPIC", "-shared"] if kind == "shared" else []
        r = subprocess.run(base + extra + cfiles + ["-o", target] + list(libs), capture_output=True, text=True, cwd=tmp)
        stderr = r.stderr
        if r.returncode != 0:
            shutil.rmtree(tmp, ignore_errors=True)
            raise CompileError(f"{cc} {' '.join(flags)} failed:\n{r.stderr[:4000]}")
    (tmp / "stderr.txt").write_text(stderr)
    try:
        tmp.rename(out_dir)
    except OSError:  # another process built it first
        shutil.rmtree(tmp, ignore_errors=True)
    return Build(out_dir, out_dir / target, stderr)


def symbols(obj: Path, cc: str = "cc") -> list[tuple[str, str, int]]:
    """``(type, name, size)`` of every symbol of an object (``nm -S``)."""
    r = subprocess.run([binutil(cc, "nm"), "-S", str(obj)], capture_output=True, text=True, check=True)
    out = []
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2:
            out.append((parts[0], parts[1], 0))
        elif len(parts) == 4:
            out.append((parts[2], parts[3], int(parts[1], 16)))
        elif len(parts) == 3:
            out.append((parts[1], parts[2], 0))
    return out


def undefined_symbols(obj: Path, cc: str = "cc") -> list[str]:
    return sorted({n for t, n, _ in symbols(obj, cc) if t == "U"})


def double_precision_symbols(names: Sequence[str]) -> list[str]:
    """The double-precision run-time helpers and double libm functions among ``names``."""
    return sorted(n for n in names if n in DOUBLE_LIBM or _DOUBLE_HELPER.match(n))


def section_sizes(obj: Path, cc: str = "cc") -> dict[str, int]:
    """``text``, ``data``, ``bss`` bytes of an object (``size``, Berkeley format)."""
    r = subprocess.run([binutil(cc, "size"), str(obj)], capture_output=True, text=True, check=True)
    row = r.stdout.splitlines()[1].split()
    return {"text": int(row[0]), "data": int(row[1]), "bss": int(row[2])}


# --- laws ----------------------------------------------------------------------------------------
def generated_laws():
    """``[(case, entry)]`` of every registered law that is generated, in registry order."""
    from smcgen.cases import all_cases

    return [(case, e) for case in all_cases().values() for e in case.law_entries() if e.generate]


@functools.lru_cache(maxsize=None)
def _law(key: str):
    from smcgen.cases import find_law

    case, entry = find_law(key)
    return entry.factory()


@functools.lru_cache(maxsize=None)
def law_files(key: str, precision: str = "double") -> tuple[tuple[str, str], ...]:
    """The ``.h`` and ``.c`` of a law exactly as ``smcgen generate LAW --precision P`` writes them
    (the CLI's own function, so header notes such as UNVERIFIED match)."""
    import tempfile

    from smcgen.cases import find_law
    from smcgen.cli import generate_law

    case, entry = find_law(key)
    with tempfile.TemporaryDirectory() as d:
        paths = generate_law(case, entry, Path(d), precision, allow_unverified=True)
        return tuple(sorted((p.name, p.read_text()) for p in paths))


@functools.lru_cache(maxsize=None)
def law_operations(key: str) -> tuple[int, tuple[tuple[str, int], ...]]:
    gen = law_sources(_law(key), "double")
    return gen.n_operations, tuple(sorted(gen.op_counts.items()))


def _ctx(title: str, file_name: str, precision: str, kind: str = "test driver") -> dict:
    return {"version": __version__, "kind": kind, "title": _comment_safe(title), "source": "smcgen.codegen.firmware",
            "precision": precision, "notes": [], "file_name": file_name}


def driver_sources(key: str, precision: str = "double", closed_loop=None) -> dict[str, str]:
    """Law sources plus ``driver.c`` (replay, two instances and, given a ``ClosedLoop``, the closed
    loop with the double plant) for a shared library."""
    law = _law(key)
    files = dict(law_files(key, precision))
    prefix = law_prefix(law, precision)
    real = precision
    ctx = _ctx(f"{law.title} driver", "driver.c", precision)
    ctx.update(law=prefix, real=real, params=list(law.params.names), inputs=[s.name for s in law.inputs],
               outputs=[s.name for s in law.outputs], plant=None, n_control=law.n_control)
    if closed_loop is not None:
        cl = closed_loop
        pf = plant_sources(cl.plant, law.Ts, cl.n_sub, "double")
        files.update(pf.files)
        ynames = [s.name for s in cl.plant.outputs]
        assign = []
        for s in law.inputs:
            if s.name in cl.exo_names:
                assign.append(f"exo[k * {max(len(cl.exo_names), 1)} + {cl.exo_names.index(s.name)}]")
            else:
                assign.append(f"y[{ynames.index(s.name)}]")
        ctx.update(plant=c_identifier(cl.plant.name) + "_plant", nx=cl.plant.nx, nu=cl.plant.nu, ny=cl.plant.ny,
                   nd_stride=max(cl.plant.nd, 1), assign=assign)
    files["driver.c"] = environment().get_template("replay.c.jinja").render(**ctx)
    return files


def fuzz_source(key: str, precision: str = "double", n_calls: int = FUZZ_CALLS) -> dict[str, str]:
    law = _law(key)
    files = dict(law_files(key, precision))
    prefix = law_prefix(law, precision)
    ctx = _ctx(f"{law.title} fuzz", "fuzz.c", precision)
    ctx.update(law=prefix, P=prefix.upper(), real=precision, inputs=[s.name for s in law.inputs],
               outputs=[s.name for s in law.outputs], n_calls=int(n_calls))
    files["fuzz.c"] = environment().get_template("fuzz.c.jinja").render(**ctx)
    return files


def short_loop(case, sc, key: str, n_max: int):
    """The scene's closed loop of ``key`` cut to its first ``n_max`` samples."""
    cl = sc.closed_loop(case, key)
    N = min(cl.N, int(n_max))
    short = type(cl)(cl.law, cl.plant, N, {k: v[:N] for k, v in cl.exo_dict.items()}, dist=cl.dist[:N], x0=cl.x0,
                     law_params=cl.values, n_sub=cl.n_sub)
    short.theta = cl.theta
    return short


def law_scene(case, key: str):
    """The first verified scene of ``case`` that runs ``key`` (as ``smcgen run`` verifies it)."""
    from smcgen.cli import verify_pairs

    for sc, k in verify_pairs(case):
        if k == key:
            return sc
    return None


# --- stand-alone examples ---------------------------------------------------------------------------
EXAMPLE_SAMPLES = 10_000  # closed-loop samples of the example (0.2 s for GTESTD, 1 s for PDA)
EXAMPLE_POINTS = 250  # recorded reference points (linear interpolation in between)


def example_scene(case):
    """The verified scene with the most generated laws among those running the proposed law."""
    gen = [e.key for e in case.law_entries() if e.generate]
    proposed = [e.key for e in case.law_entries() if e.proposed and e.generate] or gen[:1]
    best = None
    for sc in case.scenarios():
        if not sc.verify or not any(k in sc.laws for k in proposed):
            continue
        laws = [k for k in sc.laws if k in gen]
        if best is None or len(laws) > len(best[1]):
            best = (sc, laws)
    return best


def _interp(rows: np.ndarray, N: int, D: int) -> np.ndarray:
    """Sample k of the recorded rows (every D samples), linearly interpolated; mirrors example_main.c."""
    k = np.arange(N)
    j = k // D
    f = (k % D).astype(float) / float(D)
    a, b = rows[j], rows[j + 1]
    return a + (b - a) * f[:, None]


def _figures(out: np.ndarray, X: np.ndarray, status_ok_until: int, N: int) -> dict:
    n = status_ok_until
    figs = {"samples_ok": n, "outputs": [], "x_final": None}
    for i in range(out.shape[1]):
        o = out[:n, i]
        if n == 0:
            figs["outputs"].append((0.0, 0.0, 0.0, 0.0))
            continue
        sa = float(np.cumsum(np.abs(o))[-1])
        sq = float(np.cumsum(o * o)[-1])
        figs["outputs"].append((sa / float(n), sq / float(n), float(np.max(np.abs(o))), float(o[-1])))
    if n == N:
        figs["x_final"] = [float(v) for v in X[N]]
    return figs


def _c_num(x: float) -> str:
    if not math.isfinite(x):
        raise SmcgenError(f"example data: non-finite value {x!r}")
    s = repr(float(x))
    return s if ("." in s or "e" in s) else s + ".0"


@functools.lru_cache(maxsize=None)
def example_files(case_key: str) -> tuple[tuple[str, str], ...]:
    """``example_main.c``, ``example_data.h``, ``example_plant.{c,h}`` and ``Makefile`` of a case."""
    from smcgen.cases import get_case
    from smcgen.simulate import ClosedLoop

    case = get_case(case_key)
    picked = example_scene(case)
    if picked is None:
        return ()
    sc, keys = picked
    loops = {k: sc.closed_loop(case, k) for k in keys}
    first = loops[keys[0]]
    plant = first.plant
    N = min(first.N, EXAMPLE_SAMPLES)
    D = max(1, math.ceil(N / EXAMPLE_POINTS))
    M = (N - 1) // D + 2  # rows 0 .. M-1 cover samples 0 .. N-1 with one row beyond
    idx = np.minimum(np.arange(M) * D, first.N - 1)
    ne, nd = len(first.exo_names), plant.nd
    rows = np.hstack([first.exo[idx], first.dist[idx]]) if ne + nd else np.zeros((M, 0))
    for k, cl in loops.items():
        if (cl.plant.name != plant.name or cl.exo_names != first.exo_names or not np.array_equal(cl.theta, first.theta)
                or not np.array_equal(cl.x0, first.x0) or cl.law.Ts != first.law.Ts or cl.n_sub != first.n_sub
                or not np.array_equal(np.hstack([cl.exo[idx], cl.dist[idx]]), rows)):
            raise SmcgenError(f"example of {case_key}: law {k} does not share the scene's plant and signals")
    sig = _interp(rows, N, D)
    laws = []
    for k in keys:
        cl0 = loops[k]
        exo = {n: sig[:, i] for i, n in enumerate(cl0.exo_names)}
        cl = ClosedLoop(cl0.law, plant, N, exo, dist=sig[:, ne:ne + nd], x0=cl0.x0, law_params=cl0.values, n_sub=cl0.n_sub)
        cl.theta = cl0.theta
        ref = cl.run_reference()
        finite = np.isfinite(ref.out).all(axis=1) & np.isfinite(ref.x[:-1]).all(axis=1)
        n_ok = int(np.argmin(finite)) if not finite.all() else N
        law = cl0.law
        defaults = law.resolve()
        overrides = [(n, cl0.values[n]) for n in law.params.names if cl0.values[n] != defaults[n]]
        laws.append({"key": k, "prefix": law_prefix(law), "label": _comment_safe(case.entry(k).label),
                     "inputs": law.inputs, "outputs": [s.name for s in law.outputs], "n_control": law.n_control,
                     "overrides": [(n, _c_num(v)) for n, v in overrides],
                     "figures": _figures(ref.out, ref.x, n_ok, N)})
    ynames = [s.name for s in plant.outputs]
    for L in laws:
        L["assign"] = []
        for s in L["inputs"]:
            if s.name in first.exo_names:
                L["assign"].append((s.name, f"sig[{first.exo_names.index(s.name)}]"))
            elif s.name in ynames:
                L["assign"].append((s.name, f"y[{ynames.index(s.name)}]"))
            else:
                raise SmcgenError(f"example of {case_key}: input {s.name!r} of {L['key']} has no source")
        fig = L["figures"]
        L["fig_outputs"] = [[_c_num(v) for v in row] for row in fig["outputs"]]
        L["x_final"] = None if fig["x_final"] is None else [_c_num(v) for v in fig["x_final"]]
        L["samples_ok"] = fig["samples_ok"]
    pprefix = c_identifier(plant.name) + "_plant"
    pf = plant_sources(plant, first.law.Ts, first.n_sub, "double").files
    files = {
        "example_plant.h": pf[pprefix + ".h"].replace(f" * {pprefix}.h\n", " * example_plant.h\n", 1),
        "example_plant.c": pf[pprefix + ".c"].replace(f" * {pprefix}.c\n", " * example_plant.c\n", 1)
        .replace(f'#include "{pprefix}.h"', '#include "example_plant.h"'),
    }
    ctx = _ctx(f"{case.title}: stand-alone example", "example_data.h", "double", "example")
    ctx.update(case=case_key, scene=sc.key, scene_title=_comment_safe(sc.title), N=N, D=D, M=M, ncol=ne + nd, ne=ne, nd=nd,
               rows=[[_c_num(v) for v in r] for r in rows], Ts=repr(first.law.Ts), n_sub=first.n_sub,
               x0=[_c_num(v) for v in first.x0], theta=[_c_num(v) for v in first.theta], nx=plant.nx, ny=plant.ny,
               nu=plant.nu, ntheta=len(first.theta), plant=pprefix, laws=laws, signal_names=first.exo_names,
               dist_names=[f"d{i}" for i in range(nd)], ynames=ynames)
    env = environment()
    files["example_data.h"] = env.get_template("example_data.h.jinja").render(**ctx)
    ctx["file_name"] = "example_main.c"
    files["example_main.c"] = env.get_template("example_main.c.jinja").render(**ctx)
    files["Makefile"] = env.get_template("Makefile.jinja").render(**ctx)
    return tuple(sorted(files.items()))


def committed_files(resources: bool = True) -> dict[str, str]:
    """``{path relative to generated/: text}`` of every file this module commits."""
    from smcgen.cases import all_cases

    out = {}
    for key in all_cases():
        for fn, text in example_files(key):
            out[f"{key}/{fn}"] = text
    if resources:
        from .resources import report_files

        out.update(report_files())
    return out


def write_committed(out_dir: str | Path = "generated", resources: bool = True) -> list[Path]:
    out = Path(out_dir)
    paths = []
    for rel, text in sorted(committed_files(resources).items()):
        p = out / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        data = text.encode("ascii")
        if not p.exists() or p.read_bytes() != data:
            p.write_bytes(data)
        paths.append(p)
    return paths


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m smcgen.codegen.firmware",
                                 description="write the firmware examples and resource reports under generated/<case>/")
    ap.add_argument("--out", default="generated")
    ap.add_argument("--no-resources", action="store_true", help="only the examples")
    args = ap.parse_args(argv)
    for p in write_committed(args.out, not args.no_resources):
        print(p)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
