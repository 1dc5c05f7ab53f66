"""Where a committed result was computed, and how far a re-computation of it may move.

A figure that passes through libm (``exp``, ``pow``, ``sin``, ...) inside a long or chaotic closed
loop depends on the last bits libm returns, and those depend on the CPU: glibc picks its FMA / AVX2
variants of these functions when a program loads, and the closed loop (MFNN learning, adaptive gains,
sliding-mode switching) can amplify a one-ulp difference into the third digit.  So a committed result
file records the host it was computed on (:func:`host_record`) and, per figure, a tolerance measured
across code paths (:func:`measure`, docs/reproducibility.md):

* the same computation run under every entry of :data:`CODE_PATHS` (glibc's default variants, and its
  variants without AVX2 and FMA, selected by ``GLIBC_TUNABLES``), each in a fresh process, and
* the same computation with an input nudged by one and two ulps (what each case perturbs is said
  where its figures are computed), which exposes the loop's amplification of last-bit differences of
  any origin (another CPU's NumPy kernels, another compiler).

The tolerance of a figure is :data:`FACTOR` times its largest relative deviation from the committed
value over those variants, and at least :data:`REL_FLOOR`.  A figure that is not finite on every
variant, or a non-float figure that changes on one, is recorded as unstable; the check then requires
only the committed value's kind (finite or not) and says so.

Bit-exact comparisons stay where both sides run in one process on one machine (generated C against
the reference, ``generated/`` against its regeneration).
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from smcgen.core.diskcache import write_atomic
from smcgen.core.params import SmcgenError

__all__ = ["CODE_PATHS", "FACTOR", "REL_FLOOR", "host_record", "flatten", "relative_deviation", "measure",
           "Reproduction", "stable_digits", "run_in_path", "nudge", "record_in_file", "write_json"]

#: The code paths a figure is recomputed on: name -> environment settings (glibc selects the variants
#: of its libm functions at load time from the CPU's features, less those the tunable masks).
CODE_PATHS: dict[str, dict[str, str]] = {
    "glibc default variants": {},
    "glibc without AVX2 and FMA": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"},
}
#: Tolerance = FACTOR x the largest deviation measured: the maximum over a handful of variants samples
#: the spread of a chaotic loop's outcome, and another host draws from the same spread (the figure of a
#: new draw exceeds the largest of n earlier draws with probability 1/(n+1); a margin of 4 covers the tail).
FACTOR = 4.0
#: Smallest relative tolerance: what these comparisons used before the spread was measured; it held for
#: every figure that is not amplified by its loop between an Intel and an AMD host (sums of ~1e5 samples
#: keep ~1e-12 of their last-bit differences).
REL_FLOOR = 1e-9
_CPU_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f")


def _cpuinfo() -> tuple[str, str, list[str]]:
    model, vendor, flags = platform.processor() or platform.machine(), "", []
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            key = key.strip()
            if key == "model name" and model in ("", platform.machine(), platform.processor()):
                model = val.strip()
            elif key == "vendor_id" and not vendor:
                vendor = val.strip()
            elif key == "flags" and not flags:
                flags = val.split()
    except OSError:
        pass
    return model, vendor, flags


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "not installed"


def host_record() -> dict:
    """Where a result is computed: CPU, its libm-relevant flags, glibc, and the numerical libraries.

    Returns
    -------
    dict
        ``cpu``, ``vendor``, ``cpu_flags`` (which of SSE4.2, AVX, AVX2, FMA, AVX-512F the CPU has: glibc
        and NumPy choose their kernels by them), ``cores``, ``os``, ``glibc``, ``glibc_tunables`` (the
        environment's ``GLIBC_TUNABLES``, empty for glibc's default choice), ``python``, ``numpy``,
        ``scipy``, ``casadi``.

    Examples
    --------
    >>> rec = host_record()
    >>> sorted(rec) == sorted(["cpu", "vendor", "cpu_flags", "cores", "os", "glibc", "glibc_tunables",
    ...                        "python", "numpy", "scipy", "casadi"])
    True
    """
    model, vendor, flags = _cpuinfo()
    try:
        libc = os.confstr("CS_GNU_LIBC_VERSION") or ""
    except (ValueError, OSError, AttributeError):
        libc = " ".join(platform.libc_ver())
    return {"cpu": model, "vendor": vendor, "cpu_flags": {f: f in flags for f in _CPU_FLAGS}, "cores": os.cpu_count(),
            "os": f"{platform.system()} {platform.release()} {platform.machine()}", "glibc": libc,
            "glibc_tunables": os.environ.get("GLIBC_TUNABLES", ""), "python": platform.python_version(),
            "numpy": _version("numpy"), "scipy": _version("scipy"), "casadi": _version("casadi")}


def flatten(obj, prefix: str = "") -> dict:
    """Leaves of nested dicts and lists, keyed by their dotted path (``"R0.case2.mae"``).

    Parameters
    ----------
    obj : dict, list or scalar
        A result as JSON holds it.
    prefix : str
        Path of ``obj`` itself.

    Returns
    -------
    dict
        ``{path: leaf}``; lists are indexed ``path[i]``.

    Examples
    --------
    >>> flatten({"a": {"b": 1.0, "c": [2, 3]}, "d": "x"})
    {'a.b': 1.0, 'a.c[0]': 2, 'a.c[1]': 3, 'd': 'x'}
    """
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(obj, (list, tuple)):
        out = {}
        for i, v in enumerate(obj):
            out.update(flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: obj}


def _is_float(v) -> bool:
    return isinstance(v, float) and not isinstance(v, bool)


def relative_deviation(a: float, b: float) -> float:
    """``|a - b| / max(|a|, |b|)``: 0 for equal values (two NaNs, two equal infinities), inf when one is not finite.

    Parameters
    ----------
    a, b : float
        The two values.

    Returns
    -------
    float
        The relative deviation.

    Examples
    --------
    >>> relative_deviation(1.0, 1.001) < 1e-3
    True
    >>> relative_deviation(float("nan"), float("nan"))
    0.0
    """
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def nudge(x: float, ulps: int) -> float:
    """``x`` moved by ``ulps`` units in the last place (toward +inf for ``ulps > 0``).

    Parameters
    ----------
    x : float
        The value.
    ulps : int
        How many representable doubles to step.

    Returns
    -------
    float
        The nudged value.

    Examples
    --------
    >>> nudge(0.5, 1) - 0.5 == 2.0**-53
    True
    """
    x = float(x)
    for _ in range(abs(int(ulps))):
        x = math.nextafter(x, math.inf if ulps > 0 else -math.inf)
    return x


def stable_digits(rel_tol: float, at_most: int = 4) -> int:
    """Significant digits of a figure that a relative spread ``rel_tol`` leaves unchanged (1 to ``at_most``).

    Parameters
    ----------
    rel_tol : float
        The figure's relative tolerance.
    at_most : int
        The digits quoted when the figure is stable.

    Returns
    -------
    int
        ``floor(-log10(rel_tol))`` clipped to ``[1, at_most]``: a spread of 1e-3 leaves 3 digits.

    Examples
    --------
    >>> stable_digits(1e-9), stable_digits(2e-3), stable_digits(0.3)
    (4, 2, 1)
    """
    if not rel_tol > 0:
        return at_most
    return int(max(1, min(at_most, math.floor(-math.log10(rel_tol)))))


@dataclass
class Reproduction:
    """The measured tolerances of a result file's figures, and the check of a re-computation against them.

    Parameters
    ----------
    rel_tol : dict
        ``{path: relative tolerance}`` of every float figure measured; ``None`` for an unstable one.
    max_deviation : dict
        ``{path: largest relative deviation}`` over the variants (inf for a figure not finite on one).
    variants : list of str
        What was varied: the code paths and the perturbations.
    measured_on : dict
        :func:`host_record` of the measuring host.
    method : str
        How the figures were varied and the tolerance made, in words.
    """

    rel_tol: dict
    max_deviation: dict
    variants: list
    measured_on: dict
    method: str

    def to_json(self) -> dict:
        """The record as stored in a result file (key ``"reproduction"``).

        Returns
        -------
        dict
            Every field, with ``factor`` and ``floor``.
        """
        return {"method": self.method, "factor": FACTOR, "floor": REL_FLOOR, "variants": list(self.variants),
                "measured_on": self.measured_on,
                "rel_tol": {k: (None if v is None else float(v)) for k, v in sorted(self.rel_tol.items())},
                "max_deviation": {k: (None if math.isinf(v) else float(v)) for k, v in sorted(self.max_deviation.items())}}

    @classmethod
    def from_json(cls, doc: dict) -> "Reproduction":
        """Read the record of a result file.

        Parameters
        ----------
        doc : dict
            What :meth:`to_json` wrote.

        Returns
        -------
        Reproduction
            The record.

        Raises
        ------
        SmcgenError
            The record was measured with another factor or floor than this code uses.
        """
        if doc.get("factor") != FACTOR or doc.get("floor") != REL_FLOOR:
            raise SmcgenError(f"reproduction record: factor {doc.get('factor')!r} / floor {doc.get('floor')!r} differ from "
                              f"this code's {FACTOR} / {REL_FLOOR}; re-measure the tolerances")
        return cls(dict(doc["rel_tol"]), {k: (math.inf if v is None else v) for k, v in doc["max_deviation"].items()},
                   list(doc["variants"]), dict(doc["measured_on"]), doc["method"])

    def tolerance(self, path: str) -> float | None:
        """The relative tolerance of one figure (``REL_FLOOR`` for a figure the record does not list).

        Parameters
        ----------
        path : str
            The figure's path (:func:`flatten`).

        Returns
        -------
        float or None
            The tolerance; None for a figure recorded as unstable.
        """
        return self.rel_tol.get(path, REL_FLOOR)

    def digits(self, path: str, at_most: int = 4) -> int:
        """Significant digits of a figure that every measured variant leaves unchanged (:func:`stable_digits`).

        Parameters
        ----------
        path : str
            The figure's path; one the record does not list keeps ``at_most``.
        at_most : int
            The digits quoted for a stable figure.

        Returns
        -------
        int
            From the largest deviation measured (not the tolerance): 1 for an unstable figure.
        """
        if path not in self.max_deviation:
            return at_most
        return stable_digits(self.max_deviation[path], at_most) if math.isfinite(self.max_deviation[path]) else 1

    def mismatches(self, stored: dict, fresh: dict) -> list[str]:
        """Figures of a re-computation outside their tolerance of the committed values.

        Parameters
        ----------
        stored, fresh : dict
            Flattened committed and recomputed figures (:func:`flatten`), the same paths.

        Returns
        -------
        list of str
            One line per mismatch: path, both values, the deviation and the tolerance with its origin.
        """
        out = []
        if set(stored) != set(fresh):
            out.append(f"figures differ: only committed {sorted(set(stored) - set(fresh))}, only recomputed {sorted(set(fresh) - set(stored))}")
        for k in sorted(set(stored) & set(fresh)):
            a, b = stored[k], fresh[k]
            if not _is_float(a) or not _is_float(b):
                if a != b and self.tolerance(k) is not None:
                    out.append(f"{k}: recomputed {b!r} != committed {a!r}")
                continue
            tol = self.tolerance(k)
            if tol is None:  # unstable across code paths: only its kind is required
                if math.isfinite(a) != math.isfinite(b):
                    out.append(f"{k}: recomputed {b!r}, committed {a!r} (unstable figure: only finite vs not is checked)")
                continue
            dev = relative_deviation(a, b)
            if not dev <= tol:
                origin = (f"{FACTOR:g} x the largest deviation {self.max_deviation[k]:.3g} measured over {len(self.variants)} "
                          f"variants on {self.measured_on.get('cpu', '?')}" if k in self.max_deviation else "the floor")
                out.append(f"{k}: recomputed {b!r} vs committed {a!r}: relative deviation {dev:.3g} > tolerance {tol:.3g} ({origin})")
        return out


def run_in_path(target: str, kwargs: dict, env: dict[str, str], timeout: float = 3600) -> object:
    """Run ``module:function(**kwargs)`` in a fresh interpreter with ``env`` added; its JSON result.

    Parameters
    ----------
    target : str
        ``"package.module:function"``; the function returns a JSON-serialisable value.
    kwargs : dict
        JSON-serialisable keyword arguments.
    env : dict
        Environment settings for the child (a :data:`CODE_PATHS` entry: glibc reads its tunables at load);
        the parent's ``GLIBC_TUNABLES`` is not passed on.
    timeout : float
        Seconds.

    Returns
    -------
    object
        The function's value, through JSON.

    Raises
    ------
    SmcgenError
        The child failed.
    """
    code = ("import json, sys; from smcgen.core.reproduce import _call; "
            "print('@@result@@' + json.dumps(_call(sys.argv[1], json.loads(sys.argv[2]))))")
    child_env = {**{k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES"}, **env}  # the path is env's alone
    r = subprocess.run([sys.executable, "-c", code, target, json.dumps(kwargs)], env=child_env, capture_output=True,
                       text=True, timeout=timeout)
    if r.returncode != 0 or "@@result@@" not in r.stdout:
        raise SmcgenError(f"reproduce: {target} under {env or 'the default environment'} failed (exit {r.returncode}): "
                          f"{r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.stdout[-300:]}")
    return json.loads(r.stdout.rsplit("@@result@@", 1)[1])


def _call(target: str, kwargs: dict):
    mod, _, fn = target.partition(":")
    return getattr(import_module(mod), fn)(**kwargs)


def measure(target: str, kwargs: dict, committed: dict, perturbations: tuple[int, ...] = (1, -1, 2),
            describe: str = "") -> Reproduction:
    """Measure the tolerance of every figure of ``target`` against its committed values.

    ``target(**kwargs, perturb=k)`` computes the figures (a nested dict, flattened by :func:`flatten`)
    with its declared input nudged by ``k`` ulps; it runs in a fresh process under every code path of
    :data:`CODE_PATHS` unperturbed, and under the default path with each of ``perturbations``.

    Parameters
    ----------
    target : str
        ``"module:function"`` computing the figures; it takes ``perturb`` (ulps, int).
    kwargs : dict
        Its other keyword arguments (JSON).
    committed : dict
        The committed figures, as ``target`` returns them.
    perturbations : tuple of int
        Ulps of the perturbed runs.
    describe : str
        What ``perturb`` nudges, for the record.

    Returns
    -------
    Reproduction
        Tolerances of every float figure; unstable figures (not finite on some variant, or a non-float
        figure that changes) get ``None``.
    """
    ref = flatten(committed)
    runs: dict[str, dict] = {}
    for name, env in CODE_PATHS.items():
        runs[name] = flatten(run_in_path(target, {**kwargs, "perturb": 0}, env))
    default_env = next(iter(CODE_PATHS.values()))
    for k in perturbations:
        runs[f"{k:+d} ulp ({describe or 'declared input'})"] = flatten(run_in_path(target, {**kwargs, "perturb": k}, default_env))
    tol, dev = {}, {}
    for path, a in ref.items():
        vals = [r.get(path) for r in runs.values()]
        if not _is_float(a):
            if any(v != a for v in vals):
                tol[path], dev[path] = None, math.inf
            continue
        d = max((relative_deviation(a, v) if _is_float(v) else math.inf) for v in vals)
        dev[path] = d
        tol[path] = None if math.isinf(d) else max(REL_FLOOR, FACTOR * d)
    method = ("each figure recomputed in a fresh process on every code path (" + ", ".join(CODE_PATHS) + ") and with "
              + (describe or "the declared input") + " nudged by " + ", ".join(f"{k:+d}" for k in perturbations)
              + f" ulp; tolerance = {FACTOR:g} x the largest relative deviation from the committed value, at least {REL_FLOOR:g}")
    return Reproduction(tol, dev, list(runs), host_record(), method)


def write_json(doc: dict, path: Path) -> None:
    """Write a result file's JSON atomically (indent 1, a final newline).

    Parameters
    ----------
    doc : dict
        The document.
    path : Path
        The file.
    """
    write_atomic(Path(path), json.dumps(doc, indent=1) + "\n")


def record_in_file(path: Path, target: str, kwargs: dict, committed: dict, describe: str) -> Reproduction:
    """:func:`measure` the figures of a committed result file and record the tolerances in it.

    Parameters
    ----------
    path : Path
        The JSON result file; everything in it is kept, ``reproduction`` is (re)written, and ``computed_on`` is
        added, saying what is missing, when the file predates host records.
    target, kwargs, committed, describe
        As :func:`measure`.

    Returns
    -------
    Reproduction
        The record.
    """
    doc = json.loads(Path(path).read_text())
    rec = measure(target, kwargs, committed, describe=describe)
    doc.setdefault("computed_on", {"machine": "not recorded", "not_recorded": "the file predates host records"})
    doc["reproduction"] = rec.to_json()
    write_json(doc, path)
    return rec
