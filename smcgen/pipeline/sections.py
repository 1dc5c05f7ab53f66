"""Content keys of the report's sections: what each result of ``smcgen run`` depends on.

``smcgen run`` assembles its report from sections -- the run of one law on one scene, a case
study's tables and plots, its extra studies, the HTML of one law, the verification of one law --
and stores each in the result cache (:func:`smcgen.core.diskcache.store`) under the SHA-256 of
everything it depends on.  A section whose key is in the cache is reused, any other is computed:

* a run (:func:`loop_digest`): the law's step and tag graphs, structural options, slots and signal names,
  its parameter values and initial memory, the plant's symbolic definition (graph, parameters,
  initial state), the scene's signals (every sample of the exogenous inputs, disturbances and
  measurement noise), the sample count and start time, the RK4 sub-steps, the source of the code
  that simulates (``smcgen.core``, ``smcgen.codegen`` with its C templates), the compiler and the
  library versions (:func:`versions`);
* a law's section (:func:`law_digest`): the law's graphs, names, parameters and assumptions with
  their defaults and conditions, the source of the law's and of its analysis's modules, the plant
  it is analysed on;
* a case study's tables, plots and extra studies: the keys of the runs they read (or the digests
  of the case's laws), the files of the case study (:meth:`smcgen.core.case.CaseStudy.source_files`:
  its package, committed results and tuned gains, or a user's model file) and the source of
  ``smcgen.core`` and ``smcgen.pipeline`` (except the modules that only schedule and assemble).

What cannot be keyed: a plot's look also depends on the Matplotlib style of the process (rcParams,
fonts installed); its version is part of the key, a changed style or font is not -- ``smcgen run
--recompute`` recomputes every section.  A case's own module importing another local file is seen
only through that file's effect on the graphs.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import json
import os
import platform
import sys
from pathlib import Path

import casadi
import matplotlib
import numpy as np
import scipy
import sympy

from smcgen import __version__
from smcgen.cbuild import compiler
from smcgen.codegen import generate as _generate
from smcgen.core.diskcache import key_digest, plant_fingerprint

__all__ = ["ORCHESTRATION", "tree_digest", "files_digest", "versions", "simulation_code", "report_code",
           "law_digest", "loop_digest", "case_digest", "closure_digest", "closure_files", "recipe_digest"]

_PKG = Path(__file__).resolve().parent.parent  # smcgen/
CORE = _PKG / "core"
PIPELINE = _PKG / "pipeline"
# the modules of the pipeline that schedule sections and assemble the report: no figure depends on them
ORCHESTRATION = ("run.py", "sections.py")


def tree_digest(folder: str, exclude: tuple[str, ...] = ()) -> str:
    """SHA-256 of every source file under ``folder`` (``.py``, ``.jinja``, ``.c``, ``.h``, ``.json``,
    names and bytes, in sorted order), except the file names in ``exclude``; a file is read again only
    when its modification time or size changed."""
    h = hashlib.sha256()
    root = Path(folder)
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".jinja", ".c", ".h", ".json", ".ld", ".S") and p.name not in exclude \
                and "__pycache__" not in p.parts and p.is_file():
            h.update(key_digest(p.relative_to(root).as_posix(), _file_digest(str(p))).encode())
    return h.hexdigest()


_FILES: dict = {}  # {path: (mtime_ns, size, digest)}


def _file_digest(path: str) -> str:
    """SHA-256 of a file, read again when its modification time or size changed (a model file edited
    between two reports of one process)."""
    try:
        st = os.stat(path)
        got = _FILES.get(path)
        if got and got[:2] == (st.st_mtime_ns, st.st_size):
            return got[2]
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        _FILES[path] = (st.st_mtime_ns, st.st_size, digest)
        return digest
    except OSError:
        return "missing:" + path


def files_digest(paths) -> str:
    """SHA-256 of the named files (each path and content; a folder: every source file under it)."""
    parts = []
    for p in sorted(str(x) for x in paths):
        parts += [p, tree_digest(p) if Path(p).is_dir() else _file_digest(p)]
    return key_digest(*parts)


def _codegen_dir() -> Path:
    return Path(_generate.__file__).resolve().parent


def _cbuild_dir() -> Path:
    return Path(compiler.__file__).resolve().parent


@functools.lru_cache(maxsize=None)
def versions() -> tuple:
    """The versions every section depends on: Python, smcgen, NumPy, SciPy, SymPy, CasADi, Matplotlib,
    and the C compiler's identification (command, executable, ``--version``)."""
    try:
        cc = compiler.compiler_identity(compiler.find_compiler())
    except Exception as exc:  # noqa: BLE001 - no compiler: a run then fails on its own, the key says so
        cc = f"no compiler: {exc}"
    return (platform.python_version(), __version__, np.__version__, scipy.__version__, sympy.__version__,
            casadi.__version__, matplotlib.__version__, cc)


@functools.lru_cache(maxsize=None)
def simulation_code() -> str:
    """Digest of the code that simulates a closed loop (``smcgen.core``, ``smcgen.codegen`` and its templates,
    ``smcgen.cbuild``)."""
    return key_digest(tree_digest(str(CORE)), tree_digest(str(_codegen_dir())), tree_digest(str(_cbuild_dir())), versions())


@functools.lru_cache(maxsize=None)
def report_code() -> str:
    """Digest of the code that turns runs into tables, plots and HTML (:func:`simulation_code`, and
    ``smcgen.pipeline`` except :data:`ORCHESTRATION`)."""
    return key_digest(simulation_code(), tree_digest(str(PIPELINE), ORCHESTRATION))


def _modules_of(obj) -> list[str]:
    mods = []
    for c in type(obj).__mro__:
        m = sys.modules.get(c.__module__)
        path = getattr(m, "__file__", None)
        if path and c.__module__ not in ("builtins",):
            mods.append(str(Path(path).resolve()))
    return sorted(set(mods))


def _params(pset) -> list:
    return [(p.name, repr(float(p.default)), p.unit, tuple(c.text for c in p.conditions)) for p in pset]


def law_digest(law, sources: bool = True) -> str:
    """SHA-256 of a law's definition: class, name, title, Ts, options, step and tag graphs (CasADi
    serialization), slots, signals, parameters and assumptions (defaults, units, conditions), the
    plant it is analysed on and (``sources``) the source of the modules of the law's and its
    analysis's classes (what its equations and conditions are derived by; a run needs only the graphs)."""
    analysis = law.analysis() if sources else None
    plant = getattr(law, "plant", None)
    return key_digest("law", type(law).__module__, type(law).__qualname__, law.name, law.title, repr(law.Ts),
                      repr(sorted((k, repr(v)) for k, v in law.options.items())),
                      law.step_function.serialize(), law.tag_function.serialize(),
                      repr([(s.name, s.size, repr(s.init) if hasattr(s, "init") else "") for s in law.slots]),
                      json.dumps(law.describe(), sort_keys=True, default=str),
                      _params(law.params), _params(law.assumptions),
                      files_digest(_modules_of(law) + (_modules_of(analysis) if analysis is not None else [])) if sources else "",
                      plant_fingerprint(plant) if plant is not None else "no plant")


def _array(a) -> str:
    if a is None:
        return "none"
    a = np.ascontiguousarray(np.asarray(a, dtype=float))
    return key_digest(repr(a.shape), hashlib.sha256(a.tobytes()).hexdigest())


def loop_digest(cl) -> str:
    """SHA-256 of what a run of the closed loop ``cl`` depends on (module docstring): the law's
    definition, parameter values, initial memory and accepted input ranges; the plant's definition,
    parameters and initial state; every sample of the scene's signals; the code and versions."""
    return key_digest("loop", law_digest(cl.law, sources=False), plant_fingerprint(cl.plant), cl.N, repr(cl.t0), cl.n_sub,
                      list(cl.exo_names), _array(cl.exo), _array(cl.dist), _array(cl.y_noise), _array(cl.x0),
                      _array(cl.theta), _array(cl.p), _array(cl.z0), _array(cl.in_min), _array(cl.in_max),
                      sorted((k, repr(v)) for k, v in cl.values.items()), simulation_code())


def case_digest(case) -> str:
    """SHA-256 of a case study's own files (:meth:`~smcgen.core.case.CaseStudy.source_files`) and of
    :func:`report_code`."""
    return key_digest("case", case.key, type(case).__module__, type(case).__qualname__,
                      files_digest(case.source_files()), report_code())


def _is_ours(name: str) -> bool:
    return name == "smcgen" or name.startswith(("smcgen.", "_smcgen_user_"))


def closure_digest(module_name: str, skip: tuple[str, ...] = ()) -> str:
    """SHA-256 of the source of module ``module_name`` and of every smcgen module it reaches through
    its globals (imported modules, and the modules of imported functions and classes), transitively,
    except the modules ``skip`` (not entered): the code that constructs a case's scenes or a law's graph."""
    return files_digest(_closure(module_name, id(sys.modules.get(module_name)), tuple(sorted(skip))))


def closure_files(module_name: str) -> tuple[str, ...]:
    """The module names :func:`closure_digest` reaches from ``module_name``."""
    return _closure(module_name, id(sys.modules.get(module_name)), (), names=True)


@functools.lru_cache(maxsize=None)
def _imported(path: str, package: str) -> tuple[str, ...]:
    """The modules the source file ``path`` imports (``import a.b``; ``from a import b``: ``a.b`` when it
    is a module, else ``a``; relative imports resolved against ``package``), whatever names it binds."""
    try:
        tree = ast.parse(Path(path).read_bytes())
    except (OSError, SyntaxError, ValueError):
        return ()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".") if package else []
                parts = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                base = ".".join(parts + ([node.module] if node.module else []))
            subs = [f"{base}.{a.name}" for a in node.names]
            out += subs
            if not all(m in sys.modules for m in subs):  # a name the package itself defines: the package's code
                out.append(base)
    return tuple(out)


@functools.lru_cache(maxsize=None)
def _closure(module_name: str, ident: int, skip: tuple[str, ...], names: bool = False) -> tuple[str, ...]:
    seen, stack, files = set(skip), [module_name], []
    while stack:
        name = stack.pop()
        if name in seen:
            continue
        seen.add(name)
        mod = sys.modules.get(name)
        path = getattr(mod, "__file__", None)
        if mod is None:
            continue
        refs = []
        if path:
            files.append(str(Path(path).resolve()))
            refs += _imported(str(Path(path).resolve()), getattr(mod, "__package__", None) or "")
        for v in list(vars(mod).values()):
            refs.append(v.__name__ if isinstance(v, type(sys)) else getattr(v, "__module__", None))
        for ref in refs:
            if isinstance(ref, str) and _is_ours(ref) and ref not in seen and ref in sys.modules:
                stack.append(ref)
    return tuple(sorted(seen - set(skip))) if names else tuple(files)


def recipe_digest(case, law_module: str, other_law_modules=(), *parts) -> str:
    """SHA-256 of what constructs one of a case's closed loops or laws -- the case's files, the code
    its module reaches except the modules of its other laws' classes, the code the law's module
    reaches (:func:`closure_digest`), the pipeline's code and versions (:func:`case_digest`) -- and of
    ``parts`` (a scene, a law, options): the key under which the digests of the constructed graphs
    are remembered, so an unchanged case builds no graph to find its results, and an edited law's
    file rebuilds only the graphs of the laws whose code reaches it."""
    own = set(closure_files(law_module))
    skip = tuple(m for m in other_law_modules if m not in own)
    return key_digest("recipe", case_digest(case), simulation_code(), closure_digest(type(case).__module__, skip),
                      closure_digest(law_module), *parts)
