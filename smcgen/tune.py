"""``smcgen tune``: gain design under the law's conditions, on compiled closed loops.

``smcgen tune LAW --scene CASE:SCENE [--scene ...]`` searches the law's tunable parameters for the
lowest cost over the scenes, evaluating only parameter sets that pass every required condition of
the law, and writes ``tuned.json`` (the format ``--params FILE`` reads) and a convergence plot.

Cost
----
For each scene ``s`` (and, with ``--robust N``, each perturbed plant ``d``) the closed loop runs in
generated C (:func:`smcgen.cbuild.compiled.run_c`) and gives::

    J_s = M_s + w_u U_s + w_du R_s
    M_s = (1/|E|) sum_{e in E} metric(e)            E: the law's tracking errors (Law.error_signals)
    U_s = (1/n_u) sum_j sqrt(mean_k u_j,k^2)        control effort: RMS of each control output
    R_s = (1/n_u) sum_j mean_k |u_j,k+1 - u_j,k|    control rate per sample (chattering)

    J = (1/S) sum_s J_s                             nominal plant
    J = Q_q[(1/S) sum_s J_s,d ; d = 1..N]           --robust N: the q-quantile over N plants (the
                                                    ceil(q N)-th smallest; q = --quantile, 0.9)

``metric`` is one of :data:`METRICS` (``--cost``; default: the case study's ``tuning_cost``, the
metric its paper reports), ``w_u`` = ``--effort``, ``w_du`` = ``--rate`` (default 0).  ``--peak
[NAME=]LIMIT`` is a hard limit ``max_k |u_j,k| <= LIMIT`` on a control output.

Admissibility and penalties
---------------------------
A candidate is first checked as ``smcgen inspect`` and ``smcgen generate`` check it: every value
against its parameter's conditions and the law's relations (``law.resolve``), then every required
condition of the law's analysis (``law.conditions(values)``).  A candidate that fails is *rejected*
(not simulated) and the failing condition is recorded.  Every outcome has a finite cost, ordered::

    admissible J (< 1e14)  <  peak over a limit   1e15 (1 + min(max_j peak_j / limit_j - 1, 8))
                           <  diverged            1e16 (2 - t_div / T)
                           <  rejected            1e17 (1 + number of failed conditions)

A loop diverges when a state or an output is not finite, the C step reports a non-finite value,
or ``|e| > --diverge-bound`` (default 1e6 in the error's unit); ``t_div`` (recorded) is the first
such sample, ``T`` the horizon, so a later divergence ranks better.

Search space
------------
Tuned by default: every parameter with ``Param.tunable`` (not a nominal-model value), that is not
integer-valued (exponents such as ``p``, ``q``) and that the loop depends on (the step's outputs,
next state or initial state; e.g. a boundary layer unused with ``sign``).  The range of each comes
from its conditions (``--bounds name=lo:hi`` overrides):

* one sign (``> 0``, ``>= 0``, ``> c`` with ``c >= 0``; or ``< 0``) and a nonzero default ``d``:
  log-scaled, one decade either side, ``[d/10, 10 d]``, cut to the condition's interval;
* a finite interval (``in a < x < b``): linear over it (open ends moved in by 1e-3 of its width);
* no sign condition and ``d != 0``: log-scaled ``[d/10, 10 d]`` keeping the sign of ``d``;
* ``d = 0`` without a finite interval: not tuned unless ``--bounds`` gives a range.

``--bounds`` ranges are log-scaled when they have one sign, linear otherwise; both ends must pass
the parameter's own conditions.

Optimiser
---------
CMA-ES (the ``cma`` package) with IPOP restarts (a run that converges before the budget is spent
restarts from its best point with twice the population), on the unit box of the scaled
parameters.  CMA-ES uses only the ranking of the costs, so it is indifferent to their scale, to
the discontinuities of switching laws (sign, saturation, adaptation thresholds) and to the
penalty levels above, and it needs no derivative; for the 2-30 parameters of these laws it needs
far fewer evaluations than differential evolution, whose population alone is 15 n.  The first
evaluation is the start point (the law's values on the first scene), so the result is never worse
than it when it is admissible.  ``--budget N`` counts simulated (admissible) parameter sets; at
most 20 N candidates are proposed in all.

Reproducibility and parallelism
-------------------------------
All randomness is in the driver (the optimiser's private generator, seeded with ``--seed``; the
plant draws of ``--robust`` from :func:`smcgen.sweep.draw_samples` with the same seed), the
candidates of a generation are evaluated in any order on a local process pool (``--workers``,
default all cores) or a dask.distributed cluster (``--scheduler ADDRESS`` or ``local``) and
collected by index, so 1, 2 or N workers give the same result.  (Dask workers load the bundled
case studies only, not ``--model`` files.)
"""
from __future__ import annotations

import json
import math
import os
import platform
import re
import sys
import time
from dataclasses import asdict, dataclass, field
from importlib.metadata import version
from pathlib import Path

import casadi as ca
import numpy as np

from smcgen.cbuild.compiled import compiled, run_c
from smcgen.pipeline.user import law_conditions
from smcgen.core.law import Law
from smcgen.core.params import Param, ParameterError, SmcgenError
from smcgen.core.diskcache import write_atomic
from smcgen.core.reproduce import Reproduction, flatten, host_record, measure, nudge
from smcgen.core.tables import dump_json, fmt
from smcgen.core.util import did_you_mean
from smcgen.pipeline.generate import failure_text
from smcgen.pipeline.plots import FINITE_COST, best_so_far, convergence_plot
from smcgen.pipeline.executors import open_executor
from smcgen.pipeline.registry import all_cases, find_law, find_scenario, get_case
from smcgen.sweep import SweepSpec, _perturbed, draw_samples

__all__ = ["COST_FORMULA", "FINITE_CAP", "METRICS", "PENALTY_DIVERGED", "PENALTY_PEAK", "PENALTY_REJECTED",
           "PROPOSALS_PER_BUDGET", "CostSpec", "Dim", "TuneSpec", "add_command", "check_candidate",
           "check_comparison", "cmd_tune", "committed_comparison_figures", "comparison_figures",
           "comparison_reproduction", "comparison_specs", "condition_interval", "dump_document",
           "evaluate_candidate", "loop_parameters", "machine", "measure_comparison_tolerance", "run_cost",
           "search_space", "tune", "tune_comparison", "tuned_document", "write_result"]

METRICS = {
    "mae": "mean |e|",
    "rmse": "sqrt(mean e^2)",
    "mse": "mean e^2",
    "max_abs": "max |e|",
    "iae": "Ts sum |e|",
    "ise": "Ts sum e^2",
    "itae": "Ts sum t |e| (t from the scene's start)",
}

PENALTY_PEAK, PENALTY_DIVERGED, PENALTY_REJECTED = 1e15, 1e16, 1e17
FINITE_CAP = FINITE_COST  # an admissible cost at or above this counts as diverged (keeps the penalty order)
PROPOSALS_PER_BUDGET = 20
COST_FORMULA = ("J_s = M_s + w_u U_s + w_du R_s; M_s = mean over the law's tracking errors of metric(e); "
                "U_s = mean over controls of RMS(u); R_s = mean over controls of mean |u_k+1 - u_k|; "
                "J = mean over scenes of J_s (robust: the q-quantile over N plants); max |u_j| <= limit_j is a hard limit")


# --- specification ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class CostSpec:
    """The cost of a closed-loop run (see the module docstring for the formula).

    Attributes
    ----------
    metric : str
        A name of :data:`METRICS`, applied to every tracking error of the law.
    effort, rate : float
        Weights ``w_u`` of the control RMS and ``w_du`` of the mean per-sample control change.
    peak : tuple of (str, float)
        Hard limits ``max |u| <= limit`` on control outputs, by name.
    quantile : float
        The quantile of the robust cost (``--robust``).
    diverge_bound : float
        ``|e|`` above this counts as divergence.
    """

    metric: str = "mae"
    effort: float = 0.0
    rate: float = 0.0
    peak: tuple[tuple[str, float], ...] = ()
    quantile: float = 0.9
    diverge_bound: float = 1e6

    def validate(self) -> None:
        if self.metric not in METRICS:
            raise SmcgenError(f"tune: unknown cost metric {self.metric!r}{did_you_mean(self.metric, METRICS)}; "
                              f"known: {', '.join(METRICS)}")
        for name in ("effort", "rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise SmcgenError(f"tune: --{name} {v!r} violates {name} >= 0, finite (cost weight)")
        if not (0.0 < self.quantile <= 1.0):
            raise SmcgenError(f"tune: --quantile {self.quantile!r} violates 0 < quantile <= 1")
        if not (math.isfinite(self.diverge_bound) and self.diverge_bound > 0):
            raise SmcgenError(f"tune: --diverge-bound {self.diverge_bound!r} violates diverge_bound > 0, finite")
        for name, lim in self.peak:
            if not (math.isfinite(lim) and lim > 0):
                raise SmcgenError(f"tune: --peak {name}={lim!r} violates limit > 0, finite (peak |u|)")


@dataclass(frozen=True)
class TuneSpec:
    """One tuning run: the law, its scenes, the cost, the search space and the budget.

    Attributes
    ----------
    law : str
        Registered law name.
    scenes : tuple of str
        ``"CASE:SCENE"`` names; the law must be part of each scene.
    cost : CostSpec
        The cost.
    budget : int
        Simulated (admissible) parameter sets.
    seed : int
        Seed of the optimiser and of the robust plant draws.
    tune : tuple of str or None
        The parameters to tune (None: the default set, see the module docstring).
    bounds : tuple of (str, float, float)
        Explicit ranges.
    robust : int
        Plants drawn per candidate (0: the nominal plant only).
    spread, dist_spread, x0_spread : float
        The draws' spreads, as ``smcgen sweep``.
    horizon : float or None
        Seconds of each scene (None: the whole scene).
    popsize : int or None
        CMA-ES population (None: 4 + floor(3 ln n)).
    sigma0 : float
        Initial step size on the unit box.
    """

    law: str
    scenes: tuple[str, ...]
    cost: CostSpec = field(default_factory=CostSpec)
    budget: int = 200
    seed: int = 0
    tune: tuple[str, ...] | None = None
    bounds: tuple[tuple[str, float, float], ...] = ()
    robust: int = 0
    spread: float = 0.2
    dist_spread: float = 0.2
    x0_spread: float = 0.05
    horizon: float | None = None
    popsize: int | None = None
    sigma0: float = 0.25

    def validate(self) -> None:
        if isinstance(self.budget, bool) or int(self.budget) != self.budget or self.budget < 1:
            raise SmcgenError(f"tune: --budget {self.budget!r} violates budget >= 1 (closed-loop evaluations)")
        if not self.scenes:
            raise SmcgenError("tune: no scene; give --scene CASE:SCENE (see 'smcgen list')")
        if int(self.robust) != self.robust or self.robust < 0:
            raise SmcgenError(f"tune: --robust {self.robust!r} violates robust >= 0 integer (plants per candidate)")
        if self.horizon is not None and not (math.isfinite(self.horizon) and self.horizon > 0):
            raise SmcgenError(f"tune: --horizon {self.horizon!r} violates horizon > 0 (seconds)")
        if self.popsize is not None and self.popsize < 2:
            raise SmcgenError(f"tune: --popsize {self.popsize!r} violates popsize >= 2")
        if not (math.isfinite(self.sigma0) and 0 < self.sigma0 <= 1):
            raise SmcgenError(f"tune: sigma0 {self.sigma0!r} violates 0 < sigma0 <= 1 (unit box)")
        if self.robust:
            SweepSpec("", "", "", n=int(self.robust), spread=self.spread, dist_spread=self.dist_spread,
                      x0_spread=self.x0_spread).validate()
        self.cost.validate()


# --- search space ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Dim:
    """One tuned parameter: its range and scale, and the rule that gave them."""

    name: str
    lo: float
    hi: float
    scale: str  # "log" (lo > 0), "neglog" (hi < 0) or "linear"
    rule: str

    def encode(self, v: float) -> float:
        """The value ``v`` on the unit interval (0 at ``lo``, 1 at ``hi``)."""
        if self.scale == "log":
            return (math.log(v) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        if self.scale == "neglog":
            return (math.log(-v) - math.log(-self.lo)) / (math.log(-self.hi) - math.log(-self.lo))
        return (v - self.lo) / (self.hi - self.lo)

    def decode(self, u: float) -> float:
        u = min(1.0, max(0.0, float(u)))
        if self.scale == "log":
            return float(math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo))))
        if self.scale == "neglog":
            return -float(math.exp(math.log(-self.lo) + u * (math.log(-self.hi) - math.log(-self.lo))))
        return float(self.lo + u * (self.hi - self.lo))


def condition_interval(p: Param) -> tuple[float, bool, float, bool, bool]:
    """``(lo, lo_open, hi, hi_open, integer)``: the interval a parameter's conditions allow.

    Read from the conditions' documented forms (``> c``, ``>= c``, ``< c``, ``<= c``,
    ``in a < x < b`` and the integer conditions); a condition of another form leaves the interval
    as it is (it is still checked on every candidate).
    """
    lo, lo_open, hi, hi_open, integer = -math.inf, True, math.inf, True, False
    num = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    for c in p.conditions:
        t = c.text.strip()
        if "integer" in t:
            integer = True
            continue
        m = re.fullmatch(r"(>=|>|<=|<)\s*" + num, t)
        if m:
            op, v = m.group(1), float(m.group(2))
            if op in (">", ">=") and v >= lo:
                lo, lo_open = v, op == ">"
            elif op in ("<", "<=") and v <= hi:
                hi, hi_open = v, op == "<"
            continue
        m = re.fullmatch(r"in\s+" + num + r"\s*(<=|<)\s*x\s*(<=|<)\s*" + num, t)
        if m:
            a, oa, ob, b = float(m.group(1)), m.group(2), m.group(3), float(m.group(4))
            if a >= lo:
                lo, lo_open = a, oa == "<"
            if b <= hi:
                hi, hi_open = b, ob == "<"
    return lo, lo_open, hi, hi_open, integer


def _default_dim(p: Param, d: float) -> Dim | str:
    """The range rule of the module docstring for parameter ``p`` with start value ``d``; a string
    says why it has no range."""
    lo, lo_open, hi, hi_open, integer = condition_interval(p)
    if integer:
        return "integer-valued (structural exponent)"
    if math.isfinite(lo) and math.isfinite(hi):
        w = hi - lo
        a, b = lo + (1e-3 * w if lo_open else 0.0), hi - (1e-3 * w if hi_open else 0.0)
        return Dim(p.name, a, b, "linear", f"linear over its condition's interval [{fmt(a)}, {fmt(b)}]")
    if d == 0.0:
        return "default 0 and no finite interval: give --bounds"
    a0, b0 = sorted((d / 10.0, d * 10.0))
    a, b = a0, b0
    if math.isfinite(lo) and a <= lo:
        a = lo + (1e-3 * (d - lo) if lo_open else 0.0)
    if math.isfinite(hi) and b >= hi:
        b = hi - (1e-3 * (hi - d) if hi_open else 0.0)
    if not a < b:
        return f"no room between its condition and the default {fmt(d)}"
    scale = "log" if a > 0 else ("neglog" if b < 0 else "linear")
    return Dim(p.name, a, b, scale, f"{'linear' if scale == 'linear' else 'log'}-scaled one decade either side of {fmt(d)}"
               + (" (cut to its condition)" if (a, b) != (a0, b0) else ""))


def loop_parameters(law: Law) -> set[str]:
    """The parameters the closed loop depends on: the step's outputs and next state, or the initial state."""
    f = law.step_function
    z, w, p = (ca.SX.sym(n, f.size1_in(i)) for i, n in enumerate(("z", "w", "p")))
    out, zn = f(z, w, p)
    cols = set(ca.jacobian_sparsity(ca.vertcat(out, zn), p).get_col()) if p.numel() else set()
    used = {n for i, n in enumerate(law.params.names) if i in cols}
    return used | {s.init for s in law.slots if isinstance(s.init, str)}


def search_space(law: Law, start: dict, tune: tuple[str, ...] | None = None,
                 bounds: tuple[tuple[str, float, float], ...] = ()) -> tuple[list[Dim], dict[str, str]]:
    """The tuned dimensions and ``{name: why not tuned}`` for the others (see the module docstring).

    Parameters
    ----------
    law : Law
        The law.
    start : dict
        The start values (the law's values on the first scene).
    tune : tuple of str, optional
        Only these parameters.
    bounds : tuple of (name, lo, hi)
        Explicit ranges.
    """
    names = law.params.names
    for n in list(tune or ()) + [b[0] for b in bounds]:
        if n not in names:
            raise SmcgenError(f"tune: {law.name} has no parameter {n!r}{did_you_mean(n, names)}; parameters: {', '.join(names)}")
    explicit = {}
    for n, lo, hi in bounds:
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise SmcgenError(f"tune: --bounds {n}={lo!r}:{hi!r} violates lo < hi, both finite")
        for what, v in (("lo", lo), ("hi", hi)):
            try:
                law.params[n].check(v, law.title)
            except ParameterError as exc:
                raise SmcgenError(f"tune: --bounds {n}={fmt(lo)}:{fmt(hi)}: {what} = {fmt(v)} is not allowed: {exc}") from None
        if tune is not None and n not in tune:
            raise SmcgenError(f"tune: --bounds names {n!r}, which --tune leaves out; add it to --tune")
        scale = "log" if lo > 0 else ("neglog" if hi < 0 else "linear")
        explicit[n] = Dim(n, float(lo), float(hi), scale, f"--bounds {fmt(lo)}:{fmt(hi)} ({scale})")
    used = loop_parameters(law)
    dims, skipped = [], {}
    for p in law.params:
        chosen = tune is not None and p.name in tune
        if p.name in explicit:
            dims.append(explicit[p.name])
            continue
        if tune is not None and not chosen:
            continue
        if not chosen:
            if not p.tunable:
                skipped[p.name] = "describes the plant (Param.tunable = False)"
                continue
            if p.name not in used:
                skipped[p.name] = "the loop does not depend on it"
                continue
        d = _default_dim(p, float(start[p.name]))
        if isinstance(d, str):
            if chosen:
                raise SmcgenError(f"tune: parameter {p.name} cannot be tuned: {d}"
                                  + ("" if "bounds" in d or "integer" in d else "; give --bounds name=lo:hi"))
            skipped[p.name] = d
            continue
        dims.append(d)
    if not dims:
        raise SmcgenError(f"tune: {law.name} has no parameter to tune ({'; '.join(f'{k}: {v}' for k, v in skipped.items()) or 'none'})")
    return dims, skipped


# --- evaluation (worker side) ------------------------------------------------------------------------
@dataclass
class _Context:
    """Per process: the base closed loops of a spec (compiled once) and the plant draws."""

    loops: list  # [(scene name, ClosedLoop)]
    draws: list  # [None] or the robust draws [(SweepSpec, index)]
    laws: list  # [(law, its base values)] for each distinct law structure (admissibility checks)
    perturbed: dict = field(default_factory=dict)


_CTX: dict = {}


def _loops_of(spec: TuneSpec):
    out = []
    for name in spec.scenes:
        case, sc = find_scenario(name)
        if spec.law not in sc.laws:
            raise SmcgenError(f"tune: law {spec.law!r} is not part of scene {case.key}:{sc.key}{did_you_mean(spec.law, sc.laws)}; "
                              f"its laws: {', '.join(sc.laws)}")
        cl = sc.closed_loop(case, spec.law)
        if spec.horizon is not None:
            cl = cl.truncated(int(round(spec.horizon / cl.law.Ts)))
        out.append((f"{case.key}:{sc.key}", cl))
    return out


def _context(spec: TuneSpec) -> _Context:
    cases = tuple(id(find_scenario(name)[0]) for name in spec.scenes)  # a model file loaded again: new cases
    key = (spec.law, spec.scenes, cases, spec.horizon, spec.robust, spec.seed, spec.spread, spec.dist_spread, spec.x0_spread)
    if key not in _CTX:
        loops = _loops_of(spec)
        for _, cl in loops:
            compiled(cl)  # generate and compile (or load from the cache) once per process
        laws, seen = [], set()
        for _, cl in loops:
            k = (type(cl.law), cl.law.name, repr(cl.law.Ts), repr(sorted((a, repr(b)) for a, b in cl.law.options.items())))
            if k not in seen:
                seen.add(k)
                laws.append((cl.law, dict(cl.values)))
        draws: list = [None]
        if spec.robust:
            sw = SweepSpec("", "", spec.law, n=int(spec.robust), seed=spec.seed, spread=spec.spread,
                           dist_spread=spec.dist_spread, x0_spread=spec.x0_spread)
            draws = [(sw, i) for i in range(int(spec.robust))]
        _CTX[key] = _Context(loops, draws, laws)
    return _CTX[key]


def check_candidate(law: Law, values: dict) -> tuple[dict | None, list[str]]:
    """The resolved values and the failing required conditions of ``values`` (empty: admissible).

    The same checks ``smcgen inspect`` and ``smcgen generate`` make: the parameters' conditions and
    relations (``law.resolve``), then every required condition of ``law.conditions``.
    """
    try:
        resolved = law.resolve(values)
    except ParameterError as exc:
        return None, [str(exc)]
    failed = [c for c in law_conditions(law, resolved) if (c.required and not c.passed) or c.applies is False]
    return resolved, [failure_text(c) for c in failed]


def _check_task(task) -> list[str]:
    spec, values = task
    ctx = _context(spec)
    reasons: list[str] = []
    for law, base in ctx.laws:
        _, why = check_candidate(law, {**base, **values})
        reasons += [w for w in why if w not in reasons]
    return reasons


def evaluate_candidate(spec: TuneSpec, values: dict) -> dict:
    """One candidate as the tuner evaluates it: rejected (``reasons``: the failing conditions, not
    simulated) or simulated on every scene (``status``, ``cost``, ``runs``; ``t_div`` if diverged)."""
    spec.validate()
    reasons = _check_task((spec, dict(values)))
    if reasons:
        return {"status": "rejected", "cost": PENALTY_REJECTED * (1 + len(reasons)), "reasons": reasons}
    return _simulate_task((spec, dict(values)))


def run_cost(r, law: Law, cost: CostSpec) -> dict:
    """The cost terms of one run ``r`` of ``law`` (see the module docstring); ``status`` is ``"ok"``,
    ``"peak"`` (a hard limit broken) or ``"diverged"`` (with ``t_div`` in seconds from the start)."""
    t = r.t - r.t[0]
    T = float(t[-1] + (r.t[1] - r.t[0] if len(r.t) > 1 else law.Ts))
    errs = {n: np.asarray(r[n], dtype=float) for n in law.error_signals}
    if not errs:
        raise SmcgenError(f"tune: law {law.name} declares no tracking error output (Law.tracking_errors)")
    bad = ~np.isfinite(r.x[1:]).all(axis=1) | ~np.isfinite(r.out).all(axis=1)
    for e in errs.values():
        bad |= ~(np.abs(e) <= cost.diverge_bound)
    if bad.any() or r.status != 0:
        t_div = float(t[int(np.argmax(bad))]) if bad.any() else T
        return {"status": "diverged", "t_div": t_div, "T": T}
    Ts = float(r.t[1] - r.t[0]) if len(r.t) > 1 else law.Ts
    m = {
        "mae": lambda e: float(np.mean(np.abs(e))),
        "rmse": lambda e: float(np.sqrt(np.mean(e * e))),
        "mse": lambda e: float(np.mean(e * e)),
        "max_abs": lambda e: float(np.max(np.abs(e))),
        "iae": lambda e: float(Ts * np.sum(np.abs(e))),
        "ise": lambda e: float(Ts * np.sum(e * e)),
        "itae": lambda e: float(Ts * np.sum(t * np.abs(e))),
    }[cost.metric]
    per_error = {n: m(e) for n, e in errs.items()}
    U = r.out[:, : law.n_control]
    unames = [s.name for s in law.outputs[: law.n_control]]
    effort = float(np.mean(np.sqrt(np.mean(U * U, axis=0))))
    rate = float(np.mean(np.mean(np.abs(np.diff(U, axis=0)), axis=0))) if len(U) > 1 else 0.0
    peak = {n: float(np.max(np.abs(U[:, j]))) for j, n in enumerate(unames)}
    metric = float(np.mean(list(per_error.values())))
    J = metric + cost.effort * effort + cost.rate * rate
    out = {"status": "ok", "J": J, "metric": metric, "errors": per_error, "effort": effort, "rate": rate, "peak": peak, "T": T}
    over = {n: peak[n] / lim for n, lim in cost.peak if n in peak and peak[n] > lim}
    if over:
        out.update(status="peak", over=over)
    if not math.isfinite(J) or J >= FINITE_CAP:
        return {"status": "diverged", "t_div": T, "T": T}
    return out


def _draw_loop(ctx: _Context, i_loop: int, draw):
    if draw is None:
        return ctx.loops[i_loop][1]
    key = (i_loop, draw[1])
    if key not in ctx.perturbed:
        base = ctx.loops[i_loop][1]
        s = draw_samples(draw[0], len(base.plant.params), base.plant.nx)[draw[1]]
        ctx.perturbed[key] = _perturbed(base, s)
    return ctx.perturbed[key]


def _draw_cost(runs: list[dict]) -> tuple[float, str, dict]:
    """One plant's cost over the scenes, with the penalties of the module docstring."""
    div = [r for r in runs if r["status"] == "diverged"]
    if div:
        frac = min(r["t_div"] / r["T"] for r in div)
        return PENALTY_DIVERGED * (2.0 - frac), "diverged", {"t_div": min(r["t_div"] for r in div)}
    over = [max(r["over"].values()) for r in runs if r["status"] == "peak"]
    if over:
        worst = {n: v for r in runs if r["status"] == "peak" for n, v in r["over"].items()}
        return PENALTY_PEAK * (1.0 + min(max(over) - 1.0, 8.0)), "peak", {"over": worst}
    return float(np.mean([r["J"] for r in runs])), "ok", {}


def _simulate_task(task) -> dict:
    """Cost of one admissible candidate on every scene (and plant draw); worker side."""
    spec, values = task
    ctx = _context(spec)
    draw_costs, draw_status, per_draw = [], [], []
    for draw in ctx.draws:
        runs = []
        for i, (name, _) in enumerate(ctx.loops):
            try:
                base = _draw_loop(ctx, i, draw)
                cl = base.replace(law_params={**base.values, **values})
                r = run_c(cl)
                rc = run_cost(r, cl.law, spec.cost)
            except SmcgenError as exc:  # a perturbed plant parameter breaks its condition
                rc = {"status": "diverged", "t_div": 0.0, "T": 1.0, "error": str(exc)}
            rc["scene"] = name
            runs.append(rc)
        c, st, extra = _draw_cost(runs)
        draw_costs.append(c)
        draw_status.append((st, extra))
        per_draw.append(runs)
    if len(draw_costs) == 1:
        j = 0
    else:
        q = float(np.quantile(np.asarray(draw_costs), spec.cost.quantile, method="inverted_cdf"))
        j = int(np.flatnonzero(np.asarray(draw_costs) == q)[0])
    st, extra = draw_status[j]
    return {"cost": float(draw_costs[j]), "status": st, **extra, "draw": j if len(draw_costs) > 1 else None,
            "draw_costs": draw_costs if len(draw_costs) > 1 else None, "runs": per_draw[j]}


class _PrivateRandom:
    """Runs the optimiser on its own copy of numpy's global generator (seeded once), so nothing
    else in the process can change its draws and it changes no one else's."""

    def __init__(self, seed: int):
        saved = np.random.get_state()
        np.random.seed(seed % (2**32))
        self.state = np.random.get_state()
        np.random.set_state(saved)

    def __enter__(self):
        self.saved = np.random.get_state()
        np.random.set_state(self.state)

    def __exit__(self, *exc):
        self.state = np.random.get_state()
        np.random.set_state(self.saved)


def _new_es(u0, sigma0: float, popsize: int):
    import cma  # heavy (imports scipy.stats): only when tuning

    opts = {"bounds": [0.0, 1.0], "popsize": popsize, "seed": np.nan, "verbose": -9, "verb_disp": 0, "verb_log": 0,
            "tolflatfitness": 20, "tolx": 1e-9, "tolfun": 1e-14, "tolfunhist": 1e-14}
    return cma.CMAEvolutionStrategy(list(u0), sigma0, opts)


def _progress_bar(total: int, enabled: bool):
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc="tune", unit="eval", file=sys.stderr, dynamic_ncols=True, leave=False)


def _short(values: dict, n: int = 4) -> str:
    items = list(values.items())
    s = ", ".join(f"{k}={v:.3g}" for k, v in items[:n])
    return s + (", ..." if len(items) > n else "")


# --- driver -------------------------------------------------------------------------------------------
def tune(spec: TuneSpec, workers: int | None = None, scheduler: str | None = None, progress: bool = False) -> dict:
    """Tune ``spec.law`` on ``spec.scenes``; returns the result (see :func:`tuned_document`).

    Parameters
    ----------
    spec : TuneSpec
        What to tune and how.
    workers : int, optional
        Local worker processes (default: all cores; 1: in this process).
    scheduler : str, optional
        A dask.distributed scheduler address, or ``"local"`` for a LocalCluster.
    progress : bool
        Show a progress bar on stderr (when it is a terminal).

    Returns
    -------
    dict
        ``parameters`` (every parameter of the law as run), ``tuned`` (the tuned names), ``cost``,
        ``status``, ``cost_breakdown``, ``initial`` (the start point's evaluation), ``history`` (one
        entry per proposed candidate), ``dims`` and run statistics.
    """
    spec.validate()
    find_law(spec.law)
    loops = _loops_of(spec)
    law, start = loops[0][1].law, dict(loops[0][1].values)
    _check_cost_outputs(spec, law)
    dims, skipped = search_space(law, start, spec.tune, spec.bounds)
    popsize = int(spec.popsize or 4 + int(3 * math.log(len(dims))))
    t_setup = time.perf_counter()
    _context(spec)  # compile in the driver before any worker starts
    bar = _progress_bar(int(spec.budget), progress)
    try:
        with open_executor(workers, scheduler, "tune --scheduler") as backend:
            search = _Search(spec, backend, len(loops), bar)
            generation, restarts = _cma_search(search, dims, start, popsize, _PrivateRandom(spec.seed))
    finally:
        if bar is not None:
            bar.close()
    best, history = search.best, search.history
    if best is None:
        rej = [h["reason"] for h in history if h["status"] == "rejected"]
        common = max(set(rej), key=rej.count) if rej else "none"
        raise SmcgenError(f"tune: no admissible parameter set of {spec.law} in {len(history)} candidates; "
                          f"most frequent failing condition: {common}")
    wall = time.perf_counter() - t_setup
    values = {**start, **best["values"]}
    at_bounds = [d.name for d in dims if min(abs(d.encode(best["values"][d.name])), abs(1.0 - d.encode(best["values"][d.name]))) < 0.01]
    t_eval, evaluations = search.t_eval, search.evaluations
    return {
        "law": spec.law, "parameters": values, "tuned": [d.name for d in dims], "at_bounds": at_bounds, "cost": best["cost"],
        "status": best["sim"]["status"], "cost_breakdown": _breakdown(spec, best["sim"]), "initial": search.initial,
        "history": history, "dims": [asdict(d) for d in dims], "not_tuned": skipped, "spec": spec,
        "evaluations": evaluations, "proposals": len(history),
        "rejected": sum(1 for h in history if h["status"] == "rejected"),
        "diverged": sum(1 for h in history if h["status"] == "diverged"),
        "generations": generation, "restarts": restarts, "popsize": popsize,
        "wall_s": wall, "eval_wall_s": t_eval, "evaluations_per_s": evaluations / t_eval if t_eval > 0 else float("inf"),
        "loops": search.loops_run, "samples_per_evaluation": sum(cl.N for _, cl in loops) * max(1, int(spec.robust)),
        "backend": backend.name, "workers": backend.workers,
    }


def _check_cost_outputs(spec: TuneSpec, law: Law) -> None:
    """Every ``--peak`` output is a control output of ``law``, and the law declares a tracking error."""
    unames = [s.name for s in law.outputs[: law.n_control]]
    for name, _ in spec.cost.peak:
        if name not in unames:
            raise SmcgenError(f"tune: --peak {name}: {law.name} has no control output {name!r}{did_you_mean(name, unames)}; "
                              f"controls: {', '.join(unames)}")
    if not law.error_signals:
        raise SmcgenError(f"tune: law {law.name} declares no tracking error output (Law.tracking_errors)")


def _cma_search(search: "_Search", dims: list[Dim], start: dict, popsize: int, rng: _PrivateRandom) -> tuple[int, int]:
    """CMA-ES with restarts (the population doubled at each) from ``start`` until the budget is spent
    or :data:`PROPOSALS_PER_BUDGET` proposals per budget unit were made; returns ``(generations, restarts)``."""
    spec = search.spec
    x0 = {d.name: start[d.name] for d in dims}
    search.evaluate([x0], 0)
    search.initial = dict(search.history[0])
    u0 = [min(1.0, max(0.0, d.encode(x0[d.name]) if _inside(d, x0[d.name]) else 0.5)) for d in dims]
    restarts, generation, pop = 0, 0, popsize
    proposals_max = PROPOSALS_PER_BUDGET * int(spec.budget)
    with rng:
        es = _new_es(u0, spec.sigma0, pop)
    while search.evaluations < spec.budget and len(search.history) < proposals_max:
        generation += 1
        with rng:
            U = es.ask()
        batch = [{d.name: d.decode(u[j]) for j, d in enumerate(dims)} for u in U]
        costs = search.evaluate(batch, generation)
        if any(c is None for c in costs):
            break
        with rng:
            es.tell(U, costs)
            stop = {k: v for k, v in es.stop().items() if k not in ("maxfevals", "maxiter")}
        if stop and search.evaluations < spec.budget:
            restarts += 1
            pop *= 2
            best = search.best
            ub = [d.encode(best["values"][d.name]) if best else u0[j] for j, d in enumerate(dims)]
            with rng:
                es = _new_es(ub, spec.sigma0, pop)
    return generation, restarts


class _Search:
    """The candidates of one tuning run: each batch checked against the law's conditions, the
    admissible ones simulated within the budget, every proposal recorded in ``history`` and the best
    kept in ``best``."""

    def __init__(self, spec: TuneSpec, backend, n_loops: int, bar):
        self.spec, self.backend, self.n_loops, self.bar = spec, backend, n_loops, bar
        self.history: list[dict] = []
        self.best: dict | None = None
        self.initial: dict | None = None
        self.evaluations = 0
        self.loops_run = 0
        self.t_eval = 0.0

    def evaluate(self, batch: list[dict], generation: int) -> list[float | None]:
        """Check, then simulate the admissible ones within the budget; returns the costs in order
        (None: admissible but beyond the budget, not simulated)."""
        spec = self.spec
        t0 = time.perf_counter()
        reasons = self.backend.map(_check_task, [(spec, v) for v in batch])
        room = int(spec.budget) - self.evaluations
        sim_idx = [i for i, r in enumerate(reasons) if not r][: max(0, room)]
        sims = dict(zip(sim_idx, self.backend.map(_simulate_task, [(spec, batch[i]) for i in sim_idx])))
        self.t_eval += time.perf_counter() - t0
        costs = [self._record(v, generation, reasons[i], sims.get(i)) for i, v in enumerate(batch)]
        if self.bar is not None:
            best = self.best
            self.bar.n = self.evaluations
            self.bar.set_postfix_str(f"best {fmt(best['cost']) if best else '-'}  {_short(best['values']) if best else ''}")
            self.bar.refresh()
        return costs

    def _record(self, v: dict, generation: int, reasons: list[str], sim: dict | None) -> float | None:
        """One proposal into ``history`` (rejected by ``reasons``, simulated as ``sim``, or not run); its cost."""
        rec = {"i": len(self.history), "generation": generation, "params": {k: float(x) for k, x in v.items()}}
        if reasons:
            c = PENALTY_REJECTED * (1 + len(reasons))
            rec.update(status="rejected", cost=c, reason="; ".join(reasons))
        elif sim is not None:
            self.evaluations += 1
            self.loops_run += self.n_loops * max(1, int(self.spec.robust))
            c = sim["cost"]
            rec.update(status=sim["status"], cost=c, evaluation=self.evaluations)
            if sim["status"] == "diverged":
                rec["t_div"] = sim["t_div"]
                errs = [r["error"] for r in sim["runs"] if "error" in r]
                if errs:
                    rec["reason"] = errs[0]
            elif sim["status"] == "peak":
                rec["reason"] = "; ".join(f"peak |{k}| = {r:.4g} x limit" for k, r in sim["over"].items())
            if self.best is None or c < self.best["cost"]:
                self.best = {"cost": c, "values": dict(v), "sim": sim, "i": rec["i"]}
        else:
            c = None
            rec.update(status="not_run", cost=None, reason="budget spent")
        rec["best"] = None if self.best is None else self.best["cost"]
        self.history.append(rec)
        return c


def _inside(d: Dim, v: float) -> bool:
    return d.lo <= v <= d.hi


def _breakdown(spec: TuneSpec, sim: dict) -> dict:
    out = {"formula": COST_FORMULA, "metric": spec.cost.metric, "metric_definition": METRICS[spec.cost.metric],
           "effort_weight": spec.cost.effort, "rate_weight": spec.cost.rate,
           "peak_limits": {n: v for n, v in spec.cost.peak}, "status": sim["status"], "scenes": {}}
    for r in sim["runs"]:
        out["scenes"][r["scene"]] = {k: r[k] for k in ("status", "J", "metric", "errors", "effort", "rate", "peak", "t_div")
                                     if k in r}
    ok = [r for r in sim["runs"] if r["status"] != "diverged"]
    if ok:
        out.update(metric_value=float(np.mean([r["metric"] for r in ok])), effort=float(np.mean([r["effort"] for r in ok])),
                   rate=float(np.mean([r["rate"] for r in ok])),
                   peak={n: max(r["peak"][n] for r in ok) for n in ok[0]["peak"]})
    if sim.get("draw_costs") is not None:
        out["robust"] = {"plants": len(sim["draw_costs"]), "quantile": spec.cost.quantile, "draw": sim["draw"],
                         "draw_costs": sim["draw_costs"], "spread": spec.spread, "dist_spread": spec.dist_spread,
                         "x0_spread": spec.x0_spread}
    return out


def machine() -> str:
    """The host, as the result records it (processor, cores, OS; the full record is ``computed_on``)."""
    return f"{host_record()['cpu']}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}"


def tuned_document(res: dict) -> dict:
    """``tuned.json``: ``{"parameters": {name: value}, "tuning": {...}}`` (what ``--params FILE`` reads)."""
    spec: TuneSpec = res["spec"]
    return {
        "parameters": {k: float(v) for k, v in res["parameters"].items()},
        "tuning": {
            "law": res["law"], "cost": res["cost"], "status": res["status"], "metric": spec.cost.metric,
            "cost_breakdown": res["cost_breakdown"], "scenes": list(spec.scenes), "seed": spec.seed, "budget": spec.budget,
            "evaluations": res["evaluations"], "evaluations_per_s": res["evaluations_per_s"],
            "tuned": res["tuned"], "bounds": res["dims"], "at_bounds": res["at_bounds"], "not_tuned": res["not_tuned"],
            "horizon": spec.horizon, "robust": spec.robust, "initial": {k: res["initial"].get(k) for k in ("cost", "status", "reason", "params")},
            "proposals": res["proposals"], "rejected": res["rejected"], "diverged": res["diverged"],
            "generations": res["generations"], "restarts": res["restarts"], "popsize": res["popsize"],
            "optimizer": f"CMA-ES with IPOP restarts (cma {version('cma')}), unit box of the scaled parameters, sigma0 = {spec.sigma0}",
            "wall_s": res["wall_s"], "workers": res["workers"], "backend": res["backend"], "machine": machine(),
            "computed_on": host_record(),
            "samples_per_evaluation": res["samples_per_evaluation"],
            "history": res["history"],
        },
    }


def dump_document(doc: dict, path: Path | None = None) -> str:
    """``tuned.json`` as text: indented, each history entry on one line (the history is most of it)."""
    hist = doc["tuning"]["history"]
    text = dump_json({**doc, "tuning": {**doc["tuning"], "history": "@history@"}})
    rows = ",\n      ".join(json.dumps(h, separators=(", ", ": ")) for h in hist)
    text = text.replace('"@history@"', "[\n      " + rows + "\n    ]" if hist else "[]") + "\n"
    if path is not None:
        Path(path).write_text(text)
    return text


def write_result(res: dict, out: Path, name: str = "tuned") -> list[Path]:
    """Write ``out/<name>.json`` and ``out/<name>_convergence.png`` (``tuned.json`` and ``convergence.png`` by default)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = tuned_document(res)
    p = out / f"{name}.json"
    dump_document(doc, p)
    xs, ys = best_so_far(res["history"])
    png = out / ("convergence.png" if name == "tuned" else f"{name}_convergence.png")
    convergence_plot(png, f"{res['law']}: best {res['spec'].cost.metric} cost vs evaluations", [(res["law"], xs, ys)])
    return [p, png]


# --- case-study comparisons -----------------------------------------------------------------------------
def comparison_specs(case_key: str) -> list[TuneSpec]:
    """One :class:`TuneSpec` per law of the case study's comparison (:meth:`CaseStudy.tuning_setup`)."""
    case = get_case(case_key)
    setup = case.tuning_setup()
    if setup is None:
        raise SmcgenError(f"tune: case study {case_key!r} declares no tuning comparison (CaseStudy.tuning_setup)")
    return [TuneSpec(k, tuple(f"{case.key}:{s}" for s in setup.scenes), CostSpec(metric=setup.cost, peak=tuple(setup.peak)),
                     budget=setup.budget, seed=setup.seed, horizon=setup.horizon) for k in setup.laws]


def tune_comparison(case_key: str, out: Path | None = None, workers: int | None = None, scheduler: str | None = None,
                    progress: bool = False, say=lambda text: None) -> list[dict]:
    """Tune every law of a case study's comparison and write ``<out>/<law>.json`` (default: the case's ``tuned_dir``)."""
    case = get_case(case_key)
    target = Path(out) if out is not None else case.tuned_dir
    if target is None:
        raise SmcgenError(f"tune: case study {case_key!r} has no tuned_dir; give --out DIR")
    results = []
    for spec in comparison_specs(case_key):
        res = tune(spec, workers, scheduler, progress)
        Path(target).mkdir(parents=True, exist_ok=True)
        dump_document(tuned_document(res), Path(target) / f"{spec.law}.json")
        say(_summary(res))
        results.append(res)
    return results


# --- reproduction of the committed comparisons (smcgen.core.reproduce) -----------------------------------
def _figures(cost: float, breakdown: dict) -> dict:
    """The figures of a tuned set that a re-evaluation reproduces: the cost and its per-scene terms."""
    return {"cost": cost, "cost_breakdown": {k: v for k, v in breakdown.items() if k not in ("formula", "metric_definition")}}


def committed_comparison_figures(case_key: str) -> dict:
    """``{law: figures}`` of a case study's committed tuned sets, as recorded in ``<tuned_dir>/<law>.json``.

    Parameters
    ----------
    case_key : str
        A case study with a tuning comparison.

    Returns
    -------
    dict
        ``{law: {"cost", "cost_breakdown"}}``.
    """
    case = get_case(case_key)
    out = {}
    for spec in comparison_specs(case_key):
        t = case.tuned_document(spec.law)["tuning"]
        out[spec.law] = _figures(t["cost"], t["cost_breakdown"])
    return out


def comparison_figures(case_key: str, perturb: int = 0) -> dict:
    """Re-evaluate every committed tuned set of a comparison with its declared setup.

    Parameters
    ----------
    case_key : str
        A case study with a tuning comparison.
    perturb : int
        Ulps by which the first tuned parameter of each set is nudged (0: the committed values), for
        :func:`smcgen.core.reproduce.measure`.

    Returns
    -------
    dict
        ``{law: {"cost", "cost_breakdown"}}``, as :func:`committed_comparison_figures`.
    """
    case = get_case(case_key)
    out = {}
    for spec in comparison_specs(case_key):
        t = case.tuned_document(spec.law)
        values = {k: t["parameters"][k] for k in t["tuning"]["tuned"]}
        if perturb:
            first = t["tuning"]["tuned"][0]
            values[first] = nudge(values[first], perturb)
        r = evaluate_candidate(spec, values)
        out[spec.law] = _figures(r["cost"], _breakdown(spec, r) if "runs" in r else {"status": r["status"]})
    return out


def comparison_reproduction(case_key: str, law_key: str) -> Reproduction:
    """The measured tolerances recorded in a committed tuned set (``tuning.reproduction``).

    Parameters
    ----------
    case_key, law_key : str
        The comparison and its law.

    Returns
    -------
    Reproduction
        The record.

    Raises
    ------
    SmcgenError
        The file carries no record (``smcgen tune --comparison CASE --measure-tolerance`` writes it).
    """
    t = get_case(case_key).tuned_document(law_key)["tuning"]
    if "reproduction" not in t:
        raise SmcgenError(f"tune: {law_key}.json of {case_key!r} records no measured tolerance; run "
                          f"`smcgen tune --comparison {case_key} --measure-tolerance`")
    return Reproduction.from_json(t["reproduction"])


def measure_comparison_tolerance(case_key: str, say=lambda text: None) -> dict:
    """Measure the tolerance of every committed figure of a comparison and record it in its files.

    Each tuned set is re-evaluated under every code path of :data:`smcgen.core.reproduce.CODE_PATHS`
    and with its first tuned parameter nudged by +1, -1 and +2 ulps; ``tuning.reproduction`` of
    ``<tuned_dir>/<law>.json`` gets the tolerances (the tuned values are not changed).

    Parameters
    ----------
    case_key : str
        A case study with a tuning comparison.
    say : callable
        Progress lines.

    Returns
    -------
    dict
        ``{law: Reproduction}``.
    """
    case = get_case(case_key)
    committed = committed_comparison_figures(case_key)
    rec = measure("smcgen.tune:comparison_figures", {"case_key": case_key}, committed,
                  describe="the first tuned parameter")
    out = {}
    for law_key in committed:
        pre = f"{law_key}."
        sub = Reproduction({k[len(pre):]: v for k, v in rec.rel_tol.items() if k.startswith(pre)},
                           {k[len(pre):]: v for k, v in rec.max_deviation.items() if k.startswith(pre)},
                           rec.variants, rec.measured_on, rec.method)
        path = case.tuned_dir / f"{law_key}.json"
        doc = json.loads(path.read_text())
        if "computed_on" not in doc["tuning"]:  # a file tuned before hosts were recorded in full: what it recorded
            doc["tuning"]["computed_on"] = {"machine": doc["tuning"].get("machine", "not recorded"),
                                            "not_recorded": "CPU flags, glibc and library versions (the file predates them)"}
        doc["tuning"]["reproduction"] = sub.to_json()
        write_atomic(path, dump_document(doc))
        worst = max(sub.max_deviation.values(), default=0.0)
        say(f"{law_key}: largest relative deviation {worst:.3g} over {len(sub.variants)} variants -> {path}")
        out[law_key] = sub
    return out


def check_comparison(case_key: str) -> list[str]:
    """Re-evaluate a comparison's committed tuned sets here and compare them with their files.

    Parameters
    ----------
    case_key : str
        A case study with a tuning comparison.

    Returns
    -------
    list of str
        One line per figure outside its measured tolerance (empty: reproduced).
    """
    fresh = comparison_figures(case_key)
    out = []
    for law_key, stored in committed_comparison_figures(case_key).items():
        rec = comparison_reproduction(case_key, law_key)
        out += [f"{law_key}: {m}" for m in rec.mismatches(flatten(stored), flatten(fresh[law_key]))]
    return out


# --- command line -----------------------------------------------------------------------------------------
def _parse_bounds(items) -> tuple[tuple[str, float, float], ...]:
    out = []
    for it in items or []:
        if "=" not in it or ":" not in it.split("=", 1)[1]:
            raise SmcgenError(f"tune: --bounds {it!r}: expected name=lo:hi")
        name, rng = it.split("=", 1)
        lo, hi = rng.split(":", 1)
        try:
            out.append((name.strip(), float(lo), float(hi)))
        except ValueError:
            raise SmcgenError(f"tune: --bounds {it!r}: lo and hi must be numbers") from None
    return tuple(out)


def _parse_peak(items, law: Law | None) -> tuple[tuple[str, float], ...]:
    out = []
    for it in items or []:
        name, _, v = it.rpartition("=")
        if not name:
            if law is None or law.n_control != 1:
                raise SmcgenError(f"tune: --peak {it!r}: name the control output (NAME=LIMIT) of a law with several")
            name = law.outputs[0].name
        try:
            out.append((name.strip(), float(v)))
        except ValueError:
            raise SmcgenError(f"tune: --peak {it!r}: the limit {v!r} is not a number") from None
    return tuple(out)


def _summary(res: dict) -> str:
    spec: TuneSpec = res["spec"]
    init = res["initial"]
    head = (f"{res['law']}: {spec.cost.metric} cost {fmt(res['cost'])} ({res['status']}) after {res['evaluations']} evaluations "
            f"({res['rejected']} candidates rejected, {res['diverged']} diverged), start {fmt(init['cost'])} ({init['status']}); "
            f"{res['evaluations_per_s']:.2f} evaluations/s on {res['workers']} {res['backend']} worker(s)")
    lines = [head] + [f"  {k} = {res['parameters'][k]!r}" + ("  (at its range limit)" if k in res["at_bounds"] else "")
                      for k in res["tuned"]]
    return "\n".join(lines)


def cmd_tune(args) -> int:
    if args.comparison:
        if args.law or args.scene:
            raise SmcgenError("tune: --comparison tunes a case study's own laws and scenes; give no LAW or --scene with it")
        keys = list(all_cases()) if args.comparison == "all" else [args.comparison]
        if args.comparison == "all":
            keys = [k for k in keys if get_case(k).tuning_setup() is not None]
        say = (lambda text: None) if (args.quiet or args.json) else print
        if args.measure_tolerance or args.check:
            if args.out:
                raise SmcgenError("tune: --measure-tolerance and --check work on the committed files; give no --out")
            bad = []
            for k in keys:
                if args.measure_tolerance:
                    measure_comparison_tolerance(k, say=say)
                else:
                    bad += check_comparison(k)
            for line in bad:
                print(line)
            if args.check and not args.quiet:
                print(f"tune --check: {len(bad)} figure(s) outside their measured tolerance" if bad
                      else "tune --check: every committed figure reproduced within its measured tolerance")
            return 1 if bad else 0
        out = []
        for k in keys:
            target = (Path(args.out) / k) if (args.out and len(keys) > 1) else (Path(args.out) if args.out else None)
            out += tune_comparison(k, target, args.workers, args.scheduler, progress=not (args.quiet or args.json), say=say)
        if args.json:
            print(dump_json([tuned_document(r) for r in out]))
        return 0
    if not args.law:
        raise SmcgenError("tune: give LAW and --scene CASE:SCENE, or --comparison CASE")
    _, entry = find_law(args.law)
    scenes = tuple(args.scene or ())
    if not scenes:
        raise SmcgenError(f"tune: no scene; give --scene CASE:SCENE (scenes with {args.law}: "
                          + ", ".join(f"{c.key}:{s.key}" for c in all_cases().values() for s in c.scenarios() if args.law in s.laws) + ")")
    metric = args.cost
    if metric is None:
        metric = find_scenario(scenes[0])[0].tuning_cost
    law = entry.factory()
    tune_names = None
    if args.tune:
        tune_names = tuple(n.strip() for part in args.tune for n in part.split(",") if n.strip())
    cost = CostSpec(metric=metric, effort=args.effort, rate=args.rate, peak=_parse_peak(args.peak, law),
                    quantile=args.quantile, diverge_bound=args.diverge_bound)
    spec = TuneSpec(args.law, scenes, cost, budget=args.budget, seed=args.seed, tune=tune_names, bounds=_parse_bounds(args.bounds),
                    robust=args.robust, spread=args.spread, dist_spread=args.dist_spread, x0_spread=args.x0_spread,
                    horizon=args.horizon, popsize=args.popsize)
    res = tune(spec, args.workers, args.scheduler, progress=not (args.quiet or args.json))
    paths = write_result(res, Path(args.out)) if args.out else []
    if args.json:
        print(dump_json(tuned_document(res)))
    elif not args.quiet:
        print(_summary(res))
        for p in paths:
            print(f"wrote {p}")
    return 0


HELP = f"""Searches the law's tunable parameters (CMA-ES with restarts) for the lowest cost over the scenes, on compiled C
closed loops, evaluating only parameter sets that pass every required condition of the law. Cost per scene:
J_s = M_s + w_u U_s + w_du R_s, M_s = mean over the law's tracking errors of METRIC(e) ({', '.join(f'{k}: {v}' for k, v in METRICS.items())}),
U_s = mean RMS of the controls (--effort w_u), R_s = mean |u_k+1 - u_k| per sample (--rate w_du); J = mean over
scenes, or with --robust N the --quantile q over N perturbed plants. --peak [NAME=]LIMIT: hard limit on max |u|.
Penalties (finite): peak over a limit 1e15 (1 + excess), diverged 1e16 (2 - t_div/T), rejected 1e17 (1 + failed
conditions). Default range of a parameter: log-scaled one decade either side of its value when its conditions
fix its sign, linear over a finite interval condition; integer and nominal-model parameters are not tuned.
Writes OUT/tuned.json ({{"parameters": ..., "tuning": ...}}, read by --params FILE) and OUT/convergence.png."""


def add_command(add) -> None:
    sp = add("tune", "gain design under the law's conditions: optimise a law's parameters on scenes (CMA-ES, compiled C loops)")
    sp.description = HELP
    sp.add_argument("law", nargs="?", help="law name (see 'smcgen list')")
    sp.add_argument("--scene", action="append", metavar="CASE:SCENE", help="a scene the cost is measured on (repeatable)")
    sp.add_argument("--cost", metavar="METRIC", help=f"metric of the tracking errors: {', '.join(METRICS)} "
                    "(default: the case study's tuning_cost, the metric its paper reports)")
    sp.add_argument("--effort", type=float, default=0.0, help="weight w_u of the control RMS (default 0)")
    sp.add_argument("--rate", type=float, default=0.0, help="weight w_du of the mean per-sample control change (default 0)")
    sp.add_argument("--peak", action="append", metavar="[NAME=]LIMIT", help="hard limit on max |u| of a control output (repeatable)")
    sp.add_argument("--budget", type=int, default=200, help="closed-loop evaluations (admissible parameter sets; default 200)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the optimiser and of the robust plant draws (default 0)")
    sp.add_argument("--tune", action="append", metavar="NAME[,NAME]", help="only these parameters (default: every tunable one)")
    sp.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="search range of a parameter (repeatable)")
    sp.add_argument("--robust", type=int, default=0, metavar="N", help="evaluate each candidate on N perturbed plants (as smcgen sweep)")
    sp.add_argument("--quantile", type=float, default=0.9, help="quantile of the robust cost over the N plants (default 0.9)")
    sp.add_argument("--spread", type=float, default=0.2, help="robust: relative plant-parameter spread (default 0.2)")
    sp.add_argument("--dist-spread", type=float, default=0.2, help="robust: disturbance amplitude/frequency spread (default 0.2)")
    sp.add_argument("--x0-spread", type=float, default=0.05, help="robust: initial-state spread (default 0.05)")
    sp.add_argument("--horizon", type=float, help="tune on the first HORIZON seconds of each scene")
    sp.add_argument("--diverge-bound", type=float, default=1e6, help="|e| above this counts as divergence (default 1e6)")
    sp.add_argument("--popsize", type=int, help="CMA-ES population (default 4 + 3 ln n)")
    sp.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    sp.add_argument("--scheduler", help="dask.distributed scheduler address, or 'local' for a LocalCluster")
    sp.add_argument("--comparison", metavar="CASE", help="tune every law of a case study's comparison with its declared setup "
                    "('all': every case study that declares one) into its tuned/ folder (or --out)")
    sp.add_argument("--out", help="write OUT/tuned.json and OUT/convergence.png (with --comparison: OUT/<law>.json)")
    sp.add_argument("--measure-tolerance", action="store_true",
                    help="with --comparison: re-evaluate the committed sets on every libm code path and with one-ulp nudges, "
                    "and record each figure's tolerance in its file (tuning.reproduction); nothing is tuned")
    sp.add_argument("--check", action="store_true",
                    help="with --comparison: re-evaluate the committed sets on this host and compare them with their files "
                    "within the recorded tolerances (exit 1 if a figure is outside)")
    sp.set_defaults(func=cmd_tune)
