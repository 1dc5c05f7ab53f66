"""Sampled-data closed loops: the law at Ts (zero-order hold), the plant integrated between samples.

At sample ``k``::

    y_k = h(x_k) + n_k                        measurement (n_k: optional additive noise, 0 by default)
    (out_k, z_k+1) = law(z_k, inputs_k, p)    inputs are plant outputs (by name) or exogenous signals
    x_k+1 = F(x_k, u_k, d_k)                  RK4, n_sub sub-steps, u_k = first n_control outputs

Two executions of the same loop:

* :meth:`ClosedLoop.run_reference` -- the Python reference: CasADi's evaluator runs the law's and
  the plant's symbolic functions (chunks of samples through ``mapaccum``);
* :func:`smcgen.cbuild.compiled.run_c` -- the generated C law and the generated C plant, compiled,
  the whole loop in C (called through ctypes).

Both start from the same state and see the same exogenous arrays, so their trajectories can be
compared sample by sample.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Mapping

import casadi as ca
import numpy as np

from smcgen.core import display
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.plant import Plant

__all__ = ["SimResult", "input_sources", "ClosedLoop", "compare"]


@dataclass
class SimResult:
    """One closed-loop run: time, states, outputs of the law, plant measurements."""

    t: np.ndarray  # (N,) sample times
    x: np.ndarray  # (N+1, nx)
    y: np.ndarray  # (N, ny)
    out: np.ndarray  # (N, n_out) law outputs
    state_names: list[str]
    output_names: list[str]
    measurement_names: list[str]
    wall_time: float = 0.0
    status: int = 0
    label: str = ""
    exo: dict = field(default_factory=dict)
    z_final: np.ndarray | None = None  # the law memory after the last sample (flat, the reference's order)
    dist: np.ndarray | None = None  # (N, nd) the plant's disturbance inputs per sample
    dist_names: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.output_names:
            return self.out[:, self.output_names.index(name)]
        if name in self.measurement_names:
            return self.y[:, self.measurement_names.index(name)]
        if name in self.state_names:
            return self.x[:-1, self.state_names.index(name)]
        if name in self.exo:
            return self.exo[name]
        if name in self.dist_names and self.dist is not None:
            return self.dist[:, self.dist_names.index(name)]
        raise KeyError(f"{name!r} is not a signal of this run: "
                       f"{self.output_names + self.measurement_names + list(self.exo) + self.dist_names}")

    def diverged(self) -> bool:
        return not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.out)))

    def plot(self, signals=None, ax=None):
        """Plot signals against time (default: every law output and measurement); returns the matplotlib Figure.

        Parameters
        ----------
        signals : list of str, optional
            Names of law outputs, measurements, states, exogenous signals or disturbances.
        ax : matplotlib Axes or sequence of Axes, optional
            One per signal; default: a new figure.
        """
        return display.plot_result(self, signals, ax)

    def _repr_html_(self) -> str:
        """Notebook display: engine, samples, status, and every signal's range and last value."""
        return display.result_html(self)

    def _repr_markdown_(self) -> str:
        """Notebook display as Markdown."""
        return display.result_markdown(self)


def input_sources(law: Law, plant: Plant, exo_names: list[str]) -> list[tuple[str, int]]:
    """Where each law input comes from: ``("y", j)`` (plant output j) or ``("exo", i)`` (exogenous i).

    The one wiring rule of a closed loop, used by the reference, the generated C loop, the test
    drivers and the firmware examples: an input named like a plant output is that measurement,
    any other input is an exogenous signal of the scene.
    """
    ynames = [s.name for s in plant.outputs]
    out = []
    for s in law.inputs:
        if s.name in exo_names:
            out.append(("exo", exo_names.index(s.name)))
        elif s.name in ynames:
            out.append(("y", ynames.index(s.name)))
        else:
            raise SmcgenError(f"law {law.name}: input {s.name!r} is neither a plant output nor an exogenous signal")
    return out


class ClosedLoop:
    """A law, a plant and a scenario's signals, ready to run.

    ``y_noise`` (optional, N x ny): additive measurement noise, ``y_k = h(x_k) + n_k`` is what the law
    reads and what the result records as the measurement (the plant states stay noise-free).  Both
    executions add it the same way: as extra exogenous columns after the law's own.

    Examples
    --------
    A first-order lag ``y' = -y + u`` under a proportional law ``u = 4 (r - y)``: the output settles at
    4/5 of the reference.  The law's input ``y`` is the plant's output; ``r`` is exogenous.

    >>> import numpy as np
    >>> from smcgen.core import ClosedLoop, Law, Plant, Signal
    >>> class Lag(Plant):
    ...     states, x0, inputs, outputs = (Signal("y"),), (0.0,), (Signal("u"),), (Signal("y"),)
    ...     def dynamics(self, x, u, d, th):
    ...         return -x.y + u.u
    >>> class Gain(Law):
    ...     inputs, outputs = (Signal("y"), Signal("r")), (Signal("u"),)
    ...     def define(self, b):
    ...         b.output("u", 4.0 * (b.inp.r - b.inp.y))
    >>> loop = ClosedLoop(Gain(Ts=0.01), Lag(), N=500, exo={"r": np.ones(500)})
    >>> run = loop.run_reference()
    >>> float(run.t[-1]), round(float(run["y"][-1]), 4)
    (4.99, 0.8)
    >>> loop.truncated(100).N
    100
    """

    CHUNK = 500

    def __init__(self, law: Law, plant: Plant, N: int, exo: Mapping[str, np.ndarray],
                 dist: np.ndarray | None = None, x0=None, plant_params: Mapping[str, float] | None = None,
                 law_params: Mapping[str, float] | None = None, n_sub: int = 4, t0: float = 0.0,
                 y_noise: np.ndarray | None = None, input_ranges: Mapping[str, tuple[float, float]] | None = None):
        self.law, self.plant, self.N, self.n_sub = law, plant, int(N), int(n_sub)
        if self.N < 1:
            raise SmcgenError(f"closed loop: N = {N!r} violates N >= 1 (number of samples)")
        ynames = [s.name for s in plant.outputs]
        self.exo_names = [s.name for s in law.inputs if s.name not in ynames]
        for n in self.exo_names:
            if n not in exo:
                raise SmcgenError(f"closed loop {law.name}/{plant.name}: exogenous signal {n!r} missing")
        self.exo = np.column_stack([np.asarray(exo[n], dtype=float).reshape(-1) for n in self.exo_names]) if self.exo_names else np.zeros((self.N, 0))
        if self.exo.shape[0] != self.N:
            raise SmcgenError(f"closed loop: exogenous signals have {self.exo.shape[0]} samples, N = {self.N}")
        self.exo_dict = {n: self.exo[:, i] for i, n in enumerate(self.exo_names)}
        self.y_noise = None
        if y_noise is not None:
            yn = np.asarray(y_noise, dtype=float)
            if yn.size != self.N * plant.ny or not np.all(np.isfinite(yn)):
                raise SmcgenError(f"closed loop: y_noise of shape {yn.shape} violates finite, N x ny = {self.N} x {plant.ny} (measurement noise)")
            self.y_noise = yn.reshape(self.N, plant.ny)
        if dist is None:
            dist = np.tile(np.asarray(plant.d_nominal, dtype=float), (self.N, 1)) if plant.nd else np.zeros((self.N, 0))
        self.dist = np.asarray(dist, dtype=float).reshape(self.N, plant.nd)
        self.x0 = np.asarray(plant.x0 if x0 is None else x0, dtype=float).reshape(plant.nx)
        self.theta = plant.theta(plant_params)
        self.values = law.resolve(law_params)
        self.p = law.pvec(self.values)
        self.z0 = law.initial_state(self.values)
        self.input_ranges = dict(input_ranges or {})
        self.in_min, self.in_max = law.input_bounds(self.input_ranges)  # the step's accepted input ranges
        self.t = t0 + law.Ts * np.arange(self.N)
        self.plant_params = dict(plant_params or {})
        self.t0 = float(t0)
        if plant.nu != law.n_control:
            raise SmcgenError(f"closed loop: plant {plant.name} has {plant.nu} inputs, law {law.name} {law.n_control} controls")
        self.sources = input_sources(law, plant, self.exo_names)

    def replace(self, *, N: int | None = None, law_params: Mapping[str, float] | None = None,
                plant_params: Mapping[str, float] | None = None, x0=None, dist=None, exo=None,
                t0: float | None = None, y_noise=None) -> "ClosedLoop":
        """A copy with some settings changed (the others kept: law, plant, signals, parameters, noise).

        ``N`` shorter than this loop's keeps the first ``N`` samples of every signal.
        """
        N = self.N if N is None else int(N)
        if not 1 <= N <= self.N and (exo is None or (dist is None and self.plant.nd)
                                     or (y_noise is None and self.y_noise is not None)):
            raise SmcgenError(f"closed loop: N = {N!r} violates 1 <= N <= {self.N} (samples of the scene)")
        exo = {k: v[:N] for k, v in self.exo_dict.items()} if exo is None else exo
        dist = self.dist[:N] if dist is None else dist
        if y_noise is None and self.y_noise is not None:
            y_noise = self.y_noise[:N]
        return ClosedLoop(self.law, self.plant, N, exo, dist=dist, x0=self.x0 if x0 is None else x0,
                          plant_params=self.plant_params if plant_params is None else plant_params,
                          law_params=self.values if law_params is None else law_params, n_sub=self.n_sub,
                          t0=self.t0 if t0 is None else t0, y_noise=y_noise, input_ranges=self.input_ranges)

    def truncated(self, n: int) -> "ClosedLoop":
        """The same loop cut to its first ``n`` samples (``n`` larger than ``N`` keeps ``N``)."""
        return self.replace(N=max(1, min(self.N, int(n))))

    # reference -------------------------------------------------------------------------------
    @cached_property
    def _cl_function(self) -> ca.Function:
        law, plant = self.law, self.plant
        F = plant.discretize(law.Ts, self.n_sub)
        x = ca.MX.sym("x", plant.nx)
        z = ca.MX.sym("z", law.nz)
        nw = len(self.exo_names)
        w = ca.MX.sym("w", nw + (plant.ny if self.y_noise is not None else 0))
        d = ca.MX.sym("d", plant.nd)
        p = ca.MX.sym("p", len(law.params))
        th = ca.MX.sym("th", len(plant.params))
        y = plant.h(x, th)
        if self.y_noise is not None:
            y = y + w[nw:]
        parts = [w[i] if kind == "exo" else y[i] for kind, i in self.sources]
        out, zn = law.step_function(z, ca.vertcat(*parts), p)
        xn = F(x, out[: law.n_control], d, th)
        return ca.Function("cl", [x, z, w, d, p, th], [xn, zn, ca.vertcat(y, out)])

    def run_reference(self) -> SimResult:
        t0 = time.perf_counter()
        law, plant = self.law, self.plant
        cl = self._cl_function
        X = np.empty((self.N + 1, plant.nx))
        REC = np.empty((self.N, plant.ny + law.nout))
        X[0] = self.x0
        x, z = self.x0, self.z0
        maps: dict[int, ca.Function] = {}
        k = 0
        while k < self.N:
            n = min(self.CHUNK, self.N - k)
            if n not in maps:
                maps[n] = self._chunk_function(cl, n)
            xs, zl, rec = maps[n](x, z, self.exo_columns[k : k + n].T, self.dist[k : k + n].T, self.p, self.theta)
            xs = np.array(xs).reshape(plant.nx, n)
            X[k + 1 : k + n + 1] = xs.T
            REC[k : k + n] = np.array(rec).reshape(-1, n).T
            x, z = xs[:, -1], np.array(zl).ravel()
            k += n
        res = self._result(X, REC, time.perf_counter() - t0, 0, "python reference")
        res.z_final = np.asarray(z, dtype=float).ravel()
        return res

    @property
    def exo_columns(self) -> np.ndarray:
        """The exogenous columns of the loop: the law's exogenous inputs, then the measurement noise (if any)."""
        return self.exo if self.y_noise is None else np.hstack([self.exo, self.y_noise])

    @staticmethod
    def _chunk_function(cl: ca.Function, n: int) -> ca.Function:
        """``n`` closed-loop samples in one call; only the last controller state leaves CasADi."""
        acc = cl.mapaccum("cl_acc", n, 2)
        ins = [ca.MX.sym(cl.name_in(i), cl.size1_in(i), cl.size2_in(i) * (n if i in (2, 3) else 1)) for i in range(cl.n_in())]
        xs, zs, rec = acc(*ins)
        return ca.Function("cl_chunk", ins, [xs, zs[:, -1], rec])

    def law_inputs(self, res: SimResult) -> np.ndarray:
        """The law's input vector at every sample of ``res`` (N x nw): measurements and exogenous signals."""
        cols = [self.exo[:, i] if kind == "exo" else res.y[:, i] for kind, i in self.sources]
        return np.column_stack(cols) if cols else np.zeros((len(res.t), 0))

    def guarded_samples(self, res: SimResult) -> int:
        """Samples of a reference run ``res`` before the step's guard would first reject one.

        The reference evaluates the law's step without its guard; the generated C step rejects a
        sample whose input is non-finite or outside :attr:`in_min` / :attr:`in_max`, or whose
        outputs are non-finite (then it holds its outputs and the two runs part).  Returns the index
        of the first such sample (or of a non-finite plant state), ``N`` if there is none.
        """
        w = self.law_inputs(res)
        ok = np.isfinite(res.out).all(axis=1) & np.isfinite(res.x[:-1]).all(axis=1)
        with np.errstate(invalid="ignore"):
            ok &= np.isfinite(w).all(axis=1) & (w >= self.in_min).all(axis=1) & (w <= self.in_max).all(axis=1)
        return int(np.argmin(ok)) if not ok.all() else self.N

    def _result(self, X, REC, wall, status, label) -> SimResult:
        ny = self.plant.ny
        return SimResult(
            self.t, X, REC[:, :ny], REC[:, ny:], [s.name for s in self.plant.states],
            [s.name for s in self.law.outputs], [s.name for s in self.plant.outputs], wall, status, label,
            dict(self.exo_dict), dist=self.dist, dist_names=[s.name for s in self.plant.disturbances],
        )

def compare(a: SimResult, b: SimResult, n: int | None = None) -> dict:
    """Max absolute and relative differences of states and law outputs over the first ``n`` samples."""
    n = len(a.t) if n is None else int(n)
    nx = n + 1 if n == len(a.t) else n  # a truncated comparison stops before the first bad state
    ax, bx, au, bu = a.x[:nx], b.x[:nx], a.out[:n], b.out[:n]

    def rel(u, v):
        if not u.size:
            return 0.0
        scale = np.maximum(np.max(np.abs(u), axis=0), 1e-300)
        return float(np.max(np.abs(u - v) / scale))

    return {
        "max_abs_dx": float(np.max(np.abs(ax - bx))) if ax.size else 0.0,
        "max_rel_dx": rel(ax, bx),
        "max_abs_du": float(np.max(np.abs(au - bu))) if au.size else 0.0,
        "max_rel_du": rel(au, bu),
        "bit_identical": bool(np.array_equal(ax, bx) and np.array_equal(au, bu)),
    }
