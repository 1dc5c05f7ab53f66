"""Continuous-time symbolic plants ``xdot = f(x, u, d, theta)``, ``y = h(x, theta)``.

A plant is a subclass of :class:`Plant` in a file of ``models/``.  It names its states, control
inputs, exogenous disturbance inputs, measured outputs and parameters (with units, defaults and
valid ranges) and writes :meth:`Plant.dynamics` / :meth:`Plant.output` with CasADi SX.

Sampled-data simulation integrates the plant between controller samples with the fixed-step
classical Runge-Kutta method (RK4), ``n_sub`` sub-steps per sample, the control input and the
disturbance held constant over the sample (zero-order hold).  The integrator is itself a CasADi
function, so the Python reference and the generated C integrate with the same operations.
"""
from __future__ import annotations

from functools import cached_property
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from smcgen.core import display
from smcgen.core.decoupling import analyse_decoupling
from smcgen.core.params import ParamSet, SmcgenError
from smcgen.core.symbolic import Signal, Vars, param_symbols, symbols

__all__ = ["Plant"]


class Plant:
    """Base class of every plant (a file in ``models/``): ``xdot = f(x, u, d, theta)``, ``y = h(x, theta)``.

    A plant sets the class attributes below and writes :meth:`dynamics` (and :meth:`output` when
    the outputs are not states of the same names).

    Attributes
    ----------
    name : str
        C identifier of the plant.
    title, source : str
        Its name and where its model comes from.
    states, inputs, disturbances, outputs : sequence of Signal
        State, control input, exogenous disturbance and measured output signals.
    x0 : sequence of float
        Nominal initial state.
    d_nominal : sequence of float
        Nominal disturbance values.
    params : ParamSet
        Physical parameters ``theta``.

    Examples
    --------
    A cart on a frictionless track, pushed by a force: ``p' = v``, ``v' = F / m``.

    >>> import casadi as ca
    >>> from smcgen.core import Param, ParamSet, Plant, Signal, positive
    >>> class Cart(Plant):
    ...     name = "cart"
    ...     states = (Signal("p", "m", "position"), Signal("v", "m/s", "speed"))
    ...     x0 = (0.0, 0.0)
    ...     inputs = (Signal("F", "N", "push"),)
    ...     outputs = (Signal("p", "m", "measured position"),)
    ...     params = ParamSet([Param("m", 2.0, unit="kg", doc="mass", conditions=(positive(),))])
    ...     def dynamics(self, x, u, d, th):
    ...         return ca.vertcat(x.v, u.F / th.m)
    >>> cart = Cart()
    >>> cart.nx, cart.nu, cart.ny
    (2, 1, 1)
    >>> print(cart.f([0.0, 1.0], [4.0], [], cart.theta()))
    [1, 2]

    One sample of 0.1 s from rest under F = 4 N (RK4 is exact here): ``p = F Ts^2 / (2 m)``, ``v = F Ts / m``.

    >>> print(cart.discretize(0.1)([0.0, 0.0], [4.0], [], cart.theta()))
    [0.01, 0.2]
    """

    name: str = "plant"
    title: str = "plant"
    source: str = ""
    states: Sequence[Signal] = ()
    x0: Sequence[float] = ()
    inputs: Sequence[Signal] = ()
    disturbances: Sequence[Signal] = ()
    d_nominal: Sequence[float] = ()
    outputs: Sequence[Signal] = ()
    params: ParamSet = ParamSet()

    # --- to be written by a plant -------------------------------------------------------------
    def dynamics(self, x: Vars, u: Vars, d: Vars, th: Vars) -> ca.SX:  # pragma: no cover
        """``xdot`` as CasADi SX (one entry per state, in order).

        Parameters
        ----------
        x, u, d : Vars
            States, control inputs and disturbances by name.
        th : Vars
            Parameters by name.
        """
        raise NotImplementedError

    def output(self, x: Vars, th: Vars) -> ca.SX:
        """The measured outputs ``y``; default: every output is the state of the same name.

        Parameters
        ----------
        x : Vars
            States by name.
        th : Vars
            Parameters by name.
        """
        return ca.vertcat(*[x[s.name] for s in self.outputs])

    # --- derived ------------------------------------------------------------------------------
    @property
    def nx(self) -> int:
        """Number of states."""
        return sum(s.size for s in self.states)

    @property
    def nu(self) -> int:
        """Number of control inputs."""
        return sum(s.size for s in self.inputs)

    @property
    def nd(self) -> int:
        """Number of disturbances."""
        return sum(s.size for s in self.disturbances)

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return sum(s.size for s in self.outputs)

    def _syms(self):
        xv, x = symbols("x", self.states)
        uv, u = symbols("u", self.inputs)
        dv, d = symbols("d", self.disturbances) if self.disturbances else (ca.SX(0, 1), Vars({}))
        tv, th = param_symbols("theta", self.params.names)
        return xv, x, uv, u, dv, d, tv, th

    @cached_property
    def f(self) -> ca.Function:
        """``xdot = f(x, u, d, theta)``."""
        xv, x, uv, u, dv, d, tv, th = self._syms()
        xdot = ca.vertcat(self.dynamics(x, u, d, th))
        if xdot.shape != (self.nx, 1):
            raise SmcgenError(f"plant {self.name}: dynamics returned shape {xdot.shape}, expected ({self.nx}, 1)")
        return ca.Function(f"{self.name}_f", [xv, uv, dv, tv], [xdot], ["x", "u", "d", "theta"], ["xdot"])

    @cached_property
    def h(self) -> ca.Function:
        """``y = h(x, theta)``."""
        xv, x, _, _, _, _, tv, th = self._syms()
        y = ca.vertcat(self.output(x, th))
        if y.shape != (self.ny, 1):
            raise SmcgenError(f"plant {self.name}: output returned shape {y.shape}, expected ({self.ny}, 1)")
        return ca.Function(f"{self.name}_h", [xv, tv], [y], ["x", "theta"], ["y"])

    def discretize(self, Ts: float, n_sub: int = 4) -> ca.Function:
        """One sample of RK4 with ``n_sub`` sub-steps: ``x_next = F(x, u, d, theta)`` (u and d held).

        Parameters
        ----------
        Ts : float
            Sample time [s].
        n_sub : int, optional
            RK4 sub-steps per sample.
        """
        if not (Ts > 0 and np.isfinite(Ts)):
            raise SmcgenError(f"plant {self.name}: Ts = {Ts!r} violates Ts > 0 (sampled-data integration)")
        if int(n_sub) != n_sub or n_sub < 1:
            raise SmcgenError(f"plant {self.name}: n_sub = {n_sub!r} violates n_sub positive integer")
        xv = ca.SX.sym("x", self.nx)
        uv = ca.SX.sym("u", self.nu)
        dv = ca.SX.sym("d", self.nd)
        tv = ca.SX.sym("theta", len(self.params))
        h = Ts / n_sub
        xk = xv
        for _ in range(int(n_sub)):
            k1 = self.f(xk, uv, dv, tv)
            k2 = self.f(xk + (h / 2) * k1, uv, dv, tv)
            k3 = self.f(xk + (h / 2) * k2, uv, dv, tv)
            k4 = self.f(xk + h * k3, uv, dv, tv)
            xk = xk + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function(f"{self.name}_rk4", [xv, uv, dv, tv], [xk], ["x", "u", "d", "theta"], ["x_next"])

    def theta(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The parameter vector: the defaults with ``overrides``, every value checked.

        Parameters
        ----------
        overrides : mapping, optional
            ``{name: value}``.
        """
        vals = self.params.resolve(f"plant {self.name}", overrides)
        return np.array(self.params.vector(vals), dtype=float)

    def decoupling(self):
        """The plant's inverse-system decoupling analysis (:func:`smcgen.core.decoupling.analyse_decoupling`)."""
        return analyse_decoupling(self)

    def _repr_html_(self) -> str:
        """Notebook display: signals, parameters and the decoupling analysis (relative degrees, decoupling matrix, inverse map)."""
        return display.plant_html(self, self.decoupling())

    def _repr_markdown_(self) -> str:
        """Notebook display as Markdown (the decoupling analysis)."""
        return self.decoupling()._repr_markdown_()

    def describe(self) -> dict:
        """The plant's identity and signals as plain data."""
        return {
            "name": self.name,
            "title": self.title,
            "source": self.source,
            "states": [s.__dict__ for s in self.states],
            "inputs": [s.__dict__ for s in self.inputs],
            "disturbances": [s.__dict__ for s in self.disturbances],
            "outputs": [s.__dict__ for s in self.outputs],
        }
