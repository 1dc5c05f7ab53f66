"""The committed firmware files of every case study: stand-alone examples and resource reports.

Under ``generated/<case>/``: ``example_main.c``, ``example_data.h``, ``example_plant.{c,h}`` and a
``Makefile`` (a closed loop of the case's laws in plain C, printing the reference figures), and the
resource report ``resources.{md,json}`` (:mod:`smcgen.pipeline.resources`).

``python -m smcgen.pipeline.firmware [--out DIR]`` writes them (default ``generated/``).
Everything is deterministic: no timestamps, sorted iteration, ``repr`` numbers.
"""
from __future__ import annotations

import functools
import inspect
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smcgen.codegen.generate import FileHeader, comment_safe, environment, law_prefix, plant_sources, write_files
from smcgen.core.params import SmcgenError
from smcgen.core.reproduce import FACTOR, REL_FLOOR, Reproduction, host_record, measure, nudge, write_json
from smcgen.core.simulate import input_sources
from smcgen.core.util import c_identifier

from .registry import all_cases, get_case
from .resources import report_files
import argparse

__all__ = ["ExampleLaw", "ExampleSpec", "EXAMPLE_SAMPLES", "EXAMPLE_POINTS", "EXAMPLE_REFERENCE", "example_scene",
           "example_figures", "example_reference_path", "example_reference", "measure_example_reference",
           "example_files", "committed_files", "write_committed", "main"]


@dataclass(frozen=True)
class ExampleLaw:
    """One law of a stand-alone example and the reference figures it must reproduce.

    Attributes
    ----------
    key, prefix, label : str
        Registry key, C prefix and label of the law.
    outputs : tuple of str
        Output names.
    n_control : int
        Control outputs (the first ones).
    overrides : tuple of (str, str)
        Parameters the scene sets, as C literals.
    assign : tuple of (str, str)
        Per law input, its C source (``sig[i]`` or ``y[i]``).
    fig_outputs : tuple of tuple of str
        Per output: mean |v|, mean v^2, max |v|, last v of the Python reference.
    x_final : tuple of str or None
        The plant's final state of the reference (when every sample was OK).
    samples_ok : int
        Samples before the first non-OK step.
    tol_outputs, tol_x_final : tuple of str
        Relative tolerance of each figure (C literals; docs/reproducibility.md).
    """

    key: str
    prefix: str
    label: str
    outputs: tuple[str, ...]
    n_control: int
    overrides: tuple[tuple[str, str], ...]
    assign: tuple[tuple[str, str], ...]
    fig_outputs: tuple[tuple[str, ...], ...]
    x_final: tuple[str, ...] | None
    samples_ok: int
    tol_outputs: tuple[tuple[str, ...], ...]
    tol_x_final: tuple[str, ...] | None


@dataclass(frozen=True)
class ExampleSpec:
    """Everything ``example_data.h.jinja``, ``example_main.c.jinja`` and ``Makefile.jinja`` print.

    Attributes
    ----------
    header : FileHeader
        The file comment.
    case, scene, scene_title : str
        Case study, scene key and title.
    N, D, M : int
        Samples, samples per recorded row, recorded rows.
    ncol, ne, nd : int
        Columns of a row: exogenous signals then disturbances.
    rows : tuple of tuple of str
        The recorded signals as C literals.
    Ts : str
        Sample time (exact).
    n_sub : int
        RK4 sub-steps per sample.
    x0, theta : tuple of str
        Plant initial state and parameters as C literals.
    nx, ny, nu, ntheta : int
        Plant dimensions.
    plant : str
        C prefix of the plant.
    laws : tuple of ExampleLaw
        The laws, in registry order.
    signal_names, dist_names : tuple of str
        Names of the recorded columns.
    reference_note, tolerance_note : str
        Where the reference figures were computed, and where their tolerances come from.
    float_laws : tuple of str
        C prefixes of the float32 builds of every generated law of the case (``<law>_f32``), which
        the Makefile compiles (``make float``, ``make m4f``).
    """

    header: FileHeader
    case: str
    scene: str
    scene_title: str
    N: int
    D: int
    M: int
    ncol: int
    ne: int
    nd: int
    rows: tuple[tuple[str, ...], ...]
    Ts: str
    n_sub: int
    x0: tuple[str, ...]
    theta: tuple[str, ...]
    nx: int
    ny: int
    nu: int
    ntheta: int
    plant: str
    laws: tuple[ExampleLaw, ...]
    signal_names: tuple[str, ...]
    dist_names: tuple[str, ...]
    reference_note: str
    tolerance_note: str
    float_laws: tuple[str, ...] = ()

# --- stand-alone examples ---------------------------------------------------------------------------
EXAMPLE_SAMPLES = 10_000  # closed-loop samples of an example (the scene's first samples)
EXAMPLE_POINTS = 250  # recorded reference points (linear interpolation in between)
EXAMPLE_REFERENCE = "example_reference.json"  # committed reference figures of a case's example, beside its case module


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


def _example_setup(case_key: str):
    """The example's scene, laws, loops and recorded signals (shared by the files and the figures)."""
    case = get_case(case_key)
    picked = example_scene(case)
    if picked is None:
        return None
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
    return case, sc, keys, loops, first, N, D, M, rows, sig


def example_figures(case_key: str, perturb: int = 0) -> dict:
    """The Python reference's figures of a case's stand-alone example, computed now.

    Parameters
    ----------
    case_key : str
        A case study with an example (:func:`example_scene`).
    perturb : int
        Ulps by which the plant's first initial state is nudged (0: the scene's), for
        :func:`smcgen.core.reproduce.measure`.

    Returns
    -------
    dict
        ``{law: {"samples_ok", "outputs": [[mean |v|, mean v^2, max |v|, last v] per output], "x_final"}}``.
    """
    setup = _example_setup(case_key)
    if setup is None:
        return {}
    case, sc, keys, loops, first, N, D, M, rows, sig = setup
    ne, nd = len(first.exo_names), first.plant.nd
    out = {}
    for k in keys:
        cl0 = loops[k]
        exo = {n: sig[:, i] for i, n in enumerate(cl0.exo_names)}
        x0 = np.array(cl0.x0, dtype=float)
        x0[0] = nudge(x0[0], perturb)
        cl = cl0.replace(N=N, exo=exo, dist=sig[:, ne:ne + nd], x0=x0 if perturb else None)
        ref = cl.run_reference()
        n_ok = cl.guarded_samples(ref)  # the C step rejects this sample: non-finite or out-of-range input, non-finite result
        fig = _figures(ref.out, ref.x, n_ok, N)
        out[k] = {"samples_ok": fig["samples_ok"], "outputs": [list(r) for r in fig["outputs"]], "x_final": fig["x_final"]}
    return out


def example_reference_path(case_key: str) -> Path:
    """The committed reference figures of a case's example: ``example_reference.json`` beside its case module."""
    return Path(inspect.getfile(type(get_case(case_key)))).with_name(EXAMPLE_REFERENCE)


def example_reference(case_key: str) -> dict | None:
    """The committed reference figures, host and tolerances of a case's example (None: none committed)."""
    p = example_reference_path(case_key)
    return json.loads(p.read_text()) if p.is_file() else None


def measure_example_reference(case_key: str) -> Path:
    """Compute a case's example figures here, measure their tolerance across code paths, and commit both.

    Parameters
    ----------
    case_key : str
        A case study with an example.

    Returns
    -------
    Path
        The written ``example_reference.json``.
    """
    figures = example_figures(case_key)
    rec = measure("smcgen.pipeline.firmware:example_figures", {"case_key": case_key}, figures,
                  describe="the plant's first initial state")
    p = example_reference_path(case_key)
    doc = {"command": "python -m smcgen.pipeline.firmware --measure-tolerance", "case": case_key,
           "computed_on": host_record(), "figures": figures, "reproduction": rec.to_json()}
    write_json(doc, p)
    return p


def _tolerances(rec: Reproduction | None, law: str, fig: dict) -> tuple[tuple[tuple[str, ...], ...], tuple[str, ...] | None]:
    def tol(path: str) -> str:
        t = rec.tolerance(path) if rec is not None else REL_FLOOR
        return _c_num(t if t is not None else 1.0)  # an unstable figure: only its sign and kind are checked
    outs = tuple(tuple(tol(f"{law}.outputs[{i}][{j}]") for j in range(4)) for i in range(len(fig["outputs"])))
    xf = None if fig["x_final"] is None else tuple(tol(f"{law}.x_final[{i}]") for i in range(len(fig["x_final"])))
    return outs, xf


@functools.lru_cache(maxsize=None)
def example_files(case_key: str) -> tuple[tuple[str, str], ...]:
    """``example_main.c``, ``example_data.h``, ``example_plant.{c,h}`` and ``Makefile`` of a case.

    The reference figures come from the committed ``example_reference.json`` (:func:`example_reference`), so the
    files are the same on every host; without one they are computed here, with the floor tolerance.
    """
    setup = _example_setup(case_key)
    if setup is None:
        return ()
    case, sc, keys, loops, first, N, D, M, rows, sig = setup
    plant = first.plant
    ne, nd = len(first.exo_names), plant.nd
    committed = example_reference(case_key)
    if committed is not None and set(committed["figures"]) == set(keys):
        figures, rec = committed["figures"], Reproduction.from_json(committed["reproduction"])
        host = committed["computed_on"]
        ref_note = (f"Computed on {comment_safe(host.get('cpu', '?'))}, {host.get('glibc', '?')}, "
                    f"glibc tunables '{host.get('glibc_tunables', '')}' ({EXAMPLE_REFERENCE}).")
        tol_note = comment_safe(f"{FACTOR:g} x its largest deviation over both glibc libm code paths and one-ulp nudges "
                                f"of the initial state, at least {REL_FLOOR:g} (docs/reproducibility.md).")
    else:
        figures, rec = example_figures(case_key), None
        ref_note = "Computed when this file was generated (no committed reference figures)."
        tol_note = f"the floor {REL_FLOOR:g} (no measured tolerance)."
    laws = []
    for k in keys:
        cl0 = loops[k]
        law = cl0.law
        defaults = law.resolve()
        fig = figures[k]
        tol_out, tol_x = _tolerances(rec, k, fig)
        laws.append(ExampleLaw(
            key=k, prefix=law_prefix(law), label=comment_safe(case.entry(k).label),
            outputs=tuple(s.name for s in law.outputs), n_control=law.n_control,
            overrides=tuple((n, _c_num(cl0.values[n])) for n in law.params.names if cl0.values[n] != defaults[n]),
            assign=tuple((s.name, f"sig[{i}]" if kind == "exo" else f"y[{i}]")
                         for s, (kind, i) in zip(law.inputs, input_sources(law, plant, first.exo_names))),
            fig_outputs=tuple(tuple(_c_num(v) for v in row) for row in fig["outputs"]),
            x_final=None if fig["x_final"] is None else tuple(_c_num(v) for v in fig["x_final"]),
            samples_ok=fig["samples_ok"], tol_outputs=tol_out, tol_x_final=tol_x))
    pprefix = c_identifier(plant.name) + "_plant"
    files = dict(plant_sources(plant, first.law.Ts, first.n_sub, "double", file_prefix="example_plant").files)
    ex = ExampleSpec(
        header=FileHeader("example", comment_safe(f"{case.title}: stand-alone example"), "smcgen.pipeline.firmware", "double"),
        case=case_key, scene=sc.key, scene_title=comment_safe(sc.title), N=N, D=D, M=M, ncol=ne + nd, ne=ne, nd=nd,
        rows=tuple(tuple(_c_num(v) for v in r) for r in rows), Ts=repr(first.law.Ts), n_sub=first.n_sub,
        x0=tuple(_c_num(v) for v in first.x0), theta=tuple(_c_num(v) for v in first.theta), nx=plant.nx, ny=plant.ny,
        nu=plant.nu, ntheta=len(first.theta), plant=pprefix, laws=tuple(laws), signal_names=tuple(first.exo_names),
        dist_names=tuple(f"d{i}" for i in range(nd)), reference_note=ref_note, tolerance_note=tol_note,
        float_laws=tuple(law_prefix(case.with_plant(e.factory()), "float") for e in case.law_entries() if e.generate))
    env = environment()
    for name, tpl in (("example_data.h", "example_data.h.jinja"), ("example_main.c", "example_main.c.jinja"),
                      ("Makefile", "Makefile.jinja")):
        files[name] = env.get_template(tpl).render(ex=ex)
    return tuple(sorted(files.items()))


def committed_files(resources: bool = True) -> dict[str, str]:
    """``{path relative to generated/: text}`` of every file this module commits."""
    out = {}
    for key in all_cases():
        for fn, text in example_files(key):
            out[f"{key}/{fn}"] = text
    if resources:
        out.update(report_files())
    return out


def write_committed(out_dir: str | Path = "generated", resources: bool = True) -> list[Path]:
    """Write :func:`committed_files` under ``out_dir`` (unchanged files are not touched)."""
    by_dir: dict[str, dict[str, str]] = {}
    for rel, text in committed_files(resources).items():
        d, name = rel.rsplit("/", 1)
        by_dir.setdefault(d, {})[name] = text
    paths = []
    for d in sorted(by_dir):
        paths += write_files(by_dir[d], Path(out_dir) / d)
    return sorted(paths)


def main(argv=None) -> int:
    """``python -m smcgen.pipeline.firmware``: write the firmware examples and resource reports under ``generated/<case>/``."""
    ap = argparse.ArgumentParser(prog="python -m smcgen.pipeline.firmware",
                                 description="write the firmware examples and resource reports under generated/<case>/")
    ap.add_argument("--out", default="generated")
    ap.add_argument("--no-resources", action="store_true", help="only the examples")
    ap.add_argument("--measure-tolerance", action="store_true",
                    help="first compute each example's reference figures here, measure their tolerance on every libm "
                    "code path and commit them (example_reference.json beside each case module)")
    args = ap.parse_args(argv)
    if args.measure_tolerance:
        for key in all_cases():
            if example_scene(get_case(key)) is not None:
                print(measure_example_reference(key))
        example_files.cache_clear()
    for p in write_committed(args.out, not args.no_resources):
        print(p)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
