"""``smcgen sweep``: Monte-Carlo closed loops over parameter uncertainty.

Each simulation ``i`` of a scene's closed loop draws, from one seeded generator (so the set of
simulations does not depend on how they are distributed):

* every plant parameter scaled by ``U(1 - spread, 1 + spread)`` (default +/-20 %);
* the disturbance signal ``d(t)`` replaced by ``a * d(f t)`` with amplitude ``a`` and time-scale
  (frequency) ``f`` each ``U(1 - dist_spread, 1 + dist_spread)`` (linear interpolation in time);
* every initial plant state scaled by ``U(1 - x0_spread, 1 + x0_spread)``.

The law keeps its parameters (the controller does not know the perturbation).  Every simulation is
the compiled C closed loop (generated law + generated RK4 plant, :func:`smcgen.cbuild.compiled.run_c`); the
library is compiled once (cached by content hash) and loaded once per worker.  Metrics per run, on
the law's error output: MAE, RMSE, max |e|, mean |e| over the last 10 % ("final"), RMS of the first
control output, divergence.

Execution: a local process pool over all cores by default (``--workers``), or a dask.distributed
cluster when ``--scheduler ADDRESS`` is given (``--scheduler local`` starts a LocalCluster).  Both
give the same numbers for the same seed.
"""
from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smcgen.cbuild.compiled import compiled, run_c
from smcgen.core.params import SmcgenError
from smcgen.core.tables import dump_json
from smcgen.pipeline.params import add_arguments as add_param_arguments
from smcgen.pipeline.params import command_law, law_overrides, parse_sets
from smcgen.pipeline.executors import open_executor
from smcgen.pipeline.registry import all_cases, find_scenario, get_case
from smcgen.pipeline.scenes import with_law_params

__all__ = ["METRICS", "SweepSpec", "add_command", "benchmark_rate", "cmd_sweep", "draw_samples", "metrics_of",
           "plot", "run_chunk", "run_sweep", "summarise"]

METRICS = ("mae", "rmse", "max_abs", "final_mae", "u_rms")


@dataclass(frozen=True)
class SweepSpec:
    case: str
    scene: str
    law: str
    n: int = 100
    seed: int = 0
    spread: float = 0.2  # plant parameters, relative
    dist_spread: float = 0.2  # disturbance amplitude and frequency, relative
    x0_spread: float = 0.05  # initial plant states, relative
    horizon: float | None = None  # seconds; None: the scene's horizon
    law_params: tuple = ()  # ((parameter, value), ...) replacing the law's (--params / --set)

    def validate(self) -> None:
        for name in ("spread", "dist_spread", "x0_spread"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v < 1.0):
                raise SmcgenError(f"sweep: {name} = {v!r} violates 0 <= {name} < 1")
        if int(self.n) != self.n or self.n < 1:
            raise SmcgenError(f"sweep: n = {self.n!r} violates n positive integer")
        if self.horizon is not None and not (math.isfinite(self.horizon) and self.horizon > 0):
            raise SmcgenError(f"sweep: horizon = {self.horizon!r} violates horizon > 0")


def draw_samples(spec: SweepSpec, n_params: int, n_x: int) -> list[dict]:
    """The perturbation of every simulation, from one generator seeded with ``spec.seed``."""
    rng = np.random.default_rng(spec.seed)
    out = []
    for i in range(spec.n):
        out.append({
            "index": i,
            "param_scale": rng.uniform(1 - spec.spread, 1 + spec.spread, n_params).tolist(),
            "dist_amplitude": float(rng.uniform(1 - spec.dist_spread, 1 + spec.dist_spread)),
            "dist_frequency": float(rng.uniform(1 - spec.dist_spread, 1 + spec.dist_spread)),
            "x0_scale": rng.uniform(1 - spec.x0_spread, 1 + spec.x0_spread, n_x).tolist(),
        })
    return out


# --- worker side ---------------------------------------------------------------------------------
_BASE: dict = {}  # per process: the nominal closed loop (and its loaded library) of a spec


def _base(spec: SweepSpec):
    case = get_case(spec.case)
    key = (spec.case, id(case), spec.scene, spec.law, spec.horizon, spec.law_params)  # a model file loaded again: a new case
    if key not in _BASE:
        sc = case.scenario(spec.scene)
        if spec.law not in sc.laws:
            raise SmcgenError(f"sweep: law {spec.law!r} is not part of scene {spec.case}:{spec.scene} ({', '.join(sc.laws)})")
        cl = with_law_params(sc.closed_loop(case, spec.law), dict(spec.law_params))
        if spec.horizon is not None:
            cl = cl.truncated(int(round(spec.horizon / cl.law.Ts)))
        compiled(cl)  # compile (or load from the cache) once per process
        _BASE[key] = cl
    return _BASE[key]


def _perturbed(base, s: dict):
    plant = base.plant
    names = plant.params.names
    nominal = plant.params.resolve(f"plant {plant.name}", None)
    overrides = {n: float(nominal[n]) * f for n, f in zip(names, s["param_scale"])}
    t = base.t - base.t[0]
    d = base.dist
    if d.size:
        ts = t * s["dist_frequency"]
        d = np.column_stack([np.interp(ts, t, d[:, j]) for j in range(d.shape[1])]) * s["dist_amplitude"]
    x0 = base.x0 * np.asarray(s["x0_scale"])
    return base.replace(dist=d, x0=x0, plant_params=overrides)


def metrics_of(r, n_control: int = 1, error: str | None = None) -> dict:
    """Metrics of one run on the tracking error ``error`` (default: the output ``e``)."""
    e = r[error or "e"]
    u = r.out[:, 0]
    div = bool(r.diverged() or not np.all(np.isfinite(e)))
    if div:
        return {"diverged": True, **{m: float("nan") for m in METRICS}, "status": int(r.status)}
    tail = e[int(0.9 * len(e)):]
    return {"diverged": False, "mae": float(np.mean(np.abs(e))), "rmse": float(np.sqrt(np.mean(e * e))),
            "max_abs": float(np.max(np.abs(e))), "final_mae": float(np.mean(np.abs(tail))),
            "u_rms": float(np.sqrt(np.mean(u * u))), "status": int(r.status)}


def _error_of(law) -> str:
    errs = law.error_signals
    if not errs:
        raise SmcgenError(f"sweep: law {law.name} declares no tracking error output (Law.tracking_errors)")
    return errs[0]


def run_chunk(spec: SweepSpec, samples: list[dict]) -> list[dict]:
    """Run the simulations ``samples`` (in this process) and return one metrics row each."""
    base = _base(spec)
    rows = []
    for s in samples:
        t0 = time.perf_counter()
        try:
            r = run_c(_perturbed(base, s))
            m = metrics_of(r, base.law.n_control, _error_of(base.law))
        except SmcgenError as exc:  # a perturbed parameter breaks a plant condition
            m = {"diverged": True, **{k: float("nan") for k in METRICS}, "status": -1, "error": str(exc)}
        m.update({"index": s["index"], "wall_s": time.perf_counter() - t0})
        rows.append(m)
    return rows


# --- driver --------------------------------------------------------------------------------------
def _chunks(samples, n_chunks):
    n_chunks = max(1, min(n_chunks, len(samples)))
    return [samples[i::n_chunks] for i in range(n_chunks)]


def run_sweep(spec: SweepSpec, workers: int | None = None, scheduler: str | None = None) -> dict:
    """All simulations of ``spec``; rows sorted by index, identical for any backend and worker count."""
    spec.validate()
    base = _base(spec)  # also validates the names and compiles once before forking
    samples = draw_samples(spec, len(base.plant.params), base.plant.nx)
    t0 = time.perf_counter()
    with open_executor(workers, scheduler, "sweep --scheduler") as ex:
        backend, nw = ex.name, ex.workers
        chunks = [samples] if nw == 1 else _chunks(samples, 4 * nw)
        futs = [ex.submit(run_chunk, spec, ch) for ch in chunks]
        rows = [r for f in futs for r in f.result()]
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: r["index"])
    for r, s in zip(rows, samples):
        r.update({"dist_amplitude": s["dist_amplitude"], "dist_frequency": s["dist_frequency"]})
        r.update({f"scale_{n}": v for n, v in zip(base.plant.params.names, s["param_scale"])})
    return {"spec": spec.__dict__, "backend": backend, "workers": nw, "wall_s": wall, "samples_per_sim": base.N,
            "sims_per_s": spec.n / wall if wall > 0 else float("inf"), "rows": rows, "summary": summarise(rows)}


def summarise(rows: list[dict]) -> dict:
    ok = [r for r in rows if not r["diverged"]]
    out = {"n": len(rows), "diverged": len(rows) - len(ok)}
    for m in METRICS:
        v = np.array([r[m] for r in ok], dtype=float)
        if v.size:
            out[m] = {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()),
                      "p05": float(np.percentile(v, 5)), "median": float(np.median(v)),
                      "p95": float(np.percentile(v, 95)), "max": float(v.max())}
    return out


def plot(res: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in res["rows"] if not r["diverged"]]
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.0))
    for ax, m in zip(axes, METRICS):
        v = [r[m] for r in ok]
        if v:
            ax.hist(v, bins=max(5, min(30, len(v) // 3)), color="#3b6ea5")
        ax.set_title(m, fontsize=9)
        ax.tick_params(labelsize=7)
    s = res["spec"]
    fig.suptitle(f"{s['case']}:{s['scene']} {s['law']}: {res['summary']['n']} runs, {res['summary']['diverged']} diverged", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def benchmark_rate(quick: bool = False, n: int | None = None, cases: dict | None = None, laws=None) -> list[dict]:
    """Simulations per second of each case's proposed law (its first law if none is; or each of
    ``laws``) on its first scene, all local cores; ``cases`` (default: every registered one)."""

    rows = []
    for key, case in (all_cases() if cases is None else cases).items():
        entries = case.law_entries()
        if laws:
            picked = [e for e in entries if e.key in laws]
        else:
            picked = [next((e for e in entries if e.proposed), entries[0] if entries else None)]
        for entry in picked:
            rows += _rate_row(key, case, entry, quick, n)
    return rows


def _rate_row(key, case, entry, quick, n) -> list[dict]:
    rows = []
    if entry is not None:
        sc = next((s for s in case.scenarios() if entry.key in s.laws), None)
        if sc is None:
            return rows
        spec = SweepSpec(key, sc.key, entry.key, n=n or (8 if quick else 40), seed=0, horizon=1.0 if quick else None)
        res = run_sweep(spec)
        rows.append({"case": key, "law": entry.key, "scene": sc.key, "n": spec.n, "samples": res["samples_per_sim"],
                     "backend": res["backend"], "workers": res["workers"], "wall_s": res["wall_s"],
                     "sims_per_s": res["sims_per_s"], "diverged": res["summary"]["diverged"]})
    return rows


def cmd_sweep(args) -> int:


    case, sc = find_scenario(args.scenario)
    law_params = ()
    if args.params or args.set:
        law = command_law(args.law, sc.laws, args.params, f"scene {case.key}:{sc.key}")
        ov = law_overrides(case.law(law, **sc.law_options.get(law, {})), args.params, parse_sets(args.set))
        law_params = tuple(sorted(ov.values.items()))
    else:
        law = args.law or next((k for k in sc.laws if case.entry(k).proposed), sc.laws[0])
    spec = SweepSpec(case.key, sc.key, law, n=args.n, seed=args.seed, spread=args.spread, dist_spread=args.dist_spread,
                     x0_spread=args.x0_spread, horizon=args.horizon, law_params=law_params)
    res = run_sweep(spec, args.workers, args.scheduler)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        keys = sorted({k for r in res["rows"] for k in r})
        with open(out / "sweep.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(res["rows"])
        (out / "sweep_summary.json").write_text(json.dumps({k: v for k, v in res.items() if k != "rows"}, indent=1) + "\n")
        plot(res, out / "sweep_metrics.png")
    if args.json:
        print(dump_json(res))
    elif not args.quiet:
        s = res["summary"]
        print(f"{case.key}:{sc.key} {law}: {s['n']} simulations of {res['samples_per_sim']} samples, {s['diverged']} diverged, "
              f"{res['wall_s']:.2f} s on {res['workers']} {res['backend']} worker(s) ({res['sims_per_s']:.1f} simulations/s)")
        for m in METRICS:
            if m in s:
                d = s[m]
                print(f"  {m:<10} median {d['median']:.4g}  p05 {d['p05']:.4g}  p95 {d['p95']:.4g}  max {d['max']:.4g}")
    return 0


def add_command(add) -> None:
    sp = add("sweep", "Monte-Carlo closed loops over plant-parameter, disturbance and initial-state uncertainty")
    sp.add_argument("scenario", help="CASE:SCENARIO or a unique scenario name")
    sp.add_argument("--law", help="law of the scene (default: its proposed law)")
    sp.add_argument("-n", type=int, default=100, help="number of simulations (default 100)")
    sp.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sp.add_argument("--spread", type=float, default=0.2, help="relative plant-parameter spread (default 0.2: +/-20 %%)")
    sp.add_argument("--dist-spread", type=float, default=0.2, help="relative disturbance amplitude/frequency spread (default 0.2)")
    sp.add_argument("--x0-spread", type=float, default=0.05, help="relative initial-state spread (default 0.05)")
    sp.add_argument("--horizon", type=float, help="seconds per simulation (default: the scene's horizon)")
    sp.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    sp.add_argument("--scheduler", help="dask.distributed scheduler address, or 'local' for a LocalCluster")
    sp.add_argument("--out", help="write sweep.csv, sweep_summary.json and sweep_metrics.png here")
    add_param_arguments(sp, "run the law with this parameter value (repeatable; wins over --params)")
    sp.set_defaults(func=cmd_sweep)
