"""Compiled closed loops: the generated C law and the generated C plant in one C loop.

:func:`run_c` runs a :class:`smcgen.core.simulate.ClosedLoop` with the generated C (law, RK4 plant
and the loop itself compiled into one shared library, called through ctypes); its
:class:`~smcgen.core.simulate.SimResult` can be compared sample by sample with the reference
(:meth:`~smcgen.core.simulate.ClosedLoop.run_reference`).

The library depends only on the loop's *structure* -- the law's step graph, the plant's dynamics,
which law inputs are exogenous, the RK4 sub-steps -- never on its numbers (parameters, initial
state, signals are arguments).  :func:`compiled` therefore builds it once per structure (and the
compiler cache in :mod:`smcgen.cbuild.compiler` keeps it across processes), so sweeps and tuning runs
of one law share one library.  The C loop keeps no global state and ctypes releases the GIL, so
loops of one library run in parallel threads.
"""
from __future__ import annotations

import ctypes
import threading
import time

import numpy as np

from smcgen.core.simulate import ClosedLoop, SimResult

from smcgen.codegen.generate import closed_loop_source, law_prefix, law_sources, plant_sources

from .compiler import EXACT_FLAGS, FLOAT_FLAGS, OPT_FLAGS, STRICT_FLAGS, compile_c, compile_shared, find_compiler
from .firmware import driver_sources

__all__ = [
    "CLawInstance", "CompiledLoop", "c_law_instance", "compiled", "run_c", "run_driver", "structure_key"
]

_DP = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


class CompiledLoop:
    """The shared library of one closed-loop structure and the calls into it.

    Parameters
    ----------
    cl : ClosedLoop
        Any loop of the structure; :meth:`run` accepts every loop with the same law, plant, exogenous
        inputs and sub-steps.
    """

    def __init__(self, cl: ClosedLoop):
        self.law, self.plant, self.exo_names, self.n_sub = cl.law, cl.plant, list(cl.exo_names), cl.n_sub
        self.key = structure_key(cl)
        files = dict(law_sources(cl.law).files)
        files.update(plant_sources(cl.plant, cl.law.Ts, cl.n_sub).files)
        self.noise = cl.y_noise is not None
        files["closed_loop.c"] = closed_loop_source(cl.law, cl.plant, self.exo_names, noise=self.noise)
        self.path = compile_shared(files, f"cl_{cl.law.name}_{cl.plant.name}{'_noise' if self.noise else ''}")
        lib = ctypes.CDLL(str(self.path))
        lib.smcgen_closed_loop.argtypes = [_DP, ctypes.c_void_p, _DP, _DP, _DP, _DP, ctypes.c_long, _DP, _DP, _DP]
        lib.smcgen_closed_loop.restype = ctypes.c_int
        lib.smcgen_law_step.argtypes = [ctypes.c_void_p, _DP, _DP, _DP]
        lib.smcgen_law_step.restype = ctypes.c_int
        lib.smcgen_state_size.argtypes = []
        lib.smcgen_state_size.restype = ctypes.c_long
        lib.smcgen_law_init.argtypes = [ctypes.c_void_p, _DP]
        lib.smcgen_law_init.restype = None
        lib.smcgen_state_set.argtypes = [ctypes.c_void_p, _DP]
        lib.smcgen_state_set.restype = None
        lib.smcgen_state_get.argtypes = [ctypes.c_void_p, _DP]
        lib.smcgen_state_get.restype = None
        self.lib = lib

    def _check(self, cl: ClosedLoop) -> None:
        if structure_key(cl) != self.key:
            raise ValueError(f"closed loop {cl.law.name}/{cl.plant.name} does not have the structure this library was built for")

    @staticmethod
    def params(cl: ClosedLoop) -> np.ndarray:
        """The flat parameter values the library takes: the law's parameters, then the lowest and the
        highest accepted value of each input (``cl.in_min``, ``cl.in_max``)."""
        return np.ascontiguousarray(np.concatenate([cl.p, cl.in_min, cl.in_max]), dtype=float)

    def state(self, cl: ClosedLoop, z=None) -> np.ndarray:
        """A fresh ``<law>_state_t`` (8-byte aligned buffer) for ``cl``: ``<law>_init(st, p)``, then
        ``z`` loaded into it when given (or when the loop's ``z0`` differs from the law's init)."""
        lib = self.lib
        nbytes = int(lib.smcgen_state_size())
        st = np.zeros((nbytes + 7) // 8, dtype=np.float64)
        p = self.params(cl)
        lib.smcgen_law_init(st.ctypes.data, _ptr(p))
        if z is None and not np.array_equal(cl.z0, cl.law.initial_state(cl.values)):
            z = cl.z0
        if z is not None:
            z = np.ascontiguousarray(np.asarray(z, dtype=float).reshape(cl.law.nz))
            lib.smcgen_state_set(st.ctypes.data, _ptr(z))
        return st

    def state_z(self, st: np.ndarray) -> np.ndarray:
        """The flat law memory (the Python reference's ``z``) of a C state buffer."""
        z = np.zeros(max(self.law.nz, 1))
        self.lib.smcgen_state_get(st.ctypes.data, _ptr(z))
        return z[: self.law.nz]

    def run(self, cl: ClosedLoop) -> SimResult:
        """Run ``cl`` (a loop of this structure) in C; same layout as ``cl.run_reference()``."""
        self._check(cl)
        t0 = time.perf_counter()
        st = self.state(cl)
        p = self.params(cl)
        X = np.zeros((cl.N + 1, self.plant.nx))
        OUT = np.zeros((cl.N, self.law.nout))
        Y = np.zeros((cl.N, self.plant.ny))
        W = cl.exo_columns
        exo = np.ascontiguousarray(W if W.size else np.zeros((cl.N, 1)))
        dist = np.ascontiguousarray(cl.dist if cl.dist.size else np.zeros((cl.N, 1)))
        th = np.ascontiguousarray(cl.theta if cl.theta.size else np.zeros(1))
        status = self.lib.smcgen_closed_loop(_ptr(np.ascontiguousarray(cl.x0)), st.ctypes.data, _ptr(p), _ptr(th), _ptr(exo),
                                             _ptr(dist), cl.N, _ptr(X), _ptr(OUT), _ptr(Y))
        res = cl._result(X, np.hstack([Y, OUT]), time.perf_counter() - t0, int(status), "generated C")
        res.z_final = self.state_z(st)
        return res


def structure_key(cl: ClosedLoop) -> tuple:
    """What the compiled library of ``cl`` depends on: the law (class, name, Ts, structural options),
    the plant (class, name), the exogenous inputs, the RK4 sub-steps and whether measurement noise
    is added.  Laws and plants are
    deterministic functions of these, so two loops with equal keys run on one library."""
    law, plant = cl.law, cl.plant
    opts = repr(sorted((k, repr(v)) for k, v in law.options.items()))
    return (type(law).__module__, type(law).__qualname__, law.name, repr(law.Ts), opts,
            type(plant).__module__, type(plant).__qualname__, plant.name, tuple(cl.exo_names), cl.n_sub,
            cl.y_noise is not None)


_LIBS: dict[tuple, CompiledLoop] = {}
_LOCK = threading.Lock()


def compiled(cl: ClosedLoop) -> CompiledLoop:
    """The :class:`CompiledLoop` of ``cl``'s structure (:func:`structure_key`) and the compiler command
    (``$CC``), built once per process."""
    key = (find_compiler(),) + structure_key(cl)
    with _LOCK:
        hit = _LIBS.get(key)
    if hit is not None:
        return hit
    built = CompiledLoop(cl)
    with _LOCK:
        return _LIBS.setdefault(key, built)


def run_c(cl: ClosedLoop) -> SimResult:
    """Run ``cl`` with the generated C (law, plant and loop compiled together)."""
    return compiled(cl).run(cl)


class CLawInstance:
    """The generated C law of a :class:`CompiledLoop`, stepped one sample at a time from Python.

    The same interface as :class:`smcgen.core.law.LawInstance` (the Python reference): :meth:`step`
    takes the inputs by name and returns the outputs by name, :attr:`status` is the C step's return
    code, :meth:`reset` calls ``<law>_init``.  Each instance has its own C state struct.
    """

    def __init__(self, loop: CompiledLoop, values, input_ranges=None):
        self.loop, self.law = loop, loop.law
        self.values = dict(values)
        lo, hi = self.law.input_bounds(input_ranges)
        # the library's flat parameters: the law's, then the accepted range of each input (smcgen_params)
        self.p = np.ascontiguousarray(np.concatenate([self.law.pvec(self.values), lo, hi]), dtype=float)
        self.reset()

    def reset(self) -> None:
        """``<law>_init``: the law memory at its initial values, held outputs zero."""
        lib = self.loop.lib
        nbytes = int(lib.smcgen_state_size())
        self._st = np.zeros((nbytes + 7) // 8, dtype=np.float64)
        lib.smcgen_law_init(self._st.ctypes.data, _ptr(self.p))
        self.status = 0

    @property
    def z(self) -> np.ndarray:
        """The law memory in the reference's flat order."""
        return self.loop.state_z(self._st)

    def step(self, **inputs: float) -> dict[str, float]:
        """One C step; inputs by name (every input of the law), outputs by name."""
        names = [s.name for s in self.law.inputs]
        if set(inputs) != set(names):
            raise ValueError(f"{self.law.title}: step needs inputs {names}, got {sorted(inputs)}")
        return self.step_vector([float(inputs[n]) for n in names])

    def step_vector(self, w) -> dict[str, float]:
        """One C step on the input vector ``w`` (inputs in declaration order)."""
        w = np.ascontiguousarray(np.asarray(w, dtype=float).reshape(self.law.nw) if self.law.nw else np.zeros(1))
        out = np.zeros(max(self.law.nout, 1))
        self.status = int(self.loop.lib.smcgen_law_step(self._st.ctypes.data, _ptr(self.p), _ptr(w), _ptr(out)))
        return {s.name: float(v) for s, v in zip(self.law.outputs, out)}


def c_law_instance(cl: ClosedLoop, values=None) -> CLawInstance:
    """The generated C law of ``cl``'s structure as a stepper (parameters: ``values`` or ``cl``'s)."""
    return CLawInstance(compiled(cl), cl.values if values is None else cl.law.resolve(values))


def run_driver(cl: ClosedLoop, precision: str = "float") -> SimResult:
    """Run ``cl`` with the law's generated C in ``precision`` and the plant in double.

    The test driver of :func:`smcgen.cbuild.firmware.driver_sources` (the law only through its
    generated API), compiled with the strict flags of that precision (:data:`FLOAT_FLAGS` for float,
    :data:`STRICT_FLAGS` for double) plus :data:`OPT_FLAGS` and :data:`EXACT_FLAGS`; the result's
    ``status`` is the first non-zero step status (0 if none) and ``status_per_step`` every step's.
    """
    law = cl.law
    files = driver_sources(law, law_sources(law, precision).files, precision, closed_loop=cl)
    flags = [*OPT_FLAGS, *EXACT_FLAGS, *(FLOAT_FLAGS if precision == "float" else STRICT_FLAGS)]
    b = compile_c(find_compiler(), files, flags, "shared", ["-lm"], name=f"drv_{law_prefix(law, precision)}")
    lib = ctypes.CDLL(str(b.output))
    N = cl.N
    X = np.zeros((N + 1, cl.plant.nx))
    OUT = np.zeros((N, max(law.nout, 1)))
    ST = np.zeros(N, dtype=np.intc)
    exo = np.ascontiguousarray(cl.exo if cl.exo.size else np.zeros((N, 1)))
    dist = np.ascontiguousarray(cl.dist if cl.dist.size else np.zeros((N, 1)))
    p = CompiledLoop.params(cl)  # the law's parameters, then the loop's input ranges
    th = np.ascontiguousarray(cl.theta if cl.theta.size else np.zeros(1))
    if cl.y_noise is not None:
        raise ValueError(f"closed loop {law.name}: the test driver runs loops without measurement noise (y_noise)")
    if not np.array_equal(cl.z0, law.initial_state(cl.values)):
        raise ValueError(f"closed loop {law.name}: the driver starts from <law>_init; this loop sets its own law memory")
    t0 = time.perf_counter()
    lib.smcgen_fw_closed_loop(_ptr(np.ascontiguousarray(cl.x0, dtype=float)), _ptr(p), _ptr(th), _ptr(exo), _ptr(dist),
                              ctypes.c_long(N), _ptr(X), _ptr(OUT), ST.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
    wall = time.perf_counter() - t0
    Y = np.array(cl.plant.h.map(N)(X[:-1].T, cl.theta)).reshape(cl.plant.ny, N).T
    bad = np.flatnonzero(ST != 0)
    res = cl._result(X, np.hstack([Y, OUT[:, : law.nout]]), wall, int(ST[bad[0]]) if bad.size else 0, f"generated C ({precision})")
    res.status_per_step = ST
    return res
