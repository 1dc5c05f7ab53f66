"""Compile generated C: the one place that knows compilers, flags and the build cache.

* :data:`STRICT_FLAGS`, :data:`FLOAT_FLAGS`, :data:`EXACT_FLAGS`, :data:`OPT_FLAGS`,
  :data:`M4F_FLAGS`, :data:`SANITIZE_FLAGS` -- the flag sets (strict warnings; float-only checks;
  the floating-point semantics that make the C perform CasADi's operations one by one; the
  Cortex-M4F target; the sanitizers);
* :func:`find_compiler` -- ``$CC`` or the first of cc, gcc, clang;
* :func:`compile_c` -- compile ``{file name: text}`` with any compiler and flags into an object, an
  executable or a shared library, cached by the SHA-256 of the whole compiler command, flags and
  sources; each cache entry carries a manifest of its files' SHA-256, verified before use, and the
  cache must be private to the user (``-fstack-usage`` files kept);
* :func:`compile_shared` -- a shared library with the host compiler, strict and exact flags (what
  the compiled closed loops load);
* :func:`compile_check` -- a warnings-as-errors compile to objects, nothing cached;
* :func:`symbols`, :func:`undefined_symbols`, :func:`double_precision_symbols`,
  :func:`section_sizes` -- what an object contains.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from smcgen.core.diskcache import CacheError, cache_dir
from smcgen.core.diskcache import private as _private
from smcgen.core.diskcache import sha256_file as _sha256
from smcgen.core.params import SmcgenError

__all__ = [
    "STRICT_FLAGS", "FLOAT_FLAGS", "EXACT_FLAGS", "OPT_FLAGS", "M4F_CC", "M4F_FLAGS", "SANITIZE_FLAGS", "HOST_CCS",
    "DOUBLE_LIBM", "COMPILER_ENV", "MANIFEST", "Build", "CompileError", "CompilerNotFound", "binutil", "compile_c",
    "compile_check", "compile_shared", "compiler_identity", "double_precision_symbols", "find_compiler", "have",
    "section_sizes", "symbols", "tool_version", "undefined_symbols"
]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow", "-Werror")
FLOAT_FLAGS = STRICT_FLAGS + ("-Wdouble-promotion", "-Wfloat-conversion")
# -ffp-contract=off: no fused multiply-add, so the C performs CasADi's operations one by one.
EXACT_FLAGS = ("-ffp-contract=off", "-fno-fast-math")
OPT_FLAGS = ("-O2",)
M4F_CC = "arm-none-eabi-gcc"
M4F_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os")
SANITIZE_FLAGS = ("-fsanitize=address,undefined,float-divide-by-zero", "-fno-sanitize-recover=all",
                  "-fno-omit-frame-pointer", "-g", "-O1")
HOST_CCS = ("gcc", "clang")

# C99 <math.h> double functions (their float versions end in f)
DOUBLE_LIBM = frozenset(
    "acos asin atan atan2 cos sin tan cosh sinh tanh acosh asinh atanh exp exp2 expm1 frexp ldexp log log10 "
    "log1p log2 logb ilogb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma tgamma ceil floor "
    "nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo copysign nan nextafter "
    "nexttoward fdim fmax fmin fma".split()
)
_DOUBLE_HELPER = re.compile(r"^(__aeabi_d\w*|__aeabi_\w*2d|__\w*df\d?|__\w*df\w*)$")


def have(tool: str) -> bool:
    """Whether ``tool`` is on PATH."""
    return shutil.which(tool) is not None


@functools.lru_cache(maxsize=None)
def tool_version(tool: str) -> str:
    try:
        out = subprocess.run(tool.split() + ["--version"], capture_output=True, text=True, timeout=30).stdout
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


def _compile_error(cc: str, flags: Sequence[str], what: str, stderr: str) -> "CompileError":
    """A :class:`CompileError` whose first line says what failed and the compiler's first error
    (``--quiet`` shows only that line); the flags and the compiler's messages follow."""
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    first = next((ln for ln in lines if re.search(r"\b(fatal )?error\b", ln)), lines[0] if lines else "no message")
    return CompileError(f"C compilation of {what} failed ({cc}): {first}\nflags: {' '.join(flags)}\n{stderr[:4000]}")


def compiler_identity(cc: str) -> str:
    """Everything about the compiler command ``cc`` that can change its output: the whole command
    (every word of ``$CC``), the executable it resolves to (path, size, modification time), its
    ``--version`` text and the environment variables gcc and clang read."""
    words = cc.split()
    exe = shutil.which(words[0]) if words else None
    real = os.path.realpath(exe) if exe else (words[0] if words else "")
    try:
        st = os.stat(real)
        stamp = [st.st_size, st.st_mtime_ns]
    except OSError:
        stamp = None
    env = {k: os.environ[k] for k in COMPILER_ENV if k in os.environ}
    return json.dumps({"cc": cc, "exe": real, "stamp": stamp, "version": _version_text(cc), "env": env}, sort_keys=True)


@functools.lru_cache(maxsize=None)
def _version_text(cc: str) -> str:
    try:
        r = subprocess.run(cc.split() + ["--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return r.stdout + r.stderr


# environment variables that change what gcc / clang compile or link
COMPILER_ENV = ("CPATH", "C_INCLUDE_PATH", "LIBRARY_PATH", "GCC_EXEC_PREFIX", "COMPILER_PATH", "SOURCE_DATE_EPOCH",
                "CCC_OVERRIDE_OPTIONS", "LD_LIBRARY_PATH")
MANIFEST = "manifest.json"


def _valid_entry(entry: Path, key: str, target: str) -> bool:
    """Whether ``entry`` is a complete build of ``key``: its manifest lists ``target`` and every file
    with the SHA-256 it was built with.  Raises :class:`CacheError` for an entry that is not private."""
    try:
        os.lstat(entry)
    except FileNotFoundError:
        return False
    _private(entry, "build cache entry")
    try:
        man = json.loads((entry / MANIFEST).read_text())
        files = man["files"]
        if man.get("key") != key or target not in files:
            return False
        present = sorted(p.name for p in entry.iterdir() if p.name != MANIFEST)
        if present != sorted(files):
            return False
        for fn, digest in files.items():
            _private(entry / fn, "build cache file")
            if _sha256(entry / fn) != digest:
                return False
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return True


def _discard(entry: Path, root: Path) -> None:
    """Move a bad entry out of the way (atomically) and delete it."""
    trash = Path(tempfile.mkdtemp(prefix=f"{entry.name}.bad.", dir=root))
    try:
        os.rename(entry, trash / "old")
    except FileNotFoundError:
        pass
    shutil.rmtree(trash, ignore_errors=True)


def compile_c(cc: str, sources: Mapping[str, str], flags: Sequence[str], kind: str = "obj",
              libs: Sequence[str] = (), name: str = "fw") -> Build:
    """Compile ``{file name: text}`` with ``cc``; ``kind`` is ``obj`` (one object of all ``.c``
    files, linked relocatably), ``exe`` or ``shared``.  Raises :class:`CompileError` with the
    compiler's messages.

    Builds are cached under :func:`cache_dir`, keyed by the SHA-256 of :func:`compiler_identity`,
    ``kind``, every flag, library and source.  Each entry has a manifest with the SHA-256 of every
    file it holds; an entry is used only if the manifest matches (else it is rebuilt: a truncated,
    replaced or deleted file never gets loaded) and only if it, its files and the cache folder are
    owned by the current user and not writable by others (else :class:`CacheError`).  A build runs
    in a temporary folder created exclusively (unique per process, thread and call) and is renamed
    into place, so concurrent builds of one key do not collide.
    """
    if kind not in ("obj", "exe", "shared"):
        raise ValueError(f"kind = {kind!r} violates kind in ('obj', 'exe', 'shared')")
    h = hashlib.sha256()
    h.update((compiler_identity(cc) + "\0" + kind + "\0" + "\0".join(list(flags) + ["--libs"] + list(libs))).encode())
    for fn in sorted(sources):
        h.update(fn.encode() + b"\0" + sources[fn].encode() + b"\0")
    key = h.hexdigest()
    root = cache_dir()
    entry = root / f"{name}-{key[:24]}"
    target = {"obj": "out.o", "exe": "out.exe", "shared": "libout.so"}[kind]
    if _valid_entry(entry, key, target):
        return Build(entry, entry / target, (entry / "stderr.txt").read_text())
    tmp = Path(tempfile.mkdtemp(prefix=f"{entry.name}.tmp{os.getpid()}.{threading.get_ident()}.", dir=root))
    try:
        stderr = _build(cc, sources, flags, kind, libs, tmp, target)
        (tmp / "stderr.txt").write_text(stderr)
        files = {p.name: _sha256(p) for p in sorted(tmp.iterdir())}
        (tmp / MANIFEST).write_text(json.dumps({"key": key, "compiler": json.loads(compiler_identity(cc)), "kind": kind,
                                                "flags": list(flags), "libs": list(libs), "files": files},
                                               indent=1, sort_keys=True))
        for _ in range(3):
            try:
                os.rename(tmp, entry)
                tmp = None
                break
            except OSError:  # an entry exists: another build of this key finished first, or a bad one
                if _valid_entry(entry, key, target):
                    break
                _discard(entry, root)
        else:
            raise CacheError(f"build cache entry {entry} keeps being replaced; is another process writing to {root}?")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if not _valid_entry(entry, key, target):
        raise CacheError(f"build cache entry {entry} changed while it was installed; is another process writing to {root}?")
    return Build(entry, entry / target, (entry / "stderr.txt").read_text())


def _build(cc, sources, flags, kind, libs, tmp: Path, target: str) -> str:
    """Compile ``sources`` in ``tmp`` into ``tmp/target``; returns the compiler's messages."""
    for fn, text in sources.items():
        (tmp / fn).write_text(text)
    cfiles = sorted(fn for fn in sources if fn.endswith(".c"))
    base = cc.split() + list(flags) + ["-I", "."]
    if kind == "obj":
        # one object per file (stack-usage files named after each), then a relocatable link
        errs = []
        objs = []
        for c in cfiles:
            r = subprocess.run(base + ["-fstack-usage", "-c", c, "-o", c[:-2] + ".o"], capture_output=True, text=True, cwd=tmp)
            errs.append(r.stderr)
            if r.returncode != 0:
                raise _compile_error(cc, flags, c, r.stderr)
            objs.append(c[:-2] + ".o")
        if len(objs) == 1:
            os.replace(tmp / objs[0], tmp / target)
        else:
            r = subprocess.run([binutil(cc, "ld"), "-r", "-o", target] + objs, capture_output=True, text=True, cwd=tmp)
            if r.returncode != 0:
                raise _compile_error(binutil(cc, "ld"), ["-r"], "the relocatable link of " + ", ".join(objs), r.stderr)
        return "".join(errs)
    extra = ["-fPIC", "-shared"] if kind == "shared" else []
    r = subprocess.run(base + extra + cfiles + ["-o", target] + list(libs), capture_output=True, text=True, cwd=tmp)
    if r.returncode != 0:
        raise _compile_error(cc, flags, ", ".join(cfiles), r.stderr)
    return r.stderr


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


class CompilerNotFound(SmcgenError):
    """No C compiler (exit code 4)."""

    exit_code = 4


class CompileError(SmcgenError):
    """The C compiler rejected generated sources (exit code 5)."""

    exit_code = 5


def find_compiler() -> str:
    """``$CC``, else the first of cc, gcc, clang on PATH."""
    cc = os.environ.get("CC")
    if cc:
        exe = shutil.which(cc.split()[0])
        if exe is None:
            raise CompilerNotFound(f"CC = {cc!r} is not an executable on PATH; install a C compiler or unset CC")
        return cc
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return name
    raise CompilerNotFound(
        "no C compiler found: set CC or install one of cc, gcc, clang (e.g. 'apt-get install gcc')"
    )


def compile_shared(sources: Mapping[str, str], name: str, extra_flags: Sequence[str] = (),
                   libs: Sequence[str] = ("-lm",), strict: bool = True) -> Path:
    """A shared library of ``{file name: text}`` built with the host compiler; cached by content.

    Flags: :data:`STRICT_FLAGS` (``strict=False`` keeps only ``-std=c99``, for third-party code such
    as CasADi's own generated C in benchmarks), :data:`OPT_FLAGS`, :data:`EXACT_FLAGS`, then
    ``extra_flags``.  The cache key covers the compiler's identification, every flag and source.
    """
    cc = find_compiler()
    flags = (list(STRICT_FLAGS) if strict else ["-std=c99"]) + list(OPT_FLAGS) + list(EXACT_FLAGS) + list(extra_flags)
    return compile_c(cc, sources, flags, "shared", libs, name=name).output


def compile_check(sources: Mapping[str, str], flags: Sequence[str], cc: str | None = None) -> subprocess.CompletedProcess:
    """Compile every ``.c`` of ``sources`` to an object with ``flags`` (warnings-as-errors checks)."""
    cc = cc or find_compiler()
    with tempfile.TemporaryDirectory() as d:
        for fn, text in sources.items():
            Path(d, fn).write_text(text)
        cfiles = sorted(fn for fn in sources if fn.endswith(".c"))
        cmd = cc.split() + list(flags) + ["-I", d, "-c"] + [str(Path(d, c)) for c in cfiles]
        return subprocess.run(cmd, capture_output=True, text=True, cwd=d)
