"""Your own plants and laws, from a Python file of yours (``smcgen --model FILE ...``).

The file is loaded by path (never installed) under a private module name; while it loads, its
folder is first on ``sys.path``, as Python does for a script, so it can import a module of yours
that sits beside it (``from mylaws import MyPI``).  Laws are built lazily: listing a model file
constructs its laws (names, titles, inputs) but builds no step graph; an error in a law's
``define()`` surfaces, as one line naming the file and the law, when the law is first used.
What smcgen looks for in the file:

``CASE``
    a :class:`~smcgen.core.case.CaseStudy` instance: used as it is (full control).

otherwise a user case study is built around

a ``Plant`` subclass (required, exactly one, or name the one to use with ``PLANT = MyPlant``),
``LAWS`` (optional)
    a list of laws: :class:`~smcgen.core.law.Law` instances (e.g. a configured bundled law such as
    :class:`smcgen.laws.tde_sliding_mode.TDESlidingMode`), ``Law`` subclasses or callables
    ``f(Ts) -> Law``; default: every ``Law`` subclass defined in the file, built with ``TS``;
``TS`` (default 1e-3 s), ``HORIZON`` (default 2 s), ``N_SUB`` (default 4 RK4 sub-steps per sample),
``SCENARIOS`` (optional)
    a list of :class:`~smcgen.core.case.Scenario`, or a function ``scenario(law) -> ClosedLoop``
    (one scene ``custom``); default: two reference-tracking scenes ``step`` and ``sine`` for a plant
    with one output (any name, say ``y``) and laws whose inputs are ``y``, ``y_ref``, ``y_ref_dot``
    (and ``y_ref_ddot``), centred on the operating point ``y_op`` (``OPERATING_POINT``, default the
    output at ``x0``): ``y_op + STEP`` and ``y_op + A sin(2 pi f t)``; ``STEP = 1.0`` and
    ``SINE = (amplitude, frequency in Hz)`` set the references;
``DISTURBANCE`` (optional)
    the disturbance of the generic scenes instead of the plant's constant ``d_nominal``: a function
    ``f(t) -> value`` (one value per disturbance), a table ``[(t, value), ...]`` (linear
    interpolation, held beyond its ends), or ``{disturbance name: function, table or number}``
    (see :func:`disturbance_profile`);
``EXPECTED_FAILURES`` (optional)
    ``{law name: {condition name: reason}}``: conditions the pytest plugin
    (:mod:`smcgen.pytest_plugin`) expects to fail (reported as xfail, an error if they pass);
``FLOAT_BOUND`` (optional)
    the bound the pytest plugin (and ``smcgen pil``) holds the float build's closed loop to: the
    largest float-vs-double difference of each plant state divided by that state's peak ``|x|``
    (:func:`smcgen.pipeline.verify.float_envelope`; default
    :data:`smcgen.pipeline.verify.FLOAT_ENVELOPE_BOUND`); a number, ``{law name: number}`` or
    ``{law name: {scene: number}}`` (see :func:`float_bound`).

Names that reach generated C are checked or sanitised here: law and plant names become C
identifiers (:func:`smcgen.util.c_identifier`), parameter names must already be C identifiers
(they are the fields of the generated parameter struct), titles and docs only reach C comments
through the generator's comment escaping.
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import sys
import traceback
import warnings
from pathlib import Path

import numpy as np

from smcgen.core.analysis import checked_conditions
from smcgen.core.case import CaseStudy, LawEntry, Scenario
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.plant import Plant
from smcgen.core.tables import Table
from smcgen.core.simulate import ClosedLoop
from smcgen.core.util import c_identifier, did_you_mean
from smcgen.pipeline.plots import time_panels
from smcgen.pipeline.trajectory import trajectory_check

__all__ = ["DEPRECATION_MESSAGE", "ModelFileError", "load_module", "UserCase", "disturbance_profile",
           "expected_failures", "float_bound", "law_conditions", "build_law", "load_case", "case_from_module"]

DEFAULT_TS = 1e-3
DEPRECATION_MESSAGE = r".* is deprecated and will be removed in the next release; use "  # smcgen's deprecated names
DEFAULT_HORIZON = 2.0


class ModelFileError(SmcgenError):
    """A model file that is missing, malformed or does not define what smcgen needs."""

    exit_code = 2


def _where(path: Path, exc: BaseException) -> str:
    """' (line N)' of the deepest frame of ``exc`` inside the user's file."""
    line = None
    for fr in traceback.extract_tb(exc.__traceback__):
        if Path(fr.filename).resolve() == path:
            line = fr.lineno
    return f" (line {line})" if line else ""


def load_module(path: str | Path):
    """Import a Python file by path under a private module name; every failure is one clear line."""
    p = Path(path).expanduser()
    if not p.exists():
        raise ModelFileError(f"model file {str(path)!r} does not exist; give the path of a .py file that defines a Plant subclass")
    if p.is_dir() or p.suffix != ".py":
        raise ModelFileError(f"model file {str(path)!r} is not a Python file (.py); give the path of a .py file that defines a Plant subclass")
    p = p.resolve()
    modname = "_smcgen_user_" + hashlib.sha256(str(p).encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(modname, p)
    if spec is None or spec.loader is None:  # pragma: no cover - a .py path always has a loader
        raise ModelFileError(f"model file {str(path)!r} cannot be loaded as a Python module")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    folder = str(p.parent)
    sys.path.insert(0, folder)  # modules beside the file import as they would for a script
    try:
        with warnings.catch_warnings():  # smcgen's own deprecations reach the user also from a file loaded by path
            warnings.filterwarnings("default", category=DeprecationWarning, message=DEPRECATION_MESSAGE)
            spec.loader.exec_module(mod)
    except SyntaxError as exc:
        sys.modules.pop(modname, None)
        raise ModelFileError(f"model file {p.name}: syntax error at line {exc.lineno}: {exc.msg}; fix the Python syntax") from None
    except SmcgenError as exc:
        sys.modules.pop(modname, None)
        raise type(exc)(f"model file {p.name}{_where(p, exc)}: {exc}") from None
    except ImportError as exc:
        sys.modules.pop(modname, None)
        raise ModelFileError(f"model file {p.name}{_where(p, exc)}: {exc}; install the module or fix the import") from None
    except Exception as exc:  # noqa: BLE001 - any error in user code becomes one line
        sys.modules.pop(modname, None)
        raise ModelFileError(f"model file {p.name}{_where(p, exc)}: {type(exc).__name__}: {exc}") from None
    finally:
        try:
            sys.path.remove(folder)
        except ValueError:  # the file removed it itself
            pass
    mod.__smcgen_path__ = p
    return mod


def _number(mod, name: str, default: float) -> float:
    v = getattr(mod, name, default)
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ModelFileError(f"model file {mod.__smcgen_path__.name}: {name} = {v!r} is not a number") from None


def _defined_here(mod, base):
    return [v for v in vars(mod).values() if isinstance(v, type) and issubclass(v, base) and v is not base
            and getattr(v, "__module__", None) == mod.__name__]


def _check_names(owner: str, pset, what: str, fname: str) -> None:
    for prm in pset:
        if c_identifier(prm.name) != prm.name:
            raise ModelFileError(f"model file {fname}: {owner}: {what} name {prm.name!r} is not a C identifier; "
                                 f"rename it to {c_identifier(prm.name)!r}")


def _user_call(fname: str, what: str, fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except SmcgenError as exc:
        msg = str(exc)  # a message that already starts with "law NAME:" is not prefixed twice
        raise type(exc)(f"model file {fname}: {msg if msg.startswith(what + ':') else what + ': ' + msg}") from None
    except Exception as exc:  # noqa: BLE001
        path = Path(fname)
        raise ModelFileError(f"model file {path.name}{_where(_PATHS.get(fname, path), exc)}: {what}: {type(exc).__name__}: {exc}") from None


_PATHS: dict[str, Path] = {}


class UserCase(CaseStudy):
    """A case study around a user's plant: generic tracking scenes, metrics table, plots."""

    def __init__(self, mod, plant: Plant, laws: list[Law], scenarios=None, key: str | None = None):
        self.module = mod
        self.path = mod.__smcgen_path__
        self.key = key
        self.title = f"{plant.title} (model file {self.path.name})"
        self.paper = getattr(mod, "__doc__", None) and mod.__doc__.strip().splitlines()[0] or f"user model {self.path.name}"
        self._plant = plant
        self._laws = {law.name: law for law in laws}
        self.horizon = _number(mod, "HORIZON", DEFAULT_HORIZON)
        self.n_sub = _number(mod, "N_SUB", 4)
        if self.n_sub < 1 or self.n_sub != int(self.n_sub):
            raise ModelFileError(f"model file {self.path.name}: N_SUB = {self.n_sub!r} violates N_SUB positive integer (RK4 sub-steps)")
        self.n_sub = int(self.n_sub)
        if not (np.isfinite(self.horizon) and self.horizon > 0):  # also for the file's own SCENARIOS, which may read it
            raise ModelFileError(f"model file {self.path.name}: HORIZON = {self.horizon!r} violates HORIZON > 0 (seconds)")
        self._scenarios = self._own_scenarios(scenarios) if scenarios is not None else self._generic_scenarios()

    def _own_scenarios(self, scenarios):
        """The file's own scenes, each checked and its ``make`` run as user code (one line on an error)."""
        fname, out = self.path.name, []
        for sc in scenarios:
            if not isinstance(sc, Scenario):
                raise ModelFileError(f"model file {fname}: SCENARIOS entry {sc!r} is not a smcgen.core.case.Scenario")
            for k in sc.laws:
                if k not in self._laws:
                    raise ModelFileError(f"model file {fname}: scene {sc.key} names law {k!r}{did_you_mean(k, list(self._laws))}; "
                                         f"laws: {', '.join(self._laws)}")

            def make(law, sc=sc):
                cl = _user_call(fname, f"scene {sc.key}: make({law.name})", sc.make, law)
                if not isinstance(cl, ClosedLoop):
                    raise ModelFileError(f"model file {fname}: scene {sc.key}: make({law.name}) returned {type(cl).__name__}, "
                                         "not a smcgen.core.simulate.ClosedLoop")
                return cl

            out.append(dataclasses.replace(sc, make=make))
        keys = [sc.key for sc in out]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ModelFileError(f"model file {fname}: two scenes are keyed {dup[0]!r}; give each scene its own key")
        return out

    # interface ---------------------------------------------------------------------------------
    def plants(self):
        return [self._plant]

    def law_entries(self):
        def factory(law):
            def make(**options):
                if options:
                    raise ModelFileError(f"model file {self.path.name}: a scene asks law {law.name} for options {options}; "
                                         "a law given as an instance is built once: construct it with those options in LAWS")
                return build_law(law, self.path.name)

            return make

        return [LawEntry(k, law.title, factory(law), proposed=False) for k, law in self._laws.items()]

    def scenarios(self):
        return self._scenarios

    def source_files(self):
        """The model file (its tables and plots are the pipeline's generic ones)."""
        return [Path(self.path).resolve()]

    # generic reference tracking ----------------------------------------------------------------
    def _generic_scenarios(self):
        plant = self._plant
        if plant.ny != 1:
            raise ModelFileError(f"model file {self.path.name}: plant {plant.name} has {plant.ny} outputs; the generic tracking "
                                 "scenes need one: define SCENARIOS or scenario(law) in the file")
        y = plant.outputs[0].name
        allowed = {y, f"{y}_ref", f"{y}_ref_dot", f"{y}_ref_ddot"}
        for law in self._laws.values():
            names = [s.name for s in law.inputs]
            if y not in names or not set(names) <= allowed:
                raise ModelFileError(
                    f"model file {self.path.name}: law {law.name} has inputs {names}; the generic tracking scenes give "
                    f"{sorted(allowed)} (plant output {y!r}): name the law's inputs so, or define SCENARIOS or scenario(law)")
        y_op = self.operating_point()
        step = _number(self.module, "STEP", 1.0)
        sine = getattr(self.module, "SINE", (1.0, 0.5))
        try:
            amp, freq = (float(v) for v in sine)
        except (TypeError, ValueError):
            raise ModelFileError(f"model file {self.path.name}: SINE = {sine!r} violates SINE = (amplitude, frequency in Hz)") from None
        for name, v in (("STEP", step), ("SINE amplitude", amp), ("SINE frequency", freq)):
            if not np.isfinite(v):
                raise ModelFileError(f"model file {self.path.name}: {name} = {v!r} violates {name} finite")

        def make(kind):
            def build(law):
                N = max(1, int(round(self.horizon / law.Ts)))
                t = law.Ts * np.arange(N)
                if kind == "step":  # from the operating point (where the plant starts) to STEP above it
                    r, r1, r2 = np.full(N, y_op + step), np.zeros(N), np.zeros(N)
                else:  # around the operating point
                    w = 2 * np.pi * freq
                    r, r1, r2 = y_op + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
                sig = {f"{y}_ref": r, f"{y}_ref_dot": r1, f"{y}_ref_ddot": r2}
                exo = {s.name: sig[s.name] for s in law.inputs if s.name != y}
                dist = None
                if getattr(self.module, "DISTURBANCE", None) is not None:
                    dist = disturbance_profile(self.module.DISTURBANCE, t, plant, self.path.name)
                return ClosedLoop(law, plant, N, exo, dist=dist, n_sub=self.n_sub)

            return build

        laws = list(self._laws)
        dist_spec = getattr(self.module, "DISTURBANCE", None)
        fname = self.path.name
        if dist_spec is not None:  # checked now (on a short time grid), so a bad profile fails at load
            disturbance_profile(dist_spec, np.linspace(0.0, self.horizon, 3), plant, fname)
        dnote = ", disturbance profile" if dist_spec is not None else ""
        unit = plant.outputs[0].unit
        at = f"{y_op:g} + " if y_op else ""
        return [Scenario("step", f"step reference {at}{step:g} {unit}, {self.horizon:g} s{dnote}", laws, make("step")),
                Scenario("sine", f"sine reference {at}{amp:g} sin(2 pi {freq:g} t), {self.horizon:g} s{dnote}", laws, make("sine"))]

    def operating_point(self) -> float:
        """The output value the generic scenes are centred on: ``OPERATING_POINT`` of the model file, or
        the plant's output at its initial state, ``h(x0)`` with the nominal parameters.

        The step scene's reference is ``y_op + STEP`` from t = 0 (the plant starts at ``x0``, so it is
        a step of ``STEP`` from where the plant is); the sine scene's is ``y_op + A sin(2 pi f t)``.
        """
        plant, fname = self._plant, self.path.name
        if getattr(self.module, "OPERATING_POINT", None) is not None:
            y_op = _number(self.module, "OPERATING_POINT", 0.0)
        else:
            y_op = float(np.asarray(plant.h(np.asarray(plant.x0, dtype=float), plant.theta(None))).reshape(-1)[0])
        if not np.isfinite(y_op):
            raise ModelFileError(f"model file {fname}: OPERATING_POINT = {y_op!r} violates OPERATING_POINT finite "
                                 f"(the output {plant.outputs[0].name} the generic scenes are centred on)")
        return y_op

    # results -----------------------------------------------------------------------------------
    def tables(self, runs):
        t = Table(f"{self.key}_tracking", f"{self._plant.title}: tracking", ["scene", "law", "MAE", "max|e|", "final |e|",
                                                                               "control min", "control max", "diverged"])
        for (sc, key), r in runs.items():
            if "e" not in r.output_names:
                continue
            e = r["e"]
            u = r.out[:, 0]
            t.rows.append([sc, key, float(np.mean(np.abs(e))), float(np.max(np.abs(e))), float(abs(e[-1])),
                           float(np.min(u)), float(np.max(u)), r.diverged()])
        t.notes.append("e = reference - output of the law's 'e' diagnostic; control = the law's first output.")
        return [t, trajectory_check(self, runs)]

    def plots(self, runs, out_dir: Path):
        y = self._plant.outputs[0].name if self._plant.ny == 1 else None
        paths = []
        for sc in self.scenarios():
            items = [(k, runs[(sc.key, k)]) for k in sc.laws if (sc.key, k) in runs]
            items = [(k, r) for k, r in items if not r.diverged()]
            if not items or y is None:
                continue
            r0 = items[0][1]
            panels = []
            lines = [(r.t, r[y], k) for k, r in items]
            if f"{y}_ref" in r0.exo:
                lines.insert(0, (r0.t, r0.exo[f"{y}_ref"], "reference", {"color": "k", "linestyle": "--"}))
            panels.append({"ylabel": f"{y} [{self._plant.outputs[0].unit}]", "lines": lines})
            errs = [(r.t, r["e"], k) for k, r in items if "e" in r.output_names]
            if errs:
                panels.append({"ylabel": "e", "lines": errs})
            panels.append({"ylabel": f"{self._plant.inputs[0].name} [{self._plant.inputs[0].unit}]",
                           "lines": [(r.t, r.out[:, 0], k) for k, r in items]})
            paths.append(time_panels(out_dir / f"{self.key}_{sc.key}.png", f"{self._plant.title}: {sc.title}", panels))
        return paths


def _table(spec, t: np.ndarray, what: str, fname: str) -> np.ndarray:
    try:
        tab = np.asarray(spec, dtype=float)
    except (TypeError, ValueError):
        raise ModelFileError(f"model file {fname}: {what} = {spec!r} violates {what} a table [(t, value), ...] of numbers") from None
    if tab.ndim != 2 or tab.shape[1] != 2 or tab.shape[0] < 1:
        raise ModelFileError(f"model file {fname}: {what} has shape {tab.shape}; a table is [(t, value), ...] (rows of 2 numbers)")
    if not np.all(np.isfinite(tab)):
        raise ModelFileError(f"model file {fname}: {what} violates every entry finite")
    if np.any(np.diff(tab[:, 0]) <= 0):
        raise ModelFileError(f"model file {fname}: {what} violates table times strictly increasing")
    return np.interp(t, tab[:, 0], tab[:, 1])


def _channel(spec, t: np.ndarray, what: str, fname: str) -> np.ndarray:
    """One disturbance channel on the sample times ``t``: a number, a function of t or a table."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return np.full(len(t), float(spec))
    if callable(spec):
        vals = np.array([_user_call(fname, f"{what}({tk:g})", lambda tk=tk: _as_float(spec(float(tk)), what, fname))
                         for tk in t])
        if not np.all(np.isfinite(vals)):
            k = int(np.argmin(np.isfinite(vals)))
            raise ModelFileError(f"model file {fname}: {what}({t[k]:g}) = {vals[k]!r} violates {what}(t) finite")
        return vals
    return _table(spec, t, what, fname)


def _as_float(v, what, fname) -> float:
    try:
        return float(np.asarray(v, dtype=float).reshape(()))
    except (TypeError, ValueError):
        raise ModelFileError(f"model file {fname}: {what} returned {v!r}; return one number per disturbance") from None


def disturbance_profile(spec, t, plant: Plant, fname: str = "model file") -> np.ndarray:
    """The ``(N, nd)`` disturbance samples ``d_k = d(t_k)`` of the generic scenes (``DISTURBANCE``).

    Parameters
    ----------
    spec : callable, table or dict
        ``f(t)`` returning one value (a plant with one disturbance) or one value per disturbance;
        a table ``[(t, value), ...]`` (one disturbance; linear interpolation, the end values held
        beyond the ends); or ``{disturbance name: number, f(t) or table}``, the disturbances not
        named keeping their ``d_nominal``.
    t : array
        The sample times.  The plant sees ``d_k`` constant over ``[t_k, t_k + Ts)``, like the
        control (zero-order hold), in the Python reference and in the generated C loop alike.
    plant : Plant
        The plant (its disturbance names and ``d_nominal``).
    fname : str
        The model file's name, for errors.

    Returns
    -------
    numpy.ndarray
        ``(len(t), plant.nd)`` samples.
    """
    t = np.asarray(t, dtype=float)
    names = [s.name for s in plant.disturbances]
    if not names:
        raise ModelFileError(f"model file {fname}: DISTURBANCE is given but plant {plant.name} has no disturbance input")
    out = np.tile(np.asarray(plant.d_nominal, dtype=float), (len(t), 1))
    if isinstance(spec, dict):
        for k, v in spec.items():
            if k not in names:
                raise ModelFileError(f"model file {fname}: DISTURBANCE names {k!r}, not a disturbance of plant {plant.name}"
                                     f"{did_you_mean(str(k), names)}; disturbances: {', '.join(names)}")
            out[:, names.index(k)] = _channel(v, t, f"DISTURBANCE[{k!r}]", fname)
        return out
    if callable(spec):
        rows = []
        for tk in t:
            v = _user_call(fname, f"DISTURBANCE({tk:g})", spec, float(tk))
            try:
                row = np.asarray(v, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ModelFileError(f"model file {fname}: DISTURBANCE({tk:g}) returned {v!r}; return one number per "
                                     f"disturbance ({', '.join(names)})") from None
            if row.size != len(names):
                raise ModelFileError(f"model file {fname}: DISTURBANCE({tk:g}) returned {row.size} values, plant {plant.name} "
                                     f"has {len(names)} disturbances ({', '.join(names)})")
            if not np.all(np.isfinite(row)):
                raise ModelFileError(f"model file {fname}: DISTURBANCE({tk:g}) = {v!r} violates DISTURBANCE(t) finite")
            rows.append(row)
        return np.array(rows).reshape(len(t), len(names))
    if len(names) != 1:
        raise ModelFileError(f"model file {fname}: a DISTURBANCE table gives one disturbance, plant {plant.name} has "
                             f"{len(names)}: use {{name: table}} ({', '.join(names)})")
    out[:, 0] = _table(spec, t, "DISTURBANCE", fname)
    return out


def expected_failures(mod, laws=None) -> dict[str, dict[str, str]]:
    """``EXPECTED_FAILURES`` of a model module, ``{law name: {condition name: reason}}``; a list of
    condition names is accepted (reason left empty).  Unknown law names are refused."""
    raw = getattr(mod, "EXPECTED_FAILURES", None) or {}
    fname = Path(getattr(mod, "__smcgen_path__", "model file")).name
    if not isinstance(raw, dict):
        raise ModelFileError(f"model file {fname}: EXPECTED_FAILURES = {raw!r} violates {{law name: {{condition: reason}}}}")
    out = {}
    for law, conds in raw.items():
        if laws is not None and law not in laws:
            raise ModelFileError(f"model file {fname}: EXPECTED_FAILURES names law {law!r}{did_you_mean(str(law), sorted(laws))}; "
                                 f"laws: {', '.join(sorted(laws))}")
        if isinstance(conds, str):
            conds = [conds]
        out[law] = {str(c): "" for c in conds} if not isinstance(conds, dict) else {str(k): str(v) for k, v in conds.items()}
    return out


def float_bound(mod, law_key: str, scene: str | None = None, scenes=None) -> float | None:
    """``FLOAT_BOUND`` of a model module for one law (and scene), or None (the default bound applies).

    ``FLOAT_BOUND`` is a number (every law, every scene), ``{law: number}`` or
    ``{law: {scene: number}}`` (scenes not named keep the default).  The bound is on the float
    build's closed-loop state envelope :func:`smcgen.pipeline.verify.float_envelope`: the largest
    ``|x_float - x_double|`` of each plant state over the run, divided by that state's peak ``|x|``.

    Parameters
    ----------
    mod : module
        The model module.
    law_key : str
        The law.
    scene : str, optional
        The scene (needed for a per-scene table).
    scenes : iterable of str, optional
        The scenes of the law, to refuse a scene name that is not one of them.

    Returns
    -------
    float or None
        The bound, or None when the file sets none for this law and scene.
    """
    raw = getattr(mod, "FLOAT_BOUND", None)
    fname = Path(getattr(mod, "__smcgen_path__", "model file")).name
    what = "FLOAT_BOUND"
    if isinstance(raw, dict):
        raw, what = raw.get(law_key), f"FLOAT_BOUND[{law_key!r}]"
        if isinstance(raw, dict):
            if scenes is not None:
                extra = sorted(set(map(str, raw)) - set(scenes))
                if extra:
                    raise ModelFileError(f"model file {fname}: {what} names scene {extra[0]!r}{did_you_mean(extra[0], list(scenes))}; "
                                         f"scenes: {', '.join(scenes)}")
            raw, what = raw.get(scene), f"{what}[{scene!r}]"
    if raw is None:
        return None
    try:
        v = float(raw)
    except (TypeError, ValueError):
        raise ModelFileError(f"model file {fname}: {what} = {raw!r} is not a number") from None
    if not (np.isfinite(v) and v > 0):
        raise ModelFileError(f"model file {fname}: {what} = {v!r} violates FLOAT_BOUND > 0 (relative state envelope)")
    return v


_SMCGEN_DIR = Path(__file__).resolve().parents[1]


def law_conditions(law: Law, values, assumptions=None) -> list:
    """``law.conditions(values, assumptions)``; an error inside the conditions of a law of the user's
    own code (a class defined outside smcgen) is one line naming the law, the file and line (exit 2),
    not an internal error.

    Parameters
    ----------
    law : Law
        The law (its plant set, :meth:`smcgen.core.case.CaseStudy.with_plant`).
    values : mapping
        Every parameter value.
    assumptions : mapping, optional
        Assumption overrides.

    Returns
    -------
    list of CheckResult
        What ``law.conditions`` returns.
    """
    if type(law).__module__.split(".")[0] == "smcgen":
        return checked_conditions(law, values, assumptions)

    def user_error(exc: BaseException) -> None:
        if isinstance(exc, SmcgenError):
            return
        frames = [fr for fr in traceback.extract_tb(exc.__traceback__) if not Path(fr.filename).resolve().is_relative_to(_SMCGEN_DIR)]
        if frames:  # raised in the user's own code: one line naming it
            raise ModelFileError(f"law {law.name}: conditions() ({Path(frames[-1].filename).name}, line {frames[-1].lineno}): "
                                 f"{type(exc).__name__}: {exc}") from None

    try:
        return checked_conditions(law, values, assumptions, on_error=user_error)
    except (SmcgenError, ModelFileError):
        raise
    except Exception as exc:  # noqa: BLE001 - user code: one line
        user_error(exc)
        raise


def build_law(law: Law, fname: str) -> Law:
    """``law`` with its step graph built (``define()`` run once); an error in it becomes one line."""
    _user_call(fname, f"law {law.name}", law.built)  # built once: a second call returns the same step
    return law


def _as_law(obj, Ts, fname):
    if isinstance(obj, Law):
        return obj
    if isinstance(obj, type) and issubclass(obj, Law):
        return _user_call(fname, f"law {obj.__name__}", obj, Ts)
    if callable(obj):
        law = _user_call(fname, f"law factory {getattr(obj, '__name__', obj)!r}", obj, Ts)
        if isinstance(law, Law):
            return law
    raise ModelFileError(f"model file {fname}: LAWS entry {obj!r} is not a Law, a Law subclass or a function Ts -> Law")


def _safe_name(raw: str, kind: str) -> str:
    """A C identifier that CasADi also accepts as a function-name stem (no trailing/double underscore)."""
    n = c_identifier(raw)
    return n[:-1] + "_" + kind if n.endswith("_") else n


def _validate_law(law: Law, plant: Plant, fname: str) -> None:
    law.name = _safe_name(law.name, "law")
    _check_names(f"law {law.name}", law.params, "parameter", fname)
    if len(law.assumptions):
        _check_names(f"law {law.name}", law.assumptions, "assumption", fname)
    # the step graph is built when the law is first used (build_law), not here: listing stays fast
    _user_call(fname, f"law {law.name}", law.resolve)
    _user_call(fname, f"law {law.name}", lambda: law.input_ranges)  # option input_ranges names only the law's inputs
    if law.n_control != plant.nu:
        raise ModelFileError(f"model file {fname}: law {law.name} has {law.n_control} control outputs, plant {plant.name} "
                             f"has {plant.nu} inputs")


def _validate_plant(plant: Plant, fname: str) -> None:
    plant.name = _safe_name(plant.name, "plant")
    _check_names(f"plant {plant.name}", plant.params, "parameter", fname)
    if len(plant.x0) != plant.nx:
        raise ModelFileError(f"model file {fname}: plant {plant.name}: x0 has {len(plant.x0)} values, the plant has {plant.nx} states")
    if len(plant.d_nominal) != plant.nd:
        raise ModelFileError(f"model file {fname}: plant {plant.name}: d_nominal has {len(plant.d_nominal)} values, "
                             f"the plant has {plant.nd} disturbances")
    if plant.nu < 1 or plant.ny < 1:
        raise ModelFileError(f"model file {fname}: plant {plant.name} needs at least one input and one output")
    _user_call(fname, f"plant {plant.name}: dynamics()", lambda: plant.f)
    _user_call(fname, f"plant {plant.name}: output()", lambda: plant.h)
    _user_call(fname, f"plant {plant.name}", plant.theta)


def load_case(path: str | Path, reserved_keys=(), reserved_laws=()) -> CaseStudy:
    """The case study a model file defines (``CASE``) or the one built around its plant and laws."""
    return case_from_module(load_module(path), reserved_keys, reserved_laws)


def case_from_module(mod, reserved_keys=(), reserved_laws=()) -> CaseStudy:
    """The case study of an imported module: its ``CASE``, or one built around its plant and laws.

    The bundled case studies (entry points ``smcgen.cases``) and users' model files (``--model``)
    both come through here.
    """
    if not hasattr(mod, "__smcgen_path__"):
        mod.__smcgen_path__ = Path(mod.__file__).resolve()
    fname = mod.__smcgen_path__.name
    _PATHS[fname] = mod.__smcgen_path__
    if hasattr(mod, "CASE"):
        case = mod.CASE
        if not isinstance(case, CaseStudy):
            raise ModelFileError(f"model file {fname}: CASE is {type(case).__name__}, not a smcgen.core.case.CaseStudy instance")
        case.key = c_identifier(case.key or mod.__smcgen_path__.stem)
    else:
        Ts = getattr(mod, "TS", DEFAULT_TS)
        if not (isinstance(Ts, (int, float)) and not isinstance(Ts, bool) and np.isfinite(Ts) and Ts > 0):
            raise ModelFileError(f"model file {fname}: TS = {Ts!r} violates Ts > 0 (sample time in seconds)")
        plants = _defined_here(mod, Plant)
        if hasattr(mod, "PLANT"):
            plants = [mod.PLANT]
        if not plants:
            raise ModelFileError(f"model file {fname}: defines no Plant subclass; write 'class MyPlant(smcgen.core.plant.Plant): ...'")
        if len(plants) > 1:
            raise ModelFileError(f"model file {fname}: defines {len(plants)} Plant subclasses "
                                 f"({', '.join(p.__name__ for p in plants)}); choose one with PLANT = <class>")
        pc = plants[0]
        plant = pc if isinstance(pc, Plant) else _user_call(fname, f"plant {getattr(pc, '__name__', pc)}", pc)
        if not isinstance(plant, Plant):
            raise ModelFileError(f"model file {fname}: PLANT = {pc!r} is not a Plant subclass or instance")
        _validate_plant(plant, fname)
        raw_laws = getattr(mod, "LAWS", None)
        if raw_laws is None:
            raw_laws = _defined_here(mod, Law)
        if isinstance(raw_laws, dict):
            raw_laws = list(raw_laws.values())
        laws = [_as_law(obj, float(Ts), fname) for obj in raw_laws]
        if not laws:
            raise ModelFileError(f"model file {fname}: no law: define LAWS = [...] (e.g. a TDESlidingMode) or a Law subclass")
        for law in laws:
            _validate_law(law, plant, fname)
            law.case = plant.name
        names = [law.name for law in laws]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelFileError(f"model file {fname}: two laws are named {dup[0]!r}; give each law its own name")
        scen = None
        if hasattr(mod, "SCENARIOS"):
            try:
                scen = list(mod.SCENARIOS)
            except TypeError:
                raise ModelFileError(f"model file {fname}: SCENARIOS = {mod.SCENARIOS!r} violates SCENARIOS a list of Scenario") from None
        elif callable(getattr(mod, "scenario", None)):
            fn = mod.scenario
            scen = [Scenario("custom", "scenario(law) of the model file", names,
                             lambda law, fn=fn: _user_call(fname, "scenario(law)", fn, law))]
        case = UserCase(mod, plant, laws, scen, key=c_identifier(getattr(mod, "CASE_KEY", plant.name)))
    if case.key in reserved_keys:
        raise ModelFileError(f"model file {fname}: case key {case.key!r} is already taken by another case study (bundled or "
                             "from another model file); rename the plant or set CASE_KEY")
    for e in case.law_entries():
        if e.key in reserved_laws:
            raise ModelFileError(f"model file {fname}: law name {e.key!r} is already a bundled law "
                                 "(or one of another model file); give your law another name")
    return case
