"""Find a C compiler, compile generated sources, cache the results by content hash."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
from pathlib import Path
from typing import Mapping, Sequence

from smcgen.params import SmcgenError

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
# -ffp-contract=off: no fused multiply-add, so the C performs CasADi's operations one by one.
EXACT_FLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math")


class CompilerNotFound(SmcgenError):
    exit_code = 4


class CompileError(SmcgenError):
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


def cache_dir() -> Path:
    d = Path(os.environ.get("SMCGEN_CACHE", Path.home() / ".cache" / "smcgen"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def _compiler_id(cc: str) -> str:
    try:
        out = subprocess.run(cc.split() + ["--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.TimeoutExpired):
        out = ""
    return out.splitlines()[0] if out else cc


def compile_shared(sources: Mapping[str, str], name: str, extra_flags: Sequence[str] = (),
                   libs: Sequence[str] = ("-lm",), strict: bool = True) -> Path:
    """Compile ``{file name: text}`` into a shared library; reuse a cached build of identical input.

    The cache key is the SHA-256 of the compiler's identification, the flags and every source, so a
    changed law, plant, template or flag rebuilds and anything else is loaded from the cache.
    ``strict=False`` drops the warnings-as-errors flags (for third-party code such as CasADi's own
    generated C in benchmarks); the optimisation and floating-point flags are the same.
    """
    cc = find_compiler()
    flags = (list(STRICT_FLAGS) if strict else ["-std=c99"]) + list(EXACT_FLAGS) + ["-fPIC", "-shared"] + list(extra_flags)
    h = hashlib.sha256()
    h.update(_compiler_id(cc).encode())
    h.update("\0".join(flags + list(libs)).encode())
    for fn in sorted(sources):
        h.update(fn.encode() + b"\0" + sources[fn].encode() + b"\0")
    key = h.hexdigest()[:20]
    out_dir = cache_dir() / f"{name}-{key}"
    lib = out_dir / f"lib{name}.so"
    if lib.exists():
        return lib
    tmp = out_dir.with_name(out_dir.name + f".tmp{os.getpid()}")
    tmp.mkdir(parents=True, exist_ok=True)
    for fn, text in sources.items():
        (tmp / fn).write_text(text)
    cfiles = sorted(fn for fn in sources if fn.endswith(".c"))
    cmd = cc.split() + flags + ["-I", str(tmp)] + [str(tmp / c) for c in cfiles] + ["-o", str(tmp / lib.name)] + list(libs)
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise CompileError(f"C compilation of {name} failed ({' '.join(cmd[:1])}):\n{r.stderr[:4000]}")
    try:
        tmp.rename(out_dir)
    except OSError:  # another process won the race; use its build
        shutil.rmtree(tmp, ignore_errors=True)
    return lib


def compile_check(sources: Mapping[str, str], flags: Sequence[str], cc: str | None = None) -> subprocess.CompletedProcess:
    """Compile every ``.c`` of ``sources`` to an object with ``flags`` (warnings-as-errors checks)."""
    import tempfile

    cc = cc or find_compiler()
    with tempfile.TemporaryDirectory() as d:
        for fn, text in sources.items():
            Path(d, fn).write_text(text)
        cfiles = sorted(fn for fn in sources if fn.endswith(".c"))
        cmd = cc.split() + list(flags) + ["-I", d, "-c"] + [str(Path(d, c)) for c in cfiles]
        return subprocess.run(cmd, capture_output=True, text=True, cwd=d)
