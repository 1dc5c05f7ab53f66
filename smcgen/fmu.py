"""``smcgen fmu``: an FMI 2.0 co-simulation unit (``.fmu``) of a law, for Simulink, Modelica tools and FMPy.

The unit holds ``modelDescription.xml`` (the law's inputs, outputs and tunable parameters with
units, start values, descriptions and ranges; structural options and header notes under
``VendorAnnotations``), ``sources/`` (the law's generated C and the FMI wrapper, so another
platform can rebuild it) and ``binaries/linux64/<law>.so`` built with the host compiler and the
flags of the verified C (:data:`smcgen.cbuild.compiler.EXACT_FLAGS`).  The C is the C
``smcgen generate LAW`` writes with the same ``--precision``, ``--params`` and ``--set``, under the
same policy (a law whose required condition fails is refused, exit 3).  Why FMI 2.0 and how the
step status maps to FMI status: :mod:`smcgen.codegen.fmu`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from .cbuild.compiler import EXACT_FLAGS, FLOAT_FLAGS, OPT_FLAGS, STRICT_FLAGS, compile_c, find_compiler
from .codegen.fmu import binary_path, fmu_archive, fmu_sources, fmu_spec
from .codegen.generate import law_sources, write_files
from .core.params import SmcgenError
from .core.simulate import SimResult
from .core.tables import dump_json
from .pipeline.generate import defaults_doc, law_notes
from .pipeline.params import add_arguments as add_param_arguments
from .pipeline.params import law_overrides, parse_sets
from .pipeline.registry import find_law

__all__ = ["FmuBuild", "unit_files", "law_unit_files", "write_fmu", "write_unit", "FmuRun", "FmuInstance", "run_fmu",
           "cmd_fmu", "add_command"]


@dataclass
class FmuBuild:
    """One written unit.

    Attributes
    ----------
    path : Path
        The ``.fmu`` file.
    model_identifier : str
        FMI ``modelIdentifier`` (the law's C prefix).
    guid : str
        The unit's GUID.
    ts : float
        Communication step (the law's sample time) [s].
    files : list of str
        Paths inside the unit.
    variables : dict
        Count of variables by kind (inputs, outputs, parameters, ...).
    """

    path: Path
    model_identifier: str
    guid: str
    ts: float
    files: list[str]
    variables: dict

    def as_dict(self) -> dict:
        """Plain data (``--json``)."""
        return {"fmu": str(self.path), "model_identifier": self.model_identifier, "guid": self.guid, "Ts": self.ts,
                "files": self.files, "variables": self.variables}


def unit_files(key: str, precision: str = "double", params: str | Path | None = None, sets: dict | None = None,
               allow_unverified: bool = False) -> tuple[dict[str, str | bytes], object]:
    """``({path inside the unit: content}, FmuSpec)`` of law ``key``'s unit, binary included.

    Parameters
    ----------
    key : str
        Law name (``smcgen list``).
    precision : {"double", "float"}
        Real type of the law's C.
    params : path, optional
        Parameter file whose values become the unit's defaults (start values).
    sets : dict, optional
        ``--set`` values on top of ``params``.
    allow_unverified : bool, optional
        Build although a required condition fails (the model description's notes say so).
    """
    case, entry = find_law(key)
    return law_unit_files(case, case.with_plant(entry.factory()), precision, params, sets,
                          allow_unverified or entry.allow_unverified)


def law_unit_files(case, law, precision: str = "double", params: str | Path | None = None, sets: dict | None = None,
                   allow_unverified: bool = False) -> tuple[dict[str, str | bytes], object]:
    """:func:`unit_files` of a built law of case study ``case`` (e.g. a scene's law with its structural options).

    Parameters
    ----------
    case : CaseStudy
        The law's case study.
    law : Law
        The law (with its plant).
    precision, params, sets, allow_unverified
        As :func:`unit_files`.
    """
    if precision not in ("double", "float"):
        raise SmcgenError(f"--precision {precision!r} violates precision in ('double', 'float')")
    ov = law_overrides(law, params, sets or {})
    notes, psets = law_notes(law, ov, allow_unverified)
    values = law.resolve(psets)
    law_files = law_sources(law, precision, notes, defaults=psets or None, defaults_doc=defaults_doc(case, ov, sets)).files
    files: dict[str, str | bytes] = dict(fmu_sources(law, law_files, precision, values, notes))
    spec = fmu_spec(law, law_files, precision, values, notes)
    csrc = {Path(p).name: t for p, t in files.items() if p.startswith("sources/")}
    flags = [*OPT_FLAGS, *EXACT_FLAGS, *(FLOAT_FLAGS if precision == "float" else STRICT_FLAGS)]
    build = compile_c(find_compiler(), csrc, flags, "shared", ["-lm"], name=f"fmu_{spec.prefix}")
    files[binary_path(spec.prefix)] = build.output.read_bytes()
    return files, spec


def write_fmu(key: str, out_dir: str | Path = "fmu", precision: str = "double", params: str | Path | None = None,
              sets: dict | None = None, allow_unverified: bool = False) -> FmuBuild:
    """Write ``out_dir/<model identifier>.fmu`` for law ``key`` (atomically: a temporary name renamed into place).

    Parameters
    ----------
    key : str
        Law name.
    out_dir : path
        Output folder (created if missing).
    precision : {"double", "float"}
        Real type of the law's C.
    params : path, optional
        Parameter file (``--params``).
    sets : dict, optional
        ``--set`` values.
    allow_unverified : bool, optional
        Build although a required condition fails.
    """
    return write_unit(*unit_files(key, precision, params, sets, allow_unverified), out_dir)


def write_unit(files: dict, spec, out_dir: str | Path) -> FmuBuild:
    """Write the unit of :func:`unit_files` / :func:`law_unit_files` as ``out_dir/<model identifier>.fmu``.

    Parameters
    ----------
    files : dict
        ``{path inside the unit: content}``.
    spec : FmuSpec
        Its spec.
    out_dir : path
        Output folder (created if missing).
    """
    path = write_files({f"{spec.prefix}.fmu": fmu_archive(files)}, out_dir)[0]  # atomic, refuses a folder that is a file
    kinds: dict[str, int] = {}
    for v in spec.variables:
        kinds[v.kind] = kinds.get(v.kind, 0) + 1
    return FmuBuild(path, spec.prefix, spec.guid, float(spec.ts), sorted(files), kinds)


@dataclass
class FmuRun:
    """A closed loop run with a unit: the result and what the unit said.

    Attributes
    ----------
    result : SimResult
        States, measurements and the unit's outputs per sample (``label`` ``"fmu"``).
    status : numpy.ndarray
        The unit's ``status`` output after every step (the law's step status).
    fmi_status : list of str
        The FMI status of every ``fmi2DoStep`` (``"OK"``, ``"WARNING"``, ``"ERROR"``, ...).
    log : list of tuple
        ``(FMI status, category, message)`` of every message the unit logged.
    """

    result: SimResult
    status: np.ndarray
    fmi_status: list[str]
    log: list[tuple[str, str, str]] = field(default_factory=list)


FMI_STATUS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


class FmuInstance:
    """One instance of a unit loaded with FMPy (an optional dependency: ``pip install fmpy``), by variable name.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    name : str, optional
        Instance name.

    Attributes
    ----------
    log : list of tuple
        ``(FMI status, category, message)`` of every message the unit logged.
    """

    def __init__(self, path: str | Path, name: str = "smcgen"):
        try:
            from fmpy import extract, read_model_description
            from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
            from fmpy.fmi2 import calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, free
        except ImportError:
            raise SmcgenError("running an FMU needs FMPy: pip install fmpy") from None
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[str, str, str]] = []

        def logger(component, instance, status, category, message):
            self.log.append((FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status),
                             category.decode("utf-8", "replace"), message.decode("utf-8", "replace")))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(logger)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb)
        self.ts = float(self.md.defaultExperiment.stepSize)

    def refs(self, names) -> list[int]:
        """Value references of ``names`` (an unknown name: a one-line error naming it)."""
        out = []
        for n in names:
            if n not in self.vr:
                raise SmcgenError(f"the unit {self.md.modelName} has no variable {n!r}")
            out.append(self.vr[n])
        return out

    def set(self, values: dict) -> None:
        """Set Real variables by name (``{name: value}``)."""
        if values:
            self.fmu.setReal(self.refs(values), [float(v) for v in values.values()])

    def get(self, names) -> list[float]:
        """Real variables by name."""
        return list(self.fmu.getReal(self.refs(names))) if names else []

    def start(self, t0: float = 0.0, values: dict | None = None) -> None:
        """Set up the experiment at ``t0``, set ``values`` in initialisation mode and leave it."""
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        self.set(values or {})
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float | None = None) -> str:
        """One ``fmi2DoStep`` at ``t`` (step ``h``, default the unit's ``Ts``); the FMI status's name."""
        from fmpy.fmi1 import FMICallException
        try:
            st = self.fmu.fmi2DoStep(self.fmu.component, float(t), float(self.ts if h is None else h), 1)
        except FMICallException as exc:
            st = exc.status
        return FMI_STATUS[st] if 0 <= st < len(FMI_STATUS) else str(st)

    def status(self) -> int:
        """The unit's ``status`` output (the last step's law status)."""
        return int(self.fmu.getInteger([self.vr["status"]])[0])

    def close(self) -> None:
        """Terminate and free the instance."""
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def run_fmu(path: str | Path, cl) -> FmuRun:
    """Run the closed loop ``cl`` with the unit at ``path`` as the law and the Python plant (CasADi).

    At every sample the plant's measurement ``y_k = h(x_k)`` (plus the loop's measurement noise) and
    the scene's exogenous signals are set as the unit's inputs, one ``fmi2DoStep`` of ``Ts`` runs the
    law, its first ``n_control`` outputs drive the plant's RK4 step (:meth:`Plant.discretize`).  The
    loop's parameter values and input ranges are set through the FMI interface in initialisation
    mode.  A step with a non-OK status is recorded and the loop goes on (the unit holds its outputs).

    Parameters
    ----------
    path : path
        The ``.fmu`` of ``cl.law``.
    cl : ClosedLoop
        The loop (:class:`smcgen.core.simulate.ClosedLoop`); its law memory must start from the
        law's init.
    """
    law, plant = cl.law, cl.plant
    if not np.array_equal(cl.z0, law.initial_state(cl.values)):
        raise SmcgenError(f"closed loop {law.name}: the unit starts from <law>_init; this loop sets its own law memory")
    inst = FmuInstance(path)
    in_names = [s.name for s in law.inputs]
    out_names = [s.name for s in law.outputs]
    values = {n: cl.values[n] for n in law.params.names}
    values.update({f"in_min.{n}": lo for n, lo in zip(in_names, cl.in_min)})
    values.update({f"in_max.{n}": hi for n, hi in zip(in_names, cl.in_max)})
    F = plant.discretize(law.Ts, cl.n_sub)
    h = plant.h
    # one CasADi call per sample: the RK4 step and the next measurement
    xs, us, ds, ths = (ca.MX.sym(n, F.size1_in(i)) for i, n in enumerate(("x", "u", "d", "th")))
    xn = F(xs, us, ds, ths)
    G = ca.Function("plant_step", [xs, us, ds, ths], [xn, h(xn, ths)])
    in_refs, out_refs = inst.refs(in_names), inst.refs(out_names)
    N = cl.N
    X = np.empty((N + 1, plant.nx))
    Y = np.empty((N, plant.ny))
    OUT = np.empty((N, law.nout))
    ST = np.zeros(N, dtype=int)
    fmi = []
    X[0] = cl.x0
    t0 = time.perf_counter()
    try:
        inst.start(cl.t0, values)
        y_next = np.array(h(X[0], cl.theta), dtype=float).ravel()
        for k in range(N):
            y = y_next
            if cl.y_noise is not None:
                y = y + cl.y_noise[k]
            Y[k] = y
            w = [cl.exo[k, j] if kind == "exo" else y[j] for kind, j in cl.sources]
            inst.fmu.setReal(in_refs, w)
            fmi.append(inst.step(float(cl.t[k])))
            ST[k] = inst.status()
            OUT[k] = inst.fmu.getReal(out_refs)
            xn, yn = G(X[k], OUT[k, : law.n_control], cl.dist[k], cl.theta)
            X[k + 1] = np.array(xn, dtype=float).ravel()
            y_next = np.array(yn, dtype=float).ravel()
    finally:
        inst.close()
    bad = np.flatnonzero(ST != 0)
    res = SimResult(cl.t, X, Y, OUT, [s.name for s in plant.states], out_names, [s.name for s in plant.outputs],
                    time.perf_counter() - t0, int(ST[bad[0]]) if bad.size else 0, "fmu", dict(cl.exo_dict),
                    dist=cl.dist, dist_names=[s.name for s in plant.disturbances])
    return FmuRun(res, ST, fmi, inst.log)


def cmd_fmu(args) -> int:
    """``smcgen fmu``: write the law's FMI unit and print what it holds (exit 0)."""
    b = write_fmu(args.law, args.out, args.precision, args.params, parse_sets(args.set), args.allow_unverified)
    if args.json:
        print(dump_json(b.as_dict()))
    elif not args.quiet:
        v = b.variables
        print(f"{b.path}  (FMI 2.0 co-simulation, modelIdentifier {b.model_identifier}, step Ts = {b.ts!r} s; "
              f"{v.get('input', 0)} inputs, {v.get('output', 0)} outputs + status, {v.get('parameter', 0)} parameters, "
              f"{v.get('in_min', 0) + v.get('in_max', 0)} input-range parameters)")
    return 0


def add_command(add) -> None:
    """Register ``smcgen fmu`` and its arguments with the command-line parser (``add`` makes a subparser)."""
    sp = add("fmu", "write an FMI 2.0 co-simulation unit (.fmu) of a law: model description, the law's C wrapped in the "
                    "FMI API, its sources and a linux64 binary built with the host compiler")
    sp.add_argument("law", help="law name (see 'smcgen list')")
    sp.add_argument("--out", default="fmu", help="output folder (default: fmu); writes OUT/<law>.fmu (float: <law>_f32.fmu)")
    sp.add_argument("--precision", choices=("double", "float"), default="double",
                    help="real type of the law's C (float: <law>_f32, float32 arithmetic, double FMI variables)")
    add_param_arguments(sp, "parameter default (start value) of the unit, checked against the conditions "
                            "(repeatable; wins over --params)")
    sp.add_argument("--allow-unverified", action="store_true", help="build even if a required condition fails "
                                                                    "(recorded in the model description)")
    sp.set_defaults(func=cmd_fmu)
